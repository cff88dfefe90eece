// Scoring a track against ground truth (DESIGN.md section 6): the error at
// each ground-truth point, its mean, median, 75th percentile (the IPIN/EvAAL
// metric), maximum and final value, the floor hit rate and how often the
// error is within the track's reported accuracy; with richer
// truth (Evaluate below) also the indoor/outdoor mode per second, the latency
// of mode transitions and the step-count error.
//
// Times are int64 nanoseconds on one clock shared by track and truth (the
// device clock of a simulated walk, an IPIN log's AppTimestamp); positions
// are WGS84 degrees; floors are level indices (0 ground).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/detect/detectors.h"
#include "core/status.h"

namespace seamnav::client {

struct TrackPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<int> floor;
  // The navigator's reported 1-sigma horizontal radius (DRMS), m. The default
  // initializer keeps brace-initialised {t, lat, lon, floor} points free of
  // -Wmissing-field-initializers.
  std::optional<double> accuracy_m = std::nullopt;
};

struct TruthPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<int> floor;
};

struct PositionScore {
  int points = 0;  // truth points scored (inside the track's time span)
  double mean_m = 0.0;
  double median_m = 0.0;
  double p75_m = 0.0;  // IPIN / EvAAL accuracy metric
  double max_m = 0.0;
  double final_m = 0.0;
  double distance_m = 0.0;  // along the truth polyline
  double final_pct_of_distance = 0.0;
  int floor_points = 0;  // truth points with a floor on both sides
  int floor_hits = 0;
  double floor_hit_rate() const {
    return floor_points > 0 ? double(floor_hits) / floor_points : 0.0;
  }
  // Calibration of the reported accuracy: of the scored points where the
  // track reports one, those whose error is at most that radius. For a
  // circular Gaussian error a true DRMS radius holds 1 - 1/e (63 %) of them;
  // well above means the navigator is pessimistic, well below overconfident.
  int accuracy_points = 0;                // scored points with a reported accuracy
  int within_accuracy = 0;                // of those, error <= reported accuracy
  double mean_reported_accuracy_m = 0.0;  // over the accuracy_points
  double within_accuracy_share() const {
    return accuracy_points > 0 ? double(within_accuracy) / accuracy_points : 0.0;
  }
  std::vector<double> errors_m;  // per scored truth point, in time order
};

// The track is linearly interpolated (in lat/lon) at each truth time; truth
// points before the track's first point or after its last are not scored.
// Floors are compared with the track point nearest in time. The reported
// accuracy is interpolated like the position; a point whose two track points
// do not both have one is left out of the accuracy figures only.
// Precondition: both sequences sorted by time.
core::StatusOr<PositionScore> ScoreTrack(const std::vector<TrackPoint>& track,
                                         const std::vector<TruthPoint>& truth);

// Percentile (0-100) by linear interpolation between order statistics.
double Percentile(std::vector<double> values, double pct);

// ---------------------------------------------------------------------------
// The full evaluation of `seamnav eval` and `seamnav simulate`.

// One track row (a navigator update). Position, floor, mode and step count
// are each optional: a track without a geographic start still has modes and
// steps.
struct EvalTrackPoint {
  int64_t t_ns = 0;
  std::optional<double> lat_deg;
  std::optional<double> lon_deg;
  std::optional<int> floor;
  std::optional<core::detect::Mode> mode;  // kUnknown: the navigator did not know
  std::optional<int64_t> step_count;       // steps since the start of the walk
  std::optional<double> accuracy_m;        // reported 1-sigma horizontal radius, m
};

// One ground-truth row. `indoor`, `step_count` and `distance_m` come from
// richer truth (the simulator's); IPIN POSI points and reference CSVs have
// only position and floor.
struct EvalTruthPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<int> floor;
  std::optional<bool> indoor;         // true: indoor, false: outdoor (semi-open included)
  std::optional<int64_t> step_count;  // completed steps since the start of the walk
  std::optional<double> distance_m;   // walked since the start of the walk
  // Scored for position (false for the simulator's per-step rows, which
  // would weight walking seconds twice); mode and steps use every row.
  bool score_position = true;
};

// Indoor/outdoor decision per whole second of the span track and truth share
// (truth and track both sampled-and-held: the latest row at or before the
// second). A track second in unknown mode counts as wrong.
struct ModeScore {
  int seconds = 0;
  int correct = 0;
  int truth_indoor_seconds = 0;
  int truth_outdoor_seconds = 0;
  int indoor_as_outdoor = 0;  // truth indoor, track outdoor
  int outdoor_as_indoor = 0;  // truth outdoor, track indoor
  int unknown = 0;            // track unknown
  double accuracy() const { return seconds > 0 ? double(correct) / seconds : 0.0; }
};

// A change of the true mode and how long the track took to follow it.
struct ModeTransition {
  int64_t t_ns = 0;  // first truth row in the new mode
  bool to_indoor = false;
  // Track time of its switch into the new mode minus t_ns: negative when the
  // track switched early (after the previous true transition), empty when it
  // did not switch before the next true transition or its end (missed).
  std::optional<int64_t> latency_ns;
};

// Steps counted by the track against the truth at the track's last row.
struct StepScore {
  int64_t truth_steps = 0;
  int64_t track_steps = 0;
  int64_t error() const { return track_steps - truth_steps; }
  double error_pct() const { return truth_steps > 0 ? 100.0 * double(error()) / truth_steps : 0.0; }
};

struct Evaluation {
  int track_rows = 0;
  int truth_rows = 0;
  // Position at the truth rows with score_position (ScoreTrack). When every
  // truth row has distance_m, distance_m and final_pct_of_distance use the
  // walked distance over the scored span instead of the truth polyline.
  // Empty when the track has no geographic position.
  std::optional<PositionScore> position;
  std::optional<ModeScore> mode;  // when the truth has indoor/outdoor and the track modes
  std::vector<ModeTransition> transitions;
  std::optional<double> mean_abs_latency_s;  // over the transitions not missed
  int missed_transitions = 0;
  std::optional<StepScore> steps;  // when both have step counts
};

// Scores everything the inputs allow. INVALID_ARGUMENT if either is not
// sorted by time; FAILED_PRECONDITION if the track or the truth is empty.
core::StatusOr<Evaluation> Evaluate(const std::vector<EvalTrackPoint>& track,
                                    const std::vector<EvalTruthPoint>& truth);

// Several walks scored as one set (the IPIN/EvAAL way: errors pooled over
// every scored point of every walk). Position: mean, median, 75th percentile
// and max over all points; final_m and final_pct_of_distance the means of the
// walks' figures, distance_m their sum; floors and accuracy points summed
// (the mean reported accuracy over all points). Mode seconds, step
// counts (so signed errors of different walks may cancel: the per-walk
// figures show each) and transitions are summed; the mean latency is over
// all transitions.
Evaluation PoolEvaluations(const std::vector<Evaluation>& walks);

// The truth position at t_ns, linearly interpolated (in lat/lon) between the
// rows around it, clamped to the first and last rows. Precondition: truth
// non-empty and sorted by time.
EvalTruthPoint TruthAt(const std::vector<EvalTruthPoint>& truth, int64_t t_ns);

}  // namespace seamnav::client
