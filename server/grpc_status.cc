#include "server/service.h"
#include "server/sessions/canonical_code.h"

namespace seamnav::server {

grpc::Status ToGrpcStatus(const core::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return {static_cast<grpc::StatusCode>(CanonicalCode(status.code())), status.message()};
}

}  // namespace seamnav::server
