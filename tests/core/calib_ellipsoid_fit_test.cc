// Ellipsoid (eq. 12-14) and 2-D ellipse fits on synthetic magnetometer data
// with known hard iron, soft iron and noise.
#include "core/calib/ellipsoid_fit.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace seamnav::core::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A symmetric positive-definite soft-iron matrix with det 1: a few percent
// of scale error and cross-coupling, as phones show.
Eigen::Matrix3d TrueSoftIron() {
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  Eigen::Matrix3d k = r * Eigen::Vector3d(1.06, 0.97, 1.0).asDiagonal() * r.transpose();
  return k / std::cbrt(k.determinant());
}

// Directions uniform on the part of the sphere with z >= min_z.
std::vector<Eigen::Vector3d> Directions(int n, double min_z, std::mt19937* rng) {
  std::uniform_real_distribution<double> uz(min_z, 1.0), ua(-kPi, kPi);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < n; ++i) {
    const double z = uz(*rng), a = ua(*rng), r = std::sqrt(1 - z * z);
    out.emplace_back(r * std::cos(a), r * std::sin(a), z);
  }
  return out;
}

std::vector<Eigen::Vector3d> Measure(const std::vector<Eigen::Vector3d>& dirs, double field_uT,
                                     const Eigen::Matrix3d& k, const Eigen::Vector3d& h0,
                                     double noise_uT, std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, noise_uT);
  std::vector<Eigen::Vector3d> out;
  for (const auto& d : dirs) {
    out.push_back(k * (field_uT * d) + h0 + Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng)));
  }
  return out;
}

TEST(EllipsoidFit, ExactWithoutNoise) {
  std::mt19937 rng(1);
  const Eigen::Matrix3d k = TrueSoftIron();
  const Eigen::Vector3d h0(25.0, -40.0, 120.0);
  const auto pts = Measure(Directions(200, -1.0, &rng), 48.0, k, h0, 0.0, &rng);
  auto fit = FitEllipsoid(pts);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_LT((fit->center_uT - h0).norm(), 1e-8);
  EXPECT_LT((fit->soft_iron - k).norm(), 1e-9);
  EXPECT_NEAR(fit->field_uT, 48.0, 1e-8);
  EXPECT_LT(fit->residual_rms_uT, 1e-8);
  EXPECT_NEAR(fit->soft_iron.determinant(), 1.0, 1e-12);
  // The eq. 12 quadric vanishes on the data, and A is its quadratic part.
  for (const auto& p : pts) {
    Eigen::Matrix<double, 10, 1> z;
    z << p.x() * p.x(), p.y() * p.y(), p.z() * p.z(), 2 * p.x() * p.y(), 2 * p.x() * p.z(),
        2 * p.y() * p.z(), 2 * p.x(), 2 * p.y(), 2 * p.z(), 1.0;
    EXPECT_NEAR(fit->quadric.dot(z), 0.0, 1e-8);
  }
  EXPECT_NEAR(fit->quadric(0), fit->shape(0, 0), 1e-15);
  EXPECT_NEAR(fit->quadric(3), fit->shape(0, 1), 1e-15);
  // Paper's diagonal K: sqrt of diag(A^-1) over F.
  const Eigen::Matrix3d a_inv = fit->shape.inverse();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(fit->scale_diag(i), std::sqrt(a_inv(i, i)) / fit->field_uT, 1e-12);
  }
}

// The acceptance criterion: realistic noise (0.3-0.5 uT) and partial coverage
// (directions only from z >= -0.4: 70% of the sphere, the bottom cap never
// seen), offset within 0.1 uT and scale within 0.5%. Over 200 seeds the
// offset error is 0.025 (0.3 uT noise) and 0.042 uT RMS (0.5 uT).
TEST(EllipsoidFit, RecoversOffsetAndScaleWithNoiseAndPartialCoverage) {
  const Eigen::Matrix3d k = TrueSoftIron();
  const Eigen::Vector3d h0(-47.8, -81.4, -292.4);  // an ILC phone's bias
  for (double noise : {0.3, 0.5}) {
    for (unsigned seed : {11u, 12u, 13u}) {
      std::mt19937 rng(seed);
      const auto pts = Measure(Directions(4000, -0.4, &rng), 45.0, k, h0, noise, &rng);
      auto fit = FitEllipsoid(pts);
      ASSERT_TRUE(fit.ok()) << fit.status().ToString();
      EXPECT_LT((fit->center_uT - h0).norm(), 0.1) << "noise " << noise << " seed " << seed;
      const Eigen::Matrix3d kf_true = 45.0 * k, kf = fit->field_uT * fit->soft_iron;
      EXPECT_LT((kf - kf_true).norm() / kf_true.norm(), 0.005);
      EXPECT_NEAR(fit->field_uT, 45.0, 0.005 * 45.0);
      const Eigen::Vector3d diag_true = (k * k.transpose()).diagonal().cwiseSqrt();
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(fit->scale_diag(i), diag_true(i), 0.005 * diag_true(i));
      }
      // Radial residual of an isotropic noise: ~ noise.
      EXPECT_NEAR(fit->residual_rms_uT, noise, 0.15 * noise);
    }
  }
}

// Why HyperLS: on a hemisphere the ellipsoid-specific (and the geometric) fit
// are biased by ~2 sigma^2 along the uncovered axis; HyperLS is not.
TEST(EllipsoidFit, HyperIsUnbiasedOnAHemisphere) {
  const Eigen::Matrix3d k = TrueSoftIron();
  const Eigen::Vector3d h0(5.0, -10.0, 40.0);
  Eigen::Vector3d sum_hyper = Eigen::Vector3d::Zero(), sum_specific = Eigen::Vector3d::Zero();
  const int runs = 40;
  for (int seed = 0; seed < runs; ++seed) {
    std::mt19937 rng(100 + seed);
    const auto pts = Measure(Directions(1500, 0.0, &rng), 45.0, k, h0, 0.5, &rng);
    FitOptions specific;
    specific.method = FitMethod::kEllipseSpecific;
    auto h = FitEllipsoid(pts);
    auto s = FitEllipsoid(pts, specific);
    ASSERT_TRUE(h.ok() && s.ok());
    sum_hyper += h->center_uT - h0;
    sum_specific += s->center_uT - h0;
  }
  EXPECT_LT(std::abs(sum_hyper.z() / runs), 0.1);
  EXPECT_GT(std::abs(sum_specific.z() / runs), 0.3);
}

TEST(EllipsoidFit, RejectsDegenerateInput) {
  std::vector<Eigen::Vector3d> few(9, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(FitEllipsoid(few).status().code(), StatusCode::kInvalidArgument);
  // A ring (phone turning about one axis only): coplanar, no ellipsoid.
  std::vector<Eigen::Vector3d> ring;
  for (int i = 0; i < 100; ++i) {
    ring.emplace_back(30 * std::cos(i * 0.1), 30 * std::sin(i * 0.1), -35.0);
  }
  EXPECT_FALSE(FitEllipsoid(ring).ok());
  std::vector<Eigen::Vector3d> bad(20, Eigen::Vector3d(1, 2, 3));
  bad[3].x() = std::nan("");
  EXPECT_EQ(FitEllipsoid(bad).status().code(), StatusCode::kInvalidArgument);
}

TEST(EllipsoidFit, WeightsAreCheckedAndAZeroWeightLeavesAPointOut) {
  std::mt19937 rng(3);
  const Eigen::Matrix3d k = TrueSoftIron();
  const Eigen::Vector3d h0(25.0, -40.0, 120.0);
  std::vector<Eigen::Vector3d> pts = Measure(Directions(60, -1.0, &rng), 48.0, k, h0, 0.0, &rng);
  // A point far off the ellipsoid (a magnet passing by), weighted out.
  pts.push_back(h0 + Eigen::Vector3d(300.0, 0.0, 0.0));
  std::vector<double> w(pts.size(), 1.0);
  w.back() = 0.0;
  auto fit = FitEllipsoid(pts, {}, w);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_LT((fit->center_uT - h0).norm(), 1e-6);
  EXPECT_NEAR(fit->field_uT, 48.0, 1e-6);
  EXPECT_GT((FitEllipsoid(pts)->center_uT - h0).norm(), 1.0);  // counted, it pulls the centre
  // A negative or non-finite weight is refused, as are too few points of
  // positive weight (nine of the ten needed).
  w.back() = -1.0;
  auto negative = FitEllipsoid(pts, {}, w);
  ASSERT_FALSE(negative.ok());
  EXPECT_NE(negative.status().message().find("weight is negative"), std::string::npos);
  std::vector<double> few(pts.size(), 0.0);
  for (int i = 0; i < 9; ++i) few[i] = 1.0;
  auto sparse = FitEllipsoid(pts, {}, few);
  ASSERT_FALSE(sparse.ok());
  EXPECT_NE(sparse.status().message().find("positive weight"), std::string::npos);
}

std::vector<Eigen::Vector2d> Arc(int n, double from_rad, double to_rad, double radius,
                                 const Eigen::Matrix2d& k, const Eigen::Vector2d& c, double noise,
                                 std::mt19937* rng) {
  std::normal_distribution<double> nd(0.0, noise);
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < n; ++i) {
    const double a = from_rad + (to_rad - from_rad) * i / (n - 1);
    out.push_back(k * Eigen::Vector2d(radius * std::cos(a), radius * std::sin(a)) + c +
                  Eigen::Vector2d(nd(*rng), nd(*rng)));
  }
  return out;
}

TEST(EllipseFit, RecoversHorizontalOffsetAndSoftIron) {
  Eigen::Matrix2d k;
  k << 1.04, 0.02, 0.02, 0.97;
  k /= std::sqrt(k.determinant());
  const Eigen::Vector2d c(-47.8, -81.4);
  std::mt19937 rng(3);
  const auto pts = Arc(720, -kPi, kPi, 33.0, k, c, 0.4, &rng);
  auto fit = FitEllipse2d(pts);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_LT((fit->center_uT - c).norm(), 0.1);
  EXPECT_LT((fit->soft_iron - k).norm(), 0.005);
  EXPECT_NEAR(fit->field_uT, 33.0, 0.1);
  EXPECT_NEAR(fit->residual_rms_uT, 0.4 / std::sqrt(2.0) * std::sqrt(2.0), 0.1);
  // The conic vanishes on noise-free points.
  const auto exact = Arc(50, 0, 2 * kPi, 33.0, k, c, 0.0, &rng);
  auto fe = FitEllipse2d(exact);
  ASSERT_TRUE(fe.ok());
  for (const auto& p : exact) {
    Eigen::Matrix<double, 6, 1> z;
    z << p.x() * p.x(), p.x() * p.y(), p.y() * p.y(), p.x(), p.y(), 1.0;
    EXPECT_NEAR(fe->conic.dot(z), 0.0, 1e-9);
  }
}

TEST(EllipseFit, CircleFromHalfArc) {
  const Eigen::Vector2d c(12.0, -30.0);
  std::mt19937 rng(4);
  const auto pts = Arc(300, 0.3, 0.3 + kPi, 35.0, Eigen::Matrix2d::Identity(), c, 0.5, &rng);
  FitOptions o;
  o.isotropic = true;
  auto fit = FitEllipse2d(pts, o);
  ASSERT_TRUE(fit.ok()) << fit.status().ToString();
  EXPECT_LT((fit->center_uT - c).norm(), 0.2);
  EXPECT_NEAR(fit->field_uT, 35.0, 0.2);
  EXPECT_EQ(fit->axis_ratio, 1.0);
  std::vector<Eigen::Vector2d> line = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  EXPECT_FALSE(FitEllipse2d(line, o).ok());
  EXPECT_FALSE(FitEllipse2d(line).ok());
}

TEST(LevellingRotation, MapsUpToZAndKeepsXForAFlatPhone) {
  EXPECT_LT((LevellingRotation(Eigen::Vector3d(0, 0, 9.8)) - Eigen::Matrix3d::Identity()).norm(),
            1e-15);
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(0.1, 0.2, 0.97), Eigen::Vector3d(0, 1, 0),
                                    Eigen::Vector3d(0.99, 0.1, 0.0), Eigen::Vector3d(0, 0, -1)}) {
    const Eigen::Matrix3d r = LevellingRotation(up);
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_LT((r * up.normalized() - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace seamnav::core::calib
