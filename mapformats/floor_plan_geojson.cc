#include "mapformats/floor_plan_geojson.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "core/map/geometry.h"
#include "mapformats/geojson_geometry.h"
#include "mapformats/map_geojson.h"

namespace seamnav::formats {
namespace {

using core::map::Point2;
using geojson::Errors;
using geojson::Json;
using geojson::PolygonRings;

bool IsFloorFeature(const Json& feature) {
  const auto props = feature.find("properties");
  if (props == feature.end() || !props->is_object()) return false;
  for (const char* key : {"type", "category", "feature_type"}) {
    const auto v = props->find(key);
    if (v != props->end() && v->is_string() && v->get<std::string>() == "floor") return true;
  }
  return false;
}

}  // namespace

core::StatusOr<FloorPlanDocument> ParseFloorPlanGeoJson(std::string_view text,
                                                        const FloorPlanImport& import) {
  if (import.building_id.empty()) {
    return core::InvalidArgument("floor plan import: building_id is empty");
  }
  auto doc = geojson::ParseDocument(text, "floor plan");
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
  const auto box = geojson::Bounds(*features);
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
    auto polygons = geojson::ReadPolygons(*g, where + ".geometry", &errors);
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
        std::vector<Point2> local = geojson::ToLocal(frame, rings[r]);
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
