#include "core/filter/heading_kf.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "core/filter/update.h"
#include "core/geo/wgs84.h"

namespace seamnav::core::filter {
namespace {

using geo::DegToRad;
using geo::kPi;
using geo::RadToDeg;

constexpr int64_t kSecondNs = 1'000'000'000;

double AngleErrDeg(double a_rad, double b_rad) { return RadToDeg(geo::WrapPi(a_rad - b_rad)); }

ScalarMeasurement Mag(int64_t t_ns, double heading_rad, double sigma_rad) {
  ScalarMeasurement m;
  m.t_ns = t_ns;
  m.value = heading_rad;
  m.variance = sigma_rad * sigma_rad;
  return m;
}

TEST(HeadingKfOptionsTest, DefaultsValidateAndBadOnesDoNot) {
  EXPECT_TRUE(HeadingKfOptions{}.Validate().ok());
  HeadingKfOptions o;
  o.random_walk_rad2_per_s = -1.0;
  EXPECT_FALSE(HeadingKf::Create(o).ok());
  o = {};
  o.min_variance_rad2 = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_variance_rad2 = o.min_variance_rad2;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.turn_variance_rad2_per_rad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(o.Validate().ok());
}

TEST(HeadingKfTest, ConvergesToConstantMagneticHeadingWithNoise) {
  HeadingKf kf;
  ASSERT_TRUE(kf.Initialise(0, 0.0, DegToRad(90.0) * DegToRad(90.0)).ok());
  const double truth_rad = DegToRad(57.0);
  const double sigma_rad = DegToRad(5.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, sigma_rad);
  double sum_sq_deg2 = 0.0;
  double sum_nees = 0.0;
  int n = 0;
  for (int k = 1; k <= 600; ++k) {
    const int64_t t_ns = k * kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    const UpdateResult r = kf.Update(Mag(t_ns, truth_rad + noise(rng), sigma_rad));
    ASSERT_TRUE(r.applied()) << k << " " << UpdateReasonName(r.reason);
    EXPECT_GE(r.mahalanobis_sq, 0.0);
    if (k > 100) {
      const double e_deg = AngleErrDeg(kf.heading_rad(), truth_rad);
      sum_sq_deg2 += e_deg * e_deg;
      sum_nees += DegToRad(e_deg) * DegToRad(e_deg) / kf.variance_rad2();
      ++n;
    }
  }
  const double rms_deg = std::sqrt(sum_sq_deg2 / n);
  // Steady state sqrt(sqrt(q R)) = 1.7 deg; 5 deg raw noise.
  EXPECT_LT(rms_deg, 2.5);
  EXPECT_GT(rms_deg, 0.5);
  // A constant heading has no process noise: the reported variance, which
  // assumes the random walk, is conservative.
  EXPECT_LT(sum_nees / n, 1.0);
  EXPECT_NEAR(RadToDeg(kf.sigma_rad()), 1.7, 0.3);
  EXPECT_EQ(kf.applied_count(), 600);
  EXPECT_EQ(kf.predict_count(), 600);
}

TEST(HeadingKfTest, ReportedVarianceIsConsistentWhenTheModelHolds) {
  // Truth is the filter's own model: a random walk of the options' q.
  HeadingKf kf;
  const double sigma_rad = DegToRad(5.0);
  std::mt19937 rng(17);
  std::normal_distribution<double> unit(0.0, 1.0);
  double truth_rad = 2.0;
  ASSERT_TRUE(kf.Initialise(0, truth_rad + 0.1 * unit(rng), 0.01).ok());
  const double q_rad2 = kf.options().random_walk_rad2_per_s;
  double sum_nees = 0.0;
  int n = 0;
  for (int k = 1; k <= 20000; ++k) {
    truth_rad += std::sqrt(q_rad2) * unit(rng);
    ASSERT_TRUE(kf.Predict(k * kSecondNs, 0.0).ok());
    ASSERT_FALSE(
        kf.Update(Mag(k * kSecondNs, truth_rad + sigma_rad * unit(rng), sigma_rad)).rejected());
    if (k > 100) {
      const double e_rad = geo::WrapPi(kf.heading_rad() - truth_rad);
      sum_nees += e_rad * e_rad / kf.variance_rad2();
      ++n;
    }
  }
  EXPECT_NEAR(sum_nees / n, 1.0, 0.1);
}

TEST(HeadingKfTest, FollowsTurnsThroughTheControlInput) {
  HeadingKf kf;
  double truth_rad = DegToRad(10.0);
  ASSERT_TRUE(kf.Initialise(0, truth_rad, DegToRad(2.0) * DegToRad(2.0)).ok());
  const double sigma_rad = DegToRad(5.0);
  std::mt19937 rng(11);
  std::normal_distribution<double> mag_noise(0.0, sigma_rad);
  // 0.32 deg/sqrt(s): within the default random walk.
  std::normal_distribution<double> gyro_noise(0.0, DegToRad(0.1));
  // 10 Hz steps: straight, then 90 deg turns at 45 deg/s, alternating sides.
  double max_err_deg = 0.0;
  double sum_sq_deg2 = 0.0;
  for (int k = 1; k <= 3000; ++k) {
    const int64_t t_ns = k * (kSecondNs / 10);
    const int phase = k % 300;
    double u_rad = 0.0;
    if (phase >= 100 && phase < 120) u_rad = DegToRad(4.5) * ((k / 300) % 2 == 0 ? 1.0 : -1.0);
    truth_rad += u_rad;
    ASSERT_TRUE(kf.Predict(t_ns, u_rad * 1.01 + gyro_noise(rng)).ok());
    if (k % 10 == 0) {
      const UpdateResult r = kf.Update(Mag(t_ns, truth_rad + mag_noise(rng), sigma_rad));
      EXPECT_FALSE(r.rejected());
    }
    const double e_deg = AngleErrDeg(kf.heading_rad(), truth_rad);
    max_err_deg = std::max(max_err_deg, std::abs(e_deg));
    sum_sq_deg2 += e_deg * e_deg;
  }
  // Each turn's 1% scale error is 0.9 deg; the magnetic noise is averaged to
  // ~1.7 deg (1 sigma).
  std::printf("turns: RMS %.2f deg, max %.2f deg\n", std::sqrt(sum_sq_deg2 / 3000), max_err_deg);
  EXPECT_LT(std::sqrt(sum_sq_deg2 / 3000), 2.5);
  EXPECT_LT(max_err_deg, 8.0);  // ~4.5 sigma over 3000 correlated samples
  EXPECT_EQ(kf.gated_count(), 0);
}

TEST(HeadingKfTest, WithoutMeasurementsTheControlIsIntegratedExactly) {
  HeadingKf kf;
  ASSERT_TRUE(kf.Initialise(0, DegToRad(30.0), 1e-4).ok());
  double expected_rad = DegToRad(30.0);
  for (int k = 1; k <= 100; ++k) {
    const double u_rad = 0.01 * std::sin(0.1 * k);
    expected_rad += u_rad;
    ASSERT_TRUE(kf.Predict(k * kSecondNs, u_rad).ok());
  }
  EXPECT_NEAR(AngleErrDeg(kf.heading_rad(), expected_rad), 0.0, 1e-9);
}

TEST(HeadingKfTest, WrapsAcrossNorth) {
  HeadingKf kf;
  // Start at 350 deg, turn right by 20 deg: 10 deg.
  ASSERT_TRUE(kf.Initialise(0, DegToRad(350.0), 1e-4).ok());
  ASSERT_TRUE(kf.Predict(kSecondNs, DegToRad(20.0)).ok());
  EXPECT_NEAR(RadToDeg(kf.heading_rad()), 10.0, 1e-9);
  // And left by 30 deg: 340 deg, reported in [0, 2 pi).
  ASSERT_TRUE(kf.Predict(2 * kSecondNs, DegToRad(-30.0)).ok());
  EXPECT_NEAR(RadToDeg(kf.heading_rad()), 340.0, 1e-9);

  // Walking due north, magnetic readings scatter on both sides of 0/360.
  ASSERT_TRUE(kf.Initialise(0, DegToRad(359.0), DegToRad(3.0) * DegToRad(3.0)).ok());
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, DegToRad(3.0));
  for (int k = 1; k <= 300; ++k) {
    const int64_t t_ns = k * kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    // Values given in [0, 2 pi) as a magnetometer would, and one in (-pi, 0].
    double z = WrapTwoPi(noise(rng));
    if (k % 7 == 0) z = geo::WrapPi(z);
    const UpdateResult r = kf.Update(Mag(t_ns, z, DegToRad(3.0)));
    ASSERT_TRUE(r.applied()) << k;
    // A 359-vs-1 deg innovation is 2 deg, never 358: d2 stays small.
    EXPECT_LT(r.mahalanobis_sq, kChi2Dof1P999);
    EXPECT_GE(kf.heading_rad(), 0.0);
    EXPECT_LT(kf.heading_rad(), 2.0 * kPi);
    EXPECT_LT(std::abs(AngleErrDeg(kf.heading_rad(), 0.0)), 3.0) << k;
  }
}

TEST(HeadingKfTest, GatesMagneticDisturbancesAndRecovers) {
  HeadingKf kf;
  const double truth_rad = DegToRad(90.0);
  const double sigma_rad = DegToRad(5.0);
  ASSERT_TRUE(kf.Initialise(0, truth_rad, DegToRad(2.0) * DegToRad(2.0)).ok());
  int64_t t_ns = 0;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, sigma_rad);
  for (int k = 0; k < 60; ++k) {
    t_ns += kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    ASSERT_FALSE(kf.Update(Mag(t_ns, truth_rad + noise(rng), sigma_rad)).rejected());
  }
  // A 99.9% gate drops one good reading in a thousand.
  EXPECT_LE(kf.gated_count(), 1);
  const int64_t gated_before = kf.gated_count();
  // Steel beam: 50 deg off for 10 s. Gated, heading untouched.
  for (int k = 0; k < 10; ++k) {
    t_ns += kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    const double before = kf.heading_rad();
    const UpdateResult r = kf.Update(Mag(t_ns, truth_rad + DegToRad(50.0), sigma_rad));
    EXPECT_EQ(r.outcome, UpdateOutcome::kGated);
    EXPECT_EQ(r.reason, UpdateReason::kMahalanobisGate);
    EXPECT_GT(r.mahalanobis_sq, kChi2Dof1P999);
    EXPECT_EQ(kf.heading_rad(), before);
    EXPECT_TRUE(ToStatus(r).ok());
  }
  EXPECT_GE(kf.consecutive_gated(), 10);
  EXPECT_EQ(kf.gated_count() - gated_before, 10);
  EXPECT_LT(std::abs(AngleErrDeg(kf.heading_rad(), truth_rad)), 3.0);
  // Clean field again: accepted at once.
  t_ns += kSecondNs;
  ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
  EXPECT_TRUE(kf.Update(Mag(t_ns, truth_rad, sigma_rad)).applied());
  EXPECT_EQ(kf.consecutive_gated(), 0);

  // A genuine, persistent change the filter did not see (e.g. initialised
  // wrong): gated at first, but the variance grows while gated, so it is
  // eventually accepted and the filter converges to it.
  const double new_truth_rad = truth_rad + DegToRad(40.0);
  int first_applied = -1;
  for (int k = 0; k < 2000 && first_applied < 0; ++k) {
    t_ns += kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    if (kf.Update(Mag(t_ns, new_truth_rad, sigma_rad)).applied()) first_applied = k;
  }
  EXPECT_GT(first_applied, 0);
  std::printf("40 deg change accepted after %d s; error then %.1f deg, sigma %.1f deg\n",
              first_applied, AngleErrDeg(kf.heading_rad(), new_truth_rad),
              RadToDeg(kf.sigma_rad()));
  int applied = 0;
  for (int k = 0; k < 100; ++k) {
    t_ns += kSecondNs;
    ASSERT_TRUE(kf.Predict(t_ns, 0.0).ok());
    applied += kf.Update(Mag(t_ns, new_truth_rad + noise(rng), sigma_rad)).applied() ? 1 : 0;
  }
  EXPECT_GE(applied, 99);
  EXPECT_LT(std::abs(AngleErrDeg(kf.heading_rad(), new_truth_rad)), 3.0);
}

// The gate sits exactly at gate_chi2: with P + R = (5 deg)^2 the default
// 99.9% gate is 3.29 sigma = 16.5 deg. A reading inside it is applied; one
// just outside it, or a few times the gate out (a moderate disturbance, not
// only a gross one), is gated and leaves the state alone.
TEST(HeadingKfTest, GateIsAtGateChi2NotBeyond) {
  const double truth_rad = DegToRad(30.0);
  const double p_rad2 = DegToRad(3.0) * DegToRad(3.0);
  const double sigma_rad = DegToRad(4.0);  // P + R = (5 deg)^2
  const double s_rad = DegToRad(5.0);
  for (const double d2_over_gate : {0.9, 1.1, 2.0, 3.5}) {
    SCOPED_TRACE(d2_over_gate);
    const double off_rad = s_rad * std::sqrt(d2_over_gate * kChi2Dof1P999);
    for (const double sign : {1.0, -1.0}) {
      HeadingKf kf;
      ASSERT_TRUE(kf.Initialise(0, truth_rad, p_rad2).ok());
      const UpdateResult r = kf.Update(Mag(0, truth_rad + sign * off_rad, sigma_rad));
      EXPECT_NEAR(r.mahalanobis_sq, d2_over_gate * kChi2Dof1P999, 1e-9);
      if (d2_over_gate < 1.0) {
        EXPECT_TRUE(r.applied());
        EXPECT_GT(std::abs(AngleErrDeg(kf.heading_rad(), truth_rad)), 1.0);
      } else {
        EXPECT_EQ(r.outcome, UpdateOutcome::kGated);
        EXPECT_EQ(r.reason, UpdateReason::kMahalanobisGate);
        EXPECT_EQ(kf.heading_rad(), truth_rad);
        EXPECT_EQ(kf.variance_rad2(), p_rad2);
        EXPECT_EQ(kf.gated_count(), 1);
        EXPECT_EQ(kf.consecutive_gated(), 1);
      }
    }
  }
  // A tighter gate of the caller's (2 sigma) is honoured the same way.
  HeadingKf kf;
  ASSERT_TRUE(kf.Initialise(0, truth_rad, p_rad2).ok());
  ScalarMeasurement m = Mag(0, truth_rad + 2.5 * s_rad, sigma_rad);
  m.gate_chi2 = 4.0;
  EXPECT_EQ(kf.Update(m).outcome, UpdateOutcome::kGated);
  m.value = truth_rad + 1.5 * s_rad;
  EXPECT_TRUE(kf.Update(m).applied());
}

TEST(HeadingKfTest, RejectsBadInputAtTheBoundary) {
  HeadingKf kf;
  // Before Initialise.
  UpdateResult r = kf.Update(Mag(0, 0.0, 0.1));
  EXPECT_EQ(r.outcome, UpdateOutcome::kRejected);
  EXPECT_EQ(r.reason, UpdateReason::kNotInitialised);
  EXPECT_EQ(ToStatus(r).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(kf.Predict(0, 0.0).code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(kf.Initialise(0, std::numeric_limits<double>::quiet_NaN(), 0.1).ok());
  EXPECT_FALSE(kf.Initialise(0, 0.0, -0.1).ok());
  EXPECT_FALSE(kf.Initialise(0, 0.0, 0.0).ok());
  EXPECT_FALSE(kf.initialised());

  ASSERT_TRUE(kf.Initialise(10 * kSecondNs, 1.0, 0.01).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const int64_t t = 10 * kSecondNs;
  r = kf.Update(Mag(t, nan, 0.1));
  EXPECT_EQ(r.outcome, UpdateOutcome::kRejected);
  EXPECT_EQ(r.reason, UpdateReason::kNonFiniteValue);
  EXPECT_TRUE(std::isnan(r.mahalanobis_sq));
  EXPECT_EQ(ToStatus(r).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(kf.Update(Mag(t, inf, 0.1)).reason, UpdateReason::kNonFiniteValue);
  ScalarMeasurement m = Mag(t, 1.0, 0.1);
  m.variance = -0.01;
  EXPECT_EQ(kf.Update(m).reason, UpdateReason::kNonPositiveVariance);
  m.variance = 0.0;
  EXPECT_EQ(kf.Update(m).reason, UpdateReason::kNonPositiveVariance);
  m.variance = nan;
  EXPECT_EQ(kf.Update(m).reason, UpdateReason::kNonFiniteCovariance);
  m = Mag(t, 1.0, 0.1);
  m.gate_chi2 = nan;
  EXPECT_EQ(kf.Update(m).reason, UpdateReason::kInvalidGate);
  m.gate_chi2 = 0.0;
  EXPECT_EQ(kf.Update(m).reason, UpdateReason::kInvalidGate);
  m = Mag(t + 5 * kSecondNs, 1.0, 0.1);
  r = kf.Update(m);
  EXPECT_EQ(r.reason, UpdateReason::kTimeMismatch);
  EXPECT_EQ(ToStatus(r).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(kf.Update(Mag(std::numeric_limits<int64_t>::min(), 1.0, 0.1)).reason,
            UpdateReason::kTimeMismatch);
  EXPECT_EQ(kf.rejected_count(), 10);
  EXPECT_EQ(kf.heading_rad(), 1.0);
  EXPECT_EQ(kf.variance_rad2(), 0.01);

  // Predict: backwards in time and non-finite control refused, state kept.
  EXPECT_EQ(kf.Predict(t - 1, 0.0).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(kf.Predict(t, nan).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(kf.heading_rad(), 1.0);
  EXPECT_EQ(kf.t_ns(), t);
  EXPECT_TRUE(kf.Predict(t, 0.0).ok());  // same time: allowed

  // The gate can be disabled.
  m = Mag(t, 1.0 + DegToRad(170.0), 0.001);
  m.gate_chi2 = inf;
  EXPECT_TRUE(kf.Update(m).applied());
}

TEST(HeadingKfTest, VarianceStaysWithinFloorAndCeiling) {
  HeadingKf kf;
  ASSERT_TRUE(kf.Initialise(0, 0.0, 1e-3).ok());
  for (int k = 1; k <= 1000; ++k) {
    ASSERT_TRUE(kf.Predict(k * kSecondNs, 0.0).ok());
    ASSERT_TRUE(kf.Update(Mag(k * kSecondNs, 0.0, 1e-6)).applied());
  }
  EXPECT_EQ(kf.variance_rad2(), kf.options().min_variance_rad2);
  ASSERT_TRUE(kf.Predict(1'000'000 * kSecondNs, 0.0).ok());
  EXPECT_EQ(kf.variance_rad2(), kf.options().max_variance_rad2);
  ASSERT_TRUE(kf.Initialise(0, 0.0, 1e6).ok());
  EXPECT_EQ(kf.variance_rad2(), kf.options().max_variance_rad2);
}

TEST(HeadingKfTest, ProcessNoiseDoesNotDependOnHowTheControlIsSplit) {
  HeadingKf one;
  HeadingKf many;
  ASSERT_TRUE(one.Initialise(0, 0.0, 1e-3).ok());
  ASSERT_TRUE(many.Initialise(0, 0.0, 1e-3).ok());
  ASSERT_TRUE(one.Predict(2 * kSecondNs, DegToRad(90.0)).ok());
  for (int k = 1; k <= 20; ++k) ASSERT_TRUE(many.Predict(k * kSecondNs / 10, DegToRad(4.5)).ok());
  EXPECT_NEAR(one.heading_rad(), many.heading_rad(), 1e-12);
  EXPECT_NEAR(one.variance_rad2(), many.variance_rad2(), 1e-15);
  const HeadingKfOptions o;
  EXPECT_NEAR(one.variance_rad2(),
              1e-3 + 2.0 * o.random_walk_rad2_per_s + DegToRad(90.0) * o.turn_variance_rad2_per_rad,
              1e-15);
}

TEST(HeadingKfTest, AsMeasurementCarriesTheFilteredHeading) {
  HeadingKf kf;
  ASSERT_TRUE(kf.Initialise(42, 1.25, 0.004).ok());
  const ScalarMeasurement m = kf.AsMeasurement();
  EXPECT_EQ(m.t_ns, 42);
  EXPECT_EQ(m.value, 1.25);
  EXPECT_EQ(m.variance, 0.004);
  EXPECT_EQ(m.gate_chi2, kChi2Dof1P999);
}

TEST(UpdateTest, HelpersAndNames) {
  EXPECT_NEAR(WrapTwoPi(-1e-20), 0.0, 1e-12);
  EXPECT_LT(WrapTwoPi(-1e-20), 2.0 * kPi);
  EXPECT_NEAR(WrapTwoPi(7.0), 7.0 - 2.0 * kPi, 1e-12);
  EXPECT_NEAR(WrapTwoPi(-0.5), 2.0 * kPi - 0.5, 1e-12);
  EXPECT_TRUE(
      TimesWithin(std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::max(), 0));
  EXPECT_FALSE(TimesWithin(std::numeric_limits<int64_t>::max(), std::numeric_limits<int64_t>::min(),
                           std::numeric_limits<int64_t>::max()));
  EXPECT_TRUE(TimesWithin(-5, 5, 10));
  EXPECT_FALSE(TimesWithin(-5, 6, 10));
  EXPECT_DOUBLE_EQ(ElapsedSeconds(-1'500'000'000, 1'500'000'000), 3.0);
  EXPECT_STREQ(UpdateOutcomeName(UpdateOutcome::kGated), "gated");
  EXPECT_STRNE(UpdateReasonName(UpdateReason::kInnovationNotSpd), "unknown");
  EXPECT_NEAR(kChi2Dof2P999, -2.0 * std::log(0.001), 1e-12);
}

}  // namespace
}  // namespace seamnav::core::filter
