#include "core/pdr/gyro_heading.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {
namespace {

using geo::DegToRad;
using geo::kPi;
using geo::RadToDeg;

double AngleDiffDeg(double a_rad, double b_rad) {
  return RadToDeg(std::abs(geo::WrapPi(a_rad - b_rad)));
}

// Feeds GyroHeading with synthetic samples. Time is absolute (t_ns_ keeps
// running across calls); the rate callback gets seconds since the start.
class Feeder {
 public:
  Feeder(GyroHeading* h, double hz, double jitter_fraction, uint32_t seed = 1)
      : h_(h), hz_(hz), jitter_(jitter_fraction), rng_(seed) {}

  // rate(t_s) -> Android gyro vector; up: Android up vector.
  template <typename RateFn>
  void Run(double duration_s, RateFn rate, const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ()) {
    const int64_t end_ns = t_ns_ + static_cast<int64_t>(std::llround(duration_s * 1e9));
    std::uniform_real_distribution<double> u(-jitter_, jitter_);
    while (t_ns_ < end_ns) {
      GyroSample s;
      s.t_ns = t_ns_;
      s.gyro_radps = rate(static_cast<double>(t_ns_) * 1e-9);
      h_->AddGyro(s, up);
      const double dt_s = (1.0 + (jitter_ > 0 ? u(rng_) : 0.0)) / hz_;
      t_ns_ += std::max<int64_t>(1, static_cast<int64_t>(std::llround(dt_s * 1e9)));
    }
  }
  void Skip(double duration_s) { t_ns_ += static_cast<int64_t>(std::llround(duration_s * 1e9)); }
  int64_t t_ns() const { return t_ns_; }
  std::mt19937& rng() { return rng_; }

 private:
  GyroHeading* h_;
  double hz_;
  double jitter_;
  std::mt19937 rng_;
  int64_t t_ns_ = 0;
};

// Vertical (about up, counter-clockwise positive) rate of a walker: body sway
// at the stride frequency, a gyro bias, white noise; plus turns.
struct Walker {
  double sway_radps = 0.4;  // amplitude; angle amplitude = 0.4 / (2 pi 0.9) = 4 deg
  double sway_hz = 0.9;
  double bias_radps = 0.01;
  double noise_radps = 0.02;
  // Turns: clockwise (heading-increasing) rate turn_radps between the times.
  double turn_start_s = -1, turn_end_s = -1, turn_cw_radps = 0.0;
  std::normal_distribution<double> noise{0.0, 1.0};

  double Ccw(double t, std::mt19937& rng) {
    double w = sway_radps * std::sin(2 * kPi * sway_hz * t) + bias_radps + noise_radps * noise(rng);
    if (t >= turn_start_s && t < turn_end_s) w -= turn_cw_radps;
    return w;
  }
};

TEST(GyroHeadingOptions, DefaultsValidAndBadRejected) {
  EXPECT_TRUE(GyroHeadingOptions{}.Validate().ok());
  EXPECT_EQ(GyroHeadingOptions{}.mode, VerticalRateMode::kGravityProjected);
  auto bad = [](auto mutate) {
    GyroHeadingOptions o;
    mutate(o);
    return !o.Validate().ok() && !GyroHeading::Create(o).ok();
  };
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.turn_threshold_radps = 0; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.turn_threshold_radps = NAN; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.block_duration_s = 0.0; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.edge_threshold_radps = 0.2; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.max_sample_gap_s = 2.0; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.max_sample_gap_s = 0.0; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.min_partial_block_fraction = 1.5; }));
  EXPECT_TRUE(bad([](GyroHeadingOptions& o) { o.tilt_correction_gain_per_s = -1; }));
  EXPECT_TRUE(GyroHeading::Create(GyroHeadingOptions{}).ok());
}

TEST(GyroHeading, ClockwiseTurnOfFlatPhoneIncreasesHeading) {
  for (VerticalRateMode mode :
       {VerticalRateMode::kPaperZAxis, VerticalRateMode::kGravityProjected}) {
    GyroHeadingOptions o;
    o.mode = mode;
    GyroHeading h(o);
    h.SetHeading(DegToRad(10));
    Feeder f(&h, 100, 0.0);
    f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
    // Android z out of the screen: clockwise seen from above is negative z.
    // 150 samples at 100 Hz of pi/3 rad/s: exactly pi/2 by the midpoint rule.
    f.Run(1.5, [](double) { return Eigen::Vector3d(0, 0, -kPi / 3); });
    f.Run(3.0, [](double) { return Eigen::Vector3d::Zero(); });
    EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), DegToRad(100)), 1e-9);
    // The gate loses the half sample the midpoint rule puts into the block
    // before the turn (0.005 rad, below the edge threshold).
    EXPECT_LT(AngleDiffDeg(h.heading_rad(), DegToRad(100)), 0.5) << RadToDeg(h.heading_rad());
    EXPECT_FALSE(h.turning());
    EXPECT_EQ(h.turn_block_count(), 2);
  }
}

TEST(GyroHeading, TurningFlagDuringTurn) {
  GyroHeading h;
  Feeder f(&h, 100, 0.0);
  f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
  EXPECT_FALSE(h.turning());
  f.Run(2.5, [](double) { return Eigen::Vector3d(0, 0, 1.0); });  // counter-clockwise
  EXPECT_TRUE(h.turning());
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), -2.0), 1.0);  // counter-clockwise decreases it
  EXPECT_GT(h.pending_rotation_rad(), -0.6);
  f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
  EXPECT_FALSE(h.turning());
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), -2.5), 1.0);
}

TEST(GyroHeading, StraightWalkWithSwayAndBiasStaysPut) {
  GyroHeading h;
  h.SetHeading(DegToRad(45));
  Feeder f(&h, 100, 0.3, 7);
  Walker w;
  f.Run(180.0, [&](double t) { return Eigen::Vector3d(0, 0, w.Ccw(t, f.rng())); });
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), DegToRad(45)), 0.5) << RadToDeg(h.heading_rad());
  EXPECT_EQ(h.turn_block_count(), 0);
  EXPECT_GT(h.held_block_count(), 170);
  // Without the gate the bias alone drifts 0.01 rad/s * 180 s = 103 deg.
  EXPECT_GT(AngleDiffDeg(h.integrated_heading_rad(), DegToRad(45)), 90.0);
}

TEST(GyroHeading, SlowDriftBelowThresholdIsRejected) {
  GyroHeading h;
  Feeder f(&h, 50, 0.2, 3);
  f.Run(30.0, [](double) { return Eigen::Vector3d(0, 0, -0.08); });  // 0.08 < thr 0.15
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), 0.0), 1e-9);
  EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), 2.4), 0.5);  // 0.08 * 30 = 137 deg ungated
  EXPECT_EQ(h.turn_block_count(), 0);
}

// A 90 deg turn at 1 rad/s inside a straight walk, for turn starts at every
// phase of the one-second blocks and both directions.
struct TurnCase {
  double hz = 100.0;
  double jitter = 0.0;
  double sway_radps = 0.0;
  double bias_radps = 0.005;
};
double WorstTurnError(const GyroHeadingOptions& o, const TurnCase& c) {
  double worst_deg = 0.0;
  for (int dir : {+1, -1}) {
    for (int k = 0; k < 10; ++k) {
      GyroHeading h(o);
      h.SetHeading(DegToRad(180));
      Feeder f(&h, c.hz, c.jitter, 100 + k);
      Walker w;
      w.sway_radps = c.sway_radps;
      w.bias_radps = c.bias_radps;
      w.turn_start_s = 10.0 + 0.1 * k + 0.013;
      w.turn_end_s = w.turn_start_s + kPi / 2;
      w.turn_cw_radps = dir * 1.0;
      f.Run(25.0, [&](double t) { return Eigen::Vector3d(0, 0, w.Ccw(t, f.rng())); });
      worst_deg = std::max(worst_deg, AngleDiffDeg(h.heading_rad(), DegToRad(180 + dir * 90)));
    }
  }
  return worst_deg;
}

TEST(GyroHeading, NinetyDegreeTurnAtOneRadPerSecond) {
  // Gyro bias 0.005 rad/s and white noise; turn start at 20 block phases.
  const double plain = WorstTurnError(GyroHeadingOptions{}, {});
  std::printf("90 deg turn, no sway: worst error %.2f deg\n", plain);
  EXPECT_LT(plain, 2.0);
  // Body sway of +-2 deg (0.2 rad/s at 0.9 Hz): the sway angle at the first
  // and last applied block edges enters the turn, as in the paper (bounded by
  // the sway's peak-to-peak, zero-mean over turns).
  const double sway = WorstTurnError(GyroHeadingOptions{}, {.sway_radps = 0.2});
  std::printf("90 deg turn, sway +-2 deg: worst error %.2f deg\n", sway);
  EXPECT_LT(sway, 5.0);
  // Strong sway, +-4 deg.
  const double strong = WorstTurnError(GyroHeadingOptions{}, {.sway_radps = 0.4});
  std::printf("90 deg turn, sway +-4 deg: worst error %.2f deg\n", strong);
  EXPECT_LT(strong, 10.0);
}

TEST(GyroHeading, PaperGateWithoutEdgeRecoveryLosesTurnEdges) {
  // The paper's gate exactly: the lead-in/out fractions of a turn in held
  // blocks are lost, up to thr * 1 s per edge (8.6 deg).
  GyroHeadingOptions o;
  o.edge_recovery = false;
  const double paper = WorstTurnError(o, {});
  std::printf("90 deg turn, paper gate (no edge recovery): worst error %.2f deg\n", paper);
  EXPECT_LT(paper, 2 * RadToDeg(o.turn_threshold_radps) + 1.0);
  EXPECT_GT(paper, 4.0);  // what edge recovery buys
}

TEST(GyroHeading, HeadingAtReTimesAnAppliedTurnAsTheGyroMeasuredIt) {
  // 10 s straight, a clockwise 90 deg turn at 1 rad/s starting mid-block
  // (t = 10.3 s), 10 s straight; 100 Hz, no bias, no sway.
  GyroHeading h;
  Feeder f(&h, 100.0, 0.0);
  const double t0 = 10.3, t1 = t0 + kPi / 2;
  Walker w{.sway_radps = 0.0,
           .bias_radps = 0.0,
           .noise_radps = 0.0,
           .turn_start_s = t0,
           .turn_end_s = t1,
           .turn_cw_radps = 1.0};
  // Evaluated 2 s late, as the navigator does for a step the detector
  // reports late: within a turn the heading follows the rate, not the blocks.
  double worst_deg = 0.0;
  const auto truth = [&](double t) { return std::clamp(t - t0, 0.0, kPi / 2); };
  for (int k = 0; k < 1000; ++k) {
    f.Run(0.025, [&](double t) { return Eigen::Vector3d(0, 0, w.Ccw(t, f.rng())); });
    const double t_s = static_cast<double>(f.t_ns()) * 1e-9;
    if (t_s < 4.0 || t_s > 23.0) continue;
    const double then_s = t_s - 2.0;
    const int64_t then_ns = static_cast<int64_t>(std::llround(then_s * 1e9));
    worst_deg = std::max(worst_deg, AngleDiffDeg(h.HeadingAt(then_ns), truth(then_s)));
  }
  std::printf("turn re-timed from 2 s later: worst error %.2f deg\n", worst_deg);
  EXPECT_LT(worst_deg, 1.0);
  // The present and the future are the gated heading; the history follows
  // SetHeading.
  EXPECT_EQ(h.HeadingAt(f.t_ns() + 1'000'000'000), h.heading_rad());
  const double before = h.HeadingAt(f.t_ns() - 1'500'000'000);
  h.SetHeading(h.heading_rad() + DegToRad(10.0));
  EXPECT_NEAR(AngleDiffDeg(h.HeadingAt(f.t_ns() - 1'500'000'000), before + DegToRad(10.0)), 0.0,
              1e-9);
  // Without history: the gated heading at any time.
  GyroHeadingOptions o;
  o.history_s = 0.0;
  GyroHeading plain(o);
  Feeder g(&plain, 100.0, 0.0);
  g.Run(14.0, [&](double t) { return Eigen::Vector3d(0, 0, w.Ccw(t, g.rng())); });
  EXPECT_EQ(plain.HeadingAt(g.t_ns() - 2'000'000'000), plain.heading_rad());
}

TEST(GyroHeading, TheHistoryGrowsWithTheRateItIsFedAndStillReachesBack) {
  // 20 s at 50 Hz, then 20 s at 200 Hz, each with a clockwise 90 deg turn at
  // 1 rad/s while the history grows (its first seconds at 50 Hz; from 20.5
  // s on at 200 Hz, where a wrapped ring is moved into a larger one five
  // times): the history keeps 4 s either way, in about half its capacity at
  // 50 Hz, and HeadingAt() 1.5, 2.5 and 3.5 s back (once the blocks there
  // are judged) re-times both turns from samples written before and after
  // each growth.
  GyroHeading h;
  const double ta = 1.3, tb = 20.3;
  const auto turning = [&](double t) {
    return (t >= ta && t < ta + kPi / 2) || (t >= tb && t < tb + kPi / 2);
  };
  const auto truth = [&](double t) {
    return std::clamp(t - ta, 0.0, kPi / 2) + std::clamp(t - tb, 0.0, kPi / 2);
  };
  const auto rate = [&](double t) { return Eigen::Vector3d(0, 0, turning(t) ? -1.0 : 0.0); };
  double worst_deg = 0.0;
  const auto check = [&](int64_t now_ns) {
    for (const double lag_s : {1.5, 2.5, 3.5}) {
      const double then_s = static_cast<double>(now_ns) * 1e-9 - lag_s;
      if (then_s < 0.2) continue;
      const int64_t then_ns = static_cast<int64_t>(std::llround(then_s * 1e9));
      worst_deg = std::max(worst_deg, AngleDiffDeg(h.HeadingAt(then_ns), truth(then_s)));
    }
  };
  Feeder slow(&h, 50.0, 0.1);
  while (slow.t_ns() < 20'000'000'000) {
    slow.Run(0.025, rate);
    check(slow.t_ns());
  }
  EXPECT_LE(h.history_slots(), 256u);
  EXPECT_LT(h.history_slots(), h.history_capacity());
  // Exactly 200 Hz: every second sample is kept (10 ms apart), 100 a second.
  Feeder fast(&h, 200.0, 0.0);
  fast.Skip(static_cast<double>(slow.t_ns()) * 1e-9 + 0.02);
  while (fast.t_ns() < 40'000'000'000) {
    fast.Run(0.025, rate);
    check(fast.t_ns());
  }
  std::printf("turns re-timed from 1.5-3.5 s later across the history's growth: worst %.2f deg\n",
              worst_deg);
  EXPECT_LT(worst_deg, 1.0);
  // 4 s at 100 samples a second: it grew past the 50 Hz size, within the
  // capacity.
  EXPECT_GT(h.history_slots(), 350u);
  EXPECT_LE(h.history_slots(), h.history_capacity());
}

TEST(GyroHeading, RatesFrom50To400HzWithJitter) {
  for (double hz : {50.0, 100.0, 200.0, 400.0}) {
    const double worst =
        WorstTurnError(GyroHeadingOptions{}, {.hz = hz, .jitter = 0.4, .sway_radps = 0.2});
    std::printf("%3.0f Hz, 40%% jitter, sway +-2 deg: worst error %.2f deg\n", hz, worst);
    EXPECT_LT(worst, 5.0) << hz;
  }
}

TEST(GyroHeading, GravityProjectedWorksInAnyPlacement) {
  // Phone upright in a pocket (Android y up) and an arbitrary tilt.
  for (const Eigen::Vector3d& up_raw :
       {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.3, 0.9, -0.3), Eigen::Vector3d(-1, 0.2, 0.1)}) {
    const Eigen::Vector3d up = up_raw.normalized();
    const Eigen::Vector3d side = up.unitOrthogonal();
    GyroHeading h;
    Feeder f(&h, 100, 0.2, 11);
    Walker w;
    w.turn_start_s = 5.3;
    w.turn_end_s = 5.3 + kPi / 2;
    w.turn_cw_radps = 1.0;
    f.Run(
        12.0,
        [&](double t) {
          // Leg swing about a horizontal axis, projected out.
          return w.Ccw(t, f.rng()) * up + 2.0 * std::sin(2 * kPi * 0.9 * t) * side;
        },
        9.8 * up);  // need not be unit
    EXPECT_LT(AngleDiffDeg(h.heading_rad(), kPi / 2), 4.0) << up.transpose();

    // The paper's z axis does not see this turn.
    GyroHeadingOptions o;
    o.mode = VerticalRateMode::kPaperZAxis;
    GyroHeading paper(o);
    Feeder g(&paper, 100, 0.0);
    g.Run(
        12.0,
        [&](double t) {
          return (t >= 5.3 && t < 5.3 + kPi / 2) ? Eigen::Vector3d(-up) : Eigen::Vector3d::Zero();
        },
        up);
    EXPECT_GT(AngleDiffDeg(paper.heading_rad(), kPi / 2), 30.0);
  }
}

TEST(GyroHeading, GapIsNotIntegrated) {
  GyroHeading h;
  Feeder f(&h, 100, 0.0);
  f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
  f.Run(0.7, [](double) { return Eigen::Vector3d(0, 0, -1.0); });  // turning clockwise
  f.Skip(3.0);                                                     // no samples for 3 s
  f.Run(3.0, [](double) { return Eigen::Vector3d::Zero(); });
  EXPECT_EQ(h.gap_count(), 1);
  // Only the 0.7 s before the gap (the partial block is >= half a block).
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), 0.7), 1.0) << RadToDeg(h.heading_rad());
  EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), 0.7), 1.0);
}

// A stall only a little longer than max_sample_gap_s (default 0.25 s; a
// sensor callback delayed by a busy UI thread) is a gap like a long one: the
// rate across it is unknown, so the rotation the midpoint rule would bridge
// it with (here 1 rad/s on both sides) is not integrated.
TEST(GyroHeading, ShortStallJustOverTheMaxGapIsAGap) {
  for (double stall_s : {0.3, 0.5, 0.9}) {
    SCOPED_TRACE(stall_s);
    GyroHeading h;
    Feeder f(&h, 100, 0.0);
    f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
    f.Run(0.7, [](double) { return Eigen::Vector3d(0, 0, -1.0); });  // turning clockwise
    f.Skip(stall_s);
    f.Run(0.7, [](double) { return Eigen::Vector3d(0, 0, -1.0); });  // still turning
    f.Run(3.0, [](double) { return Eigen::Vector3d::Zero(); });
    EXPECT_EQ(h.gap_count(), 1);
    // The measured turn only (2 x 0.69 s between the turn's samples, half a
    // sample at either end), in the ungated and in the gated heading.
    EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), 1.39), 0.5)
        << RadToDeg(h.integrated_heading_rad());
    EXPECT_LT(AngleDiffDeg(h.heading_rad(), 1.39), 0.5) << RadToDeg(h.heading_rad());
  }
  // At the limit itself (a 4 Hz stream) the samples are integrated.
  GyroHeading h;
  Feeder f(&h, 4, 0.0);
  f.Run(5.0, [](double) { return Eigen::Vector3d(0, 0, -1.0); });
  EXPECT_EQ(h.gap_count(), 0);
  EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), 4.75), 1.0)
      << RadToDeg(h.integrated_heading_rad());
}

TEST(GyroHeading, OutOfOrderAndInvalidSamplesIgnored) {
  GyroHeading h;
  Feeder f(&h, 100, 0.0);
  f.Run(1.5, [](double) { return Eigen::Vector3d::Zero(); });
  const int64_t n = h.sample_count();
  GyroSample late;
  late.t_ns = f.t_ns() - 500'000'000;
  late.gyro_radps = Eigen::Vector3d(0, 0, 100.0);
  h.AddGyro(late, Eigen::Vector3d::UnitZ());
  late.t_ns = f.t_ns() - 10'000'000;  // same time as the last accepted sample
  h.AddGyro(late, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(h.out_of_order_count(), 2);
  GyroSample bad;
  bad.t_ns = f.t_ns();
  bad.gyro_radps = Eigen::Vector3d(0, NAN, 0);
  h.AddGyro(bad, Eigen::Vector3d::UnitZ());
  bad.gyro_radps = Eigen::Vector3d(0, 0, 50.0);
  h.AddGyro(bad, Eigen::Vector3d::Zero());  // no usable up in projected mode
  h.AddGyro(bad, Eigen::Vector3d(NAN, 0, 1));
  EXPECT_EQ(h.invalid_count(), 3);
  h.SetHeading(INFINITY);
  EXPECT_EQ(h.invalid_count(), 4);
  EXPECT_EQ(h.sample_count(), n);
  f.Run(3.0, [](double) { return Eigen::Vector3d::Zero(); });
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), 0.0), 1e-9);
  EXPECT_LT(AngleDiffDeg(h.integrated_heading_rad(), 0.0), 1e-9);
}

TEST(GyroHeading, SetHeadingWrapsAndRestartsBlock) {
  GyroHeading h;
  h.SetHeading(-kPi / 2);
  EXPECT_NEAR(h.heading_rad(), 1.5 * kPi, 1e-12);
  h.SetHeading(DegToRad(350));
  Feeder f(&h, 200, 0.1, 5);
  f.Run(1.0, [](double) { return Eigen::Vector3d::Zero(); });
  f.Run(DegToRad(30) / 0.8, [](double) { return Eigen::Vector3d(0, 0, -0.8); });
  f.Run(2.0, [](double) { return Eigen::Vector3d::Zero(); });
  EXPECT_LT(AngleDiffDeg(h.heading_rad(), DegToRad(20)), 1.0) << RadToDeg(h.heading_rad());
  EXPECT_GE(h.heading_rad(), 0.0);
  EXPECT_LT(h.heading_rad(), 2 * kPi);
}

TEST(GyroHeading, ShiftHeadingToKeepsATurnUnderWay) {
  // A 90 deg turn at 1 rad/s (clockwise seen from above: negative about up)
  // whose first 0.8 s fall in a block that has not ended when the heading is
  // handed over. SetHeading drops that part; ShiftHeadingTo keeps it.
  for (bool shift : {false, true}) {
    GyroHeading h;
    Feeder f(&h, 200, 0.0, 7);
    f.Run(2.2, [](double) { return Eigen::Vector3d::Zero(); });
    const double turn_s = (kPi / 2) / 1.0;
    f.Run(0.8, [](double) { return Eigen::Vector3d(0, 0, -1.0); });
    const double applied = h.heading_rad();
    if (shift) {
      h.ShiftHeadingTo(applied + DegToRad(5));
    } else {
      h.SetHeading(applied + DegToRad(5));
    }
    f.Run(turn_s - 0.8, [](double) { return Eigen::Vector3d(0, 0, -1.0); });
    f.Run(3.0, [](double) { return Eigen::Vector3d::Zero(); });
    const double expected = DegToRad(90 + 5);
    if (shift) {
      EXPECT_LT(AngleDiffDeg(h.heading_rad(), expected), 2.0) << RadToDeg(h.heading_rad());
    } else {
      EXPECT_GT(AngleDiffDeg(h.heading_rad(), expected), 20.0) << RadToDeg(h.heading_rad());
    }
  }
  GyroHeading h;
  h.ShiftHeadingTo(NAN);
  EXPECT_EQ(h.invalid_count(), 1);
}

TEST(GyroHeading, AttitudeReportsTiltAndFollowsFlatYaw) {
  const Attitude truth = Attitude::FromEuler(0.0, DegToRad(20), DegToRad(-10));
  const Eigen::Vector3d up_android = BodyToAndroid(truth.up_body());
  for (double gain : {0.0, 0.5}) {
    GyroHeadingOptions o;
    o.tilt_correction_gain_per_s = gain;
    GyroHeading h(o);
    Feeder f(&h, 100, 0.2, 9);
    // A bias of 0.02 rad/s about the Android y axis (the top edge, roll axis).
    f.Run(
        60.0, [](double) { return Eigen::Vector3d(0, 0.02, 0); }, up_android);
    ASSERT_TRUE(h.attitude_initialized());
    const double pitch_err = RadToDeg(std::abs(h.attitude().pitch_rad() - DegToRad(20)));
    const double roll_err =
        RadToDeg(std::abs(geo::WrapPi(h.attitude().roll_rad() - DegToRad(-10))));
    if (gain > 0) {
      // Steady state error ~ bias / gain = 0.04 rad.
      EXPECT_LT(pitch_err, 3.0);
      EXPECT_LT(roll_err, 3.0);
    } else {
      EXPECT_GT(pitch_err + roll_err, 30.0);
    }
  }
  // Flat phone: the attitude's eq. (6) heading follows the ungated integral.
  GyroHeading h;
  Feeder f(&h, 100, 0.2, 10);
  f.Run(5.0, [](double t) { return Eigen::Vector3d(0, 0, -0.5 * std::sin(t)); });
  EXPECT_LT(AngleDiffDeg(h.attitude().heading_rad(), h.integrated_heading_rad()), 0.01);
}

}  // namespace
}  // namespace seamnav::core::pdr
