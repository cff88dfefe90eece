// Indoor map model: geometry, validation messages, levels and elevations,
// locating points, and the start-heading rule (section III.A.2).
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/map/geometry.h"
#include "core/map/indoor_map.h"
#include "core/map/start_pose.h"

namespace seamnav::core::map {
namespace {

std::vector<Point2> Rect(double e0, double n0, double e1, double n1) {
  return {{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}};
}

// A small valid building: two levels, an L-shaped hall with a room inside it.
Building Valid() {
  Building b;
  b.id = "museum";
  b.name = "Museum";
  b.origin = {49.4612, 11.1116, 320.0};
  b.levels = {{-1, "UG", {}, 3.5}, {0, "EG", 0.0, 4.5}, {1, "OG1", {}, {}}};
  Room hall;
  hall.id = "hall";
  hall.number = "H";
  hall.level = 0;
  hall.polygon = {{0, 0}, {20, 0}, {20, 10}, {10, 10}, {10, 20}, {0, 20}};  // L shape
  Room cabinet;
  cabinet.id = "r012";
  cabinet.number = "0.12";
  cabinet.level = 0;
  cabinet.polygon = Rect(2, 2, 6, 6);
  Room upstairs;
  upstairs.id = "r112";
  upstairs.number = "1.12";
  upstairs.level = 1;
  upstairs.polygon = Rect(0, 0, 20, 20);
  b.rooms = {hall, cabinet, upstairs};
  Door d;
  d.id = "d012";
  d.text = "0.12";
  d.level = 0;
  d.position = {4, 7};
  d.corridor_bearing_deg = 90.0;
  d.side = DoorSide::kLeft;
  b.doors = {d};
  Corridor c;
  c.id = "c0";
  c.level = 0;
  c.polyline = {{0, 8}, {20, 8}};
  b.corridors = {c};
  return b;
}

Map ValidMap() {
  Map m;
  m.buildings = {Valid()};
  return m;
}

// The single validation error of a map mutated from the valid one.
std::string OnlyError(const Map& m) {
  const auto errors = ValidationErrors(m);
  EXPECT_EQ(errors.size(), 1u);
  if (errors.size() != 1) {
    for (const auto& e : errors) ADD_FAILURE() << "error: " << e;
  }
  return errors.empty() ? std::string() : errors.front();
}

TEST(Geometry, PointInPolygon) {
  const std::vector<Point2> l_shape = {{0, 0}, {20, 0}, {20, 10}, {10, 10}, {10, 20}, {0, 20}};
  EXPECT_TRUE(PointInPolygon({5, 5}, l_shape));
  EXPECT_TRUE(PointInPolygon({5, 15}, l_shape));
  EXPECT_TRUE(PointInPolygon({15, 5}, l_shape));
  EXPECT_FALSE(PointInPolygon({15, 15}, l_shape));  // the notch
  EXPECT_FALSE(PointInPolygon({-1, 5}, l_shape));
  EXPECT_FALSE(PointInPolygon({25, 5}, l_shape));
  // Boundary and vertices count as inside.
  EXPECT_TRUE(PointInPolygon({0, 5}, l_shape));
  EXPECT_TRUE(PointInPolygon({10, 15}, l_shape));
  EXPECT_TRUE(PointInPolygon({20, 10}, l_shape));
  // A ray through a vertex must not double count.
  EXPECT_TRUE(PointInPolygon({5, 10}, l_shape));
  EXPECT_FALSE(PointInPolygon({-5, 10}, l_shape));
  // Closed ring (GeoJSON) and reversed orientation give the same answers.
  std::vector<Point2> closed = l_shape;
  closed.push_back(closed.front());
  std::vector<Point2> reversed(l_shape.rbegin(), l_shape.rend());
  for (const Point2& p : {Point2{5, 5}, Point2{15, 15}, Point2{15, 5}, Point2{30, 30}}) {
    EXPECT_EQ(PointInPolygon(p, closed), PointInPolygon(p, l_shape));
    EXPECT_EQ(PointInPolygon(p, reversed), PointInPolygon(p, l_shape));
  }
  EXPECT_FALSE(PointInPolygon({0, 0}, std::vector<Point2>{{0, 0}, {1, 1}}));
  EXPECT_DOUBLE_EQ(PolygonArea(l_shape), 300.0);
  EXPECT_DOUBLE_EQ(PolygonArea(closed), 300.0);
}

TEST(Geometry, SelfIntersection) {
  EXPECT_FALSE(FindSelfIntersection(Rect(0, 0, 1, 1)).has_value());
  const std::vector<Point2> bowtie = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
  const auto hit = FindSelfIntersection(bowtie);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->first, 0u);
  EXPECT_EQ(hit->second, 2u);
  // A spike folding back on its neighbour.
  EXPECT_TRUE(FindSelfIntersection(std::vector<Point2>{{0, 0}, {2, 0}, {1, 0}, {1, 1}}));
  // A collinear triangle.
  EXPECT_TRUE(FindSelfIntersection(std::vector<Point2>{{0, 0}, {2, 0}, {1, 0}}));
  EXPECT_TRUE(SegmentsIntersect({0, 0}, {2, 0}, {1, -1}, {1, 1}));
  EXPECT_TRUE(SegmentsIntersect({0, 0}, {2, 0}, {2, 0}, {3, 1}));  // touching
  EXPECT_FALSE(SegmentsIntersect({0, 0}, {2, 0}, {0, 1}, {2, 1}));
}

// Every pair, the definition FindSelfIntersection must agree with.
std::optional<EdgePair> FirstBadPairByBruteForce(std::vector<Point2> ring) {
  const size_t n = ring.size();
  auto end = [&](size_t e) { return ring[(e + 1) % n]; };
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      const bool j_follows_i = j == i + 1;
      const bool i_follows_j = i == 0 && j == n - 1;
      if (j_follows_i || i_follows_j) {
        const Point2 far_of_i = j_follows_i ? ring[i] : end(i);
        const Point2 far_of_j = j_follows_i ? end(j) : ring[j];
        if (PointSegmentDistance(far_of_j, ring[i], end(i)) <= kGeometryEpsilonM ||
            PointSegmentDistance(far_of_i, ring[j], end(j)) <= kGeometryEpsilonM) {
          return EdgePair{i, j};
        }
        continue;
      }
      if (SegmentsIntersect(ring[i], end(i), ring[j], end(j))) return EdgePair{i, j};
    }
  }
  return std::nullopt;
}

TEST(Geometry, LargeRingsFindTheSameFirstIntersectionAsEveryPair) {
  // Star-shaped rings (simple) with a few vertices moved to make crossings,
  // spikes and long edges across the ring; the grid search must report the
  // pair the all-pairs definition reports.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> radius(20.0, 50.0);
  std::uniform_int_distribution<int> count(33, 700);
  int with_hits = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = count(rng);
    std::vector<Point2> ring;
    for (int k = 0; k < n; ++k) {
      const double a = 2 * M_PI * k / n;
      const double r = radius(rng);
      ring.push_back({r * std::cos(a), r * std::sin(a)});
    }
    const int moves = trial % 4;  // 0: simple
    for (int m = 0; m < moves; ++m) {
      const size_t k = std::uniform_int_distribution<size_t>(0, ring.size() - 1)(rng);
      const size_t to = std::uniform_int_distribution<size_t>(0, ring.size() - 1)(rng);
      ring[k] = {-ring[to].east_m * 0.9, -ring[to].north_m * 0.9};  // across the ring
    }
    const auto expected = FirstBadPairByBruteForce(ring);
    const auto got = FindSelfIntersection(ring);
    ASSERT_EQ(got.has_value(), expected.has_value()) << "trial " << trial << ", n " << n;
    if (expected) {
      ++with_hits;
      EXPECT_EQ(got->first, expected->first) << "trial " << trial;
      EXPECT_EQ(got->second, expected->second) << "trial " << trial;
    }
  }
  EXPECT_GT(with_hits, 30);
}

TEST(Geometry, PolylineProjectionAndBearing) {
  EXPECT_NEAR(BearingDeg({0, 0}, {0, 1}), 0.0, 1e-12);
  EXPECT_NEAR(BearingDeg({0, 0}, {1, 0}), 90.0, 1e-12);
  EXPECT_NEAR(BearingDeg({0, 0}, {0, -1}), 180.0, 1e-12);
  EXPECT_NEAR(BearingDeg({0, 0}, {-1, 0}), 270.0, 1e-12);
  const std::vector<Point2> line = {{0, 0}, {10, 0}, {10, 10}};
  auto p = ProjectOnPolyline({4, 3}, line);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->segment, 0u);
  EXPECT_NEAR(p->distance_m, 3.0, 1e-12);
  EXPECT_NEAR(p->bearing_deg, 90.0, 1e-12);
  EXPECT_LT(p->signed_offset_m, 0.0);  // north of an eastbound line: left
  p = ProjectOnPolyline({12, 6}, line);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->segment, 1u);
  EXPECT_NEAR(p->signed_offset_m, 2.0, 1e-12);  // east of a northbound line: right
}

TEST(StartHeading, RightHandTraffic) {
  // Door on the right walking along the corridor bearing: keep walking that way.
  EXPECT_DOUBLE_EQ(StartHeadingDeg(90.0, DoorSide::kRight, Traffic::kRightHand), 90.0);
  // Door on the left: turn round so that it is on the right.
  EXPECT_DOUBLE_EQ(StartHeadingDeg(90.0, DoorSide::kLeft, Traffic::kRightHand), 270.0);
  EXPECT_DOUBLE_EQ(StartHeadingDeg(300.0, DoorSide::kLeft, Traffic::kRightHand), 120.0);
  EXPECT_DOUBLE_EQ(StartHeadingDeg(0.0, DoorSide::kRight, Traffic::kRightHand), 0.0);
  EXPECT_DOUBLE_EQ(StartHeadingDeg(180.0, DoorSide::kLeft, Traffic::kRightHand), 0.0);
}

TEST(StartHeading, LeftHandTraffic) {
  EXPECT_DOUBLE_EQ(StartHeadingDeg(90.0, DoorSide::kLeft, Traffic::kLeftHand), 90.0);
  EXPECT_DOUBLE_EQ(StartHeadingDeg(90.0, DoorSide::kRight, Traffic::kLeftHand), 270.0);
  EXPECT_DOUBLE_EQ(StartHeadingDeg(300.0, DoorSide::kRight, Traffic::kLeftHand), 120.0);
}

TEST(StartHeading, DoorSideFromCorridorAgreesWithTheRule) {
  const std::vector<Point2> corridor = {{0, 0}, {20, 0}};  // eastbound centre line
  const auto north = DoorSideFromCorridor({5, 2}, corridor);
  ASSERT_TRUE(north);
  EXPECT_NEAR(north->corridor_bearing_deg, 90.0, 1e-12);
  EXPECT_EQ(north->side, DoorSide::kLeft);
  EXPECT_NEAR(north->distance_m, 2.0, 1e-12);
  // A walker keeping the north door on their right walks west.
  EXPECT_DOUBLE_EQ(StartHeadingDeg(north->corridor_bearing_deg, north->side, Traffic::kRightHand),
                   270.0);
  const auto south = DoorSideFromCorridor({5, -2}, corridor);
  ASSERT_TRUE(south);
  EXPECT_EQ(south->side, DoorSide::kRight);
  EXPECT_FALSE(DoorSideFromCorridor({5, 0}, corridor));  // on the centre line
}

TEST(StartPose, FromMapDoorIncludingTrafficOverride) {
  Map m = ValidMap();
  auto map = IndoorMap::Create(m);
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const Building* b = map->FindBuilding("museum");
  ASSERT_NE(b, nullptr);
  const Door* d = IndoorMap::FindDoor(*b, "d012");
  ASSERT_NE(d, nullptr);
  StartPose p = map->StartPoseAt(*b, *d);
  EXPECT_EQ(p.level, 0);
  EXPECT_DOUBLE_EQ(p.heading_deg, 270.0);  // left-side door, right-hand traffic
  EXPECT_DOUBLE_EQ(p.elevation_m, 0.0);
  const geo::Enu back = map->FrameOf(*b).ToEnu(p.geodetic);
  EXPECT_NEAR(back.east_m, 4.0, 1e-6);
  EXPECT_NEAR(back.north_m, 7.0, 1e-6);
  EXPECT_NEAR(p.geodetic.alt_m, 320.0, 1e-3);

  m.traffic = Traffic::kLeftHand;  // the whole map
  map = IndoorMap::Create(m);
  ASSERT_TRUE(map.ok());
  b = map->FindBuilding("museum");
  EXPECT_DOUBLE_EQ(map->StartPoseAt(*b, b->doors[0]).heading_deg, 90.0);
  m.buildings[0].traffic = Traffic::kRightHand;  // building override
  map = IndoorMap::Create(m);
  ASSERT_TRUE(map.ok());
  b = map->FindBuilding("museum");
  EXPECT_DOUBLE_EQ(map->StartPoseAt(*b, b->doors[0]).heading_deg, 270.0);
}

TEST(Validation, ValidMapPasses) {
  EXPECT_TRUE(ValidationErrors(ValidMap()).empty());
  EXPECT_TRUE(ValidateMap(ValidMap()).ok());
  Map closed = ValidMap();
  closed.buildings[0].rooms[1].polygon.push_back(closed.buildings[0].rooms[1].polygon.front());
  EXPECT_TRUE(ValidateMap(closed).ok()) << ValidateMap(closed).ToString();
  EXPECT_TRUE(ValidateMap(Map{}).ok());
}

TEST(Validation, NamesElementAndField) {
  struct Case {
    const char* name;
    void (*mutate)(Map&);
    const char* expected;
  };
  const Case cases[] = {
      {"empty door text", [](Map& m) { m.buildings[0].doors[0].text = "  "; },
       "building \"museum\": doors[0] (id \"d012\"): text is empty"},
      {"door text without digits or letters", [](Map& m) { m.buildings[0].doors[0].text = "--"; },
       "doors[0] (id \"d012\"): text \"--\" has no letters or digits"},
      {"two-point polygon",
       [](Map& m) {
         m.buildings[0].rooms[1].polygon = {{0, 0}, {1, 1}};
       },
       "building \"museum\": rooms[1] (id \"r012\"): polygon has 2 distinct vertices (need >= 3)"},
      {"self-intersecting polygon",
       [](Map& m) {
         m.buildings[0].rooms[1].polygon = {{0, 0}, {1, 1}, {1, 0}, {0, 1}};
       },
       "rooms[1] (id \"r012\"): polygon self-intersects (edges 0 and 2)"},
      {"repeated vertex",
       [](Map& m) {
         m.buildings[0].rooms[1].polygon = {{0, 0}, {1, 0}, {1, 0}, {0, 1}};
       },
       "rooms[1] (id \"r012\"): polygon repeats vertex 1 at vertex 2"},
      {"collinear vertices",
       [](Map& m) {
         m.buildings[0].rooms[1].polygon = {{0, 0}, {1, 0}, {2, 0}};
       },
       "rooms[1] (id \"r012\"): polygon self-intersects (edges 0 and 2)"},
      {"unknown door level", [](Map& m) { m.buildings[0].doors[0].level = 7; },
       "doors[0] (id \"d012\"): level 7 is not a level of the building"},
      {"unknown room level", [](Map& m) { m.buildings[0].rooms[0].level = -3; },
       "rooms[0] (id \"hall\"): level -3 is not a level of the building"},
      {"bearing 360", [](Map& m) { m.buildings[0].doors[0].corridor_bearing_deg = 360.0; },
       "doors[0] (id \"d012\"): corridor_bearing_deg 360 is outside [0, 360)"},
      {"negative bearing", [](Map& m) { m.buildings[0].doors[0].corridor_bearing_deg = -90.0; },
       "corridor_bearing_deg -90 is outside [0, 360)"},
      {"NaN bearing",
       [](Map& m) {
         m.buildings[0].doors[0].corridor_bearing_deg = std::numeric_limits<double>::quiet_NaN();
       },
       "doors[0] (id \"d012\"): corridor_bearing_deg is NaN"},
      {"NaN door position",
       [](Map& m) {
         m.buildings[0].doors[0].position.east_m = std::numeric_limits<double>::quiet_NaN();
       },
       "doors[0] (id \"d012\"): position.east_m is NaN"},
      {"NaN polygon vertex",
       [](Map& m) {
         m.buildings[0].rooms[1].polygon[2].north_m = std::numeric_limits<double>::infinity();
       },
       "rooms[1] (id \"r012\"): polygon[2].north_m is inf"},
      {"duplicate door id", [](Map& m) { m.buildings[0].doors.push_back(m.buildings[0].doors[0]); },
       "building \"museum\": doors[1] (id \"d012\"): duplicate id (also doors[0])"},
      {"duplicate room id", [](Map& m) { m.buildings[0].rooms[2].id = "hall"; },
       "rooms[2] (id \"hall\"): duplicate id (also rooms[0])"},
      {"empty door id", [](Map& m) { m.buildings[0].doors[0].id = ""; },
       "building \"museum\": doors[0]: id is empty"},
      {"empty room number", [](Map& m) { m.buildings[0].rooms[0].number = ""; },
       "rooms[0] (id \"hall\"): number is empty"},
      {"duplicate level",
       [](Map& m) {
         m.buildings[0].levels.push_back({0, "EG2", {}, {}});
       },
       "levels[3] (index 0): duplicate index (also levels[1])"},
      {"bad level height", [](Map& m) { m.buildings[0].levels[0].height_m = -1.0; },
       "levels[0] (index -1): height_m -1 must be > 0"},
      {"elevations not increasing", [](Map& m) { m.buildings[0].levels[2].elevation_m = -1.0; },
       "building \"museum\": level 1 elevation -1 m is not above level 0's 0 m"},
      {"no levels",
       [](Map& m) {
         m.buildings[0].levels.clear();
         m.buildings[0].rooms.clear();
         m.buildings[0].doors.clear();
         m.buildings[0].corridors.clear();
       },
       "building \"museum\": has no levels"},
      {"latitude out of range", [](Map& m) { m.buildings[0].origin.lat_deg = 91.0; },
       "building \"museum\": origin.lat_deg 91 is outside [-90, 90]"},
      {"NaN origin",
       [](Map& m) { m.buildings[0].origin.lon_deg = std::numeric_limits<double>::quiet_NaN(); },
       "building \"museum\": origin.lon_deg is NaN"},
      {"short corridor", [](Map& m) { m.buildings[0].corridors[0].polyline.resize(1); },
       "corridors[0] (id \"c0\"): polyline has 1 vertices (need >= 2)"},
      {"duplicate building", [](Map& m) { m.buildings.push_back(m.buildings[0]); },
       "buildings[1] (id \"museum\"): duplicate id (also buildings[0])"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Map m = ValidMap();
    c.mutate(m);
    const std::string e = OnlyError(m);
    EXPECT_NE(e.find(c.expected), std::string::npos) << "got: " << e;
    const Status s = ValidateMap(m);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_FALSE(IndoorMap::Create(m).ok());
  }
}

TEST(Validation, ReportsEveryProblem) {
  Map m = ValidMap();
  m.buildings[0].doors[0].text = "";
  m.buildings[0].doors[0].level = 9;
  m.buildings[0].rooms[1].polygon.resize(2);
  const auto errors = ValidationErrors(m);
  EXPECT_EQ(errors.size(), 3u);
  const Status s = ValidateMap(m);
  EXPECT_NE(s.message().find("(and 2 more)"), std::string::npos) << s.message();
}

TEST(Levels, ElevationsAndFloorNumbers) {
  const Building b = Valid();  // UG height 3.5, EG at 0 height 4.5, OG1
  auto e = LevelElevations(b, 4.0);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  ASSERT_EQ(e->size(), 3u);
  EXPECT_EQ((*e)[0].level, -1);
  EXPECT_DOUBLE_EQ((*e)[0].elevation_m, -3.5);
  EXPECT_DOUBLE_EQ((*e)[1].elevation_m, 0.0);
  EXPECT_DOUBLE_EQ((*e)[2].elevation_m, 4.5);

  Building plain;
  plain.levels = {{2, "", {}, {}}, {-2, "", {}, {}}, {0, "", {}, {}}, {1, "", {}, 5.0}};
  e = LevelElevations(plain, 4.0);
  ASSERT_TRUE(e.ok());
  ASSERT_EQ(e->size(), 4u);
  EXPECT_EQ((*e)[0].level, -2);
  EXPECT_DOUBLE_EQ((*e)[0].elevation_m, -4.0);  // gap: one default storey below the ground
  EXPECT_DOUBLE_EQ((*e)[1].elevation_m, 0.0);
  EXPECT_DOUBLE_EQ((*e)[2].elevation_m, 4.0);
  EXPECT_DOUBLE_EQ((*e)[3].elevation_m, 9.0);

  Building upper;  // no ground floor, no elevations
  upper.levels = {{3, "", {}, {}}, {4, "", {}, 3.0}, {5, "", {}, {}}};
  e = LevelElevations(upper, 3.5);
  ASSERT_TRUE(e.ok());
  EXPECT_DOUBLE_EQ((*e)[0].elevation_m, 10.5);
  EXPECT_DOUBLE_EQ((*e)[2].elevation_m, 17.0);

  EXPECT_EQ(FloorNumber(0, FloorNumbering::kGroundIsZero), 0);
  EXPECT_EQ(FloorNumber(-2, FloorNumbering::kGroundIsZero), -2);
  EXPECT_EQ(FloorNumber(0, FloorNumbering::kGroundIsOne), 1);
  EXPECT_EQ(FloorNumber(4, FloorNumbering::kGroundIsOne), 5);
  EXPECT_EQ(FloorNumber(-1, FloorNumbering::kGroundIsOne), -1);
  for (int i = -3; i <= 6; ++i) {
    for (auto n : {FloorNumbering::kGroundIsZero, FloorNumbering::kGroundIsOne}) {
      EXPECT_EQ(LevelIndexForFloorNumber(FloorNumber(i, n), n), i);
    }
  }
  EXPECT_FALSE(LevelIndexForFloorNumber(0, FloorNumbering::kGroundIsOne).has_value());
}

TEST(Locate, RoomAndLevel) {
  auto map = IndoorMap::Create(ValidMap());
  ASSERT_TRUE(map.ok()) << map.status().ToString();
  const Building& b = *map->FindBuilding("museum");
  // Nested rooms: the smallest wins.
  const Room* r = map->RoomAt(b, 0, {4, 4});
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->id, "r012");
  r = map->RoomAt(b, 0, {15, 5});
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->id, "hall");
  EXPECT_EQ(map->RoomAt(b, 0, {15, 15}), nullptr);
  r = map->RoomAt(b, 1, {15, 15});
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->id, "r112");
  EXPECT_EQ(map->RoomAt(b, -1, {4, 4}), nullptr);

  EXPECT_EQ(map->LevelAtElevation(b, 0.0), 0);
  EXPECT_EQ(map->LevelAtElevation(b, 1.5), 0);
  EXPECT_EQ(map->LevelAtElevation(b, -0.3), 0);  // tolerance under a floor
  EXPECT_EQ(map->LevelAtElevation(b, -2.0), -1);
  EXPECT_EQ(map->LevelAtElevation(b, 6.0), 1);
  EXPECT_FALSE(map->LevelAtElevation(b, -10.0).has_value());
  EXPECT_FALSE(map->LevelAtElevation(b, 30.0).has_value());

  const geo::LocalFrame& frame = map->FrameOf(b);
  const geo::Geodetic in_cabinet = frame.ToGeodetic({4.0, 4.0, 1.2});
  auto where = map->Locate(in_cabinet);
  ASSERT_TRUE(where.has_value());
  EXPECT_EQ(where->building->id, "museum");
  EXPECT_EQ(where->level, 0);
  ASSERT_NE(where->room, nullptr);
  EXPECT_EQ(where->room->id, "r012");
  EXPECT_NEAR(where->position.east_m, 4.0, 1e-6);
  // With a level given, the altitude is ignored.
  where = map->Locate(in_cabinet, 1);
  ASSERT_TRUE(where.has_value());
  EXPECT_EQ(where->room->id, "r112");
  EXPECT_FALSE(map->Locate(frame.ToGeodetic({15.0, 15.0, 1.0})).has_value());
  EXPECT_FALSE(map->Locate(frame.ToGeodetic({500.0, 0.0, 1.0})).has_value());
}

}  // namespace
}  // namespace seamnav::core::map

namespace seamnav::core::map {
namespace {

// A map built on a base (a tenant's map on the shared one) shares the base
// buildings' walkable grids and derives its own buildings' grids.
TEST(IndoorMapBase, TheBaseBuildingsGridsAreSharedAndTheOthersBuilt) {
  Building shared = Valid();
  shared.floor_plans.push_back({0, {Rect(-1, -1, 21, 21)}, {}, std::nullopt});
  Building own = Valid();
  own.id = "annex";
  own.floor_plans.push_back({0, {Rect(-1, -1, 21, 21)}, {}, std::nullopt});
  Map base_map;
  base_map.buildings = {shared};
  auto base = IndoorMap::Create(base_map);
  ASSERT_TRUE(base.ok()) << base.status().message();
  Map tenant_map;
  tenant_map.buildings = {shared, own};
  auto tenant = IndoorMap::Create(tenant_map, &*base);
  ASSERT_TRUE(tenant.ok()) << tenant.status().message();
  const auto base_grid = base->WalkableOf(base->map().buildings[0], 0);
  ASSERT_NE(base_grid, nullptr);
  EXPECT_EQ(tenant->WalkableOf(tenant->map().buildings[0], 0), base_grid);
  const auto own_grid = tenant->WalkableOf(tenant->map().buildings[1], 0);
  ASSERT_NE(own_grid, nullptr);
  EXPECT_NE(own_grid, base_grid);
  // Without a base, or where the ids differ, the grid is derived anew.
  auto alone = IndoorMap::Create(tenant_map);
  ASSERT_TRUE(alone.ok());
  EXPECT_NE(alone->WalkableOf(alone->map().buildings[0], 0), base_grid);
  Map swapped;
  swapped.buildings = {own, shared};
  auto other = IndoorMap::Create(swapped, &*base);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->WalkableOf(other->map().buildings[0], 0), base_grid);
  EXPECT_NE(other->WalkableOf(other->map().buildings[1], 0), base_grid);
}

}  // namespace
}  // namespace seamnav::core::map
