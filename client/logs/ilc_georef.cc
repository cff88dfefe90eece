// IlcGeoref (ilc_log.h): the bounding box of a floor's geojson_map.json and
// floor_info.json's size of it in metres.
#include <algorithm>
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "client/logs/ilc_log.h"

namespace seamnav::logs {
namespace {

using Json = nlohmann::json;

// Every [lon, lat, ...] position under j (coordinates nest at most 4 deep in
// GeoJSON; deeper arrays are not positions of any geometry).
void AddBounds(const Json& j, IlcGeoref* box, bool* any, int depth) {
  if (depth > 6 || !j.is_array()) return;
  if (j.size() >= 2 && j[0].is_number() && j[1].is_number()) {
    const double lon = j[0].get<double>(), lat = j[1].get<double>();
    if (!std::isfinite(lon) || !std::isfinite(lat)) return;
    if (!*any) {
      box->lon_min = box->lon_max = lon;
      box->lat_min = box->lat_max = lat;
      *any = true;
    }
    box->lon_min = std::min(box->lon_min, lon);
    box->lon_max = std::max(box->lon_max, lon);
    box->lat_min = std::min(box->lat_min, lat);
    box->lat_max = std::max(box->lat_max, lat);
    return;
  }
  for (const Json& e : j) AddBounds(e, box, any, depth + 1);
}

core::StatusOr<Json> Parse(std::string_view text, const char* what) {
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    return core::InvalidArgument(std::string(what) + " is not valid JSON: " + e.what());
  }
}

// floor_info.json's map_info width and height, m.
core::Status ReadFloorSize(const Json& info, IlcGeoref* out) {
  IlcGeoref& g = *out;
  const auto mi = info.is_object() ? info.find("map_info") : info.end();
  if (mi == info.end() || !mi->is_object()) {
    return core::InvalidArgument("floor_info has no map_info object");
  }
  for (auto [key, field] : {std::pair{"width", &g.width_m}, std::pair{"height", &g.height_m}}) {
    const auto v = mi->find(key);
    if (v == mi->end() || !v->is_number() || !std::isfinite(v->get<double>()) ||
        !(v->get<double>() > 0)) {
      return core::InvalidArgument(std::string("floor_info map_info.") + key +
                                   " must be a positive number of metres");
    }
    *field = v->get<double>();
  }
  return core::Status::Ok();
}

}  // namespace

core::geo::Geodetic IlcGeoref::ToGeodetic(double x_m, double y_m) const {
  return {lat_min + y_m / height_m * (lat_max - lat_min),
          lon_min + x_m / width_m * (lon_max - lon_min), 0.0};
}

core::StatusOr<IlcGeoref> ParseIlcGeoref(std::string_view geojson_map,
                                         std::string_view floor_info) {
  auto map = Parse(geojson_map, "geojson_map");
  if (!map.ok()) return map.status();
  auto info = Parse(floor_info, "floor_info");
  if (!info.ok()) return info.status();
  IlcGeoref g;
  const auto features = map->is_object() ? map->find("features") : map->end();
  if (features == map->end() || !features->is_array()) {
    return core::InvalidArgument("geojson_map is not a FeatureCollection (no features array)");
  }
  bool any = false;
  for (const Json& f : *features) {
    if (!f.is_object()) continue;
    const auto geometry = f.find("geometry");
    if (geometry == f.end() || !geometry->is_object()) continue;
    const auto coords = geometry->find("coordinates");
    if (coords != geometry->end()) AddBounds(*coords, &g, &any, 0);
  }
  if (!any || !(g.lon_max > g.lon_min) || !(g.lat_max > g.lat_min)) {
    return core::InvalidArgument("geojson_map has no coordinates spanning an area");
  }
  if (auto s = ReadFloorSize(*info, &g); !s.ok()) return s;
  return g;
}

core::StatusOr<IlcGeoref> IlcGeorefAroundCentre(double centre_lat_deg, double centre_lon_deg,
                                                std::string_view floor_info) {
  auto info = Parse(floor_info, "floor_info");
  if (!info.ok()) return info.status();
  IlcGeoref g;
  if (auto s = ReadFloorSize(*info, &g); !s.ok()) return s;
  const core::geo::LocalFrame frame({centre_lat_deg, centre_lon_deg, 0.0});
  const core::geo::Geodetic sw = frame.ToGeodetic({-g.width_m / 2, -g.height_m / 2, 0.0});
  const core::geo::Geodetic ne = frame.ToGeodetic({g.width_m / 2, g.height_m / 2, 0.0});
  g.lat_min = sw.lat_deg, g.lon_min = sw.lon_deg;
  g.lat_max = ne.lat_deg, g.lon_max = ne.lon_deg;
  return g;
}

core::StatusOr<IlcGeoref> ReadIlcGeorefAroundCentre(double centre_lat_deg, double centre_lon_deg,
                                                    double rotation_deg,
                                                    const std::filesystem::path& floor_info) {
  if (rotation_deg != 0.0) {
    return core::InvalidArgument(
        "the ILC waypoints need a north-up floor image (rotation 0) to be placed");
  }
  auto info = ReadWholeFile(floor_info);
  if (!info.ok()) return info.status();
  return IlcGeorefAroundCentre(centre_lat_deg, centre_lon_deg, *info);
}

core::StatusOr<IlcGeoref> ReadIlcGeoref(const std::filesystem::path& geojson_map,
                                        const std::filesystem::path& floor_info) {
  auto map = ReadWholeFile(geojson_map);
  if (!map.ok()) return map.status();
  auto info = ReadWholeFile(floor_info);
  if (!info.ok()) return info.status();
  return ParseIlcGeoref(*map, *info);
}

}  // namespace seamnav::logs
