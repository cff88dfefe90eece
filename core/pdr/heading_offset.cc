#include "core/pdr/heading_offset.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace seamnav::core::pdr {

void HeadingOffsetEstimator::Reset(std::optional<double> prior_rad, double sigma_rad) {
  sum_sin_ = sum_cos_ = info_ = n_ = 0.0;
  count_ = 0;
  if (prior_rad && std::isfinite(*prior_rad) && std::isfinite(sigma_rad) && sigma_rad > 0) {
    const double w = 1.0 / (sigma_rad * sigma_rad);
    sum_sin_ = w * std::sin(*prior_rad);
    sum_cos_ = w * std::cos(*prior_rad);
    info_ = w;
    n_ = 1.0;
  }
}

bool HeadingOffsetEstimator::Add(double z_rad, double sigma_rad) {
  if (!std::isfinite(z_rad) || !std::isfinite(sigma_rad) || sigma_rad <= 0) return false;
  const double w = 1.0 / (sigma_rad * sigma_rad);
  sum_sin_ += w * std::sin(z_rad);
  sum_cos_ += w * std::cos(z_rad);
  info_ += w;
  n_ += 1.0;
  ++count_;
  return true;
}

void HeadingOffsetEstimator::Predict(double q_rad2) {
  if (!(q_rad2 > 0) || !std::isfinite(q_rad2) || info_ <= 0) return;
  const double f = 1.0 / (1.0 + q_rad2 * info_);
  sum_sin_ *= f;
  sum_cos_ *= f;
  info_ *= f;
  n_ *= f;
}

double HeadingOffsetEstimator::offset_rad() const {
  if (info_ <= 0) return 0.0;
  return std::atan2(sum_sin_, sum_cos_);
}

double HeadingOffsetEstimator::sigma_rad() const {
  if (info_ <= 0) return std::numeric_limits<double>::infinity();
  double var = 1.0 / info_;
  // The scatter of the evidence about its mean against what its sigmas promise.
  const double r = std::clamp(std::hypot(sum_sin_, sum_cos_) / info_, 1e-9, 1.0);
  const double scatter = -2.0 * std::log(r);
  const double expected = n_ / info_;
  if (n_ > 1.5 && expected > 0 && scatter > expected) var *= scatter / expected;
  return std::sqrt(var);
}

}  // namespace seamnav::core::pdr
