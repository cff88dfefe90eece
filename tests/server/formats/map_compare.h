// Test helper: compares two indoor maps field by field, positions within a
// tolerance in metres (room polygons as open rings).
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <tuple>

#include "core/map/geometry.h"
#include "core/map/indoor_map.h"

namespace seamnav::formats::testing {

inline bool Near(double a, double b, double tol) { return std::abs(a - b) <= tol; }

inline bool Near(const std::optional<double>& a, const std::optional<double>& b, double tol) {
  if (a.has_value() != b.has_value()) return false;
  return !a || Near(*a, *b, tol);
}

inline std::string PointsDifference(std::span<const core::map::Point2> a,
                                    std::span<const core::map::Point2> b, double tol_m) {
  if (a.size() != b.size()) {
    return std::to_string(a.size()) + " vs " + std::to_string(b.size()) + " vertices";
  }
  for (size_t k = 0; k < a.size(); ++k) {
    const double d = std::hypot(a[k].east_m - b[k].east_m, a[k].north_m - b[k].north_m);
    if (!(d <= tol_m))
      return "vertex " + std::to_string(k) + " differs by " + std::to_string(d) + " m";
  }
  return "";
}

// "" when equal; otherwise the first difference.
inline std::string MapDifference(const core::map::Map& a, const core::map::Map& b,
                                 double tol_m = 1e-6) {
  using core::map::OpenRing;
  if (a.traffic != b.traffic) return "traffic";
  if (a.default_floor_height_m != b.default_floor_height_m) return "default_floor_height_m";
  if (a.buildings.size() != b.buildings.size()) return "number of buildings";
  for (size_t i = 0; i < a.buildings.size(); ++i) {
    const auto& x = a.buildings[i];
    const auto& y = b.buildings[i];
    const std::string w = "building " + x.id + ": ";
    if (x.id != y.id) return w + "id vs " + y.id;
    if (x.name != y.name) return w + "name";
    if (!Near(x.origin.lat_deg, y.origin.lat_deg, 1e-12) ||
        !Near(x.origin.lon_deg, y.origin.lon_deg, 1e-12) ||
        !Near(x.origin.alt_m, y.origin.alt_m, 1e-9)) {
      return w + "origin";
    }
    if (x.traffic != y.traffic) return w + "traffic";
    if (x.levels.size() != y.levels.size()) return w + "number of levels";
    for (size_t k = 0; k < x.levels.size(); ++k) {
      const auto& l = x.levels[k];
      const auto& m = y.levels[k];
      if (l.index != m.index || l.name != m.name || !Near(l.elevation_m, m.elevation_m, 1e-12) ||
          !Near(l.height_m, m.height_m, 1e-12)) {
        return w + "levels[" + std::to_string(k) + "]";
      }
    }
    if (x.rooms.size() != y.rooms.size()) return w + "number of rooms";
    for (size_t k = 0; k < x.rooms.size(); ++k) {
      const auto& r = x.rooms[k];
      const auto& s = y.rooms[k];
      const std::string rw = w + "rooms[" + std::to_string(k) + "] (" + r.id + "): ";
      if (r.id != s.id || r.number != s.number || r.level != s.level) return rw + "id/number/level";
      if (r.use != s.use) return rw + "use";
      const std::string d = PointsDifference(OpenRing(r.polygon), OpenRing(s.polygon), tol_m);
      if (!d.empty()) return rw + d;
    }
    if (x.doors.size() != y.doors.size()) return w + "number of doors";
    for (size_t k = 0; k < x.doors.size(); ++k) {
      const auto& d = x.doors[k];
      const auto& e = y.doors[k];
      const std::string dw = w + "doors[" + std::to_string(k) + "] (" + d.id + "): ";
      if (d.id != e.id || d.text != e.text || d.level != e.level) return dw + "id/text/level";
      if (!Near(d.corridor_bearing_deg, e.corridor_bearing_deg, 1e-9)) return dw + "bearing";
      if (d.side != e.side) return dw + "side";
      const std::string p = PointsDifference({&d.position, 1}, {&e.position, 1}, tol_m);
      if (!p.empty()) return dw + p;
    }
    if (x.corridors.size() != y.corridors.size()) return w + "number of corridors";
    for (size_t k = 0; k < x.corridors.size(); ++k) {
      const auto& c = x.corridors[k];
      const auto& e = y.corridors[k];
      const std::string cw = w + "corridors[" + std::to_string(k) + "] (" + c.id + "): ";
      if (c.id != e.id || c.level != e.level) return cw + "id/level";
      const std::string p = PointsDifference(c.polyline, e.polyline, tol_m);
      if (!p.empty()) return cw + p;
    }
    if (x.floor_plans.size() != y.floor_plans.size()) return w + "number of floor plans";
    for (size_t k = 0; k < x.floor_plans.size(); ++k) {
      const auto& f = x.floor_plans[k];
      const auto& e = y.floor_plans[k];
      const std::string fw = w + "floor_plans[" + std::to_string(k) + "]: ";
      if (f.level != e.level) return fw + "level";
      for (const auto& [name, fr, er] : {std::tuple{"outlines", &f.outlines, &e.outlines},
                                         std::tuple{"obstacles", &f.obstacles, &e.obstacles}}) {
        if (fr->size() != er->size()) return fw + "number of " + name;
        for (size_t r = 0; r < fr->size(); ++r) {
          const std::string p = PointsDifference((*fr)[r], (*er)[r], tol_m);
          if (!p.empty()) return fw + name + "[" + std::to_string(r) + "]: " + p;
        }
      }
    }
  }
  return "";
}

}  // namespace seamnav::formats::testing
