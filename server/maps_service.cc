#include "server/service.h"

namespace seamnav::server {

grpc::ServerUnaryReactor* MapsService::ImportMap(grpc::CallbackServerContext* context,
                                                 const v1::ImportMapRequest* request,
                                                 v1::ImportMapResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) -> core::Status {
                    if (!principal.is_admin())
                      return core::PermissionDenied("importing a map takes an admin key");
                    auto result = maps_->Import(*request, principal);
                    if (!result.ok()) return result.status();
                    *response = std::move(*result);
                    return core::Status::Ok();
                  });
}

grpc::ServerUnaryReactor* MapsService::ListBuildings(grpc::CallbackServerContext* context,
                                                     const v1::ListBuildingsRequest* request,
                                                     v1::ListBuildingsResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return maps_->ListBuildings(*request, response, principal);
                  });
}

grpc::ServerUnaryReactor* MapsService::FindDoor(grpc::CallbackServerContext* context,
                                                const v1::FindDoorRequest* request,
                                                v1::FindDoorResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return maps_->FindDoor(*request, response, principal);
                  });
}

}  // namespace seamnav::server
