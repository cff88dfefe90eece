#include "core/pdr/step_length.h"

#include <algorithm>
#include <cmath>

#include "core/geo/wgs84.h"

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
  if (!Finite(walk_ratio_m_per_spm) || walk_ratio_m_per_spm < 0.0 || walk_ratio_m_per_spm > 0.02) {
    return InvalidArgument("StepLengthOptions: walk_ratio_m_per_spm must be in [0, 0.02]");
  }
  if (!Finite(min_model_cadence_hz) || !Finite(max_model_cadence_hz) ||
      !(min_model_cadence_hz > 0.0) || !(min_model_cadence_hz <= max_model_cadence_hz)) {
    return InvalidArgument(
        "StepLengthOptions: need 0 < min_model_cadence_hz <= max_model_cadence_hz");
  }
  if (!Finite(default_relative_sigma) || !(default_relative_sigma > 0.0)) {
    return InvalidArgument("StepLengthOptions: default_relative_sigma must be > 0");
  }
  if (segment_steps < 2) {
    return InvalidArgument("StepLengthOptions: segment_steps must be >= 2");
  }
  if (!Finite(stationary_reanchor_s) || stationary_reanchor_s < 0.0) {
    return InvalidArgument("StepLengthOptions: stationary_reanchor_s must be >= 0");
  }
  if (!Finite(segment_max_duration_s) || !(segment_max_duration_s > 0.0)) {
    return InvalidArgument("StepLengthOptions: segment_max_duration_s must be > 0");
  }
  if (!Finite(max_mid_deviation_fraction) || !(max_mid_deviation_fraction > 0.0) ||
      max_mid_deviation_fraction > 1.0) {
    return InvalidArgument("StepLengthOptions: max_mid_deviation_fraction must be in (0, 1]");
  }
  if (!Finite(max_segment_turn_rad) || !(max_segment_turn_rad > 0.0)) {
    return InvalidArgument("StepLengthOptions: max_segment_turn_rad must be > 0");
  }
  if (!Finite(max_fix_gap_s) || !(max_fix_gap_s > 0.0)) {
    return InvalidArgument("StepLengthOptions: max_fix_gap_s must be > 0");
  }
  if (!Finite(min_calibration_distance_m) || min_calibration_distance_m < 0.0) {
    return InvalidArgument("StepLengthOptions: min_calibration_distance_m must be >= 0");
  }
  if (!Finite(prior_segment_residual_m) || !(prior_segment_residual_m > 0.0) ||
      !Finite(prior_segment_count) || !(prior_segment_count > 0.0)) {
    return InvalidArgument("StepLengthOptions: prior_segment_residual_m and _count must be > 0");
  }
  if (!Finite(pace_relative_spread) || pace_relative_spread < 0.0) {
    return InvalidArgument("StepLengthOptions: pace_relative_spread must be >= 0");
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

void StepLengthEstimator::Anchor(const Fix& f, bool chain) {
  if (!chain) FinalizePending();
  has_anchor_ = true;
  anchor_ = f;
  has_first_ = has_mid_ = has_latest_ = false;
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
  const int64_t steps = f.steps - anchor_.steps;
  if (steps <= 0) {
    // Standing: the anchor follows the latest fix. Within a short pause (or
    // between fast fixes) the segment keeps its anchor and its chain.
    if (static_cast<double>(t_ns - anchor_.t_ns) * 1e-9 > options_.stationary_reanchor_s) {
      Anchor(f);
    }
    return;
  }
  if (steps >= options_.segment_steps) {
    CloseSegment(f);
    return;
  }
  if (!has_first_) {
    has_first_ = true;
    first_ = f;
  }
  if (!has_mid_ && 2 * steps >= options_.segment_steps) {
    has_mid_ = true;
    mid_ = f;
  }
  has_latest_ = true;
  latest_ = f;
  if (static_cast<double>(t_ns - anchor_.t_ns) * 1e-9 > options_.segment_max_duration_s) {
    ++dropped_segments_;
    Anchor(f);
  }
}

namespace {

// Distance of p from the line through a and b (|b - a| > 0), m.
double LineDistance(double ae, double an, double be, double bn, double pe, double pn) {
  const double ux = be - ae, uy = bn - an;
  return std::abs(ux * (pn - an) - uy * (pe - ae)) / std::hypot(ux, uy);
}

// (-pi, pi]
}  // namespace

void StepLengthEstimator::CloseSegment(const Fix& end) {
  const double steps = static_cast<double>(end.steps - anchor_.steps);
  const double ce = end.east_m - anchor_.east_m, cn = end.north_m - anchor_.north_m;
  const double chord_m = std::hypot(ce, cn);
  const double length_m = chord_m / steps;
  // Only interior fixes judge the segment: a tolerance or a direction taken
  // from the chord's own end fixes would select on their noise.
  const double ie = latest_.east_m - first_.east_m, in = latest_.north_m - first_.north_m;
  const double interior_m = std::hypot(ie, in);
  const bool interior = has_first_ && has_mid_ && has_latest_ && first_.t_ns < mid_.t_ns &&
                        mid_.t_ns < latest_.t_ns && interior_m > 0.5 * chord_m;
  // Direction clockwise from north; sparse fixes: the chord's.
  const double direction_rad = interior ? std::atan2(ie, in) : std::atan2(ce, cn);
  bool straight = false;
  if (has_mid_ && length_m >= options_.min_length_m && length_m <= options_.max_length_m) {
    double deviation_m = 0.0;
    double tol_m = 0.0;
    if (interior) {
      tol_m = options_.max_mid_deviation_fraction * interior_m;
      deviation_m = LineDistance(first_.east_m, first_.north_m, latest_.east_m, latest_.north_m,
                                 mid_.east_m, mid_.north_m);
    } else {
      tol_m = options_.max_mid_deviation_fraction * chord_m;
      deviation_m = LineDistance(anchor_.east_m, anchor_.north_m, end.east_m, end.north_m,
                                 mid_.east_m, mid_.north_m);
    }
    straight = deviation_m <= tol_m;
    const double capped_m = std::min(deviation_m, tol_m);
    sum_mid_dev2_m2_ += capped_m * capped_m;
    ++closed_segments_;
  }
  if (!straight) ++rejected_segments_;  // also: length out of bounds
  Segment seg{anchor_.t_ns, end.t_ns, chord_m, steps, direction_rad, straight, true};
  if (has_pending_) {
    const bool turn = std::abs(geo::WrapPi(seg.direction_rad - pending_.direction_rad)) >
                      options_.max_segment_turn_rad;
    if (pending_.passes_own_tests) {
      if (!turn && pending_.agrees_with_prev) {
        Commit(pending_);
      } else {
        ++rejected_segments_;
      }
    }
    seg.agrees_with_prev = !turn;
  }
  pending_ = seg;
  has_pending_ = true;
  Anchor(end, /*chain=*/true);
}

void StepLengthEstimator::FinalizePending() {
  if (!has_pending_) return;
  has_pending_ = false;
  if (!pending_.passes_own_tests) return;  // counted when it closed
  if (pending_.agrees_with_prev) {
    Commit(pending_);
  } else {
    ++rejected_segments_;
  }
}

void StepLengthEstimator::Commit(const Segment& s) {
  if (!has_committed_ || s.start_t_ns != last_committed_end_t_ns_) ++runs_;
  has_committed_ = true;
  last_committed_end_t_ns_ = s.end_t_ns;
  sum_distance_m_ += s.chord_m;
  sum_steps_ += s.steps;
  sum_c2_m2_ += s.chord_m * s.chord_m;
  sum_cn_m_ += s.chord_m * s.steps;
  sum_n2_ += s.steps * s.steps;
  sum_inv_chord_ += 1.0 / s.chord_m;
  ++accepted_segments_;
}

double StepLengthEstimator::gnss_noise_sigma_m() const {
  if (closed_segments_ == 0) return 0.0;
  return std::sqrt(sum_mid_dev2_m2_ / (1.5 * static_cast<double>(closed_segments_)));
}

double StepLengthEstimator::CorrectedDistance() const {
  const double sigma2 = gnss_noise_sigma_m() * gnss_noise_sigma_m();
  const double d = sum_distance_m_ - sigma2 * sum_inv_chord_;
  return d > 0.0 ? d : sum_distance_m_;
}

void StepLengthEstimator::OnGnssLost() {
  if (has_anchor_ && total_steps_ > anchor_.steps) ++dropped_segments_;
  FinalizePending();
  has_anchor_ = false;
  has_first_ = has_mid_ = has_latest_ = false;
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
  const double d_m = CorrectedDistance();
  const double gnss_m = d_m / sum_steps_;  // Table II: distance / steps
  // Per-segment distance residuals about the raw ratio, pooled with the prior.
  const double raw_m = sum_distance_m_ / sum_steps_;
  const double ss_m2 =
      std::max(0.0, sum_c2_m2_ - 2.0 * raw_m * sum_cn_m_ + raw_m * raw_m * sum_n2_);
  const double n0 = options_.prior_segment_count;
  const double r0 = options_.prior_segment_residual_m;
  const double s2_m2 = (n0 * r0 * r0 + ss_m2) / (n0 + n - 1.0);
  const double p = options_.pace_relative_spread;
  const double gnss_rs = std::sqrt(static_cast<double>(runs_) * s2_m2 / (d_m * d_m) + p * p / n);

  const double w_prior = 1.0 / ((prior_rs * prior_m) * (prior_rs * prior_m));
  const double w_gnss = 1.0 / ((gnss_rs * gnss_m) * (gnss_rs * gnss_m));
  const double length_m = (w_prior * prior_m + w_gnss * gnss_m) / (w_prior + w_gnss);
  const double sigma_m = 1.0 / std::sqrt(w_prior + w_gnss);
  return {length_m, sigma_m / length_m};
}

double StepLengthEstimator::step_length_m() const {
  return std::clamp(Combined().length_m, options_.min_length_m, options_.max_length_m);
}

double StepLengthEstimator::step_length_at_cadence_m(double step_hz) const {
  if (calibrated() || options_.walk_ratio_m_per_spm <= 0 || !(step_hz > 0) ||
      !std::isfinite(step_hz)) {
    return step_length_m();
  }
  const double f =
      std::clamp(step_hz, options_.min_model_cadence_hz, options_.max_model_cadence_hz);
  return std::clamp(options_.walk_ratio_m_per_spm * 60.0 * f, options_.min_length_m,
                    options_.max_length_m);
}

double StepLengthEstimator::relative_sigma() const { return Combined().relative_sigma; }

double StepLengthEstimator::confidence() const {
  return std::clamp(1.0 - relative_sigma() / options_.zero_confidence_relative_sigma, 0.0, 1.0);
}

bool StepLengthEstimator::calibrated() const {
  return learned_ || sum_distance_m_ >= options_.min_calibration_distance_m;
}

}  // namespace seamnav::core::pdr
