// The session engine against hostile batches: whatever the times say, one
// batch costs bounded work and answers with a bounded number of points.
#include "session/session_engine.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <limits>
#include <string>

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

// A session started at a known pose, heading east.
SessionParams Params() {
  SessionParams params;
  core::StartPose start;
  start.lat_deg = 51.75;
  start.lon_deg = -1.25;
  start.heading_deg = 90.0;
  params.start = start;
  return params;
}

std::unique_ptr<SessionEngine> Engine() {
  auto engine = SessionEngine::Create(Params());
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

TEST(DoorStartPose, IsAnIndoorFixAtTheDoorWithItsLevelAndHeading) {
  core::map::StartPose door;
  door.level = 2;
  door.geodetic = {49.46, 11.11, 321.0};
  door.heading_deg = 135.0;
  const core::StartPose s = DoorStartPose(door, 1.5);
  EXPECT_EQ(s.lat_deg, 49.46);
  EXPECT_EQ(s.lon_deg, 11.11);
  EXPECT_EQ(s.alt_m, 321.0);
  EXPECT_EQ(s.floor, 2);
  EXPECT_EQ(s.heading_deg, 135.0);
  EXPECT_EQ(s.accuracy_m, 1.5);
  EXPECT_TRUE(s.indoors);  // a door number read on an indoor map
}

TEST(SessionParamsFromOpen, IdentifiersWithControlOrBidiCharactersAreRefusedByField) {
  auto refused = [](const std::string& device, const std::string& building) {
    v1::OpenSession open;
    open.set_device_id(device);
    if (!building.empty()) open.set_building_id(building);
    SessionParams params;
    return ParamsFromOpen(open, &params);
  };
  EXPECT_TRUE(refused("phone-1", "").ok());
  EXPECT_TRUE(refused("t\xc3\xa9l\xc3\xa9phone", "campus").ok());  // UTF-8 is fine
  const core::Status newline = refused("phone\n[info] forged line", "");
  EXPECT_EQ(newline.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(newline.message().find("open.device_id: control character 0x0a at byte 5"),
            std::string::npos)
      << newline.message();
  EXPECT_FALSE(refused(std::string("ph\0ne", 5), "").ok());
  EXPECT_FALSE(refused("phone\x1b[31m", "").ok());
  const core::Status bidi = refused("phone",
                                    "campus\xe2\x80\xae"
                                    "evil");
  EXPECT_NE(bidi.message().find("open.building_id: a bidirectional"), std::string::npos)
      << bidi.message();
  EXPECT_FALSE(refused("x\xe2\x81\xa6y", "").ok());
  EXPECT_FALSE(refused("x\xe2\x81\xa9y", "").ok());     // U+2069, the last isolate
  EXPECT_FALSE(refused("phone\xe2\x80\xae", "").ok());  // an override as the last bytes
  EXPECT_FALSE(refused("phone\x7f", "").ok());          // DEL
  EXPECT_TRUE(refused("x\xe2\x80\xa9y", "").ok());      // U+2029 is not a bidi control
  EXPECT_TRUE(refused(std::string(128, 'a'), "").ok());
  EXPECT_FALSE(refused(std::string(129, 'a'), "").ok());
  EXPECT_FALSE(refused("", "").ok());
}

TEST(SessionEngineSnapshot, ACorruptForeignOrNewerSnapshotIsRefusedWithItsReason) {
  auto engine = Engine();
  v1::BatchUpdate update;
  ASSERT_TRUE(engine->Apply(StillSecond(1, 1'000'000'000), &update).ok());
  const std::string state = engine->SaveState();
  ASSERT_TRUE(SessionEngine::Restore(Params(), state).ok());
  std::string flipped = state;
  flipped[state.size() / 2] = static_cast<char>(flipped[state.size() / 2] ^ 0x01);
  auto corrupt = SessionEngine::Restore(Params(), flipped);
  ASSERT_FALSE(corrupt.ok());
  EXPECT_EQ(corrupt.status().code(), core::StatusCode::kDataLoss);
  // The engine's own checksum, over everything but itself (the navigator's
  // state inside has one of its own).
  EXPECT_NE(
      corrupt.status().message().find("checksum mismatch over " +
                                      std::to_string(state.size() - sizeof(uint64_t)) + " bytes"),
      std::string::npos)
      << corrupt.status().message();
  std::string foreign = state;
  foreign[0] = static_cast<char>(foreign[0] ^ 0x01);  // the magic
  auto other = SessionEngine::Restore(Params(), foreign);
  ASSERT_FALSE(other.ok());
  EXPECT_NE(other.status().message().find("not a session snapshot"), std::string::npos)
      << other.status().message();
  std::string newer = state;
  newer[4] = static_cast<char>(newer[4] + 1);  // the format version, after the magic
  auto later = SessionEngine::Restore(Params(), newer);
  ASSERT_FALSE(later.ok());
  EXPECT_EQ(later.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_NE(later.status().message().find("session format version"), std::string::npos)
      << later.status().message();
  EXPECT_FALSE(SessionEngine::Restore(Params(), state.substr(0, 10)).ok());  // truncated
}

}  // namespace
}  // namespace seamnav::session
