// Tilt-compensated magnetic heading: known attitudes, declination sign and
// the disturbance flags.
#include "core/calib/mag_heading.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "core/geo/wmm.h"

namespace seamnav::core::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// World ENU field: horizontal 33.8 uT towards magnetic north, which lies
// declination_deg east of true north; dip 46.2 deg (Hangzhou).
Eigen::Vector3d WorldField(double declination_deg = 0.0, double scale = 1.0,
                           double dip_deg = 46.2) {
  const double d = declination_deg * kDeg, i = dip_deg * kDeg;
  const double f = 48.9 * scale;
  return f * Eigen::Vector3d(std::cos(i) * std::sin(d), std::cos(i) * std::cos(d), -std::sin(i));
}

// Body-to-world rotation: heading psi of the top edge (clockwise from true
// north), then pitch (top edge up, about body x) and roll (about body y).
Eigen::Matrix3d Attitude(double psi_deg, double pitch_deg = 0.0, double roll_deg = 0.0) {
  return (Eigen::AngleAxisd(-psi_deg * kDeg, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(roll_deg * kDeg, Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

MagHeading Compute(const Eigen::Matrix3d& r_wb, const Eigen::Vector3d& field_world,
                   const MagneticReference& ref = {}) {
  const Eigen::Vector3d up_body = r_wb.transpose() * Eigen::Vector3d::UnitZ();
  return ComputeMagHeading(9.81 * up_body, r_wb.transpose() * field_world, ref);
}

double AngleDiffDeg(double a_rad, double b_deg) {
  return std::remainder(a_rad / kDeg - b_deg, 360.0);
}

TEST(MagHeading, FlatPhone) {
  for (double psi : {0.0, 30.0, 90.0, 179.0, 181.0, 270.0, 359.5}) {
    const MagHeading h = Compute(Attitude(psi), WorldField());
    ASSERT_TRUE(h.valid) << psi;
    EXPECT_NEAR(AngleDiffDeg(h.heading_rad, psi), 0.0, 1e-9) << psi;
    EXPECT_GE(h.heading_rad, 0.0);
    EXPECT_LT(h.heading_rad, 2 * kPi);
    EXPECT_FALSE(h.used_upright_axis);
    EXPECT_NEAR(h.magnitude_uT, 48.9, 1e-9);
    EXPECT_NEAR(h.dip_deg, 46.2, 1e-9);
  }
  // Top edge to the east: 90 deg, clockwise from north.
  EXPECT_NEAR(Compute(Attitude(90.0), WorldField()).heading_rad, kPi / 2, 1e-12);
}

TEST(MagHeading, TiltedPhone) {
  for (double psi : {10.0, 135.0, 250.0}) {
    for (double pitch : {-40.0, 20.0, 45.0, 65.0}) {
      for (double roll : {-30.0, 0.0, 25.0}) {
        const MagHeading h = Compute(Attitude(psi, pitch, roll), WorldField());
        ASSERT_TRUE(h.valid);
        EXPECT_NEAR(AngleDiffDeg(h.heading_rad, psi), 0.0, 1e-9)
            << psi << " " << pitch << " " << roll;
        EXPECT_NEAR(h.dip_deg, 46.2, 1e-9);
      }
    }
  }
}

TEST(MagHeading, UprightPhoneUsesTheDirectionTheBackFaces) {
  for (double psi : {0.0, 77.0, 200.0}) {
    for (double pitch : {80.0, 90.0, 100.0}) {
      const MagHeading h = Compute(Attitude(psi, pitch), WorldField());
      ASSERT_TRUE(h.valid);
      EXPECT_TRUE(h.used_upright_axis);
      EXPECT_NEAR(AngleDiffDeg(h.heading_rad, psi), 0.0, 1e-9) << psi << " " << pitch;
    }
  }
  // Without roll the two axes agree on either side of the switch.
  const MagHeading below = Compute(Attitude(40.0, 69.0), WorldField());
  const MagHeading above = Compute(Attitude(40.0, 71.0), WorldField());
  EXPECT_FALSE(below.used_upright_axis);
  EXPECT_TRUE(above.used_upright_axis);
  EXPECT_NEAR(below.heading_rad, above.heading_rad, 1e-9);
}

TEST(MagHeading, EastDeclinationIsAdded) {
  // Magnetic north 5 deg east of true north: a phone whose top edge points
  // to true north reads magnetic heading -5 deg (355); true = magnetic + D.
  const double d = 5.0;
  const MagHeading h =
      Compute(Attitude(0.0), WorldField(d), MagneticReference::FixedDeclination(d));
  ASSERT_TRUE(h.valid);
  EXPECT_NEAR(AngleDiffDeg(h.magnetic_heading_rad, -d), 0.0, 1e-9);
  EXPECT_NEAR(AngleDiffDeg(h.heading_rad, 0.0), 0.0, 1e-9);
  // West declination (Hangzhou, about -6 deg) the other way.
  const MagHeading w =
      Compute(Attitude(100.0), WorldField(-6.0), MagneticReference::FixedDeclination(-6.0));
  EXPECT_NEAR(AngleDiffDeg(w.magnetic_heading_rad, 106.0), 0.0, 1e-9);
  EXPECT_NEAR(AngleDiffDeg(w.heading_rad, 100.0), 0.0, 1e-9);
}

TEST(MagHeading, ReferenceFromTheWorldMagneticModel) {
  const MagneticReference ref = MagneticReference::FromWmm(30.28, 120.08, 0.0, 2026.0);
  const geo::MagneticField f = geo::WorldMagneticModel(30.28, 120.08, 0.0, 2026.0);
  EXPECT_EQ(ref.declination_deg, f.declination_deg);
  ASSERT_TRUE(ref.field_uT && ref.dip_deg);
  EXPECT_EQ(*ref.field_uT, f.total_uT);
  EXPECT_EQ(*ref.dip_deg, f.inclination_deg);
  // The model's own field at that place: true heading exact, flags fine.
  const Eigen::Vector3d world(f.east_uT, f.north_uT, -f.down_uT);
  const MagHeading h = Compute(Attitude(123.0, 10.0, -5.0), world, ref);
  ASSERT_TRUE(h.trusted());
  EXPECT_NEAR(AngleDiffDeg(h.heading_rad, 123.0), 0.0, 1e-6);
}

TEST(MagHeading, FlagsMagnitudeAndDipDisturbances) {
  MagneticReference ref = MagneticReference::FixedDeclination(0.0);
  ref.field_uT = 48.9;
  ref.dip_deg = 46.2;
  EXPECT_TRUE(Compute(Attitude(50.0), WorldField(), ref).trusted());
  // 10% stronger: fine; 20% stronger or weaker: magnitude flag.
  EXPECT_TRUE(Compute(Attitude(50.0), WorldField(0.0, 1.10), ref).magnitude_ok);
  const MagHeading strong = Compute(Attitude(50.0), WorldField(0.0, 1.20), ref);
  EXPECT_TRUE(strong.valid);
  EXPECT_FALSE(strong.magnitude_ok);
  EXPECT_TRUE(strong.dip_ok);
  EXPECT_FALSE(strong.trusted());
  EXPECT_FALSE(Compute(Attitude(50.0), WorldField(0.0, 0.80), ref).magnitude_ok);
  // Dip 5 deg off: fine; 12 deg off: dip flag (same magnitude).
  EXPECT_TRUE(Compute(Attitude(50.0), WorldField(0.0, 1.0, 51.2), ref).dip_ok);
  const MagHeading steep = Compute(Attitude(50.0), WorldField(0.0, 1.0, 58.2), ref);
  EXPECT_TRUE(steep.magnitude_ok);
  EXPECT_FALSE(steep.dip_ok);
  EXPECT_NEAR(steep.dip_deg, 58.2, 1e-9);
  // Without expectations the checks pass.
  EXPECT_TRUE(Compute(Attitude(50.0), WorldField(0.0, 2.0, 80.0)).trusted());
}

TEST(MagHeading, DegenerateInputsAreInvalid) {
  EXPECT_FALSE(ComputeMagHeading(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 2, 3), {}).valid);
  EXPECT_FALSE(ComputeMagHeading(Eigen::Vector3d::UnitZ(), Eigen::Vector3d(0, 0, -40), {})
                   .valid);  // no horizontal
  EXPECT_FALSE(
      ComputeMagHeading(Eigen::Vector3d::UnitZ(), Eigen::Vector3d(std::nan(""), 0, 0), {}).valid);
  MagHeadingOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.dip_tolerance_deg = 0.0;
  EXPECT_NE(o.Validate().message().find("dip_tolerance_deg"), std::string::npos);
}

}  // namespace
}  // namespace seamnav::core::calib
