#include "core/geo/wmm.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"

#include "tests/util/alloc_counter.h"

namespace seamnav::core::geo {
namespace {

constexpr double kNtPerUt = 1000.0;

struct TestPoint {
  double year;
  double alt_km;  // above the WGS84 ellipsoid
  double lat_deg;
  double lon_deg;
  double decl_deg;
  double incl_deg;  // NaN: not given
  double h_nT;      // NaN: not given
  double f_nT;
};

constexpr double kNotGiven = std::numeric_limits<double>::quiet_NaN();

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

// --------------------------------------------------------------------------
// NOAA's published WMM2025 test values.

// The three check points of the task brief (NOAA WMM2025 test values):
// F is the authoritative check (1 nT), declination to 0.05 deg.
TEST(Wmm2025, OfficialTestPoints) {
  const TestPoint points[] = {
      {2025.0, 66.0, 14.0, 143.0, -0.19, kNotGiven, kNotGiven, 35898.700342},
      {2025.0, 18.0, 0.0, 21.0, 1.29, kNotGiven, kNotGiven, 32594.761714},
      {2025.0, 39.0, -59.0, -8.0, -15.75, kNotGiven, kNotGiven, 28589.818346},
  };
  for (const TestPoint& p : points) {
    const MagneticField m = WorldMagneticModel(p.lat_deg, p.lon_deg, p.alt_km * 1000.0, p.year);
    EXPECT_NEAR(m.total_uT * kNtPerUt, p.f_nT, 1.0) << p.lat_deg << " " << p.lon_deg;
    EXPECT_NEAR(m.declination_deg, p.decl_deg, 0.05) << p.lat_deg << " " << p.lon_deg;
    EXPECT_FALSE(m.date_clamped);
  }
}

// More of NOAA's WMM2025 test values (WMM2025_TEST_VALUES.txt): angles are
// printed to 0.01 deg, intensities to 1e-6 nT. An error in the Legendre
// functions, the ellipsoid or the secular variation shows up far above these
// tolerances.
TEST(Wmm2025, NoaaTestValuesToPrintedPrecision) {
  const TestPoint points[] = {
      {2025.0, 28.0, 89.0, -121.0, -99.77, 88.47, 1504.298146, 56214.419888},
      {2025.0, 51.0, -33.0, 109.0, -5.49, -67.50, 21838.046477, 57054.752538},
      {2025.0, 66.0, 14.0, 143.0, -0.19, 12.82, 35003.635649, 35898.700342},
      {2025.5, 69.0, 38.0, -144.0, 12.93, 56.97, 23096.337032, 42373.774537},
      {2025.5, 22.0, -37.0, 140.0, 9.28, -68.62, 21688.847590, 59492.006517},
      {2026.0, 74.0, -57.0, 3.0, -22.51, -58.65, 14362.206593, 27606.226129},
      {2026.5, 12.0, -79.0, 115.0, -137.58, -77.37, 13023.480845, 59545.961164},
      {2027.0, 61.0, 59.0, -77.0, -16.48, 78.68, 10884.812802, 55476.034370},
      {2027.5, 98.0, -5.0, 159.0, 7.79, -23.22, 33857.496691, 36841.937629},
      {2028.0, 30.0, -36.0, -64.0, -4.65, -40.08, 17398.651081, 22738.551012},
      {2028.5, 55.0, 86.0, 70.0, 67.64, 87.57, 2370.361097, 55976.363930},
      {2029.0, 57.0, 34.0, -13.0, -1.89, 45.74, 28257.277809, 40488.595068},
      {2029.5, 18.0, 9.0, -172.0, 9.24, 15.85, 30922.514410, 32144.689001},
  };
  for (const TestPoint& p : points) {
    const MagneticField m = WorldMagneticModel(p.lat_deg, p.lon_deg, p.alt_km * 1000.0, p.year);
    SCOPED_TRACE(testing::Message()
                 << p.year << " " << p.alt_km << " km " << p.lat_deg << " " << p.lon_deg);
    EXPECT_NEAR(AngleDiffDeg(m.declination_deg, p.decl_deg), 0.0, 0.006);
    EXPECT_NEAR(m.inclination_deg, p.incl_deg, 0.006);
    EXPECT_NEAR(m.horizontal_uT * kNtPerUt, p.h_nT, 0.01);
    EXPECT_NEAR(m.total_uT * kNtPerUt, p.f_nT, 0.01);
  }
}

// The technical report's table of test values (intensities to 0.1 nT).
TEST(Wmm2025, ReportTableToPrintedPrecision) {
  const TestPoint points[] = {
      {2025.0, 0.0, 80.0, 0.0, 1.28, 83.21, 6523.2, 55178.5},
      {2025.0, 0.0, 0.0, 120.0, -0.16, -14.93, 39677.9, 41064.3},
      {2025.0, 0.0, -80.0, 240.0, 68.78, -72.00, 16898.1, 54698.2},
      {2027.5, 100.0, 80.0, 0.0, 2.16, 83.29, 6201.1, 53034.3},
      {2027.5, 0.0, 0.0, 120.0, -0.24, -14.65, 39702.0, 41036.9},
  };
  for (const TestPoint& p : points) {
    const MagneticField m = WorldMagneticModel(p.lat_deg, p.lon_deg, p.alt_km * 1000.0, p.year);
    SCOPED_TRACE(testing::Message()
                 << p.year << " " << p.alt_km << " km " << p.lat_deg << " " << p.lon_deg);
    EXPECT_NEAR(m.declination_deg, p.decl_deg, 0.006);
    EXPECT_NEAR(m.inclination_deg, p.incl_deg, 0.006);
    EXPECT_NEAR(m.horizontal_uT * kNtPerUt, p.h_nT, 0.06);
    EXPECT_NEAR(m.total_uT * kNtPerUt, p.f_nT, 0.06);
  }
}

// --------------------------------------------------------------------------
// Sanity and physics.

TEST(Wmm2025, ElementsAreConsistent) {
  for (double lat : {-89.0, -45.0, 0.0, 30.0, 60.0, 89.0}) {
    for (double lon : {-170.0, -60.0, 0.0, 45.0, 135.0}) {
      const MagneticField m = WorldMagneticModel(lat, lon, 500.0, 2027.0);
      EXPECT_NEAR(m.horizontal_uT, std::hypot(m.north_uT, m.east_uT), 1e-12);
      EXPECT_NEAR(m.total_uT, std::hypot(m.horizontal_uT, m.down_uT), 1e-12);
      EXPECT_NEAR(m.north_uT, m.horizontal_uT * std::cos(DegToRad(m.declination_deg)), 1e-9);
      EXPECT_NEAR(m.east_uT, m.horizontal_uT * std::sin(DegToRad(m.declination_deg)), 1e-9);
      EXPECT_NEAR(m.down_uT, m.total_uT * std::sin(DegToRad(m.inclination_deg)), 1e-9);
    }
  }
}

TEST(Wmm2025, NurembergIsAsExpected) {
  // The IPIN 2023 venue: ~49 uT, dipping ~65 deg, declination ~+4 deg east.
  // 2023.45 predates the model: clamped to 2025.0 and flagged.
  const MagneticField m = WorldMagneticModel(49.46, 11.11, 350.0, 2023.45);
  EXPECT_TRUE(m.date_clamped);
  EXPECT_GT(m.total_uT, 48.0);
  EXPECT_LT(m.total_uT, 50.0);
  EXPECT_GT(m.inclination_deg, 64.0);
  EXPECT_LT(m.inclination_deg, 66.5);
  EXPECT_GT(m.declination_deg, 3.0);
  EXPECT_LT(m.declination_deg, 5.0);
  EXPECT_GT(m.north_uT, 0.0);
  EXPECT_GT(m.down_uT, 0.0);
}

// Averaged around a latitude circle the field is close to the axial dipole
// of g10 (plus the tilt of g11, h11): B0 = sqrt(g10^2 + g11^2 + h11^2)
// = 29.7 uT horizontal at the equator and ~2 B0 vertical at the poles.
TEST(Wmm2025, DipolePlausibility) {
  const double b0_uT = std::sqrt(29351.8 * 29351.8 + 1410.8 * 1410.8 + 4545.4 * 4545.4) / 1000.0;
  auto ring = [](double lat_deg) {
    MagneticField mean;
    mean.north_uT = mean.east_uT = mean.down_uT = mean.horizontal_uT = mean.total_uT = 0.0;
    for (int k = 0; k < 36; ++k) {
      const MagneticField m = WorldMagneticModel(lat_deg, 10.0 * k, 0.0, 2025.0);
      mean.horizontal_uT += m.horizontal_uT / 36.0;
      mean.down_uT += m.down_uT / 36.0;
      mean.total_uT += m.total_uT / 36.0;
    }
    return mean;
  };
  const MagneticField north = ring(90.0);
  const MagneticField south = ring(-90.0);
  const MagneticField equator = ring(0.0);
  EXPECT_NEAR(equator.horizontal_uT / b0_uT, 1.0, 0.15);
  EXPECT_NEAR(north.down_uT / (2.0 * b0_uT), 1.0, 0.2);   // down at the north pole
  EXPECT_NEAR(-south.down_uT / (2.0 * b0_uT), 1.0, 0.2);  // up at the south pole
  const double pole_to_equator = 0.5 * (north.total_uT + south.total_uT) / equator.total_uT;
  EXPECT_GT(pole_to_equator, 1.4);  // a pure dipole: 2
  EXPECT_LT(pole_to_equator, 2.2);
  // Steep at the poles: the north magnetic pole lies near the geographic one.
  EXPECT_GT(WorldMagneticModel(90.0, 0.0, 0.0, 2025.0).inclination_deg, 85.0);
  EXPECT_LT(WorldMagneticModel(-90.0, 0.0, 0.0, 2025.0).inclination_deg, -60.0);
}

TEST(Wmm2025, PolesAreTheLimitAlongTheMeridian) {
  for (double lat : {90.0, -90.0}) {
    for (double lon : {-120.0, 0.0, 77.0}) {
      const MagneticField at = WorldMagneticModel(lat, lon, 0.0, 2026.0);
      const MagneticField near =
          WorldMagneticModel(lat - std::copysign(1e-6, lat), lon, 0.0, 2026.0);
      ASSERT_TRUE(std::isfinite(at.declination_deg));
      EXPECT_NEAR(at.north_uT, near.north_uT, 1e-4);
      EXPECT_NEAR(at.east_uT, near.east_uT, 1e-4);
      EXPECT_NEAR(at.down_uT, near.down_uT, 1e-4);
    }
  }
}

TEST(Wmm2025, FieldFallsWithAltitudeLikeADipole) {
  const MagneticField ground = WorldMagneticModel(49.46, 11.11, 0.0, 2025.0);
  const MagneticField high = WorldMagneticModel(49.46, 11.11, 100000.0, 2025.0);
  const double dipole = std::pow(6371.2 / 6471.2, 3.0);
  EXPECT_NEAR(high.total_uT / ground.total_uT, dipole, 0.005);
}

TEST(Wmm2025, LongitudeIsPeriodic) {
  const MagneticField a = WorldMagneticModel(-80.0, 240.0, 0.0, 2025.0);
  const MagneticField b = WorldMagneticModel(-80.0, -120.0, 0.0, 2025.0);
  EXPECT_NEAR(a.total_uT, b.total_uT, 1e-9);
  EXPECT_NEAR(a.declination_deg, b.declination_deg, 1e-9);
}

// --------------------------------------------------------------------------
// Dates and bad input.

TEST(Wmm2025, DatesOutsideTheValidityAreClampedAndFlagged) {
  const MagneticField epoch = WorldMagneticModel(14.0, 143.0, 0.0, 2025.0);
  const MagneticField end = WorldMagneticModel(14.0, 143.0, 0.0, 2030.0);
  EXPECT_FALSE(epoch.date_clamped);
  EXPECT_FALSE(end.date_clamped);
  const MagneticField before = WorldMagneticModel(14.0, 143.0, 0.0, 2019.0);
  const MagneticField after = WorldMagneticModel(14.0, 143.0, 0.0, 2042.0);
  EXPECT_TRUE(before.date_clamped);
  EXPECT_TRUE(after.date_clamped);
  EXPECT_DOUBLE_EQ(before.total_uT, epoch.total_uT);
  EXPECT_DOUBLE_EQ(after.total_uT, end.total_uT);
  EXPECT_DOUBLE_EQ(after.declination_deg, end.declination_deg);
  // Secular variation is linear between the bounds.
  const MagneticField mid = WorldMagneticModel(14.0, 143.0, 0.0, 2027.5);
  EXPECT_NEAR(mid.north_uT, 0.5 * (epoch.north_uT + end.north_uT), 1e-9);
  EXPECT_NEAR(mid.down_uT, 0.5 * (epoch.down_uT + end.down_uT), 1e-9);
}

TEST(Wmm2025, BadInputGivesNaN) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const MagneticField& m :
       {WorldMagneticModel(nan, 0.0, 0.0, 2025.0), WorldMagneticModel(0.0, inf, 0.0, 2025.0),
        WorldMagneticModel(0.0, 0.0, nan, 2025.0), WorldMagneticModel(0.0, 0.0, 0.0, nan),
        WorldMagneticModel(90.001, 0.0, 0.0, 2025.0)}) {
    EXPECT_TRUE(std::isnan(m.total_uT));
    EXPECT_TRUE(std::isnan(m.north_uT));
    EXPECT_TRUE(std::isnan(m.declination_deg));
    EXPECT_TRUE(std::isnan(m.inclination_deg));
  }
}

TEST(DecimalYear, FromUnixTime) {
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(0.0), 1970.0);
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(1735689600.0), 2025.0);  // 2025-01-01T00:00Z
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(1719878400.0), 2024.5);  // 2024-07-02T00:00Z (leap)
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(1751457600.0), 2025.5);  // 2025-07-02T12:00Z
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(4118212800.0), 2100.5);  // 2100-07-02T12:00Z (no leap)
  EXPECT_DOUBLE_EQ(DecimalYearFromUnixTime(-15768000.0), 1969.5);   // 1969-07-02T12:00Z
  EXPECT_NEAR(DecimalYearFromUnixTime(1735689600.0 - 1.0), 2025.0, 1e-7);
  EXPECT_LT(DecimalYearFromUnixTime(1735689600.0 - 1.0), 2025.0);
  EXPECT_TRUE(std::isnan(DecimalYearFromUnixTime(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(DecimalYearFromUnixTime(1e300)));
}

// --------------------------------------------------------------------------
// No allocation (its speed is measured by the benchmarks, not here).

TEST(Wmm2025, NoAllocation) {
  constexpr int kCalls = 20000;
  double sink = 0.0;
  const long before = g_allocations.load();
  for (int i = 0; i < kCalls; ++i) {
    const double f = static_cast<double>(i) / kCalls;
    sink += WorldMagneticModel(-89.0 + 178.0 * f, -180.0 + 360.0 * std::fmod(7.0 * f, 1.0), 300.0,
                               2025.0 + 5.0 * f)
                .total_uT;
  }
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace seamnav::core::geo
