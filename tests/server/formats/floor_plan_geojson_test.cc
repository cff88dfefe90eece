// Plain GeoJSON floor plans (mapformats/floor_plan_geojson.h): an outline
// and obstacle polygons, as the ILC 2020 maps are.
#include <string>

#include <gtest/gtest.h>

#include "core/map/indoor_map.h"
#include "mapformats/floor_plan_geojson.h"

namespace seamnav::formats {
namespace {

// A 100 m x 100 m floor (about 0.001 deg square near 30 N, 120 E) with a
// MultiPolygon outline holding a hole, one shop and a point of interest.
const char* kPlan = R"({"type": "FeatureCollection", "features": [
 {"type": "Feature", "properties": {"type": "floor", "name": "F1"},
  "geometry": {"type": "MultiPolygon", "coordinates": [[
    [[120.0, 30.0], [120.001, 30.0], [120.001, 30.0009], [120.0, 30.0009], [120.0, 30.0]],
    [[120.0004, 30.0004], [120.0005, 30.0004], [120.0005, 30.0005], [120.0004, 30.0005]]
  ]]}},
 {"type": "Feature", "properties": {"name": "shop"},
  "geometry": {"type": "Polygon", "coordinates": [
    [[120.0001, 30.0001], [120.0002, 30.0001], [120.0002, 30.0001], [120.0002, 30.0002],
     [120.0001, 30.0002], [120.0001, 30.0001]]]}},
 {"type": "Feature", "properties": {"name": "info desk"},
  "geometry": {"type": "Point", "coordinates": [120.0003, 30.0003]}}
]})";

FloorPlanImport Import() {
  FloorPlanImport i;
  i.building_id = "mall";
  i.level = 0;
  i.level_name = "F1";
  return i;
}

TEST(FloorPlanGeoJson, OutlineHolesShopsAndSkippedFeatures) {
  auto doc = ParseFloorPlanGeoJson(kPlan, Import());
  ASSERT_TRUE(doc.ok()) << doc.status().message();
  ASSERT_EQ(doc->map.buildings.size(), 1u);
  const auto& b = doc->map.buildings[0];
  EXPECT_EQ(b.id, "mall");
  ASSERT_EQ(b.levels.size(), 1u);
  EXPECT_EQ(b.levels[0].name, "F1");
  ASSERT_EQ(b.floor_plans.size(), 1u);
  const auto& fp = b.floor_plans[0];
  EXPECT_EQ(fp.outlines.size(), 1u);
  EXPECT_EQ(fp.obstacles.size(), 2u);     // the outline's hole and the shop
  EXPECT_EQ(fp.obstacles[1].size(), 4u);  // repeated and closing vertices dropped
  EXPECT_EQ(doc->obstacle_features, 1u);
  EXPECT_EQ(doc->skipped_features, 1u);
  // The origin is the box's centre; the outline spans ~96 m x ~100 m.
  EXPECT_NEAR(b.origin.lat_deg, 30.00045, 1e-9);
  EXPECT_NEAR(b.origin.lon_deg, 120.0005, 1e-9);
  EXPECT_NEAR(core::map::PolygonArea(fp.outlines[0]), 96.3 * 99.8, 100.0);

  auto indoor = core::map::IndoorMap::Create(doc->map);
  ASSERT_TRUE(indoor.ok()) << indoor.status().message();
  const auto grid = indoor->WalkableOf(indoor->map().buildings[0], 0);
  ASSERT_NE(grid, nullptr);
  // Near the south-west corner: walkable, 10 m in; the shop and the hole not.
  const double x0 = -48.2, y0 = -49.9;
  EXPECT_TRUE(grid->Walkable(x0 + 5, y0 + 5));
  EXPECT_FALSE(grid->Walkable(x0 + 14.5, y0 + 16.6));  // inside the shop
  EXPECT_FALSE(grid->Walkable(0.0, 0.0 + 5.5));        // inside the hole
  EXPECT_TRUE(grid->InFootprint(0.0, 5.5));
  EXPECT_NEAR(grid->FootprintDepthM(x0 + 5, y0 + 30), 5.0, 0.6);
  EXPECT_EQ(grid->FootprintDepthM(x0 - 5, y0), 0.0);
}

TEST(FloorPlanGeoJson, ErrorsNameTheFeatureAndTheProblem) {
  EXPECT_EQ(ParseFloorPlanGeoJson(kPlan, FloorPlanImport{}).status().message(),
            "floor plan import: building_id is empty");
  EXPECT_NE(ParseFloorPlanGeoJson("{", Import()).status().message().find("not valid JSON"),
            std::string::npos);
  EXPECT_NE(ParseFloorPlanGeoJson(R"({"type": "FeatureCollection"})", Import())
                .status()
                .message()
                .find("no features"),
            std::string::npos);
  const std::string two_vertices = R"({"type": "FeatureCollection", "features": [
   {"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "Polygon",
    "coordinates": [[[120.0, 30.0], [120.001, 30.0], [120.0, 30.0]]]}}]})";
  EXPECT_EQ(ParseFloorPlanGeoJson(two_vertices, Import()).status().message(),
            "features[0]: ring 0 has 2 distinct vertices (need >= 3)");
  const std::string out_of_range = R"({"type": "FeatureCollection", "features": [
   {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon",
    "coordinates": [[[120.0, 30.0], [200.0, 30.0], [120.0, 31.0]]]}}]})";
  EXPECT_NE(ParseFloorPlanGeoJson(out_of_range, Import())
                .status()
                .message()
                .find("features[0].geometry.coordinates[0][1] is not a position"),
            std::string::npos);
  const std::string bow_tie = R"({"type": "FeatureCollection", "features": [
   {"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "Polygon",
    "coordinates": [[[120.0, 30.0], [120.001, 30.001], [120.001, 30.0], [120.0, 30.001]]]}}]})";
  EXPECT_NE(ParseFloorPlanGeoJson(bow_tie, Import()).status().message().find("self-intersects"),
            std::string::npos);
  const std::string point_outline = R"({"type": "FeatureCollection", "features": [
   {"type": "Feature", "properties": {"type": "floor"}, "geometry": {"type": "Point",
    "coordinates": [120.0, 30.0]}}]})";
  EXPECT_NE(ParseFloorPlanGeoJson(point_outline, Import())
                .status()
                .message()
                .find("the floor outline) is not a Polygon or MultiPolygon"),
            std::string::npos);
}

}  // namespace
}  // namespace seamnav::formats
