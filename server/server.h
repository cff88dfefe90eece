// The seamnav gRPC server: options, start-up and orderly shutdown.
//
// Today it serves the gRPC health and reflection services; the navigation,
// track and map services attach here.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "core/status.h"

namespace grpc {
class Server;
}

namespace seamnav::server {

struct ServerOptions {
  std::string listen_address = "127.0.0.1:50051";
  std::chrono::milliseconds shutdown_grace{5000};

  core::Status Validate() const;
};

class Server {
 public:
  // Builds and starts the server; fails with a Status when the address
  // cannot be bound or the options are invalid.
  static core::StatusOr<std::unique_ptr<Server>> Start(const ServerOptions& options);
  ~Server();

  // The port actually bound (useful with port 0).
  int port() const { return port_; }
  // Marks the server NOT_SERVING, lets in-flight calls finish within the
  // grace period, then stops. Idempotent.
  void Shutdown();
  void Wait();

 private:
  Server() = default;
  ServerOptions options_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  bool shut_down_ = false;
};

}  // namespace seamnav::server
