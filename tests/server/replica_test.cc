// Two seamnav-server processes on one PostgreSQL database (a private server,
// tests/util/postgres_server.h; skipped, saying why, where it cannot run):
// one replica SIGKILLed, or stopped with SIGTERM, mid-walk, and every walk
// completes on the other with its stored track equal to an uninterrupted run
// (client/failover.h does the streaming and the check). The full-size run is
// scripts/replica-failover.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "client/failover.h"
#include "tests/util/postgres_server.h"
#include "tests/util/server_process.h"

namespace seamnav {
namespace {

class PostgresEnvironment : public ::testing::Environment {
 public:
  void TearDown() override { testing::StopSharedPostgresServer(); }
};
[[maybe_unused]] ::testing::Environment* const kPostgresEnvironment =
    ::testing::AddGlobalTestEnvironment(new PostgresEnvironment);

class Replicas : public ::testing::Test {
 protected:
  // Two replicas r1 and r2 on a fresh database, leases of lease_ms.
  void StartReplicas(int lease_ms) {
    std::string why_not;
    postgres_ = testing::SharedPostgresServer(&why_not);
    if (postgres_ == nullptr) GTEST_SKIP() << "PostgreSQL tests skipped: " << why_not;
    static int counter = 0;
    dbname_ = "seamnav_replicas_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
    auto uri = postgres_->CreateDatabase(dbname_);
    ASSERT_TRUE(uri.ok()) << uri.status().ToString();
    const std::vector<std::string> common = {"--no-ocr", "--lease-ms", std::to_string(lease_ms)};
    auto with = [&](const char* id) {
      std::vector<std::string> args = common;
      args.insert(args.end(), {"--replica-id", id});
      return args;
    };
    // r1 first: it migrates the schema and imports the demo map.
    ASSERT_TRUE(r1_.Start(*uri, 0, with("r1"))) << r1_.error();
    ASSERT_TRUE(r2_.Start(*uri, 0, with("r2"))) << r2_.error();
  }
  void TearDown() override {
    r1_.Kill();
    r2_.Kill();
    if (postgres_ != nullptr && !dbname_.empty()) (void)postgres_->DropDatabase(dbname_);
  }
  // 12 walks at 24x over both, r1 signalled 3 s in.
  client::FailoverOptions KillR1(int signal) const {
    client::FailoverOptions options;
    options.target = Target();
    options.walks = 12;
    options.speed = 24;
    options.ramp_s = 1;
    options.kill_pid = r1_.pid();
    options.kill_signal = signal;
    options.kill_after_s = 3;
    return options;
  }
  std::string Target() const {
    return "ipv4:127.0.0.1:" + std::to_string(r1_.port()) +
           ",127.0.0.1:" + std::to_string(r2_.port());
  }

  testing::PostgresServer* postgres_ = nullptr;
  std::string dbname_;
  testing::ServerProcess r1_, r2_;
};

TEST_F(Replicas, OneKilledMidWalkEveryWalkCompletesOnTheOther) {
  StartReplicas(1500);
  if (HasFatalFailure() || IsSkipped()) return;
  const client::FailoverOptions options = KillR1(SIGKILL);
  auto report = client::RunFailover(options);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  std::printf("%s", report->Format().c_str());
  EXPECT_TRUE(report->ok()) << report->Format();
  EXPECT_GT(report->resumed, 0) << report->Format();  // r1 had some of them
  EXPECT_LT(report->resumed, options.walks) << report->Format();
  // r2 may take them once r1's heartbeat (1.5 s) has expired.
  EXPECT_GT(report->last_resume_after_kill_s, 0.5) << report->Format();
  EXPECT_LT(report->last_resume_after_kill_s, 15) << report->Format();
}

TEST_F(Replicas, OneStoppedWithSigtermHandsItsWalksOverAtOnce) {
  StartReplicas(60'000);  // a lease far longer than the test
  if (HasFatalFailure() || IsSkipped()) return;
  auto report = client::RunFailover(KillR1(SIGTERM));
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  std::printf("%s", report->Format().c_str());
  EXPECT_TRUE(report->ok()) << report->Format();
  EXPECT_GT(report->resumed, 0) << report->Format();
  // Draining freed r1's leases: nobody waited for them to expire.
  EXPECT_LT(report->last_resume_after_kill_s, 10) << report->Format();
}

// One server that asks connections to go after a second (as behind a load
// balancer, so long streams spread again): the walks' streams end, resume on
// a new connection, and every stored track still equals an uninterrupted run.
TEST(MaxConnectionAge, StreamsEndedByConnectionAgeResumeWithNothingLostOrDoubled) {
  testing::ServerProcess server;
  const std::string db = testing::TempDir("max_connection_age") + "/s.db";
  ASSERT_TRUE(server.Start(
      db, 0, {"--no-ocr", "--max-connection-age-s", "1", "--max-connection-age-grace-s", "1"}))
      << server.error();
  client::FailoverOptions options;
  options.target = server.address();
  options.walks = 4;
  options.speed = 24;
  options.ramp_s = 0.5;
  auto report = client::RunFailover(options);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  std::printf("%s", report->Format().c_str());
  EXPECT_TRUE(report->ok()) << report->Format();
  EXPECT_EQ(report->resumed, options.walks) << report->Format();
}

}  // namespace
}  // namespace seamnav
