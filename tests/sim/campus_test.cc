#include "client/sim/campus.h"

#include <cmath>
#include <set>
#include <string>

#include <gtest/gtest.h>

namespace seamnav::sim {
namespace {

TEST(SimPolygon, ContainsAndDistance) {
  const Polygon r = Rectangle(0.0, 0.0, 10.0, 4.0);
  EXPECT_TRUE(PolygonContains(r, Vec2(5.0, 2.0)));
  EXPECT_FALSE(PolygonContains(r, Vec2(11.0, 2.0)));
  EXPECT_DOUBLE_EQ(PolygonDistanceM(r, Vec2(5.0, 2.0)), 0.0);
  EXPECT_DOUBLE_EQ(PolygonDistanceM(r, Vec2(13.0, 2.0)), 3.0);
  EXPECT_NEAR(PolygonDistanceM(r, Vec2(13.0, 8.0)), 5.0, 1e-12);
  EXPECT_DOUBLE_EQ(BearingDeg(Vec2(1.0, 0.0)), 90.0);
  EXPECT_DOUBLE_EQ(BearingDeg(Vec2(0.0, -1.0)), 180.0);
  EXPECT_DOUBLE_EQ(BearingDeg(Vec2(-1.0, 0.0)), 270.0);
}

TEST(SimCampus, OriginAndBuildings) {
  const Campus c = DemoCampus();
  EXPECT_NEAR(c.origin.lat_deg, 32.0263, 1e-9);
  EXPECT_NEAR(c.origin.lon_deg, 118.7847, 1e-9);
  EXPECT_DOUBLE_EQ(c.floor_height_m, 4.0);
  const CampusBuilding* a = c.FindBuilding("Building A");
  ASSERT_NE(a, nullptr);
  ASSERT_EQ(a->levels.size(), 2u);
  EXPECT_DOUBLE_EQ(a->levels[1].height_m, 4.0);
  ASSERT_NE(c.FindBuilding("Wing B"), nullptr);
  ASSERT_EQ(a->connectors.size(), 2u);
  for (const VerticalConnector& v : a->connectors) EXPECT_EQ(v.levels, (std::vector<int>{0, 1}));
}

TEST(SimCampus, RoomsAndDoorsOnBothFloors) {
  const Campus c = DemoCampus();
  const CampusBuilding& a = *c.FindBuilding("Building A");
  for (const Level& level : a.levels) {
    ASSERT_EQ(level.rooms.size(), 20u);
    std::set<std::string> numbers;
    for (const Room& room : level.rooms) {
      numbers.insert(room.number);
      const int n = std::stoi(room.number);
      EXPECT_EQ(n / 100, level.index + 1);
      // Its door exists, lies on the room's corridor wall, and is on the
      // walker's right (odd numbers, south wall) or left (even, north wall)
      // when walking along the corridor's bearing (east).
      const Door* d = c.FindDoor(room.number, level.index);
      ASSERT_NE(d, nullptr) << room.number;
      EXPECT_EQ(d->room, room.number);
      EXPECT_EQ(d->kind, DoorKind::kRoom);
      EXPECT_DOUBLE_EQ(d->corridor_bearing_deg, 90.0);
      EXPECT_LT(PolygonDistanceM(room.outline, d->position), 1e-9);
      EXPECT_EQ(d->side, n % 2 == 1 ? DoorSide::kRight : DoorSide::kLeft) << room.number;
      EXPECT_NEAR(d->position.y(), n % 2 == 1 ? 10.75 : 13.25, 1e-12);
    }
    EXPECT_EQ(numbers.size(), 20u);
    EXPECT_EQ(*numbers.begin(), std::to_string(100 * (level.index + 1) + 1));
    EXPECT_EQ(*numbers.rbegin(), std::to_string(100 * (level.index + 1) + 20));
    ASSERT_EQ(level.corridors.size(), 2u);
    EXPECT_NEAR(level.corridors[0].length_m(), 88.0, 1e-12);
    EXPECT_DOUBLE_EQ(level.corridors[0].bearing_deg(), 90.0);
    EXPECT_DOUBLE_EQ(level.corridors[1].bearing_deg(), 0.0);
    EXPECT_NE(c.FindDoor("Stairs A", level.index), nullptr);
    EXPECT_NE(c.FindDoor("Lift A", level.index), nullptr);
  }
  // Two entrances and the passage door, ground floor only.
  const Door* s = c.FindDoor("South Entrance");
  const Door* e = c.FindDoor("East Entrance");
  const Door* p = c.FindDoor("Passage");
  ASSERT_TRUE(s && e && p);
  EXPECT_EQ(s->kind, DoorKind::kEntrance);
  EXPECT_EQ(e->kind, DoorKind::kEntrance);
  EXPECT_EQ(p->kind, DoorKind::kPassage);
  EXPECT_EQ(s->level, 0);
  EXPECT_EQ(c.FindDoor("South Entrance", 1), nullptr);
}

TEST(SimCampus, EnvironmentClasses) {
  const Campus c = DemoCampus();
  EXPECT_EQ(c.EnvironmentAt(Vec2(-90.0, 0.0)), EnvironmentClass::kOpen);  // the field
  EXPECT_EQ(c.EnvironmentAt(Vec2(-30.0, 0.0)), EnvironmentClass::kOpen);  // loop
  EXPECT_EQ(c.EnvironmentAt(Vec2(30.0, -5.0)), EnvironmentClass::kNearBuilding);
  EXPECT_EQ(c.EnvironmentAt(Vec2(30.0, 12.0)), EnvironmentClass::kIndoor);    // corridor
  EXPECT_EQ(c.EnvironmentAt(Vec2(48.0, 40.0)), EnvironmentClass::kSemiOpen);  // passage
  EXPECT_EQ(c.EnvironmentAt(Vec2(70.0, 46.0)), EnvironmentClass::kIndoor);    // Wing B
  EXPECT_EQ(c.ZoneAt(Vec2(48.0, 2.0)).name, "A south entrance hall");
  EXPECT_EQ(c.ZoneAt(Vec2(30.0, 12.0)).name, "Building A");
  // Deep indoors there is no sky; in the entrance hall a little.
  EXPECT_LT(c.ZoneAt(Vec2(30.0, 12.0)).sky.max_elevation_deg, 0.0);
  EXPECT_GT(c.ZoneAt(Vec2(48.0, 2.0)).sky.max_elevation_deg, 0.0);
  // Light: shade on the north side of a building, less in the passage.
  EXPECT_LT(c.ZoneAt(Vec2(30.0, 28.0)).daylight_factor, c.ZoneAt(Vec2(30.0, -5.0)).daylight_factor);
  // The passage under its roof: daylight from the open sides and roof lamps,
  // below the paper's 500 lux outdoor threshold under a 10000 lux sky.
  const Zone& passage = c.ZoneAt(Vec2(48.0, 40.0));
  EXPECT_LT(passage.daylight_factor, c.ZoneAt(Vec2(30.0, 28.0)).daylight_factor);
  EXPECT_LT(10000.0 * passage.daylight_factor + passage.artificial_lux, 500.0);
  EXPECT_GT(10000.0 * passage.daylight_factor + passage.artificial_lux, 150.0);
}

TEST(SimCampus, PlaygroundLoopIs400m) {
  const Campus c = DemoCampus();
  ASSERT_FALSE(c.paths.empty());
  const OutdoorPath& loop = c.paths[0];
  ASSERT_TRUE(loop.closed);
  double length = 0.0;
  for (size_t i = 0; i < loop.points.size(); ++i) {
    length += (loop.points[(i + 1) % loop.points.size()] - loop.points[i]).norm();
  }
  EXPECT_DOUBLE_EQ(length, 400.0);
}

TEST(SimCampus, MagneticSourcesAreUnitDipoles) {
  const Campus c = DemoCampus();
  ASSERT_GT(c.magnetic_sources.size(), 40u);
  for (const MagneticSource& s : c.magnetic_sources) {
    EXPECT_NEAR(s.moment_direction.norm(), 1.0, 1e-12);
    EXPECT_GT(s.strength_uT, 0.0);
  }
  // Campus data is fixed: two calls give the same directions.
  EXPECT_EQ(DemoCampus().magnetic_sources[3].moment_direction,
            c.magnetic_sources[3].moment_direction);
}

}  // namespace
}  // namespace seamnav::sim
