#include "core/pdr/attitude.h"

#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {
namespace {

using geo::DegToRad;
using geo::kPi;

// Independent reference: C_b^n = Rz(psi) Ry(theta) Rx(phi) from Eigen's angle-axis.
Eigen::Quaterniond Reference(double psi, double theta, double phi) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX()));
}

// Same rotation (q and -q are the same attitude).
void ExpectSameRotation(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b, double tol) {
  EXPECT_NEAR(std::abs(a.dot(b)), 1.0, tol)
      << a.coeffs().transpose() << " vs " << b.coeffs().transpose();
}

void ExpectVecNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << a.transpose() << " vs " << b.transpose();
}

double AngleDiff(double a, double b) { return std::abs(geo::WrapPi(a - b)); }

// Eq. (4) exactly as printed, integrated with small RK4 steps: an independent
// check of the closed-form propagation and of the printed matrix.
Eigen::Vector4d PrintedEq4Rk4(Eigen::Vector4d q, const Eigen::Vector3d& w, double t, int n) {
  Eigen::Matrix4d omega;
  omega << 0, -w.x(), -w.y(), -w.z(),  //
      w.x(), 0, w.z(), -w.y(),         //
      w.y(), -w.z(), 0, w.x(),         //
      w.z(), w.y(), -w.x(), 0;
  const Eigen::Matrix4d a = 0.5 * omega;
  const double h = t / n;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector4d k1 = a * q;
    const Eigen::Vector4d k2 = a * (q + 0.5 * h * k1);
    const Eigen::Vector4d k3 = a * (q + 0.5 * h * k2);
    const Eigen::Vector4d k4 = a * (q + h * k3);
    q += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return q.normalized();
}

TEST(WrapTwoPi, Range) {
  EXPECT_DOUBLE_EQ(WrapTwoPi(0.0), 0.0);
  EXPECT_NEAR(WrapTwoPi(-kPi / 2), 1.5 * kPi, 1e-15);
  EXPECT_NEAR(WrapTwoPi(5 * kPi), kPi, 1e-12);
  EXPECT_GE(WrapTwoPi(-1e-18), 0.0);
  EXPECT_LT(WrapTwoPi(-1e-18), 2 * kPi);
  EXPECT_LT(WrapTwoPi(2 * kPi), 2 * kPi);
}

TEST(Attitude, IdentityIsFlatNorth) {
  const Attitude a;
  EXPECT_EQ(a.q0123(), Eigen::Vector4d(1, 0, 0, 0));
  EXPECT_DOUBLE_EQ(a.heading_rad(), 0.0);
  EXPECT_DOUBLE_EQ(a.pitch_rad(), 0.0);
  EXPECT_DOUBLE_EQ(a.roll_rad(), 0.0);
  ExpectVecNear(a.up_body(), Eigen::Vector3d(0, 0, -1), 1e-15);  // up = out of the screen
  ExpectVecNear(BodyToAndroid(a.up_body()), Eigen::Vector3d(0, 0, 1), 1e-15);
}

TEST(Attitude, Eq3PureYaw90) {
  const Attitude a = Attitude::FromEuler(DegToRad(90), 0, 0);
  const double c = std::sqrt(0.5);
  EXPECT_NEAR((a.q0123() - Eigen::Vector4d(c, 0, 0, c)).norm(), 0.0, 1e-15);
  // The top edge (x_b) points east (y_n); the right edge (y_b) points south.
  ExpectVecNear(a.C_b_n() * Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 1, 0), 1e-15);
  ExpectVecNear(a.C_b_n() * Eigen::Vector3d::UnitY(), Eigen::Vector3d(-1, 0, 0), 1e-15);
  EXPECT_NEAR(a.heading_rad(), kPi / 2, 1e-15);
}

TEST(Attitude, Eq3Pitch30RaisesTopEdge) {
  const Attitude a = Attitude::FromEuler(0, DegToRad(30), 0);
  // Top edge: north and up (negative down).
  ExpectVecNear(a.C_b_n() * Eigen::Vector3d::UnitX(),
                Eigen::Vector3d(std::cos(DegToRad(30)), 0, -0.5), 1e-15);
  EXPECT_NEAR(a.pitch_rad(), DegToRad(30), 1e-14);
  EXPECT_NEAR(a.roll_rad(), 0.0, 1e-15);
  EXPECT_NEAR(a.heading_rad(), 0.0, 1e-15);
}

TEST(Attitude, Eq3Roll45LowersRightEdge) {
  const Attitude a = Attitude::FromEuler(0, 0, DegToRad(45));
  const double c = std::sqrt(0.5);
  ExpectVecNear(a.C_b_n() * Eigen::Vector3d::UnitY(), Eigen::Vector3d(0, c, c), 1e-15);
  EXPECT_NEAR(a.roll_rad(), DegToRad(45), 1e-14);
  EXPECT_NEAR(a.pitch_rad(), 0.0, 1e-15);
}

TEST(Attitude, Eq3IsYawPitchRollComposition) {
  for (double psi : {-170.0, -90.0, 0.0, 33.0, 90.0, 179.0, 270.0}) {
    for (double theta : {-80.0, -30.0, 0.0, 12.0, 60.0}) {
      for (double phi : {-150.0, -45.0, 0.0, 45.0, 100.0}) {
        const Attitude a = Attitude::FromEuler(DegToRad(psi), DegToRad(theta), DegToRad(phi));
        ExpectSameRotation(a.quaternion(), Reference(DegToRad(psi), DegToRad(theta), DegToRad(phi)),
                           1e-14);
        // Composition of the single-axis quaternions of eq. (3).
        const Eigen::Quaterniond composed =
            Attitude::FromEuler(DegToRad(psi), 0, 0).quaternion() *
            Attitude::FromEuler(0, DegToRad(theta), 0).quaternion() *
            Attitude::FromEuler(0, 0, DegToRad(phi)).quaternion();
        ExpectSameRotation(a.quaternion(), composed, 1e-14);
      }
    }
  }
}

TEST(Attitude, Eq5IsOrthonormalTransposeOfRotation) {
  for (double psi : {0.0, 45.0, 200.0}) {
    for (double theta : {-50.0, 10.0, 70.0}) {
      for (double phi : {-120.0, 0.0, 30.0}) {
        const Attitude a = Attitude::FromEuler(DegToRad(psi), DegToRad(theta), DegToRad(phi));
        const Eigen::Matrix3d c = a.C_n_b();
        EXPECT_NEAR((c * c.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
        EXPECT_NEAR(c.determinant(), 1.0, 1e-14);
        // v_b = C_n^b v_n, i.e. the inverse of the b -> n rotation.
        EXPECT_NEAR((c - a.quaternion().toRotationMatrix().transpose()).norm(), 0.0, 1e-14);
        // The gravity reaction in the body frame is C_n^b (0, 0, -1).
        ExpectVecNear(a.up_body(), c * Eigen::Vector3d(0, 0, -1), 1e-15);
      }
    }
  }
}

TEST(Attitude, Eq6HeadingEqualsYaw) {
  for (double psi = 0.0; psi < 360.0; psi += 7.5) {
    for (double theta : {-75.0, -20.0, 0.0, 40.0, 75.0}) {
      for (double phi : {-170.0, -60.0, 0.0, 25.0, 90.0}) {
        const Attitude a = Attitude::FromEuler(DegToRad(psi), DegToRad(theta), DegToRad(phi));
        EXPECT_LT(AngleDiff(a.heading_rad(), DegToRad(psi)), 1e-12) << psi;
        EXPECT_GE(a.heading_rad(), 0.0);
        EXPECT_LT(a.heading_rad(), 2 * kPi);
        EXPECT_NEAR(a.pitch_rad(), DegToRad(theta), 1e-12);
        EXPECT_LT(AngleDiff(a.roll_rad(), DegToRad(phi)), 1e-12);
      }
    }
  }
}

TEST(Attitude, FromQuaternionNormalisesAndRejectsZero) {
  const StatusOr<Attitude> a = Attitude::FromQuaternion(Eigen::Vector4d(2, 0, 0, 2));
  ASSERT_TRUE(a.ok());
  EXPECT_NEAR(a->heading_rad(), kPi / 2, 1e-15);
  EXPECT_NEAR(a->q0123().norm(), 1.0, 1e-15);
  EXPECT_FALSE(Attitude::FromQuaternion(Eigen::Vector4d::Zero()).ok());
  EXPECT_FALSE(Attitude::FromQuaternion(Eigen::Vector4d(NAN, 0, 0, 1)).ok());
}

TEST(Attitude, Eq4ConstantRateOneSecondIsExactRotation) {
  const Attitude start = Attitude::FromEuler(DegToRad(20), DegToRad(-10), DegToRad(35));
  const Eigen::Vector3d w(0.3, -0.7, 1.1);  // body rates, rad/s
  for (int n : {1, 7, 50, 400}) {           // one big step (trig path) to many small ones
    Attitude a = start;
    for (int i = 0; i < n; ++i) a.Propagate(w, 1.0 / n);
    const Eigen::Quaterniond expected =
        start.quaternion() * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()));
    ExpectSameRotation(a.quaternion(), expected, 1e-13);
    EXPECT_NEAR(a.q0123().norm(), 1.0, 1e-14);
  }
}

TEST(Attitude, Eq4MatchesPrintedMatrixIntegration) {
  const Attitude start = Attitude::FromEuler(DegToRad(-40), DegToRad(25), DegToRad(-60));
  const Eigen::Vector3d w(-0.9, 0.4, 2.0);
  Attitude a = start;
  for (int i = 0; i < 100; ++i) a.Propagate(w, 0.01);
  const Eigen::Vector4d rk4 = PrintedEq4Rk4(start.q0123(), w, 1.0, 2000);
  EXPECT_NEAR(std::abs(a.q0123().dot(rk4)), 1.0, 1e-12);
}

TEST(Attitude, YawRateAboutBodyZTurnsClockwise) {
  // Flat phone, body z is down: +1 rad/s about z_b for pi/2 s turns the top
  // edge from north to east.
  Attitude a;
  for (int i = 0; i < 157; ++i) a.Propagate(Eigen::Vector3d(0, 0, 1.0), kPi / 2 / 157);
  EXPECT_NEAR(a.heading_rad(), kPi / 2, 1e-12);
}

TEST(Attitude, AndroidClockwiseTurnIncreasesHeading) {
  // Android gyro z is out of the screen: a clockwise turn seen from above
  // reads negative z.
  Attitude a = Attitude::FromEuler(DegToRad(350), 0, 0);
  const Eigen::Vector3d gyro_android(0, 0, -1.0);
  for (int i = 0; i < 100; ++i) a.Propagate(AndroidToBody(gyro_android), DegToRad(30) / 100);
  EXPECT_NEAR(a.heading_rad(), DegToRad(20), 1e-12);  // 350 + 30, wrapped
}

TEST(Attitude, AndroidAxisMappingIsAProperRotation) {
  const Eigen::Vector3d v(1, 2, 3);
  ExpectVecNear(AndroidToBody(v), Eigen::Vector3d(2, 1, -3), 0);
  ExpectVecNear(BodyToAndroid(AndroidToBody(v)), v, 0);
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) m.col(i) = AndroidToBody(Eigen::Vector3d::Unit(i));
  EXPECT_DOUBLE_EQ(m.determinant(), 1.0);
}

TEST(Attitude, FromGravityFlatAndTilted) {
  const double g = 9.81;
  {
    const StatusOr<Attitude> a = Attitude::FromGravity(Eigen::Vector3d(0, 0, g), DegToRad(123));
    ASSERT_TRUE(a.ok());
    EXPECT_NEAR(a->pitch_rad(), 0.0, 1e-15);
    EXPECT_NEAR(a->roll_rad(), 0.0, 1e-15);
    EXPECT_NEAR(a->heading_rad(), DegToRad(123), 1e-14);
  }
  {  // Top edge raised by 30 deg: gravity reaction gains +y (Android).
    const double t = DegToRad(30);
    const StatusOr<Attitude> a =
        Attitude::FromGravity(Eigen::Vector3d(0, g * std::sin(t), g * std::cos(t)), 0.0);
    ASSERT_TRUE(a.ok());
    EXPECT_NEAR(a->pitch_rad(), t, 1e-14);
    EXPECT_NEAR(a->roll_rad(), 0.0, 1e-14);
  }
  {  // Right edge lowered by 45 deg: up has a -x (Android) component.
    const double r = DegToRad(45);
    const StatusOr<Attitude> a =
        Attitude::FromGravity(Eigen::Vector3d(-g * std::sin(r), 0, g * std::cos(r)), 0.0);
    ASSERT_TRUE(a.ok());
    EXPECT_NEAR(a->roll_rad(), r, 1e-14);
    EXPECT_NEAR(a->pitch_rad(), 0.0, 1e-14);
  }
  {  // Screen down: roll 180 deg.
    const StatusOr<Attitude> a = Attitude::FromGravity(Eigen::Vector3d(0, 0, -g), 0.0);
    ASSERT_TRUE(a.ok());
    EXPECT_NEAR(std::abs(a->roll_rad()), kPi, 1e-14);
  }
  EXPECT_FALSE(Attitude::FromGravity(Eigen::Vector3d::Zero(), 0.0).ok());
  EXPECT_FALSE(Attitude::FromGravity(Eigen::Vector3d(0, 0, NAN), 0.0).ok());
  EXPECT_FALSE(Attitude::FromGravity(Eigen::Vector3d(0, 0, 1), INFINITY).ok());
}

TEST(Attitude, FromGravityRoundTrip) {
  for (double psi : {10.0, 100.0, 250.0}) {
    for (double theta : {-70.0, -15.0, 0.0, 45.0}) {
      for (double phi : {-135.0, -20.0, 0.0, 60.0, 170.0}) {
        const Attitude truth = Attitude::FromEuler(DegToRad(psi), DegToRad(theta), DegToRad(phi));
        const Eigen::Vector3d up_android = 9.8 * BodyToAndroid(truth.up_body());
        const StatusOr<Attitude> a = Attitude::FromGravity(up_android, truth.heading_rad());
        ASSERT_TRUE(a.ok());
        ExpectSameRotation(a->quaternion(), truth.quaternion(), 1e-13);
      }
    }
  }
}

TEST(Attitude, SetHeadingKeepsTilt) {
  Attitude a = Attitude::FromEuler(DegToRad(10), DegToRad(20), DegToRad(-30));
  a.SetHeading(DegToRad(300));
  EXPECT_NEAR(a.heading_rad(), DegToRad(300), 1e-13);
  EXPECT_NEAR(a.pitch_rad(), DegToRad(20), 1e-13);
  EXPECT_NEAR(a.roll_rad(), DegToRad(-30), 1e-13);
  a.SetHeading(NAN);
  EXPECT_NEAR(a.heading_rad(), DegToRad(300), 1e-13);
}

TEST(Attitude, PropagateIgnoresBadInput) {
  Attitude a = Attitude::FromEuler(1.0, 0.2, 0.3);
  const Eigen::Vector4d q = a.q0123();
  a.Propagate(Eigen::Vector3d(1, 2, 3), 0.0);
  a.Propagate(Eigen::Vector3d(1, 2, 3), -0.1);
  a.Propagate(Eigen::Vector3d(NAN, 2, 3), 0.1);
  a.Propagate(Eigen::Vector3d(1, 2, 3), NAN);
  EXPECT_EQ(a.q0123(), q);
}

}  // namespace
}  // namespace seamnav::core::pdr
