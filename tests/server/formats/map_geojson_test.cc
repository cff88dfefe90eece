// Map GeoJSON: the documented example, round trips, frames, door sides from
// corridors, and one test per kind of structural error and limit.
#include "mapformats/map_geojson.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/geo/wgs84.h"
#include "core/map/indoor_map.h"
#include "tests/server/formats/map_compare.h"

namespace seamnav::formats {
namespace {

using core::StatusCode;
using core::map::DoorSide;
using core::map::Map;
using core::map::Traffic;
using nlohmann::json;

core::map::DoorQuery Query(std::string text, std::optional<int> level = std::nullopt) {
  core::map::DoorQuery q;
  q.text = std::move(text);
  q.level = level;
  return q;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The first ```json block of docs/map-schema.md.
std::string DocExample() {
  const std::string doc = ReadFile(std::string(SEAMNAV_SOURCE_DIR) + "/docs/map-schema.md");
  const size_t start = doc.find("```json\n");
  if (start == std::string::npos) return "";
  const size_t end = doc.find("\n```", start + 8);
  return doc.substr(start + 8, end - start - 8);
}

std::vector<core::map::Point2> Rect(double e0, double n0, double e1, double n1) {
  return {{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}};
}

// Two buildings far apart (northern/eastern and southern/western
// hemispheres), basements, a per-building traffic override, doors on both
// sides, and points up to 800 m from the origin.
Map SampleMap() {
  Map m;
  m.traffic = Traffic::kRightHand;
  m.default_floor_height_m = 3.5;

  core::map::Building a;
  a.id = "cae";
  a.name = "CAE \"main\" building";
  a.origin = {32.0263, 118.7847, 10.0};
  a.levels = {
      {-1, "B1", std::nullopt, 3.0}, {0, "G", 0.0, 4.0}, {1, "", std::nullopt, std::nullopt}};
  a.rooms.push_back({"r1", "101", 0, Rect(0, 0, 7.75, 10.75)});
  a.rooms.push_back({"r2", "B-01", -1, {{800, 600}, {812.5, 600.25}, {806, 611}}});
  a.rooms.push_back({"r3", "Café", 1, {{0, 0}, {5, 0}, {5, 5}, {0, 5}, {0, 0}}});  // closed ring
  a.doors.push_back({"d1", "101", 0, {3.875, 10.75}, 90.0, DoorSide::kRight});
  a.doors.push_back({"d2", "Room B-01", -1, {806, 600.1}, 271.25, DoorSide::kLeft});
  a.corridors.push_back({"c1", 0, {{0, 12}, {88, 12}, {88, 40.5}}});
  // Floor plans: two outlines and two obstacles on the ground floor, one
  // outline on level 1 (none on the basement).
  a.floor_plans.push_back({0,
                           {Rect(-1, -1, 89, 25), Rect(100, 0, 120, 10)},
                           {Rect(20, 14, 24, 18), {{50, 2}, {52, 2}, {51, 4}}},
                           std::nullopt});
  a.floor_plans.push_back({1, {Rect(-1, -1, 89, 25)}, {}, std::nullopt});
  m.buildings.push_back(a);

  core::map::Building b;
  b.id = "museo";
  b.name = "";
  b.origin = {-34.6037, -58.3816, 25.5};
  b.traffic = Traffic::kLeftHand;
  b.levels = {{0, "PB", std::nullopt, std::nullopt}};
  b.rooms.push_back({"sala-1", "1", 0, Rect(-30, -20, -10, -5)});
  b.doors.push_back({"p1", "Sala 1", 0, {-20, -4.5}, 0.0, DoorSide::kLeft});
  m.buildings.push_back(b);
  return m;
}

core::Status ParseStatus(const std::string& text) { return ParseMapGeoJson(text).status(); }

// A minimal valid document as JSON, to be broken by the error tests.
json MinimalDoc() {
  return json::parse(R"({
    "type": "FeatureCollection",
    "features": [
      {"type": "Feature", "id": "b", "geometry": {"type": "Point", "coordinates": [10.0, 50.0]},
       "properties": {"feature_type": "building"}},
      {"type": "Feature", "geometry": null,
       "properties": {"feature_type": "level", "building_id": "b", "level": 0}},
      {"type": "Feature", "id": "r1",
       "geometry": {"type": "Polygon", "coordinates": [[[10.0, 50.0], [10.0001, 50.0],
                    [10.0001, 50.0001], [10.0, 50.0001], [10.0, 50.0]]]},
       "properties": {"feature_type": "unit", "building_id": "b", "level": 0, "number": "1"}},
      {"type": "Feature", "id": "d3", "geometry": {"type": "Point", "coordinates": [10.00005, 50.0]},
       "properties": {"feature_type": "opening", "building_id": "b", "level": 0, "text": "1",
                      "corridor_bearing_deg": 90, "side": "left"}},
      {"type": "Feature", "id": "c1",
       "geometry": {"type": "LineString", "coordinates": [[10.0, 49.99998], [10.0002, 49.99998]]},
       "properties": {"feature_type": "corridor", "building_id": "b", "level": 0}}
    ]})");
}

// The error message for MinimalDoc() after `edit`; "" if it parses.
template <typename Edit>
std::string ErrorAfter(Edit edit) {
  json doc = MinimalDoc();
  edit(doc);
  auto parsed = ParseMapGeoJson(doc.dump());
  if (parsed.ok()) return "";
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
  return parsed.status().message();
}

TEST(MapGeoJson, MinimalDocumentParses) {
  auto parsed = ParseMapGeoJson(MinimalDoc().dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  ASSERT_EQ(parsed->buildings.size(), 1u);
  EXPECT_EQ(parsed->traffic, Traffic::kRightHand);
  EXPECT_EQ(parsed->default_floor_height_m, 4.0);
  const auto& b = parsed->buildings[0];
  EXPECT_EQ(b.origin.lat_deg, 50.0);
  EXPECT_EQ(b.origin.lon_deg, 10.0);
  EXPECT_EQ(b.origin.alt_m, 0.0);
  ASSERT_EQ(b.rooms.size(), 1u);
  EXPECT_EQ(b.rooms[0].polygon.size(), 4u);  // closing vertex dropped
}

// A level's Polygon or MultiPolygon is its floor plan's outline (holes are
// obstacles), obstacle features add obstacles; the grid has the rooms' walls
// with gaps at the doors.
TEST(MapGeoJson, LevelOutlinesAndObstaclesMakeTheFloorPlan) {
  json doc = MinimalDoc();
  // About 29 x 22 m around the room (7 x 11 m) with a hole; a pillar.
  doc["features"][1]["geometry"] = json::parse(R"({"type": "MultiPolygon", "coordinates": [
      [[[9.9999, 49.9999], [10.0003, 49.9999], [10.0003, 50.0001], [9.9999, 50.0001], [9.9999, 49.9999]],
       [[10.0002, 49.99992], [10.00025, 49.99992], [10.00025, 49.99996], [10.0002, 49.99996], [10.0002, 49.99992]]],
      [[[10.001, 50.0], [10.0011, 50.0], [10.0011, 50.0001], [10.001, 50.0]]]]})");
  doc["features"].push_back(json::parse(R"({"type": "Feature", "geometry": {"type": "Polygon",
      "coordinates": [[[9.99995, 49.99992], [9.99997, 49.99992], [9.99997, 49.99994], [9.99995, 49.99992]]]},
      "properties": {"feature_type": "obstacle", "building_id": "b", "level": 0}})"));
  auto parsed = ParseMapGeoJson(doc.dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  const auto& b = parsed->buildings[0];
  ASSERT_EQ(b.floor_plans.size(), 1u);
  const auto& plan = b.floor_plans[0];
  EXPECT_EQ(plan.level, 0);
  ASSERT_EQ(plan.outlines.size(), 2u);
  EXPECT_EQ(plan.outlines[0].size(), 4u);  // closing vertex dropped
  EXPECT_EQ(plan.outlines[1].size(), 3u);
  ASSERT_EQ(plan.obstacles.size(), 2u);  // the hole, then the obstacle feature
  EXPECT_EQ(plan.obstacles[1].size(), 3u);

  auto indoor = core::map::IndoorMap::Create(*parsed);
  ASSERT_TRUE(indoor.ok()) << indoor.status().ToString();
  auto grid = indoor->WalkableOf(indoor->map().buildings[0], 0);
  ASSERT_NE(grid, nullptr);
  const core::geo::LocalFrame frame(b.origin);
  auto at = [&](double lon, double lat) {
    const core::geo::Enu e = frame.ToEnu({lat, lon, 0.0});
    return grid->Walkable(e.east_m, e.north_m);
  };
  auto step = [&](double lon0, double lat0, double lon1, double lat1) {
    const core::geo::Enu a = frame.ToEnu({lat0, lon0, 0.0}), c = frame.ToEnu({lat1, lon1, 0.0});
    return grid->StepClear(a.east_m, a.north_m, c.east_m, c.north_m);
  };
  EXPECT_TRUE(at(10.00005, 50.00005));    // inside the room
  EXPECT_TRUE(at(10.00005, 49.99995));    // south of it, in the outline
  EXPECT_FALSE(at(10.000225, 49.99994));  // the hole
  EXPECT_FALSE(at(9.99996, 49.999925));   // the pillar
  EXPECT_FALSE(at(10.0005, 50.0));        // between the two outlines
  // Into the room through its door (10.00005, 50.0), not through its wall.
  EXPECT_TRUE(step(10.00005, 49.99998, 10.00005, 50.00002));
  EXPECT_FALSE(step(10.00009, 49.99998, 10.00009, 50.00002));
}

TEST(MapGeoJson, FloorPlanErrorsNameTheFeature) {
  auto with = [](const std::string& feature) {
    json doc = MinimalDoc();
    doc["features"].push_back(json::parse(feature));
    auto parsed = ParseMapGeoJson(doc.dump());
    return parsed.ok() ? std::string() : parsed.status().message();
  };
  EXPECT_EQ(
      with(R"({"type": "Feature", "geometry": {"type": "Polygon", "coordinates":
      [[[10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.0, 50.0]]]},
      "properties": {"feature_type": "obstacle", "building_id": "b", "level": 0}})"),
      R"(features[5] (obstacle): level 0 of building "b" has obstacles but no outline (give the level feature a Polygon or MultiPolygon geometry))");
  EXPECT_EQ(
      with(R"({"type": "Feature", "geometry": {"type": "Point", "coordinates": [10.0, 50.0]},
      "properties": {"feature_type": "obstacle", "building_id": "b", "level": 0}})"),
      R"(features[5] (obstacle): geometry must be a Polygon or a MultiPolygon (got "Point"))");
  EXPECT_EQ(
      with(R"({"type": "Feature", "geometry": {"type": "Polygon", "coordinates":
      [[[10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.0, 50.0]], [[10.0, 50.0], [10.01, 50.0], [10.01, 50.01], [10.0, 50.0]]]},
      "properties": {"feature_type": "obstacle", "building_id": "b", "level": 0}})"),
      R"(features[5] (obstacle): geometry.coordinates has 2 rings; obstacles cannot have holes)");
  json doc = MinimalDoc();
  doc["features"][1]["geometry"] = json::parse(
      R"({"type": "Polygon", "coordinates": [[[10.0, 50.0], [10.1, 50.0], [10.0, 50.0]]]})");
  auto parsed = ParseMapGeoJson(doc.dump());
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.status().message(),
            R"(features[1] (level): geometry.coordinates[0] has 2 distinct vertices (need >= 3))");
  json twice = MinimalDoc();
  twice["features"][1]["geometry"] = json::parse(
      R"({"type": "Polygon", "coordinates": [[[10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.0, 50.0]]]})");
  twice["features"].push_back(twice["features"][1]);
  parsed = ParseMapGeoJson(twice.dump());
  ASSERT_FALSE(parsed.ok());
  EXPECT_NE(
      parsed.status().message().find(
          R"(features[5] (level): geometry is a second outline of level 0 (also features[1] (level)))"),
      std::string::npos)
      << parsed.status().message();
}

TEST(MapGeoJson, DocumentedExampleParsesAsDescribed) {
  const std::string example = DocExample();
  ASSERT_FALSE(example.empty());
  auto parsed = ParseMapGeoJson(example);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  ASSERT_EQ(parsed->buildings.size(), 1u);
  const auto& b = parsed->buildings[0];
  EXPECT_EQ(b.id, "lib");
  EXPECT_EQ(b.name, "Library");
  EXPECT_EQ(b.origin.alt_m, 40.0);
  ASSERT_EQ(b.levels.size(), 2u);
  EXPECT_EQ(b.levels[0].height_m, 4.5);
  ASSERT_EQ(b.rooms.size(), 3u);
  EXPECT_EQ(b.rooms[0].number, "102");
  const auto& p0 = b.rooms[0].polygon[0];
  EXPECT_NEAR(p0.east_m, 0.00005 * 111320.0 * std::cos(52.52 * core::geo::kPi / 180.0), 0.05);
  EXPECT_NEAR(p0.north_m, 2.22, 0.02);
  ASSERT_EQ(b.doors.size(), 2u);
  EXPECT_EQ(b.doors[0].side, DoorSide::kLeft);
  EXPECT_EQ(b.doors[1].id, "d-101");
  // A parallel of latitude is not quite straight east in the tangent plane.
  EXPECT_NEAR(b.doors[1].corridor_bearing_deg, 90.0, 1e-3);
  EXPECT_EQ(b.doors[1].side, DoorSide::kRight);

  auto map = core::map::IndoorMap::Create(*parsed);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  auto elevations = map->ElevationsOf(map->map().buildings[0]);
  ASSERT_EQ(elevations.size(), 2u);
  EXPECT_EQ(elevations[1].elevation_m, 4.5);
  auto pose = map->StartPoseFromText(Query("101"));
  ASSERT_TRUE(pose.ok()) << pose.status().ToString();
  EXPECT_NEAR(pose->heading_deg, 90.0, 1e-3);
}

TEST(MapGeoJson, RoundTripWithinAMicrometre) {
  const Map m = SampleMap();
  ASSERT_TRUE(core::map::ValidateMap(m).ok()) << core::map::ValidateMap(m).ToString();
  const std::string text = WriteMapGeoJson(m);
  auto parsed = ParseMapGeoJson(text);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString() << "\n" << text;
  EXPECT_EQ(testing::MapDifference(*parsed, m, 1e-6), "");
  // A second generation stays as close.
  auto again = ParseMapGeoJson(WriteMapGeoJson(*parsed));
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(testing::MapDifference(*again, m, 1e-6), "");
}

TEST(MapGeoJson, StairsLiftsAndEscalatorsAreLevelLinks) {
  // A unit's IMDF category: stairs, elevator and escalator link levels;
  // any other category, or none, is a room (categories are ignored else).
  auto use_of = [](const json& category) {
    json doc = MinimalDoc();
    doc["features"][2]["properties"]["category"] = category;
    auto parsed = ParseMapGeoJson(doc.dump());
    EXPECT_TRUE(parsed.ok()) << parsed.status().ToString();
    return parsed.ok() ? parsed->buildings[0].rooms[0].use : core::map::RoomUse::kRoom;
  };
  EXPECT_EQ(use_of("stairs"), core::map::RoomUse::kStairs);
  EXPECT_EQ(use_of("elevator"), core::map::RoomUse::kLift);
  EXPECT_EQ(use_of("escalator"), core::map::RoomUse::kEscalator);
  EXPECT_EQ(use_of("office"), core::map::RoomUse::kRoom);
  EXPECT_EQ(use_of(7), core::map::RoomUse::kRoom);
  EXPECT_EQ(use_of(nullptr), core::map::RoomUse::kRoom);
  // Written back only for links: a map without them writes what it did.
  EXPECT_EQ(WriteMapGeoJson(SampleMap()).find("category"), std::string::npos);
  Map m = SampleMap();
  m.buildings[0].rooms.push_back(
      {"st", "Stairs", 1, {{20, 0}, {26, 0}, {26, 8}, {20, 8}}, core::map::RoomUse::kStairs});
  const std::string text = WriteMapGeoJson(m);
  EXPECT_NE(text.find("\"category\":\"stairs\""), std::string::npos) << text;
  auto parsed = ParseMapGeoJson(text);
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(testing::MapDifference(*parsed, m, 1e-6), "");
  // The map's level links where a walk arrives: the stairs on level 1, or
  // on the level left when the level reached has none.
  m.buildings[0].rooms.push_back(
      {"lift", "Lift", 0, {{30, 0}, {32, 0}, {32, 2}, {30, 2}}, core::map::RoomUse::kLift});
  auto indoor = core::map::IndoorMap::Create(m);
  ASSERT_TRUE(indoor.ok()) << indoor.status().ToString();
  const auto& b = indoor->map().buildings[0];
  auto first_east = [](const std::vector<std::span<const core::map::Point2>>& links) {
    return links.size() == 1 ? links[0][0].east_m : -1.0;
  };
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 0, 1)), 20.0);   // the stairs
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 1, 0)), 30.0);   // the lift
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 1, -1)), 20.0);  // none on -1: the stairs
  EXPECT_EQ(indoor->LevelLinks(b, -1, 2).size(), 0u);
  // Only the links the move allows, on either level; any link when neither
  // level has one of those.
  using core::map::LevelMove;
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 0, 1, LevelMove::kWalked)), 20.0);
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 0, 1, LevelMove::kRode)), 30.0);
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 1, 0, LevelMove::kWalked)), 20.0);
  EXPECT_EQ(first_east(indoor->LevelLinks(b, 1, 2, LevelMove::kRode)), 20.0);
  EXPECT_TRUE(core::map::LinkAllows(core::map::RoomUse::kEscalator, LevelMove::kRode));
  EXPECT_TRUE(core::map::LinkAllows(core::map::RoomUse::kEscalator, LevelMove::kWalked));
  EXPECT_FALSE(core::map::LinkAllows(core::map::RoomUse::kRoom, LevelMove::kAny));
}

TEST(MapGeoJson, WriterOutputIsGeoJson) {
  const json doc = json::parse(WriteMapGeoJson(SampleMap()));
  EXPECT_EQ(doc["type"], "FeatureCollection");
  EXPECT_EQ(doc["schema"], "seamnav.map/1");
  EXPECT_EQ(doc["traffic"], "right");
  EXPECT_EQ(doc["default_floor_height_m"], 3.5);
  // 2 buildings + 4 levels + 2 obstacles + 4 rooms + 3 doors + 1 corridor.
  ASSERT_EQ(doc["features"].size(), 16u);
  // The floor plans: the levels' geometry and obstacle features after them.
  EXPECT_TRUE(doc["features"][1]["geometry"].is_null());  // the basement has no plan
  EXPECT_EQ(doc["features"][2]["geometry"]["type"], "MultiPolygon");
  EXPECT_EQ(doc["features"][2]["geometry"]["coordinates"].size(), 2u);
  EXPECT_EQ(doc["features"][3]["geometry"]["type"], "Polygon");
  EXPECT_EQ(doc["features"][4]["properties"]["feature_type"], "obstacle");
  EXPECT_EQ(doc["features"][5]["properties"]["feature_type"], "obstacle");
  EXPECT_EQ(doc["features"][5]["geometry"]["coordinates"][0].size(), 4u);  // closed triangle
  const json& building = doc["features"][0];
  EXPECT_EQ(building["id"], "cae");
  EXPECT_EQ(building["geometry"]["type"], "Point");
  EXPECT_EQ(building["geometry"]["coordinates"][0], 118.7847);  // [lon, lat]
  EXPECT_EQ(building["properties"]["origin"]["alt_m"], 10.0);
  for (const json& f : doc["features"]) {
    if (f["properties"]["feature_type"] != "unit") continue;
    const json& ring = f["geometry"]["coordinates"][0];
    EXPECT_EQ(ring.front(), ring.back()) << "GeoJSON rings are closed";
  }
  // The closed ring of r3 is written closed once, not twice.
  EXPECT_EQ(doc["features"][8]["id"], "r3");
  EXPECT_EQ(doc["features"][8]["geometry"]["coordinates"][0].size(), 5u);
  EXPECT_EQ(doc["features"][12]["properties"]["traffic"], "left");
}

TEST(MapGeoJson, CoordinatesAreTangentPlanePointsOfTheBuildingOrigin) {
  // 1 km from the origin the tangent plane is 8 cm above the ellipsoid; the
  // reader must place a point on the plane (what the writer inverts), not at
  // the origin's height (which would be 1e-5 m off horizontally).
  const core::geo::LocalFrame frame({32.0263, 118.7847, 10.0});
  const core::geo::Geodetic g = frame.ToGeodetic({800.0, 600.0, 0.0});
  EXPECT_GT(g.alt_m - 10.0, 0.05);  // the plane rises above the curving ellipsoid
  json doc = MinimalDoc();
  doc["features"][0]["geometry"]["coordinates"] = {118.7847, 32.0263, 10.0};
  doc["features"][3]["geometry"]["coordinates"] = {g.lon_deg, g.lat_deg};
  doc["features"][4]["geometry"]["coordinates"] = {{118.7847, 32.0263}, {118.7848, 32.0263}};
  doc["features"][2]["geometry"]["coordinates"] = {
      {{118.7847, 32.0263}, {118.7848, 32.0263}, {118.7848, 32.0264}, {118.7847, 32.0263}}};
  auto parsed = ParseMapGeoJson(doc.dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->buildings[0].origin.alt_m, 10.0);
  const auto& p = parsed->buildings[0].doors[0].position;
  EXPECT_NEAR(p.east_m, 800.0, 1e-6);
  EXPECT_NEAR(p.north_m, 600.0, 1e-6);
}

TEST(MapGeoJson, OriginFromPropertiesOrPoint) {
  // properties.origin only, with a footprint polygon that is not stored.
  std::string e = ErrorAfter([](json& d) {
    d["features"][0]["geometry"] = {
        {"type", "Polygon"},
        {"coordinates", {{{10.0, 50.0}, {10.001, 50.0}, {10.001, 50.001}, {10.0, 50.0}}}}};
    d["features"][0]["properties"]["origin"] = {{"lat_deg", 50.0}, {"lon_deg", 10.0}};
  });
  EXPECT_EQ(e, "");
  // Both, agreeing.
  e = ErrorAfter([](json& d) {
    d["features"][0]["properties"]["origin"] = {{"lat_deg", 50.0}, {"lon_deg", 10.0}, {"alt_m", 0}};
  });
  EXPECT_EQ(e, "");
  // Both, disagreeing.
  e = ErrorAfter([](json& d) {
    d["features"][0]["properties"]["origin"] = {{"lat_deg", 50.001}, {"lon_deg", 10.0}};
  });
  EXPECT_EQ(e,
            "features[0] (building \"b\"): geometry.coordinates disagree with properties.origin");
  // Neither.
  e = ErrorAfter([](json& d) { d["features"][0]["geometry"] = nullptr; });
  EXPECT_EQ(e,
            "features[0] (building \"b\"): a building needs properties.origin {lat_deg, lon_deg, "
            "alt_m} or a Point geometry");
  e = ErrorAfter([](json& d) { d["features"][0]["properties"]["origin"] = {{"lat_deg", 91.0}}; });
  EXPECT_NE(e.find("properties.origin.lon_deg is missing"), std::string::npos) << e;
  EXPECT_NE(e.find("properties.origin.lat_deg is outside [-90, 90]"), std::string::npos) << e;
}

TEST(MapGeoJson, TrafficAndDefaults) {
  json doc = MinimalDoc();
  doc["traffic"] = "left";
  doc["default_floor_height_m"] = 3;
  doc["features"][0]["properties"]["traffic"] = "right";
  auto parsed = ParseMapGeoJson(doc.dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->traffic, Traffic::kLeftHand);
  EXPECT_EQ(parsed->default_floor_height_m, 3.0);
  EXPECT_EQ(parsed->buildings[0].traffic, Traffic::kRightHand);
}

TEST(MapGeoJson, DoorSideDerivedFromCorridor) {
  // d3 lies north of c1 (which runs east): left of an eastbound walker.
  json doc = MinimalDoc();
  doc["features"][3]["properties"].erase("side");
  doc["features"][3]["properties"].erase("corridor_bearing_deg");
  auto parsed = ParseMapGeoJson(doc.dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_NEAR(parsed->buildings[0].doors[0].corridor_bearing_deg, 90.0, 1e-3);
  EXPECT_EQ(parsed->buildings[0].doors[0].side, DoorSide::kLeft);

  // A corridor defined after the door, reversed (west): the door is on the right.
  doc["features"][4]["geometry"]["coordinates"] = {{10.0002, 49.99998}, {10.0, 49.99998}};
  doc["features"][3]["properties"]["corridor_id"] = "c1";
  parsed = ParseMapGeoJson(doc.dump());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_NEAR(parsed->buildings[0].doors[0].corridor_bearing_deg, 270.0, 1e-3);
  EXPECT_EQ(parsed->buildings[0].doors[0].side, DoorSide::kRight);

  doc["features"][3]["properties"]["corridor_id"] = "nope";
  EXPECT_EQ(ParseStatus(doc.dump()).message(),
            "features[3] (opening \"d3\"): properties.corridor_id \"nope\" is not a corridor of "
            "building \"b\"");
  doc["features"][3]["properties"].erase("corridor_id");
  doc["features"][4]["properties"]["level"] = 1;
  doc["features"].push_back(json::parse(
      R"({"type": "Feature", "properties": {"feature_type": "level", "building_id": "b", "level": 1}})"));
  EXPECT_EQ(ParseStatus(doc.dump()).message(),
            "features[3] (opening \"d3\"): properties.corridor_bearing_deg and side are missing "
            "and level 0 of building \"b\" has no corridor to derive them from");
}

TEST(MapGeoJson, ErrorsNameTheFeatureAndTheField) {
  struct Case {
    const char* name;
    std::function<void(json&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"side", [](json& d) { d["features"][3]["properties"]["side"] = "up"; },
       R"(features[3] (opening "d3"): properties.side must be "left" or "right" (got "up"))"},
      {"side without bearing",
       [](json& d) { d["features"][3]["properties"].erase("corridor_bearing_deg"); },
       R"(features[3] (opening "d3"): properties.corridor_bearing_deg is missing (give corridor_bearing_deg and side together, or neither to derive them from a corridor))"},
      {"bearing type",
       [](json& d) { d["features"][3]["properties"]["corridor_bearing_deg"] = "90"; },
       R"(features[3] (opening "d3"): properties.corridor_bearing_deg must be a number (got "90"))"},
      {"door text", [](json& d) { d["features"][3]["properties"]["text"] = ""; },
       R"(features[3] (opening "d3"): properties.text is empty)"},
      {"door geometry",
       [](json& d) {
         d["features"][3]["geometry"] = {{"type", "LineString"}, {"coordinates", json::array()}};
       },
       R"(features[3] (opening "d3"): geometry must be a Point (got "LineString"))"},
      {"unit number", [](json& d) { d["features"][2]["properties"].erase("number"); },
       R"(features[2] (unit "r1"): properties.number is missing)"},
      {"unit id", [](json& d) { d["features"][2].erase("id"); },
       R"(features[2] (unit): id is missing)"},
      {"id type", [](json& d) { d["features"][2]["id"] = 7; },
       R"(features[2] (unit): id must be a string (got 7))"},
      {"unit holes",
       [](json& d) {
         auto& c = d["features"][2]["geometry"]["coordinates"];
         c.push_back(c[0]);
       },
       R"(features[2] (unit "r1"): geometry.coordinates has 2 rings; units cannot have holes)"},
      {"unit null geometry", [](json& d) { d["features"][2]["geometry"] = nullptr; },
       R"(features[2] (unit "r1"): geometry must be a Polygon (got null))"},
      {"unit two vertices",
       [](json& d) {
         d["features"][2]["geometry"]["coordinates"] = {{{10.0, 50.0}, {10.1, 50.0}, {10.0, 50.0}}};
       },
       R"(features[2] (unit "r1"): geometry.coordinates[0] has 2 distinct vertices (need >= 3))"},
      {"latitude", [](json& d) { d["features"][2]["geometry"]["coordinates"][0][2][1] = 95; },
       R"(features[2] (unit "r1"): geometry.coordinates[0][2][1] latitude 95 is outside [-90, 90])"},
      {"longitude", [](json& d) { d["features"][3]["geometry"]["coordinates"][0] = -180.5; },
       R"(features[3] (opening "d3"): geometry.coordinates[0] longitude -180.5 is outside [-180, 180])"},
      {"coordinate type", [](json& d) { d["features"][3]["geometry"]["coordinates"][1] = "50"; },
       R"(features[3] (opening "d3"): geometry.coordinates[1] must be a finite number (got "50"))"},
      {"position size", [](json& d) { d["features"][4]["geometry"]["coordinates"][1] = {10.0}; },
       R"(features[4] (corridor "c1"): geometry.coordinates[1] must be a position [lon, lat] or [lon, lat, alt] (got [10.0]))"},
      {"corridor one position",
       [](json& d) { d["features"][4]["geometry"]["coordinates"].erase(1); },
       R"(features[4] (corridor "c1"): geometry.coordinates has 1 positions (need >= 2))"},
      {"building id", [](json& d) { d["features"][4]["properties"]["building_id"] = "annex"; },
       R"(features[4] (corridor "c1"): properties.building_id "annex" is not the id of a building feature of this document)"},
      {"building id missing", [](json& d) { d["features"][4]["properties"].erase("building_id"); },
       R"(features[4] (corridor "c1"): properties.building_id is missing)"},
      {"level type", [](json& d) { d["features"][1]["properties"]["level"] = 1.5; },
       R"(features[1] (level): properties.level must be an integer (got 1.5))"},
      {"level range", [](json& d) { d["features"][1]["properties"]["level"] = 4294967296; },
       R"(features[1] (level): properties.level is out of range (got 4294967296))"},
      {"feature type", [](json& d) { d["features"][1]["properties"]["feature_type"] = "fixture"; },
       R"(features[1] (fixture): properties.feature_type must be one of "building", "level", "unit", "opening", "corridor", "obstacle" (got "fixture"))"},
      {"feature_type missing",
       [](json& d) { d["features"][2]["properties"].erase("feature_type"); },
       R"(features[2] ("r1"): properties.feature_type is missing)"},
      {"not a feature", [](json& d) { d["features"][2]["type"] = "Point"; },
       R"(features[2] (unit "r1"): type must be "Feature" (got "Point"))"},
      {"feature not object", [](json& d) { d["features"][2] = 3; },
       R"(features[2]: must be a GeoJSON Feature object (got an integer))"},
      {"no properties", [](json& d) { d["features"][2].erase("properties"); },
       R"(features[2] ("r1"): properties is missing)"},
      {"duplicate building", [](json& d) { d["features"].push_back(d["features"][0]); },
       R"(features[5] (building "b"): id duplicates building "b" of features[0])"},
      {"traffic", [](json& d) { d["traffic"] = "middle"; },
       R"(traffic must be "right" or "left" (got "middle"))"},
      {"building traffic", [](json& d) { d["features"][0]["properties"]["traffic"] = 1; },
       R"(features[0] (building "b"): properties.traffic must be "right" or "left" (got 1))"},
      {"schema", [](json& d) { d["schema"] = "seamnav.map/2"; },
       R"(schema must be "seamnav.map/1" (got "seamnav.map/2"))"},
      {"collection", [](json& d) { d["type"] = "Feature"; },
       R"(type must be "FeatureCollection" (got "Feature"))"},
      {"features", [](json& d) { d.erase("features"); }, "features must be an array"},
      {"level elevation", [](json& d) { d["features"][1]["properties"]["elevation_m"] = "0"; },
       R"(features[1] (level): properties.elevation_m must be a number (got "0"))"},
      // Structurally sound but invalid: core::map::ValidationErrors.
      {"unknown level", [](json& d) { d["features"][3]["properties"]["level"] = 5; },
       R"(building "b": doors[0] (id "d3"): level 5 is not a level of the building)"},
      {"negative height", [](json& d) { d["features"][1]["properties"]["height_m"] = -1; },
       R"(building "b": levels[0] (index 0): height_m -1 must be > 0)"},
      {"bearing range",
       [](json& d) { d["features"][3]["properties"]["corridor_bearing_deg"] = 360; },
       R"(building "b": doors[0] (id "d3"): corridor_bearing_deg 360 is outside [0, 360))"},
      {"duplicate room",
       [](json& d) {
         json r = d["features"][2];
         d["features"].push_back(r);
       },
       R"(building "b": rooms[1] (id "r1"): duplicate id (also rooms[0]))"},
      {"self intersection",
       [](json& d) {
         d["features"][2]["geometry"]["coordinates"] = {
             {{10.0, 50.0}, {10.0001, 50.0001}, {10.0001, 50.0}, {10.0, 50.0001}, {10.0, 50.0}}};
       },
       R"(building "b": rooms[0] (id "r1"): polygon self-intersects (edges 0 and 2))"},
      {"default height", [](json& d) { d["default_floor_height_m"] = 0; },
       R"(map: default_floor_height_m 0 must be finite and > 0)"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(ErrorAfter(c.edit), c.expected) << c.name;
  }
}

TEST(MapGeoJson, ManyErrorsAreListedThenCounted) {
  json doc = MinimalDoc();
  for (int i = 0; i < 15; ++i) {
    doc["features"].push_back(json::parse(
        R"({"type": "Feature", "id": "x", "geometry": null, "properties": {"feature_type": "corridor", "building_id": "b", "level": 0}})"));
  }
  const std::string e = ParseStatus(doc.dump()).message();
  EXPECT_EQ(e.rfind("features[5] (corridor \"x\"): geometry must be a LineString (got null); ", 0),
            0u)
      << e;
  EXPECT_NE(e.find("features[14] (corridor \"x\")"), std::string::npos) << e;
  EXPECT_EQ(e.find("features[15]"), std::string::npos) << e;
  EXPECT_NE(e.find(" (and 5 more)"), std::string::npos) << e;
}

TEST(MapGeoJson, RejectsInvalidJsonAndNonFiniteNumbers) {
  auto s = ParseStatus("{\"type\": \"FeatureCollection\", \"features\": [}");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message().rfind("map document is not valid JSON: ", 0), 0u) << s.message();
  EXPECT_NE(s.message().find("line 1"), std::string::npos) << s.message();
  // 1e400 is not a double: rejected, never turned into infinity.
  json doc = MinimalDoc();
  doc["features"][3]["geometry"]["coordinates"][1] = 123.0;
  std::string text = doc.dump();
  text.replace(text.find("123.0"), 5, "1e400");
  s = ParseStatus(text);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("number overflow"), std::string::npos) << s.message();
  EXPECT_EQ(ParseStatus("NaN").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseStatus("").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseStatus("[]").message(), "document must be a GeoJSON FeatureCollection object");
}

TEST(MapGeoJson, SizeLimits) {
  std::string big = MinimalDoc().dump();
  big.insert(big.size() - 1, std::string(kMaxMapDocumentBytes, ' '));
  auto s = ParseStatus(big);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(),
            "map document is " + std::to_string(big.size()) + " bytes (limit 16777216)");

  std::string many = R"({"type": "FeatureCollection", "features": [)";
  for (size_t i = 0; i <= kMaxMapFeatures; ++i) many += i == 0 ? "{}" : ",{}";
  many += "]}";
  ASSERT_LE(many.size(), kMaxMapDocumentBytes);
  EXPECT_EQ(ParseStatus(many).message(), "features has 100001 entries (limit 100000)");
}

TEST(MapGeoJson, EmptyCollectionIsAnEmptyMap) {
  auto parsed = ParseMapGeoJson(R"({"type": "FeatureCollection", "features": []})");
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_TRUE(parsed->buildings.empty());
  EXPECT_EQ(WriteMapGeoJson(*parsed),
            "{\"type\": \"FeatureCollection\", \"schema\": \"seamnav.map/1\", \"traffic\": "
            "\"right\", \"default_floor_height_m\": 4.0,\n\"features\": [\n]}\n");
}

TEST(MapGeoJson, StrangeIdsAreQuotedInMessages) {
  const std::string e = ErrorAfter([](json& d) {
    d["features"][3]["id"] = "d\"3\n";
    d["features"][3]["properties"]["side"] = "up";
  });
  EXPECT_EQ(e.rfind(R"(features[3] (opening "d\"3\n"): properties.side)", 0), 0u) << e;
}

}  // namespace
}  // namespace seamnav::formats
