#include "mapformats/imdf.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string_view>
#include <utility>

#include "core/geo/wgs84.h"
#include "core/map/geometry.h"
#include "mapformats/geojson_geometry.h"
#include "mapformats/map_geojson.h"

namespace seamnav::formats {
namespace {

using core::map::Point2;
using geojson::Errors;
using geojson::Json;
using geojson::LonLat;
using geojson::PolygonRings;

// How far an opening's middle may be from a room's boundary to be its door, m.
constexpr double kDoorOnWallM = 0.5;

const std::set<std::string_view> kObstacleUnits = {"structure", "column",    "brick", "concrete",
                                                   "drywall",   "glass",     "wood",  "opentobelow",
                                                   "water",     "vegetation"};
const std::set<std::string_view> kOpenUnits = {
    "walkway", "lobby", "unenclosedarea", "footbridge",    "ramp",       "platform",
    "parking", "road",  "terrace",        "movingwalkway", "fieldofplay"};
const std::set<std::string_view> kNeeded = {"building", "level", "unit",        "opening",
                                            "fixture",  "venue", "relationship"};

std::string BaseName(const std::string& name) {
  const size_t slash = name.find_last_of("/\\");
  return slash == std::string::npos ? name : name.substr(slash + 1);
}

// An IMDF label ({"en": "Room 112"}): "en", else the first string; "" if none.
std::string Label(const Json& props, const char* key) {
  const auto it = props.find(key);
  if (it == props.end()) return "";
  if (it->is_string()) return it->get<std::string>();
  if (!it->is_object()) return "";
  if (const auto en = it->find("en"); en != it->end() && en->is_string()) {
    return en->get<std::string>();
  }
  for (const auto& [k, v] : it->items()) {
    if (v.is_string()) return v.get<std::string>();
  }
  return "";
}

std::string Text(const Json& props, const char* key) {
  const auto it = props.find(key);
  return it != props.end() && it->is_string() ? it->get<std::string>() : "";
}

// Trims and collapses whitespace; control characters dropped.
std::string Clean(std::string s) {
  std::string out;
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) c = ' ';
    if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
    out.push_back(static_cast<char>(c));
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

struct Feature {
  const Json* json = nullptr;
  std::string where;  // "unit.geojson features[3] (id ...)"
  std::string id;
  const Json* props = nullptr;
  const Json* geometry = nullptr;
};

// The features of one file, each with its properties object.
std::vector<Feature> Features(const Json& doc, const std::string& file, Errors* errors) {
  std::vector<Feature> out;
  const auto features = doc.find("features");
  if (!doc.is_object() || features == doc.end() || !features->is_array()) {
    errors->Add(file + " is not a GeoJSON FeatureCollection (no features)");
    return out;
  }
  static const Json kEmpty = Json::object();
  for (size_t i = 0; i < features->size(); ++i) {
    const Json& f = (*features)[i];
    Feature feature;
    feature.json = &f;
    feature.where = file + " features[" + std::to_string(i) + "]";
    if (!f.is_object()) {
      errors->Add(feature.where + " is not a Feature object");
      continue;
    }
    if (const auto id = f.find("id"); id != f.end() && id->is_string()) {
      feature.id = id->get<std::string>();
      feature.where += " (id " + feature.id + ")";
    }
    const auto props = f.find("properties");
    feature.props = props != f.end() && props->is_object() ? &*props : &kEmpty;
    const auto g = f.find("geometry");
    feature.geometry = g != f.end() && g->is_object() ? &*g : nullptr;
    out.push_back(std::move(feature));
  }
  return out;
}

struct LevelRef {
  size_t building = 0;  // index into the map's buildings
  int index = 0;
};

}  // namespace

core::StatusOr<ImdfDocument> ParseImdf(const std::vector<ImdfFile>& files) {
  if (files.size() > kMaxImdfFiles) {
    return core::InvalidArgument("IMDF: " + std::to_string(files.size()) + " files (limit " +
                                 std::to_string(kMaxImdfFiles) + ")");
  }
  ImdfDocument out;
  std::map<std::string, Json> docs;  // "level" -> document
  size_t total_features = 0;
  for (const ImdfFile& f : files) {
    const std::string base = BaseName(f.name);
    const size_t dot = base.rfind(".geojson");
    const std::string kind = dot == std::string::npos ? base : base.substr(0, dot);
    if (dot == std::string::npos || dot + 8 != base.size() || !kNeeded.contains(kind)) {
      out.skipped_files.push_back(base);
      continue;
    }
    if (docs.contains(kind)) return core::InvalidArgument("IMDF: two " + base + " files");
    auto doc = geojson::ParseDocument(f.content, base.c_str());
    if (!doc.ok()) return doc.status();
    if (const auto fs = doc->find("features");
        doc->is_object() && fs != doc->end() && fs->is_array()) {
      total_features += fs->size();
    }
    docs[kind] = std::move(*doc);
  }
  if (total_features > kMaxMapFeatures) {
    return core::InvalidArgument("IMDF: " + std::to_string(total_features) + " features (limit " +
                                 std::to_string(kMaxMapFeatures) + ")");
  }
  if (!docs.contains("level")) return core::InvalidArgument("IMDF: no level.geojson");

  Errors errors;
  auto features_of = [&](const char* kind) {
    const auto it = docs.find(kind);
    if (it == docs.end()) return std::vector<Feature>{};
    return Features(it->second, std::string(kind) + ".geojson", &errors);
  };

  // Buildings.
  std::map<std::string, size_t> building_of_id;
  for (const Feature& f : features_of("building")) {
    if (f.id.empty()) {
      errors.Add(f.where + ": id is missing");
      continue;
    }
    if (building_of_id.contains(f.id)) {
      errors.Add(f.where + ": id repeats an earlier building");
      continue;
    }
    core::map::Building b;
    b.id = f.id;
    b.name = Clean(Label(*f.props, "name"));
    building_of_id[f.id] = out.map.buildings.size();
    out.map.buildings.push_back(std::move(b));
  }
  const bool one_building = out.map.buildings.empty();
  if (one_building) {
    core::map::Building b;
    b.id = "imdf";
    for (const Feature& f : features_of("venue")) {
      if (!f.id.empty()) b.id = f.id;
      b.name = Clean(Label(*f.props, "name"));
      break;
    }
    out.map.buildings.push_back(std::move(b));
  }

  // Levels: their buildings, ordinals and outlines (in degrees until every
  // building's origin is known).
  struct PendingRings {
    LevelRef level;
    std::vector<PolygonRings> polygons;
    bool outline = false;  // outer rings are outlines (a level), else obstacles
  };
  std::vector<PendingRings> pending;
  std::map<std::string, std::vector<LevelRef>> levels_of_id;
  std::vector<geojson::Ring> all_rings;  // for the buildings' boxes
  std::vector<std::vector<size_t>> rings_of_building(out.map.buildings.size());
  for (const Feature& f : features_of("level")) {
    if (f.id.empty()) {
      errors.Add(f.where + ": id is missing");
      continue;
    }
    const auto ordinal = f.props->find("ordinal");
    if (ordinal == f.props->end() || !ordinal->is_number_integer() ||
        ordinal->get<int64_t>() < -100 || ordinal->get<int64_t>() > 200) {
      errors.Add(f.where + ": properties.ordinal must be an integer in [-100, 200]");
      continue;
    }
    const int index = static_cast<int>(ordinal->get<int64_t>());
    std::vector<size_t> buildings;
    if (one_building) {
      buildings.push_back(0);
    } else {
      const auto ids = f.props->find("building_ids");
      if (ids == f.props->end() || !ids->is_array() || ids->empty()) {
        errors.Add(f.where + ": properties.building_ids must name its buildings");
        continue;
      }
      for (const Json& id : *ids) {
        const auto it =
            id.is_string() ? building_of_id.find(id.get<std::string>()) : building_of_id.end();
        if (it == building_of_id.end()) {
          errors.Add(f.where + ": properties.building_ids names no building of building.geojson");
          continue;
        }
        buildings.push_back(it->second);
      }
    }
    std::string name = Clean(Label(*f.props, "short_name"));
    if (name.empty()) name = Clean(Label(*f.props, "name"));
    std::optional<std::vector<PolygonRings>> polygons;
    if (f.geometry != nullptr) polygons = geojson::ReadPolygons(*f.geometry, f.where, &errors);
    for (size_t b : buildings) {
      auto& building = out.map.buildings[b];
      if (core::map::IndoorMap::FindLevel(building, index) != nullptr) {
        errors.Add(f.where + ": building " + building.id + " has another level of ordinal " +
                   std::to_string(index));
        continue;
      }
      building.levels.push_back({index, name, std::nullopt, std::nullopt});
      levels_of_id[f.id].push_back({b, index});
      if (polygons && !polygons->empty()) {
        pending.push_back({{b, index}, *polygons, true});
        for (const auto& poly : *polygons) {
          for (const auto& ring : poly) {
            rings_of_building[b].push_back(all_rings.size());
            all_rings.push_back(ring);
          }
        }
      }
    }
  }
  if (!errors.empty()) return errors.ToStatus();
  for (auto& b : out.map.buildings) {
    std::sort(b.levels.begin(), b.levels.end(),
              [](const auto& x, const auto& y) { return x.index < y.index; });
  }

  // A building's origin: the centre of its levels' box (of every level's,
  // when its own have no geometry).
  auto box_of = [&](const std::vector<size_t>& rings) {
    GeoBox box{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
               -std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (size_t r : rings) {
      for (const LonLat& p : all_rings[r]) {
        box.lon_min = std::min(box.lon_min, p.lon);
        box.lat_min = std::min(box.lat_min, p.lat);
        box.lon_max = std::max(box.lon_max, p.lon);
        box.lat_max = std::max(box.lat_max, p.lat);
      }
    }
    return box;
  };
  std::vector<size_t> every(all_rings.size());
  for (size_t i = 0; i < every.size(); ++i) every[i] = i;
  if (every.empty()) {
    // No level geometry at all: the units' boxes place the venue.
    for (const char* kind : {"unit", "opening", "fixture"}) {
      const auto it = docs.find(kind);
      if (it == docs.end()) continue;
      if (auto box = geojson::Bounds(it->second.value("features", Json::array()))) {
        all_rings.push_back({{box->lon_min, box->lat_min}, {box->lon_max, box->lat_max}});
        every.push_back(all_rings.size() - 1);
      }
    }
    if (every.empty()) return core::InvalidArgument("IMDF: no coordinates in any file");
  }
  std::vector<core::geo::LocalFrame> frames;
  for (size_t b = 0; b < out.map.buildings.size(); ++b) {
    const GeoBox box = box_of(rings_of_building[b].empty() ? every : rings_of_building[b]);
    out.map.buildings[b].origin = {(box.lat_min + box.lat_max) / 2, (box.lon_min + box.lon_max) / 2,
                                   0.0};
    frames.emplace_back(out.map.buildings[b].origin);
  }

  auto level_plan = [&](const LevelRef& l) -> core::map::FloorPlan& {
    auto& plans = out.map.buildings[l.building].floor_plans;
    for (auto& p : plans) {
      if (p.level == l.index) return p;
    }
    plans.push_back({});
    plans.back().level = l.index;
    return plans.back();
  };
  auto add_rings = [&](const LevelRef& l, const std::vector<PolygonRings>& polygons, bool outline,
                       const std::string& where) {
    auto& plan = level_plan(l);
    for (const PolygonRings& rings : polygons) {
      for (size_t r = 0; r < rings.size(); ++r) {
        auto local = geojson::ToLocal(frames[l.building], rings[r]);
        if (local.size() < 3) {
          errors.Add(where + ": ring " + std::to_string(r) + " has " +
                     std::to_string(local.size()) + " distinct vertices (need >= 3)");
          continue;
        }
        if (outline) {
          (r == 0 ? plan.outlines : plan.obstacles).push_back(std::move(local));
        } else if (r == 0) {
          plan.obstacles.push_back(std::move(local));
        }
      }
    }
  };
  for (const PendingRings& p : pending) add_rings(p.level, p.polygons, p.outline, "level.geojson");

  auto levels_for = [&](const Feature& f) -> const std::vector<LevelRef>* {
    const std::string level_id = Text(*f.props, "level_id");
    const auto it = levels_of_id.find(level_id);
    if (it == levels_of_id.end()) {
      errors.Add(f.where + ": properties.level_id names no level of level.geojson");
      return nullptr;
    }
    return &it->second;
  };

  // A unit's or fixture's polygons; nullopt (and an error) for other geometry.
  auto polygons_of = [&](const Feature& f) -> std::optional<std::vector<PolygonRings>> {
    auto polygons = f.geometry != nullptr
                        ? geojson::ReadPolygons(*f.geometry, f.where + ".geometry", &errors)
                        : std::nullopt;
    if (!polygons) errors.Add(f.where + ": geometry is not a Polygon or MultiPolygon");
    return polygons;
  };

  // Level links a unit's category does not say: the units that a stairs,
  // elevator or escalator relationship passes through.
  std::map<std::string, core::map::RoomUse> linked_units;
  for (const Feature& f : features_of("relationship")) {
    const auto use = core::map::RoomUseFromName(Text(*f.props, "category"));
    if (!use || *use == core::map::RoomUse::kRoom) continue;
    auto add = [&](const Json& ref) {
      if (ref.is_object() && Text(ref, "feature_type") == "unit") {
        if (const std::string id = Text(ref, "id"); !id.empty()) linked_units.emplace(id, *use);
      }
    };
    for (const char* key : {"origin", "destination"}) {
      if (const auto it = f.props->find(key); it != f.props->end()) add(*it);
    }
    if (const auto it = f.props->find("intermediary"); it != f.props->end() && it->is_array()) {
      for (const Json& ref : *it) add(ref);
    }
  }

  // Units.
  std::map<std::string, int> room_ids;  // unit id -> rooms made of it, for unique ids
  // Per building, per room: numbered by a name (not by its category).
  std::vector<std::vector<bool>> room_named(out.map.buildings.size());
  for (const Feature& f : features_of("unit")) {
    const auto* levels = levels_for(f);
    if (levels == nullptr) continue;
    const std::string category = Text(*f.props, "category");
    auto polygons = polygons_of(f);
    if (!polygons) continue;
    ++out.units;
    for (const LevelRef& l : *levels) {
      if (kObstacleUnits.contains(category)) {
        add_rings(l, *polygons, false, f.where);
        continue;
      }
      if (kOpenUnits.contains(category)) continue;
      std::string number = Clean(Label(*f.props, "name"));
      if (number.empty()) number = Clean(Label(*f.props, "alt_name"));
      const bool named = !number.empty();
      if (!named) number = category.empty() ? "unit" : category;
      auto& building = out.map.buildings[l.building];
      for (size_t k = 0; k < polygons->size(); ++k) {
        auto local = geojson::ToLocal(frames[l.building], (*polygons)[k].front());
        if (local.size() < 3) {
          errors.Add(f.where + ": polygon " + std::to_string(k) + " has " +
                     std::to_string(local.size()) + " distinct vertices (need >= 3)");
          continue;
        }
        std::string id = f.id.empty() ? "unit" : f.id;
        const int n = room_ids[id]++;
        if (n > 0 || levels->size() > 1) {
          id += "#" + std::to_string(l.index) + "." + std::to_string(n);
        }
        core::map::RoomUse use =
            core::map::RoomUseFromName(category).value_or(core::map::RoomUse::kRoom);
        if (const auto linked = linked_units.find(f.id);
            use == core::map::RoomUse::kRoom && linked != linked_units.end()) {
          use = linked->second;
        }
        building.rooms.push_back({std::move(id), number, l.index, std::move(local), use});
        room_named[l.building].push_back(named);
      }
    }
  }

  // Openings: doors of the rooms they lie on.
  std::map<std::string, int> door_ids;
  for (const Feature& f : features_of("opening")) {
    const auto* levels = levels_for(f);
    if (levels == nullptr) continue;
    std::vector<LonLat> line;
    if (f.geometry != nullptr) {
      const auto type = f.geometry->find("type");
      const auto coords = f.geometry->find("coordinates");
      if (type != f.geometry->end() && type->is_string() && *type == "LineString" &&
          coords != f.geometry->end() && coords->is_array()) {
        for (const Json& c : *coords) {
          LonLat p;
          if (!geojson::ReadPosition(c, &p)) {
            line.clear();
            break;
          }
          line.push_back(p);
        }
      }
    }
    if (line.size() < 2) {
      errors.Add(f.where + ": geometry is not a LineString of >= 2 positions");
      continue;
    }
    for (const LevelRef& l : *levels) {
      auto& building = out.map.buildings[l.building];
      const Point2 a = TangentPlanePoint(frames[l.building], line.front().lat, line.front().lon);
      const Point2 b = TangentPlanePoint(frames[l.building], line.back().lat, line.back().lon);
      const Point2 mid{(a.east_m + b.east_m) / 2, (a.north_m + b.north_m) / 2};
      // The nearest room boundary within kDoorOnWallM, named rooms first.
      const core::map::Room* room = nullptr;
      double best = kDoorOnWallM;
      bool best_named = false;
      for (size_t ri = 0; ri < building.rooms.size(); ++ri) {
        const core::map::Room& r = building.rooms[ri];
        if (r.level != l.index) continue;
        double d = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < r.polygon.size(); ++i) {
          d = std::min(d, core::map::PointSegmentDistance(mid, r.polygon[i],
                                                          r.polygon[(i + 1) % r.polygon.size()]));
        }
        const bool named = room_named[l.building][ri];
        if (d > kDoorOnWallM || (best_named && !named)) continue;
        if (room == nullptr || (named && !best_named) || d < best) {
          room = &r;
          best = d;
          best_named = named;
        }
      }
      if (room == nullptr) {
        ++out.skipped_openings;
        continue;
      }
      core::map::Door door;
      const double len = std::hypot(b.east_m - a.east_m, b.north_m - a.north_m);
      door.corridor_bearing_deg = len > 1e-6 ? core::map::BearingDeg(a, b) : 0.0;
      // The room's side for someone walking along the opening: the sign of
      // the cross product of the walk and the way into the room.
      Point2 c{0, 0};
      for (const auto& v : room->polygon) c = {c.east_m + v.east_m, c.north_m + v.north_m};
      c = {c.east_m / static_cast<double>(room->polygon.size()),
           c.north_m / static_cast<double>(room->polygon.size())};
      const double cross = (b.east_m - a.east_m) * (c.north_m - mid.north_m) -
                           (b.north_m - a.north_m) * (c.east_m - mid.east_m);
      door.side = cross > 0 ? core::map::DoorSide::kLeft : core::map::DoorSide::kRight;
      door.position = mid;
      door.level = l.index;
      door.text = room->number;
      if (door.text.empty()) door.text = Clean(Label(*f.props, "name"));
      if (door.text.empty()) door.text = Text(*f.props, "category");
      if (door.text.empty()) door.text = "opening";
      std::string id = f.id.empty() ? "opening" : f.id;
      const int n = door_ids[id]++;
      if (n > 0 || levels->size() > 1)
        id += "#" + std::to_string(l.index) + "." + std::to_string(n);
      door.id = std::move(id);
      building.doors.push_back(std::move(door));
      ++out.openings;
    }
  }

  // Fixtures: obstacles.
  for (const Feature& f : features_of("fixture")) {
    const auto* levels = levels_for(f);
    if (levels == nullptr) continue;
    auto polygons = polygons_of(f);
    if (!polygons) continue;
    ++out.fixtures;
    for (const LevelRef& l : *levels) add_rings(l, *polygons, false, f.where);
  }
  if (!errors.empty()) return errors.ToStatus();

  for (auto& b : out.map.buildings) {
    std::erase_if(b.floor_plans, [](const core::map::FloorPlan& p) { return p.outlines.empty(); });
    std::sort(b.floor_plans.begin(), b.floor_plans.end(),
              [](const auto& x, const auto& y) { return x.level < y.level; });
  }
  std::erase_if(out.map.buildings, [](const core::map::Building& b) { return b.levels.empty(); });
  if (out.map.buildings.empty()) return core::InvalidArgument("IMDF: no building has a level");
  for (std::string& e : core::map::ValidationErrors(out.map)) errors.Add(std::move(e));
  if (!errors.empty()) return errors.ToStatus();
  return out;
}

}  // namespace seamnav::formats
