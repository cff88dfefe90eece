#include "core/filter/heading_kf.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "core/geo/wgs84.h"

namespace seamnav::core::filter {
namespace {

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

Status HeadingKfOptions::Validate() const {
  if (!Finite(random_walk_rad2_per_s) || random_walk_rad2_per_s < 0.0) {
    return InvalidArgument("HeadingKfOptions: random_walk_rad2_per_s must be >= 0");
  }
  if (!Finite(turn_variance_rad2_per_rad) || turn_variance_rad2_per_rad < 0.0) {
    return InvalidArgument("HeadingKfOptions: turn_variance_rad2_per_rad must be >= 0");
  }
  if (!Finite(min_variance_rad2) || min_variance_rad2 <= 0.0) {
    return InvalidArgument("HeadingKfOptions: min_variance_rad2 must be > 0");
  }
  if (!Finite(max_variance_rad2) || max_variance_rad2 <= min_variance_rad2) {
    return InvalidArgument("HeadingKfOptions: max_variance_rad2 must be > min_variance_rad2");
  }
  if (max_update_time_offset_ns < 0) {
    return InvalidArgument("HeadingKfOptions: max_update_time_offset_ns must be >= 0");
  }
  return Status::Ok();
}

HeadingKf::HeadingKf(const HeadingKfOptions& options) : options_(options) {}

StatusOr<HeadingKf> HeadingKf::Create(const HeadingKfOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return HeadingKf(options);
}

double HeadingKf::ClampVariance(double variance_rad2) const {
  return std::clamp(variance_rad2, options_.min_variance_rad2, options_.max_variance_rad2);
}

Status HeadingKf::Initialise(int64_t t_ns, double heading_rad, double variance_rad2) {
  if (!Finite(heading_rad)) return InvalidArgument("HeadingKf::Initialise: non-finite heading");
  if (!Finite(variance_rad2) || variance_rad2 <= 0.0) {
    return InvalidArgument("HeadingKf::Initialise: variance must be finite and > 0");
  }
  initialised_ = true;
  t_ns_ = t_ns;
  heading_rad_ = WrapTwoPi(heading_rad);
  variance_rad2_ = ClampVariance(variance_rad2);
  consecutive_gated_ = 0;
  return Status::Ok();
}

void HeadingKf::Clear() {
  initialised_ = false;
  consecutive_gated_ = 0;
}

Status HeadingKf::Predict(int64_t t_ns, double heading_increment_rad) {
  if (!initialised_) return FailedPrecondition("HeadingKf::Predict before Initialise");
  if (t_ns < t_ns_) return OutOfRange("HeadingKf::Predict: time before the filter's");
  if (!Finite(heading_increment_rad)) {
    return InvalidArgument("HeadingKf::Predict: non-finite heading increment");
  }
  const double dt_s = ElapsedSeconds(t_ns_, t_ns);
  // Eq. (15) with F = G = 1.
  const double heading_rad = WrapTwoPi(heading_rad_ + heading_increment_rad);
  const double variance_rad2 =
      variance_rad2_ + options_.random_walk_rad2_per_s * dt_s +
      options_.turn_variance_rad2_per_rad * std::abs(heading_increment_rad);
  if (!Finite(heading_rad) || !Finite(variance_rad2)) {
    // Unreachable with validated input and options; kept as the contract says.
    ++reset_count_;
    return {StatusCode::kNumerical, "HeadingKf::Predict: non-finite result, state kept"};
  }
  t_ns_ = t_ns;
  heading_rad_ = heading_rad;
  variance_rad2_ = ClampVariance(variance_rad2);
  ++predict_count_;
  return Status::Ok();
}

UpdateResult HeadingKf::Reject(UpdateReason reason, double mahalanobis_sq) {
  ++rejected_count_;
  UpdateResult r;
  r.outcome = UpdateOutcome::kRejected;
  r.reason = reason;
  r.mahalanobis_sq = mahalanobis_sq;
  return r;
}

UpdateResult HeadingKf::Update(const ScalarMeasurement& magnetic_heading) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!initialised_) return Reject(UpdateReason::kNotInitialised, nan);
  if (UpdateReason bad = ValidateScalar(magnetic_heading); bad != UpdateReason::kNone) {
    return Reject(bad, nan);
  }
  if (!TimesWithin(magnetic_heading.t_ns, t_ns_, options_.max_update_time_offset_ns)) {
    return Reject(UpdateReason::kTimeMismatch, nan);
  }

  // Eq. (17), H = 1, innovation wrapped to (-pi, pi].
  const double innovation_rad = geo::WrapPi(magnetic_heading.value - heading_rad_);
  const double s_rad2 = variance_rad2_ + magnetic_heading.variance;
  const double mahalanobis_sq = innovation_rad * innovation_rad / s_rad2;
  if (!(s_rad2 > 0.0) || !Finite(mahalanobis_sq)) {
    ++reset_count_;
    UpdateResult r = Reject(UpdateReason::kNonFiniteResult, mahalanobis_sq);
    r.filter_reset = true;
    return r;
  }
  if (mahalanobis_sq > magnetic_heading.gate_chi2) {
    ++gated_count_;
    ++consecutive_gated_;
    UpdateResult r;
    r.outcome = UpdateOutcome::kGated;
    r.reason = UpdateReason::kMahalanobisGate;
    r.mahalanobis_sq = mahalanobis_sq;
    return r;
  }
  const double gain = variance_rad2_ / s_rad2;
  const double heading_rad = WrapTwoPi(heading_rad_ + gain * innovation_rad);
  // Joseph form, scalar: (1 - K)^2 P + K^2 R (= (1 - K) P in exact arithmetic).
  const double one_minus_gain = 1.0 - gain;
  const double variance_rad2 =
      one_minus_gain * one_minus_gain * variance_rad2_ + gain * gain * magnetic_heading.variance;
  if (!Finite(heading_rad) || !Finite(variance_rad2)) {
    ++reset_count_;
    UpdateResult r = Reject(UpdateReason::kNonFiniteResult, mahalanobis_sq);
    r.filter_reset = true;
    return r;
  }
  heading_rad_ = heading_rad;
  variance_rad2_ = ClampVariance(variance_rad2);
  ++applied_count_;
  consecutive_gated_ = 0;
  UpdateResult r;
  r.outcome = UpdateOutcome::kApplied;
  r.reason = UpdateReason::kNone;
  r.mahalanobis_sq = mahalanobis_sq;
  return r;
}

double HeadingKf::sigma_rad() const { return std::sqrt(variance_rad2_); }

ScalarMeasurement HeadingKf::AsMeasurement(double gate_chi2) const {
  ScalarMeasurement m;
  m.t_ns = t_ns_;
  m.value = heading_rad_;
  m.variance = variance_rad2_;
  m.gate_chi2 = gate_chi2;
  return m;
}

}  // namespace seamnav::core::filter
