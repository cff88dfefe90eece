// GET /metrics on a real server process while it serves a walk.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <string>

#include <gtest/gtest.h>

#include "seamnav/v1/maps.grpc.pb.h"

#include "client/client.h"
#include "tests/util/batches.h"
#include "tests/util/server_process.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

// A plain HTTP/1.0 GET on loopback; the whole answer, or "" on failure.
std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::string answer;
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0) {
    const std::string request = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
    if (write(fd, request.data(), request.size()) == static_cast<ssize_t>(request.size())) {
      char buf[4096];
      ssize_t n;
      while ((n = read(fd, buf, sizeof buf)) > 0) answer.append(buf, static_cast<size_t>(n));
    }
  }
  close(fd);
  return answer;
}

// The value of an unlabelled sample "name value" in a Prometheus text page.
double Sample(const std::string& page, const std::string& name) {
  const std::string key = "\n" + name + " ";
  const size_t at = page.find(key);
  if (at == std::string::npos) return -1;
  return std::stod(page.substr(at + key.size()));
}

TEST(Metrics, CountersFollowTheWalk) {
  const std::string dir = testing::TempDir("metrics");
  testing::ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--metrics-listen", "127.0.0.1:0"}))
      << server.error();
  const size_t at = server.banner().find("metrics: http://127.0.0.1:");
  ASSERT_NE(at, std::string::npos) << server.banner();
  const int port = std::stoi(server.banner().substr(at + 26));

  v1::OpenSession open;
  open.set_device_id("phone-m");
  open.mutable_start()->set_lat_deg(51.75);
  open.mutable_start()->set_lon_deg(-1.25);
  auto stream = client::SessionStream::Open(client::Connect(server.address()), open);
  ASSERT_TRUE(stream.ok());
  for (uint64_t seq = 1; seq <= 5; ++seq) {
    ASSERT_TRUE(
        (*stream)->Send(testing::StillSecond(seq, static_cast<int64_t>(seq) * 1'000'000'000)).ok());
  }
  v1::SensorBatch again;
  again.set_sequence(5);
  ASSERT_TRUE((*stream)->Send(again).ok());  // a duplicate
  ASSERT_TRUE((*stream)->Close().ok());

  const std::string page = HttpGet(port, "/metrics");
  ASSERT_NE(page.find("200 OK"), std::string::npos) << page.substr(0, 200);
  EXPECT_EQ(Sample(page, "seamnav_sessions_opened_total"), 1);
  EXPECT_EQ(Sample(page, "seamnav_batches_total"), 5);
  EXPECT_EQ(Sample(page, "seamnav_batches_duplicate_total"), 1);
  EXPECT_EQ(Sample(page, "seamnav_samples_total"), 250);
  EXPECT_EQ(Sample(page, "seamnav_batch_navigate_seconds_count"), 5);
  EXPECT_EQ(Sample(page, "seamnav_batch_commit_seconds_count"), 5);
  EXPECT_GE(Sample(page, "seamnav_store_transactions_total"), 1);
  EXPECT_NE(page.find("seamnav_batch_commit_seconds_bucket{le=\"+Inf\"} 5"), std::string::npos);

  // Per-method call metrics (gRPC A66), by method and status.
  auto maps = v1::Maps::NewStub(client::Connect(server.address()));
  {
    grpc::ClientContext context;
    v1::ListBuildingsResponse response;
    ASSERT_TRUE(maps->ListBuildings(&context, v1::ListBuildingsRequest(), &response).ok());
  }
  {
    grpc::ClientContext context;
    v1::FindDoorRequest request;
    request.set_text(std::string(300, 'x'));  // over 256 bytes: INVALID_ARGUMENT
    v1::FindDoorResponse response;
    ASSERT_EQ(maps->FindDoor(&context, request, &response).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
  const std::string calls = HttpGet(port, "/metrics");
  const std::string list = "grpc_method=\"/seamnav.v1.Maps/ListBuildings\"";
  const std::string find = "grpc_method=\"/seamnav.v1.Maps/FindDoor\"";
  const std::string navigate = "grpc_method=\"/seamnav.v1.Navigation/Navigate\"";
  EXPECT_EQ(Sample(calls, "grpc_server_call_started_total{" + list + "}"), 1);
  EXPECT_EQ(Sample(calls, "grpc_server_call_started_total{" + navigate + "}"), 1);
  EXPECT_EQ(
      Sample(calls, "grpc_server_call_duration_seconds_count{" + list + ",grpc_status=\"OK\"}"), 1);
  EXPECT_EQ(Sample(calls, "grpc_server_call_duration_seconds_count{" + find +
                              ",grpc_status=\"INVALID_ARGUMENT\"}"),
            1);
  EXPECT_EQ(
      Sample(calls, "grpc_server_call_duration_seconds_count{" + navigate + ",grpc_status=\"OK\"}"),
      1);
  // The walk's six answers were sent (and counted) in that call.
  EXPECT_GT(Sample(calls, "grpc_server_call_sent_total_compressed_message_size_bytes_sum{" +
                              navigate + ",grpc_status=\"OK\"}"),
            100);
  EXPECT_EQ(Sample(calls, "grpc_server_call_sent_total_compressed_message_size_bytes_sum{" + find +
                              ",grpc_status=\"INVALID_ARGUMENT\"}"),
            0);
}

}  // namespace
}  // namespace seamnav
