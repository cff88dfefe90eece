#include "core/pdr/dead_reckoning.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"
#include "core/pdr/gyro_heading.h"

namespace seamnav::core::pdr {
namespace {

using geo::DegToRad;
using geo::kPi;

TEST(DeadReckoning, Eq1Directions) {
  DeadReckoning d;
  d.Step(1.0, 0.0);  // north
  EXPECT_NEAR(d.east_m(), 0.0, 1e-15);
  EXPECT_NEAR(d.north_m(), 1.0, 1e-15);
  d.Step(2.0, kPi / 2);  // east
  EXPECT_NEAR(d.east_m(), 2.0, 1e-15);
  EXPECT_NEAR(d.north_m(), 1.0, 1e-15);
  d.Step(1.0, DegToRad(225));  // south-west
  EXPECT_NEAR(d.east_m(), 2.0 - std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(d.north_m(), 1.0 - std::sqrt(0.5), 1e-15);
  EXPECT_DOUBLE_EQ(d.distance_m(), 4.0);
  EXPECT_EQ(d.step_count(), 3);
}

TEST(DeadReckoning, SquareWalkCloses) {
  DeadReckoning d;
  d.Reset(100.0, -50.0);
  for (double h : {0.0, 90.0, 180.0, 270.0}) {
    for (int i = 0; i < 25; ++i) d.Step(0.8, DegToRad(h));
  }
  EXPECT_NEAR(d.east_m(), 100.0, 1e-9);
  EXPECT_NEAR(d.north_m(), -50.0, 1e-9);
  EXPECT_NEAR(d.distance_m(), 80.0, 1e-9);
  EXPECT_EQ(d.step_count(), 100);
}

TEST(DeadReckoning, TableTwoDistance) {
  DeadReckoning d;
  for (int i = 0; i < 1234; ++i) d.Step(0.814, DegToRad(30));
  EXPECT_NEAR(d.distance_m(), 1004.476, 1e-6);  // Table II: 1234 steps, 0.814 m
  EXPECT_NEAR(std::hypot(d.east_m(), d.north_m()), 1004.476, 1e-6);
}

TEST(DeadReckoning, ResetAndRejects) {
  DeadReckoning d;
  d.Step(0.7, 1.0);
  d.Reset(3.0, 4.0);
  EXPECT_DOUBLE_EQ(d.east_m(), 3.0);
  EXPECT_DOUBLE_EQ(d.north_m(), 4.0);
  EXPECT_DOUBLE_EQ(d.distance_m(), 0.0);
  EXPECT_EQ(d.step_count(), 0);
  d.Step(-0.1, 0.0);
  d.Step(NAN, 0.0);
  d.Step(0.7, INFINITY);
  d.Reset(NAN, 0.0);
  EXPECT_EQ(d.rejected_count(), 4);
  EXPECT_DOUBLE_EQ(d.east_m(), 3.0);
  EXPECT_DOUBLE_EQ(d.north_m(), 4.0);
  EXPECT_EQ(d.step_count(), 0);
}

// GyroHeading + eq. (1): a 20 m square, right turns at ~1 rad/s, the phone
// flat in the hand with sway, bias and noise on the gyro.
TEST(DeadReckoning, SquareWalkWithGatedGyroHeadingCloses) {
  GyroHeading heading;
  heading.SetHeading(0.0);
  DeadReckoning dr;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  const double cadence_hz = 1.8, step_m = 0.8;  // gyro at 100 Hz
  int64_t t_ns = 0;
  double t = 0.0;
  auto feed = [&](double duration_s, double cw_radps, bool walking) {
    const double end = t + duration_s;
    double next_step = t + 1.0 / cadence_hz;
    while (t < end) {
      double ccw = -cw_radps + 0.005 + noise(rng);  // bias of a calibrated phone gyro
      if (walking) ccw += 0.4 * std::sin(2 * kPi * 0.9 * t);
      GyroSample s;
      s.t_ns = t_ns;
      s.gyro_radps = Eigen::Vector3d(0, 0, ccw);
      heading.AddGyro(s, Eigen::Vector3d::UnitZ());
      if (walking && t >= next_step) {
        dr.Step(step_m, heading.heading_rad());
        next_step += 1.0 / cadence_hz;
      }
      t_ns += 10'000'000;
      t = static_cast<double>(t_ns) * 1e-9;
    }
  };
  feed(2.0, 0.0, false);
  for (int side = 0; side < 4; ++side) {
    feed(25 / cadence_hz + 0.05, 0.0, true);  // 25 steps, 20 m
    feed(2.0, 0.0, false);                    // stop, so the block lag does not bend the leg
    feed(kPi / 2, 1.0, false);                // turn right in place
    feed(2.0, 0.0, false);
  }
  const double closure_m = std::hypot(dr.east_m(), dr.north_m());
  std::printf("20 m square: %lld steps, %.1f m, closure error %.2f m\n",
              static_cast<long long>(dr.step_count()), dr.distance_m(), closure_m);
  EXPECT_NEAR(dr.distance_m(), 80.0, 2.0);
  EXPECT_LT(closure_m, 2.0);  // 2.5% of the distance
}

TEST(DeadReckoning, RotateAboutTurnsThePathLikeAHeadingOffset) {
  // A path walked 30 deg too far anticlockwise, turned by +30 deg about its
  // start, ends where the path walked with the right heading ends.
  DeadReckoning wrong, right;
  wrong.Reset(5.0, -3.0);
  right.Reset(5.0, -3.0);
  const double headings[] = {0.0, 0.5, 1.6, 3.0};
  for (double h : headings) {
    wrong.Step(0.7, h - DegToRad(30.0));
    right.Step(0.7, h);
  }
  wrong.RotateAbout(5.0, -3.0, DegToRad(30.0));
  EXPECT_NEAR(wrong.east_m(), right.east_m(), 1e-12);
  EXPECT_NEAR(wrong.north_m(), right.north_m(), 1e-12);
  EXPECT_DOUBLE_EQ(wrong.distance_m(), right.distance_m());
  EXPECT_EQ(wrong.step_count(), 4);
  // Scaling stretches the displacement from the pivot.
  DeadReckoning d;
  d.Step(2.0, kPi / 2);                   // (2, 0)
  d.RotateAbout(0.0, 0.0, kPi / 2, 1.5);  // east -> south, x1.5
  EXPECT_NEAR(d.east_m(), 0.0, 1e-12);
  EXPECT_NEAR(d.north_m(), -3.0, 1e-12);
  d.RotateAbout(NAN, 0.0, 0.1);
  EXPECT_EQ(d.rejected_count(), 1);
  EXPECT_NEAR(d.north_m(), -3.0, 1e-12);
}

}  // namespace
}  // namespace seamnav::core::pdr
