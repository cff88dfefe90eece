#include "core/map/walkable.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace seamnav::core::map {
namespace {

struct Box {
  double x0 = std::numeric_limits<double>::infinity();
  double y0 = std::numeric_limits<double>::infinity();
  double x1 = -std::numeric_limits<double>::infinity();
  double y1 = -std::numeric_limits<double>::infinity();
  void Add(const Point2& p) {
    if (!std::isfinite(p.east_m) || !std::isfinite(p.north_m)) return;
    x0 = std::min(x0, p.east_m);
    y0 = std::min(y0, p.north_m);
    x1 = std::max(x1, p.east_m);
    y1 = std::max(y1, p.north_m);
  }
  bool valid() const { return x0 <= x1 && y0 <= y1; }
};

// Calls f(ix, iy) for every cell the segment from (gx, gy) to (hx, hy) (grid
// units) passes through, in order (Amanatides & Woo 1987); stops when f
// returns false. Returns false if it stopped.
template <typename F>
bool TraverseCells(double gx, double gy, double hx, double hy, F&& f) {
  int ix = static_cast<int>(std::floor(gx));
  int iy = static_cast<int>(std::floor(gy));
  const int jx = static_cast<int>(std::floor(hx));
  const int jy = static_cast<int>(std::floor(hy));
  if (!f(ix, iy)) return false;
  const double dx = hx - gx;
  const double dy = hy - gy;
  const int sx = dx > 0 ? 1 : -1;
  const int sy = dy > 0 ? 1 : -1;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double tx = dx != 0 ? (sx > 0 ? (ix + 1 - gx) : (gx - ix)) / std::abs(dx) : kInf;
  double ty = dy != 0 ? (sy > 0 ? (iy + 1 - gy) : (gy - iy)) / std::abs(dy) : kInf;
  const double ddx = dx != 0 ? 1.0 / std::abs(dx) : kInf;
  const double ddy = dy != 0 ? 1.0 / std::abs(dy) : kInf;
  const int n = std::abs(jx - ix) + std::abs(jy - iy);
  for (int k = 0; k < n; ++k) {
    if (tx < ty) {
      ix += sx;
      tx += ddx;
    } else {
      iy += sy;
      ty += ddy;
    }
    if (!f(ix, iy)) return false;
  }
  return true;
}

}  // namespace

void WalkableGrid::Mark(int ix, int iy, uint8_t bit) {
  if (ix < 0 || iy < 0 || ix >= width_ || iy >= height_) return;
  cells_[static_cast<size_t>(iy) * width_ + ix] |= bit;
}

// Even-odd scanline fill of one ring at the cell centres: sets (or clears)
// `bit` of every cell whose centre is inside.
void WalkableGrid::FillRing(std::span<const Point2> ring_in, uint8_t bit, bool set) {
  const std::span<const Point2> ring = OpenRing(ring_in);
  const size_t n = ring.size();
  if (n < 3) return;
  double ymin = ring[0].north_m, ymax = ring[0].north_m;
  for (const Point2& p : ring) {
    ymin = std::min(ymin, p.north_m);
    ymax = std::max(ymax, p.north_m);
  }
  const int iy0 = std::max(0, static_cast<int>(std::floor((ymin - y0_) / cell_m_)));
  const int iy1 = std::min(height_ - 1, static_cast<int>(std::floor((ymax - y0_) / cell_m_)));
  std::vector<double> xs;
  for (int iy = iy0; iy <= iy1; ++iy) {
    const double y = y0_ + (iy + 0.5) * cell_m_;
    xs.clear();
    for (size_t i = 0; i < n; ++i) {
      const Point2& a = ring[i];
      const Point2& b = ring[(i + 1) % n];
      if ((a.north_m > y) == (b.north_m > y)) continue;
      xs.push_back(a.east_m + (y - a.north_m) / (b.north_m - a.north_m) * (b.east_m - a.east_m));
    }
    std::sort(xs.begin(), xs.end());
    for (size_t k = 0; k + 1 < xs.size(); k += 2) {
      // Cells whose centre x0 + (ix + 0.5) cell lies in [xs[k], xs[k+1]].
      const int ix0 = std::max(0, static_cast<int>(std::ceil((xs[k] - x0_) / cell_m_ - 0.5)));
      const int ix1 =
          std::min(width_ - 1, static_cast<int>(std::floor((xs[k + 1] - x0_) / cell_m_ - 0.5)));
      uint8_t* row = cells_.data() + static_cast<size_t>(iy) * width_;
      for (int ix = ix0; ix <= ix1; ++ix) {
        if (set) {
          row[ix] |= bit;
        } else {
          row[ix] &= static_cast<uint8_t>(~bit);
        }
      }
    }
  }
}

// Box dilation then erosion of the kInside mask by r cells (separable: rows,
// then columns); beyond the grid counts as outside.
void WalkableGrid::CloseInside(int r) {
  if (r <= 0) return;
  const int w = width_, h = height_;
  std::vector<uint8_t> m(cells_.size()), t(cells_.size());
  for (size_t i = 0; i < cells_.size(); ++i) m[i] = (cells_[i] & kInside) != 0;
  auto pass = [&](bool dilate) {
    // Rows into t, then columns back into m.
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        uint8_t v = dilate ? 0 : 1;
        for (int k = -r; k <= r; ++k) {
          const int xx = x + k;
          const uint8_t c = (xx < 0 || xx >= w) ? 0 : m[static_cast<size_t>(y) * w + xx];
          v = dilate ? (v | c) : (v & c);
        }
        t[static_cast<size_t>(y) * w + x] = v;
      }
    }
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        uint8_t v = dilate ? 0 : 1;
        for (int k = -r; k <= r; ++k) {
          const int yy = y + k;
          const uint8_t c = (yy < 0 || yy >= h) ? 0 : t[static_cast<size_t>(yy) * w + x];
          v = dilate ? (v | c) : (v & c);
        }
        m[static_cast<size_t>(y) * w + x] = v;
      }
    }
  };
  pass(true);
  pass(false);
  for (size_t i = 0; i < cells_.size(); ++i) {
    if (m[i] != 0) cells_[i] |= kInside;
  }
}

void WalkableGrid::DrawSegment(const Point2& a, const Point2& b) {
  TraverseCells((a.east_m - x0_) / cell_m_, (a.north_m - y0_) / cell_m_, (b.east_m - x0_) / cell_m_,
                (b.north_m - y0_) / cell_m_, [&](int ix, int iy) {
                  Mark(ix, iy, kBlocked);
                  return true;
                });
}

WalkableGrid WalkableGrid::Build(const LevelPlan& plan, const WalkableOptions& options) {
  WalkableGrid g;
  Box box;
  for (const auto* rings : {&plan.outlines, &plan.obstacles, &plan.walled_rooms}) {
    for (const auto& ring : *rings) {
      for (const Point2& p : ring) box.Add(p);
    }
  }
  for (const Point2& p : plan.passages) box.Add(p);
  const OccupancyRaster* raster =
      plan.raster != nullptr && RasterErrors(*plan.raster).empty() ? plan.raster : nullptr;
  if (raster != nullptr) {
    for (const Point2& p : raster->Corners()) box.Add(p);
  }
  if (!box.valid() || !(options.cell_m > 0)) return g;
  const bool bounded = !plan.outlines.empty() || raster != nullptr;
  const double margin = bounded ? options.cell_m : std::max(0.0, plan.margin_m);
  g.cell_m_ = options.cell_m;
  g.x0_ = box.x0 - margin;
  g.y0_ = box.y0 - margin;
  const double w = std::ceil((box.x1 - box.x0 + 2 * margin) / g.cell_m_) + 1;
  const double h = std::ceil((box.y1 - box.y0 + 2 * margin) / g.cell_m_) + 1;
  if (!(w * h <= static_cast<double>(options.max_cells))) return g;
  g.width_ = static_cast<int>(w);
  g.height_ = static_cast<int>(h);
  g.cells_.assign(static_cast<size_t>(g.width_) * g.height_, 0);

  if (raster != nullptr) {
    // Each cell is what the pixel under its centre is; then every blocked
    // pixel blocks the cell under its own centre, so a wall one pixel thin
    // stays closed when the pixels are smaller than the cells.
    for (int iy = 0; iy < g.height_; ++iy) {
      for (int ix = 0; ix < g.width_; ++ix) {
        const Occupancy o =
            raster->Sample(g.x0_ + (ix + 0.5) * g.cell_m_, g.y0_ + (iy + 0.5) * g.cell_m_);
        uint8_t& c = g.cells_[static_cast<size_t>(iy) * g.width_ + ix];
        c = o == Occupancy::kWalkable  ? kInside
            : o == Occupancy::kBlocked ? static_cast<uint8_t>(kInside | kBlocked)
                                       : kBlocked;
      }
    }
    for (uint32_t v = 0; v < raster->height; ++v) {
      for (uint32_t u = 0; u < raster->width; ++u) {
        if (raster->At(u, v) != Occupancy::kBlocked) continue;
        const Point2 p = raster->PixelCentre(u, v);
        const double gx = std::floor((p.east_m - g.x0_) / g.cell_m_);
        const double gy = std::floor((p.north_m - g.y0_) / g.cell_m_);
        if (gx >= 0 && gy >= 0 && gx < g.width_ && gy < g.height_) {
          g.cells_[static_cast<size_t>(gy) * g.width_ + static_cast<size_t>(gx)] |=
              kInside | kBlocked;
        }
      }
    }
  } else if (plan.outlines.empty()) {
    for (uint8_t& c : g.cells_) c = kInside;
  } else {
    for (const auto& ring : plan.outlines) g.FillRing(ring, kInside, true);
    // Outlines drawn as several polygons that touch (the wings of a mall)
    // leave slivers between them: a closing (dilate, then erode) of the
    // footprint by outline_closing_m joins them.
    g.CloseInside(static_cast<int>(std::lround(options.outline_closing_m / g.cell_m_)));
    for (uint8_t& c : g.cells_) {
      if ((c & kInside) == 0) c |= kBlocked;
    }
  }
  for (const auto& ring : plan.obstacles) g.FillRing(ring, kBlocked, true);
  auto draw_ring = [&](std::span<const Point2> ring_in) {
    const std::span<const Point2> ring = OpenRing(ring_in);
    for (size_t i = 0; i < ring.size() && ring.size() >= 2; ++i) {
      g.DrawSegment(ring[i], ring[(i + 1) % ring.size()]);
    }
  };
  for (const auto& ring : plan.obstacles) draw_ring(ring);
  // Room walls, cut open at the doors near them.
  for (const auto& ring_in : plan.walled_rooms) {
    const std::span<const Point2> ring = OpenRing(ring_in);
    const size_t n = ring.size();
    for (size_t i = 0; i < n && n >= 2; ++i) {
      const Point2& a = ring[i];
      const Point2& b = ring[(i + 1) % n];
      const double ex = b.east_m - a.east_m, ey = b.north_m - a.north_m;
      const double len = std::hypot(ex, ey);
      if (!(len > 0)) continue;
      // Gaps along the edge, as [s0, s1] in metres from a.
      std::vector<std::pair<double, double>> gaps;
      for (const Point2& d : plan.passages) {
        if (PointSegmentDistance(d, a, b) > options.door_max_distance_m) continue;
        const double s = ((d.east_m - a.east_m) * ex + (d.north_m - a.north_m) * ey) / len;
        gaps.emplace_back(s - options.door_half_width_m, s + options.door_half_width_m);
      }
      std::sort(gaps.begin(), gaps.end());
      double s = 0.0;
      auto at = [&](double t) { return Point2{a.east_m + ex * t / len, a.north_m + ey * t / len}; };
      for (const auto& [g0, g1] : gaps) {
        if (g0 > s) g.DrawSegment(at(s), at(std::min(g0, len)));
        s = std::max(s, g1);
        if (s >= len) break;
      }
      if (s < len) g.DrawSegment(at(s), b);
    }
  }
  for (const uint8_t c : g.cells_) g.blocked_ += (c & kBlocked) != 0;
  if (bounded) {
    // Chamfer distance (3-4 weights, two passes) to the nearest cell outside
    // the outlines, in thirds of a cell, then in whole cells.
    const int w = g.width_, h = g.height_;
    std::vector<uint16_t> d(g.cells_.size());
    constexpr uint16_t kFar = 3 * 255;
    for (size_t i = 0; i < d.size(); ++i) d[i] = (g.cells_[i] & kInside) != 0 ? kFar : 0;
    auto at = [&](int x, int y) -> uint16_t& { return d[static_cast<size_t>(y) * w + x]; };
    auto relax = [&](int x, int y, int nx, int ny, uint16_t cost) {
      // Beyond the grid is outside the footprint.
      const uint16_t n = (nx < 0 || ny < 0 || nx >= w || ny >= h) ? 0 : at(nx, ny);
      at(x, y) = std::min<uint16_t>(at(x, y), static_cast<uint16_t>(std::min(n + cost, int{kFar})));
    };
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (at(x, y) == 0) continue;
        relax(x, y, x - 1, y, 3);
        relax(x, y, x, y - 1, 3);
        relax(x, y, x - 1, y - 1, 4);
        relax(x, y, x + 1, y - 1, 4);
      }
    }
    for (int y = h - 1; y >= 0; --y) {
      for (int x = w - 1; x >= 0; --x) {
        if (at(x, y) == 0) continue;
        relax(x, y, x + 1, y, 3);
        relax(x, y, x, y + 1, 3);
        relax(x, y, x + 1, y + 1, 4);
        relax(x, y, x - 1, y + 1, 4);
      }
    }
    g.depth_.resize(d.size());
    for (size_t i = 0; i < d.size(); ++i) g.depth_[i] = static_cast<uint8_t>(d[i] / 3);
  }
  return g;
}

bool WalkableGrid::Walkable(double east_m, double north_m) const {
  if (cells_.empty()) return true;
  const double gx = std::floor((east_m - x0_) / cell_m_);
  const double gy = std::floor((north_m - y0_) / cell_m_);
  if (!(gx >= 0 && gy >= 0 && gx < width_ && gy < height_)) return false;
  return !CellBlocked(static_cast<int>(gx), static_cast<int>(gy));
}

bool WalkableGrid::InFootprint(double east_m, double north_m) const {
  if (cells_.empty()) return false;
  const double gx = std::floor((east_m - x0_) / cell_m_);
  const double gy = std::floor((north_m - y0_) / cell_m_);
  if (!(gx >= 0 && gy >= 0 && gx < width_ && gy < height_)) return false;
  return (cells_[static_cast<size_t>(gy) * width_ + static_cast<size_t>(gx)] & kInside) != 0;
}

double WalkableGrid::FootprintDepthM(double east_m, double north_m) const {
  if (depth_.empty()) return 0.0;
  const double gx = std::floor((east_m - x0_) / cell_m_);
  const double gy = std::floor((north_m - y0_) / cell_m_);
  if (!(gx >= 0 && gy >= 0 && gx < width_ && gy < height_)) return 0.0;
  return depth_[static_cast<size_t>(gy) * width_ + static_cast<size_t>(gx)] * cell_m_;
}

bool WalkableGrid::StepClear(double ax, double ay, double bx, double by) const {
  if (cells_.empty()) return true;
  const double gx = (ax - x0_) / cell_m_, gy = (ay - y0_) / cell_m_;
  const double hx = (bx - x0_) / cell_m_, hy = (by - y0_) / cell_m_;
  if (!std::isfinite(gx) || !std::isfinite(gy) || !std::isfinite(hx) || !std::isfinite(hy)) {
    return false;
  }
  // Far outside the grid: not walkable (and no long traversal).
  constexpr double kSlack = 4.0;
  auto far = [&](double x, double y) {
    return x < -kSlack || y < -kSlack || x > width_ + kSlack || y > height_ + kSlack;
  };
  if (far(gx, gy) || far(hx, hy)) return false;
  bool first = true;
  return TraverseCells(gx, gy, hx, hy, [&](int ix, int iy) {
    if (first) {
      first = false;
      return true;
    }
    return !CellBlocked(ix, iy);
  });
}

}  // namespace seamnav::core::map
