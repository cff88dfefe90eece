// The canonical number of a status code (google.rpc.Code, the numbering
// gRPC's status codes use), for the BatchUpdate.problem.code field and the
// one conversion to grpc::Status at the edge. No gRPC.
#pragma once

#include <cstdint>

#include "core/status.h"

namespace seamnav::server {

constexpr int32_t CanonicalCode(core::StatusCode code) {
  switch (code) {
    case core::StatusCode::kOk:
      return 0;
    case core::StatusCode::kCancelled:
      return 1;
    case core::StatusCode::kInvalidArgument:
      return 3;
    case core::StatusCode::kDeadlineExceeded:
      return 4;
    case core::StatusCode::kNotFound:
      return 5;
    case core::StatusCode::kPermissionDenied:
      return 7;
    case core::StatusCode::kResourceExhausted:
      return 8;
    case core::StatusCode::kFailedPrecondition:
      return 9;
    case core::StatusCode::kAborted:
      return 10;
    case core::StatusCode::kOutOfRange:
      return 11;
    case core::StatusCode::kNumerical:
      return 13;  // INTERNAL: a numerical failure is ours
    case core::StatusCode::kInternal:
      return 13;
    case core::StatusCode::kUnavailable:
      return 14;
    case core::StatusCode::kDataLoss:
      return 15;
    case core::StatusCode::kUnauthenticated:
      return 16;
  }
  return 2;  // UNKNOWN
}

}  // namespace seamnav::server
