#include "core/geo/wgs84.h"

#include <cmath>

#include <Eigen/Dense>

namespace seamnav::core::geo {

Eigen::Vector3d GeodeticToEcef(const Geodetic& g) {
  const double lat = DegToRad(g.lat_deg);
  const double lon = DegToRad(g.lon_deg);
  const double s = std::sin(lat);
  const double n = kWgs84A / std::sqrt(1.0 - kWgs84E2 * s * s);
  return {(n + g.alt_m) * std::cos(lat) * std::cos(lon), (n + g.alt_m) * std::cos(lat) * std::sin(lon),
          (n * (1.0 - kWgs84E2) + g.alt_m) * s};
}

Geodetic EcefToGeodetic(const Eigen::Vector3d& ecef_m) {
  const double x = ecef_m.x();
  const double y = ecef_m.y();
  const double z = ecef_m.z();
  const double p = std::hypot(x, y);
  const double lon = std::atan2(y, x);
  // Iterate on latitude; converges to < 1e-12 rad in a handful of steps near the surface.
  double lat = std::atan2(z, p * (1.0 - kWgs84E2));
  double alt = 0.0;
  for (int i = 0; i < 8; ++i) {
    const double s = std::sin(lat);
    const double n = kWgs84A / std::sqrt(1.0 - kWgs84E2 * s * s);
    alt = p / std::cos(lat) - n;
    const double next = std::atan2(z, p * (1.0 - kWgs84E2 * n / (n + alt)));
    if (std::abs(next - lat) < 1e-14) {
      lat = next;
      break;
    }
    lat = next;
  }
  const double s = std::sin(lat);
  const double n = kWgs84A / std::sqrt(1.0 - kWgs84E2 * s * s);
  // Height from the better-conditioned formula for all latitudes.
  alt = p * std::cos(lat) + z * s - kWgs84A * kWgs84A / n;
  return {RadToDeg(lat), RadToDeg(lon), alt};
}

LocalFrame::LocalFrame(const Geodetic& origin) : origin_(origin) {
  origin_ecef_m_ = GeodeticToEcef(origin);
  const double lat = DegToRad(origin.lat_deg);
  const double lon = DegToRad(origin.lon_deg);
  const double sl = std::sin(lat), cl = std::cos(lat), so = std::sin(lon), co = std::cos(lon);
  R_ecef_to_enu_ << -so, co, 0.0,  //
      -sl * co, -sl * so, cl,      //
      cl * co, cl * so, sl;
}

Enu LocalFrame::ToEnu(const Geodetic& g) const {
  const Eigen::Vector3d d = R_ecef_to_enu_ * (GeodeticToEcef(g) - origin_ecef_m_);
  return {d.x(), d.y(), d.z()};
}

Geodetic LocalFrame::ToGeodetic(const Enu& enu) const {
  const Eigen::Vector3d ecef =
      origin_ecef_m_ + R_ecef_to_enu_.transpose() * Eigen::Vector3d(enu.east_m, enu.north_m, enu.up_m);
  return EcefToGeodetic(ecef);
}

double HaversineDistanceM(double lat1_deg, double lon1_deg, double lat2_deg, double lon2_deg) {
  constexpr double kMeanRadiusM = 6371008.8;
  const double dlat = DegToRad(lat2_deg - lat1_deg);
  const double dlon = DegToRad(lon2_deg - lon1_deg);
  const double a = std::sin(dlat / 2) * std::sin(dlat / 2) +
                   std::cos(DegToRad(lat1_deg)) * std::cos(DegToRad(lat2_deg)) * std::sin(dlon / 2) *
                       std::sin(dlon / 2);
  return 2.0 * kMeanRadiusM * std::asin(std::min(1.0, std::sqrt(a)));
}

double WrapPi(double angle_rad) {
  // In range already: remainder would return the angle unchanged (at +pi the
  // quotient 1/2 rounds to the even 0).
  if (angle_rad > -kPi && angle_rad <= kPi) return angle_rad;
  double a = std::remainder(angle_rad, 2.0 * kPi);  // [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

double Wrap360(double angle_deg) {
  if (angle_deg >= 0.0 && angle_deg < 360.0) return angle_deg;  // fmod would return it unchanged
  double a = std::fmod(angle_deg, 360.0);
  if (a < 0) a += 360.0;
  if (a >= 360.0) a -= 360.0;
  return a;
}

}  // namespace seamnav::core::geo
