// Door-number lookup (section III.A.1): normalisation, fuzzy matching, hints,
// and the start pose that follows from the best door.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/map/door_text.h"
#include "core/map/indoor_map.h"

namespace seamnav::core::map {
namespace {

Door MakeDoor(std::string id, std::string text, int level, double east_m, double north_m,
              double bearing_deg = 90.0, DoorSide side = DoorSide::kRight) {
  Door d;
  d.id = std::move(id);
  d.text = std::move(text);
  d.level = level;
  d.position = {east_m, north_m};
  d.corridor_bearing_deg = bearing_deg;
  d.side = side;
  return d;
}

Building Cae() {
  Building b;
  b.id = "cae";
  b.name = "College of Automation Engineering";
  b.origin = {31.9400, 118.7900, 12.0};
  for (int i = -1; i <= 5; ++i) b.levels.push_back({i, "L" + std::to_string(i), {}, 3.6});
  b.doors = {
      MakeDoor("d512", "512", 5, 10.0, 5.0),
      MakeDoor("d513", "513", 5, 14.0, 9.0, 90.0, DoorSide::kLeft),
      MakeDoor("d127", "127", 1, 20.0, 5.0),
      MakeDoor("d930", "930", 3, 30.0, 5.0),
      MakeDoor("d215", "215", 2, 40.0, 5.0),
      MakeDoor("d508", "508", 5, 50.0, 5.0),
      MakeDoor("dA105", "A 1.05", 1, 60.0, 5.0),
      MakeDoor("d12g", "Raum 12", 0, 70.0, 5.0),
      MakeDoor("d12f1", "Raum 12", 1, 70.0, 5.0),
      MakeDoor("d1205", "1205", 1, 80.0, 5.0),
  };
  return b;
}

IndoorMap MakeMap(std::vector<Building> buildings) {
  Map m;
  m.buildings = std::move(buildings);
  auto map = IndoorMap::Create(std::move(m));
  EXPECT_TRUE(map.ok()) << map.status().ToString();
  return std::move(map).value();
}

std::vector<DoorCandidate> Find(const IndoorMap& map, const std::string& text,
                                std::optional<int> level = std::nullopt,
                                std::optional<std::string> building = std::nullopt) {
  DoorQuery q;
  q.text = text;
  q.level = level;
  q.building_id = std::move(building);
  auto c = map.FindDoors(q);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  return c.ok() ? *c : std::vector<DoorCandidate>{};
}

TEST(DoorText, Normalisation) {
  EXPECT_EQ(NormaliseDoorText("5-12").compact, "512");
  EXPECT_EQ(NormaliseDoorText("Room 512").compact, "512");
  EXPECT_EQ(NormaliseDoorText("  ROOM   No. 5.12 ").compact, "512");
  EXPECT_EQ(NormaliseDoorText("Rm512").compact, "512");
  EXPECT_EQ(NormaliseDoorText("Raum 0.07").compact, "007");
  EXPECT_EQ(NormaliseDoorText("Door #5/12").compact, "512");
  EXPECT_EQ(NormaliseDoorText("Nr. 12").compact, "12");
  EXPECT_EQ(NormaliseDoorText("T\xc3\x9cR 3").compact, "3");
  EXPECT_EQ(NormaliseDoorText("A 1.05").compact, "a105");
  EXPECT_EQ(NormaliseDoorText("A 1.05").digits, "105");
  EXPECT_EQ(NormaliseDoorText("A 1.05").letters, "a");
  EXPECT_EQ(NormaliseDoorText("5l2").ocr, "512");
  EXPECT_EQ(NormaliseDoorText("SO8").ocr, "508");
  EXPECT_EQ(NormaliseDoorText("  Room  512 ").folded_text, "room 512");
  // A label word alone is kept: it is the name.
  EXPECT_EQ(NormaliseDoorText("Room").compact, "room");
  EXPECT_EQ(NormaliseDoorText("--").compact, "");
}

TEST(DoorText, EditDistance) {
  EXPECT_EQ(EditDistance("512", "512"), 0);
  EXPECT_EQ(EditDistance("512", "513"), 1);
  EXPECT_EQ(EditDistance("1205", "1250"), 1);  // neighbours swapped
  EXPECT_EQ(EditDistance("512", "215"), 2);
  EXPECT_EQ(EditDistance("512", "5122"), 1);
  EXPECT_EQ(EditDistance("", "abc"), 3);
}

TEST(DoorText, ScoresFollowTheTable) {
  auto score = [](const char* q, const char* d) {
    auto m = MatchDoorText(NormaliseDoorText(q), NormaliseDoorText(d));
    return m ? m->score : 0.0;
  };
  EXPECT_DOUBLE_EQ(score("Room 512", "room  512"), 1.0);
  EXPECT_DOUBLE_EQ(score("5-12", "512"), 0.97);
  EXPECT_DOUBLE_EQ(score("5l2", "512"), 0.88);
  EXPECT_DOUBLE_EQ(score("SI2", "512"), 0.82);
  EXPECT_DOUBLE_EQ(score("512", "A512"), 0.85);
  EXPECT_DOUBLE_EQ(score("AB12", "CD12"), 0.45);    // same digits, other letters
  EXPECT_DOUBLE_EQ(score("B512", "A512"), 0.5625);  // one edit beats that: still weak
  EXPECT_DOUBLE_EQ(score("513", "512"), 0.5);
  EXPECT_DOUBLE_EQ(score("215", "512"), 0.0);
  EXPECT_DOUBLE_EQ(score("12", "13"), 0.0);  // too short for edit distance
}

// Long labels (six characters and more) tolerate two edits, never three:
// two misread characters of a long label still bring up its door as a weak
// candidate, three make it another door.
TEST(DoorText, LongLabelsAllowTwoEditsButNotThree) {
  auto match = [](const char* q, const char* d) {
    return MatchDoorText(NormaliseDoorText(q), NormaliseDoorText(d));
  };
  // Six characters, one and two substitutions: weak candidates.
  auto one = match("123456", "123459");
  ASSERT_TRUE(one.has_value());
  EXPECT_EQ(one->kind, MatchKind::kEditDistance);
  EXPECT_DOUBLE_EQ(one->score, 0.75 * (1.0 - 1.0 / 6.0));
  auto two = match("123456", "129459");
  ASSERT_TRUE(two.has_value());
  EXPECT_EQ(two->kind, MatchKind::kEditDistance);
  EXPECT_DOUBLE_EQ(two->score, 0.5);
  EXPECT_NE(two->reason.find("2 edits"), std::string::npos) << two->reason;
  // Three edits: another door, no match at all.
  EXPECT_EQ(EditDistance("123456", "183759"), 3);
  EXPECT_FALSE(match("123456", "183759").has_value());
  // Through the map: a seven-character wing label, read with two digits
  // wrong, finds its door weakly; three wrong finds nothing.
  Building b = Cae();
  b.doors.push_back(MakeDoor("dB20413", "B2.0413", 2, 90.0, 5.0));
  const IndoorMap map = MakeMap({b});
  const auto near = Find(map, "B2.0718");
  ASSERT_FALSE(near.empty());
  EXPECT_EQ(near[0].door->id, "dB20413");
  EXPECT_LT(near[0].score, kAcceptScore);
  EXPECT_TRUE(Find(map, "B5.0718").empty());
}

TEST(DoorLookup, FindsFiveTwelveFromItsSpellings) {
  const IndoorMap map = MakeMap({Cae()});
  for (const char* text :
       {"512", "5-12", "Room 512", "5.12", "Rm. 512", "Door No. 512", "RAUM 5 12", "room-512"}) {
    SCOPED_TRACE(text);
    const auto c = Find(map, text);
    ASSERT_FALSE(c.empty());
    EXPECT_EQ(c[0].door->id, "d512");
    EXPECT_GE(c[0].score, 0.97);
    EXPECT_LE(c[0].score, 1.0);
    EXPECT_FALSE(c[0].reason.empty());
    // Nothing else is acceptable.
    for (size_t i = 1; i < c.size(); ++i) EXPECT_LT(c[i].score, kAcceptScore) << c[i].door->id;
  }
  EXPECT_EQ(Find(map, "5-12")[0].kind, MatchKind::kNormalised);
  EXPECT_EQ(Find(map, "512")[0].kind, MatchKind::kExact);
}

TEST(DoorLookup, ToleratesOcrConfusions) {
  const IndoorMap map = MakeMap({Cae()});
  struct Case {
    const char* text;
    const char* door;
    const char* confusion;
  };
  for (const Case& k : {Case{"5l2", "d512", "'l'->'1'"}, Case{"S12", "d512", "'s'->'5'"},
                        Case{"5I2", "d512", "'i'->'1'"}, Case{"5O8", "d508", "'o'->'0'"},
                        Case{"Room 5B", "", ""}}) {
    SCOPED_TRACE(k.text);
    const auto c = Find(map, k.text);
    if (k.door[0] == '\0') {
      for (const auto& x : c) EXPECT_LT(x.score, kAcceptScore);
      continue;
    }
    ASSERT_FALSE(c.empty());
    EXPECT_EQ(c[0].door->id, k.door);
    EXPECT_EQ(c[0].kind, MatchKind::kOcr);
    EXPECT_GE(c[0].score, kAcceptScore);
    EXPECT_NE(c[0].reason.find(k.confusion), std::string::npos) << c[0].reason;
  }
  // Two confusions still match, a little lower.
  const auto two = Find(map, "SO8");
  ASSERT_FALSE(two.empty());
  EXPECT_EQ(two[0].door->id, "d508");
  EXPECT_LT(two[0].score, 0.88);
  EXPECT_GE(two[0].score, kAcceptScore);
}

TEST(DoorLookup, NoFalseMatchForDifferentNumbers) {
  const IndoorMap map = MakeMap({Cae()});
  // 512 must not bring up 127, 930 or 215 at all, and its neighbour 513 only weakly.
  const auto c = Find(map, "512");
  for (const auto& x : c) {
    EXPECT_NE(x.door->id, "d127");
    EXPECT_NE(x.door->id, "d930");
    EXPECT_NE(x.door->id, "d215");
    if (x.door->id != "d512") {
      EXPECT_LT(x.score, kAcceptScore) << x.door->id << " " << x.reason;
    }
  }
  EXPECT_TRUE(Find(map, "846").empty());
  EXPECT_TRUE(Find(map, "77").empty());
  // A transposed four-digit number is a candidate, never acceptable.
  const auto swapped = Find(map, "1250");
  ASSERT_FALSE(swapped.empty());
  EXPECT_EQ(swapped[0].door->id, "d1205");
  EXPECT_EQ(swapped[0].kind, MatchKind::kEditDistance);
  EXPECT_LT(swapped[0].score, kAcceptScore);

  DoorQuery q;
  q.text = "846";
  EXPECT_EQ(map.StartPoseFromText(q).status().code(), StatusCode::kNotFound);
  q.text = "513x9";
  EXPECT_EQ(map.StartPoseFromText(q).status().code(), StatusCode::kNotFound);
}

TEST(DoorLookup, LettersAndDigits) {
  const IndoorMap map = MakeMap({Cae()});
  auto c = Find(map, "a1.05");
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].door->id, "dA105");
  EXPECT_GE(c[0].score, 0.97);
  // Without the wing letter: digits-only, still acceptable.
  c = Find(map, "1.05");
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].door->id, "dA105");
  EXPECT_EQ(c[0].kind, MatchKind::kDigits);
  EXPECT_GE(c[0].score, kAcceptScore);
  // Another wing: not acceptable.
  for (const auto& x : Find(map, "C 1.05")) EXPECT_LT(x.score, kAcceptScore);
}

TEST(DoorLookup, LevelHintRanks) {
  const IndoorMap map = MakeMap({Cae()});
  // The same label on two levels: without a hint both score the same and the
  // start pose is refused as ambiguous.
  auto c = Find(map, "Raum 12");
  ASSERT_GE(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].score, c[1].score);
  DoorQuery q;
  q.text = "12";
  const auto ambiguous = map.StartPoseFromText(q);
  EXPECT_EQ(ambiguous.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(ambiguous.status().message().find("d12g"), std::string::npos);
  EXPECT_NE(ambiguous.status().message().find("d12f1"), std::string::npos);

  for (int level : {0, 1}) {
    c = Find(map, "12", level);
    ASSERT_GE(c.size(), 2u);
    EXPECT_EQ(c[0].door->level, level);
    EXPECT_GT(c[0].score, c[1].score);
    EXPECT_NE(c[0].reason.find("on hinted level"), std::string::npos) << c[0].reason;
    q.level = level;
    const auto pose = map.StartPoseFromText(q);
    ASSERT_TRUE(pose.ok()) << pose.status().ToString();
    EXPECT_EQ(pose->level, level);
  }
  // A hint never hides an exact match elsewhere; it only ranks.
  c = Find(map, "512", 2);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c[0].door->id, "d512");
  EXPECT_NEAR(c[0].score, 0.85, 1e-12);
}

TEST(DoorLookup, BuildingHintRanks) {
  Building annex;
  annex.id = "annex";
  annex.origin = {31.9410, 118.7910, 12.0};
  annex.levels = {{0, "G", 0.0, {}}, {5, "5", 18.0, {}}};
  annex.doors = {MakeDoor("a512", "512", 5, 1.0, 1.0)};
  const IndoorMap map = MakeMap({Cae(), annex});
  auto c = Find(map, "5-12");
  ASSERT_GE(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].score, c[1].score);
  c = Find(map, "5-12", std::nullopt, "annex");
  ASSERT_GE(c.size(), 2u);
  EXPECT_EQ(c[0].door->id, "a512");
  EXPECT_EQ(c[0].building->id, "annex");
  EXPECT_EQ(c[1].door->id, "d512");
  EXPECT_NE(c[1].reason.find("not in hinted building"), std::string::npos);
  DoorQuery q;
  q.text = "512";
  q.building_id = "nowhere";
  EXPECT_EQ(map.FindDoors(q).status().code(), StatusCode::kInvalidArgument);
}

TEST(DoorLookup, RejectsTextWithoutLettersOrDigits) {
  const IndoorMap map = MakeMap({Cae()});
  for (const char* text : {"", "  ", "--", "./#"}) {
    DoorQuery q;
    q.text = text;
    EXPECT_EQ(map.FindDoors(q).status().code(), StatusCode::kInvalidArgument) << text;
  }
}

TEST(DoorLookup, CandidatesAreRankedAndBounded) {
  const IndoorMap map = MakeMap({Cae()});
  DoorQuery q;
  q.text = "512";
  q.min_score = 0.0;
  q.max_candidates = 2;
  auto c = map.FindDoors(q);
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->size(), 2u);
  EXPECT_GE((*c)[0].score, (*c)[1].score);
  for (const auto& x : *c) {
    EXPECT_GE(x.score, 0.0);
    EXPECT_LE(x.score, 1.0);
  }
}

TEST(DoorLookup, StartPoseFromTextRightHandTraffic) {
  const IndoorMap map = MakeMap({Cae()});
  DoorQuery q;
  q.text = "Room 5-12";
  auto pose = map.StartPoseFromText(q);
  ASSERT_TRUE(pose.ok()) << pose.status().ToString();
  EXPECT_EQ(pose->door_id, "d512");
  EXPECT_EQ(pose->building_id, "cae");
  EXPECT_EQ(pose->level, 5);
  EXPECT_DOUBLE_EQ(pose->position.east_m, 10.0);
  EXPECT_DOUBLE_EQ(pose->position.north_m, 5.0);
  EXPECT_NEAR(pose->elevation_m, 5 * 3.6, 1e-9);
  EXPECT_NEAR(pose->heading_deg, 90.0, 1e-12);  // right-side door: along the corridor
  q.text = "513";
  pose = map.StartPoseFromText(q);
  ASSERT_TRUE(pose.ok()) << pose.status().ToString();
  EXPECT_NEAR(pose->heading_deg, 270.0, 1e-12);  // left-side door: turn around
}

}  // namespace
}  // namespace seamnav::core::map
