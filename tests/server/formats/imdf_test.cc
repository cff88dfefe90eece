// IMDF venues (mapformats/imdf.h): the files a venue's archive or folder
// holds, made here from metres around an origin.
#include "mapformats/imdf.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"
#include "core/map/indoor_map.h"
#include "core/map/walkable.h"
#include "mapformats/zip_archive.h"
#include "tests/util/imdf_venue.h"
#include "tests/util/zip_writer.h"

namespace seamnav::formats {
namespace {

using seamnav::testing::imdf::Box;
using seamnav::testing::imdf::Collection;
using seamnav::testing::imdf::Feature;
using seamnav::testing::imdf::kFrame;
using seamnav::testing::imdf::Pos;
using seamnav::testing::imdf::Venue;

TEST(Imdf, AVenueBecomesABuildingWithLevelsRoomsDoorsAndAFloorPlan) {
  auto doc = ParseImdf(Venue());
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  ASSERT_EQ(doc->map.buildings.size(), 1u);
  const auto& b = doc->map.buildings[0];
  EXPECT_EQ(b.id, "b1");
  EXPECT_EQ(b.name, "Main hall");
  EXPECT_NEAR(b.origin.lat_deg, 52.5 + 10 / 6.371e6 * 180 / M_PI, 1e-6);
  ASSERT_EQ(b.levels.size(), 2u);
  EXPECT_EQ(b.levels[0].index, 0);
  EXPECT_EQ(b.levels[0].name, "EG");
  EXPECT_EQ(b.levels[1].name, "Upper");
  // Room 101 and the stairwell are rooms; the walkway and the column are not.
  ASSERT_EQ(b.rooms.size(), 2u);
  EXPECT_EQ(b.rooms[0].number, "Room 101");
  EXPECT_EQ(b.rooms[1].number, "stairs");
  // The door on Room 101's south wall, at the opening's middle, named by the
  // room; the opening in the open walkway is no door.
  ASSERT_EQ(b.doors.size(), 1u);
  EXPECT_EQ(doc->openings, 1u);
  EXPECT_EQ(doc->skipped_openings, 1u);
  const auto& d = b.doors[0];
  EXPECT_EQ(d.text, "Room 101");
  EXPECT_EQ(d.id, "o1");
  EXPECT_EQ(d.level, 0);
  const core::geo::LocalFrame frame(b.origin);
  const auto door_at = frame.ToEnu(kFrame.ToGeodetic({5, 12, 0}));
  EXPECT_NEAR(d.position.east_m, door_at.east_m, 1e-3);
  EXPECT_NEAR(d.position.north_m, door_at.north_m, 1e-3);
  // Walking east along the opening, the room (north) is on the left.
  EXPECT_NEAR(d.corridor_bearing_deg, 90.0, 0.01);
  EXPECT_EQ(d.side, core::map::DoorSide::kLeft);
  // Both levels have plans; the ground floor's obstacles are the column and the desk.
  ASSERT_EQ(b.floor_plans.size(), 2u);
  EXPECT_EQ(b.floor_plans[0].outlines.size(), 1u);
  EXPECT_EQ(b.floor_plans[0].obstacles.size(), 2u);
  EXPECT_EQ(b.floor_plans[1].obstacles.size(), 0u);
  EXPECT_EQ(doc->units, 4u);
  EXPECT_EQ(doc->fixtures, 1u);
  EXPECT_EQ(doc->skipped_files, (std::vector<std::string>{"manifest.json", "amenity.geojson"}));

  // As a map: the door is found by its number, and the walls hold.
  auto indoor = core::map::IndoorMap::Create(doc->map);
  ASSERT_TRUE(indoor.ok()) << indoor.status().ToString();
  core::map::DoorQuery q;
  q.text = "101";
  auto found = indoor->FindDoors(q);
  ASSERT_TRUE(found.ok() && !found->empty());
  EXPECT_EQ((*found)[0].door->id, "o1");
  const auto grid = indoor->WalkableOf(indoor->map().buildings[0], 0);
  ASSERT_NE(grid, nullptr);
  auto at = [&](double e, double n) {
    const auto p = frame.ToEnu(kFrame.ToGeodetic({e, n, 0}));
    return grid->Walkable(p.east_m, p.north_m);
  };
  EXPECT_TRUE(at(10, 8));       // the walkway
  EXPECT_FALSE(at(20.5, 5.5));  // the column
  EXPECT_FALSE(at(26, 2.5));    // the desk
  EXPECT_TRUE(at(5, 16));       // inside Room 101
  EXPECT_FALSE(at(50, 8));      // outside the level
}

TEST(Imdf, StairsLiftsAndTheirRelationshipsAreLevelLinks) {
  // The stairwell's category makes it a link; an elevator relationship
  // makes the room it names one too (a malformed reference is skipped).
  auto files = Venue();
  files.push_back(
      {"venue/relationship.geojson",
       Collection({Feature("rel1",
                           {{"category", "elevator"},
                            {"direction", "undirected"},
                            {"origin", {{"id", "u101"}, {"feature_type", "unit"}}},
                            {"intermediary", seamnav::testing::imdf::Json::array(
                                                 {{{"id", 5}, {"feature_type", 3}}})},
                            {"destination", {{"id", "nowhere"}, {"feature_type", "unit"}}}},
                           nullptr),
                   Feature("rel2",
                           {{"category", "traversal"},
                            {"origin", {{"id", "uwalk"}, {"feature_type", "unit"}}}},
                           nullptr),
                   Feature("rel3",
                           {{"category", "escalator"},
                            {"origin", {{"id", "ustairs"}, {"feature_type", "unit"}}}},
                           nullptr)})});
  auto doc = ParseImdf(files);
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  const auto& rooms = doc->map.buildings[0].rooms;
  ASSERT_EQ(rooms.size(), 2u);
  EXPECT_EQ(rooms[0].use, core::map::RoomUse::kLift);    // Room 101, by the relationship
  EXPECT_EQ(rooms[1].use, core::map::RoomUse::kStairs);  // its own category first
  EXPECT_EQ(ParseImdf(Venue())->map.buildings[0].rooms[0].use, core::map::RoomUse::kRoom);
}

TEST(Imdf, WithoutBuildingsTheVenueIsTheBuilding) {
  auto files = Venue();
  files.erase(files.begin() + 1);  // building.geojson
  auto doc = ParseImdf(files);
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  ASSERT_EQ(doc->map.buildings.size(), 1u);
  EXPECT_EQ(doc->map.buildings[0].id, "v1");
  EXPECT_EQ(doc->map.buildings[0].name, "Test Mall");
}

TEST(Imdf, ErrorsNameTheFileTheFeatureAndTheProblem) {
  auto files = Venue();
  files.erase(files.begin() + 2);  // level.geojson
  EXPECT_EQ(ParseImdf(files).status().message(), "IMDF: no level.geojson");

  files = Venue();
  files[4].content =
      Collection({Feature("o9", {{"level_id", "nowhere"}},
                          {{"type", "LineString"}, {"coordinates", {Pos(0, 0), Pos(1, 0)}}})});
  EXPECT_EQ(ParseImdf(files).status().message(),
            "opening.geojson features[0] (id o9): properties.level_id names no level of "
            "level.geojson");

  files = Venue();
  files[2].content =
      Collection({Feature("l0", {{"ordinal", 0.5}, {"building_ids", {"b1"}}}, Box(0, 0, 1, 1))});
  EXPECT_EQ(ParseImdf(files).status().message(),
            "level.geojson features[0] (id l0): properties.ordinal must be an integer in [-100, "
            "200]");

  files = Venue();
  files[3].content = "{\"type\": \"FeatureCollection\", \"features\": [";
  EXPECT_NE(ParseImdf(files).status().message().find("unit.geojson is not valid JSON"),
            std::string::npos);

  files = Venue();
  files.push_back(files[3]);
  EXPECT_EQ(ParseImdf(files).status().message(), "IMDF: two unit.geojson files");
}

// IMDF archives: stored and deflated entries come back exactly, folders are
// skipped; broken, bombed or unsupported archives are refused by entry.
TEST(ZipArchive, EntriesComeBackAndBrokenArchivesAreRefusedByEntry) {
  using seamnav::testing::MakeZip;
  using seamnav::testing::ZipWriterEntry;
  const std::string big(200'000, 'x');
  std::vector<ZipWriterEntry> good = {{"venue/", "", false},
                                      {"venue/level.geojson", Venue()[2].content, true},
                                      {"venue/unit.geojson", Venue()[3].content, false},
                                      {"venue/empty.geojson", "", true},
                                      {"venue/big.txt", big, true}};
  auto entries = ReadZip(MakeZip(good));
  ASSERT_TRUE(entries.ok()) << entries.status().ToString();
  ASSERT_EQ(entries->size(), 4u);
  EXPECT_EQ((*entries)[0].name, "venue/level.geojson");
  EXPECT_EQ((*entries)[0].content, Venue()[2].content);
  EXPECT_EQ((*entries)[1].content, Venue()[3].content);
  EXPECT_EQ((*entries)[2].content, "");
  EXPECT_EQ((*entries)[3].content, big);
  EXPECT_TRUE(LooksLikeZip(MakeZip(good)));
  EXPECT_FALSE(LooksLikeZip("{\"type\": \"FeatureCollection\"}"));

  auto refused = [](std::vector<ZipWriterEntry> e, const ZipLimits& limits = {}) {
    return ReadZip(MakeZip(e), limits).status().message();
  };
  EXPECT_EQ(refused({{"a.geojson", "abc", true, /*bad_crc=*/true}}),
            "zip: entry 0 (a.geojson): CRC-32 mismatch");
  // Declared 1,000 bytes but inflating to 200,000: stopped at the declared size.
  EXPECT_EQ(refused({{"bomb.geojson", big, true, false, 1000}}),
            "zip: entry 0 (bomb.geojson): the deflated data does not inflate to 1000 bytes");
  EXPECT_EQ(refused({{"a.geojson", "abc", false, false, 0, 12}}),
            "zip: entry 0 (a.geojson): compression method 12 is not supported (stored or "
            "deflated only)");
  EXPECT_EQ(refused({{"a.geojson", "abc", false, false, 0, 0xffff, true}}),
            "zip: entry 0 (a.geojson): encrypted entries are not supported");
  ZipLimits small;
  small.max_file_bytes = 100'000;
  EXPECT_EQ(refused({{"big.txt", big}}, small),
            "zip: entry 0 (big.txt): 200000 bytes uncompressed (limit 100000)");
  small.max_files = 1;
  EXPECT_EQ(refused({{"a", "1"}, {"b", "2"}}, small), "zip: 2 entries (limit 1)");
  const std::string zip = MakeZip(good);
  EXPECT_EQ(ReadZip(zip.substr(0, zip.size() / 2)).status().message(),
            "zip: no end of central directory (not a ZIP archive)");
  EXPECT_EQ(ReadZip("PK").status().message(), "zip: not a ZIP archive (2 bytes)");
  // The venue from its archive parses as from its files.
  std::vector<ZipWriterEntry> venue;
  for (const auto& f : Venue()) venue.push_back({f.name, f.content, true});
  auto unpacked = ReadZip(MakeZip(venue));
  ASSERT_TRUE(unpacked.ok());
  std::vector<ImdfFile> files;
  for (auto& e : *unpacked) files.push_back({e.name, e.content});
  auto doc = ParseImdf(files);
  ASSERT_TRUE(doc.ok()) << doc.status().ToString();
  EXPECT_EQ(doc->map.buildings[0].doors.size(), 1u);
}

}  // namespace
}  // namespace seamnav::formats
