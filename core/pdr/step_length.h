// Step length for eq. (1), after Zeng et al. 2018, section III.B.3 and
// Table II: step length = distance walked under good GNSS / steps counted over
// the same span; carried indoors. Before any GNSS segment: the prior, a
// constant default or a value learned in a previous session.
//
// GNSS calibration. The good fixes (in a local east/north frame, metres) are
// cut into segments: a segment starts at an anchor fix and closes at the first
// fix whose STRAIGHT-LINE distance from the anchor reaches
// segment_min_distance_m. Using chords of tens of metres (not the sum of
// 1-second hops) keeps GNSS jitter out of the distance: standing still, the
// jitter never reaches a chord, and while no step is taken the anchor simply
// follows the latest fix. The noise left is a bias of about sigma^2 / L^2 on
// the length (sigma: fix noise, L: chord), 0.6% for sigma = 2 m, L = 25 m.
// A closed segment is accepted when it has at least min_segment_steps steps,
// its length distance / steps lies within [min_length_m, max_length_m], and it
// is straight: the fix where the walker was half-way is within
// max_mid_deviation_fraction * L of the chord (a chord across a corner
// under-measures the path). The estimate is the ratio of the sums over
// accepted segments (Table II's distance / steps). Steps are counted by time:
// only steps timestamped up to a fix count towards it (a short ring of recent
// step times covers a GNSS latency of up to ~64 steps).
//
// Uncertainty and confidence. relative_sigma() is the 1-sigma uncertainty of
// step_length_m() as a fraction of it. From GNSS it is the standard error of
// the mean of the per-segment lengths, s / sqrt(N), with the per-segment
// relative spread s pooled with a prior (prior_segment_spread weighted as
// prior_segment_count segments) so one or two lucky segments do not claim
// precision. It is combined by inverse variance with the prior: a learned
// value (SetLearned) or the constant default (default_relative_sigma).
//   confidence() = clamp(1 - relative_sigma() / zero_confidence_relative_sigma, 0, 1)
// i.e. with the default 0.10: confidence 0 = uncertain by 10% or more,
// 0.9 = uncertain by 1%, 1 = exact. SetLearned() inverts the same map.
//
// Calls must come in time order (steps and fixes interleaved as they
// happened); a fix not after the previous one is ignored and counted.
// Thread safety: not thread-safe; one instance per walker.
#pragma once

#include <array>
#include <cstdint>

#include "core/status.h"

namespace seamnav::core::pdr {

struct StepLengthOptions {
  // Constant used until calibrated, m, and the bounds of any estimate.
  double default_length_m = 0.7;
  double min_length_m = 0.3;
  double max_length_m = 1.2;
  // Uncertainty of the default as a fraction of it (adult step lengths spread
  // about +-20% around 0.7 m).
  double default_relative_sigma = 0.2;
  // Chord that closes a calibration segment, m: long against GNSS noise
  // (bias sigma^2/L^2), short enough to fit between corners.
  double segment_min_distance_m = 25.0;
  // A segment not closed within this time is dropped (dawdling, circling), s.
  double segment_max_duration_s = 120.0;
  // Fewer steps than this in a closed segment: rejected (detector missing steps).
  int min_segment_steps = 10;
  // Straightness test, see above. 0.2 rejects a bend of more than ~45 deg at
  // the middle of the chord (path/chord > 1.08).
  double max_mid_deviation_fraction = 0.2;
  // Two good fixes further apart than this: the span is broken (as OnGnssLost), s.
  double max_fix_gap_s = 5.0;
  // GNSS distance of accepted segments after which calibrated() is true, m.
  double min_calibration_distance_m = 50.0;
  // Prior on the per-segment relative spread and its weight in segments.
  double prior_segment_spread = 0.10;
  double prior_segment_count = 2.0;
  // relative_sigma() at which confidence() reaches 0.
  double zero_confidence_relative_sigma = 0.10;

  Status Validate() const;
};

class StepLengthEstimator {
 public:
  // Precondition: options.Validate().ok() (use Create() to check).
  explicit StepLengthEstimator(const StepLengthOptions& options = {});
  static StatusOr<StepLengthEstimator> Create(const StepLengthOptions& options);

  // One step detected at t_ns (device clock, ns).
  void OnStep(int64_t t_ns);
  // A fix judged good (HDOP, satellites, walking-reach gate) at t_ns, in a local
  // east/north frame, m. Non-finite positions are ignored and counted.
  void OnGoodGnss(int64_t t_ns, double east_m, double north_m);
  // GNSS stopped being good: the open segment is dropped (its steps too).
  void OnGnssLost();

  // The step length to use, m, within [min_length_m, max_length_m].
  double step_length_m() const;
  // See the header comment: in [0, 1].
  double confidence() const;
  // 1-sigma uncertainty of step_length_m(), fraction of it.
  double relative_sigma() const;
  // True once min_calibration_distance_m of GNSS segments are accepted, or a
  // learned value was set.
  bool calibrated() const;

  // A value carried from a previous session: becomes the prior (replacing the
  // default) that this session's GNSS segments refine. length_m is clamped to
  // the bounds, confidence to [0, 0.99]. Non-finite input is ignored.
  void SetLearned(double length_m, double confidence);

  // GNSS-only statistics of this session.
  double gnss_distance_m() const { return sum_distance_m_; }
  double gnss_steps() const { return sum_steps_; }
  int64_t accepted_segments() const { return accepted_segments_; }
  int64_t rejected_segments() const { return rejected_segments_; }
  int64_t dropped_segments() const { return dropped_segments_; }
  int64_t invalid_count() const { return invalid_count_; }
  int64_t total_steps() const { return total_steps_; }

  const StepLengthOptions& options() const { return options_; }

 private:
  struct Fix {
    int64_t t_ns = 0;
    double east_m = 0.0;
    double north_m = 0.0;
    int64_t steps = 0;  // steps up to t_ns
  };
  struct Estimate {
    double length_m;
    double relative_sigma;
  };

  int64_t StepsUpTo(int64_t t_ns) const;
  void Anchor(const Fix& f);
  void CloseSegment(const Fix& end, double chord_m);
  Estimate Combined() const;

  StepLengthOptions options_;

  // Recent step times, ring buffer.
  static constexpr int kStepRing = 64;
  std::array<int64_t, kStepRing> step_t_ns_{};
  int64_t total_steps_ = 0;

  bool has_anchor_ = false;
  Fix anchor_;
  bool has_mid_ = false;
  Fix mid_;
  int64_t last_fix_t_ns_ = 0;
  bool has_last_fix_ = false;

  // Accepted segments.
  double sum_distance_m_ = 0.0;
  double sum_steps_ = 0.0;
  double sum_len_m_ = 0.0;    // sum of per-segment lengths
  double sum_len2_m2_ = 0.0;  // and of their squares
  int64_t accepted_segments_ = 0;
  int64_t rejected_segments_ = 0;
  int64_t dropped_segments_ = 0;
  int64_t invalid_count_ = 0;

  bool learned_ = false;
  double prior_length_m_ = 0.0;
  double prior_relative_sigma_ = 0.0;
};

}  // namespace seamnav::core::pdr
