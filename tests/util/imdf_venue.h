// A small IMDF venue (OGC 20-094 files) for tests, made from metres around
// an origin: one building, two levels 40 m x 20 m; on the ground floor Room
// 101 (x 0..10, y 12..20) with its door at (5, 12) on its south wall, a
// walkway, a column, an unnamed stairwell and a desk.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/geo/wgs84.h"
#include "mapformats/imdf.h"

namespace seamnav::testing::imdf {

using Json = nlohmann::json;
inline const core::geo::LocalFrame kFrame({52.5, 13.4, 0.0});

inline Json Pos(double e, double n) {
  const auto g = kFrame.ToGeodetic({e, n, 0.0});
  return Json::array({g.lon_deg, g.lat_deg});
}
inline Json Ring(std::vector<std::pair<double, double>> pts) {
  Json ring = Json::array();
  for (const auto& [e, n] : pts) ring.push_back(Pos(e, n));
  ring.push_back(ring.front());
  return ring;
}
inline Json Box(double e0, double n0, double e1, double n1) {
  return {{"type", "Polygon"}, {"coordinates", {Ring({{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}})}}};
}
inline Json Feature(const std::string& id, Json props, Json geometry) {
  return {{"type", "Feature"},
          {"id", id},
          {"feature_type", "x"},
          {"properties", std::move(props)},
          {"geometry", std::move(geometry)}};
}
inline std::string Collection(std::vector<Json> features) {
  return Json{{"type", "FeatureCollection"}, {"features", features}}.dump();
}

inline std::vector<formats::ImdfFile> Venue() {
  std::vector<formats::ImdfFile> files;
  files.push_back(
      {"venue/venue.geojson",
       Collection({Feature("v1", {{"category", "shoppingcenter"}, {"name", {{"en", "Test Mall"}}}},
                           Box(0, 0, 40, 20))})});
  files.push_back(
      {"venue/building.geojson",
       Collection({Feature("b1", {{"name", {{"de", "Haus"}, {"en", "Main hall"}}}}, nullptr)})});
  files.push_back(
      {"venue/level.geojson",
       Collection(
           {Feature("l0",
                    {{"ordinal", 0}, {"short_name", {{"en", "EG"}}}, {"building_ids", {"b1"}}},
                    Box(0, 0, 40, 20)),
            Feature("l1", {{"ordinal", 1}, {"name", {{"en", "Upper"}}}, {"building_ids", {"b1"}}},
                    Box(0, 0, 40, 20))})});
  files.push_back(
      {"venue/unit.geojson",
       Collection(
           {Feature("u101",
                    {{"category", "room"}, {"level_id", "l0"}, {"name", {{"en", "Room 101"}}}},
                    Box(0, 12, 10, 20)),
            Feature("uwalk", {{"category", "walkway"}, {"level_id", "l0"}}, Box(0, 0, 40, 12)),
            Feature("ucol", {{"category", "column"}, {"level_id", "l0"}}, Box(20, 5, 21, 6)),
            Feature("ustairs", {{"category", "stairs"}, {"level_id", "l0"}},
                    Box(30, 14, 34, 20))})});
  files.push_back(
      {"venue/opening.geojson",
       Collection({Feature("o1", {{"category", "pedestrian"}, {"level_id", "l0"}},
                           {{"type", "LineString"}, {"coordinates", {Pos(4, 12), Pos(6, 12)}}}),
                   Feature("o2", {{"category", "pedestrian"}, {"level_id", "l0"}},
                           {{"type", "LineString"}, {"coordinates", {Pos(15, 3), Pos(16, 3)}}})})});
  files.push_back(
      {"venue/fixture.geojson",
       Collection({Feature("f1", {{"category", "desk"}, {"level_id", "l0"}}, Box(25, 2, 27, 3))})});
  files.push_back({"venue/manifest.json", "{}"});
  files.push_back({"venue/amenity.geojson", Collection({})});
  return files;
}

}  // namespace seamnav::testing::imdf
