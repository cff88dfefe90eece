#include "core/filter/outdoor_ekf.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/filter/update.h"
#include "core/geo/wgs84.h"

namespace seamnav::core::filter {
namespace {

using geo::DegToRad;
using geo::kPi;
using geo::RadToDeg;

constexpr int64_t kMsNs = 1'000'000;
constexpr int64_t kSecondNs = 1'000'000'000;

PositionMeasurement Gnss(int64_t t_ns, double east_m, double north_m, double sigma_m) {
  PositionMeasurement m;
  m.t_ns = t_ns;
  m.value_m = {east_m, north_m};
  m.covariance_m2 = Eigen::Matrix2d::Identity() * sigma_m * sigma_m;
  return m;
}

ScalarMeasurement Scalar(int64_t t_ns, double value, double sigma) {
  ScalarMeasurement m;
  m.t_ns = t_ns;
  m.value = value;
  m.variance = sigma * sigma;
  return m;
}

OutdoorCovariance DefaultInitialCovariance() {
  return OutdoorEkf::DiagonalCovariance(5.0, 5.0, 0.15, DegToRad(20.0));
}

bool IsSymmetricPositiveDefinite(const OutdoorCovariance& p) {
  if (!p.allFinite()) return false;
  if (p != p.transpose()) return false;  // exactly: the filter symmetrises
  Eigen::SelfAdjointEigenSolver<OutdoorCovariance> es(p);
  return es.eigenvalues().minCoeff() > 0.0;
}

// ---------------------------------------------------------------------------
// Eq. (20)-(22): transition and Jacobians.

TEST(OutdoorTransitionTest, WithoutControlIsEquation20) {
  OutdoorState x;
  x << 10.0, -4.0, 0.7, DegToRad(30.0);
  const OutdoorState next = OutdoorTransition(x, 0.0);
  EXPECT_DOUBLE_EQ(next(kEast), 10.0 + 0.7 * std::sin(DegToRad(30.0)));
  EXPECT_DOUBLE_EQ(next(kNorth), -4.0 + 0.7 * std::cos(DegToRad(30.0)));
  EXPECT_DOUBLE_EQ(next(kStepLength), 0.7);
  EXPECT_DOUBLE_EQ(next(kHeading), DegToRad(30.0));
  // Heading clockwise from north: 90 deg walks east.
  x(kHeading) = DegToRad(90.0);
  const OutdoorState east = OutdoorTransition(x, 0.0);
  EXPECT_NEAR(east(kEast), 10.7, 1e-12);
  EXPECT_NEAR(east(kNorth), -4.0, 1e-12);
  // With a control the step follows the mid-step heading (the chord of an arc).
  x(kHeading) = 0.0;
  const OutdoorState turned = OutdoorTransition(x, DegToRad(90.0));
  EXPECT_NEAR(turned(kEast), 10.0 + 0.7 * std::sin(DegToRad(45.0)), 1e-12);
  EXPECT_NEAR(turned(kNorth), -4.0 + 0.7 * std::cos(DegToRad(45.0)), 1e-12);
  EXPECT_NEAR(turned(kHeading), DegToRad(90.0), 1e-12);
  // Across north, wrapped to [0, 2 pi).
  x(kHeading) = DegToRad(350.0);
  EXPECT_NEAR(RadToDeg(OutdoorTransition(x, DegToRad(20.0))(kHeading)), 10.0, 1e-9);
}

TEST(OutdoorTransitionTest, Equation22JacobianMatchesCentralDifferences) {
  std::mt19937 rng(2018);
  std::uniform_real_distribution<double> pos(-500.0, 500.0);
  std::uniform_real_distribution<double> step(0.3, 1.2);
  std::uniform_real_distribution<double> heading(-4.0 * kPi, 4.0 * kPi);
  std::uniform_real_distribution<double> turn(-1.0, 1.0);
  const double h = 1e-6;
  for (int trial = 0; trial < 1000; ++trial) {
    OutdoorState x;
    x << pos(rng), pos(rng), step(rng), heading(rng);
    const double u = trial % 4 == 0 ? 0.0 : turn(rng);
    const OutdoorJacobian f = OutdoorTransitionJacobian(x, u);
    OutdoorJacobian numeric;
    for (int j = 0; j < kOutdoorStateSize; ++j) {
      OutdoorState xp = x;
      OutdoorState xm = x;
      xp(j) += h;
      xm(j) -= h;
      OutdoorState d = OutdoorTransition(xp, u) - OutdoorTransition(xm, u);
      d(kHeading) = geo::WrapPi(d(kHeading));  // the output heading is wrapped
      numeric.col(j) = d / (2.0 * h);
    }
    ASSERT_LT((f - numeric).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial << "\n"
                                                         << f << "\n"
                                                         << numeric;
    // Eq. (22) as printed for u = 0.
    if (u == 0.0) {
      EXPECT_DOUBLE_EQ(f(kEast, kStepLength), std::sin(x(kHeading)));
      EXPECT_DOUBLE_EQ(f(kEast, kHeading), x(kStepLength) * std::cos(x(kHeading)));
      EXPECT_DOUBLE_EQ(f(kNorth, kStepLength), std::cos(x(kHeading)));
      EXPECT_DOUBLE_EQ(f(kNorth, kHeading), -x(kStepLength) * std::sin(x(kHeading)));
    }
    // Control Jacobian.
    OutdoorState du = OutdoorTransition(x, u + h) - OutdoorTransition(x, u - h);
    du(kHeading) = geo::WrapPi(du(kHeading));
    const OutdoorControlVector g_numeric = du / (2.0 * h);
    ASSERT_LT((OutdoorControlJacobian(x, u) - g_numeric).cwiseAbs().maxCoeff(), 1e-7)
        << "trial " << trial;
  }
}

TEST(OutdoorTransitionTest, GnssJacobianMatchesCentralDifferences) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> pos(-500.0, 500.0);
  std::uniform_real_distribution<double> step(0.3, 1.2);
  std::uniform_real_distribution<double> heading(-4.0 * kPi, 4.0 * kPi);
  std::uniform_real_distribution<double> fraction(-1.0, 1.0);
  const double h = 1e-6;
  for (int trial = 0; trial < 1000; ++trial) {
    OutdoorState x;
    x << pos(rng), pos(rng), step(rng), heading(rng);
    const double a = trial % 4 == 0 ? 0.0 : fraction(rng);
    Eigen::Matrix<double, 2, kOutdoorStateSize> numeric;
    for (int j = 0; j < kOutdoorStateSize; ++j) {
      OutdoorState xp = x;
      OutdoorState xm = x;
      xp(j) += h;
      xm(j) -= h;
      numeric.col(j) = (OutdoorGnssPrediction(xp, a) - OutdoorGnssPrediction(xm, a)) / (2.0 * h);
    }
    ASSERT_LT((OutdoorGnssJacobian(x, a) - numeric).cwiseAbs().maxCoeff(), 1e-7) << trial;
  }
  // a = 0: eq. (21)'s selection rows.
  OutdoorState x;
  x << 1.0, 2.0, 0.7, 0.3;
  Eigen::Matrix<double, 2, kOutdoorStateSize> h21 =
      Eigen::Matrix<double, 2, kOutdoorStateSize>::Zero();
  h21(0, kEast) = 1.0;
  h21(1, kNorth) = 1.0;
  EXPECT_EQ(OutdoorGnssJacobian(x, 0.0), h21);
  EXPECT_EQ(OutdoorGnssPrediction(x, 0.0), Eigen::Vector2d(1.0, 2.0));
}

TEST(OutdoorEkfTest, GnssBetweenStepsIsModelledAtItsFractionOfAStep) {
  OutdoorEkf ekf;
  const OutdoorCovariance p0 = OutdoorEkf::DiagonalCovariance(0.01, 0.01, 0.001, 0.001);
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.75, DegToRad(90.0), p0).ok());  // walking east
  ASSERT_TRUE(ekf.Predict(500 * kMsNs, 0.0).ok());
  EXPECT_EQ(ekf.last_step_interval_ns(), 0);  // from Initialise: not a cadence
  ASSERT_TRUE(ekf.Predict(1000 * kMsNs, 0.0).ok());
  EXPECT_EQ(ekf.last_step_interval_ns(), 500 * kMsNs);
  EXPECT_NEAR(ekf.east_m(), 1.5, 1e-9);
  // 0.2 s after the step (40% of a step): the walker is at 1.8 m.
  PositionMeasurement g = Gnss(1200 * kMsNs, 1.8, 0.0, 3.0);
  UpdateResult r = ekf.UpdateGnss(g);
  ASSERT_TRUE(r.applied());
  EXPECT_LT(r.mahalanobis_sq, 1e-6);
  EXPECT_NEAR(ekf.east_m(), 1.5, 1e-6);  // zero innovation: unchanged
  // A late fix, timed 0.1 s before the step: 1.35 m.
  r = ekf.UpdateGnss(Gnss(900 * kMsNs, 1.35, 0.0, 3.0));
  EXPECT_LT(r.mahalanobis_sq, 1e-6);
  // Long after the last step (> 1.5 intervals): standing, eq. (21) as printed.
  r = ekf.UpdateGnss(Gnss(1900 * kMsNs, 1.5, 0.0, 3.0));
  EXPECT_LT(r.mahalanobis_sq, 1e-6);

  // Switched off: eq. (21) as printed, the 40% of a step is an innovation.
  OutdoorEkfOptions o;
  o.gnss_step_extrapolation = false;
  OutdoorEkf paper(o);
  ASSERT_TRUE(paper.Initialise(0, 0.0, 0.0, 0.75, DegToRad(90.0), p0).ok());
  ASSERT_TRUE(paper.Predict(500 * kMsNs, 0.0).ok());
  ASSERT_TRUE(paper.Predict(1000 * kMsNs, 0.0).ok());
  r = paper.UpdateGnss(g);
  EXPECT_GT(paper.east_m(), 1.5 + 1e-4);
}

// Eq. (22) through the filter: an uncertain heading makes the walked position
// uncertain across the track, not along it, and a fix beside the track turns
// the heading towards it (both need the signs of the Jacobian's heading
// column: a step along phi moves by P (cos phi, -sin phi) per radian).
TEST(OutdoorEkfTest, HeadingUncertaintySpreadsThePositionAcrossTheTrack) {
  OutdoorEkf ekf;
  const double heading0 = DegToRad(45.0);  // walking north-east
  const double step_m = 0.7;
  const OutdoorCovariance p0 = OutdoorEkf::DiagonalCovariance(0.01, 0.01, 0.001, DegToRad(20.0));
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, step_m, heading0, p0).ok());
  constexpr int kSteps = 10;
  for (int k = 1; k <= kSteps; ++k) ASSERT_TRUE(ekf.Predict(k * 500 * kMsNs, 0.0).ok());
  const Eigen::Vector2d along(std::sin(heading0), std::cos(heading0));
  const Eigen::Vector2d right(std::cos(heading0), -std::sin(heading0));  // clockwise of along
  const Eigen::Vector2d walked = kSteps * step_m * along;
  EXPECT_NEAR(ekf.east_m(), walked.x(), 1e-9);
  EXPECT_NEAR(ekf.north_m(), walked.y(), 1e-9);

  const Eigen::Matrix2d pos = ekf.covariance().topLeftCorner<2, 2>();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(pos);
  const Eigen::Vector2d major = es.eigenvectors().col(1);  // largest eigenvalue
  // ~7 m walked with a 20 deg heading sigma: ~2.4 m across the track, while
  // along it only the small position and step-length noise adds up.
  EXPECT_GT(std::sqrt(es.eigenvalues()(1)), 2.0);
  EXPECT_LT(std::sqrt(es.eigenvalues()(0)), 0.3);
  EXPECT_GT(std::abs(major.dot(right)), 0.999);
  EXPECT_LT(std::sqrt(along.dot(pos * along)), 0.3);
  EXPECT_LT(pos(0, 1), 0.0);  // across a north-east track: east and north anti-correlated

  // A fix 2 m to the right of the walked position: the heading turns
  // clockwise, but not past the bearing of the fix from the start.
  const Eigen::Vector2d fix = walked + 2.0 * right;
  const UpdateResult r = ekf.UpdateGnss(Gnss(kSteps * 500 * kMsNs, fix.x(), fix.y(), 1.0));
  ASSERT_TRUE(r.applied());
  const double bearing = std::atan2(fix.x(), fix.y());
  EXPECT_GT(ekf.heading_rad(), heading0 + DegToRad(5.0));
  EXPECT_LT(ekf.heading_rad(), bearing);
  // The position moves towards the fix across the track, hardly along it.
  const Eigen::Vector2d moved = Eigen::Vector2d(ekf.east_m(), ekf.north_m()) - walked;
  EXPECT_GT(moved.dot(right), 1.0);
  EXPECT_LT(std::abs(moved.dot(along)), 0.2);
}

TEST(OutdoorEkfTest, HoldStandsAtTheLastStepAndTheCallerMayGiveTheFraction) {
  OutdoorEkf ekf;
  const OutdoorCovariance p0 = OutdoorEkf::DiagonalCovariance(0.01, 0.01, 0.001, 0.001);
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.75, DegToRad(90.0), p0).ok());  // walking east
  ASSERT_TRUE(ekf.Predict(500 * kMsNs, 0.0).ok());
  ASSERT_TRUE(ekf.Predict(1000 * kMsNs, 0.0).ok());
  // The caller knows the next step came 0.5 s later: a fix 0.1 s after this
  // one is 20% of a step ahead.
  UpdateResult r = ekf.UpdateGnss(Gnss(1100 * kMsNs, 1.65, 0.0, 3.0), 0.2);
  ASSERT_TRUE(r.applied());
  EXPECT_LT(r.mahalanobis_sq, 1e-6);
  EXPECT_TRUE(ekf.UpdateGnss(Gnss(1100 * kMsNs, 1.65, 0.0, 3.0), 2.0).rejected());
  // 3 s later, with no step since, the walker stood: fixes apply where he is.
  EXPECT_TRUE(ekf.UpdateGnss(Gnss(4000 * kMsNs, 1.5, 0.0, 3.0)).rejected());  // time mismatch
  ASSERT_TRUE(ekf.Hold(4000 * kMsNs).ok());
  EXPECT_EQ(ekf.t_ns(), 4000 * kMsNs);
  EXPECT_NEAR(ekf.east_m(), 1.5, 1e-6);
  r = ekf.UpdateGnss(Gnss(4000 * kMsNs, 1.5, 0.0, 3.0));
  ASSERT_TRUE(r.applied());
  EXPECT_LT(r.mahalanobis_sq, 1e-6);
  EXPECT_EQ(ekf.Hold(3000 * kMsNs).code(), StatusCode::kOutOfRange);
  // Standing broke the cadence: the next step's interval does not count.
  ASSERT_TRUE(ekf.Predict(4500 * kMsNs, 0.0).ok());
  EXPECT_EQ(ekf.last_step_interval_ns(), 0);
  OutdoorEkf none;
  EXPECT_EQ(none.Hold(0).code(), StatusCode::kFailedPrecondition);
}

// ---------------------------------------------------------------------------
// Options, initialisation, boundary checks.

TEST(OutdoorEkfTest, OptionsValidate) {
  EXPECT_TRUE(OutdoorEkfOptions{}.Validate().ok());
  OutdoorEkfOptions o;
  o.position_sigma_per_step_m = 0.0;
  EXPECT_FALSE(OutdoorEkf::Create(o).ok());
  o = {};
  o.min_step_length_m = 1.0;
  o.max_step_length_m = 0.5;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.max_consecutive_failures = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.reset_heading_sigma_rad = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_TRUE(OutdoorEkf::Create(OutdoorEkfOptions{}).ok());
}

TEST(OutdoorEkfTest, InitialiseChecksItsInput) {
  OutdoorEkf ekf;
  const OutdoorCovariance p0 = DefaultInitialCovariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ekf.Initialise(0, nan, 0.0, 0.7, 0.0, p0).ok());
  EXPECT_FALSE(ekf.Initialise(0, 2e8, 0.0, 0.7, 0.0, p0).ok());
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 0.05, 0.0, p0).ok());
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 3.0, 0.0, p0).ok());
  OutdoorCovariance bad = p0;
  bad(0, 1) = 1.0;  // asymmetric
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, bad).ok());
  bad = p0;
  bad(kHeading, kHeading) = -1.0;
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, bad).ok());
  bad = p0;
  bad(0, 1) = bad(1, 0) = 25.0;  // perfectly correlated: PSD, not PD
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, bad).ok());
  bad = p0;
  bad(2, 2) = nan;
  EXPECT_FALSE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, bad).ok());
  EXPECT_FALSE(ekf.initialised());
  EXPECT_EQ(ekf.Predict(0).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(ekf.UpdateGnss(Gnss(0, 0.0, 0.0, 3.0)).reason, UpdateReason::kNotInitialised);
  EXPECT_EQ(ekf.UpdateHeading(Scalar(0, 0.0, 0.1)).reason, UpdateReason::kNotInitialised);
  EXPECT_EQ(ekf.UpdateStepLength(Scalar(0, 0.7, 0.1)).reason, UpdateReason::kNotInitialised);

  ASSERT_TRUE(ekf.Initialise(5, 1.0, 2.0, 0.7, DegToRad(-90.0), p0).ok());
  EXPECT_TRUE(ekf.initialised());
  EXPECT_EQ(ekf.t_ns(), 5);
  EXPECT_EQ(ekf.east_m(), 1.0);
  EXPECT_EQ(ekf.north_m(), 2.0);
  EXPECT_EQ(ekf.step_length_m(), 0.7);
  EXPECT_NEAR(RadToDeg(ekf.heading_rad()), 270.0, 1e-9);
  EXPECT_EQ(ekf.covariance(), p0);
  EXPECT_NEAR(ekf.position_sigma_m(), 5.0, 1e-12);
  ekf.Clear();
  EXPECT_FALSE(ekf.initialised());
}

TEST(OutdoorEkfTest, PositionSigmaIsTheSemiMajorAxis) {
  OutdoorEkf ekf;
  OutdoorCovariance p = OutdoorEkf::DiagonalCovariance(2.0, 1.0, 0.1, 0.1);
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, p).ok());
  EXPECT_NEAR(ekf.position_sigma_m(), 2.0, 1e-12);
  EXPECT_NEAR(ekf.position_rms_sigma_m(), std::sqrt(2.5), 1e-12);
  // Correlated: eigenvalues of [[3, 1], [1, 3]] are 4 and 2.
  p(kEast, kEast) = 3.0;
  p(kNorth, kNorth) = 3.0;
  p(kEast, kNorth) = p(kNorth, kEast) = 1.0;
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, p).ok());
  EXPECT_NEAR(ekf.position_sigma_m(), 2.0, 1e-12);
  EXPECT_NEAR(ekf.position_rms_sigma_m(), std::sqrt(3.0), 1e-12);
}

TEST(OutdoorEkfTest, RejectsBadMeasurementsAtTheBoundary) {
  OutdoorEkf ekf;
  const int64_t t = 100 * kSecondNs;
  ASSERT_TRUE(ekf.Initialise(t, 0.0, 0.0, 0.7, 0.0, DefaultInitialCovariance()).ok());
  const OutdoorState x0 = ekf.state();
  const OutdoorCovariance p0 = ekf.covariance();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  UpdateResult r = ekf.UpdateGnss(Gnss(t, nan, 0.0, 3.0));
  EXPECT_EQ(r.outcome, UpdateOutcome::kRejected);
  EXPECT_EQ(r.reason, UpdateReason::kNonFiniteValue);
  EXPECT_TRUE(std::isnan(r.mahalanobis_sq));
  EXPECT_FALSE(r.filter_reset);
  EXPECT_EQ(ToStatus(r).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ekf.UpdateGnss(Gnss(t, 0.0, inf, 3.0)).reason, UpdateReason::kNonFiniteValue);
  PositionMeasurement g = Gnss(t, 1.0, 1.0, 3.0);
  g.covariance_m2(1, 1) = nan;
  EXPECT_EQ(ekf.UpdateGnss(g).reason, UpdateReason::kNonFiniteCovariance);
  g = Gnss(t, 1.0, 1.0, 3.0);
  g.covariance_m2(0, 0) = -9.0;
  EXPECT_EQ(ekf.UpdateGnss(g).reason, UpdateReason::kNonPositiveVariance);
  g = Gnss(t, 1.0, 1.0, 3.0);
  g.covariance_m2(0, 1) = g.covariance_m2(1, 0) = 10.0;  // |rho| > 1
  EXPECT_EQ(ekf.UpdateGnss(g).reason, UpdateReason::kNonPositiveVariance);
  g = Gnss(t, 1.0, 1.0, 3.0);
  g.covariance_m2(0, 1) = 1.0;
  EXPECT_EQ(ekf.UpdateGnss(g).reason, UpdateReason::kAsymmetricCovariance);
  EXPECT_EQ(ekf.UpdateGnss(PositionMeasurement{}).reason, UpdateReason::kNonPositiveVariance);
  g = Gnss(t, 1.0, 1.0, 3.0);
  g.gate_chi2 = -1.0;
  EXPECT_EQ(ekf.UpdateGnss(g).reason, UpdateReason::kInvalidGate);
  EXPECT_EQ(ekf.UpdateGnss(Gnss(t, 3e8, 0.0, 3.0)).reason, UpdateReason::kValueOutOfBounds);
  r = ekf.UpdateGnss(Gnss(t - 2 * kSecondNs, 1.0, 1.0, 3.0));
  EXPECT_EQ(r.reason, UpdateReason::kTimeMismatch);
  EXPECT_EQ(ToStatus(r).code(), StatusCode::kOutOfRange);

  EXPECT_EQ(ekf.UpdateHeading(Scalar(t, nan, 0.1)).reason, UpdateReason::kNonFiniteValue);
  EXPECT_EQ(ekf.UpdateHeading(Scalar(t, 0.1, inf)).reason, UpdateReason::kNonFiniteCovariance);
  ScalarMeasurement s = Scalar(t, 0.1, 0.1);
  s.variance = -1e-4;
  EXPECT_EQ(ekf.UpdateHeading(s).reason, UpdateReason::kNonPositiveVariance);
  EXPECT_EQ(ekf.UpdateStepLength(Scalar(t, nan, 0.01)).reason, UpdateReason::kNonFiniteValue);
  EXPECT_EQ(ekf.UpdateStepLength(Scalar(t, 0.0, 0.01)).reason, UpdateReason::kValueOutOfBounds);
  EXPECT_EQ(ekf.UpdateStepLength(Scalar(t, -0.7, 0.01)).reason, UpdateReason::kValueOutOfBounds);
  s = Scalar(t, 0.7, 0.01);
  s.variance = 0.0;
  EXPECT_EQ(ekf.UpdateStepLength(s).reason, UpdateReason::kNonPositiveVariance);

  EXPECT_EQ(ekf.rejected_count(), 17);
  EXPECT_EQ(ekf.reset_count(), 0);
  EXPECT_EQ(ekf.state(), x0);
  EXPECT_EQ(ekf.covariance(), p0);

  // Predict: out-of-order and non-finite control refused, state unchanged.
  EXPECT_EQ(ekf.Predict(t - 1).code(), StatusCode::kOutOfRange);
  EXPECT_EQ(ekf.Predict(t + 1, nan).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ekf.state(), x0);
  EXPECT_EQ(ekf.step_count(), 0);
}

TEST(OutdoorEkfTest, GnssCovarianceHelpers) {
  // HDOP x UERE is the horizontal (2-D) RMS: half of its square per axis.
  const Eigen::Matrix2d hdop = GnssCovarianceFromHdop(1.5, 4.0);
  EXPECT_NEAR(hdop(0, 0), 18.0, 1e-12);
  EXPECT_NEAR(hdop(1, 1), 18.0, 1e-12);
  EXPECT_EQ(hdop(0, 1), 0.0);
  EXPECT_EQ(GnssCovarianceFromHdop(-1.0, 4.0), Eigen::Matrix2d::Zero());
  // Android accuracy: 68% of fixes within that radius.
  const Eigen::Matrix2d acc = GnssCovarianceFromAndroidAccuracy(5.0);
  const double sigma_m = std::sqrt(acc(0, 0));
  EXPECT_NEAR(1.0 - std::exp(-25.0 / (2.0 * sigma_m * sigma_m)), 0.68, 1e-12);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, sigma_m);
  int inside = 0;
  for (int i = 0; i < 100000; ++i) inside += std::hypot(n(rng), n(rng)) <= 5.0 ? 1 : 0;
  EXPECT_NEAR(inside / 100000.0, 0.68, 0.01);
  EXPECT_EQ(GnssCovarianceFromAndroidAccuracy(std::numeric_limits<double>::quiet_NaN()),
            Eigen::Matrix2d::Zero());
}

TEST(OutdoorEkfTest, HeadingUpdateWrapsTheInnovation) {
  OutdoorEkf ekf;
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.7, DegToRad(359.0),
                             OutdoorEkf::DiagonalCovariance(1.0, 1.0, 0.1, DegToRad(5.0)))
                  .ok());
  const UpdateResult r = ekf.UpdateHeading(Scalar(0, DegToRad(3.0), DegToRad(5.0)));
  ASSERT_TRUE(r.applied());
  // 4 deg innovation, equal variances: halfway, i.e. 1 deg.
  EXPECT_NEAR(r.mahalanobis_sq, 16.0 / 50.0, 1e-9);
  EXPECT_NEAR(RadToDeg(ekf.heading_rad()), 1.0, 1e-9);
  EXPECT_NEAR(RadToDeg(std::sqrt(ekf.covariance()(kHeading, kHeading))), 5.0 / std::sqrt(2.0),
              1e-9);
}

TEST(OutdoorEkfTest, StepLengthMeasurementsPullTheStepLength) {
  OutdoorEkf ekf;
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.65, 0.0, DefaultInitialCovariance()).ok());
  for (int k = 1; k <= 200; ++k) {
    ASSERT_TRUE(ekf.Predict(k * 550 * kMsNs, 0.0).ok());
    if (k % 10 == 0) {
      ASSERT_TRUE(ekf.UpdateStepLength(Scalar(k * 550 * kMsNs, 0.75, 0.01)).applied());
    }
  }
  EXPECT_NEAR(ekf.step_length_m(), 0.75, 0.005);
}

// ---------------------------------------------------------------------------
// Simulated walk: straight legs and turns, 0.75 m steps, the filter started at
// 0.65 m; GNSS 3 m (1 sigma per axis) at 1 Hz on its own clock; a heading
// measurement with 5 deg noise at every step; the gyro heading increment as
// control (or not, the paper's form).

struct WalkConfig {
  uint32_t seed = 1;
  bool use_control = true;
  int steps = 1400;
  int64_t step_period_ns = 550 * kMsNs;
  double step_length_m = 0.75;
  double gnss_sigma_m = 3.0;
  double heading_sigma_rad = DegToRad(5.0);
  // Step index after which one GNSS fix is replaced by a 40 m jump (-1: none).
  int outlier_after_step = -1;
};

struct WalkResult {
  double position_rms_m = 0.0;  // after convergence
  double max_position_error_m = 0.0;
  double final_step_length_m = 0.0;
  double final_position_sigma_m = 0.0;
  double final_step_length_sigma_m = 0.0;
  // Mean of e^T P_EN^-1 e over the run: chi-square with 2 dof, 2 when the
  // reported covariance is consistent, less when conservative.
  double mean_position_nees = 0.0;
  int gnss_applied = 0;
  int gnss_gated = 0;
  int heading_gated = 0;
  UpdateResult outlier;
  std::vector<UpdateResult> after_outlier;  // the next fixes
  int64_t resets = 0;
  bool covariance_always_spd = true;
};

WalkResult SimulateWalk(const WalkConfig& cfg) {
  std::mt19937 rng(cfg.seed);
  std::normal_distribution<double> unit(0.0, 1.0);

  // Legs: straight steps, then a turn of turn_deg over turn_steps.
  struct Leg {
    int straight_steps;
    double turn_deg;
    int turn_steps;
  };
  const std::vector<Leg> legs = {{80, 90.0, 4}, {60, 90.0, 5},   {100, -90.0, 4},
                                 {50, 45.0, 2}, {70, -135.0, 6}, {90, 180.0, 8}};
  std::vector<double> increments_rad;  // true heading change during each step
  for (size_t i = 0; static_cast<int>(increments_rad.size()) < cfg.steps; ++i) {
    const Leg& leg = legs[i % legs.size()];
    for (int k = 0; k < leg.straight_steps; ++k) increments_rad.push_back(0.0);
    for (int k = 0; k < leg.turn_steps; ++k) {
      increments_rad.push_back(DegToRad(leg.turn_deg) / leg.turn_steps);
    }
  }

  const int64_t t0_ns = 10 * kSecondNs;
  double true_e = 0.0;
  double true_n = 0.0;
  double true_heading = DegToRad(20.0);

  OutdoorEkf ekf;
  WalkResult out;
  // Started 4 m off, 10 deg off, at 0.65 m.
  if (!ekf.Initialise(t0_ns, true_e + 3.0, true_n - 2.5, 0.65, true_heading + DegToRad(10.0),
                      DefaultInitialCovariance())
           .ok()) {
    ADD_FAILURE() << "Initialise";
    return out;
  }

  int64_t next_fix_ns = t0_ns + 300 * kMsNs;
  double prev_e = true_e;
  double prev_n = true_n;
  int64_t prev_t_ns = t0_ns;
  double sum_sq = 0.0;
  double sum_nees = 0.0;
  int n = 0;
  bool outlier_pending = cfg.outlier_after_step >= 0;
  int watch_after_outlier = 0;
  for (int k = 0; k < cfg.steps; ++k) {
    const int64_t t_ns = t0_ns + (k + 1) * cfg.step_period_ns;
    // Truth: step k, along the mid-step heading plus a small walking wobble,
    // with a stride that varies by 2% step to step.
    const double du = increments_rad[k];
    const double mid = true_heading + 0.5 * du + DegToRad(1.0) * unit(rng);
    const double stride = cfg.step_length_m * (1.0 + 0.02 * unit(rng));
    true_e += stride * std::sin(mid);
    true_n += stride * std::cos(mid);
    true_heading += du;

    // GNSS fixes timed within (prev_t, t]: they arrive before this step is
    // detected, so the filter still sits at the previous step.
    while (next_fix_ns <= t_ns) {
      const double a =
          static_cast<double>(next_fix_ns - prev_t_ns) / static_cast<double>(t_ns - prev_t_ns);
      const double fe = prev_e + a * (true_e - prev_e) + cfg.gnss_sigma_m * unit(rng);
      const double fn = prev_n + a * (true_n - prev_n) + cfg.gnss_sigma_m * unit(rng);
      if (outlier_pending && k > cfg.outlier_after_step) {
        out.outlier = ekf.UpdateGnss(Gnss(next_fix_ns, fe + 40.0, fn, cfg.gnss_sigma_m));
        outlier_pending = false;
        watch_after_outlier = 5;
      } else {
        const UpdateResult r = ekf.UpdateGnss(Gnss(next_fix_ns, fe, fn, cfg.gnss_sigma_m));
        if (r.applied()) ++out.gnss_applied;
        if (r.gated()) ++out.gnss_gated;
        if (watch_after_outlier > 0) {
          out.after_outlier.push_back(r);
          --watch_after_outlier;
        }
      }
      next_fix_ns += kSecondNs;
    }

    // The step: gyro increment with 0.3 deg noise and a 1% scale error.
    if (cfg.use_control) {
      const double u = du * 1.01 + DegToRad(0.3) * unit(rng);
      if (!ekf.Predict(t_ns, u).ok()) ADD_FAILURE() << "Predict " << k;
    } else {
      if (!ekf.Predict(t_ns).ok()) ADD_FAILURE() << "Predict " << k;
    }
    const UpdateResult hr = ekf.UpdateHeading(
        Scalar(t_ns, true_heading + cfg.heading_sigma_rad * unit(rng), cfg.heading_sigma_rad));
    if (hr.gated()) ++out.heading_gated;

    if (!IsSymmetricPositiveDefinite(ekf.covariance())) out.covariance_always_spd = false;
    const double ee = ekf.east_m() - true_e;
    const double en = ekf.north_m() - true_n;
    if (k >= 300) {
      sum_sq += ee * ee + en * en;
      const Eigen::Matrix2d pe = ekf.covariance().topLeftCorner<2, 2>();
      const Eigen::Vector2d e(ee, en);
      sum_nees += e.dot(pe.llt().solve(e));
      ++n;
      out.max_position_error_m = std::max(out.max_position_error_m, std::hypot(ee, en));
    }
    prev_e = true_e;
    prev_n = true_n;
    prev_t_ns = t_ns;
  }
  out.position_rms_m = std::sqrt(sum_sq / n);
  out.mean_position_nees = sum_nees / n;
  out.final_step_length_m = ekf.step_length_m();
  out.final_position_sigma_m = ekf.position_sigma_m();
  out.final_step_length_sigma_m = std::sqrt(ekf.covariance()(kStepLength, kStepLength));
  out.resets = ekf.reset_count();
  return out;
}

TEST(OutdoorEkfWalkTest, ConvergesInPositionAndStepLength) {
  for (uint32_t seed : {1u, 2u, 3u, 4u, 5u}) {
    WalkConfig cfg;
    cfg.seed = seed;
    const WalkResult r = SimulateWalk(cfg);
    std::printf(
        "seed %u: position RMS %.2f m (max %.2f), sigma %.2f m, NEES %.2f (2 dof); step %.4f m "
        "(sigma %.4f); gnss %d applied %d gated, heading gated %d\n",
        seed, r.position_rms_m, r.max_position_error_m, r.final_position_sigma_m,
        r.mean_position_nees, r.final_step_length_m, r.final_step_length_sigma_m, r.gnss_applied,
        r.gnss_gated, r.heading_gated);
    EXPECT_LT(r.position_rms_m, 1.5) << seed;
    EXPECT_NEAR(r.final_step_length_m, 0.75, 0.02 * 0.75) << seed;
    EXPECT_EQ(r.resets, 0);
    EXPECT_TRUE(r.covariance_always_spd);
    EXPECT_LE(r.gnss_gated, 3);
    EXPECT_GT(r.mean_position_nees, 0.5);
    EXPECT_LT(r.mean_position_nees, 4.0);
  }
}

TEST(OutdoorEkfWalkTest, PaperFormWithoutControlAlsoConverges) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    WalkConfig cfg;
    cfg.seed = seed;
    cfg.use_control = false;
    const WalkResult r = SimulateWalk(cfg);
    std::printf("paper form, seed %u: position RMS %.2f m, step %.4f m, heading gated %d\n", seed,
                r.position_rms_m, r.final_step_length_m, r.heading_gated);
    EXPECT_LT(r.position_rms_m, 2.0) << seed;
    EXPECT_NEAR(r.final_step_length_m, 0.75, 0.03 * 0.75) << seed;
    EXPECT_LE(r.heading_gated, 5) << seed;  // turns are followed, not gated
  }
}

TEST(OutdoorEkfWalkTest, GatesA40MetreGnssJumpAndKeepsAcceptingGoodFixes) {
  WalkConfig cfg;
  cfg.outlier_after_step = 700;
  const WalkResult r = SimulateWalk(cfg);
  EXPECT_EQ(r.outlier.outcome, UpdateOutcome::kGated);
  EXPECT_EQ(r.outlier.reason, UpdateReason::kMahalanobisGate);
  EXPECT_GT(r.outlier.mahalanobis_sq, 100.0);
  ASSERT_EQ(r.after_outlier.size(), 5u);
  for (const UpdateResult& next : r.after_outlier) {
    EXPECT_EQ(next.outcome, UpdateOutcome::kApplied);
    EXPECT_LT(next.mahalanobis_sq, kChi2Dof2P999);
  }
  EXPECT_LT(r.position_rms_m, 1.5);
  EXPECT_LT(r.max_position_error_m, 4.0);
}

// ---------------------------------------------------------------------------
// Numerical failures: a status, never an abort; the filter recovers.

TEST(OutdoorEkfTest, PredictOverflowReinitialisesTheCovarianceAndRecovers) {
  OutdoorEkf ekf;
  // Finite and SPD, so accepted; but F P F^T overflows.
  const double huge = 1.7e308;
  OutdoorCovariance p = OutdoorCovariance::Identity() * huge;
  ASSERT_TRUE(ekf.Initialise(0, 10.0, 20.0, 0.7, DegToRad(45.0), p).ok());
  const Status s = ekf.Predict(550 * kMsNs, 0.0);
  EXPECT_EQ(s.code(), StatusCode::kNumerical) << s.ToString();
  EXPECT_EQ(ekf.reset_count(), 1);
  EXPECT_EQ(ekf.reinitialise_count(), 1);
  EXPECT_TRUE(IsSymmetricPositiveDefinite(ekf.covariance()));
  // The step was still taken, from the last good mean.
  EXPECT_NEAR(ekf.east_m(), 10.0 + 0.7 * std::sin(DegToRad(45.0)), 1e-12);
  EXPECT_EQ(ekf.step_count(), 1);
  EXPECT_NEAR(ekf.position_sigma_m(), ekf.options().reset_position_sigma_m, 0.1);
  // Usable: GNSS pulls it in.
  for (int k = 2; k <= 40; ++k) {
    const int64_t t = k * 550 * kMsNs;
    ASSERT_TRUE(ekf.Predict(t, 0.0).ok());
    ASSERT_TRUE(ekf.UpdateGnss(Gnss(t, 0.0, 0.0, 3.0)).applied()) << k;
  }
  EXPECT_LT(ekf.position_sigma_m(), 3.0);
  EXPECT_EQ(ekf.reset_count(), 1);
}

TEST(OutdoorEkfTest, UpdateOverflowIsReportedAndRepeatedFailuresReinitialise) {
  OutdoorEkf ekf;
  OutdoorCovariance p = OutdoorEkf::DiagonalCovariance(1.0, 1.0, 0.1, 0.1);
  p(kEast, kEast) = p(kNorth, kNorth) = 1e308;
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, p).ok());
  const OutdoorState x0 = ekf.state();
  PositionMeasurement g = Gnss(0, 1.0, 1.0, 1.0);
  g.covariance_m2 = Eigen::Matrix2d::Identity() * 1e308;  // finite, SPD; S overflows
  for (int i = 1; i <= 3; ++i) {
    const UpdateResult r = ekf.UpdateGnss(g);
    EXPECT_EQ(r.outcome, UpdateOutcome::kRejected);
    EXPECT_TRUE(r.numerical_failure());
    EXPECT_EQ(r.reason, UpdateReason::kInnovationNotSpd);
    EXPECT_TRUE(r.filter_reset);
    EXPECT_EQ(ToStatus(r).code(), StatusCode::kNumerical);
    EXPECT_EQ(ekf.state(), x0);  // last good state kept
    EXPECT_EQ(ekf.reset_count(), i);
    EXPECT_EQ(ekf.reinitialise_count(), i < 3 ? 0 : 1);
  }
  EXPECT_NEAR(ekf.position_sigma_m(), ekf.options().reset_position_sigma_m, 1e-9);
  const UpdateResult ok = ekf.UpdateGnss(Gnss(0, 1.0, 1.0, 3.0));
  EXPECT_TRUE(ok.applied());
  EXPECT_TRUE(IsSymmetricPositiveDefinite(ekf.covariance()));
}

TEST(OutdoorEkfTest, JosephFormKeepsTheCovarianceSymmetricPositiveDefinite) {
  OutdoorEkf ekf;
  ASSERT_TRUE(ekf.Initialise(0, 0.0, 0.0, 0.7, 0.0, DefaultInitialCovariance()).ok());
  std::mt19937 rng(99);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  double min_eig = std::numeric_limits<double>::infinity();
  int64_t t = 0;
  for (int k = 0; k < 50000; ++k) {
    t += 500 * kMsNs;
    ASSERT_TRUE(ekf.Predict(t, 0.05 * unit(rng)).ok());
    // Very precise measurements now and then stress the update (the standard
    // form (I - KH) P loses symmetry and definiteness there).
    const double gnss_sigma = uniform(rng) < 0.1 ? 1e-3 : 3.0;
    if (k % 2 == 0) {
      ekf.UpdateGnss(Gnss(t, ekf.east_m() + gnss_sigma * unit(rng),
                          ekf.north_m() + gnss_sigma * unit(rng), gnss_sigma));
    }
    if (k % 3 == 0) {
      const double hs = uniform(rng) < 0.1 ? 1e-5 : 0.1;
      ekf.UpdateHeading(Scalar(t, ekf.heading_rad() + hs * unit(rng), hs));
    }
    if (k % 50 == 0) ekf.UpdateStepLength(Scalar(t, 0.7, 1e-4));
    const OutdoorCovariance& p = ekf.covariance();
    ASSERT_EQ(p, p.transpose()) << k;
    Eigen::SelfAdjointEigenSolver<OutdoorCovariance> es(p);
    ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << k;
    min_eig = std::min(min_eig, es.eigenvalues().minCoeff());
  }
  EXPECT_EQ(ekf.reset_count(), 0);
  std::printf("min eigenvalue over the run: %.3g\n", min_eig);
}

}  // namespace
}  // namespace seamnav::core::filter
