#include "core/calib/mag_heading.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "core/geo/wgs84.h"
#include "core/geo/wmm.h"

namespace seamnav::core::calib {
namespace {

// sin() of an option that is the same for every sample of a session: the
// last argument's value is kept (per thread, so sessions on other threads
// never share it).
double SinOfDegrees(double deg) {
  thread_local double last_deg = 0.0;
  thread_local double last_sin = 0.0;
  if (deg != last_deg) {
    last_deg = deg;
    last_sin = std::sin(geo::DegToRad(deg));
  }
  return last_sin;
}

}  // namespace

MagneticReference MagneticReference::FixedDeclination(double declination_deg) {
  MagneticReference r;
  r.declination_deg = declination_deg;
  return r;
}

MagneticReference MagneticReference::FromWmm(double lat_deg, double lon_deg, double alt_m,
                                             double decimal_year) {
  const geo::MagneticField f = geo::WorldMagneticModel(lat_deg, lon_deg, alt_m, decimal_year);
  MagneticReference r;
  r.declination_deg = f.declination_deg;
  if (std::isfinite(f.total_uT)) r.field_uT = f.total_uT;
  if (std::isfinite(f.inclination_deg)) r.dip_deg = f.inclination_deg;
  return r;
}

Status MagHeadingOptions::Validate() const {
  if (!(magnitude_tolerance > 0.0 && magnitude_tolerance < 10.0)) {
    return InvalidArgument("MagHeadingOptions.magnitude_tolerance must be in (0, 10)");
  }
  if (!(dip_tolerance_deg > 0.0 && dip_tolerance_deg <= 180.0)) {
    return InvalidArgument("MagHeadingOptions.dip_tolerance_deg must be in (0, 180]");
  }
  if (!(min_horizontal_uT >= 0.0) || !std::isfinite(min_horizontal_uT)) {
    return InvalidArgument("MagHeadingOptions.min_horizontal_uT must be >= 0");
  }
  if (!(max_top_edge_elevation_deg > 0.0 && max_top_edge_elevation_deg < 90.0)) {
    return InvalidArgument("MagHeadingOptions.max_top_edge_elevation_deg must be in (0, 90)");
  }
  return Status::Ok();
}

Eigen::Vector3d HeadingAxis(const Eigen::Vector3d& up, const MagHeadingOptions& options,
                            bool* upright) {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();  // the top edge
  const bool steep = std::abs(axis.dot(up)) > SinOfDegrees(options.max_top_edge_elevation_deg);
  if (steep) axis = up.cross(Eigen::Vector3d::UnitX());
  if (upright != nullptr) *upright = steep;
  return axis;
}

MagHeading ComputeMagHeading(const Eigen::Vector3d& up_body, const Eigen::Vector3d& field_uT,
                             const MagneticReference& reference, const MagHeadingOptions& options) {
  MagHeading out;
  const double up_norm = up_body.norm();
  if (!up_body.allFinite() || !field_uT.allFinite() || !(up_norm > 1e-9) ||
      !std::isfinite(reference.declination_deg)) {
    return out;
  }
  const Eigen::Vector3d u = up_body / up_norm;
  const double vertical_uT = field_uT.dot(u);  // up component (negative where the dip is down)
  const Eigen::Vector3d horizontal = field_uT - vertical_uT * u;
  const double horizontal_uT = horizontal.norm();
  out.magnitude_uT = field_uT.norm();
  out.dip_deg = geo::RadToDeg(std::atan2(-vertical_uT, horizontal_uT));
  out.magnitude_ok = !reference.field_uT || std::abs(out.magnitude_uT - *reference.field_uT) <=
                                                options.magnitude_tolerance * *reference.field_uT;
  out.dip_ok =
      !reference.dip_deg || std::abs(out.dip_deg - *reference.dip_deg) <= options.dip_tolerance_deg;
  if (!(horizontal_uT >= options.min_horizontal_uT) || !(horizontal_uT > 1e-9)) return out;

  const Eigen::Vector3d east = field_uT.cross(u).normalized();
  const Eigen::Vector3d north = u.cross(east);
  const Eigen::Vector3d axis = HeadingAxis(u, options, &out.used_upright_axis);
  const double ae = axis.dot(east), an = axis.dot(north);
  // x vertical and top edge vertical: impossible, guard. hypot is never below
  // the larger component, so it is only needed when both are tiny.
  if (std::max(std::abs(ae), std::abs(an)) < 1e-6 && std::hypot(ae, an) < 1e-6) return out;
  const double magnetic = std::atan2(ae, an);
  const double two_pi = 2.0 * geo::kPi;
  auto wrap = [&](double a) {
    if (!(std::abs(a) < two_pi)) a = std::fmod(a, two_pi);  // else fmod would return a
    if (a < 0.0) a += two_pi;
    return a >= two_pi ? 0.0 : a;
  };
  out.magnetic_heading_rad = wrap(magnetic);
  out.heading_rad = wrap(magnetic + geo::DegToRad(reference.declination_deg));
  out.valid = true;
  return out;
}

}  // namespace seamnav::core::calib
