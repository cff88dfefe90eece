#include "server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

namespace seamnav::server {

core::Status ServerOptions::Validate() const {
  if (listen_address.empty()) return core::InvalidArgument("listen_address must not be empty");
  if (listen_address.find(':') == std::string::npos) {
    return core::InvalidArgument("listen_address must be HOST:PORT, got '" + listen_address + "'");
  }
  if (shutdown_grace.count() < 0) return core::InvalidArgument("shutdown_grace must be >= 0 ms");
  return core::Status::Ok();
}

core::StatusOr<std::unique_ptr<Server>> Server::Start(const ServerOptions& options) {
  if (core::Status s = options.Validate(); !s.ok()) return s;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  std::unique_ptr<Server> self(new Server());
  self->options_ = options;
  grpc::ServerBuilder builder;
  builder.AddListeningPort(options.listen_address, grpc::InsecureServerCredentials(), &self->port_);
  self->server_ = builder.BuildAndStart();
  if (self->server_ == nullptr || self->port_ == 0) {
    return core::FailedPrecondition("cannot listen on " + options.listen_address);
  }
  self->server_->GetHealthCheckService()->SetServingStatus(true);
  return self;
}

Server::~Server() { Shutdown(); }

void Server::Shutdown() {
  if (shut_down_ || server_ == nullptr) return;
  shut_down_ = true;
  server_->GetHealthCheckService()->SetServingStatus(false);
  server_->Shutdown(std::chrono::system_clock::now() + options_.shutdown_grace);
}

void Server::Wait() {
  if (server_ != nullptr) server_->Wait();
}

}  // namespace seamnav::server
