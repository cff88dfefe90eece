#include "server/service.h"

namespace seamnav::server {

core::StatusOr<Principal> CallerOf(const grpc::CallbackServerContext& context,
                                   const Authenticator& auth) {
  const auto& metadata = context.client_metadata();
  const auto [first, last] = metadata.equal_range("authorization");
  if (first == last) return auth.Authenticate(std::nullopt);
  if (std::next(first) != last) {
    return core::Unauthenticated("authorization: send one key, not several");
  }
  return auth.Authenticate(std::string_view(first->second.data(), first->second.size()));
}

}  // namespace seamnav::server
