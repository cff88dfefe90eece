#include "core/pdr/step_detector.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace seamnav::core::pdr {

Status StepDetectorOptions::Validate() const {
  auto bad = [](const char* field, const std::string& limit, double v) {
    return InvalidArgument(std::string(field) + " must be " + limit + ", got " + std::to_string(v));
  };
  if (!(band_low_hz > 0)) return bad("band_low_hz", "> 0", band_low_hz);
  if (!(band_high_hz > band_low_hz)) return bad("band_high_hz", "> band_low_hz", band_high_hz);
  if (!(grid_rate_hz >= 4 * band_high_hz) || grid_rate_hz > 1000) {
    return bad("grid_rate_hz", "in [4 * band_high_hz, 1000]", grid_rate_hz);
  }
  if (!(filter_span_s >= 0.2 && filter_span_s <= 10)) return bad("filter_span_s", "in [0.2, 10]", filter_span_s);
  if (!(min_half_cycle_s > 0)) return bad("min_half_cycle_s", "> 0", min_half_cycle_s);
  if (!(max_half_cycle_s > min_half_cycle_s)) return bad("max_half_cycle_s", "> min_half_cycle_s", max_half_cycle_s);
  if (!(thr_min_mps2 > 0)) return bad("thr_min_mps2", "> 0", thr_min_mps2);
  if (!(thr_max_mps2 > thr_min_mps2)) return bad("thr_max_mps2", "> thr_min_mps2", thr_max_mps2);
  if (!(reversal_fraction > 0 && reversal_fraction <= 1)) return bad("reversal_fraction", "in (0, 1]", reversal_fraction);
  if (!(adaptive_reversal_fraction >= 0 && adaptive_reversal_fraction < 1)) {
    return bad("adaptive_reversal_fraction", "in [0, 1)", adaptive_reversal_fraction);
  }
  if (!(initial_swing_mps2 >= 0)) return bad("initial_swing_mps2", ">= 0", initial_swing_mps2);
  if (!(gravity_time_constant_s > 0)) return bad("gravity_time_constant_s", "> 0", gravity_time_constant_s);
  if (!(max_gap_s > 0)) return bad("max_gap_s", "> 0", max_gap_s);
  return Status::Ok();
}

StepDetector::StepDetector(const StepDetectorOptions& options)
    : options_(options),
      gravity_(options.gravity_time_constant_s),
      resampler_(static_cast<int64_t>(1e9 / options.grid_rate_hz),
                 static_cast<int64_t>(options.max_gap_s * 1e9)) {
  min_half_ns_ = static_cast<int64_t>(options_.min_half_cycle_s * 1e9);
  max_half_ns_ = static_cast<int64_t>(options_.max_half_cycle_s * 1e9);
  reversal_mps2_ = options_.reversal_fraction * options_.thr_min_mps2;
  swing_ema_mps2_ = options_.initial_swing_mps2;
}

StatusOr<StepDetector> StepDetector::Create(const StepDetectorOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return StepDetector(options);
}

void StepDetector::ConfigureFor(double input_rate_hz) {
  // The grid never runs faster than the input (no invented samples) and never
  // slower than needed to represent the band (4x its upper edge).
  double rate = options_.grid_rate_hz;
  if (std::isfinite(input_rate_hz) && input_rate_hz < rate) {
    rate = std::max(input_rate_hz, 4.0 * options_.band_high_hz);
  }
  grid_period_ns_ = static_cast<int64_t>(std::llround(1e9 / rate));
  resampler_ = signal::AveragingResampler(grid_period_ns_,
                                          static_cast<int64_t>(options_.max_gap_s * 1e9));
  int taps = static_cast<int>(std::lround(options_.filter_span_s * rate));
  if (taps % 2 == 0) ++taps;
  taps = std::max(taps, 3);
  signal::BandPassDesign design;
  design.sample_rate_hz = 1e9 / static_cast<double>(grid_period_ns_);
  design.low_hz = options_.band_low_hz;
  design.high_hz = options_.band_high_hz;
  design.taps = taps;
  auto h = signal::DesignBandPass(design);
  // Options were validated, so the design cannot fail; fall back to a pass-through if it did.
  fir_ = h.ok() ? signal::StreamingFir(std::move(h).value()) : signal::StreamingFir({1.0});
  delay_ns_ = static_cast<int64_t>(fir_.group_delay()) * grid_period_ns_;
  configured_ = true;
}

}  // namespace seamnav::core::pdr
