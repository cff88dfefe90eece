#include "core/pdr/dead_reckoning.h"

#include <cmath>

namespace seamnav::core::pdr {

void DeadReckoning::Reset(double east_m, double north_m) {
  if (!std::isfinite(east_m) || !std::isfinite(north_m)) {
    ++rejected_count_;
    return;
  }
  east_m_ = east_m;
  north_m_ = north_m;
  distance_m_ = 0.0;
  step_count_ = 0;
}

void DeadReckoning::Step(double length_m, double heading_rad) {
  if (!std::isfinite(length_m) || length_m < 0.0 || !std::isfinite(heading_rad)) {
    ++rejected_count_;
    return;
  }
  east_m_ += length_m * std::sin(heading_rad);  // eq. (1)
  north_m_ += length_m * std::cos(heading_rad);
  distance_m_ += length_m;
  ++step_count_;
}

void DeadReckoning::RotateAbout(double east_m, double north_m, double angle_rad, double scale) {
  if (!std::isfinite(east_m) || !std::isfinite(north_m) || !std::isfinite(angle_rad) ||
      !std::isfinite(scale)) {
    ++rejected_count_;
    return;
  }
  // Clockwise by angle_rad: a heading h becomes h + angle_rad.
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  const double de = east_m_ - east_m, dn = north_m_ - north_m;
  east_m_ = east_m + scale * (c * de + s * dn);
  north_m_ = north_m + scale * (-s * de + c * dn);
}

}  // namespace seamnav::core::pdr
