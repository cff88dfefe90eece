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

  // Maps.ImportMap: parses, validates and stores a GeoJSON map document,
  // then reloads.
  core::StatusOr<v1::ImportMapResponse> Import(const std::string& geojson);
  // Maps.ListBuildings and Maps.FindDoor.
  core::Status ListBuildings(const v1::ListBuildingsRequest& request,
                             v1::ListBuildingsResponse* response) const;
  core::Status FindDoor(const v1::FindDoorRequest& request, v1::FindDoorResponse* response) const;

 private:
  storage::Store* store_;
  mutable std::mutex mu_;
  std::shared_ptr<const core::map::IndoorMap> map_;
};

}  // namespace seamnav::server
