// Plain GeoJSON floor plans (mapformats/floor_plan_geojson.h), the ILC 2020
// maps' format: ParseFloorPlanGeoJson. A plan that parses is one valid
// building with one level and its plan, inside its bounding box.
#include <cmath>
#include <string_view>

#include "core/map/indoor_map.h"
#include "fuzz_check.h"
#include "mapformats/floor_plan_geojson.h"

namespace map = seamnav::core::map;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  seamnav::formats::FloorPlanImport import;
  import.building_id = "b";
  import.level = 1;
  auto parsed = seamnav::formats::ParseFloorPlanGeoJson(text, import);
  if (!parsed.ok()) {
    FUZZ_CHECK(parsed.status().code() == seamnav::core::StatusCode::kInvalidArgument);
    FUZZ_CHECK(!parsed.status().message().empty());
    return 0;
  }
  const auto& doc = *parsed;
  FUZZ_CHECK(map::ValidateMap(doc.map).ok());
  FUZZ_CHECK(doc.map.buildings.size() == 1);
  const auto& b = doc.map.buildings[0];
  FUZZ_CHECK(b.id == "b");
  FUZZ_CHECK(b.levels.size() == 1 && b.levels[0].index == 1);
  FUZZ_CHECK(b.floor_plans.size() == 1 && b.floor_plans[0].level == 1);
  const auto& plan = b.floor_plans[0];
  FUZZ_CHECK(!plan.outlines.empty());
  const auto& box = doc.box;
  FUZZ_CHECK(box.lon_min <= box.lon_max && box.lat_min <= box.lat_max);
  FUZZ_CHECK(std::fabs(box.lat_min) <= 90.0 && std::fabs(box.lat_max) <= 90.0);
  FUZZ_CHECK(std::fabs(box.lon_min) <= 180.0 && std::fabs(box.lon_max) <= 180.0);
  // The origin is the box's centre.
  FUZZ_CHECK(std::fabs(b.origin.lat_deg - 0.5 * (box.lat_min + box.lat_max)) < 1e-9);
  FUZZ_CHECK(std::fabs(b.origin.lon_deg - 0.5 * (box.lon_min + box.lon_max)) < 1e-9);
  size_t vertices = 0;
  for (const auto* rings : {&plan.outlines, &plan.obstacles}) {
    for (const auto& ring : *rings) {
      FUZZ_CHECK(ring.size() >= 3 && ring.size() <= map::kMaxRingVertices);
      for (const auto& p : ring) FUZZ_CHECK(std::isfinite(p.east_m) && std::isfinite(p.north_m));
      vertices += ring.size();
    }
  }
  FUZZ_CHECK(vertices <= map::kMaxPlanVertices);
  return 0;
}
