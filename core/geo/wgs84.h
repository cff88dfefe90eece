// WGS84 geodetic <-> ECEF <-> local East-North-Up tangent plane.
//
// Exact (closed-form ECEF conversion, iterative inverse to sub-micrometre), so
// a round trip is well under 1 mm at 10 km from the origin.
#pragma once

#include <Eigen/Core>

namespace seamnav::core::geo {

inline constexpr double kWgs84A = 6378137.0;                   // semi-major axis, m
inline constexpr double kWgs84F = 1.0 / 298.257223563;         // flattening
inline constexpr double kWgs84E2 = kWgs84F * (2.0 - kWgs84F);  // first eccentricity^2

struct Geodetic {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;  // height above the ellipsoid
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(lat_deg, lon_deg, alt_m);
  }
};

struct Enu {
  double east_m = 0.0;
  double north_m = 0.0;
  double up_m = 0.0;
};

Eigen::Vector3d GeodeticToEcef(const Geodetic& g);
Geodetic EcefToGeodetic(const Eigen::Vector3d& ecef_m);

// A local tangent plane anchored at an origin. Immutable; thread-safe.
class LocalFrame {
 public:
  explicit LocalFrame(const Geodetic& origin);

  const Geodetic& origin() const { return origin_; }
  Enu ToEnu(const Geodetic& g) const;
  Geodetic ToGeodetic(const Enu& enu) const;

 private:
  Geodetic origin_;
  Eigen::Vector3d origin_ecef_m_;
  Eigen::Matrix3d R_ecef_to_enu_;
};

// Great-circle distance on the WGS84 mean sphere, metres (haversine).
double HaversineDistanceM(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg);

// Wraps an angle to (-pi, pi].
double WrapPi(double angle_rad);
// Wraps degrees to [0, 360).
double Wrap360(double angle_deg);

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
inline constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace seamnav::core::geo
