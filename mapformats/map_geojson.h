// Indoor maps as GeoJSON (RFC 7946) in the project's IMDF-like schema,
// documented field by field in docs/map-schema.md.
//
// A map document is one FeatureCollection. Each Feature has a string `id` and
// properties.feature_type:
//   "building"  a core::map::Building; its WGS84 origin comes from
//               properties.origin {lat_deg, lon_deg, alt_m} or a Point geometry
//   "level"     a Level (properties.level is its index); a Polygon or
//               MultiPolygon geometry is the level's FloorPlan outline (outer
//               rings), its holes obstacles
//   "unit"      a Room: Polygon, properties.number
//   "opening"   a Door: Point, properties.text, corridor_bearing_deg, side
//   "corridor"  a Corridor centre line: LineString
//   "obstacle"  an obstacle of the level's FloorPlan: Polygon / MultiPolygon
// Every feature but the building names its building (properties.building_id)
// and level index (properties.level).
//
// Frames. Coordinates are WGS84 [lon, lat] degrees (GeoJSON order; a third
// value, if any, is ignored). They become the owning building's local ENU
// metres (core/geo/wgs84.h LocalFrame at the building origin) as the point of
// the origin's tangent plane with that latitude and longitude, which is exactly
// what WriteMapGeoJson() inverts. Heights live only in properties (origin
// alt_m above the ellipsoid, level elevation_m / height_m in metres).
//
// Thread safety: pure functions, thread-safe.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "core/map/indoor_map.h"
#include "core/status.h"

namespace seamnav::formats {

// Limits of ParseMapGeoJson (the Maps.ImportMap request is <= 16 MiB too).
inline constexpr size_t kMaxMapDocumentBytes = size_t{16} << 20;
inline constexpr size_t kMaxMapFeatures = 100'000;
// Deepest nesting of JSON arrays and objects (a GeoJSON MultiPolygon inside
// a FeatureCollection needs 7); deeper documents are refused before parsing.
inline constexpr size_t kMaxJsonDepth = 64;

// INVALID_ARGUMENT ("<what> nests arrays/objects deeper than 64 ...") when
// the JSON text nests deeper than max_depth; a linear scan, no recursion.
core::Status CheckJsonDepth(std::string_view text, const char* what,
                            size_t max_depth = kMaxJsonDepth);

// The value of the optional top-level "schema" member; documents without it
// are read as this version.
inline constexpr std::string_view kMapSchemaVersion = "seamnav.map/1";

// Parses and validates a map document.
//
// Structural problems are INVALID_ARGUMENT naming the feature (index, type and
// id) and the field, e.g.
//   features[12] (opening "d3"): properties.side must be "left" or "right"
// Up to 10 problems are listed (separated by "; "), then "(and N more)".
// Documents larger than kMaxMapDocumentBytes, nested deeper than
// kMaxJsonDepth or with more than kMaxMapFeatures features are rejected
// before any feature is read. A structurally sound map
// is then checked with core::map::ValidationErrors() (duplicate ids, unknown
// levels, self-intersecting rooms, level elevations, ...), reported the same
// way; on success the map passes core::map::ValidateMap().
//
// The returned map keeps document order: buildings in the order of their
// features; each building's levels, rooms, doors and corridors in the order of
// theirs. Room polygons are open rings (GeoJSON's closing vertex dropped).
// Doors without corridor_bearing_deg and side get both from a corridor
// (core::map::DoorSideFromCorridor): the one named by properties.corridor_id,
// else the nearest corridor on the door's level.
core::StatusOr<core::map::Map> ParseMapGeoJson(std::string_view text);

// The point of `frame`'s tangent plane (up = 0) with this latitude and
// longitude: how every map format here turns WGS84 into building metres.
core::map::Point2 TangentPlanePoint(const core::geo::LocalFrame& frame, double lat_deg,
                                    double lon_deg);

// Writes `map` in the same schema: one building feature (Point geometry at the
// origin, and properties.origin) followed by its levels, units, openings and
// corridors, one feature per line. Coordinates are rounded to 1e-12 degrees
// (0.1 um), so ParseMapGeoJson(WriteMapGeoJson(m)) equals m (room polygons as
// open rings) within 1e-6 m, for buildings up to tens of km across. Does not
// validate: an invalid map is written as it is and fails to parse back.
// Non-finite numbers are written as null.
std::string WriteMapGeoJson(const core::map::Map& map);

}  // namespace seamnav::formats
