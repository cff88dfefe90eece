#include "core/pdr/gravity.h"

#include <algorithm>
#include <cmath>

namespace seamnav::core::pdr {

void GravityEstimator::Add(const AccelSample& s) {
  if (count_ == 0) {
    g_mps2_ = s.accel_mps2;
  } else {
    const int64_t dt_ns = s.t_ns - last_t_ns_;
    if (dt_ns != alpha_dt_ns_) {
      const double dt_s = std::clamp(static_cast<double>(dt_ns) * 1e-9, 0.0, 1.0);
      alpha_ = 1.0 - std::exp(-dt_s / tau_s_);
      alpha_dt_ns_ = dt_ns;
    }
    g_mps2_ += alpha_ * (s.accel_mps2 - g_mps2_);
  }
  last_t_ns_ = s.t_ns;
  ++count_;
  UpdateUp();
}

void GravityEstimator::UpdateUp() {
  const double n = g_mps2_.norm();
  up_unit_ = n > 1e-6 ? Eigen::Vector3d(g_mps2_ / n) : Eigen::Vector3d::UnitZ();
}

}  // namespace seamnav::core::pdr
