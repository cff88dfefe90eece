// Floor-plan images (mapformats/floor_plan_image.h, png_image.h): the PNG
// decoder and the pixel classification. The input is the PNG; its last
// byte's bits choose the reading (transparent-walkable, outside-from-edge,
// min-obstacle-m2) so every path is reached. A plan that parses is one valid
// building whose raster covers the image, whose pixel counts add up, and
// whose walkable grid builds; a refusal is INVALID_ARGUMENT.
#include <string_view>

#include "core/map/indoor_map.h"
#include "core/map/walkable.h"
#include "fuzz_check.h"
#include "mapformats/floor_plan_image.h"
#include "mapformats/png_image.h"

namespace map = seamnav::core::map;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view png(reinterpret_cast<const char*>(data), size);
  const uint8_t knobs = size > 0 ? data[size - 1] : 0;
  seamnav::formats::FloorPlanImageImport import;
  import.plan.building_id = "b";
  import.plan.level = 1;
  import.georef = {30.0, 120.0, (knobs & 8) ? 33.0 : 0.0, 0.25};
  import.classes.transparent_walkable = (knobs & 1) != 0;
  import.classes.outside_from_edge = (knobs & 2) != 0;
  import.classes.min_obstacle_m2 = (knobs & 4) ? 1.0 : 0.0;
  // A fuzz input is small: so must the images be that it may inflate to.
  if (seamnav::formats::LooksLikePng(png) && size >= 24) {
    const uint64_t w = (uint64_t{data[16]} << 24) | (data[17] << 16) | (data[18] << 8) | data[19];
    const uint64_t h = (uint64_t{data[20]} << 24) | (data[21] << 16) | (data[22] << 8) | data[23];
    if (w * h > (uint64_t{1} << 20)) return 0;
  }
  auto doc = seamnav::formats::ParseFloorPlanImage(png, import);
  if (!doc.ok()) {
    FUZZ_CHECK(doc.status().code() == seamnav::core::StatusCode::kInvalidArgument);
    return 0;
  }
  FUZZ_CHECK(map::ValidateMap(doc->map).ok());
  FUZZ_CHECK(doc->map.buildings.size() == 1);
  const auto& b = doc->map.buildings[0];
  FUZZ_CHECK(b.floor_plans.size() == 1 && b.floor_plans[0].raster.has_value());
  const map::OccupancyRaster& r = *b.floor_plans[0].raster;
  FUZZ_CHECK(r.width == doc->width && r.height == doc->height);
  FUZZ_CHECK(r.cells.size() == static_cast<size_t>(r.width) * r.height);
  FUZZ_CHECK(doc->walkable_pixels + doc->blocked_pixels + doc->outside_pixels == r.cells.size());
  FUZZ_CHECK(doc->walkable_pixels > 0 || import.classes.outside_from_edge);
  auto back = map::DecodeRaster(map::EncodeRaster(r));
  FUZZ_CHECK(back.ok() && back->cells == r.cells);
  map::LevelPlan plan;
  plan.raster = &r;
  const map::WalkableGrid grid = map::WalkableGrid::Build(plan);
  FUZZ_CHECK(!grid.empty());
  return 0;
}
