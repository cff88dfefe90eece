#include "client/sim/trajectory.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "core/geo/wgs84.h"

namespace seamnav::sim {
namespace {

constexpr int64_t kStart = 5'000'000'000;
constexpr double kDeg = core::geo::kPi / 180.0;

Trajectory Build(const Route& route, const TrajectoryOptions& options = {}, uint64_t seed = 1) {
  core::StatusOr<Trajectory> t = Trajectory::Build(route, options, seed, kStart);
  EXPECT_TRUE(t.ok()) << t.status().ToString();
  return std::move(t).value();
}

TEST(SimRoutes, AllValidateWithTheirLengths) {
  for (const std::string& name : DemoRouteNames()) {
    core::StatusOr<Route> r = DemoRoute(name);
    ASSERT_TRUE(r.ok()) << name;
    EXPECT_TRUE(r->Validate().ok()) << r->Validate().ToString();
    EXPECT_EQ(r->name, name);
  }
  EXPECT_FALSE(DemoRoute("nowhere").ok());
  EXPECT_DOUBLE_EQ(OutdoorLoopRoute().PolylineLengthM(), 400.0);
  EXPECT_NEAR(IndoorCorridorRoute().PolylineLengthM(), 150.0, 5.0);
  EXPECT_NEAR(MixedRoute().PolylineLengthM(), 288.0, 1.0);
  EXPECT_GE(CampusTourRoute().PolylineLengthM(), 400.0);
  EXPECT_LE(CampusTourRoute().PolylineLengthM(), 500.0);
  EXPECT_GT(TwoFloorRoute().PolylineLengthM(), 150.0);
}

TEST(SimRoutes, ValidationRejectsBadLegs) {
  Route r;
  r.name = "bad";
  EXPECT_FALSE(r.Validate().ok());  // no waypoints
  Waypoint a, b;
  b.east_m = 10.0;
  r.waypoints = {a, b};
  EXPECT_TRUE(r.Validate().ok());
  r.waypoints[0].to_next = Motion::kLift;  // a lift that moves horizontally
  EXPECT_FALSE(r.Validate().ok());
  r.waypoints[0].to_next = Motion::kWalk;
  r.waypoints[1].east_m = 0.0;  // a walking leg that does not move
  EXPECT_FALSE(r.Validate().ok());
  r.waypoints[1].east_m = std::nan("");
  EXPECT_FALSE(r.Validate().ok());
  r.waypoints[1].east_m = 10.0;
  r.waypoints[1].pause_s = -1.0;
  EXPECT_FALSE(r.Validate().ok());
}

TEST(SimTrajectory, TheWalkerIsFastestAtHeelStrikeAsAnInvertedPendulum) {
  // The forward acceleration has the shape of the vertical one's derivative
  // (it leads by a quarter step), as on real phones: pdr::WalkAxisEstimator
  // tells forward from backward by it (on the IPIN 2023 walks, 86-100 % of
  // the walking strides agree). Forward speed peaks at heel strike (u = 0).
  const Trajectory t = Build(OutdoorLoopRoute());
  double sum_fd = 0.0, sum_ff = 0.0, sum_dd = 0.0;
  const int64_t dt = 10'000'000;
  for (int64_t ts = t.start_t_ns() + 20'000'000'000; ts < t.start_t_ns() + 60'000'000'000;
       ts += dt) {
    const Kinematics k = t.At(ts);
    if (k.activity != Activity::kWalking) continue;
    const Eigen::Vector3d fwd(std::sin(k.heading_rad), std::cos(k.heading_rad), 0.0);
    const double dv = (t.At(ts + dt).accel_mps2.z() - t.At(ts - dt).accel_mps2.z()) / (2e-9 * dt);
    const double f = k.accel_mps2.dot(fwd);
    sum_fd += f * dv;
    sum_ff += f * f;
    sum_dd += dv * dv;
  }
  ASSERT_GT(sum_ff, 0.0);
  EXPECT_GT(sum_fd / std::sqrt(sum_ff * sum_dd), 0.5);
}

TEST(SimTrajectory, OutdoorLoopIsAbout400mWithFourLeftTurns) {
  const Trajectory t = Build(OutdoorLoopRoute());
  // Four 90-degree corners rounded with r = 2 m save 4 (2 - pi/2) r = 3.4 m.
  EXPECT_NEAR(t.length_m(), 400.0 - 4.0 * (2.0 - core::geo::kPi / 2.0) * 2.0, 1e-6);
  const Kinematics start = t.At(t.start_t_ns());
  EXPECT_NEAR(start.position_m.x(), -90.0, 1e-9);
  EXPECT_NEAR(start.position_m.y(), -40.0, 1e-9);
  EXPECT_NEAR(start.heading_rad, 90.0 * kDeg, 1e-9);
  const Kinematics end = t.At(t.end_t_ns());
  EXPECT_NEAR(end.position_m.x(), -90.0, 1e-6);
  EXPECT_NEAR(end.position_m.y(), -40.0, 1e-6);
  EXPECT_NEAR(end.distance_m, t.length_m(), 1e-6);
  // Walking the loop takes ~5 minutes at ~1.3 m/s.
  EXPECT_GT(t.duration_s(), 280.0);
  EXPECT_LT(t.duration_s(), 340.0);
  // Headings along the sides: east, north, west, south (counter-clockwise).
  std::vector<double> side_headings;
  double last = -1.0;
  for (int64_t ns = t.start_t_ns(); ns <= t.end_t_ns(); ns += 100'000'000) {
    const Kinematics k = t.At(ns);
    const double deg = std::fmod(std::round(k.heading_rad / kDeg), 360.0);
    if (std::fmod(deg, 90.0) == 0.0 && deg != last) {
      side_headings.push_back(deg);
      last = deg;
    }
  }
  EXPECT_EQ(side_headings, (std::vector<double>{90.0, 0.0, 270.0, 180.0, 90.0}));
}

TEST(SimTrajectory, StepsCoverTheWalkWithRealisticCadence) {
  const Trajectory t = Build(OutdoorLoopRoute());
  const std::vector<StepEvent>& steps = t.steps();
  ASSERT_GT(steps.size(), 500u);
  double total = 0.0, interior_len = 0.0, interior_period = 0.0;
  int interior = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const StepEvent& e = steps[i];
    EXPECT_EQ(e.index, static_cast<int64_t>(i + 1));
    EXPECT_GT(e.t_ns, e.start_t_ns);
    if (i > 0) {
      EXPECT_EQ(e.start_t_ns, steps[i - 1].t_ns);  // one run, back to back
    }
    total += e.length_m;
    if (i > 0 && i + 1 < steps.size()) {
      interior_len += e.length_m;
      interior_period += static_cast<double>(e.t_ns - e.start_t_ns) * 1e-9;
      ++interior;
    }
  }
  EXPECT_NEAR(total, t.length_m(), 1e-6);
  EXPECT_NEAR(interior_len / interior, 0.72, 0.01);
  EXPECT_NEAR(interior / interior_period, 1.8, 0.02);
  // The first and last steps are short (starting and stopping).
  EXPECT_LT(steps.front().length_m, 0.55);
  EXPECT_LT(steps.back().length_m, 0.6);
  // Truth step counts advance at completions.
  EXPECT_EQ(t.At(steps[9].t_ns + 1).steps, 10);
  EXPECT_EQ(t.At(steps[9].t_ns - 1'000'000).steps, 9);
}

TEST(SimTrajectory, TruthIsContinuous) {
  for (const std::string& name : DemoRouteNames()) {
    TrajectoryOptions o;
    o.calibration_dance_s = 12.0;
    const Trajectory t = Build(*DemoRoute(name), o);
    Kinematics prev = t.At(t.start_t_ns());
    for (int64_t ns = t.start_t_ns() + 10'000'000; ns <= t.end_t_ns(); ns += 10'000'000) {
      const Kinematics k = t.At(ns);
      ASSERT_LT((k.position_m - prev.position_m).head<2>().norm(), 0.03) << name << " at " << ns;
      ASSERT_LT(std::abs(k.position_m.z() - prev.position_m.z()), 0.02) << name;
      ASSERT_LT(std::abs(core::geo::WrapPi(k.heading_rad - prev.heading_rad)), 0.035) << name;
      ASSERT_GE(k.distance_m, prev.distance_m - 1e-9) << name;
      ASSERT_GE(k.steps, prev.steps);
      prev = k;
    }
  }
}

// The environments a trajectory passes through, in order, and the distance
// walked in the semi-open and indoor ones.
struct Environments {
  std::vector<EnvironmentClass> sequence;
  double semi_open_m = 0.0, indoor_m = 0.0;
};

Environments EnvironmentsAlong(const Trajectory& t) {
  const Campus c = DemoCampus();
  Environments e;
  double prev_d = 0.0;
  for (int64_t ns = t.start_t_ns(); ns <= t.end_t_ns(); ns += 50'000'000) {
    const Kinematics k = t.At(ns);
    const EnvironmentClass env = c.EnvironmentAt(k.position_m.head<2>());
    if (e.sequence.empty() || e.sequence.back() != env) e.sequence.push_back(env);
    if (env == EnvironmentClass::kSemiOpen) e.semi_open_m += k.distance_m - prev_d;
    if (env == EnvironmentClass::kIndoor) e.indoor_m += k.distance_m - prev_d;
    prev_d = k.distance_m;
  }
  return e;
}

TEST(SimTrajectory, MixedRouteEndsIndoorsAfterThePassage) {
  const Trajectory t = Build(MixedRoute());
  const auto [sequence, semi_open_m, indoor_m] = EnvironmentsAlong(t);
  using E = EnvironmentClass;
  EXPECT_EQ(sequence, (std::vector<E>{E::kOpen, E::kNearBuilding, E::kSemiOpen, E::kIndoor}));
  EXPECT_NEAR(semi_open_m, 36.0, 1.0);
  EXPECT_GT(indoor_m, 35.0);
  EXPECT_LT(indoor_m, 50.0);
  EXPECT_GT(t.length_m(), 280.0);
  EXPECT_LT(t.length_m(), 295.0);
  EXPECT_EQ(t.At(t.end_t_ns()).activity, Activity::kStanding);  // at door 104
}

TEST(SimTrajectory, CampusTourCrossesAllEnvironments) {
  const Trajectory t = Build(CampusTourRoute());
  const auto [sequence, semi_open_m, indoor_m] = EnvironmentsAlong(t);
  using E = EnvironmentClass;
  EXPECT_EQ(sequence, (std::vector<E>{E::kOpen, E::kNearBuilding, E::kSemiOpen, E::kIndoor,
                                      E::kNearBuilding, E::kOpen}));
  EXPECT_NEAR(semi_open_m, 36.0, 1.0);
  EXPECT_GT(indoor_m, 90.0);
  EXPECT_GT(t.length_m(), 400.0);
  EXPECT_LT(t.length_m(), 500.0);
}

TEST(SimTrajectory, TwoFloorClimbsStairsAndRidesTheLiftDown) {
  const Trajectory t = Build(TwoFloorRoute());
  double max_h = 0.0;
  bool stairs = false;
  int64_t lift_begin = -1, lift_end = -1;
  double prev_lift_h = 1e9;
  Eigen::Vector2d lift_pos = Eigen::Vector2d::Zero();
  for (int64_t ns = t.start_t_ns(); ns <= t.end_t_ns(); ns += 20'000'000) {
    const Kinematics k = t.At(ns);
    max_h = std::max(max_h, k.position_m.z());
    stairs |= k.activity == Activity::kStairs;
    if (k.activity == Activity::kLift) {
      if (lift_begin < 0) {
        lift_begin = ns;
        lift_pos = k.position_m.head<2>();
      }
      lift_end = ns;
      EXPECT_LE(k.position_m.z(), prev_lift_h + 1e-9);  // going down
      EXPECT_LT((k.position_m.head<2>() - lift_pos).norm(), 1e-9);
      prev_lift_h = k.position_m.z();
    }
  }
  EXPECT_TRUE(stairs);
  EXPECT_DOUBLE_EQ(max_h, 4.0);
  ASSERT_GE(lift_begin, 0);
  EXPECT_NEAR(t.At(lift_begin).position_m.z(), 4.0, 1e-9);
  EXPECT_NEAR(t.At(lift_end).position_m.z(), 0.0, 1e-9);
  EXPECT_NEAR(lift_pos.x(), 4.0, 1e-9);
  EXPECT_NEAR(lift_pos.y(), 17.0, 1e-9);
  // The walker turned round before riding: facing south, the lift door.
  EXPECT_NEAR(t.At(lift_begin).heading_rad, core::geo::kPi, 1e-6);
  // Stair steps are short (the tread); a step leaving a flight may be longer.
  int stair_steps = 0;
  double stair_length = 0.0;
  for (const StepEvent& e : t.steps()) {
    if (e.motion == Motion::kStairs) {
      ++stair_steps;
      stair_length += e.length_m;
    }
  }
  EXPECT_GE(stair_steps, 20);
  EXPECT_NEAR(stair_length / stair_steps, 0.3, 0.05);
  EXPECT_NEAR(t.At(t.end_t_ns()).position_m.z(), 0.0, 1e-12);
}

TEST(SimTrajectory, PauseAndPivotStopTheSteps) {
  const Trajectory t = Build(CampusTourRoute());
  bool pivot = false, standing_mid = false;
  for (int64_t ns = t.start_t_ns() + 5'000'000'000; ns < t.end_t_ns() - 3'000'000'000;
       ns += 50'000'000) {
    const Kinematics k = t.At(ns);
    if (k.activity == Activity::kPivot) {
      pivot = true;
      EXPECT_LT(k.velocity_mps.norm(), 1e-12);
    }
    standing_mid |= k.activity == Activity::kStanding;
  }
  EXPECT_TRUE(pivot);
  EXPECT_TRUE(standing_mid);  // the 3 s pause at door 104
}

TEST(SimTrajectory, DeterministicInTheSeed) {
  const Trajectory a = Build(IndoorCorridorRoute(), {}, 42);
  const Trajectory b = Build(IndoorCorridorRoute(), {}, 42);
  const Trajectory c = Build(IndoorCorridorRoute(), {}, 43);
  ASSERT_EQ(a.steps().size(), b.steps().size());
  for (size_t i = 0; i < a.steps().size(); ++i) {
    EXPECT_EQ(a.steps()[i].t_ns, b.steps()[i].t_ns);
    EXPECT_EQ(a.steps()[i].length_m, b.steps()[i].length_m);
  }
  EXPECT_NE(a.steps()[5].t_ns, c.steps()[5].t_ns);
  EXPECT_NEAR(a.length_m(), c.length_m(), 1e-9);  // geometry does not depend on the seed
}

TEST(SimTrajectory, WalkerOptions) {
  TrajectoryOptions o;
  o.walker = RandomWalker(3);
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_GE(o.walker.step_length_m, 0.65);
  EXPECT_LE(o.walker.step_length_m, 0.80);
  EXPECT_GE(o.walker.step_frequency_hz, 1.6);
  EXPECT_LE(o.walker.step_frequency_hz, 2.0);
  const Trajectory t = Build(OutdoorLoopRoute(), o);
  const double cadence = static_cast<double>(t.steps().size()) / t.duration_s();
  EXPECT_GT(cadence, 1.3);  // including the standstills
  o.walker.step_length_m = 5.0;
  EXPECT_FALSE(o.Validate().ok());
  TrajectoryOptions pocket_dance;
  pocket_dance.carry = Carry::kPocket;
  pocket_dance.calibration_dance_s = 10.0;
  EXPECT_FALSE(pocket_dance.Validate().ok());
  EXPECT_FALSE(Trajectory::Build(OutdoorLoopRoute(), pocket_dance, 1, 0).ok());
}

TEST(SimTrajectory, FlatPhoneAttitudeFollowsTheHeading) {
  const Trajectory t = Build(OutdoorLoopRoute());
  for (int64_t ns = t.start_t_ns(); ns <= t.end_t_ns(); ns += 250'000'000) {
    const Kinematics k = t.At(ns);
    // Screen up within the hold pitch and sway; top edge along the walk.
    EXPECT_GT(k.R_enu_body(2, 2), std::cos(6.0 * kDeg));
    const Eigen::Vector3d top = k.R_enu_body.col(1);
    const double yaw = std::atan2(top.x(), top.y());
    EXPECT_LT(std::abs(core::geo::WrapPi(yaw - k.heading_rad)), 2.5 * kDeg);
  }
}

TEST(SimTrajectory, PocketPhoneIsUpright) {
  TrajectoryOptions o;
  o.carry = Carry::kPocket;
  const Trajectory t = Build(IndoorCorridorRoute(), o);
  for (int64_t ns = t.start_t_ns(); ns <= t.end_t_ns(); ns += 250'000'000) {
    const Kinematics k = t.At(ns);
    EXPECT_GT(k.R_enu_body(2, 1), std::cos(30.0 * kDeg));  // body y (top edge) up
  }
}

}  // namespace
}  // namespace seamnav::sim
