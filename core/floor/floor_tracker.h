// Barometric height and floor tracking (beyond Zeng et al. 2018, which works
// on one floor): which storey the walker is on, from the phone's barometer,
// following stairs and lifts without flapping and without drifting with the
// weather.
//
// Height. Each accepted pressure sample (hPa) goes through a median over the
// last median_window_s (at most kMaxMedianSamples samples: spikes out) and a
// first-order low-pass (lowpass_tau_s), then becomes a height above the
// reference pressure by the hypsometric (isothermal barometric) equation
//     h = (R_d T / g) ln(p_ref / p),   R_d = 287.05 J/(kg K), g = 9.80665 m/s^2,
// T = air_temperature_c in kelvin: about 8.5 m/hPa at sea level and 20 C.
// p_ref is the smoothed pressure of the first median window, on the start
// floor (height 0).
//
// Floors. The tracker keeps an anchor: the height (in that frame) of the
// floor it believes the walker is on.
//  - Move: when the height stays more than a band above (below) the anchor
//    for min_dwell_s, a move up (down) starts and the floor changes by one.
//    band = switch_fraction x storey, where the storey is the gap to the
//    next level of the elevation table (FloorTrackerOptions::levels) or,
//    without a table, floor_height_m; without a table the band is also
//    capped at max_switch_m (storeys are rarely under ~2.5 m, so a
//    floor_height_m guessed on the high side still sees low ones). During the
//    move, level k is reached when the height, counted from the anchor where
//    the move began, passes the storeys up to level k-1 plus the band of
//    storey k (a lift or a long staircase passes several); it is given up
//    only when the height falls transition_hysteresis_m back behind that
//    boundary; both for min_dwell_s.
//  - Settle: a move ends when the height, slowed again by plateau_tau_s, has
//    stayed within plateau_band_m and level (least-squares slope at most
//    plateau_max_speed_mps) for settle_s since the last change. The move is
//    then re-counted from its origin to that plateau. With a table: the level
//    whose elevation fits best (at least one level in the direction of
//    travel), anchored at its nominal height. Without a table:
//    max(1, round(dh / floor_height_m)) storeys, anchored AT THE MEASURED
//    PLATEAU; and a plateau further than whole_storey_tolerance (of a storey)
//    from a whole number of storeys (a half landing, a mezzanine, or a storey
//    much lower than floor_height_m) must last long_settle_s, so that a pause
//    on a landing does not become the next floor's anchor.
//    Anchoring each floor at its measured height is what makes the tracker
//    robust to a storey height it does not know: every storey is measured as
//    it is entered, errors do not add up over successive storeys, and a
//    storey lower than floor_height_m is seen as long as it is taller than
//    the band. (In the IPIN 2023 museum the basements are ~3.4 m and ~2.5 m
//    apart; a plain start + round(h / 4.5 m) never reaches -2.) What does
//    need the true height, or the table, is counting several storeys passed
//    without a level pause (a lift ride): round(dh / floor_height_m).
//  - Drift: weather moves pressure by up to ~1 hPa/hour (~9 m/hour). On a
//    floor, when a plateau has lasted reanchor_after_s and lies within
//    reanchor_band_m of the anchor, the anchor follows it (the walker is on
//    the floor and level); the shifts add up to the drift estimate. Drift
//    thus never grows to a band while the walker spends reanchor_after_s at
//    a time on floors; during a move it is absorbed by the settle.
// Hysteresis: on a floor, leaving needs the full band from the floor's own
// anchor; during a move, turning back needs transition_hysteresis_m behind
// the boundary just passed; every change needs min_dwell_s. Noise around a
// boundary does not flap.
//
// Samples. Times must increase (int64 ns, one clock); an older or repeated
// time is rejected (kRejectedOutOfOrder), as are NaN/Inf or pressures outside
// [min_pressure_hPa, max_pressure_hPa] (kRejectedInvalid). A sample further
// than outlier_gate_hPa from the running median is gated (kGatedOutlier),
// unless max_consecutive_outliers in a row say the level really moved (then
// the median restarts from them). After a gap longer than max_gap_s the
// smoothing restarts; after one longer than resume_gap_s (the app slept, the
// weather may have moved) the walker is assumed still on the same floor and
// the anchor is re-set to the first height after the gap.
// Floor numbers are level indices (0 ground, negative basements; the IPIN
// and core/map convention). Cost: O(1) per sample (the median window is
// bounded). Not thread-safe: one tracker per walker.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core::floor {

inline constexpr double kDryAirGasConstant = 287.05;  // J/(kg K)
inline constexpr double kStandardGravity = 9.80665;   // m/s^2
inline constexpr int kMaxMedianSamples = 64;

// Height of pressure_hPa above reference_hPa, m (up positive), isothermal air
// at temperature_c (the hypsometric equation above).
double PressureHeightM(double pressure_hPa, double reference_hPa, double temperature_c);

// One level of an elevation table: floor number (0 ground, negative
// basement: the IPIN / core/map level index) and the height of its floor
// surface in any fixed vertical datum, m.
struct LevelElevation {
  int floor = 0;
  double elevation_m = 0.0;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(floor, elevation_m);
  }
};

struct FloorTrackerOptions {
  // Storey height without a table, m. 4.0: offices and public buildings are
  // 3.5-4.5 m floor to floor (homes ~2.8, museums and halls 4-6).
  double floor_height_m = 4.0;
  // Optional: the building's levels (e.g. core/map LevelElevations). Floors
  // must be unique, elevations strictly increasing with the floor. When set,
  // the tracker only reports these floors and the start floor must be one.
  std::vector<LevelElevation> levels;
  // Band for a switch, as a fraction of the storey: 0.5 is the rounding
  // boundary (height nearer the next floor than this one).
  double switch_fraction = 0.5;
  // Cap on the band without a table, m: real storeys are rarely lower than
  // ~2.5 m, and the cap keeps them visible when floor_height_m is a guess on
  // the high side.
  double max_switch_m = 2.0;
  // The height must stay beyond the band this long, s.
  double min_dwell_s = 1.0;
  // During a move, how far behind a boundary the height must fall back to
  // undo that level, m.
  double transition_hysteresis_m = 0.5;
  // Smoothing: median window, s (bounded by kMaxMedianSamples), then a
  // low-pass time constant, s (0 = off).
  double median_window_s = 1.0;
  double lowpass_tau_s = 0.5;
  // A plateau: the height, low-passed again with plateau_tau_s (so that the
  // phone bobbing in the hand does not break it), within +-plateau_band_m / 2
  // of its running mean, m.
  double plateau_band_m = 0.6;
  double plateau_tau_s = 2.0;
  // ... and level: the least-squares slope of the slowed height over the
  // plateau at most this, m/s (slow stairs and ramps climb >= 0.1 m/s).
  double plateau_max_speed_mps = 0.05;
  // Level-plateau time (since the last change) that ends a move, s; without
  // a table, for a plateau further than whole_storey_tolerance (fraction of
  // floor_height_m) from a whole number of storeys: long_settle_s.
  double settle_s = 3.0;
  double whole_storey_tolerance = 0.3;
  double long_settle_s = 10.0;
  // Plateau duration after which the anchor follows the plateau (drift), s,
  // and the largest anchor-to-plateau distance it follows, m.
  double reanchor_after_s = 10.0;
  double reanchor_band_m = 0.6;
  // Air temperature for the barometric equation, C (indoors ~20).
  double air_temperature_c = 20.0;
  // Sample validity and robustness.
  double min_pressure_hPa = 300.0;
  double max_pressure_hPa = 1100.0;
  double outlier_gate_hPa = 1.5;
  int max_consecutive_outliers = 5;
  double max_gap_s = 5.0;
  double resume_gap_s = 120.0;

  // Names the first field out of range.
  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(floor_height_m, levels, switch_fraction, max_switch_m, min_dwell_s, transition_hysteresis_m,
       median_window_s, lowpass_tau_s, plateau_band_m, plateau_tau_s, plateau_max_speed_mps,
       settle_s, whole_storey_tolerance, long_settle_s, reanchor_after_s, reanchor_band_m,
       air_temperature_c, min_pressure_hPa, max_pressure_hPa, outlier_gate_hPa,
       max_consecutive_outliers, max_gap_s, resume_gap_s);
  }
};

enum class PressureOutcome { kApplied, kGatedOutlier, kRejectedInvalid, kRejectedOutOfOrder };
const char* PressureOutcomeName(PressureOutcome outcome);

struct FloorEstimate {
  int64_t t_ns = 0;          // time of the last applied sample
  bool initialised = false;  // a sample has been applied
  int floor = 0;
  // A move has started and not yet settled on a level plateau.
  bool in_transition = false;
  double height_m = 0.0;      // above the start floor's reference, drift removed, m
  double raw_height_m = 0.0;  // above the reference pressure, m
  // raw_height_m - height_m: the weather drift seen while on a floor (the sum
  // of the drift re-anchorings and resumes), m. Drift during a move is not in
  // it: without a table it is absorbed into the next floor's measured anchor.
  double drift_m = 0.0;
  double pressure_hPa = 0.0;  // smoothed
  double reference_hPa = 0.0;
  int64_t floor_changes = 0;  // switches and settle corrections that changed the floor
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(t_ns, initialised, floor, in_transition, height_m, raw_height_m, drift_m, pressure_hPa,
       reference_hPa, floor_changes);
  }
};

class FloorTracker {
 public:
  // start_floor: the floor of the first sample (a door fix, a map, a truth
  // point). INVALID_ARGUMENT if options are invalid or, with a table,
  // start_floor is not in it.
  static StatusOr<FloorTracker> Create(const FloorTrackerOptions& options, int start_floor);

  PressureOutcome Update(const PressureSample& sample);

  const FloorEstimate& estimate() const { return estimate_; }
  int floor() const { return estimate_.floor; }
  const FloorTrackerOptions& options() const { return options_; }

  // External knowledge that the walker is on `floor` now (a door fix, a map
  // match): the anchor moves to the current height, any move in progress is
  // dropped. With a table, the floor must be in it.
  Status SetFloor(int floor);

  int64_t applied() const { return applied_; }
  int64_t gated() const { return gated_; }
  int64_t rejected() const { return rejected_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("floor.FloorTracker");
    ar(median_window_ns_, dwell_ns_, settle_ns_, long_settle_ns_, reanchor_ns_, max_gap_ns_,
       resume_gap_ns_, scale_height_m_, ring_, sorted_hPa_, ring_head_, ring_count_, median_hPa_,
       have_time_, last_t_ns_, last_applied_ns_, first_t_ns_, reference_fixed_, reference_hPa_,
       lowpass_valid_, lowpass_m_, consecutive_outliers_, resume_pending_, anchor_m_, pending_dir_,
       pending_since_ns_, in_transition_, last_switch_ns_, origin_anchor_m_, origin_floor_,
       move_dir_, move_levels_, plateau_valid_, slow_valid_, slow_m_, plateau_start_ns_,
       plateau_sum_m_, plateau_n_, plateau_st_, plateau_stt_, plateau_sth_, drift_m_, estimate_,
       applied_, gated_, rejected_);
    ar.Check(ring_head_ >= 0 && ring_head_ < kMaxMedianSamples && ring_count_ >= 0 &&
                 ring_count_ <= kMaxMedianSamples,
             "FloorTracker median ring");
    if constexpr (Ar::kLoading) {
      // The sorted copy is the ring's pressures, sorted (PushMedian finds
      // each oldest value in it).
      if (ar.ok()) {
        std::array<double, kMaxMedianSamples> p{};
        bool finite = true;
        for (int i = 0; i < ring_count_; ++i) {
          p[static_cast<size_t>(i)] =
              ring_[static_cast<size_t>((ring_head_ + i) % kMaxMedianSamples)].pressure_hPa;
          finite = finite && std::isfinite(p[static_cast<size_t>(i)]);
        }
        if (finite) std::sort(p.begin(), p.begin() + ring_count_);
        ar.Check(finite && std::equal(p.begin(), p.begin() + ring_count_, sorted_hPa_.begin()),
                 "FloorTracker median order");
      }
    }
  }

 private:
  FloorTracker(const FloorTrackerOptions& options, int start_floor);

  struct Timed {
    int64_t t_ns = 0;
    double pressure_hPa = 0.0;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(t_ns, pressure_hPa);
    }
  };

  double MedianPressure() const;
  void PushMedian(const Timed& s);
  void RestartSmoothing();
  bool HasTable() const { return !options_.levels.empty(); }
  // Index of floor in options_.levels, or -1.
  int TableIndex(int floor) const;
  // Storey from `floor` one level in direction dir (+1 up, -1 down), m; <= 0
  // if there is no such level.
  double Storey(int floor, int dir) const;
  double Band(double storey_m) const;
  void FloorLogic(int64_t t_ns, int64_t dt_ns, double h);
  double Boundary(int k) const;
  void Switch(int64_t t_ns, int floor);
  // Dwell bookkeeping: true once `dir` (non-zero) has held for min_dwell_s.
  bool Dwelt(int64_t t_ns, int dir);
  void Settle(int64_t t_ns, double plateau_mean_m);

  FloorTrackerOptions options_;
  int64_t median_window_ns_ = 0;
  int64_t dwell_ns_ = 0;
  int64_t settle_ns_ = 0;
  int64_t long_settle_ns_ = 0;
  int64_t reanchor_ns_ = 0;
  int64_t max_gap_ns_ = 0;
  int64_t resume_gap_ns_ = 0;
  double scale_height_m_ = 0.0;  // R_d T / g

  // Median ring (oldest first from head_), and the same ring_count_ values
  // kept sorted, so the median is read instead of sorting the window at every
  // sample.
  std::array<Timed, kMaxMedianSamples> ring_{};
  std::array<double, kMaxMedianSamples> sorted_hPa_{};
  int ring_head_ = 0;
  int ring_count_ = 0;
  double median_hPa_ = 0.0;  // of the ring after the last push

  bool have_time_ = false;
  int64_t last_t_ns_ = 0;  // last sample seen (ordering)
  int64_t last_applied_ns_ = 0;
  int64_t first_t_ns_ = 0;
  bool reference_fixed_ = false;
  double reference_hPa_ = 0.0;
  bool lowpass_valid_ = false;
  double lowpass_m_ = 0.0;
  int consecutive_outliers_ = 0;
  bool resume_pending_ = false;

  // Floor state.
  double anchor_m_ = 0.0;
  int pending_dir_ = 0;
  int64_t pending_since_ns_ = 0;
  bool in_transition_ = false;
  int64_t last_switch_ns_ = 0;
  double origin_anchor_m_ = 0.0;
  int origin_floor_ = 0;
  int move_dir_ = 0;     // +1 up, -1 down
  int move_levels_ = 0;  // levels passed in the move so far
  // Plateau.
  bool plateau_valid_ = false;
  bool slow_valid_ = false;
  double slow_m_ = 0.0;
  int64_t plateau_start_ns_ = 0;
  double plateau_sum_m_ = 0.0;
  int64_t plateau_n_ = 0;
  // Least-squares sums over the plateau, t in s from its start.
  double plateau_st_ = 0.0;
  double plateau_stt_ = 0.0;
  double plateau_sth_ = 0.0;
  double PlateauSlope() const;
  double drift_m_ = 0.0;

  FloorEstimate estimate_;
  int64_t applied_ = 0;
  int64_t gated_ = 0;
  int64_t rejected_ = 0;
};

}  // namespace seamnav::core::floor
