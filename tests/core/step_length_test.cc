#include "core/pdr/step_length.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {
namespace {

using geo::DegToRad;

// A walk plan: stand for a while, or walk a leg at a heading (clockwise from north).
struct PlanItem {
  bool walk = false;
  double duration_s = 0.0;  // stand
  double length_m = 0.0;    // walk
  double heading_rad = 0.0;
};
PlanItem Stand(double s) { return {false, s, 0.0, 0.0}; }
PlanItem Walk(double m, double heading_deg) { return {true, 0.0, m, DegToRad(heading_deg)}; }

struct SimOptions {
  double step_m = 0.8;
  double cadence_hz = 1.8;
  double sigma_m = 2.5;          // white GNSS noise per axis
  double wander_m_per_rt_s = 0;  // random-walk GNSS error
  double fix_hz = 1.0;
  double fix_latency_s = 0.0;  // fixes delivered this late (timestamp unchanged)
  int report_every_nth_step = 1;
  uint32_t seed = 42;
  double start_s = 0.0;  // clock offset of the whole simulation
};

struct Event {
  double arrive_s;
  double t_s;
  bool is_step;
  double e, n;
};

struct SimResult {
  double true_distance_m = 0.0;
  int64_t true_steps = 0;
};

// Feeds the estimator; returns the truth. The walk's last closed segment is
// judged when GNSS is lost or the walker stands (add a Stand() at the end).
SimResult Simulate(StepLengthEstimator* est, const std::vector<PlanItem>& plan,
                   const SimOptions& o) {
  // Piecewise-linear truth.
  struct Piece {
    double t0, t1, e0, n0, ve, vn;
  };
  std::vector<Piece> pieces;
  std::vector<Event> events;
  SimResult r;
  double t = 0.0, e = 0.0, n = 0.0;
  int64_t step_index = 0;
  for (const PlanItem& p : plan) {
    if (!p.walk) {
      pieces.push_back({t, t + p.duration_s, e, n, 0.0, 0.0});
      t += p.duration_s;
      continue;
    }
    const int steps = static_cast<int>(std::lround(p.length_m / o.step_m));
    const double dur = steps / o.cadence_hz;
    const double v = o.step_m * o.cadence_hz;
    const double ve = v * std::sin(p.heading_rad), vn = v * std::cos(p.heading_rad);
    pieces.push_back({t, t + dur, e, n, ve, vn});
    for (int k = 1; k <= steps; ++k) {
      if (step_index++ % o.report_every_nth_step == 0) {
        const double ts = t + k / o.cadence_hz;
        events.push_back({ts, ts, true, 0, 0});
      }
    }
    r.true_steps += steps;
    r.true_distance_m += steps * o.step_m;
    t += dur;
    e += ve * dur;
    n += vn * dur;
  }
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> g(0.0, 1.0);
  double we = 0.0, wn = 0.0;
  const double dt = 1.0 / o.fix_hz;
  size_t pi = 0;
  for (double tf = 0.0; tf <= t; tf += dt) {
    while (pi + 1 < pieces.size() && tf > pieces[pi].t1) ++pi;
    const Piece& p = pieces[pi];
    const double tau = std::clamp(tf, p.t0, p.t1) - p.t0;
    we += o.wander_m_per_rt_s * std::sqrt(dt) * g(rng);
    wn += o.wander_m_per_rt_s * std::sqrt(dt) * g(rng);
    events.push_back({tf + o.fix_latency_s, tf, false, p.e0 + p.ve * tau + we + o.sigma_m * g(rng),
                      p.n0 + p.vn * tau + wn + o.sigma_m * g(rng)});
  }
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.arrive_s < b.arrive_s; });
  for (const Event& ev : events) {
    const auto t_ns = static_cast<int64_t>(std::llround((o.start_s + ev.t_s) * 1e9));
    if (ev.is_step) {
      est->OnStep(t_ns);
    } else {
      est->OnGoodGnss(t_ns, ev.e, ev.n);
    }
  }
  return r;
}

void Report(const char* name, const StepLengthEstimator& e) {
  std::printf(
      "%s: length %.4f m, confidence %.3f, rel sigma %.4f, gnss %.1f m / %.0f steps, "
      "segments accepted %lld rejected %lld dropped %lld\n",
      name, e.step_length_m(), e.confidence(), e.relative_sigma(), e.gnss_distance_m(),
      e.gnss_steps(), static_cast<long long>(e.accepted_segments()),
      static_cast<long long>(e.rejected_segments()), static_cast<long long>(e.dropped_segments()));
}

TEST(StepLengthOptions, DefaultsValidAndBadRejected) {
  EXPECT_TRUE(StepLengthOptions{}.Validate().ok());
  auto bad = [](auto mutate) {
    StepLengthOptions o;
    mutate(o);
    return !o.Validate().ok() && !StepLengthEstimator::Create(o).ok();
  };
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.default_length_m = 1.5; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.min_length_m = 0.0; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.max_length_m = NAN; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.segment_steps = 1; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.segment_max_duration_s = 0; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.max_segment_turn_rad = 0; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.pace_relative_spread = -1; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.max_mid_deviation_fraction = 0; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.zero_confidence_relative_sigma = 0; }));
  EXPECT_TRUE(bad([](StepLengthOptions& o) { o.default_relative_sigma = 0; }));
}

TEST(StepLength, DefaultUntilCalibrated) {
  const StepLengthEstimator e;
  EXPECT_FALSE(e.calibrated());
  EXPECT_DOUBLE_EQ(e.step_length_m(), 0.7);
  EXPECT_DOUBLE_EQ(e.confidence(), 0.0);
  EXPECT_DOUBLE_EQ(e.relative_sigma(), 0.2);
}

TEST(StepLength, UncalibratedLengthFollowsTheCadence) {
  StepLengthEstimator e;
  // Walk ratio 0.0065 m per step/min: 1.5 steps/s -> 0.585 m, 2.0 -> 0.78 m.
  EXPECT_NEAR(e.step_length_at_cadence_m(1.5), 0.585, 1e-9);
  EXPECT_NEAR(e.step_length_at_cadence_m(2.0), 0.78, 1e-9);
  EXPECT_NEAR(e.step_length_at_cadence_m(1.8), 0.702, 1e-9);
  // Outside the modelled cadences: clamped; unknown: the default.
  EXPECT_NEAR(e.step_length_at_cadence_m(0.5), 0.0065 * 60 * 1.2, 1e-9);
  EXPECT_NEAR(e.step_length_at_cadence_m(4.0), 0.0065 * 60 * 2.4, 1e-9);
  EXPECT_DOUBLE_EQ(e.step_length_at_cadence_m(0.0), e.options().default_length_m);
  EXPECT_DOUBLE_EQ(e.step_length_at_cadence_m(NAN), e.options().default_length_m);
  // A learned length is this walker's: the cadence no longer overrides it.
  e.SetLearned(0.62, 0.5);
  EXPECT_DOUBLE_EQ(e.step_length_at_cadence_m(2.0), e.step_length_m());
  EXPECT_NEAR(e.step_length_m(), 0.62, 1e-9);
  // Walk ratio 0: the constant default, as the paper has it.
  StepLengthOptions o;
  o.walk_ratio_m_per_spm = 0.0;
  EXPECT_DOUBLE_EQ(StepLengthEstimator(o).step_length_at_cadence_m(1.5), o.default_length_m);
  o.walk_ratio_m_per_spm = -0.001;
  EXPECT_FALSE(o.Validate().ok());
  o.walk_ratio_m_per_spm = 0.0065;
  o.min_model_cadence_hz = 3.0;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(StepLength, StraightWalkWithGnssNoise) {
  // Table II's experiment: about 1000 m with good GNSS, here with 2.5 m of
  // white noise per axis and a minute of standing at both ends.
  StepLengthEstimator e;
  SimOptions o;  // 0.8 m steps
  Simulate(&e, {Stand(60), Walk(1000, 60), Stand(60)}, o);
  Report("straight 1000 m", e);
  EXPECT_TRUE(e.calibrated());
  EXPECT_NEAR(e.step_length_m(), 0.8, 0.016);  // 2%
  EXPECT_GT(e.confidence(), 0.8);
  EXPECT_GE(e.accepted_segments(), 20);
  EXPECT_GT(e.gnss_distance_m(), 700.0);
  EXPECT_LT(e.gnss_distance_m(), 1020.0);
  EXPECT_NEAR(e.gnss_noise_sigma_m(), 2.5, 0.6);
}

TEST(StepLength, AccuracyOverSeeds) {
  double worst = 0.0, sum = 0.0, sum_z2 = 0.0;
  const int n = 40;
  for (uint32_t seed = 1; seed <= n; ++seed) {
    StepLengthEstimator e;
    SimOptions o;
    o.seed = seed;
    o.sigma_m = 2.0;
    o.step_m = 0.65 + 0.02 * (seed % 8);
    Simulate(&e, {Stand(30), Walk(400, 10.0 * seed), Stand(30)}, o);
    const double rel = e.step_length_m() / o.step_m - 1.0;
    worst = std::max(worst, std::abs(rel));
    sum += rel;
    sum_z2 += (rel / e.relative_sigma()) * (rel / e.relative_sigma());
    EXPECT_LT(std::abs(rel), 3.5 * e.relative_sigma()) << seed;
  }
  const double rms_z = std::sqrt(sum_z2 / n);
  std::printf(
      "400 m walks, %d seeds, sigma 2 m: mean error %+.2f%%, worst %.2f%%, "
      "rms(error / relative_sigma) %.2f\n",
      n, 100 * sum / n, 100 * worst, rms_z);
  EXPECT_LT(std::abs(sum / n), 0.005);  // unbiased
  // relative_sigma() is an honest 1-sigma (neither far too small nor too large).
  EXPECT_GT(rms_z, 0.5);
  EXPECT_LT(rms_z, 1.5);
}

TEST(StepLength, FastGnssKeepsTheChain) {
  // 10 Hz fixes: several fixes per step must neither break the chain of
  // segments (along-track noise telescopes) nor bias the length.
  StepLengthEstimator e;
  SimOptions o;
  o.fix_hz = 10.0;
  o.sigma_m = 1.5;
  Simulate(&e, {Stand(10), Walk(500, 300), Stand(10)}, o);
  Report("straight 500 m, 10 Hz GNSS", e);
  EXPECT_EQ(e.runs(), 1);
  EXPECT_GE(e.accepted_segments(), 14);
  EXPECT_NEAR(e.step_length_m(), 0.8, 0.008);
}

TEST(StepLength, StopsInsideSegmentsKeepTheChain) {
  // Steps pause, fixes go on: a segment spans the stop (its anchor stays) and
  // the chain of shared end fixes is kept.
  StepLengthEstimator e;
  SimOptions o;
  o.sigma_m = 1.0;
  Simulate(&e, {Walk(100, 0), Stand(2), Walk(100, 0), Stand(30), Walk(100, 0), Stand(10)}, o);
  EXPECT_EQ(e.runs(), 1);
  EXPECT_GE(e.accepted_segments(), 8);
  EXPECT_NEAR(e.step_length_m(), 0.8, 0.016);
}

TEST(StepLength, StandingStillAccumulatesNothing) {
  StepLengthEstimator e;
  SimOptions o;
  o.sigma_m = 3.0;
  o.wander_m_per_rt_s = 0.3;
  Simulate(&e, {Stand(600)}, o);
  EXPECT_EQ(e.accepted_segments(), 0);
  EXPECT_DOUBLE_EQ(e.gnss_distance_m(), 0.0);
  EXPECT_FALSE(e.calibrated());
  EXPECT_DOUBLE_EQ(e.step_length_m(), 0.7);
}

TEST(StepLength, StandingWithFidgetStepsAccumulatesNothing) {
  StepLengthEstimator e;
  SimOptions o;
  o.sigma_m = 3.0;
  o.wander_m_per_rt_s = 0.3;
  std::vector<PlanItem> plan;
  for (int i = 0; i < 30; ++i) {
    plan.push_back(Stand(20));
    plan.push_back(Walk(0.8, 0));  // one spurious step
  }
  Simulate(&e, plan, o);
  Report("fidget", e);
  EXPECT_EQ(e.accepted_segments(), 0);
  EXPECT_FALSE(e.calibrated());
}

TEST(StepLength, SquareWalkWithCorners) {
  // A corner every 100-106 m; chords across corners would under-measure.
  // Segments touching a corner are rejected: slower calibration, no bias.
  double sum = 0.0, sum_z2 = 0.0;
  const int n = 60;  // one walk's error is ~3.5%: average many
  for (uint32_t seed = 1; seed <= n; ++seed) {
    StepLengthEstimator e;
    SimOptions o;
    o.seed = seed;
    o.step_m = 0.72;
    std::vector<PlanItem> plan{Stand(20)};
    for (int lap = 0; lap < 3; ++lap) {
      for (double h : {0.0, 90.0, 180.0, 270.0}) plan.push_back(Walk(100 + seed % 7, h + seed));
    }
    plan.push_back(Stand(5));
    Simulate(&e, plan, o);
    if (seed == 1) Report("square 3 x 4 x 100 m", e);
    EXPECT_GT(e.rejected_segments(), 0);  // corner segments
    EXPECT_GT(e.accepted_segments(), 4);
    const double rel = e.gnss_distance_m() / e.gnss_steps() / 0.72 - 1.0;
    sum += rel;
    const double z = (e.step_length_m() / 0.72 - 1.0) / e.relative_sigma();
    sum_z2 += z * z;
    EXPECT_LT(std::abs(z), 3.5) << seed;
  }
  std::printf("square walks, %d seeds: mean error %+.2f%%, rms(error / relative_sigma) %.2f\n", n,
              100 * sum / n, std::sqrt(sum_z2 / n));
  EXPECT_LT(std::abs(sum / n), 0.012);
  EXPECT_LT(std::sqrt(sum_z2 / n), 1.5);
}

TEST(StepLength, GnssLostDropsOpenSegment) {
  StepLengthEstimator e;
  SimOptions o;
  o.sigma_m = 0.5;
  Simulate(&e, {Walk(20, 0)}, o);  // shorter than a segment
  e.OnGnssLost();
  EXPECT_EQ(e.accepted_segments(), 0);
  EXPECT_EQ(e.dropped_segments(), 1);
  // Steps while GNSS is lost never count: a later fix re-anchors.
  for (int i = 0; i < 40; ++i) e.OnStep(static_cast<int64_t>(100 + i) * 500'000'000);
  e.OnGoodGnss(200'000'000'000, 1000.0, 1000.0);
  e.OnGoodGnss(201'000'000'000, 1000.0, 1000.5);
  EXPECT_EQ(e.accepted_segments(), 0);
}

TEST(StepLength, LongFixGapBreaksTheSpan) {
  StepLengthEstimator e;
  for (int i = 0; i < 40; ++i) e.OnStep(static_cast<int64_t>(i + 1) * 500'000'000);
  e.OnGoodGnss(0, 0.0, 0.0);
  e.OnGoodGnss(30'000'000'000, 0.0, 30.0);  // 30 s later, 30 m: not one span
  EXPECT_EQ(e.accepted_segments(), 0);
}

TEST(StepLength, ImplausibleSegmentsRejected) {
  StepLengthEstimator e;
  SimOptions o;
  o.report_every_nth_step = 2;  // detector misses every other step: 1.6 m "steps"
  Simulate(&e, {Walk(300, 0)}, o);
  EXPECT_EQ(e.accepted_segments(), 0);
  EXPECT_GE(e.rejected_segments(), 3);
  EXPECT_DOUBLE_EQ(e.step_length_m(), 0.7);
}

TEST(StepLength, LearnedValueIsPriorAndGnssRefinesIt) {
  StepLengthEstimator e;
  e.SetLearned(0.76, 0.8);
  EXPECT_TRUE(e.calibrated());
  EXPECT_DOUBLE_EQ(e.step_length_m(), 0.76);
  EXPECT_NEAR(e.confidence(), 0.8, 1e-12);
  Simulate(&e, {Walk(600, 200), Stand(5)}, SimOptions{});
  Report("learned 0.76 + 600 m at 0.8", e);
  EXPECT_NEAR(e.step_length_m(), 0.8, 0.016);
  EXPECT_GT(e.confidence(), 0.8);

  StepLengthEstimator c;
  c.SetLearned(5.0, 2.0);  // clamped to the bounds and to 0.99
  EXPECT_DOUBLE_EQ(c.step_length_m(), 1.2);
  EXPECT_NEAR(c.confidence(), 0.99, 1e-12);
  c.SetLearned(NAN, 0.5);
  EXPECT_EQ(c.invalid_count(), 1);
}

TEST(StepLength, StepsCountedByTimestampDespiteGnssLatency) {
  StepLengthEstimator a, b;
  SimOptions o;
  Simulate(&a, {Stand(10), Walk(300, 30), Stand(5)}, o);
  o.fix_latency_s = 0.7;  // fixes delivered after the steps that follow them
  Simulate(&b, {Stand(10), Walk(300, 30), Stand(5)}, o);
  EXPECT_GT(a.accepted_segments(), 5);
  EXPECT_EQ(a.accepted_segments(), b.accepted_segments());
  EXPECT_DOUBLE_EQ(a.gnss_steps(), b.gnss_steps());
  EXPECT_DOUBLE_EQ(a.step_length_m(), b.step_length_m());
}

TEST(StepLength, OutOfOrderAndNonFiniteFixesIgnored) {
  StepLengthEstimator e;
  e.OnGoodGnss(2'000'000'000, 0.0, 0.0);
  e.OnGoodGnss(1'000'000'000, 0.0, 0.0);
  e.OnGoodGnss(2'000'000'000, 0.0, 0.0);
  e.OnGoodGnss(3'000'000'000, NAN, 0.0);
  EXPECT_EQ(e.invalid_count(), 3);
}

TEST(StepLength, ConfidenceGrowsWithDistance) {
  StepLengthEstimator e;
  SimOptions o;
  double last = 0.0;
  for (int i = 0; i < 10; ++i) {
    Simulate(&e, {Walk(100, 45.0 * i), Stand(5)}, o);
    o.seed += 1;
    o.start_s += 1000.0;  // a new walk later on the same clock
    std::printf("after %4d m: confidence %.3f, length %.4f, runs %lld\n", 100 * (i + 1),
                e.confidence(), e.step_length_m(), static_cast<long long>(e.runs()));
    EXPECT_GE(e.confidence(), last - 0.05);
    last = e.confidence();
  }
  EXPECT_GT(last, 0.75);
  EXPECT_NEAR(e.step_length_m(), 0.8, 0.016);
}

}  // namespace
}  // namespace seamnav::core::pdr
