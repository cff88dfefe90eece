#include "core/geo/wgs84.h"

#include <cmath>

#include <gtest/gtest.h>

namespace seamnav::core::geo {
namespace {

TEST(Wgs84, EcefKnownPoint) {
  // Equator / prime meridian at sea level is (a, 0, 0).
  const Eigen::Vector3d e = GeodeticToEcef({0.0, 0.0, 0.0});
  EXPECT_NEAR(e.x(), kWgs84A, 1e-6);
  EXPECT_NEAR(e.y(), 0.0, 1e-6);
  EXPECT_NEAR(e.z(), 0.0, 1e-6);
  // North pole: z = b.
  const Eigen::Vector3d p = GeodeticToEcef({90.0, 0.0, 0.0});
  EXPECT_NEAR(p.z(), kWgs84A * (1.0 - kWgs84F), 1e-6);
}

TEST(Wgs84, EcefRoundTrip) {
  for (double lat : {-89.9, -45.0, 0.0, 12.5, 49.46, 89.9}) {
    for (double lon : {-179.0, 0.0, 11.11, 120.0}) {
      for (double alt : {-100.0, 0.0, 350.0, 9000.0}) {
        const Geodetic g = EcefToGeodetic(GeodeticToEcef({lat, lon, alt}));
        EXPECT_NEAR(g.lat_deg, lat, 1e-10);
        EXPECT_NEAR(g.lon_deg, lon, 1e-10);
        EXPECT_NEAR(g.alt_m, alt, 1e-6);
      }
    }
  }
}

TEST(LocalFrame, AxesPointEastNorthUp) {
  const LocalFrame f({49.4613, 11.1110, 346.0});
  const Enu north = f.ToEnu({49.4613 + 0.001, 11.1110, 346.0});
  EXPECT_GT(north.north_m, 110.0);
  EXPECT_NEAR(north.east_m, 0.0, 1e-6);
  const Enu east = f.ToEnu({49.4613, 11.1110 + 0.001, 346.0});
  EXPECT_GT(east.east_m, 70.0);
  EXPECT_NEAR(east.north_m, 0.0, 1e-3);
}

TEST(LocalFrame, RoundTripUnderOneMillimetreAtTenKilometres) {
  const LocalFrame f({32.0263, 118.7847, 20.0});  // Nanjing, where the paper was measured
  for (int i = 0; i < 36; ++i) {
    const double a = i * kPi / 18.0;
    const Enu in{10000.0 * std::sin(a), 10000.0 * std::cos(a), 1.5 * (i % 3)};
    const Geodetic g = f.ToGeodetic(in);
    const Enu out = f.ToEnu(g);
    EXPECT_LT(std::abs(out.east_m - in.east_m), 1e-3);
    EXPECT_LT(std::abs(out.north_m - in.north_m), 1e-3);
    EXPECT_LT(std::abs(out.up_m - in.up_m), 1e-3);
    // The distance along the surface agrees with haversine to the sphere's accuracy.
    EXPECT_NEAR(HaversineDistanceM(f.origin().lat_deg, f.origin().lon_deg, g.lat_deg, g.lon_deg),
                10000.0, 40.0);
  }
}

TEST(Angles, Wrap) {
  EXPECT_NEAR(WrapPi(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapPi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(WrapPi(0.5), 0.5, 1e-12);
  EXPECT_NEAR(Wrap360(-90.0), 270.0, 1e-12);
  EXPECT_NEAR(Wrap360(720.0), 0.0, 1e-12);
}

}  // namespace
}  // namespace seamnav::core::geo
