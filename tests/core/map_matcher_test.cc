// The walkable grid (core/map/walkable.h) and the map-matching particle
// filter (core/map/map_matcher.h).
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <optional>
#include <span>
#include <vector>

#include <gtest/gtest.h>

#include "core/map/indoor_map.h"
#include "core/map/map_matcher.h"
#include "core/map/walkable.h"

namespace seamnav::core::map {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<Point2> Rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

// An L-shaped corridor, 2 m wide: north from (0, 0) to (0, 30), then east to
// (30, 30); everything else is a wall.
LevelPlan LCorridor() {
  LevelPlan plan;
  plan.outlines.push_back({{-1, -1}, {1, -1}, {1, 29}, {31, 29}, {31, 31}, {-1, 31}});
  return plan;
}

TEST(WalkableGrid, OutlineAndObstacles) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(0, 0, 20, 10));
  plan.obstacles.push_back(Rect(5, 2, 8, 8));
  const WalkableGrid g = WalkableGrid::Build(plan);
  ASSERT_FALSE(g.empty());
  EXPECT_TRUE(g.Walkable(2, 5));
  EXPECT_FALSE(g.Walkable(6.5, 5));    // inside the obstacle
  EXPECT_FALSE(g.Walkable(25, 5));     // outside the outline
  EXPECT_FALSE(g.Walkable(-0.1, 5));   // on the outline's wall
  EXPECT_TRUE(g.InFootprint(6.5, 5));  // the obstacle is inside the footprint
  EXPECT_FALSE(g.InFootprint(25, 5));
  EXPECT_TRUE(g.StepClear(2, 5, 2.6, 5.4));
  EXPECT_FALSE(g.StepClear(4, 5, 9, 5));  // through the obstacle
  EXPECT_TRUE(g.StepClear(4, 9, 9, 9));   // along the corridor north of it
  EXPECT_FALSE(g.StepClear(19, 5, 21, 5));
}

TEST(WalkableGrid, ThinWallsCannotBeJumpedDiagonally) {
  // A room whose walls are lines only (no thickness): a step of any angle
  // across a wall is refused, a step through the door's gap is not.
  LevelPlan plan;
  plan.walled_rooms.push_back(Rect(0, 0, 10, 10));
  plan.passages.push_back({5, 10.5});  // a door in the north wall
  const WalkableGrid g = WalkableGrid::Build(plan);
  for (int k = 0; k < 36; ++k) {
    const double a = k * 10.0 * kPi / 180.0;
    // From inside near the east wall (away from the door) to outside.
    const double sx = 9.6, sy = 3.0;
    const double ex = sx + 0.8 * std::sin(a), ey = sy + 0.8 * std::cos(a);
    if (ex > 10.05) {
      EXPECT_FALSE(g.StepClear(sx, sy, ex, ey)) << "angle " << k * 10;
    }
  }
  EXPECT_TRUE(g.StepClear(5, 9.5, 5, 10.6));   // through the door
  EXPECT_FALSE(g.StepClear(2, 9.5, 2, 10.6));  // beside it
}

// Without an outline the grid reaches 5 m around the plan and is walkable
// there; beyond its edge nothing is, not even a step within one cell.
TEST(WalkableGrid, NothingBeyondTheGridsEdgeIsWalkable) {
  LevelPlan plan;
  plan.walled_rooms.push_back(Rect(0, 0, 10, 10));
  const WalkableGrid g = WalkableGrid::Build(plan);
  const double top = g.origin().north_m + g.height() * g.cell_m();
  const double right = g.origin().east_m + g.width() * g.cell_m();
  EXPECT_TRUE(g.StepClear(5, top - 0.6, 5, top - 0.1));
  EXPECT_FALSE(g.StepClear(5, top - 0.3, 5, top + 0.3));  // across the edge
  EXPECT_FALSE(g.StepClear(right - 0.3, 5, right + 0.5, 5));
  EXPECT_FALSE(g.StepClear(100, 100, 100.05, 100));  // far outside, in one cell
}

TEST(WalkableGrid, EmptyPlanIsEverywhereWalkableAndHugePlansAreRefused) {
  const WalkableGrid none = WalkableGrid::Build(LevelPlan{});
  EXPECT_TRUE(none.empty());
  EXPECT_TRUE(none.StepClear(0, 0, 100, 100));
  LevelPlan huge;
  huge.outlines.push_back(Rect(0, 0, 100000, 100000));
  EXPECT_TRUE(WalkableGrid::Build(huge).empty());  // above max_cells
}

// Walks the L corridor by dead reckoning with a heading `bias` wrong: the
// matcher's estimate against the truth at the end.
struct LWalk {
  double dr_error_m = 0.0;
  double matched_error_m = 0.0;
  double final_drms_m = 0.0;
  int64_t reseeds = 0;
  size_t particles = 0;
};
LWalk WalkL(double bias_deg, double heading_sigma_deg, double length_scale,
            uint64_t seed = MapMatcherOptions{}.seed) {
  const WalkableGrid g = WalkableGrid::Build(LCorridor());
  MapMatcherOptions o;
  o.seed = seed;
  MapMatcher m(&g, o);
  m.Reset({0, 0}, 0.3, heading_sigma_deg * kPi / 180.0);
  const double bias = bias_deg * kPi / 180.0;
  double tx = 0, ty = 0, dx = 0, dy = 0;
  auto walk = [&](double heading, int steps) {
    for (int i = 0; i < steps; ++i) {
      tx += 0.7 * std::sin(heading);
      ty += 0.7 * std::cos(heading);
      const double h = heading + bias;
      const double l = 0.7 * length_scale;
      dx += l * std::sin(h);
      dy += l * std::cos(h);
      m.Step(l, h);
    }
  };
  walk(0.0, 42);      // 29.4 m north
  walk(kPi / 2, 40);  // 28 m east
  LWalk r;
  r.dr_error_m = std::hypot(dx - tx, dy - ty);
  r.matched_error_m = std::hypot(m.Mean().east_m - tx, m.Mean().north_m - ty);
  r.final_drms_m = m.DrmsM();
  r.reseeds = m.reseeds();
  r.particles = m.size();
  return r;
}

TEST(MapMatcher, WrongHeadingDiesAtTheCorner) {
  // 20 deg off: dead reckoning ends ~14 m away; the corridor keeps the
  // survivors on the truth.
  const LWalk w = WalkL(20.0, 30.0, 1.0);
  EXPECT_GT(w.dr_error_m, 12.0);
  EXPECT_LT(w.matched_error_m, 2.0);
  EXPECT_LT(w.final_drms_m, 3.0);
  EXPECT_EQ(w.reseeds, 0);
}

TEST(MapMatcher, LongStepsAreScaledBack) {
  // Steps 20 % long: without the map the walk overshoots the corner by 6 m.
  const LWalk w = WalkL(0.0, 10.0, 1.2);
  EXPECT_GT(w.dr_error_m, 6.0);
  EXPECT_LT(w.matched_error_m, 3.0);
}

TEST(MapMatcher, ConvergedFilterShrinksToFewParticles) {
  const LWalk w = WalkL(0.0, 5.0, 1.0);
  EXPECT_LT(w.matched_error_m, 1.5);
  EXPECT_LT(w.particles, MapMatcherOptions{}.max_particles);
}

// A hall 100 m square, nothing in it.
WalkableGrid OpenGround() {
  LevelPlan plan;
  plan.outlines.push_back(Rect(-50, -50, 50, 50));
  return WalkableGrid::Build(plan);
}

// The reported spread is the cloud's DRMS radius, both axes: particles
// started 1 m (1 sigma per axis) around the start in open ground are
// sqrt(2) m from it on average.
TEST(MapMatcher, TheSpreadIsTheCloudsRadiusOverBothAxes) {
  const WalkableGrid g = OpenGround();
  MapMatcher m(&g);
  m.Reset({0, 0}, 1.0, geo::DegToRad(5.0));
  EXPECT_NEAR(m.DrmsM(), std::sqrt(2.0), 0.1);
}

// The dead-reckoned heading turned under the matcher (a heading offset
// learned, an anchor's heading): the particles' corrections take the turn
// back, so the walk goes on where it went. In open ground, north 20 steps,
// then the dead reckoning's heading turned by 0.3 rad and its steps with it.
TEST(MapMatcher, ATurnOfTheDeadReckonedHeadingIsTakenBackByTheCorrections) {
  const WalkableGrid g = OpenGround();
  MapMatcher m(&g);
  m.Reset({0, 0}, 0.3, geo::DegToRad(2.0));
  for (int i = 0; i < 20; ++i) m.Step(0.7, 0.0);
  m.HeadingTurned(0.3);
  EXPECT_NEAR(m.MeanHeadingCorrectionRad(), -0.3, 0.05);
  for (int i = 0; i < 20; ++i) m.Step(0.7, 0.3);
  EXPECT_LT(std::abs(m.Mean().east_m), 1.0) << m.Mean().east_m;
  EXPECT_NEAR(m.Mean().north_m, 28.0, 1.5);
}

// The compass in open ground, where no wall tells one heading from
// another: a cloud started with corrections spread 30 deg about 0 moves
// towards the 0.4 rad correction the compass asks for, within its window
// of steps, and stays where it was without a compass or with the window 0.
double CorrectionAfterSteps(std::optional<MapMatcher::Compass> compass, int window_steps,
                            double turn_rad = 0.0, double spread_deg = 30.0) {
  const WalkableGrid g = OpenGround();
  MapMatcherOptions o;
  o.compass_window_steps = window_steps;
  MapMatcher m(&g, o);
  m.Reset({0, 0}, 0.3, geo::DegToRad(spread_deg));
  m.HeadingTurned(turn_rad);  // the corrections about -turn_rad
  for (int i = 0; i < 40; ++i) {
    m.SetCompass(compass);
    m.Step(0.7, turn_rad);
  }
  return m.MeanHeadingCorrectionRad();
}

TEST(MapMatcher, TheCompassPullsTheHeadingCorrectionsWhereTheWallsDoNot) {
  const MapMatcher::Compass compass{0.4, geo::DegToRad(10.0)};
  const int window = MapMatcherOptions{}.compass_window_steps;
  EXPECT_NEAR(CorrectionAfterSteps(compass, window), 0.4, 0.1);
  EXPECT_NEAR(CorrectionAfterSteps(std::nullopt, window), 0.0, 0.1);
  EXPECT_NEAR(CorrectionAfterSteps(compass, 0), 0.0, 0.1);
  // Across the wrap: corrections 0.1 rad about -2.6 (none beyond -pi), a
  // sharp compass at +3.0, 0.68 rad away across -pi (not 5.6 rad the other
  // way round): the cloud goes over -pi towards it.
  const double wrapped = CorrectionAfterSteps(MapMatcher::Compass{3.0, geo::DegToRad(2.0)}, window,
                                              2.6, geo::RadToDeg(0.1));
  EXPECT_LT(std::abs(geo::WrapPi(wrapped - 3.0)), 0.4) << wrapped;
}

TEST(MapMatcher, ReseedsWhenEveryParticleDiesAndNeverFreezes) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(-1, -1, 1, 10));  // a dead end 10 m north
  const WalkableGrid g = WalkableGrid::Build(plan);
  MapMatcher m(&g);
  m.Reset({0, 0}, 0.2, 0.05);
  for (int i = 0; i < 30; ++i) m.Step(0.7, 0.0);  // walks 21 m into the wall
  EXPECT_GT(m.reseeds(), 0);
  EXPECT_TRUE(m.active());
  EXPECT_TRUE(std::isfinite(m.Mean().east_m) && std::isfinite(m.Mean().north_m));
  EXPECT_LT(m.Mean().north_m, 12.0);
}

// A door start whose heading is 90 deg wrong, with a room's door right in
// front: the corridor runs east from the start (a dead end 6 m west of it), a
// walled room 10 m deep lies south of it with its door at the start. The
// walker goes 42 m east; the start says south, into the room, where the
// particles live until its back wall. Going back to the start with a wider
// and wider heading finds the corridor; re-seeding where the cloud died (in
// the room) never did.
// Returns the matcher's estimate at the end of the walk (the truth: 42 m
// east of the start, in the corridor).
Point2 WrongDoorStart(double room_depth_m, double room_width_m = 8.0) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(-6 - room_width_m / 2, -room_depth_m, 50, 2));
  const double w = room_width_m / 2;
  plan.walled_rooms.push_back(Rect(-w, -room_depth_m, w, 0));
  plan.passages.push_back({0, 0});
  // The rest south of the corridor is solid.
  plan.obstacles.push_back(Rect(w + 0.01, -room_depth_m, 50, -0.01));
  plan.obstacles.push_back(Rect(-6 - w, -room_depth_m, -w - 0.01, -0.01));
  const WalkableGrid g = WalkableGrid::Build(plan);
  MapMatcher m(&g);
  m.Reset({0, 1}, 0.3, geo::DegToRad(10.0));
  const double dr_heading = kPi;  // south, the walk goes east
  for (int i = 0; i < 60; ++i) m.Step(0.7, dr_heading);
  EXPECT_GT(m.reseeds(), 0);
  return m.Mean();
}

TEST(MapMatcher, AStartHeadingNinetyDegreesWrongIsFoundAgainFromTheStart) {
  // In the corridor, near the truth: nothing there says how long the steps
  // are, so the estimate may lag a little (dead reckoning ends in the room).
  auto in_corridor = [](const Point2& p) {
    EXPECT_LT(std::abs(p.north_m - 1.0), 1.5) << p.east_m << ", " << p.north_m;
    EXPECT_GT(p.east_m, 34.0) << p.east_m << ", " << p.north_m;
  };
  in_corridor(WrongDoorStart(10.0));
  // A wide room: the filter dies there first within 20 m of the start;
  // walked again from the start with 30 deg it lives on across the room and
  // dies again further than 20 m from the start, which stays suspect: the
  // heading widens (46 m off when the second death was taken for a map
  // error far from the start).
  in_corridor(WrongDoorStart(8.0, 20.0));
}

// Far from the start a death says the map lacks an opening the walker took,
// not that the start was wrong: the track goes on where it was, and the walk
// is not turned about the start into open ground it never crossed. A hall
// open to the north except for a wall 20 m wide 8 m north of the start, with
// a 2 m corridor through its middle that ends 17 m north (the walker goes on
// through its end, 25 m in all). Walked again from the start with a heading
// 50 deg off, the walk passes beside the wall.
TEST(MapMatcher, ADeathFarFromTheStartMovesTheTrackOnlyLocally) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(-40, -20, 40, 40));
  plan.obstacles.push_back(Rect(-10, 8, -1, 8.5));
  plan.obstacles.push_back(Rect(1, 8, 10, 8.5));
  plan.obstacles.push_back(Rect(-1.5, 8, -1, 17));
  plan.obstacles.push_back(Rect(1, 8, 1.5, 17));
  plan.obstacles.push_back(Rect(-1.5, 17, 1.5, 17.5));
  const WalkableGrid g = WalkableGrid::Build(plan);
  MapMatcher m(&g);
  m.Reset({0, 0}, 0.3, geo::DegToRad(5.0));
  for (int i = 0; i < 36; ++i) m.Step(0.7, 0.0);
  EXPECT_GT(m.reseeds(), 0);
  EXPECT_LT(std::abs(m.Mean().east_m), 3.0) << m.Mean().east_m << ", " << m.Mean().north_m;
  EXPECT_GT(m.Mean().north_m, 14.0);
}

// A dead-end corridor 2 m wide and 40 m long walked end to end seven times,
// the steps exactly as long as the model says. Each end wall cuts off the
// scales that would have taken the walk through it, and nothing cuts off the
// shorter ones of a walk that turns back before it: with a pure random walk
// the survivors' scale crept down at every end (0.80 at the seventh, the
// estimate 6.1 m short of the far end). Walked back towards the step model's,
// the scale settles (0.87, 3.7 m short).
struct CorridorLengths {
  double scale = 0.0, error_m = 0.0;
};
CorridorLengths WalkTheCorridorSevenTimes(double scale_reversion_steps) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(-1, -1, 1, 41));
  const WalkableGrid g = WalkableGrid::Build(plan);
  MapMatcherOptions o;
  o.scale_reversion_steps = scale_reversion_steps;
  MapMatcher m(&g, o);
  m.Reset({0, 0}, 0.3, geo::DegToRad(5.0));
  double north = 0.0;
  for (int length = 0; length < 7; ++length) {
    const double heading = length % 2 == 0 ? 0.0 : kPi;
    for (int i = 0; i < 56; ++i) {  // 39.2 m, to 0.2 m from the far wall
      m.Step(0.7, heading);
      north += 0.7 * std::cos(heading);
    }
  }
  return {m.MeanScale(), std::hypot(m.Mean().east_m, m.Mean().north_m - north)};
}

TEST(MapMatcher, EndWallsDoNotWearTheStepScaleDown) {
  const CorridorLengths reverting =
      WalkTheCorridorSevenTimes(MapMatcherOptions{}.scale_reversion_steps);
  EXPECT_GT(reverting.scale, 0.84);
  EXPECT_LT(reverting.error_m, 4.8);
  const CorridorLengths random_walk = WalkTheCorridorSevenTimes(0.0);
  EXPECT_LT(reverting.error_m, random_walk.error_m);
  std::printf("  scale %.3f error %.2f m (random walk: scale %.3f error %.2f m)\n", reverting.scale,
              reverting.error_m, random_walk.scale, random_walk.error_m);
}

TEST(MapMatcher, DeterministicForASeed) {
  const LWalk a = WalkL(15.0, 30.0, 1.0);
  const LWalk b = WalkL(15.0, 30.0, 1.0);
  EXPECT_EQ(a.matched_error_m, b.matched_error_m);
  EXPECT_EQ(a.particles, b.particles);
  // Another seed (seamnav replay --matcher-seed) draws other particles.
  const LWalk c = WalkL(15.0, 30.0, 1.0, 7);
  EXPECT_NE(a.matched_error_m, c.matched_error_m);
  EXPECT_LT(c.matched_error_m, 2.0);
}

// Stairs 6 m square in the south-west corner of a hall 60 x 20 m, on both
// levels. The barometer's floor change says the walk took them: a cloud far
// from them moves there, keeping its heading corrections; one partly near
// them keeps the near part; without links the change moves nothing.
TEST(MapMatcher, ALevelChangeHappensAtTheStairs) {
  LevelPlan plan;
  plan.outlines.push_back(Rect(0, 0, 60, 20));
  const WalkableGrid g0 = WalkableGrid::Build(plan), g1 = WalkableGrid::Build(plan);
  const std::vector<Point2> stairs = Rect(0, 0, 6, 6);
  const std::vector<std::span<const Point2>> links = {stairs};

  MapMatcher far(&g0);
  far.Reset({40, 10}, 0.5, geo::DegToRad(20.0));
  for (int i = 0; i < 5; ++i) far.Step(0.7, kPi / 2);
  const double dh = far.MeanHeadingCorrectionRad();
  EXPECT_TRUE(far.ChangeLevel(&g1, links));
  EXPECT_LT(std::hypot(far.Mean().east_m - 3, far.Mean().north_m - 3), 1.5)
      << far.Mean().east_m << ", " << far.Mean().north_m;
  EXPECT_NEAR(far.MeanHeadingCorrectionRad(), dh, geo::DegToRad(3.0));
  far.Step(0.7, kPi / 2);
  EXPECT_TRUE(far.active());
  EXPECT_EQ(far.reseeds(), 0);

  MapMatcher near(&g0);
  near.Reset({12, 3}, 3.0, geo::DegToRad(5.0));
  const Point2 before = near.Mean();
  EXPECT_FALSE(near.ChangeLevel(&g1, links));
  EXPECT_LT(near.Mean().east_m, before.east_m - 1.0) << near.Mean().east_m;
  EXPECT_GT(near.Mean().east_m, 6.0) << near.Mean().east_m;

  // Without links, the same as SetGrid, step for step.
  MapMatcher none(&g0), set(&g0);
  none.Reset({40, 10}, 0.5, 0.1);
  set.Reset({40, 10}, 0.5, 0.1);
  EXPECT_FALSE(none.ChangeLevel(&g1, {}));
  set.SetGrid(&g1);
  for (int i = 0; i < 10; ++i) {
    none.Step(0.7, kPi);
    set.Step(0.7, kPi);
    EXPECT_EQ(none.Mean().east_m, set.Mean().east_m);
    EXPECT_EQ(none.Mean().north_m, set.Mean().north_m);
    EXPECT_EQ(none.size(), set.size());
  }
}

TEST(MapGeometry, CentroidAndDistanceOfAPolygon) {
  const std::vector<Point2> l = {{0, 0}, {4, 0}, {4, 1}, {1, 1}, {1, 4}, {0, 4}};  // an L
  // 4 m^2 around (2, 0.5) and 3 m^2 around (0.5, 2.5).
  const Point2 c = PolygonCentroid(l);
  EXPECT_NEAR(c.east_m, 9.5 / 7.0, 1e-12);
  EXPECT_NEAR(c.north_m, 9.5 / 7.0, 1e-12);
  const Point2 far_away = PolygonCentroid(Rect(1e6, 2e6, 1e6 + 2, 2e6 + 4));
  EXPECT_NEAR(far_away.east_m, 1e6 + 1, 1e-6);
  EXPECT_NEAR(far_away.north_m, 2e6 + 2, 1e-6);
  const std::vector<Point2> flat = {{0, 0}, {2, 0}, {4, 0}};
  EXPECT_NEAR(PolygonCentroid(flat).east_m, 2.0, 1e-12);     // no area: the vertices' mean
  EXPECT_EQ(PointPolygonDistance({0.5, 0.5}, l), 0.0);       // inside
  EXPECT_EQ(PointPolygonDistance({4, 0.5}, l), 0.0);         // on the boundary
  EXPECT_NEAR(PointPolygonDistance({3, 3}, l), 2.0, 1e-12);  // in the notch
  EXPECT_NEAR(PointPolygonDistance({-3, 0}, l), 3.0, 1e-12);
  EXPECT_TRUE(std::isinf(PointPolygonDistance({0, 0}, {})));
}

TEST(IndoorMapFloorPlan, GridsAreDerivedAndLocated) {
  Map map;
  Building b;
  b.id = "mall";
  b.origin = {30.0, 120.0, 0.0};
  b.levels.push_back({0, "F1", std::nullopt, std::nullopt});
  FloorPlan fp;
  fp.level = 0;
  fp.outlines.push_back(Rect(-50, -50, 50, 50));
  fp.obstacles.push_back(Rect(10, 10, 20, 20));
  b.floor_plans.push_back(fp);
  map.buildings.push_back(b);
  auto indoor = IndoorMap::Create(map);
  ASSERT_TRUE(indoor.ok()) << indoor.status().message();
  const Building& mall = indoor->map().buildings[0];
  auto grid = indoor->WalkableOf(mall, 0);
  ASSERT_NE(grid, nullptr);
  EXPECT_FALSE(grid->Walkable(15, 15));
  EXPECT_EQ(indoor->WalkableOf(mall, 1), nullptr);
  const auto at = indoor->LocateOnPlan({30.0, 120.0, 0.0});
  ASSERT_TRUE(at.has_value());
  EXPECT_EQ(at->building, &mall);
  EXPECT_FALSE(indoor->LocateOnPlan({30.01, 120.0, 0.0}).has_value());  // 1.1 km north
}

TEST(IndoorMapFloorPlan, ValidationNamesThePlanAndTheRing) {
  Map map;
  Building b;
  b.id = "mall";
  b.levels.push_back({0, "", std::nullopt, std::nullopt});
  FloorPlan fp;
  fp.level = 3;                                                 // no such level
  fp.outlines.push_back({{0, 0}, {10, 10}, {10, 0}, {0, 10}});  // a bow tie
  b.floor_plans.push_back(fp);
  map.buildings.push_back(b);
  const auto errors = ValidationErrors(map);
  ASSERT_GE(errors.size(), 2u);
  std::string all;
  for (const auto& e : errors) all += e + "\n";
  EXPECT_NE(all.find("floor_plans[0] (level 3): level 3 is not a level"), std::string::npos) << all;
  EXPECT_NE(all.find("outlines[0]: polygon self-intersects"), std::string::npos) << all;
}

}  // namespace
}  // namespace seamnav::core::map
