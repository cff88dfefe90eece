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

TEST(LocalFrame, UpAxisFollowsTheEllipsoidNormal) {
  // The round trip cannot see the up row (ToGeodetic uses the same matrix
  // transposed), so check it directly at origins in both hemispheres.
  for (const Geodetic& o : {Geodetic{49.4613, 11.1110, 346.0}, Geodetic{-33.8688, 151.2093, 20.0},
                            Geodetic{32.0263, 118.7847, 20.0}, Geodetic{64.1466, -21.9426, 0.0}}) {
    const LocalFrame f(o);
    // 100 m straight up, along the ellipsoid normal.
    const Enu above = f.ToEnu({o.lat_deg, o.lon_deg, o.alt_m + 100.0});
    EXPECT_NEAR(above.up_m, 100.0, 1e-6) << o.lat_deg;
    EXPECT_NEAR(above.east_m, 0.0, 1e-6) << o.lat_deg;
    EXPECT_NEAR(above.north_m, 0.0, 1e-6) << o.lat_deg;
    // 100 m straight down.
    const Enu below = f.ToEnu({o.lat_deg, o.lon_deg, o.alt_m - 100.0});
    EXPECT_NEAR(below.up_m, -100.0, 1e-6) << o.lat_deg;

    // ~1 km north or east at the same ellipsoidal height lies below the
    // tangent plane by d^2 / (2 R), R the radius of curvature along that
    // direction (meridian M northward, prime vertical N eastward): ~ -0.078 m.
    const double s = std::sin(DegToRad(o.lat_deg));
    const double w = std::sqrt(1.0 - kWgs84E2 * s * s);
    const double m = kWgs84A * (1.0 - kWgs84E2) / (w * w * w) + o.alt_m;
    const double n = kWgs84A / w + o.alt_m;
    const Enu north = f.ToEnu({o.lat_deg + RadToDeg(1000.0 / m), o.lon_deg, o.alt_m});
    EXPECT_NEAR(north.north_m, 1000.0, 0.01) << o.lat_deg;
    EXPECT_NEAR(north.up_m, -north.north_m * north.north_m / (2.0 * m), 1e-4) << o.lat_deg;
    EXPECT_LT(north.up_m, -0.07) << o.lat_deg;
    const Enu east = f.ToEnu(
        {o.lat_deg, o.lon_deg + RadToDeg(1000.0 / (n * std::cos(DegToRad(o.lat_deg)))), o.alt_m});
    EXPECT_NEAR(east.east_m, 1000.0, 0.01) << o.lat_deg;
    EXPECT_NEAR(east.up_m, -east.east_m * east.east_m / (2.0 * n), 1e-4) << o.lat_deg;
    EXPECT_LT(east.up_m, -0.07) << o.lat_deg;
  }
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
