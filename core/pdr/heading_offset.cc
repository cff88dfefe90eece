#include "core/pdr/heading_offset.h"

#include <algorithm>
#include <cmath>

#include <limits>
#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {

void HeadingOffsetEstimator::Reset(std::optional<double> prior_rad, double sigma_rad,
                                   double evidence_floor_rad) {
  floor_rad_ =
      std::isfinite(evidence_floor_rad) && evidence_floor_rad > 0 ? evidence_floor_rad : 0.0;
  sum_sin_ = sum_cos_ = info_ = n_ = 0.0;
  prior_rad_ = prior_info_ = 0.0;
  count_ = 0;
  if (prior_rad && std::isfinite(*prior_rad) && std::isfinite(sigma_rad) && sigma_rad > 0) {
    prior_rad_ = *prior_rad;
    prior_info_ = 1.0 / (sigma_rad * sigma_rad);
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

void HeadingOffsetEstimator::TurnEvidence(double delta_rad, bool with_prior) {
  if (!std::isfinite(delta_rad)) return;
  if (with_prior && prior_info_ > 0.0) prior_rad_ = geo::WrapPi(prior_rad_ + delta_rad);
  const double c = std::cos(delta_rad), s = std::sin(delta_rad);
  const double x = sum_cos_ * c - sum_sin_ * s;
  sum_sin_ = sum_sin_ * c + sum_cos_ * s;
  sum_cos_ = x;
}

void HeadingOffsetEstimator::Predict(double q_rad2) {
  if (!(q_rad2 > 0) || !std::isfinite(q_rad2)) return;
  if (prior_info_ > 0) prior_info_ /= 1.0 + q_rad2 * prior_info_;
  if (info_ > 0) {
    const double f = 1.0 / (1.0 + q_rad2 * info_);
    sum_sin_ *= f;
    sum_cos_ *= f;
    info_ *= f;
    n_ *= f;
  }
}

double HeadingOffsetEstimator::EvidenceInfo() const {
  if (info_ <= 0) return 0.0;
  return floor_rad_ > 0 ? std::min(info_, 1.0 / (floor_rad_ * floor_rad_)) : info_;
}

double HeadingOffsetEstimator::offset_rad() const {
  if (!known()) return 0.0;
  double s = prior_info_ * std::sin(prior_rad_), c = prior_info_ * std::cos(prior_rad_);
  if (info_ > 0) {
    const double m = std::atan2(sum_sin_, sum_cos_);
    const double ie = EvidenceInfo();
    s += ie * std::sin(m);
    c += ie * std::cos(m);
  }
  return std::atan2(s, c);
}

std::optional<double> HeadingOffsetEstimator::evidence_rad() const {
  if (!(info_ > 0.0)) return std::nullopt;
  return std::atan2(sum_sin_, sum_cos_);
}

double HeadingOffsetEstimator::ScatteredEvidenceInfo() const {
  double ie = EvidenceInfo();
  if (info_ > 0 && n_ > 1.5) {
    // The scatter of the evidence about its mean against what its sigmas promise.
    const double r = std::clamp(std::hypot(sum_sin_, sum_cos_) / info_, 1e-9, 1.0);
    const double scatter = -2.0 * std::log(r);
    const double expected = n_ / info_;
    if (expected > 0 && scatter > expected) ie *= expected / scatter;
  }
  return ie;
}

double HeadingOffsetEstimator::sigma_rad() const {
  if (!known()) return std::numeric_limits<double>::infinity();
  return std::sqrt(1.0 / (prior_info_ + ScatteredEvidenceInfo()));
}

double HeadingOffsetEstimator::evidence_sigma_rad() const {
  const double ie = ScatteredEvidenceInfo();
  return ie > 0 ? std::sqrt(1.0 / ie) : std::numeric_limits<double>::infinity();
}

}  // namespace seamnav::core::pdr
