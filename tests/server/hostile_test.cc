// Requests that used to crash, hang or bloat the server, against a real
// seamnav-server process over loopback: each is refused by name and the
// server goes on answering.
#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "client/client.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"
#include "tests/util/batches.h"
#include "tests/util/server_process.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

using testing::ServerProcess;
using testing::TempDir;

using testing::OpenWithStart;

// A stored session with some points; returns its id.
std::string WalkAFewSeconds(const std::shared_ptr<grpc::Channel>& channel, int seconds) {
  auto stream = client::SessionStream::Open(channel, OpenWithStart("phone-h"));
  EXPECT_TRUE(stream.ok());
  if (!stream.ok()) return "";
  for (int s = 0; s < seconds; ++s) {
    EXPECT_TRUE(
        (*stream)
            ->Send(testing::StillSecond(static_cast<uint64_t>(s + 1), (s + 1) * 1'000'000'000LL))
            .ok());
  }
  EXPECT_TRUE((*stream)->Close().ok());
  return (*stream)->session_id();
}

class Hostile : public ::testing::Test {
 protected:
  void Start(std::vector<std::string> extra = {}) {
    dir_ = TempDir("hostile");
    extra.push_back("--no-ocr");
    ASSERT_TRUE(server_.Start(dir_ + "/s.db", 0, extra)) << server_.error();
    channel_ = client::Connect(server_.address());
  }
  void ExpectAlive() {
    // The server may have closed the offending connection; a new one must
    // be answered (within the client's reconnect backoff).
    core::Status s;
    for (int attempt = 0; attempt < 20; ++attempt) {
      s = client::CheckHealth(client::Connect(server_.address()));
      if (s.ok()) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    ADD_FAILURE() << "the server stopped answering: " << s.ToString();
  }

  std::string dir_;
  ServerProcess server_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(Hostile, ATinyPlaybackSpeedIsRefusedByName) {
  Start();
  const std::string session = WalkAFewSeconds(channel_, 3);
  auto tracks = v1::Tracks::NewStub(channel_);
  for (double speed : {1e-9, 1e-4, -1.0, 2e6}) {
    grpc::ClientContext context;
    v1::GetTrackRequest request;
    request.set_session_id(session);
    request.set_playback_speed(speed);
    auto reader = tracks->GetTrack(&context, request);
    v1::TrackChunk chunk;
    while (reader->Read(&chunk)) {
    }
    const grpc::Status s = reader->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << speed;
    EXPECT_NE(s.error_message().find("playback_speed"), std::string::npos) << s.error_message();
  }
  ExpectAlive();
  // The slowest speed accepted plays at its pace: the first chunk comes at once.
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::GetTrackRequest request;
  request.set_session_id(session);
  request.set_playback_speed(1e-3);
  auto reader = tracks->GetTrack(&context, request);
  v1::TrackChunk chunk;
  ASSERT_TRUE(reader->Read(&chunk));
  EXPECT_GE(chunk.points_size(), 1);
  context.TryCancel();
  reader->Finish();
  ExpectAlive();
}

TEST_F(Hostile, AnAbandonedPacedPlaybackDoesNotHoldShutdownPastTheGrace) {
  Start({"--shutdown-grace-ms", "1000"});
  const std::string session = WalkAFewSeconds(channel_, 5);
  auto tracks = v1::Tracks::NewStub(channel_);
  grpc::ClientContext context;
  v1::GetTrackRequest request;
  request.set_session_id(session);
  request.set_playback_speed(1e-3);  // the next chunk is hours away
  auto reader = tracks->GetTrack(&context, request);
  v1::TrackChunk chunk;
  ASSERT_TRUE(reader->Read(&chunk));
  const auto t0 = std::chrono::steady_clock::now();
  const int status = server_.Terminate();
  const double took_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(status, 0);
  // The grace is 1 s; saving state and closing the store take well under 5.
  EXPECT_LT(took_s, 6.0);
  context.TryCancel();
  reader->Finish();
}

TEST_F(Hostile, DeeplyNestedMapDocumentsAreRefusedBeforeParsing) {
  Start();
  auto maps = v1::Maps::NewStub(channel_);
  std::string doc =
      "{\"type\":\"FeatureCollection\",\"features\":[{\"type\":\"Feature\","
      "\"geometry\":{\"type\":\"Point\",\"coordinates\":";
  doc += std::string(100'000, '[') + "0" + std::string(100'000, ']') + "}}]}";
  grpc::ClientContext context;
  v1::ImportMapRequest request;
  request.set_geojson(doc);
  v1::ImportMapResponse response;
  const grpc::Status s = maps->ImportMap(&context, request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("deeper than 64"), std::string::npos) << s.error_message();
  ExpectAlive();
}

TEST_F(Hostile, ABatchOverTheMessageLimitIsRefusedAndTheStreamGoesOn) {
  Start({"--max-message-bytes", "65536"});
  auto stream = client::SessionStream::Open(channel_, OpenWithStart("phone-big"));
  ASSERT_TRUE(stream.ok()) << stream.status().ToString();
  std::vector<v1::BatchUpdate> updates;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  ASSERT_TRUE((*stream)->Send(testing::StillSecond(1, 1'000'000'000)).ok());
  v1::SensorBatch big = testing::StillSecond(2, 2'000'000'000);
  auto* door = big.add_doors();
  door->set_t_ns(2'000'000'000);
  door->set_text(std::string(100'000, 'x'));  // ~100 KB: over 64 KiB, under twice that
  ASSERT_TRUE((*stream)->Send(big).ok());
  ASSERT_TRUE((*stream)->Send(testing::StillSecond(2, 2'000'000'000)).ok());
  ASSERT_TRUE((*stream)->Close().ok());
  ASSERT_EQ(updates.size(), 3u);
  EXPECT_FALSE(updates[0].has_problem());
  ASSERT_TRUE(updates[1].has_problem());
  EXPECT_EQ(updates[1].sequence(), 2u);
  EXPECT_NE(updates[1].problem().message().find("limit is 65536"), std::string::npos)
      << updates[1].problem().message();
  EXPECT_FALSE(updates[2].has_problem()) << updates[2].problem().message();
  EXPECT_EQ(updates[2].sequence(), 2u);
  ExpectAlive();
}

TEST_F(Hostile, HugeRequestHeadersAreRefusedAndTheServerGoesOn) {
  Start();
  auto maps = v1::Maps::NewStub(channel_);
  for (int attempt = 0; attempt < 3; ++attempt) {
    grpc::ClientContext context;
    context.AddMetadata("x-filler", std::string(200'000, 'a'));
    v1::ListBuildingsRequest request;
    v1::ListBuildingsResponse response;
    const grpc::Status s = maps->ListBuildings(&context, request, &response);
    EXPECT_FALSE(s.ok());
  }
  ExpectAlive();
  grpc::ClientContext context;
  v1::ListBuildingsRequest request;
  v1::ListBuildingsResponse response;
  EXPECT_TRUE(maps->ListBuildings(&context, request, &response).ok());
}

TEST_F(Hostile, AJumpFarAheadInTimeIsRefusedNotWalkedSecondBySecond) {
  Start();
  auto stream = client::SessionStream::Open(channel_, OpenWithStart("phone-jump"));
  ASSERT_TRUE(stream.ok());
  std::vector<v1::BatchUpdate> updates;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  ASSERT_TRUE((*stream)->Send(testing::StillSecond(1, 1'000'000'000)).ok());
  ASSERT_TRUE((*stream)->Send(testing::StillSecond(2, 1'000'001'000'000'000)).ok());  // +1e6 s
  ASSERT_TRUE((*stream)->Send(testing::StillSecond(2, 2'000'000'000)).ok());
  ASSERT_TRUE((*stream)->Close().ok());
  ASSERT_EQ(updates.size(), 3u);
  ASSERT_TRUE(updates[1].has_problem());
  EXPECT_NE(updates[1].problem().message().find("t0_ns"), std::string::npos);
  EXPECT_EQ(updates[1].points_size(), 0);
  EXPECT_FALSE(updates[2].has_problem());
  EXPECT_LE(updates[2].points_size(), 3);
}

// Not hostile, but a race only a busy stream shows: with one batch in flight
// per stream, every commit restarts the paused read from the store's writer
// thread while the reaction thread may still be applying the batch it read;
// two batches of one stream must never be applied at once (the later one
// would be refused as a gap, and every one after it).
TEST_F(Hostile, APipelinedStreamHasEveryBatchAppliedInOrder) {
  Start({"--max-inflight-batches", "1"});
  // Busy threads beside the server, so its threads are preempted in the
  // middle of what they do (the race needs that on an idle machine).
  std::atomic<bool> stop{false};
  std::vector<std::thread> hogs;
  for (int i = 0; i < 4; ++i) {
    hogs.emplace_back([&stop] {
      volatile uint64_t x = 0;
      while (!stop.load(std::memory_order_relaxed)) x = x + 1;
    });
  }
  struct Join {
    std::atomic<bool>& stop;
    std::vector<std::thread>& threads;
    ~Join() {
      stop = true;
      for (auto& t : threads) t.join();
    }
  } join{stop, hogs};
  for (int round = 0; round < 3; ++round) {
    client::StreamOptions options;
    options.max_inflight = 16;
    auto stream = client::SessionStream::Open(
        channel_, OpenWithStart("phone-pipe-" + std::to_string(round)), options);
    ASSERT_TRUE(stream.ok());
    int problems = 0;
    std::string first_problem;
    (*stream)->set_on_update([&](const v1::BatchUpdate& u) {
      if (u.has_problem() && problems++ == 0) first_problem = u.problem().message();
    });
    constexpr int kBatches = 600;
    for (int seq = 1; seq <= kBatches; ++seq) {
      v1::SensorBatch b;
      b.set_sequence(static_cast<uint64_t>(seq));
      b.set_t0_ns(seq * 20'000'000LL);
      auto* a = b.mutable_accel_mps2();
      a->add_dt_ns(0);
      a->add_x(0.1f);
      a->add_y(0.2f);
      a->add_z(9.8f);
      ASSERT_TRUE((*stream)->Send(b).ok());
    }
    ASSERT_TRUE((*stream)->Close().ok());
    EXPECT_EQ(problems, 0) << first_problem;
    auto tracks = v1::Tracks::NewStub(channel_);
    grpc::ClientContext context;
    v1::ListSessionsRequest request;
    request.set_device_id("phone-pipe-" + std::to_string(round));
    v1::ListSessionsResponse response;
    ASSERT_TRUE(tracks->ListSessions(&context, request, &response).ok());
    ASSERT_EQ(response.sessions_size(), 1);
    EXPECT_EQ(response.sessions(0).last_sequence(), static_cast<uint64_t>(kBatches));
  }
}

TEST_F(Hostile, KnowingASessionIdIsNotEnoughToTakeTheSessionOver) {
  Start();
  auto owner = client::SessionStream::Open(channel_, OpenWithStart("phone-owner"));
  ASSERT_TRUE(owner.ok());
  ASSERT_TRUE((*owner)->Send(testing::StillSecond(1, 1'000'000'000)).ok());
  EXPECT_EQ((*owner)->resume_secret().size(), 64u);
  for (const std::string& guess : {std::string(), std::string(64, 'a')}) {
    auto stub = v1::Navigation::NewStub(client::Connect(server_.address()));
    grpc::ClientContext context;
    auto raw = stub->Navigate(&context);
    v1::NavigateRequest first;
    first.mutable_resume()->set_session_id((*owner)->session_id());
    first.mutable_resume()->set_resume_secret(guess);
    ASSERT_TRUE(raw->Write(first));
    raw->WritesDone();
    v1::NavigateResponse r;
    EXPECT_FALSE(raw->Read(&r));
    const grpc::Status s = raw->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << s.error_message();
  }
  // The owner's stream goes on as if nothing happened.
  std::vector<v1::BatchUpdate> updates;
  (*owner)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  for (uint64_t seq = 2; seq <= 4; ++seq) {
    ASSERT_TRUE(
        (*owner)->Send(testing::StillSecond(seq, static_cast<int64_t>(seq) * 1'000'000'000)).ok());
  }
  ASSERT_TRUE((*owner)->Close().ok());
  EXPECT_EQ((*owner)->reconnects(), 0);
  for (const auto& u : updates) EXPECT_FALSE(u.has_problem()) << u.problem().message();
}

}  // namespace
}  // namespace seamnav
