#include "client/eval.h"

#include <algorithm>
#include <cmath>

#include "core/geo/wgs84.h"

namespace seamnav::client {

double Percentile(std::vector<double> values, double pct) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double rank = std::clamp(pct, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (values[hi] - values[lo]) * (rank - static_cast<double>(lo));
}

core::StatusOr<PositionScore> ScoreTrack(const std::vector<TrackPoint>& track,
                                         const std::vector<TruthPoint>& truth) {
  PositionScore score;
  if (track.empty()) return core::FailedPrecondition("the track has no geographic points");
  for (size_t i = 1; i < track.size(); ++i) {
    if (track[i].t_ns < track[i - 1].t_ns) return core::InvalidArgument("track not sorted by time");
  }
  size_t j = 0;
  const TruthPoint* prev_truth = nullptr;
  for (const TruthPoint& p : truth) {
    if (prev_truth != nullptr) {
      score.distance_m += core::geo::HaversineDistanceM(prev_truth->lat_deg, prev_truth->lon_deg,
                                                        p.lat_deg, p.lon_deg);
    }
    prev_truth = &p;
    if (p.t_ns < track.front().t_ns || p.t_ns > track.back().t_ns) continue;
    while (j + 1 < track.size() && track[j + 1].t_ns < p.t_ns) ++j;
    const TrackPoint& a = track[j];
    const TrackPoint& b = track[std::min(j + 1, track.size() - 1)];
    double lat = a.lat_deg, lon = a.lon_deg;
    if (b.t_ns > a.t_ns && p.t_ns >= a.t_ns) {
      const double f = static_cast<double>(p.t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
      lat = a.lat_deg + f * (b.lat_deg - a.lat_deg);
      lon = a.lon_deg + f * (b.lon_deg - a.lon_deg);
    }
    score.errors_m.push_back(core::geo::HaversineDistanceM(lat, lon, p.lat_deg, p.lon_deg));
    const TrackPoint& nearest = (std::llabs(p.t_ns - a.t_ns) <= std::llabs(b.t_ns - p.t_ns)) ? a : b;
    if (p.floor && nearest.floor) {
      ++score.floor_points;
      score.floor_hits += *p.floor == *nearest.floor;
    }
  }
  score.points = static_cast<int>(score.errors_m.size());
  if (score.points == 0) return score;
  double sum = 0.0;
  for (double e : score.errors_m) sum += e;
  score.mean_m = sum / score.points;
  score.median_m = Percentile(score.errors_m, 50);
  score.p75_m = Percentile(score.errors_m, 75);
  score.max_m = *std::max_element(score.errors_m.begin(), score.errors_m.end());
  score.final_m = score.errors_m.back();
  score.final_pct_of_distance = score.distance_m > 0 ? 100.0 * score.final_m / score.distance_m : 0.0;
  return score;
}

}  // namespace seamnav::client
