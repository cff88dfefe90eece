#include "core/pdr/step_detector.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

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
      const double vert = amp_mps2 * (std::sin(ph) + harmonic * std::sin(2 * ph + 0.7));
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
    // 60 s at 1.8 steps/s = 108 steps; the filter's 3 s of priming loses ~5.
    const int64_t n = Count(sim, 60.0);
    EXPECT_NEAR(n, 108 - 1.8 * 3, 3) << "rate " << rate;
  }
}

TEST(StepDetector, SecondHarmonicDoesNotDoubleCount) {
  GaitSim sim;
  sim.harmonic = 1.0;
  EXPECT_NEAR(Count(sim, 60.0), 103, 3);
}

TEST(StepDetector, AnyCarryingOrientationInDefaultMode) {
  GaitSim sim;
  sim.up = Eigen::Vector3d(0.3, 0.95, 0.05);  // phone upright in a pocket
  EXPECT_NEAR(Count(sim, 60.0), 103, 3);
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

}  // namespace
}  // namespace seamnav::core::pdr
