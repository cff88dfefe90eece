// The session engine against hostile batches: whatever the times say, one
// batch costs bounded work and answers with a bounded number of points.
#include "session/session_engine.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>

#include "proto/wire/batch_codec.h"

namespace seamnav::session {
namespace {

// One second of a phone lying still at 50 Hz, from t0_ns.
v1::SensorBatch StillSecond(uint64_t sequence, int64_t t0_ns) {
  wire::BatchBuilder builder;
  for (int i = 0; i < 50; ++i) {
    const int64_t t = t0_ns + i * 20'000'000;
    builder.Add(core::AccelSample{t, Eigen::Vector3d(0, 0, 9.81)});
    builder.Add(core::GyroSample{t, Eigen::Vector3d::Zero()});
  }
  return builder.Take(sequence);
}

std::unique_ptr<SessionEngine> Engine() {
  SessionParams params;
  core::StartPose start;
  start.lat_deg = 51.75;
  start.lon_deg = -1.25;
  start.heading_deg = 90.0;
  params.start = start;
  auto engine = SessionEngine::Create(std::move(params));
  EXPECT_TRUE(engine.ok()) << engine.status().ToString();
  return std::move(*engine);
}

TEST(SessionEngineHostile, ATimeJumpPastTheMaximumGapIsRefusedByField) {
  auto engine = Engine();
  v1::BatchUpdate update;
  ASSERT_TRUE(engine->Apply(StillSecond(1, 1'000'000'000), &update).ok());
  // A million seconds later: refused, not a point per second of the gap.
  update.Clear();
  const core::Status jumped = engine->Apply(StillSecond(2, 1'000'001'000'000'000), &update);
  EXPECT_EQ(jumped.code(), core::StatusCode::kInvalidArgument) << jumped.ToString();
  EXPECT_NE(jumped.message().find("t0_ns"), std::string::npos) << jumped.message();
  EXPECT_EQ(update.points_size(), 0);
  // The session goes on from where it was.
  update.Clear();
  ASSERT_TRUE(engine->Apply(StillSecond(2, 2'000'000'000), &update).ok());
  EXPECT_LE(update.points_size(), 3);
}

TEST(SessionEngineHostile, AGapWithinTheMaximumIsAccepted) {
  auto engine = Engine();
  v1::BatchUpdate update;
  ASSERT_TRUE(engine->Apply(StillSecond(1, 1'000'000'000), &update).ok());
  update.Clear();
  // Ten minutes in a pocket with the app paused: a legitimate pause.
  ASSERT_TRUE(engine->Apply(StillSecond(2, 601'000'000'000), &update).ok());
  EXPECT_LE(update.points_size(), 700);
}

TEST(SessionEngineHostile, TimesNearTheEndOfTheClockAreRefused) {
  auto engine = Engine();
  v1::BatchUpdate update;
  const int64_t near_end = std::numeric_limits<int64_t>::max() - 500'000'000;
  const core::Status s = engine->Apply(StillSecond(1, near_end), &update);
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("t0_ns"), std::string::npos) << s.message();
  EXPECT_EQ(update.points_size(), 0);
  // A sane batch afterwards works.
  update.Clear();
  ASSERT_TRUE(engine->Apply(StillSecond(1, 1'000'000'000), &update).ok());
}

TEST(SessionEngineHostile, AFirstBatchFarFromTheClocksStartCostsNoBacklog) {
  // A phone up for a year: the first batch's time is large, and that is
  // fine (no point per second since zero).
  auto engine = Engine();
  v1::BatchUpdate update;
  const int64_t year = 365LL * 24 * 3600 * 1'000'000'000;
  ASSERT_TRUE(engine->Apply(StillSecond(1, year), &update).ok());
  EXPECT_LE(update.points_size(), 3);
}

}  // namespace
}  // namespace seamnav::session
