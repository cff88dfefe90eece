#include "core/pdr/gravity.h"

#include <algorithm>
#include <cmath>

namespace seamnav::core::pdr {

void GravityEstimator::Add(const AccelSample& s) {
  if (count_ == 0) {
    g_mps2_ = s.accel_mps2;
  } else {
    const double dt_s = std::clamp(static_cast<double>(s.t_ns - last_t_ns_) * 1e-9, 0.0, 1.0);
    const double alpha = 1.0 - std::exp(-dt_s / tau_s_);
    g_mps2_ += alpha * (s.accel_mps2 - g_mps2_);
  }
  last_t_ns_ = s.t_ns;
  ++count_;
}

Eigen::Vector3d GravityEstimator::up_unit() const {
  const double n = g_mps2_.norm();
  if (!(n > 1e-6)) return Eigen::Vector3d::UnitZ();
  return g_mps2_ / n;
}

}  // namespace seamnav::core::pdr
