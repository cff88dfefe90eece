// maps/demo_campus.geojson: parses, validates, equals the conversion of the
// simulator's DemoCampus() (so the two cannot drift apart), and answers the
// door lookups and start poses the simulator's routes assume.
#include "client/sim/demo_map.h"

#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "client/sim/campus.h"
#include "core/map/indoor_map.h"
#include "core/map/start_pose.h"
#include "mapformats/map_geojson.h"
#include "tests/server/formats/map_compare.h"

namespace seamnav::formats {
namespace {

using core::map::DoorQuery;
using core::map::DoorSide;
using core::map::IndoorMap;

constexpr const char* kRegenerate =
    "maps/demo_campus.geojson is out of date with client/sim/campus.cc; regenerate it with "
    "`ninja -C build formats_write_demo_map && build/tests/formats_write_demo_map > "
    "maps/demo_campus.geojson`";

core::map::DoorQuery Query(std::string text, std::optional<int> level = std::nullopt) {
  core::map::DoorQuery q;
  q.text = std::move(text);
  q.level = level;
  return q;
}

std::string DemoFile() {
  std::ifstream in(std::string(SEAMNAV_SOURCE_DIR) + "/maps/demo_campus.geojson", std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class DemoCampusMap : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto parsed = ParseMapGeoJson(DemoFile());
    ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
    auto map = IndoorMap::Create(*parsed);
    ASSERT_TRUE(map.ok()) << map.status().ToString();
    map_ = new IndoorMap(std::move(*map));
  }
  static void TearDownTestSuite() {
    delete map_;
    map_ = nullptr;
  }
  void SetUp() override { ASSERT_NE(map_, nullptr); }

  static const core::map::Building& A() { return *map_->FindBuilding("building-a"); }

  static IndoorMap* map_;
};
IndoorMap* DemoCampusMap::map_ = nullptr;

TEST_F(DemoCampusMap, EqualsTheSimulatorsCampus) {
  const core::map::Map expected = CampusToMap(sim::DemoCampus());
  ASSERT_TRUE(core::map::ValidateMap(expected).ok());
  EXPECT_EQ(testing::MapDifference(map_->map(), expected, 1e-6), "") << kRegenerate;
}

TEST_F(DemoCampusMap, HasTheDocumentedContents) {
  const auto& m = map_->map();
  ASSERT_EQ(m.buildings.size(), 2u);
  const auto& a = m.buildings[0];
  EXPECT_EQ(a.id, "building-a");
  EXPECT_EQ(a.name, "Building A");
  EXPECT_EQ(a.origin.lat_deg, 32.0263);
  EXPECT_EQ(a.origin.lon_deg, 118.7847);
  EXPECT_EQ(a.origin.alt_m, 10.0);
  ASSERT_EQ(a.levels.size(), 2u);
  EXPECT_EQ(a.levels[1].elevation_m, 4.0);
  // 40 rooms plus stairs and lift on both levels.
  EXPECT_EQ(a.rooms.size(), 44u);
  // 20 room doors + stairs + lift per level, 3 entrances on the ground floor.
  EXPECT_EQ(a.doors.size(), 47u);
  EXPECT_EQ(a.corridors.size(), 4u);
  const auto& b = m.buildings[1];
  EXPECT_EQ(b.id, "wing-b");
  EXPECT_EQ(b.rooms.size(), 8u);
  EXPECT_EQ(b.doors.size(), 9u);
  for (const char* text : {"South Entrance", "East Entrance", "Passage", "Wing B", "B08"}) {
    auto c = map_->FindDoors(Query(text));
    ASSERT_TRUE(c.ok());
    ASSERT_FALSE(c->empty()) << text;
    EXPECT_EQ(c->front().door->text, text);
  }
}

TEST_F(DemoCampusMap, FindsDoorsByText) {
  auto c = map_->FindDoors(Query("112"));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_FALSE(c->empty());
  EXPECT_EQ(c->front().building->id, "building-a");
  EXPECT_EQ(c->front().door->id, "door-L0-112");
  EXPECT_EQ(c->front().door->level, 0);
  EXPECT_EQ(c->front().score, 1.0);

  c = map_->FindDoors(Query("Room 205"));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_FALSE(c->empty());
  EXPECT_EQ(c->front().door->text, "205");
  EXPECT_EQ(c->front().door->level, 1);
  EXPECT_GE(c->front().score, core::map::kAcceptScore);
}

TEST_F(DemoCampusMap, DoorSidesFollowTheRightHandConvention) {
  // Odd numbers on the south side of the eastbound main corridor: on the
  // right, so the walker who photographed one faces east; even numbers on the
  // left, the walker faces west (section III.A.2).
  for (int n = 101; n <= 220; ++n) {
    if (n > 120 && n < 201) continue;
    const std::string text = std::to_string(n);
    auto pose = map_->StartPoseFromText(Query(text, n / 100 - 1));
    ASSERT_TRUE(pose.ok()) << text << ": " << pose.status().ToString();
    const core::map::Door* door = IndoorMap::FindDoor(A(), pose->door_id);
    ASSERT_NE(door, nullptr);
    EXPECT_EQ(door->corridor_bearing_deg, 90.0) << text;
    EXPECT_EQ(door->side, n % 2 == 1 ? DoorSide::kRight : DoorSide::kLeft) << text;
    EXPECT_EQ(pose->heading_deg, n % 2 == 1 ? 90.0 : 270.0) << text;
    EXPECT_EQ(door->position.north_m < 12.0, n % 2 == 1) << text << " is on the wrong side";
    EXPECT_EQ(pose->level, n / 100 - 1);
    EXPECT_NEAR(pose->elevation_m, 4.0 * (n / 100 - 1), 1e-9);
  }
}

TEST_F(DemoCampusMap, DoorSidesAgreeWithTheCorridorGeometry) {
  // Every door on a corridor's side gets the same bearing and side from the
  // corridor centre line as stored.
  const sim::Campus campus = sim::DemoCampus();
  for (const auto& b : map_->map().buildings) {
    for (const auto& d : b.doors) {
      const sim::Door* sd = campus.FindDoor(d.text, d.level);
      ASSERT_NE(sd, nullptr) << d.id;
      if (sd->side == sim::DoorSide::kEnd) continue;
      const core::map::Corridor* best = nullptr;
      double best_m = 1e9;
      for (const auto& c : b.corridors) {
        if (c.level != d.level) continue;
        auto p = core::map::ProjectOnPolyline(d.position, c.polyline);
        if (p && p->distance_m < best_m) best_m = p->distance_m, best = &c;
      }
      ASSERT_NE(best, nullptr) << d.id;
      auto on = core::map::DoorSideFromCorridor(d.position, best->polyline);
      ASSERT_TRUE(on.has_value()) << d.id;
      EXPECT_NEAR(on->corridor_bearing_deg, d.corridor_bearing_deg, 1e-6) << d.id;
      EXPECT_EQ(on->side, d.side) << d.id;
    }
  }
}

TEST_F(DemoCampusMap, EntrancesFaceIntoTheBuilding) {
  struct Case {
    const char* text;
    double heading_deg;
  };
  for (const Case& c : {Case{"South Entrance", 0.0}, Case{"East Entrance", 270.0},
                        Case{"Passage", 180.0}, Case{"Wing B", 90.0}}) {
    auto pose = map_->StartPoseFromText(Query(c.text));
    ASSERT_TRUE(pose.ok()) << c.text << ": " << pose.status().ToString();
    EXPECT_NEAR(pose->heading_deg, c.heading_deg, 1e-9) << c.text;
  }
  // Stairs and lift doors exist on both levels: ambiguous without a level.
  EXPECT_EQ(map_->StartPoseFromText(Query("Stairs A")).status().code(),
            core::StatusCode::kFailedPrecondition);
  auto stairs = map_->StartPoseFromText(Query("Stairs A", 1));
  ASSERT_TRUE(stairs.ok()) << stairs.status().ToString();
  EXPECT_NEAR(stairs->position.east_m, 5.5, 1e-6);
}

TEST_F(DemoCampusMap, LocatesRooms) {
  const core::geo::LocalFrame frame(A().origin);
  // Room 112: the first room east of the cross corridor, north side.
  auto where = map_->Locate(frame.ToGeodetic({53.0, 18.0, 0.5}));
  ASSERT_TRUE(where.has_value());
  ASSERT_NE(where->room, nullptr);
  EXPECT_EQ(where->room->number, "112");
  where = map_->Locate(frame.ToGeodetic({53.0, 18.0, 4.5}));
  ASSERT_TRUE(where.has_value());
  ASSERT_NE(where->room, nullptr);
  EXPECT_EQ(where->room->number, "212");
  where = map_->Locate(frame.ToGeodetic({4.0, 17.0, 0.5}));
  ASSERT_TRUE(where.has_value());
  ASSERT_NE(where->room, nullptr);
  EXPECT_EQ(where->room->number, "Lift A");
}

}  // namespace
}  // namespace seamnav::formats
