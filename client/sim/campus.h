// The simulator's world: a small demo campus as plain data, in local ENU
// metres (x east, y north) around a geographic origin.
//
// These are the simulator's own types, deliberately simple structs (the map
// module is written concurrently; converting is the consumer's job). All
// positions are ENU metres relative to Campus::origin, polygons are
// counter-clockwise lists of vertices (the closing edge is implicit), bearings
// and azimuths are degrees clockwise from true north in [0, 360), heights are
// metres above the campus ground (which is flat, at the origin's height).
//
// The demo campus (DemoCampus()) is modelled on the paper's setting (Zeng et
// al. 2018: a playground loop and the CAE building of NUAA, Nanjing, whose two
// wings are joined by passageways). Its origin, 32.0263 N 118.7847 E, 10 m
// above the WGS84 ellipsoid, is near NUAA's Minggugong campus; the layout is
// invented, not a survey:
//
//            north ^                       +--------- Wing B ---------+ y=56
//                  |      path y=62  ------|-> passage north end      |
//   (-150,40)+-----------+(-30,40)         |  | B01 B02 ... corridor  |
//            |           |             (44..52) covered passage,     | y=36
//            | playground|              semi-open, 36 m long  +-------+
//            |  (field)  |                    |   |
//   loop     |  400 m    |  +---------------- Building A, 2 floors ---+ y=24
//   120x80 m |           |  |Lift| 102 104 ... 110 | | 112 ... 120   |
//            |           |  |----+---- main corridor y=12 ---------- E entrance (88,12)
//            |           |  |Strs| 101 103 ... 109 | | 111 ... 119   |
//  (-150,-40)+-----------+  +-------------------S entrance (48,0)----+ y=0
//                          x=0                 x=48 cross corridor   x=88
//
// Building A: footprint [0,88] x [0,24], levels 0 (ground) and 1 (4 m up).
//   Main corridor along y=12 (x 0..88, 2.5 m wide, bearing 90); cross
//   corridor along x=48 (y 0..24, 2.5 m wide, bearing 0). Rooms 7.75 m wide
//   along the main corridor: odd numbers on the south side (the walker's
//   right when walking east), even on the north side, numbered west to east:
//   101..109 and 102..110 west of the cross corridor, 111..119 / 112..120
//   east of it; 201..220 above them. Stairs (switch-back, two 2 m flights)
//   in [0,8] x [0,10.75], lift car [1,7] x [14,20] at the west end.
//   Openings on level 0: South Entrance (48,0), East Entrance (88,12) and the
//   Passage door (48,24) into the covered passage.
// Wing B: footprint [52,88] x [36,56], one level, rooms B01..B08 on a
//   corridor along y=46, door "Wing B" (52,46) from the passage.
// Covered passage: [44,52] x [24,60], roofed, open to the west and north
//   (semi-open: a fix nearly always, HDOP ~1.2, but reflected signals with
//   slowly wandering errors of ~5 m per axis; ~280 lux under the roof).
// Zones (first match wins): entrance halls (indoor, a little GNSS through the
//   door), the two building footprints (indoor), the passage (semi-open),
//   10 m strips around each building (near building: half the sky blocked,
//   shade on the north sides), everything else open.
// Magnetic disturbances: Gaussian random field whose strength is 10 uT inside
//   the buildings, 3 uT in the passage, decaying outside (3 m / 2 m), 0.3 uT
//   in the open; plus steel dipoles: columns every 7.75 m along both corridor
//   walls on both floors (10 uT), the lift car (30 uT), the stair rails
//   (8 uT), the passage roof beams (6 uT).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/geo/wgs84.h"

namespace seamnav::sim {

// (east_m, north_m).
using Vec2 = Eigen::Vector2d;
// Counter-clockwise vertices, implicitly closed.
using Polygon = std::vector<Vec2>;

// Axis-aligned rectangle [e0, e1] x [n0, n1], counter-clockwise.
Polygon Rectangle(double e0, double n0, double e1, double n1);
// Point in polygon (even-odd rule); points on an edge may go either way.
bool PolygonContains(const Polygon& polygon, const Vec2& p);
// Distance from p to the polygon's boundary, 0 when p is inside.
double PolygonDistanceM(const Polygon& polygon, const Vec2& p);
// Azimuth of a direction vector, degrees clockwise from north in [0, 360).
double BearingDeg(const Vec2& direction);

// The environment as the paper's detectors would have to judge it.
enum class EnvironmentClass : uint8_t {
  kOpen,          // open sky
  kNearBuilding,  // outdoors within ~10 m of a building: half the sky, shade
  kSemiOpen,      // covered passage / atrium: GNSS degraded, light in between
  kIndoor,        // inside a building footprint
};
// "open", "near_building", "semi_open", "indoor".
const char* EnvironmentClassName(EnvironmentClass env);

enum class DoorKind : uint8_t { kRoom, kEntrance, kStairs, kLift, kPassage };
const char* DoorKindName(DoorKind kind);

// Where a door is, seen by someone walking along the corridor's bearing.
enum class DoorSide : uint8_t {
  kLeft,
  kRight,
  kEnd,  // across the corridor at one of its ends (entrances, passage doors)
};
const char* DoorSideName(DoorSide side);

struct Door {
  std::string text;  // what the sign reads: "101", "Lift A", "East Entrance"
  DoorKind kind = DoorKind::kRoom;
  int level = 0;
  Vec2 position = Vec2::Zero();       // centre of the opening, on the wall line
  std::string corridor;               // the corridor it opens onto
  double corridor_bearing_deg = 0.0;  // that corridor's bearing (its from -> to)
  DoorSide side = DoorSide::kRight;   // relative to corridor_bearing_deg
  std::string room;                   // room number, "" for non-room doors
  double width_m = 1.0;
};

struct Room {
  std::string number;  // "101"
  int level = 0;
  Polygon outline;
};

// A corridor's centre line, from -> to, and its width.
struct Corridor {
  std::string name;
  int level = 0;
  Vec2 from = Vec2::Zero();
  Vec2 to = Vec2::Zero();
  double width_m = 2.5;
  double bearing_deg() const { return BearingDeg(to - from); }
  double length_m() const { return (to - from).norm(); }
};

enum class ConnectorKind : uint8_t { kStairs, kLift };

// Stairs or a lift: its outline (the same on every level it serves).
struct VerticalConnector {
  std::string name;
  ConnectorKind kind = ConnectorKind::kStairs;
  Polygon outline;
  std::vector<int> levels;
};

struct Level {
  int index = 0;          // 0 ground, 1 first floor
  std::string name;       // "Ground floor"
  double height_m = 0.0;  // floor surface above the campus ground
  std::vector<Room> rooms;
  std::vector<Corridor> corridors;
  std::vector<Door> doors;  // room doors, entrances, stair and lift doors
};

struct CampusBuilding {
  std::string name;
  Polygon footprint;
  std::vector<Level> levels;
  std::vector<VerticalConnector> connectors;
};

// A sector of the sky hidden by a structure: azimuths from from_deg clockwise
// to to_deg (wrapping through north when from > to), below max_elevation_deg.
struct SkySector {
  double from_deg = 0.0;
  double to_deg = 0.0;
  double max_elevation_deg = 90.0;
};

// What a GNSS antenna at a place sees. A satellite is line-of-sight (LOS)
// when its elevation lies in [min_elevation_deg, max_elevation_deg] and no
// blocked sector hides it; a hidden one may still be tracked by reflection
// (NLOS) with probability nlos_probability, weaker by the receiver's NLOS
// loss. LOS signals are attenuated by cn0_loss_db (glass, roof, foliage).
struct GnssSky {
  double min_elevation_deg = 5.0;   // receiver elevation mask
  double max_elevation_deg = 90.0;  // a roof hides everything above (-90: no sky at all)
  std::vector<SkySector> blocked;
  double cn0_loss_db = 0.0;
  double nlos_probability = 0.0;
  // Extra C/N0 loss of a reflected signal here; default GnssOptions::nlos_loss_db.
  // Near-specular reflections off walls a few metres away lose only a few dB.
  std::optional<double> nlos_loss_db;
  double multipath_sigma_m = 0.0;  // per-axis stddev of the slow multipath position error
  // Its time constant here; default GnssOptions::multipath_tau_s.
  std::optional<double> multipath_tau_s;
};

// A region with uniform environment, sky and light.
struct Zone {
  std::string name;
  EnvironmentClass environment = EnvironmentClass::kOpen;
  Polygon outline;  // empty for Campus::outside
  GnssSky sky;
  // Illuminance = daylight_factor * sky illuminance + artificial_lux.
  double daylight_factor = 1.0;
  double artificial_lux = 0.0;
};

// Strength of the random magnetic anomaly: sigma_uT inside the outline,
// decaying as exp(-distance / decay_m) outside it.
struct MagneticRegion {
  std::string name;
  Polygon outline;
  double sigma_uT = 0.0;
  double decay_m = 3.0;
};

// A steel feature modelled as a softened dipole at position (ENU, m):
//   B(r) = S a^3 (3 (m.r) r - m (|r|^2 + a^2)) / (|r|^2 + a^2)^(5/2)
// with m the unit moment direction, S = strength_uT (|B| at the centre is S)
// and a = core_radius_m.
struct MagneticSource {
  std::string name;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d moment_direction = Eigen::Vector3d::UnitZ();  // unit
  double strength_uT = 0.0;
  double core_radius_m = 1.0;
};

struct OutdoorPath {
  std::string name;
  std::vector<Vec2> points;
  bool closed = false;
  double width_m = 3.0;
};

struct OutdoorArea {
  std::string name;
  Polygon outline;
};

struct Campus {
  std::string name;
  core::geo::Geodetic origin;
  double floor_height_m = 4.0;
  std::vector<CampusBuilding> buildings;
  // Looked up in order: the first zone containing the point wins.
  std::vector<Zone> zones;
  Zone outside;  // everywhere no zone covers: open sky
  std::vector<OutdoorPath> paths;
  std::vector<OutdoorArea> areas;
  std::vector<MagneticRegion> magnetic_regions;
  std::vector<MagneticSource> magnetic_sources;
  double magnetic_open_sigma_uT = 0.3;  // anomaly strength far from structures
  double magnetic_correlation_m = 2.0;  // length scale of the random anomaly

  const Zone& ZoneAt(const Vec2& p) const;
  EnvironmentClass EnvironmentAt(const Vec2& p) const { return ZoneAt(p).environment; }
  // The first door whose text is `text` (exact), on `level` when level >= 0;
  // nullptr when none.
  const Door* FindDoor(std::string_view text, int level = -1) const;
  const CampusBuilding* FindBuilding(std::string_view name) const;
};

// The demo campus described at the top of this file.
Campus DemoCampus();

}  // namespace seamnav::sim
