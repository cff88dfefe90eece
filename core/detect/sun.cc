// Solar elevation from NOAA's solar calculator equations (after Meeus,
// Astronomical Algorithms, ch. 25 low-precision solar coordinates).
#include <algorithm>
#include <cmath>

#include "core/detect/detectors.h"
#include "core/geo/wgs84.h"

namespace seamnav::core::detect {

double SunElevationDeg(double unix_time_s, double lat_deg, double lon_deg) {
  using geo::DegToRad;
  using geo::RadToDeg;
  constexpr double kUnixEpochJd = 2440587.5;  // 1970-01-01T00:00Z
  constexpr double kJ2000Jd = 2451545.0;      // 2000-01-01T12:00 TT (UT here; dT < 1.5 min)

  const double jd = unix_time_s / 86400.0 + kUnixEpochJd;
  const double t = (jd - kJ2000Jd) / 36525.0;  // Julian centuries

  // Geometric mean longitude and anomaly of the sun, orbit eccentricity.
  const double l0_deg = std::fmod(280.46646 + t * (36000.76983 + t * 0.0003032), 360.0);
  const double m_deg = 357.52911 + t * (35999.05029 - 0.0001537 * t);
  const double e = 0.016708634 - t * (0.000042037 + 0.0000001267 * t);
  const double m = DegToRad(m_deg);

  // Equation of centre, true and apparent longitude.
  const double c_deg = std::sin(m) * (1.914602 - t * (0.004817 + 0.000014 * t)) +
                       std::sin(2.0 * m) * (0.019993 - 0.000101 * t) + std::sin(3.0 * m) * 0.000289;
  const double omega = DegToRad(125.04 - 1934.136 * t);
  const double lambda = DegToRad(l0_deg + c_deg - 0.00569 - 0.00478 * std::sin(omega));

  // Obliquity of the ecliptic (corrected for nutation) and declination.
  const double eps0_deg =
      23.0 + (26.0 + (21.448 - t * (46.815 + t * (0.00059 - t * 0.001813))) / 60.0) / 60.0;
  const double eps = DegToRad(eps0_deg + 0.00256 * std::cos(omega));
  const double decl = std::asin(std::sin(eps) * std::sin(lambda));

  // Equation of time, minutes.
  const double y = std::tan(eps / 2.0) * std::tan(eps / 2.0);
  const double l0 = DegToRad(l0_deg);
  const double eot_min =
      4.0 * RadToDeg(y * std::sin(2.0 * l0) - 2.0 * e * std::sin(m) +
                     4.0 * e * y * std::sin(m) * std::cos(2.0 * l0) -
                     0.5 * y * y * std::sin(4.0 * l0) - 1.25 * e * e * std::sin(2.0 * m));

  // True solar time and hour angle (0 at local solar noon).
  double minutes_of_day = std::fmod(unix_time_s, 86400.0) / 60.0;
  if (minutes_of_day < 0.0) minutes_of_day += 1440.0;
  const double true_solar_min = minutes_of_day + eot_min + 4.0 * lon_deg;
  const double hour_angle = DegToRad(true_solar_min / 4.0 - 180.0);

  const double lat = DegToRad(lat_deg);
  const double cos_zenith =
      std::sin(lat) * std::sin(decl) + std::cos(lat) * std::cos(decl) * std::cos(hour_angle);
  return 90.0 - RadToDeg(std::acos(std::clamp(cos_zenith, -1.0, 1.0)));
}

}  // namespace seamnav::core::detect
