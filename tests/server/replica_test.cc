// Two seamnav-server processes on one PostgreSQL database (a private server,
// tests/util/postgres_server.h; skipped, saying why, where it cannot run):
// one replica SIGKILLed, or stopped with SIGTERM, mid-walk, and every walk
// completes on the other with its stored track equal to an uninterrupted run
// (client/failover.h does the streaming and the check). The full-size run is
// scripts/replica-failover.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "client/client.h"
#include "client/failover.h"
#include "client/sim_batches.h"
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

// UNAVAILABLE (a connection going away, a server draining) stays what it is
// on the client side, so reads can be tried again on it.
TEST(FromGrpc, UnavailableStaysUnavailable) {
  const core::Status s =
      client::FromGrpc(grpc::Status(grpc::StatusCode::UNAVAILABLE, "enter idle"));
  EXPECT_EQ(s.code(), core::StatusCode::kUnavailable);
  EXPECT_EQ(s.message(), "UNAVAILABLE: enter idle");
  EXPECT_EQ(client::FromGrpc(grpc::Status(grpc::StatusCode::ABORTED, "x")).code(),
            core::StatusCode::kFailedPrecondition);
}

// A loopback TCP proxy to `target_port` that can freeze: it then forwards
// nothing either way but keeps both connections open, as a network that
// silently dropped a phone (a half-open connection) does.
class FreezingProxy {
 public:
  explicit FreezingProxy(int target_port) : target_port_(target_port) {
    listener_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    bind(listener_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    listen(listener_, 8);
    socklen_t len = sizeof addr;
    getsockname(listener_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    accept_ = std::thread([this] { Accept(); });
  }
  ~FreezingProxy() {
    stop_ = true;
    accept_.join();  // no pump starts after this
    close(listener_);
    for (auto& t : threads_) t.join();
    for (int fd : fds_) close(fd);
  }
  int port() const { return port_; }
  void Freeze() { frozen_ = true; }

 private:
  void Accept() {
    while (!stop_) {
      pollfd p{listener_, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      const int client = accept(listener_, nullptr, nullptr);
      if (client < 0) continue;
      const int server = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in addr{};
      addr.sin_family = AF_INET;
      addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      addr.sin_port = htons(static_cast<uint16_t>(target_port_));
      if (connect(server, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
        close(client);
        close(server);
        continue;
      }
      fds_.push_back(client);
      fds_.push_back(server);
      threads_.emplace_back([this, client, server] { Pump(client, server); });
    }
  }
  void Pump(int a, int b) {
    char buf[16384];
    while (!stop_) {
      if (frozen_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      pollfd p[2] = {{a, POLLIN, 0}, {b, POLLIN, 0}};
      if (poll(p, 2, 100) <= 0) continue;
      for (int i = 0; i < 2; ++i) {
        if ((p[i].revents & (POLLIN | POLLHUP)) == 0) continue;
        const ssize_t n = read(p[i].fd, buf, sizeof buf);
        if (n <= 0) return;
        if (write(i == 0 ? b : a, buf, static_cast<size_t>(n)) != n) return;
      }
    }
  }

  int target_port_;
  int listener_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false}, frozen_{false};
  std::thread accept_;
  std::vector<std::thread> threads_;  // the pumps, started by accept_
  std::vector<int> fds_;
};

// Two replicas on one SQLite file (a lease works there too). A phone's
// connection to replica a goes half-open (the proxy freezes): a's keepalive
// pings go unanswered, a closes the connection and frees the session's lease,
// and the phone's resume on replica b succeeds within seconds, not after a's
// idle timeout (300 s).
TEST(Keepalive, AHalfOpenConnectionFreesItsSessionForAnotherReplica) {
  const std::string db = testing::TempDir("keepalive") + "/s.db";
  const std::vector<std::string> fast = {"--no-ocr", "--keepalive-s", "1", "--keepalive-timeout-s",
                                         "1"};
  auto with = [&](const char* id) {
    std::vector<std::string> args = fast;
    args.insert(args.end(), {"--replica-id", id});
    return args;
  };
  testing::ServerProcess a, b;
  ASSERT_TRUE(a.Start(db, 0, with("a"))) << a.error();
  ASSERT_TRUE(b.Start(db, 0, with("b"))) << b.error();
  FreezingProxy proxy(a.port());
  auto walk = client::SimulateWalk("indoor_corridor", 3, 1'000'000'000);
  ASSERT_TRUE(walk.ok()) << walk.status().ToString();
  v1::OpenSession open;
  open.set_device_id("half-open-phone");
  open.set_fresh_device(true);
  auto first = client::SessionStream::Open(
      client::Connect("127.0.0.1:" + std::to_string(proxy.port())), open);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE((*first)->Send(walk->batches[i]).ok());
  ASSERT_TRUE((*first)->Close().ok());  // resumable: no end_of_walk
  const std::string id = (*first)->session_id(), secret = (*first)->resume_secret();
  EXPECT_EQ((*first)->last_acked(), 3u);
  first->reset();

  // A second stream through the proxy holds the session on a; then the
  // network drops it without a word.
  client::StreamOptions quick;
  quick.max_reconnects = 2;
  auto held = client::SessionStream::Resume(
      client::Connect("127.0.0.1:" + std::to_string(proxy.port())), id, secret, quick);
  ASSERT_TRUE(held.ok()) << held.status().ToString();
  proxy.Freeze();
  const auto frozen_at = std::chrono::steady_clock::now();

  client::StreamOptions patient;
  patient.max_reconnects = 12;  // about 20 s
  auto resumed = client::SessionStream::Resume(client::Connect(b.address()), id, secret, patient);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - frozen_at).count();
  std::printf("resumed on replica b %.1f s after the connection to a went half-open\n", waited);
  EXPECT_LT(waited, 15);
  EXPECT_EQ((*resumed)->last_acked(), 3u);
  ASSERT_TRUE((*resumed)->Send(walk->batches[3]).ok());
  ASSERT_TRUE((*resumed)->Close().ok());
  EXPECT_EQ((*resumed)->last_acked(), 4u);
  (*held)->Abandon();
}

}  // namespace
}  // namespace seamnav
