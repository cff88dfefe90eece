// Step length for eq. (1), after Zeng et al. 2018, section III.B.3 and
// Table II: step length = distance walked under good GNSS / steps counted over
// the same span; carried indoors. Before any GNSS segment: the prior, a
// constant default or a value learned in a previous session.
//
// GNSS calibration. The good fixes (in a local east/north frame, metres) are
// cut into segments of segment_steps steps: a segment starts at an anchor fix
// and closes at the first fix by which segment_steps steps have been taken.
// Its distance is the STRAIGHT-LINE chord between the two fixes. So:
//  - GNSS jitter is never summed as distance: standing still no segment
//    closes, and after stationary_reanchor_s without a step the anchor follows
//    the latest fix.
//  - Closing on steps, not on the noisy chord reaching a length, avoids a
//    selection bias (the first fix whose noise pushes it over would be chosen).
//  - Consecutive segments share their end fixes, so along-track fix noise
//    cancels (telescopes) over a run of accepted segments.
//  - Across-track noise lengthens each chord by about sigma^2 / L (sigma: fix
//    noise per axis, L: chord): 1% for sigma = 2.5 m, L = 28 m. It is removed
//    with sigma^2 estimated from the across-track deviation of the half-way
//    fixes (variance 1.5 sigma^2 for white noise; over all closed segments,
//    each capped at the straightness tolerance so corners do not inflate it).
// A closed segment is accepted when its length chord / steps lies within
// [min_length_m, max_length_m] and it is straight: the fix where half of the
// steps were taken lies within max_mid_deviation_fraction * |line| of the
// line through the fixes just after the anchor and just before the end (a
// chord across a corner under-measures the path). Only these interior fixes
// enter the test, so that accepting or rejecting never selects on the noise
// of the chord's own end fixes (a tolerance relative to the chord, for one,
// favours chords lengthened by noise: +1..4% at sigma = 2.5..4 m). A segment
// is committed only once the next one has closed (or the chain ends: GNSS
// lost, a gap, the walker stops): its direction, again from interior fixes,
// must agree with both neighbours' (accepted or not) within
// max_segment_turn_rad, which catches corners near a segment end that the
// half-way fix cannot show. The estimate is the ratio of sums over accepted
// segments (Table II's distance / steps). Each corner costs about three
// segments, so corner-dense paths (legs shorter than ~90 m) calibrate slowly
// (low confidence) rather than with a bias: in simulation |bias| < 1% on
// squares with 60-150 m legs at sigma = 1.5-4 m. Steps are counted by time:
// only steps timestamped up to a fix count towards it (a ring of the last 64
// step times covers GNSS latency).
//
// Uncertainty and confidence. relative_sigma() is the 1-sigma uncertainty of
// step_length_m() as a fraction of it. From GNSS:
//   rel_sigma^2 = R s^2 / D^2 + pace_relative_spread^2 / N
// with D the corrected distance, N accepted segments in R runs (a run: a chain
// of accepted segments sharing end fixes, whose along-track noise telescopes to
// that of one segment), s^2 the per-segment distance residual variance
// (chord - length * steps) pooled with a prior (prior_segment_residual_m
// weighted as prior_segment_count segments), and pace_relative_spread the
// walker's genuine segment-to-segment variability, which does not telescope.
// It is combined by inverse variance with the prior: a learned value
// (SetLearned) or the constant default (default_relative_sigma).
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
  // Steps per calibration segment: 40 steps are about 28-32 m, long against
  // GNSS noise (across-track bias sigma^2/L, per-segment noise sigma*sqrt(2)/L),
  // short enough to fit between corners.
  int segment_steps = 40;
  // No step for this long since the anchor: the walker stands, and the anchor
  // moves to the latest fix (ending the chain), s. Short pauses and fast GNSS
  // (several fixes per step) keep the chain.
  double stationary_reanchor_s = 3.0;
  // A segment not closed within this time is dropped (dawdling, fidgeting), s.
  double segment_max_duration_s = 120.0;
  // Straightness test, see above. 0.2 rejects a bend of more than ~45 deg at
  // the middle of the segment (path/chord > 1.08), and ~10% of straight
  // segments at sigma = 2.5 m (in simulation: straight-walk bias < 0.1%;
  // +0.9% at sigma = 4 m, where the noise estimate is winsorised too hard).
  double max_mid_deviation_fraction = 0.2;
  // Neighbouring segments whose directions differ by more than this are both
  // rejected: one of them holds a corner the straightness test could not see
  // (near its end). rad; 30 deg is ~3x the direction noise of two 28 m
  // segments at sigma = 2.5 m.
  double max_segment_turn_rad = 0.5235987755982988;
  // Two good fixes further apart than this: the span is broken (as OnGnssLost), s.
  double max_fix_gap_s = 5.0;
  // GNSS distance of accepted segments after which calibrated() is true, m.
  double min_calibration_distance_m = 50.0;
  // Prior on the per-segment distance residual (about sqrt(2) x a 2.8 m fix
  // noise), m, and its weight in segments.
  double prior_segment_residual_m = 4.0;
  double prior_segment_count = 2.0;
  // Genuine segment-to-segment variability of the walker's step length.
  double pace_relative_spread = 0.03;
  // relative_sigma() at which confidence() reaches 0.
  double zero_confidence_relative_sigma = 0.10;
  // Before any calibration (no GNSS span, nothing learned) the length
  // follows the cadence: the walk ratio, step length / step rate, is nearly
  // constant for a person over their range of comfortable speeds (Sekiya &
  // Nagasaki, Gait & Posture 1998: ~0.0064 m per step/min in young adults;
  // Rota et al., Gait & Posture 2011), so a slow visitor at 1.5 steps/s makes
  // ~0.59 m steps and a commuter at 2.0 steps/s ~0.78 m. 0.0065 gives 0.70 m
  // at 1.8 steps/s, the constant default's cadence. 0: the constant default.
  double walk_ratio_m_per_spm = 0.0065;
  // Cadences the walk ratio is applied over, steps/s (outside: clamped).
  double min_model_cadence_hz = 1.2;
  double max_model_cadence_hz = 2.4;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(default_length_m, min_length_m, max_length_m, default_relative_sigma, segment_steps,
       stationary_reanchor_s, segment_max_duration_s, max_mid_deviation_fraction,
       max_segment_turn_rad, max_fix_gap_s, min_calibration_distance_m, prior_segment_residual_m,
       prior_segment_count, pace_relative_spread, zero_confidence_relative_sigma,
       walk_ratio_m_per_spm, min_model_cadence_hz, max_model_cadence_hz);
  }
};

class StepLengthEstimator {
 public:
  // Precondition: options.Validate().ok() (use Create() to check).
  explicit StepLengthEstimator(const StepLengthOptions& options = {});
  static StatusOr<StepLengthEstimator> Create(const StepLengthOptions& options);

  // One step detected at t_ns (device clock, ns).
  void OnStep(int64_t t_ns);
  // Steps detected at or before t_ns, counted from the first (the last
  // kStepRing of them are told apart by time; older ones all count).
  int64_t StepsUpTo(int64_t t_ns) const;
  // A fix judged good (HDOP, satellites, walking-reach gate) at t_ns, in a local
  // east/north frame, m. Non-finite positions are ignored and counted.
  void OnGoodGnss(int64_t t_ns, double east_m, double north_m);
  // GNSS stopped being good: the open segment is dropped (its steps too), the
  // last closed one is judged without a successor.
  void OnGnssLost();

  // The step length to use, m, within [min_length_m, max_length_m].
  double step_length_m() const;
  // The same at the walker's present cadence (steps/s; <= 0: unknown): the
  // walk-ratio model while nothing is calibrated, else step_length_m().
  double step_length_at_cadence_m(double step_hz) const;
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

  // GNSS-only statistics of this session: accepted distance (noise-bias
  // corrected), steps, and the estimated fix noise per axis.
  double gnss_distance_m() const { return CorrectedDistance(); }
  double gnss_noise_sigma_m() const;
  int64_t runs() const { return runs_; }
  double gnss_steps() const { return sum_steps_; }
  int64_t accepted_segments() const { return accepted_segments_; }
  int64_t rejected_segments() const { return rejected_segments_; }
  int64_t dropped_segments() const { return dropped_segments_; }
  int64_t invalid_count() const { return invalid_count_; }
  int64_t total_steps() const { return total_steps_; }

  const StepLengthOptions& options() const { return options_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.StepLengthEstimator");
    ar(step_t_ns_, total_steps_, has_anchor_, anchor_, has_first_, first_, has_mid_, mid_,
       has_latest_, latest_, last_fix_t_ns_, has_last_fix_, has_pending_, pending_, has_committed_,
       last_committed_end_t_ns_, sum_distance_m_, sum_steps_, sum_c2_m2_, sum_cn_m_, sum_n2_,
       sum_inv_chord_, sum_mid_dev2_m2_, closed_segments_, accepted_segments_, runs_,
       rejected_segments_, dropped_segments_, invalid_count_, learned_, prior_length_m_,
       prior_relative_sigma_);
    ar.Check(total_steps_ >= 0, "StepLengthEstimator step count");  // indexes the ring
  }

 private:
  struct Fix {
    int64_t t_ns = 0;
    double east_m = 0.0;
    double north_m = 0.0;
    int64_t steps = 0;  // steps up to t_ns
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(t_ns, east_m, north_m, steps);
    }
  };
  struct Estimate {
    double length_m;
    double relative_sigma;
  };

  // A closed segment that passed its own tests, awaiting its successor.
  struct Segment {
    int64_t start_t_ns = 0;
    int64_t end_t_ns = 0;
    double chord_m = 0.0;
    double steps = 0.0;
    double direction_rad = 0.0;
    bool passes_own_tests = false;  // length bounds and straightness
    bool agrees_with_prev = true;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(start_t_ns, end_t_ns, chord_m, steps, direction_rad, passes_own_tests, agrees_with_prev);
    }
  };

  // Starts a segment at f. The chain of segments sharing end fixes continues
  // only when f is the end of the segment just closed (chain = true).
  void Anchor(const Fix& f, bool chain = false);
  void CloseSegment(const Fix& end);
  // Judges the pending segment without a successor.
  void FinalizePending();
  void Commit(const Segment& s);
  // Accepted distance with the across-track noise bias removed, m.
  double CorrectedDistance() const;
  Estimate Combined() const;

  StepLengthOptions options_;

  // Recent step times, ring buffer.
  static constexpr int kStepRing = 64;
  std::array<int64_t, kStepRing> step_t_ns_{};
  int64_t total_steps_ = 0;

  bool has_anchor_ = false;
  Fix anchor_;
  // Fixes of the open segment for the straightness test: the first after the
  // anchor, the half-way one, and the latest.
  bool has_first_ = false;
  Fix first_;
  bool has_mid_ = false;
  Fix mid_;
  bool has_latest_ = false;
  Fix latest_;
  int64_t last_fix_t_ns_ = 0;
  bool has_last_fix_ = false;

  bool has_pending_ = false;
  Segment pending_;
  bool has_committed_ = false;
  int64_t last_committed_end_t_ns_ = 0;

  // Accepted segments: chords c, steps n.
  double sum_distance_m_ = 0.0;   // sum c
  double sum_steps_ = 0.0;        // sum n
  double sum_c2_m2_ = 0.0;        // sum c^2
  double sum_cn_m_ = 0.0;         // sum c n
  double sum_n2_ = 0.0;           // sum n^2
  double sum_inv_chord_ = 0.0;    // sum 1/c
  double sum_mid_dev2_m2_ = 0.0;  // squared half-way deviations, winsorised
  int64_t closed_segments_ = 0;   // within the length bounds
  int64_t accepted_segments_ = 0;
  int64_t runs_ = 0;
  int64_t rejected_segments_ = 0;
  int64_t dropped_segments_ = 0;
  int64_t invalid_count_ = 0;

  bool learned_ = false;
  double prior_length_m_ = 0.0;
  double prior_relative_sigma_ = 0.0;
};

}  // namespace seamnav::core::pdr
