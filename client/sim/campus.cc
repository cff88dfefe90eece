#include "client/sim/campus.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "client/sim/rng.h"

namespace seamnav::sim {

Polygon Rectangle(double e0, double n0, double e1, double n1) {
  return {Vec2(e0, n0), Vec2(e1, n0), Vec2(e1, n1), Vec2(e0, n1)};
}

bool PolygonContains(const Polygon& polygon, const Vec2& p) {
  bool inside = false;
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

double PolygonDistanceM(const Polygon& polygon, const Vec2& p) {
  if (polygon.empty()) return std::numeric_limits<double>::infinity();
  if (PolygonContains(polygon, p)) return 0.0;
  double best = std::numeric_limits<double>::infinity();
  const size_t n = polygon.size();
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const Vec2 a = polygon[j];
    const Vec2 ab = polygon[i] - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

double BearingDeg(const Vec2& direction) {
  double deg = std::atan2(direction.x(), direction.y()) * 180.0 / core::geo::kPi;
  if (deg < 0.0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

const char* EnvironmentClassName(EnvironmentClass env) {
  switch (env) {
    case EnvironmentClass::kOpen:
      return "open";
    case EnvironmentClass::kNearBuilding:
      return "near_building";
    case EnvironmentClass::kSemiOpen:
      return "semi_open";
    case EnvironmentClass::kIndoor:
      return "indoor";
  }
  return "unknown";
}

const char* DoorKindName(DoorKind kind) {
  switch (kind) {
    case DoorKind::kRoom:
      return "room";
    case DoorKind::kEntrance:
      return "entrance";
    case DoorKind::kStairs:
      return "stairs";
    case DoorKind::kLift:
      return "lift";
    case DoorKind::kPassage:
      return "passage";
  }
  return "unknown";
}

const char* DoorSideName(DoorSide side) {
  switch (side) {
    case DoorSide::kLeft:
      return "left";
    case DoorSide::kRight:
      return "right";
    case DoorSide::kEnd:
      return "end";
  }
  return "unknown";
}

const Zone& Campus::ZoneAt(const Vec2& p) const {
  for (const Zone& z : zones) {
    if (PolygonContains(z.outline, p)) return z;
  }
  return outside;
}

const Door* Campus::FindDoor(std::string_view text, int level) const {
  for (const CampusBuilding& b : buildings) {
    for (const Level& l : b.levels) {
      if (level >= 0 && l.index != level) continue;
      for (const Door& d : l.doors) {
        if (d.text == text) return &d;
      }
    }
  }
  return nullptr;
}

const CampusBuilding* Campus::FindBuilding(std::string_view name) const {
  for (const CampusBuilding& b : buildings) {
    if (b.name == name) return &b;
  }
  return nullptr;
}

namespace {

// Building A geometry (see campus.h).
constexpr double kAEast = 88.0;
constexpr double kANorth = 24.0;
constexpr double kCorridorY = 12.0;
constexpr double kCorridorSouthWall = 10.75;
constexpr double kCorridorNorthWall = 13.25;
constexpr double kCrossX = 48.0;
constexpr double kCrossWest = 46.75;
constexpr double kCrossEast = 49.25;
constexpr double kRoomWidth = 7.75;
constexpr double kRoomsWestStart = 8.0;  // stairs and lift occupy [0, 8]

Door MakeDoor(std::string text, DoorKind kind, int level, Vec2 position, std::string corridor,
              double bearing_deg, DoorSide side, std::string room, double width_m) {
  Door d;
  d.text = std::move(text);
  d.kind = kind;
  d.level = level;
  d.position = position;
  d.corridor = std::move(corridor);
  d.corridor_bearing_deg = bearing_deg;
  d.side = side;
  d.room = std::move(room);
  d.width_m = width_m;
  return d;
}

Level BuildingALevel(int index, double floor_height_m) {
  Level level;
  level.index = index;
  level.name = index == 0 ? "Ground floor" : "First floor";
  level.height_m = index * floor_height_m;
  const std::string prefix = "A-L" + std::to_string(index);
  const std::string main = prefix + " main corridor";
  const std::string cross = prefix + " cross corridor";
  level.corridors.push_back({main, index, Vec2(0.0, kCorridorY), Vec2(kAEast, kCorridorY), 2.5});
  level.corridors.push_back({cross, index, Vec2(kCrossX, 0.0), Vec2(kCrossX, kANorth), 2.5});

  // Rooms: five per side per half. Odd numbers south (right of an eastbound
  // walker), even numbers north.
  const int base = (index + 1) * 100;
  for (int half = 0; half < 2; ++half) {
    const double x0 = half == 0 ? kRoomsWestStart : kCrossEast;
    for (int k = 0; k < 5; ++k) {
      const double e0 = x0 + k * kRoomWidth;
      const double e1 = e0 + kRoomWidth;
      const double cx = 0.5 * (e0 + e1);
      const int slot = half * 5 + k;  // 0..9 west to east
      const std::string south = std::to_string(base + 2 * slot + 1);
      const std::string north = std::to_string(base + 2 * slot + 2);
      level.rooms.push_back({south, index, Rectangle(e0, 0.0, e1, kCorridorSouthWall)});
      level.rooms.push_back({north, index, Rectangle(e0, kCorridorNorthWall, e1, kANorth)});
      level.doors.push_back(MakeDoor(south, DoorKind::kRoom, index, Vec2(cx, kCorridorSouthWall),
                                     main, 90.0, DoorSide::kRight, south, 1.0));
      level.doors.push_back(MakeDoor(north, DoorKind::kRoom, index, Vec2(cx, kCorridorNorthWall),
                                     main, 90.0, DoorSide::kLeft, north, 1.0));
    }
  }
  // Stair door: flight 1 starts at x = 2.5 on the ground floor, flight 2
  // arrives at x = 5.5 on the first floor.
  const double stair_x = index == 0 ? 2.5 : 5.5;
  level.doors.push_back(MakeDoor("Stairs A", DoorKind::kStairs, index,
                                 Vec2(stair_x, kCorridorSouthWall), main, 90.0, DoorSide::kRight,
                                 "", 1.5));
  level.doors.push_back(MakeDoor("Lift A", DoorKind::kLift, index, Vec2(4.0, kCorridorNorthWall),
                                 main, 90.0, DoorSide::kLeft, "", 1.2));
  if (index == 0) {
    level.doors.push_back(MakeDoor("South Entrance", DoorKind::kEntrance, 0, Vec2(kCrossX, 0.0),
                                   cross, 0.0, DoorSide::kEnd, "", 2.0));
    level.doors.push_back(MakeDoor("East Entrance", DoorKind::kEntrance, 0,
                                   Vec2(kAEast, kCorridorY), main, 90.0, DoorSide::kEnd, "", 2.0));
    level.doors.push_back(MakeDoor("Passage", DoorKind::kPassage, 0, Vec2(kCrossX, kANorth), cross,
                                   0.0, DoorSide::kEnd, "", 2.0));
  }
  return level;
}

CampusBuilding BuildingA(double floor_height_m) {
  CampusBuilding b;
  b.name = "Building A";
  b.footprint = Rectangle(0.0, 0.0, kAEast, kANorth);
  b.levels.push_back(BuildingALevel(0, floor_height_m));
  b.levels.push_back(BuildingALevel(1, floor_height_m));
  b.connectors.push_back(
      {"Stairs A", ConnectorKind::kStairs, Rectangle(0.0, 0.0, 8.0, kCorridorSouthWall), {0, 1}});
  b.connectors.push_back({"Lift A", ConnectorKind::kLift, Rectangle(1.0, 14.0, 7.0, 20.0), {0, 1}});
  return b;
}

CampusBuilding WingB() {
  CampusBuilding b;
  b.name = "Wing B";
  b.footprint = Rectangle(52.0, 36.0, 88.0, 56.0);
  Level level;
  level.index = 0;
  level.name = "Ground floor";
  level.height_m = 0.0;
  const std::string corridor = "B-L0 corridor";
  level.corridors.push_back({corridor, 0, Vec2(52.0, 46.0), Vec2(88.0, 46.0), 2.5});
  for (int k = 0; k < 4; ++k) {
    const double e0 = 52.0 + 9.0 * k;
    const double cx = e0 + 4.5;
    const std::string south = "B0" + std::to_string(2 * k + 1);
    const std::string north = "B0" + std::to_string(2 * k + 2);
    level.rooms.push_back({south, 0, Rectangle(e0, 36.0, e0 + 9.0, 44.75)});
    level.rooms.push_back({north, 0, Rectangle(e0, 47.25, e0 + 9.0, 56.0)});
    level.doors.push_back(MakeDoor(south, DoorKind::kRoom, 0, Vec2(cx, 44.75), corridor, 90.0,
                                   DoorSide::kRight, south, 1.0));
    level.doors.push_back(MakeDoor(north, DoorKind::kRoom, 0, Vec2(cx, 47.25), corridor, 90.0,
                                   DoorSide::kLeft, north, 1.0));
  }
  level.doors.push_back(MakeDoor("Wing B", DoorKind::kPassage, 0, Vec2(52.0, 46.0), corridor, 90.0,
                                 DoorSide::kEnd, "", 2.0));
  b.levels.push_back(std::move(level));
  return b;
}

Zone MakeZone(std::string name, EnvironmentClass env, Polygon outline, GnssSky sky,
              double daylight_factor, double artificial_lux) {
  Zone z;
  z.name = std::move(name);
  z.environment = env;
  z.outline = std::move(outline);
  z.sky = std::move(sky);
  z.daylight_factor = daylight_factor;
  z.artificial_lux = artificial_lux;
  return z;
}

// Inside, a few metres from a door: low satellites through the opening only
// (the open sector is centred on open_bearing_deg, +-45 deg).
GnssSky EntranceSky(double open_bearing_deg) {
  GnssSky sky;
  sky.max_elevation_deg = 25.0;
  sky.blocked.push_back({std::fmod(open_bearing_deg + 45.0, 360.0),
                         std::fmod(open_bearing_deg + 315.0, 360.0), 90.0});
  sky.cn0_loss_db = 8.0;
  sky.nlos_probability = 0.3;
  sky.multipath_sigma_m = 8.0;
  return sky;
}

GnssSky DeepIndoorSky() {
  GnssSky sky;
  sky.max_elevation_deg = -90.0;
  sky.cn0_loss_db = 25.0;
  sky.nlos_probability = 0.3;
  sky.multipath_sigma_m = 15.0;
  return sky;
}

// Outdoors beside a building lying towards `building_bearing_deg`: that half
// of the sky is hidden up to 45 deg elevation.
GnssSky NearBuildingSky(double building_bearing_deg) {
  GnssSky sky;
  sky.blocked.push_back({std::fmod(building_bearing_deg + 270.0, 360.0),
                         std::fmod(building_bearing_deg + 90.0, 360.0), 45.0});
  sky.cn0_loss_db = 2.0;
  sky.nlos_probability = 0.3;
  sky.multipath_sigma_m = 1.5;
  return sky;
}

// Four 10 m strips around a rectangular footprint; the north strip is in the
// building's shadow (the sun is in the south at this latitude).
void AddNearBuildingStrips(const std::string& name, double e0, double n0, double e1, double n1,
                           std::vector<Zone>* zones) {
  constexpr double kBuffer = 10.0;
  const auto env = EnvironmentClass::kNearBuilding;
  zones->push_back(MakeZone(name + " south side", env,
                            Rectangle(e0 - kBuffer, n0 - kBuffer, e1 + kBuffer, n0),
                            NearBuildingSky(0.0), 0.7, 0.0));
  zones->push_back(MakeZone(name + " north side", env,
                            Rectangle(e0 - kBuffer, n1, e1 + kBuffer, n1 + kBuffer),
                            NearBuildingSky(180.0), 0.25, 0.0));
  zones->push_back(MakeZone(name + " west side", env, Rectangle(e0 - kBuffer, n0, e0, n1),
                            NearBuildingSky(90.0), 0.5, 0.0));
  zones->push_back(MakeZone(name + " east side", env, Rectangle(e1, n0, e1 + kBuffer, n1),
                            NearBuildingSky(270.0), 0.5, 0.0));
}

}  // namespace

Campus DemoCampus() {
  Campus c;
  c.name = "seamnav demo campus";
  c.origin.lat_deg = 32.0263;
  c.origin.lon_deg = 118.7847;
  c.origin.alt_m = 10.0;
  c.floor_height_m = 4.0;
  c.buildings.push_back(BuildingA(c.floor_height_m));
  c.buildings.push_back(WingB());

  const auto indoor = EnvironmentClass::kIndoor;
  // Entrance halls: indoor, artificial light, a little sky through the door.
  c.zones.push_back(MakeZone("A south entrance hall", indoor, Rectangle(44.0, 0.0, 52.0, 4.0),
                             EntranceSky(180.0), 0.01, 300.0));
  c.zones.push_back(MakeZone("A east entrance hall", indoor, Rectangle(84.0, 8.0, 88.0, 16.0),
                             EntranceSky(90.0), 0.01, 300.0));
  c.zones.push_back(MakeZone("A passage door hall", indoor, Rectangle(44.0, 20.0, 52.0, 24.0),
                             EntranceSky(0.0), 0.01, 300.0));
  c.zones.push_back(MakeZone("B passage door hall", indoor, Rectangle(52.0, 42.0, 56.0, 50.0),
                             EntranceSky(270.0), 0.01, 300.0));
  c.zones.push_back(MakeZone("Building A", indoor, Rectangle(0.0, 0.0, kAEast, kANorth),
                             DeepIndoorSky(), 0.0, 250.0));
  c.zones.push_back(
      MakeZone("Wing B", indoor, Rectangle(52.0, 36.0, 88.0, 56.0), DeepIndoorSky(), 0.0, 250.0));

  // The covered passage, modelled on the paper's semi-open area (section VI:
  // "the GNSS signal is weak and the position error can be up to 10 m", and the
  // comprehensive detection reads it as indoors): a roof above 35 deg,
  // Building A at its south end, Wing B along the east side of its northern
  // half; open west and north. Signals reflected off the two buildings' walls,
  // a few metres away, lose only a few dB, so the receiver keeps a fix with a
  // plausible HDOP; their errors (non-line-of-sight ranges, which HDOP does not
  // show) wander slowly, as the reflecting geometry changes slowly along the
  // walls, so successive fixes stay consistent with walking (the GNSS vote's
  // criterion 3). Light: daylight through the open sides (2%) and roof lamps.
  GnssSky passage;
  passage.max_elevation_deg = 35.0;
  passage.blocked.push_back({120.0, 240.0, 90.0});  // Building A
  passage.blocked.push_back({30.0, 150.0, 90.0});   // Wing B
  passage.cn0_loss_db = 4.0;
  passage.nlos_probability = 0.6;
  passage.nlos_loss_db = 5.0;
  passage.multipath_sigma_m = 5.0;
  passage.multipath_tau_s = 60.0;
  c.zones.push_back(MakeZone("Covered passage", EnvironmentClass::kSemiOpen,
                             Rectangle(44.0, 24.0, 52.0, 60.0), passage, 0.02, 80.0));

  AddNearBuildingStrips("Building A", 0.0, 0.0, kAEast, kANorth, &c.zones);
  AddNearBuildingStrips("Wing B", 52.0, 36.0, 88.0, 56.0, &c.zones);

  c.outside.name = "open";
  c.outside.environment = EnvironmentClass::kOpen;
  c.outside.sky.multipath_sigma_m = 0.3;
  c.outside.daylight_factor = 1.0;

  c.paths.push_back(
      {"Playground loop",
       {Vec2(-150.0, -40.0), Vec2(-30.0, -40.0), Vec2(-30.0, 40.0), Vec2(-150.0, 40.0)},
       true,
       4.0});
  c.paths.push_back(
      {"North path", {Vec2(-30.0, 40.0), Vec2(-30.0, 62.0), Vec2(48.0, 62.0)}, false, 3.0});
  c.paths.push_back({"Passage walkway", {Vec2(48.0, 62.0), Vec2(48.0, 24.0)}, false, 3.0});
  c.paths.push_back({"East path",
                     {Vec2(88.0, 12.0), Vec2(100.0, 12.0), Vec2(100.0, -20.0), Vec2(-30.0, -20.0)},
                     false,
                     3.0});
  c.paths.push_back({"South path", {Vec2(48.0, 0.0), Vec2(48.0, -20.0)}, false, 3.0});
  c.areas.push_back({"Playground", Rectangle(-145.0, -35.0, -35.0, 35.0)});

  c.magnetic_regions.push_back({"Building A", Rectangle(0.0, 0.0, kAEast, kANorth), 10.0, 3.0});
  c.magnetic_regions.push_back({"Wing B", Rectangle(52.0, 36.0, 88.0, 56.0), 10.0, 3.0});
  c.magnetic_regions.push_back({"Covered passage", Rectangle(44.0, 24.0, 52.0, 60.0), 3.0, 2.0});
  c.magnetic_open_sigma_uT = 0.3;
  c.magnetic_correlation_m = 2.0;

  // Steel: fixed pseudo-random moment directions (campus data, independent of
  // any simulation seed).
  Rng rng(20180101);
  auto direction = [&rng]() {
    Eigen::Vector3d v(rng.Normal(), rng.Normal(), rng.Normal());
    return Eigen::Vector3d(v.normalized());
  };
  auto add = [&](std::string name, double e, double n, double up, double strength, double a) {
    MagneticSource s;
    s.name = std::move(name);
    s.position_m = Eigen::Vector3d(e, n, up);
    s.moment_direction = direction();
    s.strength_uT = strength;
    s.core_radius_m = a;
    c.magnetic_sources.push_back(std::move(s));
  };
  for (int level = 0; level < 2; ++level) {
    const double up = level * c.floor_height_m + 1.2;
    for (int half = 0; half < 2; ++half) {
      const double x0 = half == 0 ? kRoomsWestStart : kCrossEast;
      for (int k = 0; k <= 5; ++k) {
        const double x = x0 + k * kRoomWidth;
        add("column", x, kCorridorSouthWall, up, 10.0, 0.8);
        add("column", x, kCorridorNorthWall, up, 10.0, 0.8);
      }
    }
    add("lift car", 4.0, 17.0, up, 30.0, 1.5);
    add("stair rail", 4.0, 5.0, level * c.floor_height_m + 2.0, 8.0, 1.0);
  }
  for (double y = 27.0; y < 60.0; y += 6.0) add("passage roof beam", 48.0, y, 4.0, 6.0, 1.5);
  return c;
}

}  // namespace seamnav::sim
