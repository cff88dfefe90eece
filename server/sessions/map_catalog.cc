#include "server/sessions/map_catalog.h"

#include "mapformats/map_geojson.h"

namespace seamnav::server {

core::Status MapCatalog::Load() {
  auto buildings = store_->LoadBuildings();
  if (!buildings.ok()) return buildings.status();
  core::map::Map m;
  for (auto& b : *buildings) m.buildings.push_back(std::move(b.building));
  if (m.buildings.empty()) {
    std::lock_guard<std::mutex> lock(mu_);
    map_.reset();
    return core::Status::Ok();
  }
  auto indoor = core::map::IndoorMap::Create(std::move(m));
  if (!indoor.ok()) return indoor.status();
  auto shared = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
  std::lock_guard<std::mutex> lock(mu_);
  map_ = std::move(shared);
  return core::Status::Ok();
}

std::shared_ptr<const core::map::IndoorMap> MapCatalog::map() const {
  std::lock_guard<std::mutex> lock(mu_);
  return map_;
}

core::StatusOr<v1::ImportMapResponse> MapCatalog::Import(const std::string& geojson) {
  auto parsed = formats::ParseMapGeoJson(geojson);
  if (!parsed.ok()) return parsed.status();
  v1::ImportMapResponse response;
  for (auto& b : parsed->buildings) {
    response.add_building_ids(b.id);
    response.set_levels(response.levels() + static_cast<int32_t>(b.levels.size()));
    response.set_rooms(response.rooms() + static_cast<int32_t>(b.rooms.size()));
    response.set_doors(response.doors() + static_cast<int32_t>(b.doors.size()));
    if (auto s = store_->SaveBuildingSync(std::move(b), geojson); !s.ok()) return s;
  }
  if (auto s = Load(); !s.ok()) return s;
  return response;
}

core::Status MapCatalog::ListBuildings(const v1::ListBuildingsRequest& /*request*/,
                                       v1::ListBuildingsResponse* response) const {
  auto current = map();
  if (!current) return core::Status::Ok();
  for (const auto& b : current->map().buildings) {
    auto* info = response->add_buildings();
    info->set_building_id(b.id);
    info->set_name(b.name);
    info->set_origin_lat_deg(b.origin.lat_deg);
    info->set_origin_lon_deg(b.origin.lon_deg);
    info->set_origin_alt_m(b.origin.alt_m);
    for (const auto& l : b.levels) info->add_levels(l.index);
    info->set_rooms(static_cast<int32_t>(b.rooms.size()));
    info->set_doors(static_cast<int32_t>(b.doors.size()));
  }
  return core::Status::Ok();
}

core::Status MapCatalog::FindDoor(const v1::FindDoorRequest& request,
                                  v1::FindDoorResponse* response) const {
  auto current = map();
  if (!current) return core::FailedPrecondition("no indoor map is loaded");
  if (request.text().size() > 256) return core::InvalidArgument("text: at most 256 bytes");
  if (request.max_candidates() < 0 || request.max_candidates() > 100) {
    return core::InvalidArgument("max_candidates must be in [0, 100]");
  }
  core::map::DoorQuery query;
  query.text = request.text();
  if (request.has_building_id()) query.building_id = request.building_id();
  if (request.has_floor()) query.level = request.floor();
  query.max_candidates = request.max_candidates() == 0 ? 5 : request.max_candidates();
  auto candidates = current->FindDoors(query);
  if (!candidates.ok()) return candidates.status();
  for (const auto& c : *candidates) {
    auto* out = response->add_candidates();
    out->set_building_id(c.building->id);
    out->set_door_id(c.door->id);
    out->set_door_text(c.door->text);
    out->set_floor(c.door->level);
    out->set_score(c.score);
    out->set_reason(c.reason);
    const auto pose = current->StartPoseAt(*c.building, *c.door);
    out->set_lat_deg(pose.geodetic.lat_deg);
    out->set_lon_deg(pose.geodetic.lon_deg);
    out->set_heading_deg(pose.heading_deg);
  }
  return core::Status::Ok();
}

}  // namespace seamnav::server
