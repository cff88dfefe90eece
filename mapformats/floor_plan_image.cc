#include "mapformats/floor_plan_image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/numeric.h"
#include "mapformats/png_image.h"

namespace seamnav::formats {

namespace {

std::string Num(double v) { return core::FormatNumber(v); }

// Box dilation of a w x h mask by r pixels (separable; beyond the image is
// clear).
std::vector<uint8_t> Dilate(const std::vector<uint8_t>& m, uint32_t w, uint32_t h, int r) {
  if (r <= 0) return m;
  std::vector<uint8_t> t(m.size()), out(m.size());
  for (uint32_t y = 0; y < h; ++y) {
    // Running count of set pixels in the window [x - r, x + r].
    int count = 0;
    const uint8_t* row = m.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < r && x < static_cast<int>(w); ++x) count += row[x];
    for (int x = 0; x < static_cast<int>(w); ++x) {
      if (x + r < static_cast<int>(w)) count += row[x + r];
      if (x - r - 1 >= 0) count -= row[x - r - 1];
      t[static_cast<size_t>(y) * w + x] = count > 0;
    }
  }
  for (uint32_t x = 0; x < w; ++x) {
    int count = 0;
    for (int y = 0; y < r && y < static_cast<int>(h); ++y)
      count += t[static_cast<size_t>(y) * w + x];
    for (int y = 0; y < static_cast<int>(h); ++y) {
      if (y + r < static_cast<int>(h)) count += t[static_cast<size_t>(y + r) * w + x];
      if (y - r - 1 >= 0) count -= t[static_cast<size_t>(y - r - 1) * w + x];
      out[static_cast<size_t>(y) * w + x] = count > 0;
    }
  }
  return out;
}

// Walkable pixels reachable from the image's edge, with the blocked pixels
// grown by r so that openings up to 2r wide stay shut, become outside (and
// so do the walkable pixels within r of those, up to the outline itself).
void OutsideFromEdge(core::map::OccupancyRaster& raster, int r) {
  const uint32_t w = raster.width, h = raster.height;
  const auto kWalkable = static_cast<uint8_t>(core::map::Occupancy::kWalkable);
  const auto kOutside = static_cast<uint8_t>(core::map::Occupancy::kOutside);
  std::vector<uint8_t> wall(raster.cells.size());
  for (size_t i = 0; i < wall.size(); ++i)
    wall[i] = raster.cells[i] != kWalkable && raster.cells[i] != kOutside;
  const std::vector<uint8_t> shut = Dilate(wall, w, h, r);
  std::vector<uint8_t> reached(raster.cells.size(), 0);
  std::vector<uint32_t> queue;
  auto visit = [&](uint32_t x, uint32_t y) {
    const size_t i = static_cast<size_t>(y) * w + x;
    if (reached[i] || shut[i]) return;
    reached[i] = 1;
    queue.push_back(static_cast<uint32_t>(i));
  };
  for (uint32_t x = 0; x < w; ++x) visit(x, 0), visit(x, h - 1);
  for (uint32_t y = 0; y < h; ++y) visit(0, y), visit(w - 1, y);
  for (size_t k = 0; k < queue.size(); ++k) {
    const uint32_t x = queue[k] % w, y = queue[k] / w;
    if (x > 0) visit(x - 1, y);
    if (x + 1 < w) visit(x + 1, y);
    if (y > 0) visit(x, y - 1);
    if (y + 1 < h) visit(x, y + 1);
  }
  const std::vector<uint8_t> outside = Dilate(reached, w, h, r);
  for (size_t i = 0; i < raster.cells.size(); ++i) {
    if (outside[i] && !wall[i]) raster.cells[i] = kOutside;
  }
}

// Blocked 8-connected components of fewer than min_pixels pixels become walkable.
void DropSpecks(core::map::OccupancyRaster& raster, size_t min_pixels) {
  const uint32_t w = raster.width, h = raster.height;
  const auto kBlocked = static_cast<uint8_t>(core::map::Occupancy::kBlocked);
  std::vector<uint8_t> seen(raster.cells.size(), 0);
  std::vector<uint32_t> component;
  for (size_t start = 0; start < raster.cells.size(); ++start) {
    if (seen[start] || raster.cells[start] != kBlocked) continue;
    component.clear();
    component.push_back(static_cast<uint32_t>(start));
    seen[start] = 1;
    for (size_t k = 0; k < component.size(); ++k) {
      const int x = static_cast<int>(component[k] % w), y = static_cast<int>(component[k] / w);
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= static_cast<int>(w) || ny >= static_cast<int>(h)) continue;
          const size_t i = static_cast<size_t>(ny) * w + nx;
          if (seen[i] || raster.cells[i] != kBlocked) continue;
          seen[i] = 1;
          component.push_back(static_cast<uint32_t>(i));
        }
      }
    }
    if (component.size() < min_pixels) {
      for (const uint32_t i : component) {
        raster.cells[i] = static_cast<uint8_t>(core::map::Occupancy::kWalkable);
      }
    }
  }
}

}  // namespace

core::StatusOr<ImageGeoref> ParseImageGeoref(std::string_view text) {
  static constexpr const char* kParts[] = {"LAT", "LON", "ROTATION_DEG", "M_PER_PX"};
  double v[4] = {};
  size_t at = 0;
  for (int i = 0; i < 4; ++i) {
    const size_t comma = i < 3 ? text.find(',', at) : text.size();
    if (comma == std::string_view::npos) {
      return core::InvalidArgument("georef " + std::string(text) +
                                   ": need LAT,LON,ROTATION_DEG,M_PER_PX");
    }
    const std::string part(text.substr(at, comma - at));
    char* end = nullptr;
    v[i] = std::strtod(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(v[i])) {
      return core::InvalidArgument("georef " + std::string(text) + ": " + kParts[i] + " \"" + part +
                                   "\" is not a number");
    }
    at = comma + 1;
  }
  return ImageGeoref{v[0], v[1], v[2], v[3]};
}

core::StatusOr<ImageClassification> ParseImageClassification(std::string_view text) {
  ImageClassification c;
  size_t at = 0;
  while (at < text.size()) {
    size_t comma = text.find(',', at);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string item(text.substr(at, comma - at));
    at = comma + 1;
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq);
    auto number = [&]() -> core::StatusOr<double> {
      const std::string v = eq == std::string::npos ? "" : item.substr(eq + 1);
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(d)) {
        return core::InvalidArgument("image reading " + key + ": \"" + v + "\" is not a number");
      }
      return d;
    };
    if (key == "transparent-walkable" && eq == std::string::npos) {
      c.transparent_walkable = true;
    } else if (key == "outside-from-edge" && eq == std::string::npos) {
      c.outside_from_edge = true;
    } else if (key == "edge-gap-m" || key == "min-obstacle-m2" || key == "min-luminance" ||
               key == "min-alpha") {
      auto v = number();
      if (!v.ok()) return v.status();
      if (key == "edge-gap-m") {
        c.edge_gap_m = *v;
      } else if (key == "min-obstacle-m2") {
        c.min_obstacle_m2 = *v;
      } else {
        (key == "min-luminance" ? c.walkable_min_luminance : c.min_opaque_alpha) =
            static_cast<int>(std::lround(std::clamp(*v, -1.0, 256.0)));
      }
    } else if (!item.empty()) {
      return core::InvalidArgument("image reading \"" + item +
                                   "\": not one of transparent-walkable, outside-from-edge, "
                                   "edge-gap-m=M, min-obstacle-m2=A, min-luminance=N, "
                                   "min-alpha=N");
    }
  }
  return c;
}

core::StatusOr<FloorPlanImageDocument> ParseFloorPlanImage(std::string_view png,
                                                           const FloorPlanImageImport& import) {
  const ImageGeoref& g = import.georef;
  if (!(std::abs(g.centre_lat_deg) <= 90.0)) {
    return core::InvalidArgument("georef.centre_lat_deg: " + Num(g.centre_lat_deg) +
                                 " is outside [-90, 90]");
  }
  if (!(std::abs(g.centre_lon_deg) <= 180.0)) {
    return core::InvalidArgument("georef.centre_lon_deg: " + Num(g.centre_lon_deg) +
                                 " is outside [-180, 180]");
  }
  if (!(std::abs(g.rotation_deg) <= 360.0)) {
    return core::InvalidArgument("georef.rotation_deg: " + Num(g.rotation_deg) +
                                 " is outside [-360, 360]");
  }
  if (!(g.m_per_px >= core::map::kMinRasterMPerPx && g.m_per_px <= core::map::kMaxRasterMPerPx)) {
    return core::InvalidArgument("georef.m_per_px: " + Num(g.m_per_px) + " is outside [" +
                                 Num(core::map::kMinRasterMPerPx) + ", " +
                                 Num(core::map::kMaxRasterMPerPx) + "]");
  }
  const ImageClassification& c = import.classes;
  for (const auto& [field, v] : {std::pair{"walkable_min_luminance", c.walkable_min_luminance},
                                 std::pair{"min_opaque_alpha", c.min_opaque_alpha}}) {
    if (v < 0 || v > 255) {
      return core::InvalidArgument(std::string(field) + ": " + std::to_string(v) +
                                   " is outside [0, 255]");
    }
  }
  if (c.outside_from_edge && !(c.edge_gap_m >= 0 && c.edge_gap_m <= 20)) {
    return core::InvalidArgument("edge_gap_m: " + Num(c.edge_gap_m) + " is outside [0, 20]");
  }
  if (!(c.min_obstacle_m2 >= 0 && c.min_obstacle_m2 <= 100)) {
    return core::InvalidArgument("min_obstacle_m2: " + Num(c.min_obstacle_m2) +
                                 " is outside [0, 100]");
  }
  auto image = DecodePng(png, core::map::kMaxRasterPixels, core::map::kMaxRasterSide);
  if (!image.ok()) return core::InvalidArgument("image: " + image.status().message());

  FloorPlanImageDocument out;
  out.width = image->width;
  out.height = image->height;
  core::map::OccupancyRaster raster;
  raster.width = image->width;
  raster.height = image->height;
  raster.m_per_px = g.m_per_px;
  raster.rotation_deg = g.rotation_deg;
  raster.cells.resize(image->luminance.size());
  for (size_t i = 0; i < raster.cells.size(); ++i) {
    core::map::Occupancy o = core::map::Occupancy::kBlocked;
    if (image->alpha[i] < c.min_opaque_alpha) {
      o = c.transparent_walkable ? core::map::Occupancy::kWalkable : core::map::Occupancy::kOutside;
    } else if (image->luminance[i] >= c.walkable_min_luminance) {
      o = core::map::Occupancy::kWalkable;
    }
    raster.cells[i] = static_cast<uint8_t>(o);
  }
  size_t floor_pixels = 0;  // before the edge's floor is set outside
  for (const uint8_t v : raster.cells) {
    floor_pixels += v == static_cast<uint8_t>(core::map::Occupancy::kWalkable);
  }
  // The decoded pixels are not needed any more.
  std::vector<uint8_t>().swap(image->luminance);
  std::vector<uint8_t>().swap(image->alpha);
  if (c.min_obstacle_m2 > 0) {
    DropSpecks(raster,
               static_cast<size_t>(std::ceil(c.min_obstacle_m2 / (g.m_per_px * g.m_per_px))));
  }
  if (c.outside_from_edge) {
    OutsideFromEdge(raster, static_cast<int>(std::lround(c.edge_gap_m / 2 / g.m_per_px)));
  }
  for (const uint8_t v : raster.cells) {
    switch (static_cast<core::map::Occupancy>(v)) {
      case core::map::Occupancy::kWalkable:
        ++out.walkable_pixels;
        break;
      case core::map::Occupancy::kBlocked:
        ++out.blocked_pixels;
        break;
      case core::map::Occupancy::kOutside:
        ++out.outside_pixels;
        break;
    }
  }
  if (out.walkable_pixels == 0) {
    return core::InvalidArgument(
        floor_pixels > 0
            ? "image: no walkable pixel inside the outline (with outside_from_edge every floor "
              "pixel connects to the image's edge through an opening wider than edge_gap_m " +
                  Num(c.edge_gap_m) + " m)"
            : "image: no walkable pixel (none " +
                  std::string(c.transparent_walkable ? "transparent or " : "opaque and ") +
                  "at least walkable_min_luminance " + std::to_string(c.walkable_min_luminance) +
                  " bright)");
  }
  core::map::Building b;
  b.id = import.plan.building_id;
  b.name = import.plan.building_name;
  b.origin = {g.centre_lat_deg, g.centre_lon_deg, 0.0};
  b.levels.push_back({import.plan.level, import.plan.level_name, std::nullopt, std::nullopt});
  core::map::FloorPlan plan;
  plan.level = import.plan.level;
  plan.raster = std::move(raster);
  b.floor_plans.push_back(std::move(plan));
  out.map.buildings.push_back(std::move(b));
  if (core::Status s = core::map::ValidateMap(out.map); !s.ok()) return s;
  return out;
}

}  // namespace seamnav::formats
