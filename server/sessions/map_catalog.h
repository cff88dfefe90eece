// The indoor maps the service knows: loaded from the store at start, replaced
// as a whole when a map is imported, shared read-only by every session (a
// session keeps the map it opened with). Thread-safe. No gRPC.
//
// Maps per tenant: a building belongs to the tenant whose admin imported it.
// The default tenant's buildings are shared: every tenant's map holds them
// and its own, and no other tenant's. Only the owner's admins, or the
// default tenant's, replace a building (the owner stays).
#pragma once

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "seamnav/v1/maps.pb.h"
#include "server/sessions/auth.h"
#include "server/storage/store.h"

namespace seamnav::server {

class MapCatalog {
 public:
  explicit MapCatalog(storage::Store* store) : store_(store) {}

  // Loads the stored buildings into the in-memory map.
  core::Status Load();
  // A tenant's current map (the shared buildings and its own); null when it
  // has none. map() is the default tenant's (the shared buildings only).
  std::shared_ptr<const core::map::IndoorMap> map(const std::string& tenant_id) const;
  std::shared_ptr<const core::map::IndoorMap> map() const { return map(kDefaultTenant); }

  // Maps.ImportMap: parses, validates and stores the request's document in
  // its format (a seamnav.map/1 document's buildings replace their stored
  // namesakes; a floor plan adds or replaces one level's plan of its
  // building), then reloads. INVALID_ARGUMENT names the field or feature.
  // PERMISSION_DENIED for a building another tenant owns.
  core::StatusOr<v1::ImportMapResponse> Import(const v1::ImportMapRequest& request,
                                               const Principal& by = Principal{});
  // Maps.ListBuildings and Maps.FindDoor.
  core::Status ListBuildings(const v1::ListBuildingsRequest& request,
                             v1::ListBuildingsResponse* response,
                             const Principal& by = Principal{}) const;
  core::Status FindDoor(const v1::FindDoorRequest& request, v1::FindDoorResponse* response,
                        const Principal& by = Principal{}) const;

 private:
  core::StatusOr<v1::ImportMapResponse> ImportFloorPlan(const v1::ImportMapRequest& request,
                                                        const Principal& by);
  // The stored building of that id (NOT_FOUND if none), if `by` may replace
  // it; and the tenant it is saved for.
  core::StatusOr<std::optional<storage::StoredBuilding>> Replaceable(const std::string& id,
                                                                      const Principal& by,
                                                                      std::string* tenant) const;

  storage::Store* store_;
  // Held by an import across its read, merge and write of a building.
  std::mutex import_mu_;
  mutable std::mutex mu_;
  // By tenant id; kDefaultTenant's holds the shared buildings only.
  std::unordered_map<std::string, std::shared_ptr<const core::map::IndoorMap>> maps_;
};

}  // namespace seamnav::server
