// The walking direction from the gait (pdr::WalkAxisEstimator).
#include "core/pdr/walk_axis.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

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

// A phone in the hand of a swinging arm: the walker of Walk() (forward along
// +y, x right, z up) with the phone on a pendulum of length_m below the
// shoulder, swung by amplitude_deg at the stride frequency (alpha = A sin(pi
// u), forward positive), the phone upright with its heading axis
// misalignment_deg anticlockwise of the walk. The swing's rate is at
// rate_harmonic times the stride frequency (1: a pendulum). with_rotation:
// the samples carry the phone's rotation (else only the level components).
struct Swing {
  double misalignment_deg = 90.0;
  double amplitude_deg = 20.0;
  double length_m = 0.6;
  double rate_harmonic = 1.0;
  bool with_rotation = true;
};

std::vector<WalkAxisObservation> SwingWalk(const Swing& sw, int steps, WalkAxisEstimator* est) {
  const double period_s = 0.55, rate_hz = 50.0;
  const Eigen::Vector3d fwd(0, 1, 0), up(0, 0, 1);
  const double m = sw.misalignment_deg * kDeg;
  const Eigen::Vector3d heading(-std::sin(m), std::cos(m), 0);
  const Eigen::Vector3d heading_right = heading.cross(up);
  const double amp = sw.amplitude_deg * kDeg;
  const double w = kPi * sw.rate_harmonic / period_s;  // rad/s of the swing's phase
  std::vector<WalkAxisObservation> obs;
  const int n = static_cast<int>(steps * period_s * rate_hz);
  int next_step = 1;
  for (int i = 0; i <= n; ++i) {
    const double t = i / rate_hz;
    const double u = t / period_s;
    const double a = amp * std::sin(w * t), ad = amp * w * std::cos(w * t),
                 add = -amp * w * w * std::sin(w * t);
    // The body's gait, as in Walk(), and the pendulum's acceleration.
    Eigen::Vector3d acc = (9.81 + 2.0 * std::cos(2 * kPi * u)) * up -
                          1.0 * std::sin(2 * kPi * u) * fwd +
                          0.4 * std::sin(kPi * u) * fwd.cross(up);
    acc += sw.length_m * ((add * std::cos(a) - ad * ad * std::sin(a)) * fwd +
                          (add * std::sin(a) + ad * ad * std::cos(a)) * up);
    const int64_t t_ns = static_cast<int64_t>(std::llround(t * 1e9));
    const double f = acc.dot(heading), r = acc.dot(heading_right), v = acc.dot(up);
    if (sw.with_rotation) {
      // The phone turned by a about the walker's right (x): its frame's view
      // of the walker's vectors is the inverse rotation.
      const Eigen::Matrix3d to_phone =
          Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix().transpose();
      est->AddLevel(t_ns, f, r, v, {Eigen::Vector3d(ad, 0, 0), to_phone * heading, to_phone * up});
    } else {
      est->AddLevel(t_ns, f, r, v);
    }
    if (u >= next_step) {
      if (auto o = est->OnStep(t_ns)) obs.push_back(*o);
      ++next_step;
    }
  }
  return obs;
}

TEST(WalkAxis, TheSwingOfAHandIsTakenOutBeforeTheSign) {
  // The arm's pendulum (6 m/s^2 fore and aft) drowns the body's gait: from
  // the level components alone the strides cannot agree on a sign. With the
  // phone's rotation the lever arm is fitted (0.6 m, along the phone's down)
  // and the sign comes from what is left.
  Swing sw;
  sw.with_rotation = false;
  WalkAxisEstimator bare;
  SwingWalk(sw, 30, &bare);
  const std::optional<double> without = bare.misalignment_rad();
  EXPECT_TRUE(!without || std::abs(Deg(geo::WrapPi(*without)) - 90.0) > 45.0) << Deg(*without);
  sw.with_rotation = true;
  WalkAxisEstimator est;
  const std::vector<WalkAxisObservation> obs = SwingWalk(sw, 30, &est);
  ASSERT_TRUE(est.misalignment_rad().has_value());
  EXPECT_NEAR(Deg(*est.misalignment_rad()), 90.0, 5.0);
  ASSERT_FALSE(obs.empty());
  // (0.65 m: the body's bounce at the step frequency shares some of the
  // swing's centripetal term.)
  EXPECT_NEAR(obs.back().lever_m.norm(), 0.6, 0.1);
  EXPECT_NEAR(obs.back().lever_m.z(), -0.6, 0.1);
  // The other way round too.
  sw.misalignment_deg = -90.0;
  WalkAxisEstimator other;
  SwingWalk(sw, 30, &other);
  ASSERT_TRUE(other.misalignment_rad().has_value());
  EXPECT_NEAR(Deg(*other.misalignment_rad()), -90.0, 5.0);
}

TEST(WalkAxis, APhoneTurningOtherwiseThanALimbIsNotFitted) {
  // Swung at three times the stride frequency (the phone handled, not a
  // pendulum: only the fundamental's share tells), too little (0.3 deg: held
  // ahead) or far too fast (60 deg: a phone turned over): no lever arm is
  // taken out.
  struct Case {
    double harmonic, amplitude_deg, length_m;
  };
  for (const Case& c : {Case{3.0, 10.0, 0.6}, Case{1.0, 0.3, 0.1}, Case{1.0, 60.0, 0.1}}) {
    Swing sw;
    sw.rate_harmonic = c.harmonic;
    sw.amplitude_deg = c.amplitude_deg;
    sw.length_m = c.length_m;
    WalkAxisEstimator est;
    const std::vector<WalkAxisObservation> obs = SwingWalk(sw, 20, &est);
    ASSERT_FALSE(obs.empty());
    for (const WalkAxisObservation& o : obs) {
      EXPECT_EQ(o.lever_m.norm(), 0.0) << c.harmonic << " " << c.amplitude_deg;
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
  o = {};
  o.max_swing_radps = 0.1;  // below min_swing_radps
  EXPECT_NE(o.Validate().message().find("max_swing_radps"), std::string::npos);
  o = {};
  o.min_swing_fundamental = 2.0;
  EXPECT_NE(o.Validate().message().find("min_swing_fundamental"), std::string::npos);
}

}  // namespace
}  // namespace seamnav::core::pdr
