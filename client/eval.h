// Scoring a track against ground truth (DESIGN.md section 6): the error at
// each ground-truth point, its mean, median, 75th percentile (the IPIN/EvAAL
// metric), maximum and final value, and the floor hit rate.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "core/status.h"

namespace seamnav::client {

struct TrackPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<int> floor;
};

struct TruthPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<int> floor;
};

struct PositionScore {
  int points = 0;             // truth points scored (inside the track's time span)
  double mean_m = 0.0;
  double median_m = 0.0;
  double p75_m = 0.0;         // IPIN / EvAAL accuracy metric
  double max_m = 0.0;
  double final_m = 0.0;
  double distance_m = 0.0;    // along the truth polyline
  double final_pct_of_distance = 0.0;
  int floor_points = 0;       // truth points with a floor on both sides
  int floor_hits = 0;
  double floor_hit_rate() const { return floor_points > 0 ? double(floor_hits) / floor_points : 0.0; }
  std::vector<double> errors_m;  // per scored truth point, in time order
};

// The track is linearly interpolated (in lat/lon) at each truth time; truth
// points before the track's first point or after its last are not scored.
// Floors are compared with the track point nearest in time.
// Precondition: both sequences sorted by time.
core::StatusOr<PositionScore> ScoreTrack(const std::vector<TrackPoint>& track,
                                         const std::vector<TruthPoint>& truth);

// Percentile (0-100) by linear interpolation between order statistics.
double Percentile(std::vector<double> values, double pct);

}  // namespace seamnav::client
