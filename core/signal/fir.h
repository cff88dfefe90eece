// FIR design (windowed sinc) and streaming application, plus an averaging
// resampler that puts jittered phone samples on a uniform grid.
//
// Phones deliver 50-400 Hz with jitter, so filters are designed for the rate
// actually in use (never a hard-coded 50 Hz) and applied on a uniform grid.
#pragma once

#include <cstdint>
#include <vector>

#include "core/status.h"

namespace seamnav::core::signal {

enum class Window { kRectangular, kHamming, kBlackman };

// Window value w[n] for n in [0, length).
double WindowValue(Window window, int n, int length);

struct BandPassDesign {
  double sample_rate_hz = 50.0;
  double low_hz = 1.0;   // lower -6 dB edge
  double high_hz = 5.0;  // upper -6 dB edge
  int taps = 101;        // odd: linear phase with an integer delay of (taps-1)/2
  Window window = Window::kBlackman;

  Status Validate() const;
};

// Linear-phase band-pass as the difference of two windowed-sinc low-passes,
// each normalised to unit DC gain, so the DC response is exactly zero (the
// gravity component of an accelerometer signal is removed completely).
StatusOr<std::vector<double>> DesignBandPass(const BandPassDesign& design);

// Windowed-sinc low-pass with unit DC gain; cutoff at -6 dB.
StatusOr<std::vector<double>> DesignLowPass(double sample_rate_hz, double cutoff_hz, int taps,
                                            Window window);

// |H(f)| of a FIR at frequency f for a given sample rate.
double MagnitudeResponse(const std::vector<double>& taps, double freq_hz, double sample_rate_hz);

// Streaming FIR: one input, one output, bounded memory. Each output is the
// sum over the window in time order, oldest sample first (starting from 0.0),
// as a direct dot product would add it; but instead of one dot product per
// sample, whose additions all wait for each other, every output still open
// (the next taps() ones) keeps its running sum and each sample adds its term
// to all of them: independent additions the processor overlaps, with each
// sum's terms in the same order, so the same result to the bit. Missing
// samples before the start count as zero, as a zero-filled window would
// (adding +-0 to a sum that started at 0.0 leaves it unchanged).
class StreamingFir {
 public:
  StreamingFir() = default;
  explicit StreamingFir(std::vector<double> taps);

  // Filters one sample. The output is delayed by group_delay() samples.
  double Process(double x);
  void Reset();
  int group_delay() const { return static_cast<int>(forward_.size() - 1) / 2; }
  bool primed() const { return seen_ >= forward_.size(); }
  size_t seen() const { return seen_; }
  // As designed: taps()[j] weighs the sample j before the output's last.
  const std::vector<double>& taps() const { return forward_; }

  // The filter's state for a snapshot (core/state_archive.h): the taps as
  // designed, the open sums and the position.
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("signal.StreamingFir");
    ar(forward_, sums_, pos_, seen_);
    if constexpr (Ar::kLoading) {
      ar.Check(sums_.size() == forward_.size() && (pos_ < forward_.size() || pos_ == 0),
               "StreamingFir sums and position");
    }
  }

 private:
  std::vector<double>
      forward_;  // as designed: forward_[j] weighs the sample j before the output's last
  // Running sums of the outputs still open: the output of sample m is at
  // m % taps, and sample n adds forward_[j] * x to the output of sample n + j.
  std::vector<double> sums_;
  size_t pos_ = 0;  // seen_ % taps: where the current sample's output is
  size_t seen_ = 0;
};

// Resamples a jittered stream onto a uniform grid of period_ns by averaging
// the samples that fall into each output interval (a box anti-alias filter
// when decimating) and holding/interpolating across empty intervals.
// Gaps longer than max_gap_ns restart the grid instead of inventing data.
class AveragingResampler {
 public:
  AveragingResampler(int64_t period_ns, int64_t max_gap_ns)
      : period_ns_(period_ns), max_gap_ns_(max_gap_ns) {}

  // Feeds one sample; calls emit(t_ns, value, restarted) for every completed
  // grid point. `restarted` is true on the first point after a gap.
  template <typename Emit>
  void Add(int64_t t_ns, double value, Emit&& emit);

  int64_t period_ns() const { return period_ns_; }

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("signal.AveragingResampler");
    ar(period_ns_, max_gap_ns_, started_, restarted_, bin_end_ns_, last_t_ns_, sum_, count_,
       last_value_);
    ar.Check(period_ns_ > 0, "AveragingResampler period");
  }

 private:
  int64_t period_ns_;
  int64_t max_gap_ns_;
  bool started_ = false;
  bool restarted_ = true;
  int64_t bin_end_ns_ = 0;  // end of the interval being filled
  int64_t last_t_ns_ = 0;
  double sum_ = 0.0;
  int count_ = 0;
  double last_value_ = 0.0;
};

template <typename Emit>
void AveragingResampler::Add(int64_t t_ns, double value, Emit&& emit) {
  if (started_ && t_ns < last_t_ns_) return;  // out of order: dropped
  if (!started_ || t_ns - last_t_ns_ > max_gap_ns_) {
    started_ = true;
    restarted_ = true;
    bin_end_ns_ = t_ns + period_ns_;
    sum_ = value;
    count_ = 1;
    last_value_ = value;
    last_t_ns_ = t_ns;
    return;
  }
  while (t_ns >= bin_end_ns_) {
    // Close the current interval. An empty one (input slower than the grid)
    // interpolates between the last value and this sample.
    double out;
    if (count_ > 0) {
      out = sum_ / count_;
    } else {
      const double span = static_cast<double>(t_ns - last_t_ns_);
      const double frac =
          span > 0 ? static_cast<double>(bin_end_ns_ - period_ns_ / 2 - last_t_ns_) / span : 1.0;
      out = last_value_ + (value - last_value_) * (frac < 0 ? 0 : (frac > 1 ? 1 : frac));
    }
    emit(bin_end_ns_ - period_ns_ / 2, out, restarted_);
    restarted_ = false;
    bin_end_ns_ += period_ns_;
    sum_ = 0.0;
    count_ = 0;
  }
  sum_ += value;
  ++count_;
  last_value_ = value;
  last_t_ns_ = t_ns;
}

}  // namespace seamnav::core::signal
