#include "core/floor/floor_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/numeric.h"

namespace seamnav::core::floor {
namespace {

constexpr double kKelvinOffset = 273.15;

Status OutOfRangeField(const char* field, double v, const char* range) {
  return InvalidArgument(std::string("FloorTrackerOptions.") + field + " = " + FormatNumber(v) +
                         " must be " + range);
}

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

}  // namespace

double PressureHeightM(double pressure_hPa, double reference_hPa, double temperature_c) {
  const double scale_height_m =
      kDryAirGasConstant * (temperature_c + kKelvinOffset) / kStandardGravity;
  return scale_height_m * std::log(reference_hPa / pressure_hPa);
}

const char* PressureOutcomeName(PressureOutcome outcome) {
  switch (outcome) {
    case PressureOutcome::kApplied:
      return "applied";
    case PressureOutcome::kGatedOutlier:
      return "gated_outlier";
    case PressureOutcome::kRejectedInvalid:
      return "rejected_invalid";
    case PressureOutcome::kRejectedOutOfOrder:
      return "rejected_out_of_order";
  }
  return "unknown";
}

Status FloorTrackerOptions::Validate() const {
  if (!In(floor_height_m, 1.5, 20.0))
    return OutOfRangeField("floor_height_m", floor_height_m, "in [1.5, 20] m");
  for (size_t i = 0; i < levels.size(); ++i) {
    const std::string f = "FloorTrackerOptions.levels[" + std::to_string(i) + "]";
    if (!std::isfinite(levels[i].elevation_m)) {
      return InvalidArgument(f + ".elevation_m is not finite");
    }
    if (i > 0 && levels[i].floor <= levels[i - 1].floor) {
      return InvalidArgument(f + ".floor = " + std::to_string(levels[i].floor) +
                             " must be greater than levels[" + std::to_string(i - 1) +
                             "].floor = " + std::to_string(levels[i - 1].floor) +
                             " (sorted, unique)");
    }
    if (i > 0 && !(levels[i].elevation_m > levels[i - 1].elevation_m)) {
      return InvalidArgument(f + ".elevation_m = " + FormatNumber(levels[i].elevation_m) +
                             " must be above levels[" + std::to_string(i - 1) +
                             "].elevation_m = " + FormatNumber(levels[i - 1].elevation_m));
    }
  }
  if (!In(switch_fraction, 0.2, 0.9))
    return OutOfRangeField("switch_fraction", switch_fraction, "in [0.2, 0.9]");
  if (!In(max_switch_m, 0.5, 20.0))
    return OutOfRangeField("max_switch_m", max_switch_m, "in [0.5, 20] m");
  if (!In(min_dwell_s, 0.0, 60.0))
    return OutOfRangeField("min_dwell_s", min_dwell_s, "in [0, 60] s");
  if (!In(median_window_s, 0.0, 10.0))
    return OutOfRangeField("median_window_s", median_window_s, "in [0, 10] s");
  if (!In(lowpass_tau_s, 0.0, 10.0))
    return OutOfRangeField("lowpass_tau_s", lowpass_tau_s, "in [0, 10] s");
  if (!In(plateau_band_m, 0.05, 5.0))
    return OutOfRangeField("plateau_band_m", plateau_band_m, "in [0.05, 5] m");
  if (!In(plateau_tau_s, 0.0, 30.0))
    return OutOfRangeField("plateau_tau_s", plateau_tau_s, "in [0, 30] s");
  if (!In(plateau_max_speed_mps, 0.001, 10.0)) {
    return OutOfRangeField("plateau_max_speed_mps", plateau_max_speed_mps, "in [0.001, 10] m/s");
  }
  if (!In(transition_hysteresis_m, 0.0, 5.0)) {
    return OutOfRangeField("transition_hysteresis_m", transition_hysteresis_m, "in [0, 5] m");
  }
  if (!In(settle_s, 0.1, 120.0)) return OutOfRangeField("settle_s", settle_s, "in [0.1, 120] s");
  if (!In(whole_storey_tolerance, 0.0, 0.5)) {
    return OutOfRangeField("whole_storey_tolerance", whole_storey_tolerance, "in [0, 0.5]");
  }
  if (!In(long_settle_s, settle_s, 600.0)) {
    return OutOfRangeField("long_settle_s", long_settle_s, "in [settle_s, 600] s");
  }
  if (!In(reanchor_after_s, 0.1, 3600.0))
    return OutOfRangeField("reanchor_after_s", reanchor_after_s, "in [0.1, 3600] s");
  if (!In(reanchor_band_m, 0.0, 5.0))
    return OutOfRangeField("reanchor_band_m", reanchor_band_m, "in [0, 5] m");
  if (!In(air_temperature_c, -60.0, 60.0))
    return OutOfRangeField("air_temperature_c", air_temperature_c, "in [-60, 60] C");
  if (!In(min_pressure_hPa, 1.0, 2000.0))
    return OutOfRangeField("min_pressure_hPa", min_pressure_hPa, "in [1, 2000] hPa");
  if (!In(max_pressure_hPa, min_pressure_hPa, 2000.0)) {
    return OutOfRangeField("max_pressure_hPa", max_pressure_hPa, "in [min_pressure_hPa, 2000] hPa");
  }
  if (!In(outlier_gate_hPa, 0.01, 100.0))
    return OutOfRangeField("outlier_gate_hPa", outlier_gate_hPa, "in [0.01, 100] hPa");
  if (max_consecutive_outliers < 1 || max_consecutive_outliers > 1000) {
    return OutOfRangeField("max_consecutive_outliers", max_consecutive_outliers, "in [1, 1000]");
  }
  if (!In(max_gap_s, 0.01, 3600.0))
    return OutOfRangeField("max_gap_s", max_gap_s, "in [0.01, 3600] s");
  if (!In(resume_gap_s, max_gap_s, 1e6))
    return OutOfRangeField("resume_gap_s", resume_gap_s, "in [max_gap_s, 1e6] s");
  return Status::Ok();
}

FloorTracker::FloorTracker(const FloorTrackerOptions& options, int start_floor)
    : options_(options),
      median_window_ns_(SecondsToNs(options.median_window_s)),
      dwell_ns_(SecondsToNs(options.min_dwell_s)),
      settle_ns_(SecondsToNs(options.settle_s)),
      long_settle_ns_(SecondsToNs(options.long_settle_s)),
      reanchor_ns_(SecondsToNs(options.reanchor_after_s)),
      max_gap_ns_(SecondsToNs(options.max_gap_s)),
      resume_gap_ns_(SecondsToNs(options.resume_gap_s)),
      scale_height_m_(kDryAirGasConstant * (options.air_temperature_c + kKelvinOffset) /
                      kStandardGravity) {
  estimate_.floor = start_floor;
}

StatusOr<FloorTracker> FloorTracker::Create(const FloorTrackerOptions& options, int start_floor) {
  if (Status s = options.Validate(); !s.ok()) return s;
  FloorTracker t(options, start_floor);
  if (t.HasTable() && t.TableIndex(start_floor) < 0) {
    return InvalidArgument("start floor " + std::to_string(start_floor) +
                           " is not in FloorTrackerOptions.levels");
  }
  return t;
}

int FloorTracker::TableIndex(int floor) const {
  for (size_t i = 0; i < options_.levels.size(); ++i) {
    if (options_.levels[i].floor == floor) return static_cast<int>(i);
  }
  return -1;
}

double FloorTracker::Storey(int floor, int dir) const {
  if (!HasTable()) return options_.floor_height_m;
  const int i = TableIndex(floor);
  const int j = i + dir;
  if (i < 0 || j < 0 || j >= static_cast<int>(options_.levels.size())) return 0.0;
  return std::abs(options_.levels[j].elevation_m - options_.levels[i].elevation_m);
}

double FloorTracker::Band(double storey_m) const {
  const double band = options_.switch_fraction * storey_m;
  return HasTable() ? band : std::min(band, options_.max_switch_m);
}

void FloorTracker::PushMedian(const Timed& s) {
  // Drop what left the window, then the oldest if full; the sorted copy loses
  // one instance of the same value (pressures are finite: the search finds it).
  auto drop_oldest = [&] {
    const auto end = sorted_hPa_.begin() + ring_count_;
    const auto at = std::lower_bound(sorted_hPa_.begin(), end, ring_[ring_head_].pressure_hPa);
    std::copy(at + 1, end, at);
    ring_head_ = (ring_head_ + 1) % kMaxMedianSamples;
    --ring_count_;
  };
  while (ring_count_ > 0 && s.t_ns - ring_[ring_head_].t_ns > median_window_ns_) drop_oldest();
  if (ring_count_ == kMaxMedianSamples) drop_oldest();
  ring_[(ring_head_ + ring_count_) % kMaxMedianSamples] = s;
  const auto end = sorted_hPa_.begin() + ring_count_;
  const auto at = std::upper_bound(sorted_hPa_.begin(), end, s.pressure_hPa);
  std::copy_backward(at, end, end + 1);
  *at = s.pressure_hPa;
  ++ring_count_;
}

double FloorTracker::MedianPressure() const {
  const int mid = ring_count_ / 2;
  const auto& v = sorted_hPa_;
  return ring_count_ % 2 == 1 ? v[mid] : 0.5 * (v[mid - 1] + v[mid]);
}

void FloorTracker::RestartSmoothing() {
  ring_count_ = 0;
  ring_head_ = 0;
  lowpass_valid_ = false;
  slow_valid_ = false;
  plateau_valid_ = false;
  pending_dir_ = 0;
  consecutive_outliers_ = 0;
}

PressureOutcome FloorTracker::Update(const PressureSample& sample) {
  const double p = sample.pressure_hPa;
  if (!std::isfinite(p) || p < options_.min_pressure_hPa || p > options_.max_pressure_hPa) {
    ++rejected_;
    return PressureOutcome::kRejectedInvalid;
  }
  if (have_time_ && sample.t_ns <= last_t_ns_) {
    ++rejected_;
    return PressureOutcome::kRejectedOutOfOrder;
  }
  have_time_ = true;
  last_t_ns_ = sample.t_ns;

  if (estimate_.initialised) {
    const int64_t gap_ns = sample.t_ns - last_applied_ns_;
    if (gap_ns > max_gap_ns_) {
      RestartSmoothing();
      if (gap_ns > resume_gap_ns_) resume_pending_ = true;
    }
  }
  if (ring_count_ > 0 && std::abs(p - median_hPa_) > options_.outlier_gate_hPa) {
    if (++consecutive_outliers_ < options_.max_consecutive_outliers) {
      ++gated_;
      return PressureOutcome::kGatedOutlier;
    }
    // The level really moved (or the sensor re-zeroed): restart from here.
    ring_count_ = 0;
    ring_head_ = 0;
    lowpass_valid_ = false;
  }
  consecutive_outliers_ = 0;

  const int64_t dt_ns = estimate_.initialised ? sample.t_ns - last_applied_ns_ : 0;
  PushMedian({sample.t_ns, p});
  median_hPa_ = MedianPressure();
  const double median_hPa = median_hPa_;
  if (!estimate_.initialised) {
    first_t_ns_ = sample.t_ns;
    estimate_.initialised = true;
  }
  if (!reference_fixed_) {
    // The reference is the smoothed pressure of the first window.
    reference_hPa_ = median_hPa;
    reference_fixed_ = sample.t_ns - first_t_ns_ >= median_window_ns_;
  }
  last_applied_ns_ = sample.t_ns;
  ++applied_;

  const double h_median = scale_height_m_ * std::log(reference_hPa_ / median_hPa);
  if (!lowpass_valid_ || options_.lowpass_tau_s <= 0.0) {
    lowpass_m_ = h_median;
    lowpass_valid_ = true;
  } else {
    const double alpha =
        1.0 - std::exp(-(static_cast<double>(dt_ns) * 1e-9) / options_.lowpass_tau_s);
    lowpass_m_ += alpha * (h_median - lowpass_m_);
  }
  const double h = lowpass_m_;

  if (resume_pending_) {
    // Long gap: assume the same floor, anchored at the new height.
    resume_pending_ = false;
    in_transition_ = false;
    drift_m_ += h - anchor_m_;
    anchor_m_ = h;
  }
  FloorLogic(sample.t_ns, dt_ns, h);

  estimate_.t_ns = sample.t_ns;
  estimate_.in_transition = in_transition_;
  estimate_.raw_height_m = h;
  estimate_.drift_m = drift_m_;
  estimate_.height_m = h - drift_m_;
  estimate_.pressure_hPa = reference_hPa_ * std::exp(-h / scale_height_m_);
  estimate_.reference_hPa = reference_hPa_;
  return PressureOutcome::kApplied;
}

double FloorTracker::PlateauSlope() const {
  const double n = static_cast<double>(plateau_n_);
  const double den = n * plateau_stt_ - plateau_st_ * plateau_st_;
  if (plateau_n_ < 3 || den <= 0.0) return 0.0;
  return (n * plateau_sth_ - plateau_st_ * plateau_sum_m_) / den;
}

double FloorTracker::Boundary(int k) const {
  // Progress (m, in the move's direction, from the origin anchor) at which
  // the k-th level of the move is reached; <= 0 if there is no such level.
  double before = 0.0;  // origin to level k-1
  int floor = origin_floor_;
  for (int i = 1; i < k; ++i) {
    const double storey = Storey(floor, move_dir_);
    if (storey <= 0.0) return 0.0;
    before += storey;
    floor += move_dir_;
  }
  const double storey = Storey(floor, move_dir_);
  if (storey <= 0.0) return 0.0;
  return before + Band(storey);
}

void FloorTracker::Switch(int64_t t_ns, int floor) {
  estimate_.floor = floor;
  ++estimate_.floor_changes;
  last_switch_ns_ = t_ns;
  pending_dir_ = 0;
}

bool FloorTracker::Dwelt(int64_t t_ns, int dir) {
  if (dir == 0) {
    pending_dir_ = 0;
    return false;
  }
  if (pending_dir_ != dir) {
    pending_dir_ = dir;
    pending_since_ns_ = t_ns;
  }
  return t_ns - pending_since_ns_ >= dwell_ns_;
}

void FloorTracker::FloorLogic(int64_t t_ns, int64_t dt_ns, double h) {
  // Plateau: the slowed height within +-plateau_band_m / 2 of its running mean.
  if (!slow_valid_ || options_.plateau_tau_s <= 0.0) {
    slow_m_ = h;
    slow_valid_ = true;
  } else {
    slow_m_ += (1.0 - std::exp(-(static_cast<double>(dt_ns) * 1e-9) / options_.plateau_tau_s)) *
               (h - slow_m_);
  }
  if (!plateau_valid_ || std::abs(slow_m_ - plateau_sum_m_ / static_cast<double>(plateau_n_)) >
                             0.5 * options_.plateau_band_m) {
    plateau_valid_ = true;
    plateau_start_ns_ = t_ns;
    plateau_sum_m_ = 0.0;
    plateau_n_ = 0;
    plateau_st_ = plateau_stt_ = plateau_sth_ = 0.0;
  }
  const double tp = static_cast<double>(t_ns - plateau_start_ns_) * 1e-9;
  plateau_sum_m_ += slow_m_;
  ++plateau_n_;
  plateau_st_ += tp;
  plateau_stt_ += tp * tp;
  plateau_sth_ += tp * slow_m_;
  const double plateau_mean_m = plateau_sum_m_ / static_cast<double>(plateau_n_);
  // Long enough, and level (not a slow staircase or ramp).
  const int64_t plateau_ns =
      std::abs(PlateauSlope()) <= options_.plateau_max_speed_mps ? t_ns - plateau_start_ns_ : 0;

  if (!in_transition_) {
    // On a floor: a move starts when the height leaves the anchor by a band.
    const int floor = estimate_.floor;
    const double up = Storey(floor, +1);
    const double down = Storey(floor, -1);
    const double d = h - anchor_m_;
    int dir = 0;
    if (up > 0.0 && d > Band(up)) dir = +1;
    if (down > 0.0 && d < -Band(down)) dir = -1;
    if (Dwelt(t_ns, dir)) {
      in_transition_ = true;
      move_dir_ = dir;
      move_levels_ = 1;
      origin_anchor_m_ = anchor_m_;
      origin_floor_ = floor;
      Switch(t_ns, floor + dir);
    } else if (plateau_ns >= reanchor_ns_ &&
               std::abs(plateau_mean_m - anchor_m_) <= options_.reanchor_band_m) {
      // Drift: on the floor and level for long; follow it.
      drift_m_ += plateau_mean_m - anchor_m_;
      anchor_m_ = plateau_mean_m;
    }
    return;
  }

  // Moving: levels reached so far, with hysteresis on the way back.
  const double progress = move_dir_ * (h - origin_anchor_m_);
  const double next = Boundary(move_levels_ + 1);
  const double current = Boundary(move_levels_);
  int step = 0;
  if (next > 0.0 && progress > next) step = +1;
  if (progress < current - options_.transition_hysteresis_m) step = -1;
  if (Dwelt(t_ns, step)) {
    move_levels_ += step;
    Switch(t_ns, origin_floor_ + move_dir_ * move_levels_);
    if (move_levels_ == 0) {
      // Back where the move started: on the origin floor again.
      in_transition_ = false;
      anchor_m_ = origin_anchor_m_;
      return;
    }
  }

  // Settle on a plateau, counting its time since the last switch.
  const int64_t level_ns = plateau_ns > 0 ? t_ns - std::max(plateau_start_ns_, last_switch_ns_) : 0;
  if (level_ns < settle_ns_) return;
  const double storeys =
      std::max(0.0, move_dir_ * (plateau_mean_m - origin_anchor_m_)) / options_.floor_height_m;
  const bool whole = std::round(storeys) >= 1.0 &&
                     std::abs(storeys - std::round(storeys)) <= options_.whole_storey_tolerance;
  if (HasTable() || whole || level_ns >= long_settle_ns_) Settle(t_ns, plateau_mean_m);
}

void FloorTracker::Settle(int64_t t_ns, double plateau_mean_m) {
  in_transition_ = false;
  const double progress = move_dir_ * (plateau_mean_m - origin_anchor_m_);
  int target = estimate_.floor;
  if (HasTable()) {
    // The level of the move whose elevation fits the plateau best.
    const double origin_elev = options_.levels[TableIndex(origin_floor_)].elevation_m;
    double best_err = 0.0;
    bool found = false;
    for (const LevelElevation& l : options_.levels) {
      if (move_dir_ * (l.floor - origin_floor_) < 1) continue;
      const double err = std::abs(move_dir_ * (l.elevation_m - origin_elev) - progress);
      if (!found || err < best_err) {
        best_err = err;
        target = l.floor;
        found = true;
      }
    }
    anchor_m_ = origin_anchor_m_ + (options_.levels[TableIndex(target)].elevation_m - origin_elev);
  } else {
    const long storeys =
        std::max(1L, std::lround(std::max(0.0, progress) / options_.floor_height_m));
    target = origin_floor_ + move_dir_ * static_cast<int>(storeys);
    anchor_m_ = plateau_mean_m;  // this storey as measured
  }
  if (target != estimate_.floor) Switch(t_ns, target);
}

Status FloorTracker::SetFloor(int floor) {
  if (HasTable() && TableIndex(floor) < 0) {
    return InvalidArgument("floor " + std::to_string(floor) +
                           " is not in FloorTrackerOptions.levels");
  }
  estimate_.floor = floor;
  in_transition_ = false;
  pending_dir_ = 0;
  if (estimate_.initialised) anchor_m_ = lowpass_m_;
  return Status::Ok();
}

}  // namespace seamnav::core::floor
