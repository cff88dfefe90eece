#include "client/eval.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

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

namespace {

// points, mean, median, 75th percentile and max of score->errors_m.
void SummariseErrors(PositionScore* score) {
  score->points = static_cast<int>(score->errors_m.size());
  if (score->errors_m.empty()) return;
  double sum = 0.0;
  for (double e : score->errors_m) sum += e;
  score->mean_m = sum / static_cast<double>(score->errors_m.size());
  score->median_m = Percentile(score->errors_m, 50);
  score->p75_m = Percentile(score->errors_m, 75);
  score->max_m = *std::max_element(score->errors_m.begin(), score->errors_m.end());
}

// Evaluation::missed_transitions and mean_abs_latency_s from its transitions.
void SummariseTransitions(Evaluation* e) {
  double sum_s = 0.0;
  int n = 0;
  e->missed_transitions = 0;
  e->mean_abs_latency_s.reset();
  for (const auto& t : e->transitions) {
    if (!t.latency_ns) {
      ++e->missed_transitions;
      continue;
    }
    sum_s += std::abs(static_cast<double>(*t.latency_ns)) * 1e-9;
    ++n;
  }
  if (n > 0) e->mean_abs_latency_s = sum_s / n;
}

}  // namespace

core::StatusOr<PositionScore> ScoreTrack(const std::vector<TrackPoint>& track,
                                         const std::vector<TruthPoint>& truth) {
  PositionScore score;
  if (track.empty()) return core::FailedPrecondition("the track has no geographic points");
  for (size_t i = 1; i < track.size(); ++i) {
    if (track[i].t_ns < track[i - 1].t_ns) return core::InvalidArgument("track not sorted by time");
  }
  size_t j = 0;
  double accuracy_sum_m = 0.0;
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
    std::optional<double> accuracy = a.accuracy_m;
    if (b.t_ns > a.t_ns && p.t_ns >= a.t_ns) {
      const double f = static_cast<double>(p.t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
      lat = a.lat_deg + f * (b.lat_deg - a.lat_deg);
      lon = a.lon_deg + f * (b.lon_deg - a.lon_deg);
      // Both ends or none: one end alone would be a different estimate from
      // the interpolated position it is compared with.
      accuracy = a.accuracy_m && b.accuracy_m
                     ? std::optional(*a.accuracy_m + f * (*b.accuracy_m - *a.accuracy_m))
                     : std::nullopt;
    }
    const double error_m = core::geo::HaversineDistanceM(lat, lon, p.lat_deg, p.lon_deg);
    score.errors_m.push_back(error_m);
    if (accuracy) {
      ++score.accuracy_points;
      score.within_accuracy += error_m <= *accuracy;
      accuracy_sum_m += *accuracy;
    }
    const TrackPoint& nearest =
        (std::llabs(p.t_ns - a.t_ns) <= std::llabs(b.t_ns - p.t_ns)) ? a : b;
    if (p.floor && nearest.floor) {
      ++score.floor_points;
      score.floor_hits += *p.floor == *nearest.floor;
    }
  }
  score.points = static_cast<int>(score.errors_m.size());
  if (score.points == 0) return score;
  SummariseErrors(&score);
  if (score.accuracy_points > 0) {
    score.mean_reported_accuracy_m = accuracy_sum_m / score.accuracy_points;
  }
  score.final_m = score.errors_m.back();
  score.final_pct_of_distance =
      score.distance_m > 0 ? 100.0 * score.final_m / score.distance_m : 0.0;
  return score;
}

namespace {

using core::detect::Mode;

// Index of the latest row at or before t_ns, or -1.
template <typename Row>
long HeldIndex(const std::vector<Row>& rows, int64_t t_ns) {
  const auto it = std::upper_bound(rows.begin(), rows.end(), t_ns,
                                   [](int64_t t, const Row& r) { return t < r.t_ns; });
  return static_cast<long>(it - rows.begin()) - 1;
}

template <typename Row>
bool Sorted(const std::vector<Row>& rows) {
  for (size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].t_ns < rows[i - 1].t_ns) return false;
  }
  return true;
}

// The track's mode at t_ns (latest row with a mode at or before it).
std::optional<Mode> TrackModeAt(const std::vector<EvalTrackPoint>& track, int64_t t_ns) {
  for (long i = HeldIndex(track, t_ns); i >= 0; --i) {
    if (track[static_cast<size_t>(i)].mode) return track[static_cast<size_t>(i)].mode;
  }
  return std::nullopt;
}

std::optional<bool> TruthIndoorAt(const std::vector<EvalTruthPoint>& truth, int64_t t_ns) {
  for (long i = HeldIndex(truth, t_ns); i >= 0; --i) {
    if (truth[static_cast<size_t>(i)].indoor) return truth[static_cast<size_t>(i)].indoor;
  }
  return std::nullopt;
}

ModeScore ScoreModes(const std::vector<EvalTrackPoint>& track,
                     const std::vector<EvalTruthPoint>& truth, int64_t from_ns, int64_t to_ns) {
  ModeScore m;
  for (int64_t t = from_ns; t <= to_ns; t += 1'000'000'000) {
    const auto want = TruthIndoorAt(truth, t);
    const auto got = TrackModeAt(track, t);
    if (!want || !got) continue;
    ++m.seconds;
    (*want ? m.truth_indoor_seconds : m.truth_outdoor_seconds) += 1;
    if (*got == Mode::kUnknown) {
      ++m.unknown;
    } else if ((*got == Mode::kIndoor) == *want) {
      ++m.correct;
    } else if (*want) {
      ++m.indoor_as_outdoor;
    } else {
      ++m.outdoor_as_indoor;
    }
  }
  return m;
}

std::vector<ModeTransition> ScoreTransitions(const std::vector<EvalTrackPoint>& track,
                                             const std::vector<EvalTruthPoint>& truth) {
  // The true changes of mode.
  std::vector<ModeTransition> out;
  std::optional<bool> current;
  for (const auto& r : truth) {
    if (!r.indoor) continue;
    if (current && *r.indoor != *current) out.push_back({r.t_ns, *r.indoor, std::nullopt});
    current = r.indoor;
  }
  const int64_t track_begin = track.front().t_ns, track_end = track.back().t_ns;
  for (size_t k = 0; k < out.size(); ++k) {
    ModeTransition& tr = out[k];
    if (tr.t_ns < track_begin || tr.t_ns > track_end) continue;  // outside the track: missed
    const Mode want = tr.to_indoor ? Mode::kIndoor : Mode::kOutdoor;
    const int64_t window_begin = k > 0 ? out[k - 1].t_ns : track_begin;
    const int64_t window_end = k + 1 < out.size() ? out[k + 1].t_ns : INT64_MAX;
    long i = HeldIndex(track, tr.t_ns);
    if (i >= 0 && track[static_cast<size_t>(i)].mode == want) {
      // Already switched: back to the start of the run in the new mode.
      while (i > 0) {
        const auto& prev = track[static_cast<size_t>(i - 1)];
        if (prev.t_ns <= window_begin || (prev.mode && *prev.mode != want)) break;
        --i;
      }
      tr.latency_ns = std::max(track[static_cast<size_t>(i)].t_ns, window_begin) - tr.t_ns;
      continue;
    }
    for (size_t j = static_cast<size_t>(i + 1); j < track.size(); ++j) {
      if (track[j].t_ns >= window_end) break;
      if (track[j].mode == want) {
        tr.latency_ns = track[j].t_ns - tr.t_ns;
        break;
      }
    }
  }
  return out;
}

}  // namespace

EvalTruthPoint TruthAt(const std::vector<EvalTruthPoint>& truth, int64_t t_ns) {
  const long i = HeldIndex(truth, t_ns);
  if (i < 0) return truth.front();
  const EvalTruthPoint& a = truth[static_cast<size_t>(i)];
  if (static_cast<size_t>(i) + 1 >= truth.size() || a.t_ns == t_ns) return a;
  const EvalTruthPoint& b = truth[static_cast<size_t>(i) + 1];
  EvalTruthPoint p = a;
  p.t_ns = t_ns;
  if (b.t_ns > a.t_ns) {
    const double f = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    p.lat_deg = a.lat_deg + f * (b.lat_deg - a.lat_deg);
    p.lon_deg = a.lon_deg + f * (b.lon_deg - a.lon_deg);
    if (a.distance_m && b.distance_m)
      p.distance_m = *a.distance_m + f * (*b.distance_m - *a.distance_m);
  }
  return p;
}

core::StatusOr<Evaluation> Evaluate(const std::vector<EvalTrackPoint>& track,
                                    const std::vector<EvalTruthPoint>& truth) {
  if (track.empty()) return core::FailedPrecondition("the track has no rows");
  if (truth.empty()) return core::FailedPrecondition("the truth has no rows");
  if (!Sorted(track)) return core::InvalidArgument("track not sorted by time");
  if (!Sorted(truth)) return core::InvalidArgument("truth not sorted by time");
  Evaluation e;
  e.track_rows = static_cast<int>(track.size());
  e.truth_rows = static_cast<int>(truth.size());

  std::vector<TrackPoint> geo;
  for (const auto& p : track) {
    if (p.lat_deg && p.lon_deg) {
      geo.push_back({p.t_ns, *p.lat_deg, *p.lon_deg, p.floor, p.accuracy_m});
    }
  }
  if (!geo.empty()) {
    std::vector<TruthPoint> points;
    bool all_distance = true;
    const EvalTruthPoint* last_scored = nullptr;
    for (const auto& r : truth) {
      all_distance = all_distance && r.distance_m.has_value();
      if (!r.score_position) continue;
      points.push_back({r.t_ns, r.lat_deg, r.lon_deg, r.floor});
      if (r.t_ns >= geo.front().t_ns && r.t_ns <= geo.back().t_ns) last_scored = &r;
    }
    auto score = ScoreTrack(geo, points);
    if (!score.ok()) return score.status();
    if (all_distance && last_scored != nullptr) {
      score->distance_m = *last_scored->distance_m - *truth.front().distance_m;
      score->final_pct_of_distance =
          score->distance_m > 0 ? 100.0 * score->final_m / score->distance_m : 0.0;
    }
    e.position = std::move(*score);
  }

  const bool truth_has_mode =
      std::any_of(truth.begin(), truth.end(), [](const auto& r) { return r.indoor.has_value(); });
  const bool track_has_mode =
      std::any_of(track.begin(), track.end(), [](const auto& p) { return p.mode.has_value(); });
  if (truth_has_mode && track_has_mode) {
    const int64_t from = std::max(track.front().t_ns, truth.front().t_ns);
    const int64_t to = std::min(track.back().t_ns, truth.back().t_ns);
    e.mode = ScoreModes(track, truth, from, to);
    e.transitions = ScoreTransitions(track, truth);
    SummariseTransitions(&e);
  }

  // Steps: the track's last count against the truth's at that time.
  const EvalTrackPoint* last_steps = nullptr;
  for (const auto& p : track) {
    if (p.step_count) last_steps = &p;
  }
  if (last_steps != nullptr) {
    for (long i = HeldIndex(truth, last_steps->t_ns); i >= 0; --i) {
      const auto& r = truth[static_cast<size_t>(i)];
      if (!r.step_count) continue;
      e.steps = StepScore{*r.step_count, *last_steps->step_count};
      break;
    }
  }
  return e;
}

Evaluation PoolEvaluations(const std::vector<Evaluation>& walks) {
  Evaluation all;
  PositionScore pos;
  int with_position = 0;
  double final_sum = 0.0, final_pct_sum = 0.0;
  double accuracy_sum_m = 0.0;  // reported accuracy summed over all accuracy points
  ModeScore mode;
  bool have_mode = false;
  StepScore steps;
  bool have_steps = false;
  for (const auto& w : walks) {
    all.track_rows += w.track_rows;
    all.truth_rows += w.truth_rows;
    if (w.position && w.position->points > 0) {
      const auto& p = *w.position;
      ++with_position;
      pos.errors_m.insert(pos.errors_m.end(), p.errors_m.begin(), p.errors_m.end());
      pos.distance_m += p.distance_m;
      pos.floor_points += p.floor_points;
      pos.floor_hits += p.floor_hits;
      pos.accuracy_points += p.accuracy_points;
      pos.within_accuracy += p.within_accuracy;
      accuracy_sum_m += p.mean_reported_accuracy_m * p.accuracy_points;
      final_sum += p.final_m;
      final_pct_sum += p.final_pct_of_distance;
    }
    if (w.mode) {
      have_mode = true;
      mode.seconds += w.mode->seconds;
      mode.correct += w.mode->correct;
      mode.truth_indoor_seconds += w.mode->truth_indoor_seconds;
      mode.truth_outdoor_seconds += w.mode->truth_outdoor_seconds;
      mode.indoor_as_outdoor += w.mode->indoor_as_outdoor;
      mode.outdoor_as_indoor += w.mode->outdoor_as_indoor;
      mode.unknown += w.mode->unknown;
    }
    all.transitions.insert(all.transitions.end(), w.transitions.begin(), w.transitions.end());
    if (w.steps) {
      have_steps = true;
      steps.truth_steps += w.steps->truth_steps;
      steps.track_steps += w.steps->track_steps;
    }
  }
  if (with_position > 0) {
    SummariseErrors(&pos);
    pos.final_m = final_sum / with_position;
    pos.final_pct_of_distance = final_pct_sum / with_position;
    if (pos.accuracy_points > 0) {
      pos.mean_reported_accuracy_m = accuracy_sum_m / pos.accuracy_points;
    }
    all.position = std::move(pos);
  }
  if (have_mode) all.mode = mode;
  if (have_steps) all.steps = steps;
  SummariseTransitions(&all);
  return all;
}

}  // namespace seamnav::client
