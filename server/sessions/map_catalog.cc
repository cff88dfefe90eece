#include "server/sessions/map_catalog.h"

#include <algorithm>
#include <utility>

#include "core/geo/wgs84.h"
#include "mapformats/floor_plan_geojson.h"
#include "mapformats/floor_plan_image.h"
#include "mapformats/imdf.h"
#include "mapformats/map_geojson.h"
#include "mapformats/zip_archive.h"
#include "session/session_engine.h"

namespace seamnav::server {

core::Status MapCatalog::Load() {
  auto buildings = store_->LoadBuildings();
  if (!buildings.ok()) return buildings.status();
  // The shared buildings, then each tenant's own after them.
  std::unordered_map<std::string, core::map::Map> by_tenant;
  core::map::Map shared;
  for (auto& b : *buildings) {
    if (b.tenant_id == kDefaultTenant) shared.buildings.push_back(std::move(b.building));
  }
  for (auto& b : *buildings) {
    if (b.tenant_id == kDefaultTenant) continue;
    auto [it, fresh] = by_tenant.try_emplace(b.tenant_id);
    if (fresh) it->second.buildings = shared.buildings;
    it->second.buildings.push_back(std::move(b.building));
  }
  std::unordered_map<std::string, std::shared_ptr<const core::map::IndoorMap>> maps;
  // The shared buildings' walkable grids are derived once, and every
  // tenant's map (the shared buildings first) shares them.
  std::shared_ptr<const core::map::IndoorMap> shared_map;
  if (!shared.buildings.empty()) {
    auto indoor = core::map::IndoorMap::Create(std::move(shared));
    if (!indoor.ok()) return indoor.status();
    shared_map = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
    maps.emplace(kDefaultTenant, shared_map);
  }
  for (auto& [tenant, m] : by_tenant) {
    auto indoor = core::map::IndoorMap::Create(std::move(m), shared_map.get());
    if (!indoor.ok()) return indoor.status();
    maps.emplace(tenant, std::make_shared<const core::map::IndoorMap>(std::move(*indoor)));
  }
  std::lock_guard<std::mutex> lock(mu_);
  maps_ = std::move(maps);
  return core::Status::Ok();
}

std::shared_ptr<const core::map::IndoorMap> MapCatalog::map(const std::string& tenant_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = maps_.find(tenant_id);
  if (it == maps_.end()) it = maps_.find(kDefaultTenant);
  return it == maps_.end() ? nullptr : it->second;
}

core::StatusOr<std::optional<storage::StoredBuilding>> MapCatalog::Replaceable(
    const std::string& id, const Principal& by, std::string* tenant) const {
  auto stored = store_->LoadBuilding(id);
  if (!stored.ok() && stored.status().code() != core::StatusCode::kNotFound) {
    return stored.status();
  }
  *tenant = by.tenant_id;
  if (!stored.ok()) return std::optional<storage::StoredBuilding>();
  if (stored->tenant_id != by.tenant_id && by.tenant_id != kDefaultTenant) {
    return core::PermissionDenied("building " + id +
                                  " belongs to another tenant: choose another id");
  }
  *tenant = stored->tenant_id;  // the default tenant's admins replace it for its owner
  return std::optional<storage::StoredBuilding>(std::move(*stored));
}

namespace {

void Count(const core::map::Building& b, v1::ImportMapResponse* response) {
  response->add_building_ids(b.id);
  response->set_levels(response->levels() + static_cast<int32_t>(b.levels.size()));
  response->set_rooms(response->rooms() + static_cast<int32_t>(b.rooms.size()));
  response->set_doors(response->doors() + static_cast<int32_t>(b.doors.size()));
  response->set_floor_plans(response->floor_plans() + static_cast<int32_t>(b.floor_plans.size()));
}

// Level indices a plan may have (a building of 200 storeys, 100 basements).
constexpr int kMinPlanLevel = -100;
constexpr int kMaxPlanLevel = 200;

}  // namespace

core::StatusOr<v1::ImportMapResponse> MapCatalog::Import(const v1::ImportMapRequest& request,
                                                         const Principal& by) {
  switch (request.format()) {
    case v1::MAP_FORMAT_UNSPECIFIED:
    case v1::MAP_FORMAT_SEAMNAV:
      break;
    case v1::MAP_FORMAT_FLOOR_PLAN_GEOJSON:
    case v1::MAP_FORMAT_FLOOR_PLAN_IMAGE:
      return ImportFloorPlan(request, by);
    case v1::MAP_FORMAT_IMDF:
      break;
    default:
      return core::InvalidArgument("format: unknown map format " +
                                   std::to_string(static_cast<int>(request.format())));
  }
  const bool imdf = request.format() == v1::MAP_FORMAT_IMDF;
  const char* kind = imdf ? "an IMDF venue" : "a seamnav.map/1 document";
  for (const auto& [field, set] : {std::pair{"building_id", !request.building_id().empty()},
                                   std::pair{"level", request.level() != 0},
                                   std::pair{"building_name", !request.building_name().empty()},
                                   std::pair{"level_name", !request.level_name().empty()}}) {
    if (set) {
      return core::InvalidArgument(std::string(field) +
                                   ": only for MAP_FORMAT_FLOOR_PLAN_GEOJSON or _IMAGE (" + kind +
                                   " names its own buildings and levels)");
    }
  }
  if (!request.image().empty() || request.has_image_georef()) {
    return core::InvalidArgument("image: only for MAP_FORMAT_FLOOR_PLAN_IMAGE");
  }
  const bool has_files = request.files_size() > 0 || !request.archive().empty();
  if (imdf != has_files) {
    return core::InvalidArgument(imdf ? "files: MAP_FORMAT_IMDF needs the venue's files or archive"
                                      : "files: only for MAP_FORMAT_IMDF");
  }
  if (request.files_size() > 0 && !request.archive().empty()) {
    return core::InvalidArgument("archive: give the files or their archive, not both");
  }
  if (imdf && !request.geojson().empty()) {
    return core::InvalidArgument("geojson: not for MAP_FORMAT_IMDF (the files are in files)");
  }
  core::StatusOr<core::map::Map> parsed = core::Status::Ok();
  std::string source;  // stored with each building: its map as imported
  if (imdf) {
    std::vector<formats::ImdfFile> files;
    if (!request.archive().empty()) {
      auto entries = formats::ReadZip(request.archive());
      if (!entries.ok()) return core::InvalidArgument("archive: " + entries.status().message());
      files = std::move(*entries);
    }
    for (const auto& f : request.files()) files.push_back({f.name(), f.content()});
    auto venue = formats::ParseImdf(files);
    if (!venue.ok()) return venue.status();
    parsed = std::move(venue->map);
    // Stored as seamnav.map/1, which a restart reads back.
    source = formats::WriteMapGeoJson(*parsed);
  } else {
    parsed = formats::ParseMapGeoJson(request.geojson());
    source = request.geojson();
  }
  if (!parsed.ok()) return parsed.status();
  std::lock_guard<std::mutex> import_lock(import_mu_);
  v1::ImportMapResponse response;
  // Every building may be replaced by `by` before any is saved.
  std::vector<std::pair<std::optional<storage::StoredBuilding>, std::string>> before;
  for (const auto& b : parsed->buildings) {
    std::string tenant;
    auto stored = Replaceable(b.id, by, &tenant);
    if (!stored.ok()) return stored.status();
    before.emplace_back(std::move(*stored), std::move(tenant));
  }
  for (size_t i = 0; i < parsed->buildings.size(); ++i) {
    auto& b = parsed->buildings[i];
    auto& [stored, tenant] = before[i];
    // Floor plans imported for the building before stay, on the levels it
    // still has and gives no outline of its own.
    if (stored) {
      const size_t own = b.floor_plans.size();
      for (auto& plan : stored->building.floor_plans) {
        const bool replaced = std::any_of(b.floor_plans.begin(), b.floor_plans.begin() + own,
                                          [&](const auto& p) { return p.level == plan.level; });
        if (!replaced && core::map::IndoorMap::FindLevel(b, plan.level) != nullptr) {
          b.floor_plans.push_back(std::move(plan));
        }
      }
      std::sort(b.floor_plans.begin(), b.floor_plans.end(),
                [](const auto& x, const auto& y) { return x.level < y.level; });
    }
    Count(b, &response);
    if (auto s = store_->SaveBuildingSync(std::move(b), source, tenant); !s.ok()) {
      return s;
    }
  }
  if (auto s = Load(); !s.ok()) return s;
  return response;
}

core::StatusOr<v1::ImportMapResponse> MapCatalog::ImportFloorPlan(
    const v1::ImportMapRequest& request, const Principal& by) {
  if (auto s = session::CheckIdentifier(request.building_id(), "building_id"); !s.ok()) return s;
  if (request.level() < kMinPlanLevel || request.level() > kMaxPlanLevel) {
    return core::InvalidArgument("level must be in [" + std::to_string(kMinPlanLevel) + ", " +
                                 std::to_string(kMaxPlanLevel) + "], got " +
                                 std::to_string(request.level()));
  }
  for (const auto& [field, value] : {std::pair{"building_name", &request.building_name()},
                                     std::pair{"level_name", &request.level_name()}}) {
    if (value->empty()) continue;
    if (auto s = session::CheckIdentifier(*value, field); !s.ok()) return s;
  }
  if (request.files_size() > 0 || !request.archive().empty()) {
    return core::InvalidArgument("files: only for MAP_FORMAT_IMDF");
  }
  formats::FloorPlanImport import;
  import.building_id = request.building_id();
  import.building_name = request.building_name();
  import.level = request.level();
  import.level_name = request.level_name();
  core::map::Building plan_building;
  std::string plan_source;  // what is stored as the building's source if it is new
  if (request.format() == v1::MAP_FORMAT_FLOOR_PLAN_IMAGE) {
    if (!request.geojson().empty()) {
      return core::InvalidArgument(
          "geojson: not for MAP_FORMAT_FLOOR_PLAN_IMAGE (the PNG is in image)");
    }
    if (request.image().empty()) return core::InvalidArgument("image: the PNG is missing");
    if (!request.has_image_georef()) {
      return core::InvalidArgument("image_georef: required (centre, rotation, m_per_px)");
    }
    formats::FloorPlanImageImport image_import;
    image_import.plan = import;
    const v1::ImageGeoref& g = request.image_georef();
    image_import.georef = {g.centre_lat_deg(), g.centre_lon_deg(), g.rotation_deg(), g.m_per_px()};
    if (g.has_walkable_min_luminance()) {
      image_import.classes.walkable_min_luminance = g.walkable_min_luminance();
    }
    if (g.has_min_opaque_alpha()) image_import.classes.min_opaque_alpha = g.min_opaque_alpha();
    image_import.classes.transparent_walkable = g.transparent_walkable();
    image_import.classes.outside_from_edge = g.outside_from_edge();
    if (g.has_edge_gap_m()) image_import.classes.edge_gap_m = g.edge_gap_m();
    image_import.classes.min_obstacle_m2 = g.min_obstacle_m2();
    auto parsed = formats::ParseFloorPlanImage(request.image(), image_import);
    if (!parsed.ok()) return parsed.status();
    plan_building = std::move(parsed->map.buildings.front());
  } else {
    if (!request.image().empty() || request.has_image_georef()) {
      return core::InvalidArgument("image: only for MAP_FORMAT_FLOOR_PLAN_IMAGE");
    }
    auto parsed = formats::ParseFloorPlanGeoJson(request.geojson(), import);
    if (!parsed.ok()) return parsed.status();
    plan_building = std::move(parsed->map.buildings.front());
    plan_source = request.geojson();
  }

  std::lock_guard<std::mutex> import_lock(import_mu_);
  std::string tenant;
  auto replaceable = Replaceable(request.building_id(), by, &tenant);
  if (!replaceable.ok()) return replaceable.status();
  std::optional<storage::StoredBuilding>& stored = *replaceable;
  core::map::Building building;
  std::string source;
  if (stored) {
    // Into the building as it is: the plan in the building's own frame, the
    // level added if the building has none of that index.
    building = std::move(stored->building);
    source = std::move(stored->source_geojson);
    const core::geo::LocalFrame from(plan_building.origin);
    const core::geo::LocalFrame to(building.origin);
    core::map::FloorPlan plan = std::move(plan_building.floor_plans.front());
    auto reframe = [&](core::map::Point2& p) {
      const core::geo::Enu e = to.ToEnu(from.ToGeodetic({p.east_m, p.north_m, 0.0}));
      p = {e.east_m, e.north_m};
    };
    for (auto* rings : {&plan.outlines, &plan.obstacles}) {
      for (auto& ring : *rings) {
        for (core::map::Point2& p : ring) reframe(p);
      }
    }
    // (The image keeps its rotation: the two frames' north differ by far
    // less than a pixel across a building.)
    if (plan.raster) reframe(plan.raster->centre);
    std::erase_if(building.floor_plans,
                  [&](const core::map::FloorPlan& f) { return f.level == plan.level; });
    building.floor_plans.push_back(std::move(plan));
    std::sort(building.floor_plans.begin(), building.floor_plans.end(),
              [](const auto& a, const auto& b) { return a.level < b.level; });
    if (core::map::IndoorMap::FindLevel(building, request.level()) == nullptr) {
      building.levels.push_back(plan_building.levels.front());
    }
  } else {
    building = std::move(plan_building);
    // A new building from an image keeps its map as seamnav.map/1 (the
    // raster itself is in the floor plan tables).
    if (plan_source.empty()) {
      core::map::Map written;  // (written without copying the raster)
      written.buildings.push_back(std::move(building));
      source = formats::WriteMapGeoJson(written);
      building = std::move(written.buildings.front());
    } else {
      source = std::move(plan_source);
    }
  }
  v1::ImportMapResponse response;
  Count(building, &response);
  if (auto s = store_->SaveBuildingSync(std::move(building), std::move(source), tenant); !s.ok()) {
    return s;
  }
  if (auto s = Load(); !s.ok()) return s;
  return response;
}

core::Status MapCatalog::ListBuildings(const v1::ListBuildingsRequest& /*request*/,
                                       v1::ListBuildingsResponse* response,
                                       const Principal& by) const {
  auto current = map(by.tenant_id);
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
    for (const auto& plan : b.floor_plans) info->add_floor_plan_levels(plan.level);
  }
  return core::Status::Ok();
}

core::Status MapCatalog::FindDoor(const v1::FindDoorRequest& request,
                                  v1::FindDoorResponse* response, const Principal& by) const {
  auto current = map(by.tenant_id);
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
