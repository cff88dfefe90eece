// Floor plans as images: a PNG of one level, placed on the earth by its
// georeference (the centre's latitude and longitude, the rotation of the
// image's up direction from north, metres per pixel, as IPIN's map
// calibration gives them), read as an occupancy raster (core/map/occupancy.h).
//
// Pixels are classified once, at import: transparent (alpha below
// min_opaque_alpha) is outside the building (or walkable, see
// ImageClassification); opaque and at least walkable_min_luminance bright
// (Rec. 601 luminance, 0-255) is walkable ground; anything darker is blocked
// (walls, drawn shops, furniture, text). Plans drawn as dark lines on white
// read as they are with the defaults; plans whose concourse and surroundings
// are both transparent inside a drawn outline (the ILC 2020 floor images)
// with transparent_walkable and outside_from_edge.
//
// The plan becomes a core::map::Building with one level whose FloorPlan has
// the raster and no outlines. The building's origin is the image centre
// (altitude 0), so the raster's centre is (0, 0).
//
// Thread safety: pure functions.
#pragma once

#include <cstdint>
#include <string_view>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "mapformats/floor_plan_geojson.h"

namespace seamnav::formats {

struct ImageGeoref {
  double centre_lat_deg = 0.0;
  double centre_lon_deg = 0.0;
  double rotation_deg = 0.0;  // the image's up direction, clockwise from north
  double m_per_px = 0.0;      // required, core::map::kMinRasterMPerPx..kMaxRasterMPerPx
};

struct ImageClassification {
  int walkable_min_luminance = 240;
  int min_opaque_alpha = 128;
  // Transparent pixels are walkable ground, not outside (plans whose
  // concourse is left transparent, as the ILC 2020 floor images are).
  bool transparent_walkable = false;
  // Walkable pixels that connect to the image's edge are outside: the
  // building is what its drawn outline encloses. Openings in the outline
  // narrower than edge_gap_m (entrances, gaps in the drawing) are closed for
  // this; the walkable ground that leaks through wider ones is outside.
  bool outside_from_edge = false;
  double edge_gap_m = 3.0;
  // Blocked specks smaller than this (8-connected pixels, m^2) are floor:
  // labels written on the concourse. 0 keeps every blocked pixel; a pillar
  // is about 0.5-1 m^2, a letter at 30 cm a pixel about 2 m^2.
  double min_obstacle_m2 = 0.0;
};

struct FloorPlanImageImport {
  FloorPlanImport plan;  // building id, names, level
  ImageGeoref georef;
  ImageClassification classes;
};

struct FloorPlanImageDocument {
  core::map::Map map;  // one building, one level, one raster floor plan
  uint32_t width = 0, height = 0;
  size_t walkable_pixels = 0, blocked_pixels = 0, outside_pixels = 0;
};

// "LAT,LON,ROTATION_DEG,M_PER_PX" (the command line's --georef), e.g.
// "30.2745,120.1302,0,0.3". INVALID_ARGUMENT naming the part that is wrong.
core::StatusOr<ImageGeoref> ParseImageGeoref(std::string_view text);

// How to read the pixels, as the command line's --image-read gives it: a
// comma-separated list of transparent-walkable, outside-from-edge,
// edge-gap-m=M, min-obstacle-m2=A, min-luminance=N, min-alpha=N (empty: the
// defaults).
core::StatusOr<ImageClassification> ParseImageClassification(std::string_view text);

// Errors are INVALID_ARGUMENT naming the field or the PNG chunk, e.g.
//   image: PNG: IHDR: 30000 x 30000 pixels is more than allowed (...)
//   georef.m_per_px: 0 is outside [0.005, 10]
// and an image with no walkable pixel is refused.
core::StatusOr<FloorPlanImageDocument> ParseFloorPlanImage(std::string_view png,
                                                           const FloorPlanImageImport& import);

}  // namespace seamnav::formats
