// Where a walker can be on one level of a building: an occupancy grid derived
// once from the level's floor plan (outline, obstacles) and its rooms' walls
// with the doors as passages. Map matching (map_matcher.h) asks it whether a
// step from p to q stays on walkable ground.
//
// Frame: the building's local ENU metres (geometry.h). Cells are squares of
// `cell_m`; a cell is blocked when its centre lies outside every outline
// (after closing slivers between touching outline polygons), or inside an
// obstacle, or when a wall (an obstacle edge, a room edge outside its doors'
// gaps) passes through it. Walls are drawn one cell
// thick along their whole length (a supercover line), so no step sampled at
// half a cell can jump over one.
//
// A WalkableGrid is immutable once built: thread-safe, shared read-only by
// every session in the building.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/map/geometry.h"
#include "core/map/occupancy.h"

namespace seamnav::core::map {

struct WalkableOptions {
  double cell_m = 0.25;
  // Gap left in a room wall at each door of its level within
  // door_max_distance_m of the wall: +-door_half_width_m along the wall around
  // the door's foot point.
  double door_half_width_m = 0.6;
  double door_max_distance_m = 2.0;
  // Slivers narrower than about twice this between outline polygons that
  // touch are closed (morphological closing of the footprint).
  double outline_closing_m = 0.5;
  // Refused above this many cells (a 1 km x 1 km level at 0.25 m is 16 M).
  size_t max_cells = size_t{24} << 20;
};

// The plan of one level, in the building frame.
struct LevelPlan {
  // Walkable outer boundaries (rings); empty: the whole grid extent (the
  // bounding box of everything below plus margin_m) is walkable.
  std::vector<std::vector<Point2>> outlines;
  // Not walkable inside (shops, pillars, atria): filled.
  std::vector<std::vector<Point2>> obstacles;
  // Walls: each ring's edges, open only where `passages` cut them.
  std::vector<std::vector<Point2>> walled_rooms;
  // Door positions on the level: gaps in walled_rooms' edges.
  std::vector<Point2> passages;
  // A floor-plan image (not owned; outlives Build): where its pixels are
  // walkable the ground is, blocked or outside pixels are not, and beyond
  // the image is outside. Takes the place of `outlines`.
  const OccupancyRaster* raster = nullptr;
  double margin_m = 5.0;  // grid extent around everything when outlines is empty
};

class WalkableGrid {
 public:
  WalkableGrid() = default;
  // Empty plan (nothing at all): an empty grid, where everything is walkable.
  static WalkableGrid Build(const LevelPlan& plan, const WalkableOptions& options = {});

  bool empty() const { return cells_.empty(); }
  double cell_m() const { return cell_m_; }
  int width() const { return width_; }
  int height() const { return height_; }
  Point2 origin() const { return {x0_, y0_}; }
  size_t blocked_cells() const { return blocked_; }
  size_t bytes() const { return cells_.size() + depth_.size(); }

  // True if p is on walkable ground (outside the grid: false, unless empty).
  bool Walkable(double east_m, double north_m) const;
  // True if the straight step from a to b stays on walkable ground: every
  // point sampled along it at half a cell, b included, is walkable. (The start
  // itself is not checked: a particle that is already off the map may walk
  // back onto it.)
  bool StepClear(double ax, double ay, double bx, double by) const;
  // Inside the outline area (ignoring obstacles and walls): where the
  // building's footprint is. Outside the grid: false.
  bool InFootprint(double east_m, double north_m) const;
  // How far inside the footprint p is: the distance to the nearest cell
  // outside every outline, m (a chamfer distance, within 8 % of the
  // Euclidean one; capped at 255 cells). 0 outside the footprint or the grid,
  // and everywhere for a plan without outlines.
  double FootprintDepthM(double east_m, double north_m) const;

 private:
  bool CellBlocked(int ix, int iy) const {
    return ix < 0 || iy < 0 || ix >= width_ || iy >= height_ ||
           (cells_[static_cast<size_t>(iy) * width_ + ix] & kBlocked) != 0;
  }
  void Mark(int ix, int iy, uint8_t bit);
  void FillRing(std::span<const Point2> ring, uint8_t bit, bool set);
  void DrawSegment(const Point2& a, const Point2& b);
  void CloseInside(int r);

  static constexpr uint8_t kBlocked = 1;
  static constexpr uint8_t kInside = 2;  // inside an outline

  double cell_m_ = 0.25;
  double x0_ = 0.0, y0_ = 0.0;
  int width_ = 0, height_ = 0;
  size_t blocked_ = 0;
  std::vector<uint8_t> cells_;
  std::vector<uint8_t> depth_;  // FootprintDepthM in cells, parallel to cells_
};

}  // namespace seamnav::core::map
