// The server over real loopback gRPC: health, and SIGTERM draining of the
// real executable.
#include "server/server.h"

#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include "grpc/health/v1/health.grpc.pb.h"

namespace seamnav::server {
namespace {

grpc::health::v1::HealthCheckResponse::ServingStatus Check(int port) {
  auto channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  grpc::health::v1::HealthCheckRequest req;
  grpc::health::v1::HealthCheckResponse resp;
  const grpc::Status s = stub->Check(&ctx, req, &resp);
  if (!s.ok()) return grpc::health::v1::HealthCheckResponse::UNKNOWN;
  return resp.status();
}

TEST(Server, AnswersHealthOnLoopback) {
  ServerOptions o;
  o.listen_address = "127.0.0.1:0";
  o.db_path = ":memory:";
  o.ocr = false;
  auto server = Server::Start(o);
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  ASSERT_GT((*server)->port(), 0);
  EXPECT_EQ(Check((*server)->port()), grpc::health::v1::HealthCheckResponse::SERVING);
  (*server)->Shutdown();
}

// A second server on a port the first serves is refused, rather than the
// two splitting the connections between them (SO_REUSEPORT).
TEST(Server, ASecondServerOnTheSamePortFailsToStart) {
  ServerOptions o;
  o.listen_address = "127.0.0.1:0";
  o.db_path = ":memory:";
  o.ocr = false;
  auto first = Server::Start(o);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  o.listen_address = "127.0.0.1:" + std::to_string((*first)->port());
  auto second = Server::Start(o);
  EXPECT_FALSE(second.ok());
  if (!second.ok()) {
    EXPECT_NE(second.status().message().find("cannot listen"), std::string::npos)
        << second.status().ToString();
  }
  EXPECT_EQ(Check((*first)->port()), grpc::health::v1::HealthCheckResponse::SERVING);
  (*first)->Shutdown();
}

TEST(Server, RejectsBadListenAddress) {
  ServerOptions o;
  o.listen_address = "no-port";
  auto server = Server::Start(o);
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.status().message().find("listen"), std::string::npos);
}

TEST(ServerProcess, ServesThenDrainsOnSigterm) {
  int out[2];
  ASSERT_EQ(pipe(out), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    close(out[0]);
    execl(SEAMNAV_SERVER_BIN, SEAMNAV_SERVER_BIN, "--listen", "127.0.0.1:0", "--db",
          ":memory:", "--no-ocr", nullptr);
    _exit(127);
  }
  close(out[1]);
  FILE* f = fdopen(out[0], "r");
  char line[512] = {0};
  ASSERT_NE(fgets(line, sizeof line, f), nullptr);
  int port = 0;
  const char* p = std::strstr(line, "(port ");
  ASSERT_NE(p, nullptr) << line;
  port = std::atoi(p + 6);
  ASSERT_GT(port, 0);
  EXPECT_EQ(Check(port), grpc::health::v1::HealthCheckResponse::SERVING);
  kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  fclose(f);
}

}  // namespace
}  // namespace seamnav::server
