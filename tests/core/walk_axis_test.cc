// The walking direction from the gait (pdr::WalkAxisEstimator).
#include "core/pdr/walk_axis.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {
namespace {

constexpr double kPi = geo::kPi;
constexpr double kDeg = kPi / 180.0;

// A walker at 0.55 s a step, the phone level with its heading axis along
// +y (up +z). The walk goes misalignment_deg clockwise from +y. Vertical
// acceleration A cos(2 pi u) (u the phase in the step, heel strike at 0),
// forward -a sin(2 pi u) (fastest at heel strike: the derivative's shape),
// lateral sway at the stride's frequency. lead = false puts the forward
// acceleration a half step off (it lags the vertical one).
struct Gait {
  double misalignment_deg = 0.0;
  bool lead = true;
  double noise_mps2 = 0.0;
  double forward_mps2 = 1.0;
  double sway_mps2 = 0.4;
};

std::optional<double> Walk(const Gait& g, int steps, WalkAxisEstimator* est,
                           std::vector<WalkAxisObservation>* obs = nullptr) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, g.noise_mps2 > 0 ? g.noise_mps2 : 1.0);
  const double period_s = 0.55;
  const double rate_hz = 50.0;
  const Eigen::Vector3d up(0, 0, 1), axis(0, 1, 0);
  const double m = g.misalignment_deg * kDeg;
  // Clockwise from +y (north) seen from above: (sin m, cos m).
  const Eigen::Vector3d fwd(std::sin(m), std::cos(m), 0), right(std::cos(m), -std::sin(m), 0);
  const int n = static_cast<int>(steps * period_s * rate_hz);
  int next_step = 1;
  for (int i = 0; i <= n; ++i) {
    const double t = i / rate_hz;
    const double u = t / period_s;
    const double vertical = 2.0 * std::cos(2 * kPi * u);
    const double forward = (g.lead ? -1.0 : 1.0) * g.forward_mps2 * std::sin(2 * kPi * u);
    const double sway = g.sway_mps2 * std::sin(kPi * u);
    Eigen::Vector3d a = (9.81 + vertical) * up + forward * fwd + sway * right;
    if (g.noise_mps2 > 0) a += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    est->AddAccel(t_ns, a, up, axis);
    if (u >= next_step) {
      auto o = est->OnStep(t_ns);
      if (o && obs) obs->push_back(*o);
      ++next_step;
    }
  }
  return est->misalignment_rad();
}

double Deg(double rad) { return rad / kDeg; }

TEST(WalkAxis, FindsTheWalkingDirectionWhereverThePhonePoints) {
  for (double m : {0.0, 30.0, 90.0, 150.0, -60.0, -120.0, 180.0}) {
    WalkAxisEstimator est;
    Gait g;
    g.misalignment_deg = m;
    g.noise_mps2 = 0.3;
    auto got = Walk(g, 30, &est);
    ASSERT_TRUE(got.has_value()) << m;
    EXPECT_NEAR(std::remainder(Deg(*got) - m, 360.0), 0.0, 6.0) << m;
  }
}

TEST(WalkAxis, TheSignComesFromTheForwardAccelerationLeadingTheVertical) {
  // The same axis with the forward acceleration lagging instead: the
  // estimate points the other way (the rule, not an accident of the axis).
  WalkAxisEstimator est;
  Gait g;
  g.misalignment_deg = 20.0;
  g.lead = false;
  auto got = Walk(g, 30, &est);
  ASSERT_TRUE(got.has_value());
  EXPECT_NEAR(std::remainder(Deg(*got) - 200.0, 360.0), 0.0, 6.0);
}

TEST(WalkAxis, NothingUntilTheWindowIsFullAndNothingFromNonGait) {
  WalkAxisOptions o;
  o.window_steps = 8;
  {
    WalkAxisEstimator est(o);
    Gait g;
    // 8 steps make 7 strides: one short of the window.
    EXPECT_FALSE(Walk(g, 8, &est).has_value());
    EXPECT_TRUE(Walk(g, 10, &est).has_value());
  }
  {
    // Horizontal shaking with no relation to the bounce (a phone handled,
    // not carried): strides are observed, few pooled, and they disagree.
    WalkAxisEstimator est(o);
    Gait g;
    g.forward_mps2 = 0.0;
    g.sway_mps2 = 0.0;
    g.noise_mps2 = 1.0;
    std::vector<WalkAxisObservation> obs;
    EXPECT_FALSE(Walk(g, 40, &est, &obs).has_value());
    EXPECT_GT(obs.size(), 30u);
    const auto pooled = std::count_if(obs.begin(), obs.end(), [&](const WalkAxisObservation& w) {
      return w.sign_correlation >= o.min_sign_correlation;
    });
    EXPECT_LT(pooled, o.window_steps);
  }
}

TEST(WalkAxis, GapsAreNotStridesAndResetForgets) {
  WalkAxisEstimator est;
  Gait g;
  ASSERT_TRUE(Walk(g, 20, &est).has_value());
  est.Reset();
  EXPECT_FALSE(est.misalignment_rad().has_value());
  // Steps 3 s apart: no stride between them.
  WalkAxisEstimator lone;
  const Eigen::Vector3d up(0, 0, 1), axis(0, 1, 0);
  for (int i = 0; i < 600; ++i) {
    const int64_t t = i * 20'000'000LL;
    lone.AddAccel(t, Eigen::Vector3d(0, 0, 9.81 + std::sin(i * 0.3)), up, axis);
    if (i % 150 == 149) {
      EXPECT_FALSE(lone.OnStep(t).has_value());
    }
  }
}

TEST(WalkAxis, OptionsAreChecked) {
  WalkAxisOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.window_steps = 0;
  EXPECT_NE(o.Validate().message().find("window_steps"), std::string::npos);
  o = {};
  o.max_stride_s = 5.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.min_sign_correlation = 1.5;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace seamnav::core::pdr
