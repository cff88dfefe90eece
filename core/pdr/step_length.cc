#include "core/pdr/step_length.h"

#include <algorithm>
#include <cmath>

namespace seamnav::core::pdr {
namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

Status StepLengthOptions::Validate() const {
  if (!Finite(min_length_m) || !Finite(max_length_m) || !Finite(default_length_m) ||
      !(min_length_m > 0.0) || !(min_length_m <= default_length_m) ||
      !(default_length_m <= max_length_m)) {
    return InvalidArgument(
        "StepLengthOptions: need 0 < min_length_m <= default_length_m <= max_length_m");
  }
  if (!Finite(default_relative_sigma) || !(default_relative_sigma > 0.0)) {
    return InvalidArgument("StepLengthOptions: default_relative_sigma must be > 0");
  }
  if (!Finite(segment_min_distance_m) || !(segment_min_distance_m > 0.0)) {
    return InvalidArgument("StepLengthOptions: segment_min_distance_m must be > 0");
  }
  if (!Finite(segment_max_duration_s) || !(segment_max_duration_s > 0.0)) {
    return InvalidArgument("StepLengthOptions: segment_max_duration_s must be > 0");
  }
  if (min_segment_steps < 1) {
    return InvalidArgument("StepLengthOptions: min_segment_steps must be >= 1");
  }
  if (!Finite(max_mid_deviation_fraction) || !(max_mid_deviation_fraction > 0.0) ||
      max_mid_deviation_fraction > 1.0) {
    return InvalidArgument("StepLengthOptions: max_mid_deviation_fraction must be in (0, 1]");
  }
  if (!Finite(max_fix_gap_s) || !(max_fix_gap_s > 0.0)) {
    return InvalidArgument("StepLengthOptions: max_fix_gap_s must be > 0");
  }
  if (!Finite(min_calibration_distance_m) || min_calibration_distance_m < 0.0) {
    return InvalidArgument("StepLengthOptions: min_calibration_distance_m must be >= 0");
  }
  if (!Finite(prior_segment_spread) || !(prior_segment_spread > 0.0) ||
      !Finite(prior_segment_count) || !(prior_segment_count > 0.0)) {
    return InvalidArgument("StepLengthOptions: prior_segment_spread and _count must be > 0");
  }
  if (!Finite(zero_confidence_relative_sigma) || !(zero_confidence_relative_sigma > 0.0)) {
    return InvalidArgument("StepLengthOptions: zero_confidence_relative_sigma must be > 0");
  }
  return Status::Ok();
}

StepLengthEstimator::StepLengthEstimator(const StepLengthOptions& options) : options_(options) {}

StatusOr<StepLengthEstimator> StepLengthEstimator::Create(const StepLengthOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return StepLengthEstimator(options);
}

void StepLengthEstimator::OnStep(int64_t t_ns) {
  step_t_ns_[static_cast<size_t>(total_steps_ % kStepRing)] = t_ns;
  ++total_steps_;
}

int64_t StepLengthEstimator::StepsUpTo(int64_t t_ns) const {
  // Steps are in time order: walk back from the newest while they are later.
  int64_t n = total_steps_;
  const int64_t oldest = std::max<int64_t>(0, total_steps_ - kStepRing);
  while (n > oldest && step_t_ns_[static_cast<size_t>((n - 1) % kStepRing)] > t_ns) --n;
  return n;
}

void StepLengthEstimator::Anchor(const Fix& f) {
  has_anchor_ = true;
  anchor_ = f;
  has_mid_ = false;
}

void StepLengthEstimator::OnGoodGnss(int64_t t_ns, double east_m, double north_m) {
  if (!Finite(east_m) || !Finite(north_m) || (has_last_fix_ && t_ns <= last_fix_t_ns_)) {
    ++invalid_count_;
    return;
  }
  const bool gap =
      has_last_fix_ && static_cast<double>(t_ns - last_fix_t_ns_) * 1e-9 > options_.max_fix_gap_s;
  has_last_fix_ = true;
  last_fix_t_ns_ = t_ns;
  const Fix f{t_ns, east_m, north_m, StepsUpTo(t_ns)};
  if (!has_anchor_ || gap) {
    if (has_anchor_ && f.steps > anchor_.steps) ++dropped_segments_;
    Anchor(f);
    return;
  }
  if (f.steps <= anchor_.steps) {  // not walking: the anchor follows the latest fix
    Anchor(f);
    return;
  }
  const double chord_m = std::hypot(east_m - anchor_.east_m, north_m - anchor_.north_m);
  if (!has_mid_ && chord_m >= 0.5 * options_.segment_min_distance_m) {
    has_mid_ = true;
    mid_ = f;
  }
  if (chord_m >= options_.segment_min_distance_m) {
    CloseSegment(f, chord_m);
    Anchor(f);
    return;
  }
  if (static_cast<double>(t_ns - anchor_.t_ns) * 1e-9 > options_.segment_max_duration_s) {
    ++dropped_segments_;
    Anchor(f);
  }
}

void StepLengthEstimator::CloseSegment(const Fix& end, double chord_m) {
  const int64_t steps = end.steps - anchor_.steps;
  const double length_m = chord_m / static_cast<double>(steps);
  bool straight = false;
  if (has_mid_) {
    const double ax = end.east_m - anchor_.east_m, ay = end.north_m - anchor_.north_m;
    const double mx = mid_.east_m - anchor_.east_m, my = mid_.north_m - anchor_.north_m;
    const double deviation_m = std::abs(ax * my - ay * mx) / chord_m;
    straight = deviation_m <= options_.max_mid_deviation_fraction * chord_m;
  }
  if (steps < options_.min_segment_steps || length_m < options_.min_length_m ||
      length_m > options_.max_length_m || !straight) {
    ++rejected_segments_;
    return;
  }
  sum_distance_m_ += chord_m;
  sum_steps_ += static_cast<double>(steps);
  sum_len_m_ += length_m;
  sum_len2_m2_ += length_m * length_m;
  ++accepted_segments_;
}

void StepLengthEstimator::OnGnssLost() {
  if (has_anchor_ && total_steps_ > anchor_.steps) ++dropped_segments_;
  has_anchor_ = false;
  has_mid_ = false;
}

void StepLengthEstimator::SetLearned(double length_m, double confidence) {
  if (!Finite(length_m) || !Finite(confidence)) {
    ++invalid_count_;
    return;
  }
  learned_ = true;
  prior_length_m_ = std::clamp(length_m, options_.min_length_m, options_.max_length_m);
  prior_relative_sigma_ =
      (1.0 - std::clamp(confidence, 0.0, 0.99)) * options_.zero_confidence_relative_sigma;
}

StepLengthEstimator::Estimate StepLengthEstimator::Combined() const {
  const double prior_m = learned_ ? prior_length_m_ : options_.default_length_m;
  const double prior_rs = learned_ ? prior_relative_sigma_ : options_.default_relative_sigma;
  if (accepted_segments_ == 0) return {prior_m, prior_rs};

  const double n = static_cast<double>(accepted_segments_);
  const double gnss_m = sum_distance_m_ / sum_steps_;  // Table II: distance / steps
  // Spread of the per-segment lengths about the estimate, relative, pooled
  // with the prior spread.
  const double ss_m2 =
      std::max(0.0, sum_len2_m2_ - 2.0 * gnss_m * sum_len_m_ + n * gnss_m * gnss_m);
  const double n0 = options_.prior_segment_count;
  const double s0 = options_.prior_segment_spread;
  const double spread2 = (n0 * s0 * s0 + ss_m2 / (gnss_m * gnss_m)) / (n0 + n - 1.0);
  const double gnss_rs = std::sqrt(spread2 / n);

  const double w_prior = 1.0 / ((prior_rs * prior_m) * (prior_rs * prior_m));
  const double w_gnss = 1.0 / ((gnss_rs * gnss_m) * (gnss_rs * gnss_m));
  const double length_m = (w_prior * prior_m + w_gnss * gnss_m) / (w_prior + w_gnss);
  const double sigma_m = 1.0 / std::sqrt(w_prior + w_gnss);
  return {length_m, sigma_m / length_m};
}

double StepLengthEstimator::step_length_m() const {
  return std::clamp(Combined().length_m, options_.min_length_m, options_.max_length_m);
}

double StepLengthEstimator::relative_sigma() const { return Combined().relative_sigma; }

double StepLengthEstimator::confidence() const {
  return std::clamp(1.0 - relative_sigma() / options_.zero_confidence_relative_sigma, 0.0, 1.0);
}

bool StepLengthEstimator::calibrated() const {
  return learned_ || sum_distance_m_ >= options_.min_calibration_distance_m;
}

}  // namespace seamnav::core::pdr
