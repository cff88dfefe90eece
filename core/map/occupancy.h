// A floor plan drawn as an image: an occupancy raster placed in a building's
// frame. Each pixel is walkable ground, blocked (a wall, a shop, a pillar) or
// outside the building. Imported from a floor-plan image (PNG) with its
// georeference (mapformats/floor_plan_image.h); the level's walkable grid
// (walkable.h) samples it.
//
// Placement. The image's centre sits at `centre` (building ENU metres); its
// pixels are squares of m_per_px; its up direction (row 0 is the top row)
// points rotation_deg clockwise from north. So with no rotation, column u and
// row v (pixel centres at u + 0.5, v + 0.5) lie at
//   east  = centre.east  + (u + 0.5 - width / 2) * m_per_px
//   north = centre.north - (v + 0.5 - height / 2) * m_per_px.
//
// Thread safety: plain values; the functions are pure.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/map/geometry.h"
#include "core/status.h"

namespace seamnav::core::map {

enum class Occupancy : uint8_t { kWalkable = 0, kBlocked = 1, kOutside = 2 };

// Limits (validation, import): pixels per side and in all. A 4096 x 4096
// plan at 5 cm a pixel covers 200 m x 200 m.
inline constexpr uint32_t kMaxRasterSide = 16384;
inline constexpr size_t kMaxRasterPixels = size_t{1} << 24;
// Pixel sizes accepted, m.
inline constexpr double kMinRasterMPerPx = 0.005;
inline constexpr double kMaxRasterMPerPx = 10.0;

struct OccupancyRaster {
  uint32_t width = 0, height = 0;  // pixels
  double m_per_px = 0.0;
  Point2 centre;              // the image's centre in the building frame, m
  double rotation_deg = 0.0;  // the image's up direction, degrees clockwise from north
  // Row-major from the top row: width * height Occupancy values.
  std::vector<uint8_t> cells;

  Occupancy At(uint32_t u, uint32_t v) const {
    return static_cast<Occupancy>(cells[static_cast<size_t>(v) * width + u]);
  }
  // The pixel under a building-frame point; kOutside beyond the image.
  Occupancy Sample(double east_m, double north_m) const;
  // The point at image coordinates (x, y) (pixel edges at whole numbers, the
  // top-left corner at (0, 0)) in the building frame.
  Point2 ImagePoint(double x, double y) const;
  // The centre of pixel (u, v) in the building frame: ImagePoint(u + 0.5, v + 0.5).
  Point2 PixelCentre(uint32_t u, uint32_t v) const { return ImagePoint(u + 0.5, v + 0.5); }
  // The image's four corners in the building frame (top-left, top-right,
  // bottom-right, bottom-left).
  std::vector<Point2> Corners() const;
};

// Problems of a raster, each naming the field: sizes against the limits,
// cells.size() == width * height, values in range, finite placement.
std::vector<std::string> RasterErrors(const OccupancyRaster& raster);

// A compact binary form (storage): a header (magic "SNR1", sizes, placement)
// then the cells run-length coded row-major (value byte, run as LEB128).
// EncodeRaster(r) decodes back to r exactly. DecodeRaster: DATA_LOSS naming
// what is wrong (truncated, runs not covering the image, a bad value).
std::string EncodeRaster(const OccupancyRaster& raster);
StatusOr<OccupancyRaster> DecodeRaster(std::string_view bytes);

}  // namespace seamnav::core::map
