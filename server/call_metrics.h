// Per-method gRPC call metrics after gRPC's A66 proposal (OpenTelemetry
// metrics: grpc.server.call.started, grpc.server.call.duration,
// grpc.server.call.sent_total_compressed_message_size), served as
// Prometheus families by the metrics endpoint (metrics.h):
//   grpc_server_call_started_total{grpc_method}
//   grpc_server_call_duration_seconds{grpc_method, grpc_status}   histogram
//   grpc_server_call_sent_total_compressed_message_size_bytes
//       {grpc_method, grpc_status}                                histogram
// The server installs the interceptor (Factory) only with --metrics-listen,
// so a server without metrics runs no interceptor at all. Methods are the
// full names ("/seamnav.v1.Maps/ListBuildings"); statuses gRPC's names ("OK",
// "NOT_FOUND"). The server sends uncompressed, so the "compressed" sizes
// are the serialized sizes. Received sizes (A66's rcvd_*) are not counted:
// the server-side interceptor sees received messages only deserialized.
//
// Thread-safe: a call takes the lock twice (start, status), never per message.
#pragma once

#include <grpcpp/support/server_interceptor.h>
#include <grpcpp/support/status.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace seamnav::server {

class CallMetrics {
 public:
  // Upper bounds of the duration buckets (s) and of the size buckets
  // (bytes); the last bucket of each is +Inf.
  static constexpr std::array<double, 14> kDurationBoundsS = {
      100e-6, 250e-6, 500e-6, 1e-3, 2.5e-3, 5e-3, 10e-3, 25e-3, 50e-3, 0.1, 0.25, 1, 10, 100};
  static constexpr std::array<double, 8> kSizeBoundsBytes = {1024,   4096,    16384,   65536,
                                                             262144, 1048576, 4194304, 16777216};

  struct Finished {
    std::string method;
    std::string status;
    uint64_t count = 0;
    std::array<uint64_t, kDurationBoundsS.size() + 1> duration_buckets{};  // not cumulative
    double duration_sum_s = 0.0;
    std::array<uint64_t, kSizeBoundsBytes.size() + 1> size_buckets{};  // not cumulative
    double size_sum_bytes = 0.0;
  };

  void Start(const std::string& method);
  void Finish(const std::string& method, grpc::StatusCode code, std::chrono::nanoseconds duration,
              uint64_t sent_bytes);
  // For a scrape: calls started by method, and finished by method and status.
  std::vector<std::pair<std::string, uint64_t>> Started() const;
  std::vector<Finished> FinishedCalls() const;

  // The interceptor that records every call of the server it is installed on.
  std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface> Factory();

 private:
  mutable std::mutex mu_;
  std::map<std::string, uint64_t> started_;
  std::map<std::pair<std::string, int>, Finished> finished_;
};

}  // namespace seamnav::server
