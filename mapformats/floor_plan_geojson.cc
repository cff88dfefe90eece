#include "mapformats/floor_plan_geojson.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/map/geometry.h"
#include "mapformats/map_geojson.h"

namespace seamnav::formats {
namespace {

using Json = nlohmann::json;
using core::map::Point2;

constexpr size_t kMaxErrors = 10;

struct LonLat {
  double lon = 0.0, lat = 0.0;
};
using Ring = std::vector<LonLat>;
using PolygonRings = std::vector<Ring>;  // outer ring first, then holes

class Errors {
 public:
  void Add(std::string e) {
    ++count_;
    if (list_.size() < kMaxErrors) list_.push_back(std::move(e));
  }
  bool empty() const { return count_ == 0; }
  core::Status ToStatus() const {
    std::string m;
    for (const auto& e : list_) m += (m.empty() ? "" : "; ") + e;
    if (count_ > list_.size()) m += " (and " + std::to_string(count_ - list_.size()) + " more)";
    return core::InvalidArgument(m);
  }

 private:
  std::vector<std::string> list_;
  size_t count_ = 0;
};

// A position [lon, lat, ...]; false (and an error) if it is not one.
bool ReadPosition(const Json& j, LonLat* out) {
  if (!j.is_array() || j.size() < 2 || !j[0].is_number() || !j[1].is_number()) return false;
  out->lon = j[0].get<double>();
  out->lat = j[1].get<double>();
  return std::isfinite(out->lon) && std::isfinite(out->lat) && std::abs(out->lat) <= 90 &&
         std::abs(out->lon) <= 180;
}

// A linear ring: positions, consecutive repeats and the closing one dropped.
std::optional<Ring> ReadRing(const Json& j, const std::string& where, Errors* errors) {
  if (!j.is_array()) {
    errors->Add(where + " is not an array of positions");
    return std::nullopt;
  }
  Ring ring;
  ring.reserve(j.size());
  for (size_t k = 0; k < j.size(); ++k) {
    LonLat p;
    if (!ReadPosition(j[k], &p)) {
      errors->Add(where + "[" + std::to_string(k) +
                  "] is not a position [lon, lat] with lon in [-180, 180] and lat in [-90, 90]");
      return std::nullopt;
    }
    if (!ring.empty() && p.lon == ring.back().lon && p.lat == ring.back().lat) continue;
    ring.push_back(p);
  }
  if (ring.size() > 1 && ring.front().lon == ring.back().lon &&
      ring.front().lat == ring.back().lat) {
    ring.pop_back();
  }
  return ring;
}

// The polygons of a Polygon or MultiPolygon geometry; nullopt for other types.
std::optional<std::vector<PolygonRings>> ReadPolygons(const Json& geometry,
                                                      const std::string& where, Errors* errors) {
  if (!geometry.is_object()) return std::nullopt;
  const auto type = geometry.find("type");
  const auto coords = geometry.find("coordinates");
  if (type == geometry.end() || !type->is_string() || coords == geometry.end()) return std::nullopt;
  const std::string t = type->get<std::string>();
  std::vector<const Json*> polygons;
  if (t == "Polygon") {
    polygons.push_back(&*coords);
  } else if (t == "MultiPolygon") {
    if (!coords->is_array()) {
      errors->Add(where + ".coordinates is not an array of polygons");
      return std::vector<PolygonRings>{};
    }
    for (const Json& p : *coords) polygons.push_back(&p);
  } else {
    return std::nullopt;
  }
  std::vector<PolygonRings> out;
  for (size_t i = 0; i < polygons.size(); ++i) {
    const std::string pw =
        where + ".coordinates" + (t == "MultiPolygon" ? "[" + std::to_string(i) + "]" : "");
    if (!polygons[i]->is_array()) {
      errors->Add(pw + " is not an array of rings");
      continue;
    }
    PolygonRings rings;
    for (size_t r = 0; r < polygons[i]->size(); ++r) {
      auto ring = ReadRing((*polygons[i])[r], pw + "[" + std::to_string(r) + "]", errors);
      if (ring) rings.push_back(std::move(*ring));
    }
    if (!rings.empty()) out.push_back(std::move(rings));
  }
  return out;
}

bool IsFloorFeature(const Json& feature) {
  const auto props = feature.find("properties");
  if (props == feature.end() || !props->is_object()) return false;
  for (const char* key : {"type", "category", "feature_type"}) {
    const auto v = props->find(key);
    if (v != props->end() && v->is_string() && v->get<std::string>() == "floor") return true;
  }
  return false;
}

void AddBounds(const Json& j, GeoBox* box, bool* any, int depth) {
  if (depth > 8 || !j.is_array()) return;
  LonLat p;
  if (j.size() >= 2 && j[0].is_number() && j[1].is_number()) {
    if (!ReadPosition(j, &p)) return;
    if (!*any) {
      *box = {p.lon, p.lat, p.lon, p.lat};
      *any = true;
    }
    box->lon_min = std::min(box->lon_min, p.lon);
    box->lat_min = std::min(box->lat_min, p.lat);
    box->lon_max = std::max(box->lon_max, p.lon);
    box->lat_max = std::max(box->lat_max, p.lat);
    return;
  }
  for (const Json& e : j) AddBounds(e, box, any, depth + 1);
}

core::StatusOr<Json> ParseDocument(std::string_view text, const char* what) {
  if (text.size() > kMaxMapDocumentBytes) {
    return core::InvalidArgument(std::string(what) + " is " + std::to_string(text.size()) +
                                 " bytes (limit " + std::to_string(kMaxMapDocumentBytes) + ")");
  }
  if (auto s = CheckJsonDepth(text, what); !s.ok()) return s;
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    return core::InvalidArgument(std::string(what) + " is not valid JSON: " + e.what());
  }
}

// Every coordinate's box over the features' geometries.
std::optional<GeoBox> Bounds(const Json& features) {
  GeoBox box;
  bool any = false;
  for (const Json& f : features) {
    if (!f.is_object()) continue;
    const auto g = f.find("geometry");
    if (g == f.end() || !g->is_object()) continue;
    const auto c = g->find("coordinates");
    if (c != g->end()) AddBounds(*c, &box, &any, 0);
  }
  if (!any) return std::nullopt;
  return box;
}

}  // namespace

core::StatusOr<FloorPlanDocument> ParseFloorPlanGeoJson(std::string_view text,
                                                        const FloorPlanImport& import) {
  if (import.building_id.empty()) {
    return core::InvalidArgument("floor plan import: building_id is empty");
  }
  auto doc = ParseDocument(text, "floor plan");
  if (!doc.ok()) return doc.status();
  const auto features = doc->find("features");
  if (!doc->is_object() || features == doc->end() || !features->is_array()) {
    return core::InvalidArgument("floor plan is not a GeoJSON FeatureCollection (no features)");
  }
  if (features->size() > kMaxMapFeatures) {
    return core::InvalidArgument("floor plan has " + std::to_string(features->size()) +
                                 " features (limit " + std::to_string(kMaxMapFeatures) + ")");
  }
  if (features->empty()) return core::InvalidArgument("floor plan has no features");
  size_t floor_index = 0;
  for (size_t i = 0; i < features->size(); ++i) {
    if (IsFloorFeature((*features)[i])) {
      floor_index = i;
      break;
    }
  }
  const auto box = Bounds(*features);
  if (!box) return core::InvalidArgument("floor plan has no coordinates");

  FloorPlanDocument out;
  out.box = *box;
  core::map::Building b;
  b.id = import.building_id;
  b.name = import.building_name;
  b.origin = {(box->lat_min + box->lat_max) / 2, (box->lon_min + box->lon_max) / 2, 0.0};
  b.levels.push_back({import.level, import.level_name, std::nullopt, std::nullopt});
  const core::geo::LocalFrame frame(b.origin);
  core::map::FloorPlan plan;
  plan.level = import.level;
  auto to_local = [&](const Ring& ring) {
    std::vector<Point2> out_ring;
    out_ring.reserve(ring.size());
    for (const LonLat& p : ring) {
      const Point2 q = TangentPlanePoint(frame, p.lat, p.lon);
      if (!out_ring.empty() &&
          std::hypot(q.east_m - out_ring.back().east_m, q.north_m - out_ring.back().north_m) <=
              core::map::kGeometryEpsilonM) {
        continue;
      }
      out_ring.push_back(q);
    }
    while (out_ring.size() > 1 && std::hypot(out_ring.front().east_m - out_ring.back().east_m,
                                             out_ring.front().north_m - out_ring.back().north_m) <=
                                      core::map::kGeometryEpsilonM) {
      out_ring.pop_back();
    }
    return out_ring;
  };

  Errors errors;
  for (size_t i = 0; i < features->size(); ++i) {
    const Json& f = (*features)[i];
    const std::string where = "features[" + std::to_string(i) + "]";
    if (!f.is_object()) {
      errors.Add(where + " is not a Feature object");
      continue;
    }
    const auto g = f.find("geometry");
    if (g == f.end() || g->is_null()) {
      ++out.skipped_features;
      continue;
    }
    auto polygons = ReadPolygons(*g, where + ".geometry", &errors);
    if (!polygons) {
      if (i == floor_index)
        errors.Add(where + " (the floor outline) is not a Polygon or MultiPolygon");
      ++out.skipped_features;
      continue;
    }
    const bool is_floor = i == floor_index;
    if (!is_floor) ++out.obstacle_features;
    for (PolygonRings& rings : *polygons) {
      for (size_t r = 0; r < rings.size(); ++r) {
        std::vector<Point2> local = to_local(rings[r]);
        if (local.size() < 3) {
          errors.Add(where + ": ring " + std::to_string(r) + " has " +
                     std::to_string(local.size()) + " distinct vertices (need >= 3)");
          continue;
        }
        if (is_floor) {
          (r == 0 ? plan.outlines : plan.obstacles).push_back(std::move(local));
        } else if (r == 0) {
          plan.obstacles.push_back(std::move(local));
        }
      }
    }
  }
  if (!errors.empty()) return errors.ToStatus();
  b.floor_plans.push_back(std::move(plan));
  out.map.buildings.push_back(std::move(b));
  for (std::string& e : core::map::ValidationErrors(out.map)) errors.Add(std::move(e));
  if (!errors.empty()) return errors.ToStatus();
  return out;
}

}  // namespace seamnav::formats
