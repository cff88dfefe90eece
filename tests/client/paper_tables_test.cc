// The paper's Tables III and IV on seeded simulated walks (the engine of
// `seamnav experiment paper-tables`).
#include "client/experiment.h"

#include <cstdio>

#include <gtest/gtest.h>

namespace seamnav::client {
namespace {

TEST(PaperTables, LadderImprovesAtEveryRungAndDetectionHelps) {
  auto t = RunPaperTables(5, 1);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  std::fputs(FormatPaperTables(*t).c_str(), stdout);
  ASSERT_EQ(t->table3.size(), 4u);
  ASSERT_EQ(t->table4.size(), 2u);
  // Table III: every added sensor lowers the final error.
  for (size_t i = 1; i < t->table3.size(); ++i) {
    EXPECT_LT(t->table3[i].final_error_m, t->table3[i - 1].final_error_m) << t->table3[i].label;
  }
  // The full fusion is the best over the whole walk too, and ends within
  // 0.5% of the distance: the EKF runs on the steps' own times, so the steps
  // still inside the step detector when the walker stops do not overshoot.
  EXPECT_LT(t->table3[3].mean_error_m, t->table3[2].mean_error_m);
  EXPECT_LE(t->table3[3].final_pct, 0.5);
  // Table IV, the paper's claim: on the walk that ends indoors after the
  // semi-open passage, comprehensive detection has at most 60% of the
  // GNSS-only error at the last position (the paper: 3.16 vs 6.96 m, 45%),
  // and over the covered (semi-open and indoor) points as well. In the
  // passage light reads indoor while the reflected fixes still pass the GNSS
  // vote, so GNSS-only follows their slowly wandering errors into the
  // building, where dead reckoning carries them to the end.
  const WalkScore& gnss_only = t->table4[0];
  const WalkScore& comprehensive = t->table4[1];
  EXPECT_LE(comprehensive.final_error_m, 0.6 * gnss_only.final_error_m);
  EXPECT_LE(comprehensive.covered_mean_error_m, 0.6 * gnss_only.covered_mean_error_m);
  EXPECT_LT(comprehensive.mean_error_m, gnss_only.mean_error_m);
}

TEST(CarryingPosition, APhoneHeldSidewaysOrInAPocketWalksTheWalkersWay) {
  // Started without a heading, the first magnetic headings give the phone
  // axis' heading: held sideways the walk goes 90 deg off, in a pocket
  // (upright, the screen's back to the side) 75-105 deg, in a swinging hand
  // 90 deg, until the gait shows the walking direction (in the swinging hand
  // once the arm's pendulum is taken out).
  struct Case {
    sim::Carry carry;
    double hold_yaw_deg, max_ratio;
  };
  for (const Case& c : {Case{sim::Carry::kHandFlat, 90.0, 0.2}, Case{sim::Carry::kPocket, 0.0, 0.5},
                        Case{sim::Carry::kSwinging, 0.0, 0.2}}) {
    SimulatedWalkOptions o;
    o.route = "indoor_corridor";
    o.carry = c.carry;
    o.hold_yaw_deg = c.hold_yaw_deg;
    o.start_heading = false;
    o.navigator.carry_misalignment = false;
    auto along = RunSimulatedWalk(o);
    o.navigator.carry_misalignment = true;
    auto estimated = RunSimulatedWalk(o);
    ASSERT_TRUE(along.ok() && estimated.ok());
    std::printf("  %s yaw %.0f: mean %.2f m along the phone, %.2f m estimated\n",
                sim::CarryName(c.carry), c.hold_yaw_deg, along->mean_error_m,
                estimated->mean_error_m);
    EXPECT_GT(along->mean_error_m, 15.0);
    EXPECT_LT(estimated->mean_error_m, c.max_ratio * along->mean_error_m);
  }
  // Held ahead nothing is applied: the same walk either way.
  SimulatedWalkOptions o;
  o.route = "indoor_corridor";
  o.start_heading = false;
  auto with = RunSimulatedWalk(o);
  o.navigator.carry_misalignment = false;
  auto without = RunSimulatedWalk(o);
  ASSERT_TRUE(with.ok() && without.ok());
  EXPECT_EQ(with->mean_error_m, without->mean_error_m);
}

TEST(CarryingPosition, AtADoorStartTheWalksCompassDecidesWhoseHeadingTheGyroHeld) {
  // Started from a door with the walker's heading, the phone in a swinging
  // hand: once the strides show the phone's axis 90 deg off, the compass
  // must say the gyro held the walker's heading (not the phone's), or the
  // whole walk turns 90 deg. At this walk's start the last magnetic heading
  // is 50 deg off (37 m mean error when it decided); the walk's magnetic
  // evidence is not.
  SimulatedWalkOptions o;
  o.route = "indoor_corridor";
  o.carry = sim::Carry::kSwinging;
  o.seed = 2;
  auto walk = RunSimulatedWalk(o);
  ASSERT_TRUE(walk.ok()) << walk.status().ToString();
  std::printf("  swinging from door 103, seed 2: mean %.2f m\n", walk->mean_error_m);
  EXPECT_LT(walk->mean_error_m, 5.0);
}

TEST(CarryingPosition, APhonePutInAPocketDuringTheWalkTurnsTheWalkBack) {
  // Started from a door with the phone in the hand, pocketed a minute in: the
  // gyro follows part of the phone's turn into the pocket (about 40 deg
  // here), so from then on dead reckoning goes off, until the strides show
  // the new carrying position and the heading (from the compass, turned into
  // the walker's) and the path since the phone tilted turn back. (On
  // two_floor the same change happens to leave the gyro heading right.)
  {
    const char* route = "indoor_corridor";
    SimulatedWalkOptions o;
    o.route = route;
    o.pocket_from_s = 60.0;
    o.navigator.carry_misalignment = false;
    auto along = RunSimulatedWalk(o);
    o.navigator.carry_misalignment = true;
    auto estimated = RunSimulatedWalk(o);
    ASSERT_TRUE(along.ok() && estimated.ok());
    std::printf("  %s, pocketed at 60 s: mean %.2f m along the phone, %.2f m estimated\n", route,
                along->mean_error_m, estimated->mean_error_m);
    EXPECT_GT(along->mean_error_m, 10.0);
    EXPECT_LT(estimated->mean_error_m, 0.4 * along->mean_error_m);
  }
}

TEST(PaperTables, SeededRunsAreReproducible) {
  SimulatedWalkOptions o;
  o.route = "outdoor_loop";
  o.seed = 7;
  auto a = RunSimulatedWalk(o);
  auto b = RunSimulatedWalk(o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->final_error_m, b->final_error_m);
  EXPECT_EQ(a->mean_error_m, b->mean_error_m);
  o.route = "no_such_route";
  EXPECT_FALSE(RunSimulatedWalk(o).ok());
}

}  // namespace
}  // namespace seamnav::client

namespace seamnav::client {
namespace {

// `seamnav experiment map-matching`: both rows, both navigators, on the
// campus with its floor plans. With the start heading right, the two stay
// close to the walk; with it 90 deg wrong dead reckoning starts off across
// the building, so its mean error is many times larger.
TEST(MapMatchingExperiment, RunsBothRoutesBothWaysAndAWrongHeadingCosts) {
  auto right = RunMapMatchingExperiment(1, 1, 0.0);
  ASSERT_TRUE(right.ok()) << right.status().ToString();
  auto wrong = RunMapMatchingExperiment(1, 1, 90.0);
  ASSERT_TRUE(wrong.ok()) << wrong.status().ToString();
  ASSERT_EQ(right->rows.size(), 2u);
  ASSERT_EQ(wrong->rows.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    SCOPED_TRACE(right->rows[i].route);
    EXPECT_GT(right->rows[i].dead_reckoning.distance_m, 100.0);
    EXPECT_LT(right->rows[i].dead_reckoning.mean_error_m, 5.0);
    EXPECT_LT(right->rows[i].map_matched.mean_error_m, 8.0);
    EXPECT_GT(wrong->rows[i].dead_reckoning.mean_error_m,
              3.0 * right->rows[i].dead_reckoning.mean_error_m);
  }
  const std::string text = FormatMapMatchingTable(*wrong);
  EXPECT_NE(text.find("start heading +90 deg wrong"), std::string::npos) << text;
  EXPECT_NE(text.find("two_floor"), std::string::npos) << text;
  EXPECT_FALSE(RunMapMatchingExperiment(0, 1, 90.0).ok());
}

}  // namespace
}  // namespace seamnav::client
