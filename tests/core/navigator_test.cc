#include "core/navigator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

namespace seamnav::core {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A phone held flat walking a square: straight legs of `leg_s` seconds, then a
// right turn of 90 degrees over 1.5 s. Accelerometer, gyroscope and
// magnetometer at `rate_hz`.
struct SquareWalk {
  double rate_hz = 50;
  double step_hz = 1.8;
  double leg_s = 20;
  double turn_s = 1.5;
  int legs = 4;
  bool with_gyro = true;
  bool with_mag = true;
  unsigned seed = 5;
  // Until this time the field the phone sees is turned by disturbance_deg
  // (steel at the start of the walk, as in a museum's entrance hall).
  double disturbed_until_s = 0.0;
  double disturbance_deg = 0.0;
  // A light sensor at 5 Hz reading this (lamps indoors); unset: none.
  std::optional<double> light_lux;

  double duration_s() const { return legs * (leg_s + turn_s) + 5; }

  template <typename F>
  void Run(F&& f) const {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    const int count = static_cast<int>(duration_s() * rate_hz);
    double psi = 0.0;  // true heading, clockwise from north
    for (int k = 0; k < count; ++k) {
      const double t = k / rate_hz;
      const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
      const double cycle = leg_s + turn_s;
      const double in_cycle = std::fmod(t, cycle);
      const bool turning = in_cycle >= leg_s && t < legs * cycle;
      const bool walking = t < legs * cycle;
      const double vert = walking ? 2.0 * std::sin(2 * kPi * step_hz * t) : 0.0;
      f(AccelSample{t_ns, {0.1 * n(rng), 0.1 * n(rng), 9.81 + vert + 0.1 * n(rng)}});
      // Right turn (clockwise from above) = negative rate about the screen normal.
      const double wz = turning ? -(kPi / 2) / turn_s : 0.0;
      psi -= wz / rate_hz;
      if (light_lux && k % static_cast<int>(rate_hz / 5) == 0) {
        f(LightSample{t_ns + 3'000'000, *light_lux});
      }
      if (with_gyro) {
        f(GyroSample{t_ns + 1'000'000, {0.02 * n(rng), 0.02 * n(rng), wz + 0.01 + 0.02 * n(rng)}});
      }
      if (with_mag) {
        // The Earth's field (20 uT north, 44 uT down) seen by a flat phone
        // whose top edge points along psi.
        const double bn = 20.0, bd = 44.0;
        const double seen = psi + (t < disturbed_until_s ? disturbance_deg * kPi / 180 : 0.0);
        f(MagSample{t_ns + 2'000'000,
                    {-bn * std::sin(seen) + 0.3 * n(rng), bn * std::cos(seen) + 0.3 * n(rng),
                     -bd + 0.3 * n(rng)},
                    std::nullopt});
      }
    }
  }
};

// The square walk's samples through `nav` (`before(t_ns)` ahead of each),
// flushed at the last one; the updates it gave.
std::vector<NavUpdate> Drive(const SquareWalk& w, Navigator& nav,
                             const std::function<void(int64_t)>& before = nullptr) {
  int64_t last = 0;
  w.Run([&](const auto& s) {
    if (before) before(s.t_ns);
    nav.Add(s);
    last = s.t_ns;
  });
  nav.Flush(last);
  std::vector<NavUpdate> out;
  nav.TakeUpdates(&out);
  return out;
}

std::vector<NavUpdate> RunWalk(const SquareWalk& w, std::optional<StartPose> start,
                               NavigatorOptions o = {}) {
  o.declination_deg = 0.0;  // the synthetic field has none
  Navigator nav(o);
  if (start) nav.SetStart(*start);
  return Drive(w, nav);
}

TEST(Navigator, SquareWalkClosesWithGatedGyroHeading) {
  SquareWalk w;
  const auto updates = RunWalk(w, StartPose{49.46, 11.11, 0.0, 2, 0.0});
  ASSERT_FALSE(updates.empty());
  const NavUpdate& last = updates.back();
  // 4 legs x 20 s x 1.8 steps/s = 144 steps (plus a few during the turns).
  EXPECT_NEAR(last.step_count, 4 * 21.5 * 1.8 - 6, 6);
  ASSERT_TRUE(last.east_m && last.north_m);
  // Each leg is ~25 m; the loop closes within a few metres.
  EXPECT_LT(std::hypot(*last.east_m, *last.north_m), 6.0);
  ASSERT_TRUE(last.heading_deg.has_value());
  const double h = *last.heading_deg;
  EXPECT_LT(std::min(h, 360 - h), 12.0);  // four right turns: back to north
  EXPECT_TRUE(last.lat_deg.has_value());
  EXPECT_EQ(last.floor, 2);
  ASSERT_TRUE(last.accuracy_m.has_value());
  EXPECT_GT(*last.accuracy_m, 2.0);
  // The first leg goes north, the second east (right turn from north).
  bool saw_east_leg = false;
  for (const auto& u : updates) {
    if (u.east_m && *u.east_m > 15 && std::abs(*u.north_m - 25) < 8) saw_east_leg = true;
  }
  EXPECT_TRUE(saw_east_leg);
}

// The update nearest to t_s.
const NavUpdate& At(const std::vector<NavUpdate>& updates, double t_s) {
  const int64_t t_ns = static_cast<int64_t>(t_s * 1e9);
  return *std::min_element(updates.begin(), updates.end(), [&](const auto& a, const auto& b) {
    return std::llabs(a.t_ns - t_ns) < std::llabs(b.t_ns - t_ns);
  });
}

TEST(Navigator, HeadingOffsetLearnedOverTheWalkTurnsThePathBack) {
  // No start heading, and the first seconds' field is turned by 100 deg: the
  // initial magnetic heading is 100 deg wrong. The clean field of the rest of
  // the walk moves the offset back, and the whole path since the start turns
  // with it.
  SquareWalk w;
  w.disturbed_until_s = 3.0;
  w.disturbance_deg = 100.0;
  w.light_lux = 150.0;  // indoors
  const StartPose start{49.46, 11.11, 0.0, 0, std::nullopt};
  const auto learned = RunWalk(w, start);
  NavigatorOptions fixed;
  fixed.learn_heading_offset = false;
  const auto paper = RunWalk(w, start, fixed);
  // The corners of the square (legs of ~25 m: north, east, south, west).
  const double corners[][3] = {{21.0, 0.0, 25.2}, {42.5, 25.2, 25.2}, {64.0, 25.2, 0.0}};
  for (const auto& c : corners) {
    const NavUpdate& u = At(learned, c[0]);
    const NavUpdate& p = At(paper, c[0]);
    ASSERT_TRUE(u.east_m && p.east_m);
    // Past the first leg the offset is learned: within a few metres (the
    // synthetic gyro has a bias and each turn its error).
    if (c[0] > 30) {
      EXPECT_LT(std::hypot(*u.east_m - c[1], *u.north_m - c[2]), 7.0) << "t " << c[0];
    }
    // The paper's heading, fixed at the start, keeps the whole walk turned.
    EXPECT_GT(std::hypot(*p.east_m - c[1], *p.north_m - c[2]), 20.0) << "t " << c[0];
  }
  const NavUpdate& end = learned.back();
  EXPECT_EQ(end.mode, detect::Mode::kIndoor);
  ASSERT_TRUE(end.heading_deg && end.heading_absolute);
  EXPECT_LT(std::min(*end.heading_deg, 360 - *end.heading_deg), 10.0);
  // Its accuracy says how well the offset is known: tighter at the end of the
  // walk than after its first steps, relative to the distance from the start.
  const NavUpdate& early = At(learned, 6.0);
  ASSERT_TRUE(early.accuracy_m && end.accuracy_m && early.north_m);
  const double early_d = std::hypot(*early.east_m, *early.north_m);
  const double far_d = std::hypot(*At(learned, 42.5).east_m, *At(learned, 42.5).north_m);
  EXPECT_LT(*At(learned, 42.5).accuracy_m / far_d, *early.accuracy_m / early_d);
}

TEST(Navigator, AStartHeadingHoldsAgainstABuildingsBentField) {
  // A door start with the right heading, in a building whose field is bent
  // 20 deg the same way along the whole walk: the walk's magnetic evidence
  // moves the heading only a little (the evidence floor); without the floor
  // it would take the field's word over the door's.
  SquareWalk w;
  w.disturbed_until_s = 1e9;
  w.disturbance_deg = 20.0;
  w.light_lux = 150.0;
  const StartPose door{49.46, 11.11, 0.0, 0, 0.0};
  const auto floored = RunWalk(w, door);
  NavigatorOptions o;
  o.offset_evidence_floor_deg = 0.0;
  const auto unfloored = RunWalk(w, door, o);
  // The far corner, (25, 25) m from the start, once most of the walk's
  // evidence is in.
  const NavUpdate& f = At(floored, 85.0 - 21.5 - 21.5 + 0.5);
  const NavUpdate& u = At(unfloored, 85.0 - 21.5 - 21.5 + 0.5);
  ASSERT_TRUE(f.east_m && u.east_m);
  std::printf("far corner: floored (%.1f, %.1f), unfloored (%.1f, %.1f)\n", *f.east_m, *f.north_m,
              *u.east_m, *u.north_m);
  EXPECT_LT(std::hypot(*f.east_m - 25.2, *f.north_m - 25.2), 5.0);
  EXPECT_GT(std::hypot(*u.east_m - 25.2, *u.north_m - 25.2), 8.0);
  const auto heading_error = [](const NavUpdate& x) {
    const double h = *x.heading_deg;
    return std::min(h, 360 - h);
  };
  EXPECT_LT(heading_error(floored.back()), 6.0);
  EXPECT_GT(heading_error(unfloored.back()), 8.0);
}

// A phone held level by a walker heading north: 50 Hz accelerometer and
// gyroscope for `seconds`, the vertical acceleration vert(t) on gravity,
// noise from `seed`.
std::vector<NavUpdate> RunVertical(const NavigatorOptions& o, double seconds, uint32_t seed,
                                   const std::function<double(double)>& vert) {
  Navigator nav(o);
  nav.SetStart(StartPose{49.46, 11.11, 0.0, 0, 0.0});
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  const double rate = 50;
  int64_t last = 0;
  for (int k = 0; k < static_cast<int>(seconds * rate); ++k) {
    const double t = k / rate;
    const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    nav.Add(AccelSample{t_ns, {0.1 * n(rng), 0.1 * n(rng), 9.81 + vert(t) + 0.1 * n(rng)}});
    nav.Add(GyroSample{t_ns + 1'000'000, {0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng)}});
    last = t_ns + 1'000'000;
  }
  nav.Flush(last);
  std::vector<NavUpdate> out;
  nav.TakeUpdates(&out);
  return out;
}

// A visitor standing at an exhibit, handling the phone: one step-like swing
// (a single cycle at 1.8 Hz) every 2.5 s for 40 s, then 20 s of walking north.
std::vector<NavUpdate> RunStandingThenWalking(const NavigatorOptions& o) {
  const double f = 1.8;
  return RunVertical(o, 60, 11, [f](double t) {
    if (t >= 40) return 2.0 * std::sin(2 * kPi * f * t);
    const double in = std::fmod(t, 2.5);
    return t > 5 && in < 1.0 / f ? 2.0 * std::sin(2 * kPi * f * in) : 0.0;
  });
}

TEST(Navigator, StepsOutsideAWalkingBoutAreNotWalked) {
  const auto gated = RunStandingThenWalking(NavigatorOptions{});
  NavigatorOptions every;
  every.dr_min_bout_steps = 1;
  const auto paper = RunStandingThenWalking(every);
  const NavUpdate& g = At(gated, 39.5);
  const NavUpdate& p = At(paper, 39.5);
  ASSERT_TRUE(g.north_m && p.north_m);
  // The swings are counted as steps either way...
  EXPECT_GE(g.step_count, 10);
  EXPECT_EQ(g.step_count, p.step_count);
  // ...but only the paper's dead reckoning walks them.
  EXPECT_LT(std::hypot(*g.east_m, *g.north_m), 0.5);
  EXPECT_GT(std::hypot(*p.east_m, *p.north_m), 5.0);
  // The walk afterwards is walked in full: 20 s x 1.8 steps/s x ~0.7 m.
  const NavUpdate& ge = gated.back();
  const NavUpdate& pe = paper.back();
  EXPECT_NEAR(*ge.north_m, *pe.north_m - *p.north_m, 1.5);
  EXPECT_GT(*ge.north_m, 20.0);
}

// Two bouts of walking north (1.8 steps/s), 10 s each, with 3 s standing
// between them.
std::vector<NavUpdate> RunTwoBouts(const NavigatorOptions& o) {
  const double f = 1.8;
  return RunVertical(o, 23, 5, [f](double t) {
    const bool walking = t < 10 || t >= 13;
    return walking ? 2.0 * std::sin(2 * kPi * f * t) : 0.0;
  });
}

// Gait initiation: the first two steps of a bout begun from standing are
// walked at 0.6 and 0.8 of the model's length, in each bout; the rest as the
// model says (the mid-walk hand-over from the outdoor filter, where the bout
// begins while walking, is IndoorHandoverKeepsTheOutputAndATurnUnderWay).
TEST(Navigator, TheFirstStepsFromStandingAreShorter) {
  const auto shortened = RunTwoBouts(NavigatorOptions{});
  NavigatorOptions steady;
  steady.dr_first_step_scale = 1.0;
  steady.dr_second_step_scale = 1.0;
  const auto full = RunTwoBouts(steady);
  ASSERT_FALSE(shortened.empty());
  ASSERT_FALSE(full.empty());
  const NavUpdate& s = shortened.back();
  const NavUpdate& f = full.back();
  ASSERT_TRUE(s.north_m && f.north_m);
  EXPECT_EQ(s.step_count, f.step_count);
  EXPECT_GT(*f.north_m, 20.0);
  // Each bout loses 0.4 + 0.2 of a step.
  const double step_m = f.step_length_m;
  EXPECT_GT(step_m, 0.4);
  EXPECT_NEAR(*f.north_m - *s.north_m, 2 * 0.6 * step_m, 0.15 * step_m);
  // The first bout alone, before the pause: 0.6 of a step.
  const NavUpdate& s1 = At(shortened, 11.5);
  const NavUpdate& f1 = At(full, 11.5);
  ASSERT_TRUE(s1.north_m && f1.north_m);
  EXPECT_NEAR(*f1.north_m - *s1.north_m, 0.6 * f1.step_length_m, 0.15 * step_m);
}

TEST(Navigator, SmoothUpdatesTurnsEachAnchorsPathByItsLastOffset) {
  // Anchor 1 at (0, 0): a point 10 m north with no offset applied yet, then
  // the anchor's last point with 90 deg applied. Anchor 2 at (5, 5) ends
  // where it started. A fused point has no anchor.
  auto dr = [](int64_t id, double ae, double an, double off_deg, double e, double n) {
    NavUpdate u;
    u.east_m = e;
    u.north_m = n;
    u.lat_deg = 49.46;
    u.lon_deg = 11.11;
    u.heading_deg = 0.0;
    u.heading_absolute = true;
    u.dr_anchor = NavUpdate::DrAnchor{id, ae, an, off_deg * kPi / 180};
    return u;
  };
  std::vector<NavUpdate> walk = {dr(1, 0, 0, 0, 0, 10), dr(1, 0, 0, 90, 20, 0),
                                 dr(2, 5, 5, 30, 5, 8), dr(2, 5, 5, 30, 6, 9)};
  NavUpdate fused;
  fused.east_m = 3.0;
  fused.north_m = 4.0;
  walk.push_back(fused);
  SmoothUpdates(&walk);
  // (0, 10) turned 90 deg clockwise about the anchor: (10, 0), heading east.
  EXPECT_NEAR(*walk[0].east_m, 10.0, 1e-9);
  EXPECT_NEAR(*walk[0].north_m, 0.0, 1e-9);
  EXPECT_NEAR(*walk[0].heading_deg, 90.0, 1e-9);
  // lat/lon moved by the same shift: 10 m east, 10 m south.
  EXPECT_NEAR((*walk[0].lon_deg - 11.11) * 111320 * std::cos(49.46 * kPi / 180), 10.0, 0.05);
  EXPECT_NEAR((*walk[0].lat_deg - 49.46) * 111200, -10.0, 0.1);
  EXPECT_NEAR(walk[0].dr_anchor->offset_rad, kPi / 2, 1e-12);
  // Points already at their anchor's last offset, and fused points, stay.
  EXPECT_EQ(*walk[1].east_m, 20.0);
  EXPECT_EQ(*walk[2].east_m, 5.0);
  EXPECT_EQ(*walk[3].north_m, 9.0);
  EXPECT_EQ(*walk[4].east_m, 3.0);
  // Smoothing a smoothed stretch again changes nothing while its lagged
  // offset is one (here every point is within the lag of its anchor's last).
  const auto once = walk;
  SmoothUpdates(&walk);
  EXPECT_EQ(*walk[0].east_m, *once[0].east_m);
}

// The fixed lag: a walk north at 1 m/s (in the gyro's frame) whose offset is
// learned to be 30 deg at 50 s. With a 20 s lag the first 29 s keep the 0 deg
// they were walked with (the offset 20 s later was still 0); from 30 s on the
// walk is turned by 30 deg, from where it had got to. A lag longer than the
// walk turns everything by the last offset.
TEST(Navigator, SmoothUpdatesDrawsEachStretchWithTheOffsetHeldALagLater) {
  std::vector<NavUpdate> walk;
  for (int t = 0; t <= 100; ++t) {
    const double offset = t < 50 ? 0.0 : kPi / 6;
    const TurnedPoint live = TurnAboutAnchor(0, 0, offset, 0, t, std::nullopt, std::nullopt);
    NavUpdate u;
    u.t_ns = int64_t{t} * 1'000'000'000;
    u.east_m = live.east_m;
    u.north_m = live.north_m;
    u.heading_deg = offset * 180 / kPi;
    u.heading_absolute = true;
    u.dr_anchor = NavUpdate::DrAnchor{1, 0, 0, offset};
    walk.push_back(u);
  }
  auto lagged = walk;
  SmoothUpdates(&lagged, 20'000'000'000);
  auto at = [&](int t) { return lagged[static_cast<size_t>(t)]; };
  EXPECT_NEAR(*at(10).east_m, 0.0, 1e-9);
  EXPECT_NEAR(*at(10).north_m, 10.0, 1e-9);
  EXPECT_NEAR(*at(29).north_m, 29.0, 1e-9);
  EXPECT_NEAR(*at(29).heading_deg, 0.0, 1e-9);
  // 40 s: 11 m on from (0, 29) at 30 deg; the live track had not turned yet.
  EXPECT_NEAR(*at(40).east_m, 11 * 0.5, 1e-9);
  EXPECT_NEAR(*at(40).north_m, 29 + 11 * std::sqrt(3.0) / 2, 1e-9);
  EXPECT_NEAR(*at(40).heading_deg, 30.0, 1e-9);
  EXPECT_NEAR(at(40).dr_anchor->offset_rad, kPi / 6, 1e-12);
  EXPECT_NEAR(*walk[40].east_m, 0.0, 1e-9);
  EXPECT_NEAR(*at(100).east_m, 71 * 0.5, 1e-9);
  EXPECT_NEAR(*at(100).north_m, 29 + 71 * std::sqrt(3.0) / 2, 1e-9);
  // A lag beyond the walk: the last offset for all, as the live end is.
  auto whole = walk;
  SmoothUpdates(&whole, 1'000'000'000'000);
  EXPECT_NEAR(*whole[10].east_m, 10 * 0.5, 1e-9);
  EXPECT_NEAR(*whole[100].east_m, *walk[100].east_m, 1e-9);
  EXPECT_NEAR(*whole[100].north_m, *walk[100].north_m, 1e-9);
}

TEST(Navigator, DeadReckonedUpdatesCarryTheirAnchor) {
  SquareWalk w;
  w.disturbed_until_s = 3.0;
  w.disturbance_deg = 100.0;
  w.light_lux = 150.0;
  const auto updates = RunWalk(w, StartPose{49.46, 11.11, 0.0, 0, std::nullopt});
  int with_anchor = 0;
  for (const auto& u : updates) with_anchor += u.dr_anchor.has_value();
  EXPECT_GT(with_anchor, static_cast<int>(updates.size()) / 2);
  // The offset learned over the walk is what the first leg is smoothed with:
  // its end, ~25 m north, comes out within a few metres.
  auto smoothed = updates;
  SmoothUpdates(&smoothed);
  const NavUpdate& leg = At(smoothed, 21.0);
  ASSERT_TRUE(leg.east_m);
  EXPECT_LT(std::hypot(*leg.east_m - 0.0, *leg.north_m - 25.2), 7.0);
}

TEST(Navigator, UpdatesEverySecondAndEveryStepInTimeOrder) {
  SquareWalk w;
  const auto updates = RunWalk(w, std::nullopt);
  int ticks = 0, steps = 0;
  for (size_t i = 0; i < updates.size(); ++i) {
    if (updates[i].trigger == NavUpdate::Trigger::kTick) ++ticks;
    if (updates[i].trigger == NavUpdate::Trigger::kStep) ++steps;
    if (i > 0) {
      EXPECT_GE(updates[i].t_ns, updates[i - 1].t_ns);
    }
  }
  EXPECT_NEAR(ticks, w.duration_s(), 2);
  EXPECT_EQ(steps, updates.back().step_count);
  // No geographic start: local position, no lat/lon, no accuracy.
  EXPECT_FALSE(updates.back().lat_deg.has_value());
  EXPECT_FALSE(updates.back().accuracy_m.has_value());
  EXPECT_TRUE(updates.back().east_m.has_value());
}

TEST(Navigator, AccelerometerOnlyStillCountsSteps) {
  SquareWalk w;
  w.with_gyro = false;
  w.with_mag = false;
  const auto updates = RunWalk(w, std::nullopt);
  ASSERT_FALSE(updates.empty());
  EXPECT_GT(updates.back().step_count, 130);
  EXPECT_FALSE(updates.back().east_m.has_value());
  EXPECT_FALSE(updates.back().heading_deg.has_value());
  EXPECT_EQ(updates.back().decision.mag, detect::Vote::kUnusable);
}

TEST(Navigator, DeterministicAndRejectsNonFinite) {
  SquareWalk w;
  const auto a = RunWalk(w, std::nullopt);
  const auto b = RunWalk(w, std::nullopt);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].t_ns, b[i].t_ns);
    EXPECT_EQ(a[i].east_m, b[i].east_m);
    EXPECT_EQ(a[i].heading_deg, b[i].heading_deg);
  }
  Navigator nav;
  nav.Add(AccelSample{0, {NAN, 0, 9.8}});
  nav.Add(GyroSample{0, {INFINITY, 0, 0}});
  nav.Add(LightSample{0, -5});
  EXPECT_EQ(nav.stats().rejected, 3);
}

// Facing north at 32 N 118 E, known to 0.5 m.
StartPose NorthFacingStart() {
  StartPose start;
  start.lat_deg = 32.0;
  start.lon_deg = 118.0;
  start.heading_deg = 0.0;
  start.accuracy_m = 0.5;
  return start;
}

// A phone held flat walking north at 1.3 m/s (1.8 steps/s) for 40 s after 4 s
// standing, then standing 8 s, with exact GNSS fixes at 1 Hz (HDOP 0.8) and
// the Earth's field: the outdoor EKF runs. The step detector reports each
// step ~1.6 s late.
struct NorthWalk {
  double from_s = 4.0, walk_s = 44.0, end_s = 52.0, speed_mps = 1.3, step_hz = 1.8;
  double NorthAt(double t) const {
    return speed_mps * std::clamp(t - from_s, 0.0, walk_s - from_s);
  }

  // Worst |north error| of the fused output while walking (after 15 s), and
  // the last update.
  void Run(const NavigatorOptions& o, double* worst_walking_m, std::optional<NavUpdate>* last,
           int64_t* gnss_applied) const {
    Navigator nav(o);
    const geo::LocalFrame frame({32.0, 118.0, 10.0});
    nav.SetStart(NorthFacingStart());
    std::mt19937 rng(3);
    std::normal_distribution<double> n(0, 1);
    std::vector<NavUpdate> updates;
    *worst_walking_m = 0.0;
    for (int k = 0; k < static_cast<int>(end_s * 50); ++k) {
      const double t = k / 50.0;
      const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
      const double vert = t >= from_s && t < walk_s ? 2.0 * std::sin(2 * kPi * step_hz * t) : 0.0;
      nav.Add(AccelSample{t_ns, {0.05 * n(rng), 0.05 * n(rng), 9.81 + vert + 0.05 * n(rng)}});
      nav.Add(GyroSample{t_ns + 1'000'000, {0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng)}});
      nav.Add(MagSample{t_ns + 2'000'000,
                        {0.2 * n(rng), 20.0 + 0.2 * n(rng), -44.0 + 0.2 * n(rng)},
                        std::nullopt});
      if (k % 50 == 25) {
        GnssFix f;
        f.t_ns = t_ns + 3'000'000;
        f.valid = true;
        const geo::Geodetic g = frame.ToGeodetic({0.0, NorthAt(t), 0.0});
        f.lat_deg = g.lat_deg;
        f.lon_deg = g.lon_deg;
        f.hdop = 0.8;
        f.satellites_used = 10;
        nav.Add(f);
      }
      nav.TakeUpdates(&updates);
      for (const NavUpdate& u : updates) {
        const double ut = static_cast<double>(u.t_ns) * 1e-9;
        if (u.source == PositionSource::kFused && ut > from_s + 15.0 && ut < walk_s - 1.0) {
          *worst_walking_m = std::max(*worst_walking_m, std::abs(*u.north_m - NorthAt(ut)));
        }
        *last = u;
      }
      updates.clear();
    }
    *gnss_applied = nav.stats().gnss_applied;
  }
};

TEST(Navigator, StepsAndFixesInTimeOrderNeitherLagNorOvershoot) {
  NavigatorOptions o;
  o.declination_deg = 0.0;
  const NorthWalk w;
  double worst_m = 0.0;
  std::optional<NavUpdate> last;
  int64_t applied = 0;
  w.Run(o, &worst_m, &last, &applied);
  ASSERT_TRUE(last.has_value());
  EXPECT_EQ(last->mode, detect::Mode::kOutdoor);
  EXPECT_EQ(last->source, PositionSource::kFused);
  ASSERT_TRUE(last->north_m.has_value());
  // Walking: the output is the present, not the state at the last step.
  EXPECT_LT(worst_m, 0.5);
  // Standing: no overshoot by the steps that were still inside the detector.
  EXPECT_NEAR(*last->north_m, w.NorthAt(w.walk_s), 0.5);
  EXPECT_NEAR(*last->east_m, 0.0, 0.5);
  EXPECT_GT(applied, 40);
  // Without carrying the output forward it is the state at the last step,
  // the detector's latency (~1.6 s, 2 m) behind; the end is the same.
  o.compensate_step_latency = false;
  w.Run(o, &worst_m, &last, &applied);
  EXPECT_GT(worst_m, 1.5);
  EXPECT_NEAR(*last->north_m, w.NorthAt(w.walk_s), 0.5);
}

// A walk north with GNSS that goes indoors: from 20 s the receiver reports
// no fix and the magnetometer is gone (disturbed), a right turn of 90 deg
// over 1.5 s starts at 20.4 s and is under way when the GNSS vote turns
// indoor (the first no-fix report, 20.5 s, at the tick of 21 s), then east
// until 36 s and standing to 42 s. Returns every update and the true
// position at each sample time.
struct IndoorHandover {
  double from_s = 2.0, fixes_until_s = 20.0, turn_at_s = 20.4, turn_s = 1.5, walk_s = 36.0,
         end_s = 42.0, speed_mps = 1.3, step_hz = 1.8;

  std::vector<NavUpdate> Run(std::vector<std::pair<int64_t, Eigen::Vector2d>>* truth) const {
    NavigatorOptions o;
    o.declination_deg = 0.0;
    Navigator nav(o);
    const geo::LocalFrame frame({32.0, 118.0, 10.0});
    nav.SetStart(NorthFacingStart());
    std::mt19937 rng(4);
    std::normal_distribution<double> n(0, 1);
    std::vector<NavUpdate> updates;
    Eigen::Vector2d p(0.0, 0.0);
    double psi = 0.0;
    const double dt = 1.0 / 50.0;
    for (int k = 0; k < static_cast<int>(end_s * 50); ++k) {
      const double t = k * dt;
      const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
      const bool walking = t >= from_s && t < walk_s;
      const bool turning = t >= turn_at_s && t < turn_at_s + turn_s;
      const double wz = turning ? -(kPi / 2) / turn_s : 0.0;  // right turn
      if (walking) p += speed_mps * dt * Eigen::Vector2d(std::sin(psi), std::cos(psi));
      psi -= wz * dt;
      truth->push_back({t_ns, p});
      const double vert = walking ? 2.0 * std::sin(2 * kPi * step_hz * t) : 0.0;
      nav.Add(AccelSample{t_ns, {0.05 * n(rng), 0.05 * n(rng), 9.81 + vert + 0.05 * n(rng)}});
      nav.Add(GyroSample{t_ns + 1'000'000, {0.01 * n(rng), 0.01 * n(rng), wz + 0.01 * n(rng)}});
      // Indoors the field is disturbed: no magnetometer there, so only the
      // gyro can follow the turn.
      if (t < fixes_until_s) {
        nav.Add(MagSample{t_ns + 2'000'000,
                          {-20.0 * std::sin(psi) + 0.2 * n(rng),
                           20.0 * std::cos(psi) + 0.2 * n(rng), -44.0 + 0.2 * n(rng)},
                          std::nullopt});
      }
      if (k % 50 == 25) {
        GnssFix f;
        f.t_ns = t_ns + 3'000'000;
        f.valid = t < fixes_until_s;
        const geo::Geodetic g = frame.ToGeodetic({p.x(), p.y(), 0.0});
        f.lat_deg = g.lat_deg;
        f.lon_deg = g.lon_deg;
        f.hdop = 0.8;
        f.satellites_used = 10;
        nav.Add(f);
      }
    }
    nav.Flush(truth->back().first);
    nav.TakeUpdates(&updates);
    return updates;
  }
};

TEST(Navigator, IndoorHandoverKeepsTheOutputAndATurnUnderWay) {
  const IndoorHandover w;
  std::vector<std::pair<int64_t, Eigen::Vector2d>> truth;
  const std::vector<NavUpdate> updates = w.Run(&truth);
  auto truth_at = [&](int64_t t_ns) {
    auto it = std::lower_bound(truth.begin(), truth.end(), t_ns,
                               [](const auto& a, int64_t t) { return a.first < t; });
    return it == truth.end() ? truth.back().second : it->second;
  };
  bool went_indoor = false;
  double worst_jump_m = 0.0, worst_indoor_m = 0.0;
  std::optional<Eigen::Vector2d> prev;
  int64_t prev_t = 0;
  for (const NavUpdate& u : updates) {
    if (!u.east_m) continue;
    const Eigen::Vector2d q(*u.east_m, *u.north_m);
    // Once walking (the first steps are known only after the detector's
    // latency, and the output then catches up with the walker).
    if (prev && u.t_ns > 8'000'000'000) {
      // Beyond the walk since the previous update.
      const double walked = w.speed_mps * static_cast<double>(u.t_ns - prev_t) * 1e-9;
      worst_jump_m = std::max(worst_jump_m, (q - *prev).norm() - walked);
    }
    prev = q;
    prev_t = u.t_ns;
    if (u.mode == detect::Mode::kIndoor) {
      went_indoor = true;
      worst_indoor_m = std::max(worst_indoor_m, (q - truth_at(u.t_ns)).norm());
    }
  }
  ASSERT_TRUE(went_indoor);
  const NavUpdate& last = updates.back();
  EXPECT_EQ(last.mode, detect::Mode::kIndoor);
  EXPECT_EQ(last.source, PositionSource::kDeadReckoning);
  // The hand-over from the EKF to dead reckoning does not jump back by the
  // steps still inside the step detector, and dead reckoning does not lag.
  EXPECT_LT(worst_jump_m, 0.8);
  EXPECT_LT(worst_indoor_m, 2.0);
  // The turn under way at the hand-over is applied in full: the walker
  // heads east and ends where the truth does.
  ASSERT_TRUE(last.heading_deg.has_value());
  EXPECT_NEAR(*last.heading_deg, 90.0, 6.0);
  EXPECT_LT((Eigen::Vector2d(*last.east_m, *last.north_m) - truth.back().second).norm(), 1.5);
}

// A building whose floor plan is a ring corridor 6 m wide around the square
// walk (legs of ~25 m: north, east, south, west from the start), its origin
// at the start.
// A corridor 6 m wide around a 20 m block: the square walk's legs.
map::FloorPlan RingPlan(int level) {
  map::FloorPlan fp;
  fp.level = level;
  fp.outlines.push_back({{-3, -3}, {29, -3}, {29, 29}, {-3, 29}});
  fp.obstacles.push_back({{3, 3}, {23, 3}, {23, 23}, {3, 23}});
  return fp;
}

// Building `id` at `at` with one level, 0, and its plan.
std::shared_ptr<const map::IndoorMap> OneLevelBuilding(const char* id, const StartPose& at,
                                                       map::FloorPlan plan) {
  map::Map m;
  map::Building b;
  b.id = id;
  b.origin = {at.lat_deg, at.lon_deg, 0.0};
  b.levels.push_back({0, "", std::nullopt, std::nullopt});
  b.floor_plans.push_back(std::move(plan));
  m.buildings.push_back(b);
  auto indoor = map::IndoorMap::Create(m);
  EXPECT_TRUE(indoor.ok()) << indoor.status().message();
  return std::make_shared<const map::IndoorMap>(std::move(*indoor));
}

std::shared_ptr<const map::IndoorMap> RingCorridor(const StartPose& at) {
  return OneLevelBuilding("ring", at, RingPlan(0));
}

std::vector<NavUpdate> RunWalkOnMap(const SquareWalk& w, const StartPose& start,
                                    std::shared_ptr<const map::IndoorMap> indoor,
                                    NavigatorOptions o = {}) {
  o.declination_deg = 0.0;
  Navigator nav(o);
  nav.SetIndoorMap(std::move(indoor));
  nav.SetStart(start);
  std::vector<NavUpdate> out = Drive(w, nav);
  EXPECT_TRUE(!o.map_matching || nav.map_matcher() != nullptr);
  return out;
}

TEST(Navigator, InsideAFloorPlansFootprintWithoutGnssOrLightIsIndoors) {
  // The clean, Earth-like field of the synthetic walk: Table I row 8 (only
  // M) calls it outdoor. On the plan the place vote says indoor.
  SquareWalk w;
  const StartPose start{49.46, 11.11, 0.0, std::nullopt, 0.0};
  auto count_indoor = [](const std::vector<NavUpdate>& us) {
    int indoor = 0, ticks = 0;
    for (const auto& u : us) {
      if (u.trigger != NavUpdate::Trigger::kTick) continue;
      ++ticks;
      indoor += u.mode == detect::Mode::kIndoor;
    }
    return std::pair{indoor, ticks};
  };
  const auto [off_indoor, off_ticks] = count_indoor(RunWalk(w, start));
  EXPECT_LT(off_indoor, off_ticks / 4);
  const auto on = RunWalkOnMap(w, start, RingCorridor(start));
  const auto [on_indoor, on_ticks] = count_indoor(on);
  EXPECT_GE(on_indoor, on_ticks - 1);
  EXPECT_EQ(on.back().decision.place, detect::Vote::kIndoor);
  EXPECT_GT(on.back().decision.place_depth_m, 0.5);
  // Switched off: the paper's decision again.
  NavigatorOptions o;
  o.place_vote = false;
  EXPECT_EQ(count_indoor(RunWalkOnMap(w, start, RingCorridor(start), o)).first, off_indoor);
}

TEST(Navigator, AnIndoorStartIsIndoorsUntilTheEvidenceHasArguedOtherwiseForTheHold) {
  // The synthetic walk's clean field makes M say outdoor from the first
  // evaluation on. Without `indoors` the first evaluation decides alone.
  SquareWalk w;
  StartPose start{49.46, 11.11, 0.0, std::nullopt, 0.0};
  auto first_ticks = [](const std::vector<NavUpdate>& us) {
    std::vector<std::pair<int64_t, detect::Mode>> ticks;
    for (const auto& u : us) {
      if (u.trigger == NavUpdate::Trigger::kTick) ticks.emplace_back(u.t_ns, u.mode);
    }
    return ticks;
  };
  const auto plain = first_ticks(RunWalk(w, start));
  ASSERT_GT(plain.size(), 6u);
  EXPECT_EQ(plain.front().second, detect::Mode::kOutdoor);
  start.indoors = true;
  const auto indoor = first_ticks(RunWalk(w, start));
  ASSERT_EQ(indoor.size(), plain.size());
  EXPECT_EQ(indoor.front().second, detect::Mode::kIndoor);
  // Not a vote: the field still argues outdoor, and after the hold it wins.
  const auto out = std::find_if(indoor.begin(), indoor.end(),
                                [](const auto& t) { return t.second == detect::Mode::kOutdoor; });
  ASSERT_NE(out, indoor.end());
  EXPECT_GE(out->first - indoor.front().first,
            static_cast<int64_t>((detect::DetectorOptions{}.hysteresis_outdoor_s - 1.0) * 1e9));
  EXPECT_EQ(indoor.back().second, detect::Mode::kOutdoor);
}

TEST(Navigator, MapMatchingHoldsAWrongStartHeadingInTheCorridor) {
  // No magnetometer, a start heading 25 deg wrong: dead reckoning walks the
  // square turned by 25 deg, through the inner block; the corridor keeps the
  // matched walk on the truth.
  SquareWalk w;
  w.with_mag = false;
  const StartPose start{49.46, 11.11, 0.0, std::nullopt, 25.0};
  // The truth at the end of the second leg: the far corner (~25, ~25).
  const double t_corner = 2 * (w.leg_s + w.turn_s) - w.turn_s / 2;
  NavigatorOptions no_matching;
  no_matching.map_matching = false;  // the place vote still calls it indoor
  const auto unmatched = RunWalkOnMap(w, start, RingCorridor(start), no_matching);
  const NavUpdate& dr = At(unmatched, t_corner);
  const auto matched = RunWalkOnMap(w, start, RingCorridor(start));
  const NavUpdate& mm = At(matched, t_corner);
  ASSERT_TRUE(dr.east_m && mm.east_m);
  EXPECT_EQ(dr.mode, detect::Mode::kIndoor);
  const double dr_err = std::hypot(*dr.east_m - 26, *dr.north_m - 26);
  const double mm_err = std::hypot(*mm.east_m - 26, *mm.north_m - 26);
  std::printf("  corner error: dead reckoning %.1f m, map matched %.1f m\n", dr_err, mm_err);
  EXPECT_GT(dr_err, 8.0);
  EXPECT_LT(mm_err, 0.4 * dr_err);
  // The matched walk never enters the inner block.
  for (const auto& u : matched) {
    if (!u.east_m) continue;
    EXPECT_FALSE(*u.east_m > 4 && *u.east_m < 22 && *u.north_m > 4 && *u.north_m < 22)
        << "at t " << u.t_ns * 1e-9 << ": " << *u.east_m << ", " << *u.north_m;
  }
  // With neither map matching nor the place vote, a map changes nothing.
  no_matching.place_vote = false;
  const auto plain = RunWalk(w, start);
  const auto off = RunWalkOnMap(w, start, RingCorridor(start), no_matching);
  ASSERT_EQ(off.size(), plain.size());
  for (size_t i = 0; i < off.size(); ++i) {
    EXPECT_EQ(off[i].east_m, plain[i].east_m);
    EXPECT_EQ(off[i].mode, plain[i].mode);
  }
}

TEST(Navigator, BetweenStepsTheMatchedWalkGoesOnAlongTheMatchersHeading) {
  // A start heading 25 deg wrong and no magnetometer: dead reckoning heads
  // 25 deg east of north on the first leg, and the corridor has the
  // particles correct it. Between two steps the position is carried forward
  // at the walker's pace: along the corrected heading, as the next step will
  // go, not along dead reckoning's.
  SquareWalk w;
  w.with_mag = false;
  const StartPose start{49.46, 11.11, 0.0, std::nullopt, 25.0};
  const auto matched = RunWalkOnMap(w, start, RingCorridor(start));
  double sum_deg = 0.0;
  int n = 0;
  for (size_t i = 0; i + 1 < matched.size(); ++i) {
    const NavUpdate& a = matched[i];
    const NavUpdate& b = matched[i + 1];
    const double t = a.t_ns * 1e-9;
    if (t < 8.0 || t > 17.0 || a.trigger != NavUpdate::Trigger::kStep ||
        b.trigger != NavUpdate::Trigger::kTick || !a.east_m || !b.east_m) {
      continue;
    }
    const double dx = *b.east_m - *a.east_m, dy = *b.north_m - *a.north_m;
    if (std::hypot(dx, dy) < 0.1) continue;
    sum_deg += std::atan2(dx, dy) * 180.0 / std::numbers::pi;
    ++n;
  }
  ASSERT_GE(n, 3);
  // Dead reckoning's direction is 25 deg; the particles' mean correction
  // over this stretch of the leg is about -11 deg (the corridor still lets
  // some of them lean).
  EXPECT_LT(std::abs(sum_deg / n), 20.0) << "carried " << sum_deg / n << " deg from north";
}

// A hall 200 m square around the start, nothing in it: no wall tells one
// heading from another.
std::shared_ptr<const map::IndoorMap> OpenHall(const StartPose& at) {
  map::FloorPlan fp;
  fp.level = 0;
  fp.outlines.push_back({{-100, -100}, {100, -100}, {100, 100}, {-100, 100}});
  return OneLevelBuilding("hall", at, std::move(fp));
}

// The track's direction from its position at t0_s to that at t1_s, degrees
// clockwise from north (the last update at or before each time).
double DirectionDeg(const std::vector<NavUpdate>& us, double t0_s, double t1_s) {
  std::optional<Eigen::Vector2d> a, b;
  for (const NavUpdate& u : us) {
    if (!u.east_m || !u.north_m) continue;
    const Eigen::Vector2d p(*u.east_m, *u.north_m);
    if (u.t_ns * 1e-9 <= t0_s) a = p;
    if (u.t_ns * 1e-9 <= t1_s) b = p;
  }
  EXPECT_TRUE(a && b && (*b - *a).norm() > 1.0);
  if (!a || !b) return std::numeric_limits<double>::quiet_NaN();
  return std::atan2(b->x() - a->x(), b->y() - a->y()) * 180.0 / kPi;
}

TEST(Navigator, TheCompassTurnsAMatchedWalkOffADoorsWrongHeadingWhereNoWallDoes) {
  // A door's heading 40 deg east of the walk's north, an honest compass: the
  // walk's offset barely moves (the door's 5 deg against the compass's
  // building-bias floor), but in open ground the particles' corrections
  // follow the compass, where without it nothing would turn them.
  SquareWalk w;
  w.legs = 1;
  const StartPose start{49.46, 11.11, 0.0, std::nullopt, 40.0};
  NavigatorOptions no_map;
  no_map.map_matching = false;
  const double dr = DirectionDeg(RunWalkOnMap(w, start, OpenHall(start), no_map), 10, 20);
  const double matched = DirectionDeg(RunWalkOnMap(w, start, OpenHall(start)), 10, 20);
  EXPECT_GT(dr, 30.0);
  EXPECT_LT(matched, dr - 3.0) << "dead reckoning " << dr << " deg";
  EXPECT_GT(matched, 0.0);
}

TEST(Navigator, TheCompassIsNeverTrustedBeyondTheBuildingsBias) {
  // No start heading: the walk's offset is the compass's own evidence, a
  // minute of agreeing magnetic samples whose mean is known to a degree or
  // two. But a building bends the field the same way along a corridor, so
  // the matcher gets it no sharper than the building's bias
  // (offset_evidence_floor_deg), and saying what the offset already says.
  SquareWalk w;
  w.legs = 1;
  const StartPose start{49.46, 11.11, 0.0, std::nullopt, std::nullopt};
  NavigatorOptions o;
  o.declination_deg = 0.0;
  Navigator nav(o);
  nav.SetIndoorMap(OpenHall(start));
  nav.SetStart(start);
  Drive(w, nav);
  ASSERT_NE(nav.map_matcher(), nullptr);
  const auto& compass = nav.map_matcher()->compass();
  ASSERT_TRUE(compass.has_value());
  EXPECT_NEAR(compass->sigma_rad, o.offset_evidence_floor_deg * kPi / 180.0, 1e-9);
  EXPECT_LT(std::abs(compass->dh_rad), 0.02);
}

// Building "ring2" at `at` with levels 0 and 1, 4 m apart (no plans yet).
map::Building TwoLevelBuilding(const StartPose& at) {
  map::Building b;
  b.id = "ring2";
  b.origin = {at.lat_deg, at.lon_deg, 0.0};
  b.levels.push_back({0, "", 0.0, 4.0});
  b.levels.push_back({1, "", 4.0, 4.0});
  return b;
}

// The ring corridor on two levels; level 1 has a wall across the east
// corridor (the walk's third leg) that level 0 does not have.
std::shared_ptr<const map::IndoorMap> TwoLevelRing(const StartPose& at, bool wall_upstairs) {
  map::Map m;
  map::Building b = TwoLevelBuilding(at);
  for (const int level : {0, 1}) {
    map::FloorPlan fp = RingPlan(level);
    if (level == 1 && wall_upstairs)
      fp.obstacles.push_back({{22, 12}, {30, 12}, {30, 14}, {22, 14}});
    b.floor_plans.push_back(fp);
  }
  m.buildings.push_back(b);
  auto indoor = map::IndoorMap::Create(m);
  EXPECT_TRUE(indoor.ok()) << indoor.status().message();
  return std::make_shared<const map::IndoorMap>(std::move(*indoor));
}

// The square walk through `nav` with a barometer at 25 Hz: 1013.25 hPa,
// and with `climb` 4 m up (-0.48 hPa) between 4 s and 12 s.
std::vector<NavUpdate> RunWithPressure(const SquareWalk& w, bool climb, Navigator& nav) {
  int64_t next_pressure_ns = 0;
  return Drive(w, nav, [&](int64_t t_ns) {
    while (next_pressure_ns <= t_ns) {
      const double t = next_pressure_ns * 1e-9;
      const double up = climb ? std::clamp((t - 4.0) / 8.0, 0.0, 1.0) * 4.0 : 0.0;
      nav.Add(PressureSample{next_pressure_ns, 1013.25 - 0.12 * up});
      next_pressure_ns += 40'000'000;
    }
  });
}

TEST(Navigator, AFloorChangeMatchesTheWalkToTheNewLevelsPlan) {
  // The barometer says the walker climbed a storey during the first leg:
  // from then on the walk is matched to level 1's plan, whose wall across
  // the third leg kills the cloud there (the filter re-seeds); on level 0's
  // plan, or with the same plan upstairs, nothing stops it.
  SquareWalk w;
  const StartPose start{49.46, 11.11, 0.0, 0, 0.0};
  auto run = [&](bool wall_upstairs, bool climb) {
    NavigatorOptions o;
    o.declination_deg = 0.0;
    Navigator nav(o);
    nav.SetIndoorMap(TwoLevelRing(start, wall_upstairs));
    nav.SetStart(start);
    const std::vector<NavUpdate> out = RunWithPressure(w, climb, nav);
    EXPECT_TRUE(nav.map_matcher() != nullptr);
    return std::pair{out, nav.map_matcher() ? nav.map_matcher()->reseeds() : -1};
  };
  const auto [upstairs, reseeds_upstairs] = run(true, true);
  ASSERT_TRUE(upstairs.back().floor.has_value());
  EXPECT_EQ(*upstairs.back().floor, 1);
  EXPECT_GT(reseeds_upstairs, 0);
  const auto [same, reseeds_same] = run(false, true);
  EXPECT_EQ(*same.back().floor, 1);
  EXPECT_EQ(reseeds_same, 0);
  const auto [downstairs, reseeds_downstairs] = run(true, false);
  EXPECT_EQ(*downstairs.back().floor, 0);
  EXPECT_EQ(reseeds_downstairs, 0);
}

// The ring corridor on two levels 4 m apart with `links` on both (their
// use and outline), and a door at each end of the south corridor's stretch
// from x = 12 to 20, where a room across the corridor is entered.
std::shared_ptr<const map::IndoorMap> TwoLevelRingWithLinks(
    const StartPose& at,
    const std::vector<std::pair<map::RoomUse, std::vector<map::Point2>>>& links) {
  map::Map m;
  map::Building b = TwoLevelBuilding(at);
  for (const int level : {0, 1}) {
    b.floor_plans.push_back(RingPlan(level));
    const std::string l = std::to_string(level);
    for (size_t k = 0; k < links.size(); ++k) {
      const std::string id = "link" + std::to_string(k) + "-" + l;
      b.rooms.push_back({id, "Link " + std::to_string(k), level, links[k].second, links[k].first});
    }
    b.doors.push_back({"e-" + l, "Link", level, {20, 0}, 0.0, map::DoorSide::kLeft});
    b.doors.push_back({"w-" + l, "Link", level, {12, 0}, 0.0, map::DoorSide::kRight});
  }
  m.buildings.push_back(b);
  auto indoor = map::IndoorMap::Create(m);
  EXPECT_TRUE(indoor.ok()) << indoor.status().message();
  return std::make_shared<const map::IndoorMap>(std::move(*indoor));
}

TEST(Navigator, AFloorChangeHappensAtTheMapsStairs) {
  // The walker climbs a storey on the first leg, 10 m north of the start;
  // the map's only stairs lie on the last leg, around (16, 0), more than
  // 10 m from the track there: the barometer's floor change takes the track to
  // the stairs. The same room as an ordinary room (no level link) leaves the
  // track where it was.
  SquareWalk w;
  const StartPose start{49.46, 11.11, 0.0, 0, 0.0};
  auto first_upstairs = [&](map::RoomUse use) {
    NavigatorOptions o;
    o.declination_deg = 0.0;
    Navigator nav(o);
    nav.SetIndoorMap(TwoLevelRingWithLinks(start, {{use, {{12, -3}, {20, -3}, {20, 3}, {12, 3}}}}));
    nav.SetStart(start);
    const std::vector<NavUpdate> out = RunWithPressure(w, true, nav);
    // Two seconds after the floor changed: the step since is matched.
    for (size_t i = 0; i + 2 < out.size(); ++i) {
      if (out[i].floor == 1 && out[i + 2].east_m && out[i + 2].north_m) {
        return Eigen::Vector2d(*out[i + 2].east_m, *out[i + 2].north_m);
      }
    }
    ADD_FAILURE() << "never upstairs";
    return Eigen::Vector2d(0, 0);
  };
  const Eigen::Vector2d stairs(16.0, 0.0);
  const Eigen::Vector2d linked = first_upstairs(map::RoomUse::kStairs);
  EXPECT_LT((linked - stairs).norm(), 4.0) << linked.transpose();
  const Eigen::Vector2d unlinked = first_upstairs(map::RoomUse::kRoom);
  EXPECT_GT((unlinked - stairs).norm(), 8.0) << unlinked.transpose();
  EXPECT_LT(std::abs(unlinked.x()), 3.0) << unlinked.transpose();
}

// A level phone walking north from (0, 0) up the west corridor of
// TwoLevelRingWithLinks(links), at 1.8 steps/s while walking(t), standing
// otherwise, the barometer up(t) metres above the start. Where the track is
// two updates after the first step walked on the new floor (the particles
// go to the links at a step).
Eigen::Vector2d WhereTheFloorChanged(
    const std::vector<std::pair<map::RoomUse, std::vector<map::Point2>>>& links, double seconds,
    const std::function<bool(double)>& walking, const std::function<double(double)>& up) {
  const StartPose start{49.46, 11.11, 0.0, 0, 0.0};
  NavigatorOptions o;
  o.declination_deg = 0.0;
  Navigator nav(o);
  nav.SetIndoorMap(TwoLevelRingWithLinks(start, links));
  nav.SetStart(start);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  const double rate = 50, f = 1.8;
  int64_t last = 0;
  for (int k = 0; k < static_cast<int>(seconds * rate); ++k) {
    const double t = k / rate;
    const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    const double vert = walking(t) ? 2.0 * std::sin(2 * kPi * f * t) : 0.0;
    nav.Add(AccelSample{t_ns, {0.1 * n(rng), 0.1 * n(rng), 9.81 + vert + 0.1 * n(rng)}});
    nav.Add(GyroSample{t_ns + 1'000'000, {0.01 * n(rng), 0.01 * n(rng), 0.01 * n(rng)}});
    if (k % 2 == 0) nav.Add(PressureSample{t_ns + 2'000'000, 1013.25 - 0.12 * up(t)});
    last = t_ns + 2'000'000;
  }
  nav.Flush(last);
  std::vector<NavUpdate> out;
  nav.TakeUpdates(&out);
  for (size_t i = 0; i + 2 < out.size(); ++i) {
    if (out[i].floor == 1 && out[i].trigger == NavUpdate::Trigger::kStep && out[i + 2].east_m &&
        out[i + 2].north_m) {
      return Eigen::Vector2d(*out[i + 2].east_m, *out[i + 2].north_m);
    }
  }
  ADD_FAILURE() << "never upstairs";
  return Eigen::Vector2d(0, 0);
}

// The track after a floor change, with a link of kind `other` beside it
// (just outside the west corridor's wall, within reach) and the only one of
// kind `took` across the south corridor, more than 10 m away: at the one
// across. With both of kind `took`: beside the track.
void ExpectTheLinkTaken(map::RoomUse took, map::RoomUse other,
                        const std::vector<map::Point2>& beside, double seconds,
                        const std::function<bool(double)>& walking,
                        const std::function<double(double)>& up) {
  const std::vector<map::Point2> across{{12, -3}, {20, -3}, {20, 3}, {12, 3}};
  const Eigen::Vector2d centre(16.0, 0.0);
  const Eigen::Vector2d told =
      WhereTheFloorChanged({{other, beside}, {took, across}}, seconds, walking, up);
  EXPECT_LT((told - centre).norm(), 4.0) << told.transpose();
  const Eigen::Vector2d any =
      WhereTheFloorChanged({{took, beside}, {took, across}}, seconds, walking, up);
  EXPECT_GT((any - centre).norm(), 8.0) << any.transpose();
  EXPECT_LT(std::abs(any.x()), 3.0) << any.transpose();
}

TEST(Navigator, AWalkThatSteppedUpAFloorTookTheStairsNotTheLift) {
  // The walker climbs a storey (4-12 s) while walking up the west corridor,
  // beside a lift: steps all the way up, so the stairs.
  ExpectTheLinkTaken(
      map::RoomUse::kStairs, map::RoomUse::kLift, {{-7, 7}, {-3, 7}, {-3, 13}, {-7, 13}}, 20,
      [](double) { return true; },
      [](double t) { return std::clamp((t - 4.0) / 8.0, 0.0, 1.0) * 4.0; });
}

TEST(Navigator, AWalkerWhoStoodWhileTheFloorChangedTookTheLift) {
  // The walker walks 6 s up the west corridor, stands 10 s while the
  // barometer rises a storey (a lift ride, 8-14 s) beside stairs, and walks
  // on: no step while the height moved, so the lift.
  ExpectTheLinkTaken(
      map::RoomUse::kLift, map::RoomUse::kStairs, {{-7, 4}, {-3, 4}, {-3, 11}, {-7, 11}}, 26,
      [](double t) { return t < 6 || t >= 16; },
      [](double t) { return std::clamp((t - 8.0) / 6.0, 0.0, 1.0) * 4.0; });
}

TEST(Navigator, OptionsValidateNamesTheField) {
  NavigatorOptions o;
  o.steps.thr_min_mps2 = -1;
  auto n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("steps.thr_min_mps2"), std::string::npos);
  o = {};
  o.update_period_ns = 0;
  EXPECT_FALSE(Navigator::Create(o).ok());
  o = {};
  o.matcher.kld_bin_m = 0;  // would divide by zero in KLD sampling
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.kld_bin_m"), std::string::npos);
  o = {};
  o.place_indoor_depth_m = -1;
  EXPECT_FALSE(Navigator::Create(o).ok());
  o = {};
  o.dr_first_step_scale = 0.0;  // a bout would start standing still
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("dr_first_step_scale"), std::string::npos);
  o = {};
  o.matcher.wide_reseed_m = std::numeric_limits<double>::quiet_NaN();
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.wide_reseed_m"), std::string::npos);
  o = {};
  o.matcher.scale_reversion_steps = 0.5;  // would overshoot the step model's scale every step
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.scale_reversion_steps"), std::string::npos);
  o = {};
  o.matcher.compass_window_steps = -1;
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.compass_window_steps"), std::string::npos);
  o = {};
  o.matcher.lookback_steps = 5000;
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.lookback_steps"), std::string::npos);
  o = {};
  o.matcher.level_link_sigma_m = 0;  // would divide by zero at a level change
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.level_link_sigma_m"), std::string::npos);
  o = {};
  o.matcher.level_link_reach_m = -1;
  n = Navigator::Create(o);
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.status().message().find("matcher.level_link_reach_m"), std::string::npos);
}

}  // namespace
}  // namespace seamnav::core
