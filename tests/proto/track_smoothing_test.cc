#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "proto/wire/convert.h"

namespace seamnav::wire {
namespace {

v1::TrackPoint Dr(int64_t t_ns, int64_t id, double off_deg, double e, double n) {
  v1::TrackPoint p;
  p.set_t_ns(t_ns);
  p.set_east_m(e);
  p.set_north_m(n);
  p.set_lat_deg(49.46);
  p.set_lon_deg(11.11);
  p.set_heading_deg(350.0);
  p.set_heading_absolute(true);
  p.set_step_count(t_ns);
  v1::DrAnchor* a = p.mutable_dr_anchor();
  a->set_id(id);
  a->set_east_m(0.0);
  a->set_north_m(0.0);
  a->set_offset_deg(off_deg);
  return p;
}

TEST(TrackSmoothing, StoredPointsTurnByTheirAnchorsLastOffset) {
  std::vector<v1::TrackPoint> track = {Dr(1, 7, 10.0, 0.0, 10.0), Dr(2, 7, 100.0, 30.0, 0.0)};
  v1::TrackPoint fused;
  fused.set_t_ns(3);
  fused.set_east_m(1.0);
  track.push_back(fused);
  SmoothTrack(&track);
  // 90 deg clockwise: (0, 10) -> (10, 0); heading 350 -> 80.
  EXPECT_NEAR(track[0].east_m(), 10.0, 1e-9);
  EXPECT_NEAR(track[0].north_m(), 0.0, 1e-9);
  EXPECT_NEAR(track[0].heading_deg(), 80.0, 1e-9);
  EXPECT_GT(track[0].lon_deg(), 11.11);
  EXPECT_LT(track[0].lat_deg(), 49.46);
  EXPECT_DOUBLE_EQ(track[0].dr_anchor().offset_deg(), 100.0);
  EXPECT_EQ(track[0].step_count(), 1);  // the rest stays
  EXPECT_DOUBLE_EQ(track[1].east_m(), 30.0);
  EXPECT_DOUBLE_EQ(track[2].east_m(), 1.0);
  EXPECT_FALSE(track[2].has_dr_anchor());
}

// Stored points are smoothed by their own times: points 30-40 s before their
// anchor's offset changed keep their own (the offset 20 s later was the same).
TEST(TrackSmoothing, StoredPointsUseTheirTimesForTheLag) {
  constexpr int64_t kS = 1'000'000'000;
  std::vector<v1::TrackPoint> track = {Dr(0, 7, 10.0, 0.0, 10.0), Dr(10 * kS, 7, 10.0, 0.0, 20.0),
                                       Dr(40 * kS, 7, 100.0, 30.0, 0.0)};
  SmoothTrack(&track);
  EXPECT_DOUBLE_EQ(track[0].east_m(), 0.0);
  EXPECT_DOUBLE_EQ(track[0].north_m(), 10.0);
  EXPECT_DOUBLE_EQ(track[0].dr_anchor().offset_deg(), 10.0);
  EXPECT_DOUBLE_EQ(track[1].dr_anchor().offset_deg(), 10.0);
  EXPECT_DOUBLE_EQ(track[2].dr_anchor().offset_deg(), 100.0);
}

}  // namespace
}  // namespace seamnav::wire
