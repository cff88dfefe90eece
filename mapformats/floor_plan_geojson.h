// Plain GeoJSON floor plans: one level of one building as a FeatureCollection
// whose floor outline is one feature (properties "type" or "category" equal
// to "floor", else the first feature) and whose other Polygon / MultiPolygon
// features are obstacles (shops, pillars, voids): the files of the Microsoft
// Indoor Location Competition 2.0 (ILC 2020) as they are, and what most
// floor-plan tools export. Points and lines are skipped (counted).
//
// The plan becomes a core::map::Building with one level and its FloorPlan:
// the outline's outer rings are walkable outlines, its holes obstacles; the
// other polygons' outer rings obstacles. The building's origin is the centre
// of the bounding box of every coordinate (altitude 0); coordinates become
// its local ENU metres exactly as in map_geojson.h (the tangent-plane point
// with that latitude and longitude). Consecutive repeated vertices (within
// 1 mm) and GeoJSON's closing vertex are dropped.
//
// Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "core/map/indoor_map.h"
#include "core/status.h"

namespace seamnav::formats {

struct FloorPlanImport {
  std::string building_id;  // required
  std::string building_name;
  int level = 0;  // the level index the plan is of (0 ground)
  std::string level_name;
};

// The bounding box of every coordinate of a document, degrees.
struct GeoBox {
  double lon_min = 0.0, lat_min = 0.0, lon_max = 0.0, lat_max = 0.0;
};

struct FloorPlanDocument {
  core::map::Map map;  // one building, one level, one floor plan
  GeoBox box;
  size_t obstacle_features = 0;
  size_t skipped_features = 0;  // not polygons
};

// Errors are INVALID_ARGUMENT naming the feature and the problem, e.g.
//   features[12]: geometry.coordinates[0] has 2 distinct vertices (need >= 3)
// then the map's own validation (self-intersecting rings, limits).
// kMaxMapDocumentBytes and kMaxMapFeatures (map_geojson.h) apply.
core::StatusOr<FloorPlanDocument> ParseFloorPlanGeoJson(std::string_view text,
                                                        const FloorPlanImport& import);

}  // namespace seamnav::formats
