#include "core/pdr/step_detector.h"

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include "core/state_archive.h"

namespace seamnav::core::pdr {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A walker's specific force in the phone frame: gravity along `up` plus a
// vertical gait oscillation at the step rate with a second harmonic, a
// sideways sway at half the step rate and white noise.
struct GaitSim {
  double rate_hz = 50;
  double step_hz = 1.8;
  double amp_mps2 = 2.0;
  double harmonic = 0.6;  // second-harmonic amplitude relative to the fundamental
  double noise_mps2 = 0.2;
  double jitter = 0.2;  // share of the period
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  unsigned seed = 1;
  // Optional handling events: maps (t, gait vertical) to the vertical specific
  // force minus gravity actually sensed.
  std::function<double(double, double)> handling;

  template <typename F>
  void Run(double seconds, F&& f) const {
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0, noise_mps2);
    std::uniform_real_distribution<double> jit(-jitter, jitter);
    const Eigen::Vector3d u = up.normalized();
    const Eigen::Vector3d side = u.unitOrthogonal();
    const int n = static_cast<int>(seconds * rate_hz);
    for (int k = 0; k < n; ++k) {
      const double t = (k + jit(rng)) / rate_hz;
      const double ph = 2 * kPi * step_hz * t;
      double vert = amp_mps2 * (std::sin(ph) + harmonic * std::sin(2 * ph + 0.7));
      if (handling) vert = handling(t, vert);
      const Eigen::Vector3d a = u * (9.81 + vert) + side * (0.8 * std::sin(ph / 2)) +
                                Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      f(AccelSample{static_cast<int64_t>(t * 1e9), a});
    }
  }
};

int64_t Count(const GaitSim& sim, double seconds, const StepDetectorOptions& o = {}) {
  StepDetector det(o);
  int64_t events = 0;
  sim.Run(seconds, [&](const AccelSample& s) { det.Add(s, [&](const StepEvent&) { ++events; }); });
  EXPECT_EQ(events, det.step_count());
  return det.step_count();
}

TEST(StepDetector, CountsAtEveryPhoneRate) {
  for (double rate : {50.0, 100.0, 200.0, 400.0}) {
    GaitSim sim;
    sim.rate_hz = rate;
    // 60 s at 1.8 steps/s = 108 steps; the steps of the last 1.5 s (the
    // filter's delay) are not reported yet.
    const int64_t n = Count(sim, 60.0);
    EXPECT_NEAR(n, 108 - 1.8 * 1.5, 2) << "rate " << rate;
  }
}

// A walk that starts with the stream: its first steps are counted, at their
// times, although the filter has no samples from before the start (it starts
// as if the walker had stood there at the mean vertical acceleration of the
// first half span). A filter that waited until it was full, after the 16
// samples that tell the rate, lost the first ~1.8 s: 3 of the 10 s walk's
// first 7 steps. The steps of the last 1.5 s (the filter's delay) are not
// reported yet. The same after a gap that restarts the grid.
TEST(StepDetector, CountsTheStepsOfTheFirstSeconds) {
  for (double rate : {25.0, 50.0, 100.0, 200.0}) {
    for (unsigned seed = 1; seed <= 4; ++seed) {
      GaitSim sim;
      sim.rate_hz = rate;
      sim.seed = seed;
      StepDetector det;
      std::vector<int64_t> times;
      auto on_step = [&](const StepEvent& e) { times.push_back(e.t_ns); };
      sim.Run(10.0, [&](const AccelSample& s) { det.Add(s, on_step); });
      // 8.5 s reported at 1.8 steps/s: 15 steps, the last of them not yet
      // confirmed by the extremum after it; 14 (the filter that waited found
      // 10-11, its first at 2.3-2.9 s). The gait's first extremum
      // is at 0.14 s, so the first whole step ends at its third, 0.69 s
      // (later if the detector skipped the 16 samples that told it the rate:
      // 0.64 s of them at 25 Hz).
      ASSERT_FALSE(times.empty()) << "rate " << rate << " seed " << seed;
      EXPECT_GE(times.size(), 13u) << "rate " << rate << " seed " << seed;
      EXPECT_LE(times.size(), 15u) << "rate " << rate << " seed " << seed;
      EXPECT_LT(times.front(), 800'000'000) << "rate " << rate << " seed " << seed;
      // A second walk after a 2 s gap (longer than max_gap_s) restarts the
      // filter: its first steps count as well.
      const size_t before = times.size();
      const int64_t shift = 12'000'000'000;
      sim.seed = seed + 10;
      sim.Run(10.0, [&](const AccelSample& s) {
        det.Add(AccelSample{s.t_ns + shift, s.accel_mps2}, on_step);
      });
      ASSERT_GT(times.size(), before);
      EXPECT_GE(times.size() - before, 13u) << "rate " << rate << " seed " << seed;
      // Its first step is its own: a half step left over from the first walk
      // (it ends on an odd one) does not complete a step across the gap.
      EXPECT_GT(times[before], shift + 600'000'000) << "rate " << rate << " seed " << seed;
      EXPECT_LT(times[before], shift + 800'000'000) << "rate " << rate << " seed " << seed;
    }
  }
}

// A snapshot that would make the detector index its probe arrays past their
// end (the rate not known yet, with more samples counted than the probe holds)
// is refused when it loads, instead of writing out of bounds at the next sample.
TEST(StepDetector, ASnapshotOutsideTheProbeIsRefused) {
  GaitSim sim;
  StepDetector det;
  int fed = 0;
  sim.Run(30.0, [&](const AccelSample& s) {
    if (fed++ < 1111) det.Add(s, [](const StepEvent&) {});
  });
  StateWriter w;
  w(det);
  std::string bytes = w.Take();
  {
    StepDetector copy;
    StateReader r(bytes);
    r(copy);
    ASSERT_TRUE(r.Finish().ok()) << r.status().ToString();
  }
  // configured_ (a byte), last_t_ns_, then probe_count_ =
  // 1111 (the gravity filter, earlier, counts the same samples).
  const std::string count("\x57\x04\0\0\0\0\0\0", 8);
  const size_t at = bytes.rfind(count);
  ASSERT_NE(at, std::string::npos);
  ASSERT_GE(at, 9u);
  ASSERT_EQ(bytes[at - 9], '\x01');
  bytes[at - 9] = '\0';  // "the rate is not known yet"
  StepDetector copy;
  StateReader r(bytes);
  r(copy);
  const Status st = r.Finish();
  EXPECT_EQ(st.code(), StatusCode::kDataLoss) << st.ToString();
  EXPECT_NE(st.message().find("StepDetector probe samples and lead"), std::string::npos)
      << st.ToString();
}

TEST(StepDetector, SecondHarmonicDoesNotDoubleCount) {
  GaitSim sim;
  sim.harmonic = 1.0;
  EXPECT_NEAR(Count(sim, 60.0), 108 - 1.8 * 1.5, 2);
}

TEST(StepDetector, AnyCarryingOrientationInDefaultMode) {
  GaitSim sim;
  sim.up = Eigen::Vector3d(0.3, 0.95, 0.05);  // phone upright in a pocket
  EXPECT_NEAR(Count(sim, 60.0), 108 - 1.8 * 1.5, 2);
  // The paper's Z-axis mode assumes the phone lies flat; it undercounts here.
  StepDetectorOptions z;
  z.axis = VerticalAxis::kPhoneZ;
  EXPECT_LT(Count(sim, 60.0, z), 90);
}

TEST(StepDetector, StandingStillCountsNothing) {
  GaitSim sim;
  sim.amp_mps2 = 0.0;
  sim.noise_mps2 = 0.05;
  EXPECT_EQ(Count(sim, 30.0), 0);
}

TEST(StepDetector, SwingBelowThrMinIsNotAStep) {
  GaitSim sim;
  sim.amp_mps2 = 0.15;  // peak-to-valley ~0.3-0.5 m/s^2 < thr_min 0.5
  sim.harmonic = 0.0;
  sim.noise_mps2 = 0.01;
  EXPECT_EQ(Count(sim, 30.0), 0);
}

TEST(StepDetector, HalfCycleDurationGate) {
  // 0.6 steps/s: half-cycles of 0.83 s exceed the 0.5 s limit of eq. (2).
  GaitSim slow;
  slow.step_hz = 0.6;
  slow.harmonic = 0.0;
  StepDetectorOptions o;
  o.band_low_hz = 0.3;
  EXPECT_EQ(Count(slow, 60.0, o), 0);
}

TEST(StepDetector, OutOfOrderSamplesDroppedAndCounted) {
  StepDetector det;
  det.Add({1'000'000'000, {0, 0, 9.8}}, [](const StepEvent&) {});
  det.Add({500'000'000, {0, 0, 9.8}}, [](const StepEvent&) {});
  EXPECT_EQ(det.dropped_samples(), 1);
}

TEST(StepDetector, ValidateNamesTheField) {
  StepDetectorOptions o;
  o.thr_min_mps2 = 0;
  auto d = StepDetector::Create(o);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("thr_min_mps2"), std::string::npos);
  o = {};
  o.max_half_cycle_s = 0.05;
  EXPECT_FALSE(StepDetector::Create(o).ok());
  EXPECT_TRUE(StepDetector::Create({}).ok());
}

TEST(StepDetector, SwingAboveThrMaxIsNotAStep) {
  // A 20 m/s^2 oscillation at a walking rate (phone flat): 40 m/s^2 peak to
  // valley, above thr_max (30), so eq. (2) rejects every half-cycle.
  GaitSim violent;
  violent.amp_mps2 = 20.0;
  violent.harmonic = 0.0;
  EXPECT_EQ(Count(violent, 30.0), 0);
  StepDetectorOptions z;
  z.axis = VerticalAxis::kPhoneZ;
  EXPECT_EQ(Count(violent, 30.0, z), 0);
  // Control: the same oscillation at half the amplitude (20 m/s^2 peak to
  // valley, inside the band) is counted, so only the upper bound rejected it.
  GaitSim strong = violent;
  strong.amp_mps2 = 10.0;
  EXPECT_NEAR(Count(strong, 30.0), 54 - 1.8 * 1.5, 2);
}

TEST(StepDetector, KnocksAndADropDoNotChangeTheCount) {
  // A normal walk (30 s at 1.8 steps/s) with three knocks and one drop. The
  // knocks land at the fundamental's rising zero crossing, halfway between a
  // valley and a peak (gait phase 0), where no extremum is completed. The
  // drop is 0.25 s of free fall (the gait is not sensed) ending in an impact
  // that stops the fall, starting at the falling zero crossing (phase 0.5).
  // Placed like this, the count is exactly that of the clean walk; other
  // placements can move it by one step.
  constexpr double kStepHz = 1.8;
  struct Knock {
    double cycle, accel_mps2, duration_s;
  };
  const Knock knocks[] = {{8, 40, 0.02}, {16, 50, 0.04}, {24, 60, 0.06}, {44, 60, 0.03}};
  constexpr double kFallS = 0.25;
  constexpr double kImpactMps2 = 100.0;
  constexpr double kImpactS = 9.81 * kFallS / kImpactMps2 * 1.2;  // stops the fall
  const double drop_t0 = 33.5 / kStepHz;
  for (unsigned seed = 1; seed <= 8; ++seed) {
    GaitSim clean;
    clean.seed = seed;
    const int64_t expected = Count(clean, 30.0);
    ASSERT_NEAR(expected, 54 - 1.8 * 1.5, 2) << "seed " << seed;
    GaitSim handled = clean;
    handled.handling = [&](double t, double vert) {
      for (const Knock& k : knocks) {
        const double t0 = k.cycle / kStepHz;
        if (t >= t0 && t < t0 + k.duration_s) return vert + k.accel_mps2;
      }
      if (t >= drop_t0 && t < drop_t0 + kFallS) return -9.81;  // free fall: specific force ~0
      if (t >= drop_t0 + kFallS && t < drop_t0 + kFallS + kImpactS) return kImpactMps2;
      return vert;
    };
    EXPECT_EQ(Count(handled, 30.0), expected) << "seed " << seed;
  }
}

}  // namespace
}  // namespace seamnav::core::pdr
