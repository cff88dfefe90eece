// In-memory indoor map: buildings with levels, rooms, doors and corridors,
// and the queries the navigator needs (Zeng et al. 2018, section III.A:
// initial position and heading from a photographed door number).
//
// Frames and units. Each building has a geographic origin (WGS84 lat/lon in
// degrees, height above the ellipsoid in metres). Everything inside it is in
// that origin's local ENU frame (core/geo/wgs84.h LocalFrame): metres east and
// north; heights in metres up from the origin. Bearings are degrees clockwise
// from true north in [0, 360).
//
// Levels. Level::index is the storey: 0 = ground floor, 1, 2, ... above,
// -1, -2, ... basements (the IPIN ground-truth convention; it is also the
// floor number of core/floor). Indices need not be contiguous. The height of
// a level's floor surface above the origin comes from Level::elevation_m, or,
// where absent, from the floor-to-floor heights (Level::height_m: from this
// level's floor to the next level's above it) of its neighbours towards the
// ground, level 0 sitting at 0 m unless given (see LevelElevations()).
// Display numbering differs between countries (FloorNumber()).
//
// Lifecycle. The service (or a test) fills the plain structs below, e.g. from
// GeoJSON; ValidateMap() names every problem; IndoorMap::Create() validates
// and indexes. An IndoorMap is immutable: all its methods are const and
// thread-safe, and pointers it returns live as long as it.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/geo/wgs84.h"
#include "core/map/door_text.h"
#include "core/map/geometry.h"
#include "core/map/occupancy.h"
#include "core/map/start_pose.h"
#include "core/map/walkable.h"
#include "core/status.h"

namespace seamnav::core::map {

struct Level {
  int index = 0;     // 0 ground, > 0 above, < 0 basement
  std::string name;  // as signed in the building: "EG", "UG1", "Level 2"; may be empty
  // Floor surface above the building origin, m. Optional (see header comment).
  std::optional<double> elevation_m;
  // Floor-to-floor height from this level up to the next one, m (> 0). Optional.
  std::optional<double> height_m;
};

// What a room is: most are rooms; stairs, lifts and escalators are the level
// links, where a walker goes from one level to another (map matching lets a
// walk change level only near one).
enum class RoomUse { kRoom, kStairs, kLift, kEscalator };
// The IMDF unit category of a use ("room", "stairs", "elevator",
// "escalator"), and back (nullopt for any other category).
std::string_view RoomUseName(RoomUse use);
std::optional<RoomUse> RoomUseFromName(std::string_view name);

// How a walk changed level, as the steps during the barometer's climb or
// descent tell it: walked (stairs, or up a moving escalator), rode (a lift,
// or standing on an escalator), or unknown.
enum class LevelMove { kAny, kWalked, kRode };
// Whether a link of this use can be taken by a move of that kind.
bool LinkAllows(RoomUse use, LevelMove move);

struct Room {
  std::string id;               // unique in the building, non-empty
  std::string number;           // the room number / name as signed, non-empty: "5.12", "Cafe"
  int level = 0;                // a Level::index of the building
  std::vector<Point2> polygon;  // >= 3 vertices, simple (not self-intersecting)
  RoomUse use = RoomUse::kRoom;
};

struct Door {
  std::string id;    // unique in the building, non-empty
  std::string text;  // as written on the door, non-empty: "5-12", "Raum 0.07"
  int level = 0;     // a Level::index of the building
  Point2 position;   // where the walker stands to photograph it, m
  // Direction along the corridor the door opens onto, degrees clockwise from
  // north, [0, 360). Either of the two directions; `side` is relative to it.
  double corridor_bearing_deg = 0.0;
  // Which side of the corridor the door is on for someone walking along
  // corridor_bearing_deg (see start_pose.h for the picture).
  DoorSide side = DoorSide::kRight;
};

// A corridor centre line (optional; used to derive door sides and bearings).
struct Corridor {
  std::string id;  // unique in the building, non-empty
  int level = 0;
  std::vector<Point2> polyline;  // >= 2 vertices
};

// The floor plan of one level, for map matching (map_matcher.h): where a
// walker can be. Imported from a plain GeoJSON floor plan (a floor outline
// and obstacle polygons, e.g. the ILC 2020 maps), IMDF or an image.
struct FloorPlan {
  int level = 0;  // a Level::index of the building, at most one plan per level
  // Walkable areas' outer rings (>= 3 vertices, simple); walkers are inside one.
  std::vector<std::vector<Point2>> outlines;
  // Not walkable inside: shops, pillars, atria, holes of the outline.
  std::vector<std::vector<Point2>> obstacles;
  // A plan imported from an image: its pixels say where the walkable ground
  // is (the outlines may then be empty; obstacles, if any, add to it).
  std::optional<OccupancyRaster> raster;
};

// Limits on a floor plan (validation): vertices per ring and in all.
inline constexpr size_t kMaxRingVertices = 20'000;
inline constexpr size_t kMaxPlanVertices = 1'000'000;

struct Building {
  std::string id;  // unique in the map, non-empty
  std::string name;
  geo::Geodetic origin;       // lat/lon degrees, alt m above the ellipsoid
  std::vector<Level> levels;  // >= 1, unique indices
  std::vector<Room> rooms;
  std::vector<Door> doors;
  std::vector<Corridor> corridors;
  std::vector<FloorPlan> floor_plans;
  // Overrides Map::traffic for this building.
  std::optional<Traffic> traffic;
};

struct Map {
  std::vector<Building> buildings;
  // Which side walkers keep doors on (section III.A.2: right-hand in China).
  Traffic traffic = Traffic::kRightHand;
  // Floor-to-floor height where a level gives neither elevation nor height, m.
  double default_floor_height_m = 4.0;
};

// Every problem of the map, each naming the element and the field, e.g.
//   building "museum": doors[3] (id "d12"): text is empty
// Checks: ids non-empty and unique (buildings in the map; levels, rooms,
// doors, corridors in their building); finite numbers (no NaN/Inf) in
// origins, elevations, heights, points and bearings; latitude in [-90, 90],
// longitude in [-180, 180]; at least one level; heights > 0; level
// elevations increasing with the index; rooms with >= 3 distinct vertices,
// a non-zero area and no self-intersection; empty door text; references to
// unknown levels; bearings outside [0, 360); corridors with < 2 vertices.
std::vector<std::string> ValidationErrors(const Map& map);
// OK, or INVALID_ARGUMENT with the first error and how many more there are.
Status ValidateMap(const Map& map);

// Height of each level's floor above the building origin, by index ascending.
struct LevelElevation {
  int level = 0;
  double elevation_m = 0.0;
};
// Resolution: a level's own elevation_m if given; otherwise level 0 at 0 m;
// above ground elev(i) = elev(below) + height_m(below) (or the default);
// below ground elev(i) = elev(above) - height_m(i) (or the default), walking
// outwards from the ground floor (or from the nearest level that has an
// elevation). Fails when elevations do not increase with the index.
StatusOr<std::vector<LevelElevation>> LevelElevations(const Building& building,
                                                      double default_floor_height_m);

// Display floor numbers. kGroundIsZero (most of Europe, IPIN): the number is
// the level index. kGroundIsOne (North America, China): ground = 1, above
// ground index + 1, basements keep -1, -2 (no floor 0).
enum class FloorNumbering { kGroundIsZero, kGroundIsOne };
int FloorNumber(int level_index, FloorNumbering numbering);
// Inverse; nullopt for 0 under kGroundIsOne.
std::optional<int> LevelIndexForFloorNumber(int floor_number, FloorNumbering numbering);

// Door lookup hints and limits.
struct DoorQuery {
  std::string text;                        // what the OCR read
  std::optional<std::string> building_id;  // candidates elsewhere: score x building_mismatch_factor
  std::optional<int> level;                // candidates on other levels: x level_mismatch_factor
  double building_mismatch_factor = 0.7;
  double level_mismatch_factor = 0.85;
  double min_score = 0.5;     // candidates below are dropped
  size_t max_candidates = 5;  // 0 = all
};

struct DoorCandidate {
  const Building* building = nullptr;
  const Door* door = nullptr;
  double score = 0.0;  // [0, 1], text score times hint factors
  MatchKind kind = MatchKind::kExact;
  std::string reason;  // text reason, plus hint effects
};

// Where a point is: the building, its level and the room containing it.
struct Placement {
  const Building* building = nullptr;
  int level = 0;
  const Room* room = nullptr;  // nullptr: not inside any room of that level
  Point2 position;             // in the building's frame
};

class IndoorMap {
 public:
  // Validates (ValidateMap) and indexes the map. With `base`: the map's
  // first buildings are base's, the same data in the same order (as the
  // service builds each tenant's map on the shared one), and those whose id
  // is base's at the same place share base's walkable grids instead of
  // deriving them again.
  static StatusOr<IndoorMap> Create(Map map, const IndoorMap* base = nullptr);

  const Map& map() const { return map_; }
  const Building* FindBuilding(std::string_view id) const;
  static const Level* FindLevel(const Building& building, int index);
  static const Door* FindDoor(const Building& building, std::string_view id);
  Traffic TrafficFor(const Building& building) const;
  const geo::LocalFrame& FrameOf(const Building& building) const;
  // Precomputed LevelElevations() of a building (never fails once created).
  const std::vector<LevelElevation>& ElevationsOf(const Building& building) const;

  // Ranked candidates (score descending; ties keep map order) for a door
  // text. INVALID_ARGUMENT if the text holds no letters or digits after
  // normalisation ("Room", "--"). An empty list means nothing matched.
  StatusOr<std::vector<DoorCandidate>> FindDoors(const DoorQuery& query) const;

  // The start pose for a door (position, level, heading; see start_pose.h).
  StartPose StartPoseAt(const Building& building, const Door& door) const;
  // FindDoors, then the start pose of the best candidate if it scores at
  // least accept_score and beats the runner-up by at least `margin`.
  // NOT_FOUND when nothing is good enough; FAILED_PRECONDITION when two doors
  // match about equally (e.g. the same number on two levels without a level
  // hint); the message lists the candidates.
  StatusOr<StartPose> StartPoseFromText(const DoorQuery& query, double accept_score = kAcceptScore,
                                        double margin = 0.05) const;

  // The smallest room of `level` containing p (boundary counts as inside).
  const Room* RoomAt(const Building& building, int level, const Point2& p) const;
  // The level whose floor is nearest below elevation_m (+0.5 m tolerance
  // under the lowest floor); nullopt if the building has no level there.
  std::optional<int> LevelAtElevation(const Building& building, double elevation_m) const;
  // Which building and room a WGS84 point is in. With a level, only that
  // level; without, the level comes from the point's altitude
  // (LevelAtElevation of alt - origin alt). The first building (map order)
  // with a room containing the point wins; nullopt if none.
  std::optional<Placement> Locate(const geo::Geodetic& point,
                                  std::optional<int> level = std::nullopt) const;

  // The walkable grid of a level's floor plan, derived once at Create() and
  // shared (nullptr: the level has no floor plan): the plan's outlines and
  // obstacles, and the walls of the level's rooms, open at its doors
  // (walkable.h LevelPlan).
  std::shared_ptr<const WalkableGrid> WalkableOf(const Building& building, int level) const;
  // Where a walk that went from level `from` to level `to` of a building
  // arrives: the footprints of the level links (rooms whose use is not
  // kRoom: stairs, lifts, escalators) on `to`, in map order, or, when `to`
  // has none, those on `from` (a map that draws a lift on one level only).
  // Empty when neither level has one. `move` keeps only the links that
  // move allows (LevelMove), unless neither level has one of those (a map
  // that draws only its lifts, a move told wrong): then every link. The
  // spans live as long as the map.
  std::vector<std::span<const Point2>> LevelLinks(const Building& building, int from, int to,
                                                  LevelMove move = LevelMove::kAny) const;
  // The first building (map order) with a floor plan whose footprint holds
  // the point, on `level` if given, else on any level (the lowest first);
  // Placement::room is not looked up (nullptr).
  std::optional<Placement> LocateOnPlan(const geo::Geodetic& point,
                                        std::optional<int> level = std::nullopt) const;

 private:
  IndoorMap(Map map, const IndoorMap* base);

  struct BuildingIndex {
    geo::LocalFrame frame;
    std::vector<LevelElevation> elevations;
    std::vector<DoorKey> door_keys;  // parallel to Building::doors
    // Floor plans' grids by level index, ascending.
    std::vector<std::pair<int, std::shared_ptr<const WalkableGrid>>> grids;
  };
  size_t IndexOf(const Building& building) const;

  Map map_;
  std::vector<BuildingIndex> index_;  // parallel to map_.buildings
};

}  // namespace seamnav::core::map
