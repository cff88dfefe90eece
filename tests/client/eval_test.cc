#include "client/eval.h"

#include <cmath>

#include <gtest/gtest.h>

namespace seamnav::client {
namespace {

TEST(Eval, PercentilesAndInterpolation) {
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 75), 4.0);
  EXPECT_DOUBLE_EQ(Percentile({}, 75), 0.0);
  // A track moving north at 1e-5 deg/s; truth 1e-5 deg east of it.
  std::vector<TrackPoint> track;
  for (int i = 0; i <= 10; ++i) track.push_back({i * 1'000'000'000LL, 49.0 + i * 1e-5, 11.0, 0});
  std::vector<TruthPoint> truth;
  for (int i = 0; i <= 20; i += 2)
    truth.push_back({i * 500'000'000LL, 49.0 + i * 0.5e-5, 11.00001, i < 10 ? 0 : 1});
  truth.push_back({20'000'000'000LL, 49.0, 11.0, 0});  // after the track: not scored
  auto s = ScoreTrack(track, truth);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->points, 11);
  const double east_m = 1e-5 * 111320 * std::cos(49.0 * 3.14159265 / 180);
  EXPECT_NEAR(s->mean_m, east_m, 0.02);
  EXPECT_NEAR(s->p75_m, east_m, 0.02);
  EXPECT_EQ(s->floor_points, 11);
  EXPECT_EQ(s->floor_hits, 5);
  EXPECT_GT(s->distance_m, 10.0);
}

TEST(Eval, EmptyOrUnsortedTrackIsAnError) {
  EXPECT_FALSE(ScoreTrack({}, {{0, 1, 1, 0}}).ok());
  EXPECT_FALSE(ScoreTrack({{5, 1, 1, 0}, {1, 1, 1, 0}}, {}).ok());
}

// Truth outdoor 0-9 s, indoor 10-19 s, outdoor 20-39 s, one row a second.
std::vector<EvalTruthPoint> InOutTruth() {
  std::vector<EvalTruthPoint> truth;
  for (int t = 0; t < 40; ++t) {
    EvalTruthPoint p;
    p.t_ns = t * 1'000'000'000LL;
    p.lat_deg = 49.0 + t * 1e-5;
    p.lon_deg = 11.0;
    p.indoor = t >= 10 && t < 20;
    p.step_count = 2 * t;
    p.distance_m = 1.1 * t;
    truth.push_back(p);
  }
  return truth;
}

TEST(Evaluate, EarlyLateAndMissedTransitions) {
  // The track goes indoor 1 s early (at 9 s), never back outdoor.
  std::vector<EvalTrackPoint> track;
  for (int t = 0; t < 40; ++t) {
    EvalTrackPoint p;
    p.t_ns = t * 1'000'000'000LL;
    p.mode = t >= 9 ? core::detect::Mode::kIndoor : core::detect::Mode::kOutdoor;
    track.push_back(p);
  }
  auto e = Evaluate(track, InOutTruth());
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_FALSE(e->position.has_value());  // no geographic track points
  ASSERT_EQ(e->transitions.size(), 2u);
  ASSERT_TRUE(e->transitions[0].latency_ns.has_value());
  EXPECT_EQ(*e->transitions[0].latency_ns, -1'000'000'000);
  EXPECT_FALSE(e->transitions[1].latency_ns.has_value());
  EXPECT_EQ(e->missed_transitions, 1);
  EXPECT_DOUBLE_EQ(*e->mean_abs_latency_s, 1.0);
  EXPECT_EQ(e->mode->seconds, 40);
  EXPECT_EQ(e->mode->correct, 9 + 10);  // 0-8 s outdoor and 10-19 s indoor; 9 s and 20-39 s wrong
  EXPECT_EQ(e->mode->outdoor_as_indoor, 21);
  EXPECT_FALSE(e->steps.has_value());  // the track has no step counts
}

TEST(Evaluate, UnknownModeCountsAsWrongAndTruthInterpolates) {
  std::vector<EvalTrackPoint> track(3);
  for (int i = 0; i < 3; ++i) {
    track[i].t_ns = i * 10'000'000'000LL;
    track[i].mode = core::detect::Mode::kUnknown;
    track[i].step_count = 19 * i;
  }
  auto e = Evaluate(track, InOutTruth());
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->mode->correct, 0);
  EXPECT_EQ(e->mode->unknown, e->mode->seconds);
  ASSERT_TRUE(e->steps.has_value());
  EXPECT_EQ(e->steps->truth_steps, 40);
  EXPECT_EQ(e->steps->track_steps, 38);
  const auto mid = TruthAt(InOutTruth(), 2'500'000'000LL);
  EXPECT_NEAR(mid.lat_deg, 49.0 + 2.5e-5, 1e-12);
  EXPECT_NEAR(*mid.distance_m, 2.75, 1e-12);
  EXPECT_EQ(TruthAt(InOutTruth(), -5).t_ns, 0);  // clamped
  EXPECT_FALSE(Evaluate({}, InOutTruth()).ok());
  EXPECT_FALSE(Evaluate(track, {}).ok());
}

}  // namespace
}  // namespace seamnav::client
