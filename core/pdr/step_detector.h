// Step detection after the paper's eq. (2).
//
// The vertical acceleration is band-passed (windowed-sinc FIR designed for
// the internal grid rate); each monotone half-cycle between two
// confirmed extrema whose duration lies in [min_half_cycle_s, max_half_cycle_s]
// (0.1-0.5 s) and whose peak-to-valley swing lies in (thr_min, thr_max)
// counts half a step.
//
// "Vertical" is either the phone's Z axis (the paper's mode: phone held flat)
// or, by default, the acceleration projected on the estimated gravity
// direction, so a phone in a pocket, a bag or a swinging hand still counts.
//
// Jittered input at any rate is first averaged onto a uniform grid
// (grid_rate_hz, or the input rate when that is lower), so the filter's
// frequency response is the designed one whatever the phone delivers.
//
// The walk is seen from its first sample (beyond the paper). The filter needs
// half its span of samples before and after the one it centres on; before the
// first sample of the stream (or the first after a gap) there is nothing, and
// a filter that waited to be full would miss the steps of the first half
// span (with the 16 samples that tell the input rate, about 1.8 s: the first
// waypoint of a short walk). So the detector keeps the samples that tell the
// rate and, on the grid, the first half span, and then starts the filter as
// if the walker had stood before the start at their mean vertical
// acceleration: the band-pass removes that constant exactly (zero DC gain),
// so the first output, centred on the first sample, is the swing of the real
// samples alone, and it comes no later than it would have anyway.
//
// Not thread-safe; one instance per session. Memory is bounded by the filter length.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/pdr/gravity.h"
#include "core/samples.h"
#include "core/signal/fir.h"
#include "core/status.h"

namespace seamnav::core::pdr {

enum class VerticalAxis {
  kGravityProjected,  // default: works in any carrying position
  kPhoneZ,            // the paper: phone held flat, screen up
};

struct StepDetectorOptions {
  VerticalAxis axis = VerticalAxis::kGravityProjected;
  // The paper names 1-5 Hz for a step rate of 1-3 steps/s. Its upper half
  // passes the gait's second harmonic, which splits every step in two when
  // the phone is not held flat (measured on the Oxford walks: 37% mean count
  // error at 1-5 Hz with a 1 s filter, 1.5% at 1-3 Hz with 3 s). The band
  // therefore ends at the fastest step rate the paper names, and the filter is
  // long enough (Blackman, 3 s) for that edge to be sharp.
  double band_low_hz = 1.0;
  double band_high_hz = 3.0;
  double filter_span_s = 3.0;  // FIR length in seconds (taps = span * rate, odd); delay = span / 2
  double grid_rate_hz = 50.0;  // internal uniform rate (the paper's 50 Hz)
  double min_half_cycle_s = 0.1;
  double max_half_cycle_s = 0.5;
  double thr_min_mps2 = 0.5;   // eq. (2) lower bound of the peak-to-valley swing
  double thr_max_mps2 = 30.0;  // eq. (2) upper bound (rejects knocks and drops)
  // An extremum is confirmed once the signal has moved back from it by this
  // share of thr_min: suppresses the ripple that splits a half-cycle in two.
  double reversal_fraction = 0.5;
  // ... or this share of the running mean swing, whichever is larger, so the
  // ripple of a vigorous gait does not count while a gentle one still does.
  double adaptive_reversal_fraction = 0.3;
  double initial_swing_mps2 = 2.0;
  double gravity_time_constant_s = 1.0;
  // Larger gaps between samples restart the filter instead of bridging them.
  double max_gap_s = 0.5;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(axis, band_low_hz, band_high_hz, filter_span_s, grid_rate_hz, min_half_cycle_s,
       max_half_cycle_s, thr_min_mps2, thr_max_mps2, reversal_fraction, adaptive_reversal_fraction,
       initial_swing_mps2, gravity_time_constant_s, max_gap_s);
  }
};

struct StepEvent {
  int64_t t_ns = 0;        // time of the extremum that completed the step (input time base)
  int64_t step_index = 0;  // 1-based count of whole steps
};

class StepDetector {
 public:
  // Options must be valid (see Create for a checked constructor).
  explicit StepDetector(const StepDetectorOptions& options = {});
  static StatusOr<StepDetector> Create(const StepDetectorOptions& options);

  // Feeds one accelerometer sample. Calls on_step(const StepEvent&) for each
  // completed step. Samples older than the previous one are dropped.
  template <typename OnStep>
  void Add(const AccelSample& s, OnStep&& on_step);

  // Whole steps so far (half steps / 2, rounded down).
  int64_t step_count() const { return half_steps_ / 2; }
  int64_t half_steps() const { return half_steps_; }
  int64_t dropped_samples() const { return dropped_; }
  // The band-pass filter's group delay, ns (0 until the input rate is known):
  // a step is reported at least this long after its extremum.
  int64_t delay_ns() const { return delay_ns_; }
  const GravityEstimator& gravity() const { return gravity_; }
  const StepDetectorOptions& options() const { return options_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.StepDetector");
    ar(gravity_, resampler_, fir_, grid_period_ns_, delay_ns_, configured_, last_t_ns_,
       probe_count_, probe_t_ns_, probe_v_, lead_, direction_, cand_value_, cand_t_ns_,
       have_last_extremum_, last_ext_value_, last_ext_t_ns_, half_steps_, dropped_, min_half_ns_,
       max_half_ns_, reversal_mps2_, swing_ema_mps2_, last_accept_t_ns_);
    if constexpr (Ar::kLoading) {
      // Add indexes the probe arrays by the count until the rate is known,
      // and the lead is held only before a run's filter starts, up to its
      // half span.
      const size_t half_span = fir_.taps().empty() ? 0 : static_cast<size_t>(fir_.group_delay());
      ar.Check((configured_ || (probe_count_ >= 0 && probe_count_ < kProbeSamples)) &&
                   (lead_.empty() || (configured_ && fir_.seen() == 0 && lead_.size() < half_span)),
               "StepDetector probe samples and lead");
    }
  }

 private:
  template <typename OnStep>
  void OnGridSample(int64_t t_ns, double v, bool restarted, OnStep& on_step);
  template <typename OnStep>
  void OnFiltered(int64_t t_ns, double y, OnStep& on_step);
  void ConfigureFor(double rate_hz);

  StepDetectorOptions options_;
  GravityEstimator gravity_;
  signal::AveragingResampler resampler_;
  signal::StreamingFir fir_;
  int64_t grid_period_ns_ = 0;
  int64_t delay_ns_ = 0;

  // Rate discovery: the grid runs at min(grid_rate_hz, input rate).
  bool configured_ = false;
  int64_t last_t_ns_ = 0;
  int64_t probe_count_ = 0;
  // The samples that tell the input rate, fed to the grid once it is set.
  static constexpr int kProbeSamples = 16;
  std::array<int64_t, kProbeSamples> probe_t_ns_{};
  std::array<double, kProbeSamples> probe_v_{};
  // The first grid samples of a run (up to the filter's group delay), held
  // until their mean can stand for the time before the run.
  std::vector<double> lead_;

  // Extremum tracking on the filtered signal.
  int direction_ = 0;  // +1 rising (tracking a max), -1 falling (tracking a min), 0 unknown
  double cand_value_ = 0.0;
  int64_t cand_t_ns_ = 0;
  bool have_last_extremum_ = false;
  double last_ext_value_ = 0.0;
  int64_t last_ext_t_ns_ = 0;
  int64_t half_steps_ = 0;
  int64_t dropped_ = 0;
  int64_t min_half_ns_ = 0;
  int64_t max_half_ns_ = 0;
  double reversal_mps2_ = 0.0;
  double swing_ema_mps2_ = 0.0;
  int64_t last_accept_t_ns_ = 0;
};

// ---- implementation of the templates ----

template <typename OnStep>
void StepDetector::Add(const AccelSample& s, OnStep&& on_step) {
  if (probe_count_ > 0 && s.t_ns < last_t_ns_) {
    ++dropped_;
    return;
  }
  gravity_.Add(s);
  double v;
  if (options_.axis == VerticalAxis::kPhoneZ) {
    v = s.accel_mps2.z();
  } else {
    v = s.accel_mps2.dot(gravity_.up_unit());
  }
  if (!configured_) {
    // Measure the input rate over the first 16 samples before designing.
    last_t_ns_ = s.t_ns;
    probe_t_ns_[static_cast<size_t>(probe_count_)] = s.t_ns;
    probe_v_[static_cast<size_t>(probe_count_)] = v;
    ++probe_count_;
    if (probe_count_ < kProbeSamples) return;
    const double span_s = static_cast<double>(s.t_ns - probe_t_ns_[0]) * 1e-9;
    const double rate_hz = span_s > 0 ? (probe_count_ - 1) / span_s : options_.grid_rate_hz;
    ConfigureFor(rate_hz);
    // The samples that told the rate, this one included, start the grid.
    for (size_t i = 0; i < kProbeSamples; ++i) {
      resampler_.Add(probe_t_ns_[i], probe_v_[i], [&](int64_t t, double x, bool restarted) {
        OnGridSample(t, x, restarted, on_step);
      });
    }
    return;
  }
  last_t_ns_ = s.t_ns;
  ++probe_count_;
  resampler_.Add(s.t_ns, v, [&](int64_t t, double x, bool restarted) {
    OnGridSample(t, x, restarted, on_step);
  });
}

template <typename OnStep>
void StepDetector::OnGridSample(int64_t t_ns, double v, bool restarted, OnStep& on_step) {
  if (restarted) {
    fir_.Reset();
    direction_ = 0;
    have_last_extremum_ = false;
    half_steps_ -= half_steps_ % 2;  // a half step before the gap ends no step after it
    lead_.clear();
  }
  const auto half_span = static_cast<size_t>(fir_.group_delay());
  if (half_span > 0 && fir_.seen() == 0) {
    // The run's first half span waits for its mean (see the header).
    if (lead_.capacity() < half_span) lead_.reserve(half_span);
    lead_.push_back(v);
    if (lead_.size() < half_span) return;
    double sum = 0.0;
    for (double x : lead_) sum += x;
    const double before = sum / static_cast<double>(lead_.size());
    for (size_t i = 0; i < half_span; ++i) fir_.Process(before);
    // Filled to one short of its length: the next sample's output is the
    // first one, centred on the run's first sample.
    for (double x : lead_) fir_.Process(x);
    std::vector<double>().swap(lead_);  // a gap's restart is rare: hold nothing until then
    return;
  }
  const double y = fir_.Process(v);
  if (!fir_.primed()) return;
  OnFiltered(t_ns - delay_ns_, y, on_step);
}

template <typename OnStep>
void StepDetector::OnFiltered(int64_t t_ns, double y, OnStep& on_step) {
  auto confirm = [&](double value, int64_t t) {
    if (have_last_extremum_) {
      const int64_t dur = t - last_ext_t_ns_;
      const double swing = std::abs(value - last_ext_value_);
      if (dur >= min_half_ns_ && dur <= max_half_ns_ && swing > options_.thr_min_mps2 &&
          swing < options_.thr_max_mps2) {
        ++half_steps_;
        swing_ema_mps2_ += 0.2 * (swing - swing_ema_mps2_);
        last_accept_t_ns_ = t;
        if (half_steps_ % 2 == 0) on_step(StepEvent{t, half_steps_ / 2});
      }
    }
    have_last_extremum_ = true;
    last_ext_value_ = value;
    last_ext_t_ns_ = t;
  };
  if (direction_ == 0) {
    direction_ = 1;
    cand_value_ = y;
    cand_t_ns_ = t_ns;
    // Start by looking for whichever extremum comes first.
    last_ext_value_ = y;
    return;
  }
  // After a pause in stepping (or a burst of handling that lifted the running
  // swing), the adaptive threshold falls back to its initial value, so it can
  // never lock the detector out of a gentler gait.
  if (t_ns - last_accept_t_ns_ > 2 * max_half_ns_ &&
      swing_ema_mps2_ > options_.initial_swing_mps2) {
    swing_ema_mps2_ = options_.initial_swing_mps2;
  }
  const double reversal =
      std::max(reversal_mps2_, options_.adaptive_reversal_fraction * swing_ema_mps2_);
  if (direction_ > 0) {
    if (y >= cand_value_) {
      cand_value_ = y;
      cand_t_ns_ = t_ns;
    } else if (cand_value_ - y >= reversal) {
      confirm(cand_value_, cand_t_ns_);
      direction_ = -1;
      cand_value_ = y;
      cand_t_ns_ = t_ns;
    }
  } else {
    if (y <= cand_value_) {
      cand_value_ = y;
      cand_t_ns_ = t_ns;
    } else if (y - cand_value_ >= reversal) {
      confirm(cand_value_, cand_t_ns_);
      direction_ = 1;
      cand_value_ = y;
      cand_t_ns_ = t_ns;
    }
  }
}

}  // namespace seamnav::core::pdr
