// The indoor maps the service knows: loaded from the store at start, replaced
// as a whole when a map is imported, shared read-only by every session (a
// session keeps the map it opened with). Thread-safe. No gRPC.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "seamnav/v1/maps.pb.h"
#include "server/storage/store.h"

namespace seamnav::server {

class MapCatalog {
 public:
  explicit MapCatalog(storage::Store* store) : store_(store) {}

  // Loads the stored buildings into the in-memory map.
  core::Status Load();
  // The current map; null when no building is stored.
  std::shared_ptr<const core::map::IndoorMap> map() const;

  // Maps.ImportMap: parses, validates and stores the request's document in
  // its format (a seamnav.map/1 document's buildings replace their stored
  // namesakes; a floor plan adds or replaces one level's plan of its
  // building), then reloads. INVALID_ARGUMENT names the field or feature.
  core::StatusOr<v1::ImportMapResponse> Import(const v1::ImportMapRequest& request);
  // Maps.ListBuildings and Maps.FindDoor.
  core::Status ListBuildings(const v1::ListBuildingsRequest& request,
                             v1::ListBuildingsResponse* response) const;
  core::Status FindDoor(const v1::FindDoorRequest& request, v1::FindDoorResponse* response) const;

 private:
  core::StatusOr<v1::ImportMapResponse> ImportFloorPlan(const v1::ImportMapRequest& request);

  storage::Store* store_;
  // Held by an import across its read, merge and write of a building.
  std::mutex import_mu_;
  mutable std::mutex mu_;
  std::shared_ptr<const core::map::IndoorMap> map_;
};

}  // namespace seamnav::server
