// GeoJSON geometry shared by the map readers of this folder (floor plans,
// IMDF): positions, rings and polygons read with errors that name where they
// are, a document parsed within the map limits, and rings turned into a
// building's metres. Internal to mapformats/.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/geo/wgs84.h"
#include "core/map/indoor_map.h"
#include "core/status.h"
#include "mapformats/floor_plan_geojson.h"

namespace seamnav::formats::geojson {

using Json = nlohmann::json;

struct LonLat {
  double lon = 0.0, lat = 0.0;
};
using Ring = std::vector<LonLat>;
using PolygonRings = std::vector<Ring>;  // outer ring first, then holes

// At most 10 problems listed, then "(and N more)".
class Errors {
 public:
  void Add(std::string e);
  bool empty() const { return count_ == 0; }
  core::Status ToStatus() const;

 private:
  std::vector<std::string> list_;
  size_t count_ = 0;
};

// A position [lon, lat, ...] with lon in [-180, 180] and lat in [-90, 90].
bool ReadPosition(const Json& j, LonLat* out);
// A linear ring: positions, consecutive repeats and the closing one dropped.
std::optional<Ring> ReadRing(const Json& j, const std::string& where, Errors* errors);
// The polygons of a Polygon or MultiPolygon geometry; nullopt for other types.
std::optional<std::vector<PolygonRings>> ReadPolygons(const Json& geometry,
                                                      const std::string& where, Errors* errors);
// The text parsed as JSON within kMaxMapDocumentBytes and kMaxJsonDepth;
// INVALID_ARGUMENT naming `what` otherwise.
core::StatusOr<Json> ParseDocument(std::string_view text, const char* what);
// Grows *box (and sets *any) by every position under a coordinates array.
void AddBounds(const Json& coordinates, GeoBox* box, bool* any);
// Every coordinate's box over the features' geometries.
std::optional<GeoBox> Bounds(const Json& features);
// A ring in `frame`'s metres (TangentPlanePoint), vertices within
// kGeometryEpsilonM of the one before (and of the first, at the end) dropped.
std::vector<core::map::Point2> ToLocal(const core::geo::LocalFrame& frame, const Ring& ring);

}  // namespace seamnav::formats::geojson
