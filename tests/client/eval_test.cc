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
  for (int i = 0; i <= 20; i += 2) truth.push_back({i * 500'000'000LL, 49.0 + i * 0.5e-5, 11.00001, i < 10 ? 0 : 1});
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

}  // namespace
}  // namespace seamnav::client
