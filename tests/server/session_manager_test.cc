// The session layer without gRPC: a real SQLite store (a temporary file),
// the manager, and streams that are plain objects.
#include "server/sessions/session_manager.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_set>
#include <vector>

#include "proto/wire/batch_codec.h"
#include "proto/wire/batch_pack.h"
#include "server/sessions/canonical_code.h"
#include "server/sessions/map_catalog.h"
#include "server/sessions/tracks.h"
#include "server/storage/sqlite.h"
#include "server/storage/store.h"

namespace seamnav::server {
namespace {

// A stream as the session layer sees it: records why it was aborted.
class FakeStream final : public StreamOwner {
 public:
  void Abort(const core::Status& status) override {
    std::lock_guard<std::mutex> lock(mu);
    aborts.push_back(status);
  }
  std::vector<core::Status> Aborts() {
    std::lock_guard<std::mutex> lock(mu);
    return aborts;
  }

 private:
  std::mutex mu;
  std::vector<core::Status> aborts;
};

// One second of a phone lying still at 50 Hz.
v1::SensorBatch StillSecond(uint64_t sequence) {
  wire::BatchBuilder builder;
  const int64_t t0 = static_cast<int64_t>(sequence - 1) * 1'000'000'000;
  for (int i = 0; i < 50; ++i) {
    const int64_t t = t0 + i * 20'000'000;
    builder.Add(core::AccelSample{t, Eigen::Vector3d(0, 0, 9.81)});
    builder.Add(core::GyroSample{t, Eigen::Vector3d::Zero()});
  }
  return builder.Take(sequence);
}

class SessionManagerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("seamnav_session_manager_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    storage::StoreOptions store_options;
    store_options.path = (dir_ / "s.db").string();
    auto store = storage::Store::Open(store_options);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    store_ = std::move(*store);
    maps_ = std::make_unique<MapCatalog>(store_.get());
    ASSERT_TRUE(maps_->Load().ok());
    ServiceOptions options;
    options.workers = 1;
    options.max_sessions = 2;
    manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  }
  void TearDown() override {
    manager_.reset();
    maps_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }

  std::shared_ptr<LiveSession> Open(const std::shared_ptr<StreamOwner>& stream,
                                    v1::SessionOpened* reply) {
    v1::OpenSession open;
    open.set_device_id("phone-1");
    open.mutable_start()->set_lat_deg(51.75);
    open.mutable_start()->set_lon_deg(-1.25);
    open.mutable_start()->set_heading_deg(90);
    std::shared_ptr<LiveSession> session;
    const core::Status s = manager_->Open(Principal{}, open, stream, &session, reply);
    EXPECT_TRUE(s.ok()) << s.ToString();
    return session;
  }

  // Applies a batch and waits for its answer.
  core::StatusOr<v1::BatchUpdate> Apply(const std::shared_ptr<LiveSession>& session,
                                        const StreamOwner* stream, const v1::SensorBatch& batch) {
    return Apply_(*manager_, session, stream, batch);
  }

  // Apply on any manager.
  static core::StatusOr<v1::BatchUpdate> Apply_(SessionManager& manager,
                                                const std::shared_ptr<LiveSession>& session,
                                                const StreamOwner* stream,
                                                const v1::SensorBatch& batch) {
    std::promise<core::StatusOr<v1::BatchUpdate>> answer;
    auto got = answer.get_future();
    manager.ApplyBatch(session, stream, batch, [&](core::StatusOr<v1::BatchUpdate> update) {
      answer.set_value(std::move(update));
    });
    return got.get();
  }

  std::filesystem::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<MapCatalog> maps_;
  std::unique_ptr<SessionManager> manager_;
};

TEST_F(SessionManagerTest, AnAppliedBatchIsAnsweredOnceCommitted) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_NE(session, nullptr);
  EXPECT_EQ(opened.session_id().size(), 32u);

  int points = 0;
  for (uint64_t seq = 1; seq <= 3; ++seq) {
    auto update = Apply(session, stream.get(), StillSecond(seq));
    ASSERT_TRUE(update.ok()) << update.status().ToString();
    EXPECT_EQ(update->sequence(), seq);
    EXPECT_FALSE(update->has_problem());
    EXPECT_FALSE(update->duplicate());
    points += update->points_size();
    // Answered means durable: the store has it now.
    auto record = store_->LoadSession(opened.session_id());
    ASSERT_TRUE(record.ok());
    EXPECT_EQ(record->last_sequence, static_cast<int64_t>(seq));
    EXPECT_EQ(record->point_count, points);
  }
  EXPECT_GT(points, 0);
  EXPECT_EQ(manager_->counters().batches.load(), 3);
}

TEST_F(SessionManagerTest, DuplicatesAndGapsAreAnsweredWithoutApplying) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(1)).ok());

  auto duplicate = Apply(session, stream.get(), StillSecond(1));
  ASSERT_TRUE(duplicate.ok());
  EXPECT_TRUE(duplicate->duplicate());
  EXPECT_EQ(duplicate->points_size(), 0);

  auto gap = Apply(session, stream.get(), StillSecond(3));
  ASSERT_TRUE(gap.ok());
  ASSERT_TRUE(gap->has_problem());
  EXPECT_EQ(gap->problem().code(), CanonicalCode(core::StatusCode::kFailedPrecondition));
  EXPECT_NE(gap->problem().message().find("expected 2"), std::string::npos)
      << gap->problem().message();

  auto zero = Apply(session, stream.get(), StillSecond(1));
  ASSERT_TRUE(zero.ok());
  auto batch = StillSecond(2);
  batch.set_sequence(0);
  auto refused = Apply(session, stream.get(), batch);
  ASSERT_TRUE(refused.ok());
  EXPECT_EQ(refused->problem().code(), CanonicalCode(core::StatusCode::kInvalidArgument));

  auto record = store_->LoadSession(opened.session_id());
  ASSERT_TRUE(record.ok());
  EXPECT_EQ(record->last_sequence, 1);
  EXPECT_EQ(manager_->counters().duplicates.load(), 2);
  EXPECT_EQ(manager_->counters().refused_batches.load(), 2);
}

TEST_F(SessionManagerTest, ResumingElsewhereAbortsTheOldStreamAndRefusesItsBatches) {
  auto first = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(first, &opened);
  ASSERT_TRUE(Apply(session, first.get(), StillSecond(1)).ok());

  auto second = std::make_shared<FakeStream>();
  v1::ResumeSession resume;
  resume.set_session_id(opened.session_id());
  resume.set_resume_secret(opened.resume_secret());
  std::shared_ptr<LiveSession> resumed;
  v1::SessionOpened reply;
  ASSERT_TRUE(manager_->Resume(Principal{}, resume, second, &resumed, &reply).ok());
  EXPECT_TRUE(reply.resumed());
  EXPECT_EQ(reply.last_sequence(), 1u);
  EXPECT_EQ(resumed, session);  // the live one, not a rebuild

  const auto aborts = first->Aborts();
  ASSERT_EQ(aborts.size(), 1u);
  EXPECT_EQ(aborts[0].code(), core::StatusCode::kAborted);
  EXPECT_TRUE(second->Aborts().empty());

  auto late = Apply(session, first.get(), StillSecond(2));
  ASSERT_FALSE(late.ok());
  EXPECT_EQ(late.status().code(), core::StatusCode::kAborted);
  auto next = Apply(resumed, second.get(), StillSecond(2));
  ASSERT_TRUE(next.ok()) << next.status().ToString();
  EXPECT_EQ(next->sequence(), 2u);
  EXPECT_FALSE(next->has_problem());
}

TEST_F(SessionManagerTest, AResumeWithoutTheSecretTakesNothingOver) {
  auto owner = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(owner, &opened);
  EXPECT_EQ(opened.resume_secret().size(), 64u);
  ASSERT_TRUE(Apply(session, owner.get(), StillSecond(1)).ok());

  auto thief = std::make_shared<FakeStream>();
  for (const std::string& guess :
       {std::string(), std::string(64, '0'), opened.resume_secret().substr(0, 63) + "x"}) {
    v1::ResumeSession resume;
    resume.set_session_id(opened.session_id());
    resume.set_resume_secret(guess);
    std::shared_ptr<LiveSession> taken;
    v1::SessionOpened reply;
    const core::Status s = manager_->Resume(Principal{}, resume, thief, &taken, &reply);
    EXPECT_EQ(s.code(), core::StatusCode::kPermissionDenied) << s.ToString();
    EXPECT_NE(s.message().find("resume_secret"), std::string::npos) << s.message();
    EXPECT_EQ(taken, nullptr);
  }
  // The owner's stream was not touched and goes on.
  EXPECT_TRUE(owner->Aborts().empty());
  auto next = Apply(session, owner.get(), StillSecond(2));
  ASSERT_TRUE(next.ok()) << next.status().ToString();
  EXPECT_FALSE(next->has_problem());
  // Secrets differ per session.
  v1::SessionOpened other;
  ASSERT_NE(Open(owner, &other), nullptr);
  EXPECT_NE(other.resume_secret(), opened.resume_secret());
}

TEST_F(SessionManagerTest, LimitsAndDrainingAreRefusedWithServiceCodes) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened reply;
  ASSERT_NE(Open(stream, &reply), nullptr);
  ASSERT_NE(Open(stream, &reply), nullptr);
  v1::OpenSession open;
  open.set_device_id("phone-3");
  std::shared_ptr<LiveSession> session;
  core::Status full = manager_->Open(Principal{}, open, stream, &session, &reply);
  EXPECT_EQ(full.code(), core::StatusCode::kResourceExhausted) << full.ToString();
  EXPECT_EQ(CanonicalCode(full.code()), 8);  // gRPC's RESOURCE_EXHAUSTED

  manager_->BeginDrain();
  core::Status draining = manager_->Open(Principal{}, open, stream, &session, &reply);
  EXPECT_EQ(draining.code(), core::StatusCode::kUnavailable);
  v1::ResumeSession resume;
  resume.set_session_id("0123");
  EXPECT_EQ(manager_->Resume(Principal{}, resume, stream, &session, &reply).code(),
            core::StatusCode::kUnavailable);
}

TEST_F(SessionManagerTest, OneTenantOrOneKeyCannotTakeEverySlot) {
  ServiceOptions options;
  options.workers = 1;
  options.max_sessions = 10;
  options.max_sessions_per_tenant = 3;
  options.max_sessions_per_key = 2;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  auto open_as = [&](const Principal& principal, std::string* id = nullptr) {
    v1::OpenSession open;
    open.set_device_id("phone");
    std::shared_ptr<LiveSession> session;
    v1::SessionOpened reply;
    const core::Status s = manager_->Open(principal, open, stream, &session, &reply);
    if (id != nullptr) *id = reply.session_id();
    return s;
  };
  const Principal k1{"acme", Role::kDevice, "k1"}, k2{"acme", Role::kDevice, "k2"};
  const Principal other{"other", Role::kDevice, "k3"};
  std::string first;
  ASSERT_TRUE(open_as(k1, &first).ok());
  ASSERT_TRUE(open_as(k1).ok());
  core::Status refused = open_as(k1);
  EXPECT_EQ(refused.code(), core::StatusCode::kResourceExhausted);
  EXPECT_EQ(refused.message(), "key k1 holds 2 live sessions (the limit per key, 2)");
  ASSERT_TRUE(open_as(k2).ok());  // the tenant's third
  refused = open_as(k2);
  EXPECT_EQ(refused.code(), core::StatusCode::kResourceExhausted);
  EXPECT_EQ(refused.message(), "tenant acme holds 3 live sessions (the limit per tenant, 3)");
  // Another tenant is not locked out.
  ASSERT_TRUE(open_as(other).ok());
  ASSERT_TRUE(open_as(other).ok());
  EXPECT_EQ(manager_->live_sessions(), 5);
  // A session that leaves memory frees its slot.
  v1::DeleteSessionResponse deleted;
  ASSERT_TRUE(manager_->Delete(Principal{"acme", Role::kAdmin, "a1"}, first, &deleted).ok());
  EXPECT_TRUE(open_as(k1).ok());
  EXPECT_FALSE(open_as(k2).ok());  // the tenant is full again

  options.max_sessions_per_tenant = -1;
  EXPECT_EQ(options.Validate().message(), "max_sessions_per_tenant must be >= 0 (0: no limit)");
}

TEST_F(SessionManagerTest, ABatchOverTheRateQuotaIsRefusedUnappliedAndGoesInLater) {
  ServiceOptions options;
  options.workers = 1;
  options.quotas.max_batches_per_s_per_key = 1;  // 30 at once
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  v1::OpenSession open;
  open.set_device_id("phone");
  std::shared_ptr<LiveSession> session;
  v1::SessionOpened reply;
  const Principal k1{"acme", Role::kDevice, "k1"};
  ASSERT_TRUE(manager_->Open(k1, open, stream, &session, &reply).ok());
  for (uint64_t seq = 1; seq <= 30; ++seq) {
    auto u = Apply(session, stream.get(), StillSecond(seq));
    ASSERT_TRUE(u.ok() && !u->has_problem()) << seq;
  }
  auto refused = Apply(session, stream.get(), StillSecond(31));
  ASSERT_TRUE(refused.ok());
  ASSERT_TRUE(refused->has_problem());
  EXPECT_EQ(refused->problem().code(), CanonicalCode(core::StatusCode::kResourceExhausted));
  EXPECT_NE(refused->problem().message().find("key k1 sends more than 1 batches per second"),
            std::string::npos)
      << refused->problem().message();
  EXPECT_GT(refused->problem().retry_after_ms(), 0);
  EXPECT_LE(refused->problem().retry_after_ms(), 1000);
  EXPECT_EQ(refused->points_size(), 0);
  EXPECT_EQ(manager_->counters().rate_refusals.load(), 1);
  // Not applied: the next sequence is still 31.
  std::this_thread::sleep_for(std::chrono::milliseconds(refused->problem().retry_after_ms()));
  auto later = Apply(session, stream.get(), StillSecond(31));
  ASSERT_TRUE(later.ok());
  EXPECT_FALSE(later->has_problem()) << later->problem().message();
  EXPECT_FALSE(later->duplicate());
  ASSERT_TRUE(store_->Flush().ok());
  EXPECT_EQ(store_->LoadBatches(reply.session_id(), 0, 0)->size(), 31u);
}

TEST_F(SessionManagerTest, TheStorageQuotaRefusesBatchesAndOpensAndHoldsAcrossARestart) {
  ServiceOptions options;
  options.workers = 1;
  options.quotas.max_stored_bytes_per_tenant = 5'000;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  v1::OpenSession open;
  open.set_device_id("phone");
  const Principal acme{"acme", Role::kDevice, "k1"}, other{"other", Role::kDevice, "k2"};
  auto open_as = [&](const Principal& principal, std::shared_ptr<LiveSession>* session) {
    v1::SessionOpened reply;
    return manager_->Open(principal, open, stream, session, &reply);
  };
  std::shared_ptr<LiveSession> session;
  ASSERT_TRUE(open_as(acme, &session).ok());
  uint64_t seq = 1;
  v1::BatchUpdate last;
  for (; seq < 100; ++seq) {
    auto u = Apply(session, stream.get(), StillSecond(seq));
    ASSERT_TRUE(u.ok());
    last = *u;
    if (u->has_problem()) break;
  }
  ASSERT_TRUE(last.has_problem()) << "the quota never filled";
  EXPECT_GT(seq, 2u);
  EXPECT_EQ(last.problem().code(), CanonicalCode(core::StatusCode::kResourceExhausted));
  EXPECT_NE(last.problem().message().find("(the storage quota per tenant, 5000)"),
            std::string::npos)
      << last.problem().message();
  EXPECT_EQ(last.problem().retry_after_ms(), 0);
  EXPECT_GE(manager_->quotas().tenant_bytes("acme"), 5'000);
  std::shared_ptr<LiveSession> more;
  core::Status s = open_as(acme, &more);
  EXPECT_EQ(s.code(), core::StatusCode::kResourceExhausted) << s.ToString();
  EXPECT_TRUE(open_as(other, &more).ok());  // another tenant is not held back
  // A restarted manager reads the usage from the store.
  session.reset();
  more.reset();
  manager_.reset();
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  EXPECT_GE(manager_->quotas().tenant_bytes("acme"), 5'000);
  EXPECT_EQ(open_as(acme, &more).code(), core::StatusCode::kResourceExhausted);
  EXPECT_EQ(manager_->counters().storage_refusals.load(), 1);
}

TEST_F(SessionManagerTest, RetentionDeletesOldStoredSessionsButNoLiveOneAndFreesTheFile) {
  ServiceOptions options;
  options.workers = 1;
  options.retention_days = 30;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  const int64_t now_ms = 1'800'000'000'000;  // 2027
  const int64_t day_ms = 86'400'000;
  // Stored sessions 31 and 29 days old, each with a large raw batch.
  for (const auto& [id, age_days] : {std::pair{"old", 31}, std::pair{"recent", 29}}) {
    storage::SessionRecord record;
    record.session_id = id;
    record.device_id = "phone";
    record.created_unix_ms = now_ms - age_days * day_ms;
    ASSERT_TRUE(store_->CreateSessionSync(record).ok());
    ASSERT_TRUE(store_->AppendBatchSync(id, 1, std::string(512 * 1024, 'x'), {}, 0, 0).ok());
  }
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened reply;
  auto live = Open(stream, &reply);  // created now (the wall clock, 2026 or later)
  ASSERT_NE(live, nullptr);

  auto expired = manager_->ExpireSessions(now_ms);
  ASSERT_TRUE(expired.ok()) << expired.status().ToString();
  EXPECT_EQ(*expired, 1);
  EXPECT_EQ(store_->LoadSession("old").status().code(), core::StatusCode::kNotFound);
  EXPECT_TRUE(store_->LoadSession("recent").ok());
  EXPECT_TRUE(store_->LoadSession(reply.session_id()).ok());
  // Years later, the live session is still in use and stays.
  expired = manager_->ExpireSessions(now_ms + 36'500 * day_ms);
  ASSERT_TRUE(expired.ok());
  EXPECT_EQ(*expired, 1);  // "recent"
  EXPECT_TRUE(store_->LoadSession(reply.session_id()).ok());

  // The deleted batches' pages went back to the file system.
  auto db = storage::Database::Open((dir_ / "s.db").string(), {});
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  for (const auto& [pragma, expected] : {std::pair{"PRAGMA auto_vacuum", int64_t{2}},
                                         std::pair{"PRAGMA freelist_count", int64_t{0}}}) {
    auto stmt = db->Prepare(pragma);
    ASSERT_TRUE(stmt.ok());
    auto row = stmt->Step();
    ASSERT_TRUE(row.ok() && *row);
    EXPECT_EQ(stmt->ColumnInt64(0), expected) << pragma;
  }

  options.retention_days = -1;
  EXPECT_EQ(options.Validate().message(),
            "retention_days must be in [0, 36500] (0: keep for ever)");
}

TEST_F(SessionManagerTest, AStoredSessionIsRebuiltFromItsBatchesAfterARestart) {
  std::string id, secret;
  {
    auto stream = std::make_shared<FakeStream>();
    v1::SessionOpened opened;
    auto session = Open(stream, &opened);
    id = opened.session_id();
    secret = opened.resume_secret();
    for (uint64_t seq = 1; seq <= 3; ++seq) {
      ASSERT_TRUE(Apply(session, stream.get(), StillSecond(seq)).ok());
    }
    manager_->Detach(session, stream.get());
  }
  // A new manager over the same store: nothing in memory.
  ServiceOptions options;
  options.workers = 1;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  v1::ResumeSession resume;
  resume.set_session_id(id);
  std::shared_ptr<LiveSession> session;
  v1::SessionOpened reply;
  // A stored session asks for its secret too.
  EXPECT_EQ(manager_->Resume(Principal{}, resume, stream, &session, &reply).code(),
            core::StatusCode::kPermissionDenied);
  resume.set_resume_secret(secret);
  {
    auto st = manager_->Resume(Principal{}, resume, stream, &session, &reply);
    ASSERT_TRUE(st.ok()) << st.ToString();
  }
  EXPECT_EQ(reply.last_sequence(), 3u);
  EXPECT_EQ(manager_->counters().sessions_rebuilt.load(), 1);
  auto duplicate = Apply(session, stream.get(), StillSecond(3));
  ASSERT_TRUE(duplicate.ok());
  EXPECT_TRUE(duplicate->duplicate());
  auto next = Apply(session, stream.get(), StillSecond(4));
  ASSERT_TRUE(next.ok());
  EXPECT_FALSE(next->has_problem());
}

// One second of a walking phone at 50 Hz, values off the decoder's steps.
v1::SensorBatch WalkingSecond(uint64_t sequence) {
  wire::BatchBuilder builder;
  const int64_t t0 = static_cast<int64_t>(sequence - 1) * 1'000'000'000;
  for (int i = 0; i < 50; ++i) {
    const int64_t t = t0 + i * 20'000'000;
    const double s = std::sin(2 * M_PI * 1.9 * 1e-9 * static_cast<double>(t));
    builder.Add(core::AccelSample{
        t, Eigen::Vector3d(0.31 * s + 1e-4 * i, 0.2 * s - 3.3e-4, 9.81 + 2.7 * s)});
    builder.Add(core::GyroSample{t, Eigen::Vector3d(0.012 * s, -0.0071, 0.05 + 0.0013 * s)});
  }
  return builder.Take(sequence);
}

// The store keeps batches packed (wire::PackBatch: the values as the
// decoder reads them), so a session rebuilt from them after a restart goes
// on exactly as the one that lived on: the same points, bit for bit.
TEST_F(SessionManagerTest, ASessionRebuiltFromItsStoredBatchesGoesOnAsTheLiveOneDid) {
  ServiceOptions options;
  options.workers = 1;
  options.snapshot_every = 0;  // the rebuild runs every stored batch
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto live_stream = std::make_shared<FakeStream>();
  auto other_stream = std::make_shared<FakeStream>();
  v1::SessionOpened live_opened, restarted_opened;
  auto live = Open(live_stream, &live_opened);
  auto restarted = Open(other_stream, &restarted_opened);
  for (uint64_t seq = 1; seq <= 5; ++seq) {
    ASSERT_TRUE(Apply(live, live_stream.get(), WalkingSecond(seq)).ok());
    ASSERT_TRUE(Apply(restarted, other_stream.get(), WalkingSecond(seq)).ok());
  }
  manager_->Detach(restarted, other_stream.get());
  restarted.reset();
  auto live_update = Apply(live, live_stream.get(), WalkingSecond(6));
  ASSERT_TRUE(live_update.ok());
  manager_->Detach(live, live_stream.get());
  live.reset();

  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  v1::ResumeSession resume;
  resume.set_session_id(restarted_opened.session_id());
  resume.set_resume_secret(restarted_opened.resume_secret());
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened reply;
  ASSERT_TRUE(manager_->Resume(Principal{}, resume, stream, &restarted, &reply).ok());
  EXPECT_EQ(manager_->counters().sessions_rebuilt.load(), 1);
  auto rebuilt_update = Apply(restarted, stream.get(), WalkingSecond(6));
  ASSERT_TRUE(rebuilt_update.ok());
  ASSERT_GT(live_update->points_size(), 0);
  ASSERT_EQ(rebuilt_update->points_size(), live_update->points_size());
  for (int i = 0; i < live_update->points_size(); ++i) {
    EXPECT_EQ(rebuilt_update->points(i).SerializeAsString(),
              live_update->points(i).SerializeAsString())
        << i;
  }
  // And the stored form is the packed one.
  auto rows = store_->LoadBatches(restarted_opened.session_id(), 0, 0);
  ASSERT_TRUE(rows.ok());
  ASSERT_EQ(rows->size(), 6u);
  EXPECT_TRUE(wire::IsPackedBatch((*rows)[0].payload));
  EXPECT_LT((*rows)[0].payload.size() * 2, WalkingSecond(1).ByteSizeLong());
}

// A stored point: the columns hold t_ns, position, floor and mode, the
// payload the rest; FromRow gives back the point, also from a payload that
// still holds them (points stored before).
TEST(TrackPointRows, TheColumnsAndThePayloadGiveBackThePoint) {
  v1::TrackPoint p;
  p.set_t_ns(12'345'678'901);
  p.set_at_step(true);
  p.set_east_m(3.5);
  p.set_north_m(-7.25);
  p.set_lat_deg(51.7520123456789);
  p.set_lon_deg(-1.2577012345678);
  p.set_floor(-1);
  p.set_height_m(-3.1);
  p.set_heading_deg(271.5);
  p.set_mode(v1::MODE_INDOOR);
  p.set_step_count(42);
  p.set_accuracy_m(2.5);
  p.set_mag_calibration("phone");
  const storage::TrackPointRow row = ToRow(p);
  EXPECT_EQ(row.t_ns, p.t_ns());
  EXPECT_EQ(row.lat_deg, p.lat_deg());
  EXPECT_EQ(row.lon_deg, p.lon_deg());
  EXPECT_EQ(row.floor, -1);
  EXPECT_EQ(row.mode, static_cast<int>(v1::MODE_INDOOR));
  v1::TrackPoint rest;
  ASSERT_TRUE(rest.ParseFromString(row.payload));
  EXPECT_FALSE(rest.has_lat_deg() || rest.has_lon_deg() || rest.has_floor()) << "in the columns";
  EXPECT_EQ(rest.t_ns(), 0);
  EXPECT_EQ(rest.mode(), v1::MODE_UNKNOWN);
  EXPECT_EQ(rest.step_count(), 42);
  v1::TrackPoint back;
  ASSERT_TRUE(FromRow(row, &back));
  EXPECT_EQ(back.SerializeAsString(), p.SerializeAsString());
  storage::TrackPointRow old = row;
  old.payload = p.SerializeAsString();
  ASSERT_TRUE(FromRow(old, &back));
  EXPECT_EQ(back.SerializeAsString(), p.SerializeAsString());
  // A point without a position or floor.
  v1::TrackPoint bare;
  bare.set_t_ns(5);
  bare.set_mode(v1::MODE_OUTDOOR);
  ASSERT_TRUE(FromRow(ToRow(bare), &back));
  EXPECT_EQ(back.SerializeAsString(), bare.SerializeAsString());
  EXPECT_FALSE(back.has_lat_deg());
  EXPECT_FALSE(back.has_floor());
  storage::TrackPointRow junk = row;
  junk.payload = "\x0a\xff";
  EXPECT_FALSE(FromRow(junk, &back));
}

// With snapshots every 3 batches, a rebuild starts from the last one (batch
// 6 of 7) and runs only batch 7; what it answers next equals what an
// uninterrupted run of the stored batches gives.
TEST_F(SessionManagerTest, ARebuildStartsFromTheLatestSnapshot) {
  ServiceOptions options;
  options.workers = 1;
  options.snapshot_every = 3;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  std::string id, secret;
  {
    auto stream = std::make_shared<FakeStream>();
    v1::SessionOpened opened;
    auto session = Open(stream, &opened);
    id = opened.session_id();
    secret = opened.resume_secret();
    for (uint64_t seq = 1; seq <= 7; ++seq) {
      ASSERT_TRUE(Apply(session, stream.get(), StillSecond(seq)).ok());
    }
    manager_->Detach(session, stream.get());
  }
  EXPECT_EQ(manager_->counters().snapshots_saved.load(), 2);
  ASSERT_TRUE(store_->Flush().ok());
  auto snapshot = store_->LoadSnapshot(id);
  ASSERT_TRUE(snapshot.ok() && snapshot->has_value());
  EXPECT_EQ((*snapshot)->sequence, 6);
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  v1::ResumeSession resume;
  resume.set_session_id(id);
  resume.set_resume_secret(secret);
  std::shared_ptr<LiveSession> session;
  v1::SessionOpened reply;
  ASSERT_TRUE(manager_->Resume(Principal{}, resume, stream, &session, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 7u);
  EXPECT_EQ(manager_->counters().snapshot_restores.load(), 1);
  EXPECT_EQ(manager_->counters().replayed_batches.load(), 1);
  auto next = Apply(session, stream.get(), StillSecond(8));
  ASSERT_TRUE(next.ok());
  ASSERT_FALSE(next->has_problem()) << next->problem().message();
  // The uninterrupted run: every stored batch through a fresh engine.
  auto record = store_->LoadSession(id);
  ASSERT_TRUE(record.ok());
  std::string last;
  int64_t batches = 0;
  auto replayed = manager_->Rebuild(
      *record, nullptr,
      [&](storage::BatchRow&, v1::BatchUpdate& update, int64_t, int64_t) {
        last = update.SerializeAsString();
      },
      &batches);
  ASSERT_TRUE(replayed.ok()) << replayed.status().ToString();
  EXPECT_EQ(batches, 8);
  EXPECT_EQ(last, next->SerializeAsString());
}

TEST_F(SessionManagerTest, AnAbandonedSessionLeavesMemoryAfterTheDetachedTimeout) {
  ServiceOptions options;
  options.workers = 1;
  options.max_sessions = 1;
  options.detached_timeout = std::chrono::seconds(1);
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(1)).ok());
  // The client dies: its stream goes away without end_of_walk.
  manager_->Detach(session, stream.get());
  stream.reset();
  EXPECT_EQ(manager_->live_sessions(), 1);
  // The reaper runs every second; the slot is free well before idle_timeout.
  for (int i = 0; i < 50 && manager_->live_sessions() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(manager_->live_sessions(), 0);
  EXPECT_EQ(manager_->counters().sessions_evicted.load(), 1);
  // Another device can open now, and the abandoned session is still resumable.
  auto other = std::make_shared<FakeStream>();
  v1::SessionOpened second;
  v1::OpenSession open;
  open.set_device_id("phone-2");
  std::shared_ptr<LiveSession> next;
  ASSERT_TRUE(manager_->Open(Principal{}, open, other, &next, &second).ok());
  manager_->Detach(next, other.get());
  for (int i = 0; i < 50 && manager_->live_sessions() > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  v1::ResumeSession resume;
  resume.set_session_id(opened.session_id());
  resume.set_resume_secret(opened.resume_secret());
  auto again = std::make_shared<FakeStream>();
  std::shared_ptr<LiveSession> resumed;
  v1::SessionOpened reply;
  ASSERT_TRUE(manager_->Resume(Principal{}, resume, again, &resumed, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 1u);
}

TEST(SessionIds, AMillionIdsAreDistinctHexOf128Bits) {
  std::unordered_set<std::string> seen;
  seen.reserve(1'000'000);
  size_t ones = 0;  // set bits: about half of 128 per id if the bits are fair
  for (int i = 0; i < 1'000'000; ++i) {
    std::string id = NewSessionId();
    ASSERT_EQ(id.size(), 32u);
    ASSERT_EQ(id.find_first_not_of("0123456789abcdef"), std::string::npos) << id;
    if (i < 1000) {
      for (char c : id)
        ones += static_cast<size_t>(__builtin_popcount(std::stoi(std::string(1, c), nullptr, 16)));
    }
    ASSERT_TRUE(seen.insert(std::move(id)).second) << "repeated after " << i << " ids";
  }
  EXPECT_NEAR(static_cast<double>(ones) / (1000.0 * 128.0), 0.5, 0.01);
}

// Two replicas on one database: a second manager with its own store on the
// same file and its own replica id.
class TwoReplicasTest : public SessionManagerTest {
 protected:
  void SetUp() override {
    SessionManagerTest::SetUp();
    storage::StoreOptions store_options;
    store_options.path = (dir_ / "s.db").string();
    auto store = storage::Store::Open(store_options);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    other_store_ = std::move(*store);
    other_maps_ = std::make_unique<MapCatalog>(other_store_.get());
    ASSERT_TRUE(other_maps_->Load().ok());
    // The fixture's manager is replica "a"; this one "b".
    manager_.reset();
    ServiceOptions options;
    options.workers = 1;
    options.replica_id = "a";
    manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
    options.replica_id = "b";
    other_ =
        std::make_unique<SessionManager>(options, other_store_.get(), other_maps_.get(), nullptr);
  }
  void TearDown() override {
    other_.reset();
    other_maps_.reset();
    other_store_.reset();
    SessionManagerTest::TearDown();
  }
  core::Status ResumeOn(SessionManager& manager, const v1::SessionOpened& opened,
                        const std::shared_ptr<StreamOwner>& stream,
                        std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply) {
    v1::ResumeSession resume;
    resume.set_session_id(opened.session_id());
    resume.set_resume_secret(opened.resume_secret());
    return manager.Resume(Principal{}, resume, stream, out, reply);
  }

  std::unique_ptr<storage::Store> other_store_;
  std::unique_ptr<MapCatalog> other_maps_;
  std::unique_ptr<SessionManager> other_;
};

TEST_F(TwoReplicasTest, ALiveSessionIsNotTakenUntilItsReplicaLetsGo) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(1)).ok());
  // Replica a holds it and is alive: b refuses for now, naming a, and
  // a's stream is untouched.
  auto other_stream = std::make_shared<FakeStream>();
  std::shared_ptr<LiveSession> taken;
  v1::SessionOpened reply;
  core::Status refused = ResumeOn(*other_, opened, other_stream, &taken, &reply);
  EXPECT_EQ(refused.code(), core::StatusCode::kUnavailable) << refused.ToString();
  EXPECT_NE(refused.message().find("replica \"a\""), std::string::npos) << refused.message();
  EXPECT_TRUE(stream->Aborts().empty());
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(2)).ok());
  // Its stream goes: the lease is freed and b resumes at once, at batch 2.
  manager_->Detach(session, stream.get());
  ASSERT_TRUE(store_->Flush().ok());
  ASSERT_TRUE(ResumeOn(*other_, opened, other_stream, &taken, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 2u);
  ASSERT_TRUE(Apply_(*other_, taken, other_stream.get(), StillSecond(3)).ok());
  auto stored = store_->LoadSession(opened.session_id());
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->lease_holder, "b");
  EXPECT_EQ(stored->last_sequence, 3);
  // Back on a (which still has the session in memory, at batch 2): a sees
  // that b moved it on and rebuilds it rather than resume its stale engine.
  other_->Detach(taken, other_stream.get());
  ASSERT_TRUE(other_store_->Flush().ok());
  auto back = std::make_shared<FakeStream>();
  std::shared_ptr<LiveSession> again;
  ASSERT_TRUE(ResumeOn(*manager_, opened, back, &again, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 3u);
  auto update = Apply(again, back.get(), StillSecond(4));
  ASSERT_TRUE(update.ok()) << update.status().ToString();
  EXPECT_FALSE(update->duplicate());
  EXPECT_FALSE(update->has_problem()) << update->problem().message();
}

TEST_F(TwoReplicasTest, AReplicaThatLostTheLeaseCannotWriteAnyMore) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(1)).ok());
  // As if a's heartbeat had lapsed (a paused process, a network partition
  // from the database) while a still drives the stream: b takes it over.
  ASSERT_TRUE(other_store_->RemoveReplicaSync("a").ok());
  auto other_stream = std::make_shared<FakeStream>();
  std::shared_ptr<LiveSession> taken;
  v1::SessionOpened reply;
  ASSERT_TRUE(ResumeOn(*other_, opened, other_stream, &taken, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 1u);
  // a's next write is fenced off: its stream is told, nothing is stored.
  auto fenced = Apply(session, stream.get(), StillSecond(2));
  ASSERT_FALSE(fenced.ok());
  EXPECT_EQ(fenced.status().code(), core::StatusCode::kAborted) << fenced.status().ToString();
  EXPECT_NE(fenced.status().message().find("another replica"), std::string::npos);
  EXPECT_EQ(store_->LoadSession(opened.session_id())->last_sequence, 1);
  EXPECT_EQ(manager_->counters().leases_lost.load(), 1);
  // b goes on from batch 2.
  auto update = Apply_(*other_, taken, other_stream.get(), StillSecond(2));
  ASSERT_TRUE(update.ok()) << update.status().ToString();
  EXPECT_FALSE(update->duplicate());
  EXPECT_EQ(store_->LoadSession(opened.session_id())->last_sequence, 2);
}

// The retention sweep of one replica leaves the sessions another live
// replica holds, however old; those of a replica that is gone are deleted.
TEST_F(TwoReplicasTest, RetentionSkipsSessionsLeasedToAnotherLiveReplica) {
  ServiceOptions options;
  options.workers = 1;
  options.replica_id = "a";
  options.retention_days = 30;
  manager_ = std::make_unique<SessionManager>(options, store_.get(), maps_.get(), nullptr);
  const int64_t now_ms = NowUnixMs();
  for (const auto& [id, holder] :
       {std::pair{"held-by-b", "b"}, std::pair{"held-by-gone", "gone"}}) {
    storage::SessionRecord record;
    record.session_id = id;
    record.device_id = "phone";
    record.created_unix_ms = now_ms - 31 * int64_t{86'400'000};
    record.lease_holder = holder;
    ASSERT_TRUE(store_->CreateSessionSync(record).ok());
  }
  ASSERT_TRUE(other_store_->Flush().ok());  // b's heartbeat is stored
  auto expired = manager_->ExpireSessions(now_ms);
  ASSERT_TRUE(expired.ok()) << expired.status().ToString();
  EXPECT_EQ(*expired, 1);
  EXPECT_TRUE(store_->LoadSession("held-by-b").ok());
  EXPECT_EQ(store_->LoadSession("held-by-gone").status().code(), core::StatusCode::kNotFound);
}

TEST_F(TwoReplicasTest, DrainingEndsTheStreamsAndFreesTheLeasesAtOnce) {
  auto stream = std::make_shared<FakeStream>();
  v1::SessionOpened opened;
  auto session = Open(stream, &opened);
  ASSERT_NE(session, nullptr);
  ASSERT_TRUE(Apply(session, stream.get(), StillSecond(1)).ok());
  manager_->BeginDrain();
  ASSERT_EQ(stream->Aborts().size(), 1u);
  EXPECT_EQ(stream->Aborts()[0].code(), core::StatusCode::kUnavailable);
  auto other_stream = std::make_shared<FakeStream>();
  std::shared_ptr<LiveSession> taken;
  v1::SessionOpened reply;
  // No waiting for a's heartbeat to expire (10 s).
  ASSERT_TRUE(ResumeOn(*other_, opened, other_stream, &taken, &reply).ok());
  EXPECT_EQ(reply.last_sequence(), 1u);
  auto replicas = store_->ListReplicas();
  ASSERT_TRUE(replicas.ok());
  for (const auto& r : *replicas) EXPECT_NE(r.replica_id, "a") << "a draining keeps its row";
}

}  // namespace
}  // namespace seamnav::server
