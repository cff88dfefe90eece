#include "core/map/indoor_map.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string_view>
#include <utility>

#include "core/numeric.h"

namespace seamnav::core::map {
namespace {

std::string Num(double v) { return FormatNumber(v, 10); }

std::string Quoted(std::string_view s) { return "\"" + std::string(s) + "\""; }

// `doors[3] (id "d12")`, or `doors[3]` when the id is empty.
std::string Elem(const char* kind, size_t i, std::string_view id) {
  std::string s = std::string(kind) + "[" + std::to_string(i) + "]";
  if (!id.empty()) s += " (id " + Quoted(id) + ")";
  return s;
}

class Errors {
 public:
  explicit Errors(std::vector<std::string>* out) : out_(out) {}
  void Add(const std::string& where, const std::string& what) {
    out_->push_back(where + ": " + what);
  }
  // True if finite; otherwise records "<field> is NaN".
  bool Finite(const std::string& where, const std::string& field, double v) {
    if (std::isfinite(v)) return true;
    Add(where, field + " is " + Num(v));
    return false;
  }

 private:
  std::vector<std::string>* out_;
};

bool IsBlank(std::string_view s) {
  return std::all_of(s.begin(), s.end(), [](char c) {
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
  });
}

// Id checks shared by rooms, doors and corridors (and levels by index).
template <typename T>
void CheckIds(Errors& errors, const std::string& where, const char* kind,
              const std::vector<T>& items) {
  std::map<std::string, size_t> seen;
  for (size_t i = 0; i < items.size(); ++i) {
    const std::string& id = items[i].id;
    if (IsBlank(id)) {
      errors.Add(where + ": " + Elem(kind, i, ""), "id is empty");
      continue;
    }
    auto [it, inserted] = seen.emplace(id, i);
    if (!inserted) {
      errors.Add(where + ": " + Elem(kind, i, id), "duplicate id (also " + std::string(kind) + "[" +
                                                       std::to_string(it->second) + "])");
    }
  }
}

bool HasLevel(const Building& b, int index) {
  return std::any_of(b.levels.begin(), b.levels.end(),
                     [&](const Level& l) { return l.index == index; });
}

void CheckLevelRef(Errors& errors, const std::string& where, const Building& b, int level) {
  if (!HasLevel(b, level)) {
    errors.Add(where, "level " + std::to_string(level) + " is not a level of the building");
  }
}

// Checks the points; returns true if all are finite.
bool CheckPoints(Errors& errors, const std::string& where, const char* field,
                 const std::vector<Point2>& points) {
  bool ok = true;
  for (size_t k = 0; k < points.size(); ++k) {
    const std::string f = std::string(field) + "[" + std::to_string(k) + "]";
    ok &= errors.Finite(where, f + ".east_m", points[k].east_m);
    ok &= errors.Finite(where, f + ".north_m", points[k].north_m);
  }
  return ok;
}

void CheckPolygon(Errors& errors, const std::string& where, const std::vector<Point2>& polygon) {
  if (!CheckPoints(errors, where, "polygon", polygon)) return;
  const std::span<const Point2> ring = OpenRing(polygon);
  if (ring.size() < 3) {
    errors.Add(where,
               "polygon has " + std::to_string(ring.size()) + " distinct vertices (need >= 3)");
    return;
  }
  for (size_t k = 0; k < ring.size(); ++k) {
    const Point2& a = ring[k];
    const Point2& b = ring[(k + 1) % ring.size()];
    if (std::hypot(a.east_m - b.east_m, a.north_m - b.north_m) <= kGeometryEpsilonM) {
      errors.Add(where, "polygon repeats vertex " + std::to_string(k) + " at vertex " +
                            std::to_string((k + 1) % ring.size()));
      return;
    }
  }
  if (const auto hit = FindSelfIntersection(ring)) {
    errors.Add(where, "polygon self-intersects (edges " + std::to_string(hit->first) + " and " +
                          std::to_string(hit->second) + ")");
    return;
  }
  // A simple ring has an area; this catches what the 1 mm tolerance lets through.
  if (PolygonArea(ring) <= kGeometryEpsilonM * kGeometryEpsilonM) {
    errors.Add(where, "polygon has zero area");
  }
}

void ValidateBuilding(Errors& errors, const Building& b, size_t bi, double default_height_m) {
  const std::string where =
      b.id.empty() ? "buildings[" + std::to_string(bi) + "]" : "building " + Quoted(b.id);
  errors.Finite(where, "origin.lat_deg", b.origin.lat_deg);
  errors.Finite(where, "origin.lon_deg", b.origin.lon_deg);
  errors.Finite(where, "origin.alt_m", b.origin.alt_m);
  if (std::isfinite(b.origin.lat_deg) && std::abs(b.origin.lat_deg) > 90.0) {
    errors.Add(where, "origin.lat_deg " + Num(b.origin.lat_deg) + " is outside [-90, 90]");
  }
  if (std::isfinite(b.origin.lon_deg) && std::abs(b.origin.lon_deg) > 180.0) {
    errors.Add(where, "origin.lon_deg " + Num(b.origin.lon_deg) + " is outside [-180, 180]");
  }

  // Levels.
  if (b.levels.empty()) errors.Add(where, "has no levels");
  bool levels_ok = true;
  std::map<int, size_t> seen_levels;
  for (size_t i = 0; i < b.levels.size(); ++i) {
    const Level& l = b.levels[i];
    const std::string lw =
        where + ": levels[" + std::to_string(i) + "] (index " + std::to_string(l.index) + ")";
    auto [it, inserted] = seen_levels.emplace(l.index, i);
    if (!inserted) {
      errors.Add(lw, "duplicate index (also levels[" + std::to_string(it->second) + "])");
      levels_ok = false;
    }
    if (l.elevation_m) levels_ok &= errors.Finite(lw, "elevation_m", *l.elevation_m);
    if (l.height_m) {
      if (!errors.Finite(lw, "height_m", *l.height_m)) {
        levels_ok = false;
      } else if (*l.height_m <= 0.0) {
        errors.Add(lw, "height_m " + Num(*l.height_m) + " must be > 0");
        levels_ok = false;
      }
    }
  }
  if (levels_ok && !b.levels.empty()) {
    auto elevations = LevelElevations(b, default_height_m);
    if (!elevations.ok()) errors.Add(where, elevations.status().message());
  }

  // Rooms.
  CheckIds(errors, where, "rooms", b.rooms);
  for (size_t i = 0; i < b.rooms.size(); ++i) {
    const Room& r = b.rooms[i];
    const std::string rw = where + ": " + Elem("rooms", i, r.id);
    if (IsBlank(r.number)) errors.Add(rw, "number is empty");
    CheckLevelRef(errors, rw, b, r.level);
    CheckPolygon(errors, rw, r.polygon);
  }

  // Doors.
  CheckIds(errors, where, "doors", b.doors);
  for (size_t i = 0; i < b.doors.size(); ++i) {
    const Door& d = b.doors[i];
    const std::string dw = where + ": " + Elem("doors", i, d.id);
    if (IsBlank(d.text)) {
      errors.Add(dw, "text is empty");
    } else if (NormaliseDoorText(d.text).compact.empty()) {
      errors.Add(dw, "text " + Quoted(d.text) + " has no letters or digits to match");
    }
    CheckLevelRef(errors, dw, b, d.level);
    errors.Finite(dw, "position.east_m", d.position.east_m);
    errors.Finite(dw, "position.north_m", d.position.north_m);
    if (errors.Finite(dw, "corridor_bearing_deg", d.corridor_bearing_deg) &&
        (d.corridor_bearing_deg < 0.0 || d.corridor_bearing_deg >= 360.0)) {
      errors.Add(dw,
                 "corridor_bearing_deg " + Num(d.corridor_bearing_deg) + " is outside [0, 360)");
    }
  }

  // Floor plans.
  std::map<int, size_t> plan_levels;
  size_t plan_vertices = 0;
  for (size_t i = 0; i < b.floor_plans.size(); ++i) {
    const FloorPlan& fp = b.floor_plans[i];
    const std::string fw =
        where + ": floor_plans[" + std::to_string(i) + "] (level " + std::to_string(fp.level) + ")";
    CheckLevelRef(errors, fw, b, fp.level);
    auto [it, inserted] = plan_levels.emplace(fp.level, i);
    if (!inserted) {
      errors.Add(fw,
                 "second plan of the level (also floor_plans[" + std::to_string(it->second) + "])");
    }
    if (fp.outlines.empty() && !fp.raster) errors.Add(fw, "has no outline");
    if (fp.raster) {
      for (const std::string& e : RasterErrors(*fp.raster)) errors.Add(fw + ": raster", e);
    }
    // The level's walkable grid must fit (walkable.h): the plan with the
    // level's rooms and doors, in cells of WalkableOptions::cell_m.
    {
      const WalkableOptions grid;
      double x0 = HUGE_VAL, y0 = HUGE_VAL, x1 = -HUGE_VAL, y1 = -HUGE_VAL;
      auto add = [&](const Point2& p) {
        if (!std::isfinite(p.east_m) || !std::isfinite(p.north_m)) return;
        x0 = std::min(x0, p.east_m), x1 = std::max(x1, p.east_m);
        y0 = std::min(y0, p.north_m), y1 = std::max(y1, p.north_m);
      };
      for (const auto* rings : {&fp.outlines, &fp.obstacles}) {
        for (const auto& ring : *rings) {
          for (const Point2& p : ring) add(p);
        }
      }
      for (const Room& r : b.rooms) {
        if (r.level != fp.level) continue;
        for (const Point2& p : r.polygon) add(p);
      }
      for (const Door& d : b.doors) {
        if (d.level == fp.level) add(d.position);
      }
      if (fp.raster && RasterErrors(*fp.raster).empty()) {
        for (const Point2& p : fp.raster->Corners()) add(p);
      }
      const double cells =
          (std::ceil((x1 - x0) / grid.cell_m) + 3) * (std::ceil((y1 - y0) / grid.cell_m) + 3);
      if (x1 >= x0 && !(cells <= static_cast<double>(grid.max_cells))) {
        errors.Add(fw, "with the level's rooms and doors spans " + Num(x1 - x0) + " x " +
                           Num(y1 - y0) + " m: more than the " + std::to_string(grid.max_cells) +
                           " cells of " + Num(grid.cell_m) + " m a level's walkable grid may have");
      }
    }
    for (const char* kind : {"outlines", "obstacles"}) {
      const auto& rings = std::string_view(kind) == "outlines" ? fp.outlines : fp.obstacles;
      for (size_t k = 0; k < rings.size(); ++k) {
        const std::string rw = fw + ": " + kind + "[" + std::to_string(k) + "]";
        plan_vertices += rings[k].size();
        if (rings[k].size() > kMaxRingVertices) {
          errors.Add(rw, "has " + std::to_string(rings[k].size()) + " vertices (at most " +
                             std::to_string(kMaxRingVertices) + ")");
          continue;
        }
        CheckPolygon(errors, rw, rings[k]);
      }
    }
  }
  if (plan_vertices > kMaxPlanVertices) {
    errors.Add(where, "floor plans have " + std::to_string(plan_vertices) +
                          " vertices in all (at most " + std::to_string(kMaxPlanVertices) + ")");
  }

  // Corridors.
  CheckIds(errors, where, "corridors", b.corridors);
  for (size_t i = 0; i < b.corridors.size(); ++i) {
    const Corridor& c = b.corridors[i];
    const std::string cw = where + ": " + Elem("corridors", i, c.id);
    CheckLevelRef(errors, cw, b, c.level);
    if (CheckPoints(errors, cw, "polyline", c.polyline) && c.polyline.size() < 2) {
      errors.Add(cw, "polyline has " + std::to_string(c.polyline.size()) + " vertices (need >= 2)");
    }
  }
}

}  // namespace

std::string_view RoomUseName(RoomUse use) {
  switch (use) {
    case RoomUse::kStairs:
      return "stairs";
    case RoomUse::kLift:
      return "elevator";
    case RoomUse::kEscalator:
      return "escalator";
    case RoomUse::kRoom:
      break;
  }
  return "room";
}

std::optional<RoomUse> RoomUseFromName(std::string_view name) {
  for (const RoomUse use :
       {RoomUse::kRoom, RoomUse::kStairs, RoomUse::kLift, RoomUse::kEscalator}) {
    if (name == RoomUseName(use)) return use;
  }
  return std::nullopt;
}

std::vector<std::string> ValidationErrors(const Map& map) {
  std::vector<std::string> out;
  Errors errors(&out);
  if (!std::isfinite(map.default_floor_height_m) || map.default_floor_height_m <= 0.0) {
    errors.Add("map", "default_floor_height_m " + Num(map.default_floor_height_m) +
                          " must be finite and > 0");
  }
  std::map<std::string, size_t> seen;
  for (size_t i = 0; i < map.buildings.size(); ++i) {
    const Building& b = map.buildings[i];
    if (IsBlank(b.id)) {
      errors.Add(Elem("buildings", i, ""), "id is empty");
    } else if (auto [it, inserted] = seen.emplace(b.id, i); !inserted) {
      errors.Add(Elem("buildings", i, b.id),
                 "duplicate id (also buildings[" + std::to_string(it->second) + "])");
    }
    ValidateBuilding(errors, b, i, map.default_floor_height_m);
  }
  return out;
}

Status ValidateMap(const Map& map) {
  const std::vector<std::string> errors = ValidationErrors(map);
  if (errors.empty()) return Status::Ok();
  std::string message = errors.front();
  if (errors.size() > 1) message += " (and " + std::to_string(errors.size() - 1) + " more)";
  return InvalidArgument(std::move(message));
}

StatusOr<std::vector<LevelElevation>> LevelElevations(const Building& building,
                                                      double default_floor_height_m) {
  std::vector<const Level*> levels;
  for (const Level& l : building.levels) levels.push_back(&l);
  std::sort(levels.begin(), levels.end(),
            [](const Level* a, const Level* b) { return a->index < b->index; });
  const size_t n = levels.size();
  if (n == 0) return std::vector<LevelElevation>{};
  std::vector<std::optional<double>> elev(n);
  for (size_t k = 0; k < n; ++k) elev[k] = levels[k]->elevation_m;
  const bool any_given =
      std::any_of(elev.begin(), elev.end(), [](auto& e) { return e.has_value(); });
  if (!any_given) {
    // Seed: the level nearest the ground, as if a ground floor at 0 m with
    // storeys of the default height lay below / above it.
    size_t seed = 0;
    for (size_t k = 1; k < n; ++k) {
      if (std::abs(levels[k]->index) < std::abs(levels[seed]->index)) seed = k;
    }
    elev[seed] = levels[seed]->index * default_floor_height_m;
  }
  auto height = [&](size_t k) { return levels[k]->height_m.value_or(default_floor_height_m); };
  for (size_t k = 1; k < n; ++k) {
    if (!elev[k] && elev[k - 1]) elev[k] = *elev[k - 1] + height(k - 1);
  }
  for (size_t k = n - 1; k-- > 0;) {
    if (!elev[k] && elev[k + 1]) elev[k] = *elev[k + 1] - height(k);
  }
  std::vector<LevelElevation> out;
  out.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    out.push_back({levels[k]->index, elev[k].value_or(0.0)});
    if (k > 0 && !(out[k].elevation_m > out[k - 1].elevation_m)) {
      return InvalidArgument("level " + std::to_string(out[k].level) + " elevation " +
                             Num(out[k].elevation_m) + " m is not above level " +
                             std::to_string(out[k - 1].level) + "'s " +
                             Num(out[k - 1].elevation_m) + " m");
    }
  }
  return out;
}

int FloorNumber(int level_index, FloorNumbering numbering) {
  if (numbering == FloorNumbering::kGroundIsOne && level_index >= 0) return level_index + 1;
  return level_index;
}

std::optional<int> LevelIndexForFloorNumber(int floor_number, FloorNumbering numbering) {
  if (numbering == FloorNumbering::kGroundIsZero) return floor_number;
  if (floor_number == 0) return std::nullopt;
  return floor_number > 0 ? floor_number - 1 : floor_number;
}

// ---------------------------------------------------------------- IndoorMap

IndoorMap::IndoorMap(Map map, const IndoorMap* base) : map_(std::move(map)) {
  index_.reserve(map_.buildings.size());
  for (size_t i = 0; i < map_.buildings.size(); ++i) {
    const Building& b = map_.buildings[i];
    BuildingIndex idx{geo::LocalFrame(b.origin), {}, {}, {}};
    auto elevations = LevelElevations(b, map_.default_floor_height_m);
    if (elevations.ok()) idx.elevations = std::move(elevations).value();
    idx.door_keys.reserve(b.doors.size());
    for (const Door& d : b.doors) idx.door_keys.push_back(NormaliseDoorText(d.text));
    if (base != nullptr && i < base->map_.buildings.size() && base->map_.buildings[i].id == b.id &&
        base->index_[i].grids.size() == b.floor_plans.size()) {
      idx.grids = base->index_[i].grids;  // the same building: its grids are shared
      index_.push_back(std::move(idx));
      continue;
    }
    for (const FloorPlan& fp : b.floor_plans) {
      LevelPlan plan;
      plan.outlines = fp.outlines;
      plan.obstacles = fp.obstacles;
      if (fp.raster) plan.raster = &*fp.raster;
      // The level's rooms are walled, open at the level's doors.
      for (const Room& r : b.rooms) {
        if (r.level == fp.level) plan.walled_rooms.push_back(r.polygon);
      }
      for (const Door& d : b.doors) {
        if (d.level == fp.level) plan.passages.push_back(d.position);
      }
      idx.grids.emplace_back(fp.level,
                             std::make_shared<const WalkableGrid>(WalkableGrid::Build(plan)));
    }
    std::sort(idx.grids.begin(), idx.grids.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    index_.push_back(std::move(idx));
  }
}

StatusOr<IndoorMap> IndoorMap::Create(Map map, const IndoorMap* base) {
  if (Status s = ValidateMap(map); !s.ok()) return s;
  return IndoorMap(std::move(map), base);
}

size_t IndoorMap::IndexOf(const Building& building) const {
  const Building* base = map_.buildings.data();
  if (&building >= base && &building < base + map_.buildings.size()) {
    return static_cast<size_t>(&building - base);
  }
  for (size_t i = 0; i < map_.buildings.size(); ++i) {
    if (map_.buildings[i].id == building.id) return i;
  }
  return map_.buildings.size();
}

const Building* IndoorMap::FindBuilding(std::string_view id) const {
  for (const Building& b : map_.buildings) {
    if (b.id == id) return &b;
  }
  return nullptr;
}

const Level* IndoorMap::FindLevel(const Building& building, int index) {
  for (const Level& l : building.levels) {
    if (l.index == index) return &l;
  }
  return nullptr;
}

const Door* IndoorMap::FindDoor(const Building& building, std::string_view id) {
  for (const Door& d : building.doors) {
    if (d.id == id) return &d;
  }
  return nullptr;
}

Traffic IndoorMap::TrafficFor(const Building& building) const {
  return building.traffic.value_or(map_.traffic);
}

const geo::LocalFrame& IndoorMap::FrameOf(const Building& building) const {
  const size_t i = IndexOf(building);
  if (i < index_.size()) return index_[i].frame;
  static const geo::LocalFrame kFallback{geo::Geodetic{}};
  return kFallback;
}

const std::vector<LevelElevation>& IndoorMap::ElevationsOf(const Building& building) const {
  const size_t i = IndexOf(building);
  if (i < index_.size()) return index_[i].elevations;
  static const std::vector<LevelElevation> kNone;
  return kNone;
}

StatusOr<std::vector<DoorCandidate>> IndoorMap::FindDoors(const DoorQuery& query) const {
  const DoorKey key = NormaliseDoorText(query.text);
  if (key.compact.empty()) {
    return InvalidArgument("door text " + Quoted(query.text) +
                           " has no letters or digits after normalisation");
  }
  if (query.building_id && FindBuilding(*query.building_id) == nullptr) {
    return InvalidArgument("building hint " + Quoted(*query.building_id) + " is not in the map");
  }
  std::vector<DoorCandidate> out;
  for (size_t bi = 0; bi < map_.buildings.size(); ++bi) {
    const Building& b = map_.buildings[bi];
    for (size_t di = 0; di < b.doors.size(); ++di) {
      const Door& d = b.doors[di];
      auto m = MatchDoorText(key, index_[bi].door_keys[di]);
      if (!m) continue;
      DoorCandidate c{&b, &d, m->score, m->kind, std::move(m->reason)};
      if (query.building_id && b.id != *query.building_id) {
        c.score *= query.building_mismatch_factor;
        c.reason += "; not in hinted building " + Quoted(*query.building_id);
      }
      if (query.level) {
        if (d.level != *query.level) {
          c.score *= query.level_mismatch_factor;
          c.reason +=
              "; level " + std::to_string(d.level) + ", hint was " + std::to_string(*query.level);
        } else {
          c.reason += "; on hinted level " + std::to_string(*query.level);
        }
      }
      if (c.score >= query.min_score) out.push_back(std::move(c));
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const DoorCandidate& a, const DoorCandidate& b) {
    return a.score > b.score;
  });
  if (query.max_candidates > 0 && out.size() > query.max_candidates) {
    out.resize(query.max_candidates);
  }
  return out;
}

StartPose IndoorMap::StartPoseAt(const Building& building, const Door& door) const {
  StartPose p;
  p.building_id = building.id;
  p.door_id = door.id;
  p.level = door.level;
  p.position = door.position;
  for (const LevelElevation& e : ElevationsOf(building)) {
    if (e.level == door.level) p.elevation_m = e.elevation_m;
  }
  p.geodetic = FrameOf(building).ToGeodetic(
      geo::Enu{door.position.east_m, door.position.north_m, p.elevation_m});
  p.heading_deg = StartHeadingDeg(door.corridor_bearing_deg, door.side, TrafficFor(building));
  return p;
}

namespace {
std::string Describe(const DoorCandidate& c) {
  char score[16];
  std::snprintf(score, sizeof(score), "%.2f", c.score);
  return Quoted(c.door->text) + " (building " + Quoted(c.building->id) + ", level " +
         std::to_string(c.door->level) + ", id " + Quoted(c.door->id) + ") " + score + ": " +
         c.reason;
}
}  // namespace

StatusOr<StartPose> IndoorMap::StartPoseFromText(const DoorQuery& query, double accept_score,
                                                 double margin) const {
  auto candidates = FindDoors(query);
  if (!candidates.ok()) return candidates.status();
  const std::vector<DoorCandidate>& c = *candidates;
  if (c.empty() || c[0].score < accept_score) {
    return NotFound("no door matches " + Quoted(query.text) + " well enough" +
                    (c.empty() ? std::string() : " (best: " + Describe(c[0]) + ")"));
  }
  if (c.size() > 1 && c[0].score - c[1].score < margin) {
    return FailedPrecondition("door text " + Quoted(query.text) +
                              " is ambiguous: " + Describe(c[0]) + " vs " + Describe(c[1]) +
                              "; give a building or level hint");
  }
  return StartPoseAt(*c[0].building, *c[0].door);
}

bool LinkAllows(RoomUse use, LevelMove move) {
  switch (use) {
    case RoomUse::kRoom:
      return false;
    case RoomUse::kStairs:
      return move != LevelMove::kRode;
    case RoomUse::kLift:
      return move != LevelMove::kWalked;
    case RoomUse::kEscalator:
      return true;
  }
  return false;
}

std::vector<std::span<const Point2>> IndoorMap::LevelLinks(const Building& building, int from,
                                                           int to, LevelMove move) const {
  std::vector<std::span<const Point2>> links;
  for (const LevelMove m : {move, LevelMove::kAny}) {
    for (const int level : {to, from}) {
      for (const Room& r : building.rooms) {
        if (r.level == level && LinkAllows(r.use, m)) links.push_back(OpenRing(r.polygon));
      }
      if (!links.empty()) return links;
    }
    if (m == LevelMove::kAny) break;
  }
  return links;
}

const Room* IndoorMap::RoomAt(const Building& building, int level, const Point2& p) const {
  const Room* best = nullptr;
  double best_area = 0.0;
  for (const Room& r : building.rooms) {
    if (r.level != level || !PointInPolygon(p, r.polygon)) continue;
    const double area = PolygonArea(r.polygon);
    if (best == nullptr || area < best_area) {
      best = &r;
      best_area = area;
    }
  }
  return best;
}

std::optional<int> IndoorMap::LevelAtElevation(const Building& building, double elevation_m) const {
  constexpr double kToleranceM = 0.5;
  const std::vector<LevelElevation>& elevations = ElevationsOf(building);
  if (elevations.empty() || !std::isfinite(elevation_m)) return std::nullopt;
  std::optional<int> found;
  for (const LevelElevation& e : elevations) {
    if (e.elevation_m <= elevation_m + kToleranceM) found = e.level;
  }
  if (found) {
    const LevelElevation& top = elevations.back();
    if (*found == top.level) {
      const Level* l = FindLevel(building, top.level);
      const double h = (l && l->height_m) ? *l->height_m : map_.default_floor_height_m;
      if (elevation_m > top.elevation_m + h) return std::nullopt;
    }
  }
  return found;
}

std::optional<Placement> IndoorMap::Locate(const geo::Geodetic& point,
                                           std::optional<int> level) const {
  for (size_t bi = 0; bi < map_.buildings.size(); ++bi) {
    const Building& b = map_.buildings[bi];
    const geo::Enu enu = index_[bi].frame.ToEnu(point);
    const std::optional<int> lv = level ? level : LevelAtElevation(b, enu.up_m);
    if (!lv || FindLevel(b, *lv) == nullptr) continue;
    const Point2 p{enu.east_m, enu.north_m};
    if (const Room* r = RoomAt(b, *lv, p)) return Placement{&b, *lv, r, p};
  }
  return std::nullopt;
}

std::shared_ptr<const WalkableGrid> IndoorMap::WalkableOf(const Building& building,
                                                          int level) const {
  const size_t bi = IndexOf(building);
  if (bi >= index_.size()) return nullptr;
  for (const auto& [lv, grid] : index_[bi].grids) {
    if (lv == level) return grid;
  }
  return nullptr;
}

std::optional<Placement> IndoorMap::LocateOnPlan(const geo::Geodetic& point,
                                                 std::optional<int> level) const {
  for (size_t bi = 0; bi < map_.buildings.size(); ++bi) {
    const geo::Enu enu = index_[bi].frame.ToEnu(point);
    for (const auto& [lv, grid] : index_[bi].grids) {
      if (level && lv != *level) continue;
      if (grid->InFootprint(enu.east_m, enu.north_m)) {
        return Placement{&map_.buildings[bi], lv, nullptr, Point2{enu.east_m, enu.north_m}};
      }
    }
  }
  return std::nullopt;
}

}  // namespace seamnav::core::map
