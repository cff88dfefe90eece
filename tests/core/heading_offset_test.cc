#include "core/pdr/heading_offset.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace seamnav::core::pdr {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

TEST(HeadingOffset, NothingKnownUntilEvidence) {
  HeadingOffsetEstimator e;
  EXPECT_FALSE(e.known());
  EXPECT_EQ(e.offset_rad(), 0.0);
  EXPECT_TRUE(std::isinf(e.sigma_rad()));
  e.Reset(std::nullopt, 0.0);
  EXPECT_FALSE(e.known());
  EXPECT_FALSE(e.Add(NAN, 0.1));
  EXPECT_FALSE(e.Add(0.1, 0.0));
  EXPECT_FALSE(e.known());
  EXPECT_TRUE(e.Add(30 * kDeg, 10 * kDeg));
  EXPECT_TRUE(e.known());
  EXPECT_NEAR(e.offset_rad(), 30 * kDeg, 1e-12);
  EXPECT_NEAR(e.sigma_rad(), 10 * kDeg, 1e-12);
}

TEST(HeadingOffset, CircularMeanAcrossTheWrap) {
  // Evidence either side of +-180 deg: a linear mean would say 0.
  HeadingOffsetEstimator e;
  for (int i = 0; i < 10; ++i) {
    e.Add((i % 2 ? 170.0 : -170.0) * kDeg, 20 * kDeg);
  }
  EXPECT_NEAR(std::abs(e.offset_rad()), 180 * kDeg, 1e-9);
}

TEST(HeadingOffset, EvidenceOutweighsAWeakPriorAndNotAStrongOne) {
  HeadingOffsetEstimator weak, strong;
  weak.Reset(0.0, 40 * kDeg);
  strong.Reset(0.0, 2 * kDeg);
  for (int i = 0; i < 100; ++i) {
    weak.Add(90 * kDeg, 40 * kDeg);
    strong.Add(90 * kDeg, 40 * kDeg);
  }
  // 100 pieces at 40 deg against a 40 deg prior: within a degree of 90.
  EXPECT_NEAR(weak.offset_rad(), 90 * kDeg, 1.0 * kDeg);
  // Against 2 deg (as good as 400 pieces): pulled a fifth of the way.
  EXPECT_GT(strong.offset_rad(), 10 * kDeg);
  EXPECT_LT(strong.offset_rad(), 25 * kDeg);
}

TEST(HeadingOffset, SigmaShrinksWithConsistentEvidenceAndGrowsWithScatter) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 10 * kDeg);
  HeadingOffsetEstimator e;
  for (int i = 0; i < 100; ++i) e.Add(45 * kDeg + noise(rng), 10 * kDeg);
  EXPECT_NEAR(e.offset_rad(), 45 * kDeg, 3 * kDeg);
  EXPECT_NEAR(e.sigma_rad(), 1.0 * kDeg, 0.25 * kDeg);  // 10 / sqrt(100)
  // The same sigmas claimed for evidence scattered three times wider.
  std::normal_distribution<double> wide(0.0, 30 * kDeg);
  HeadingOffsetEstimator f;
  for (int i = 0; i < 100; ++i) f.Add(45 * kDeg + wide(rng), 10 * kDeg);
  EXPECT_GT(f.sigma_rad(), 2.4 * kDeg);
}

TEST(HeadingOffset, EvidenceFloorKeepsAnIndependentPriorInPlay) {
  // A door's heading (5 deg) against a walk's worth of magnetic evidence all
  // bent 20 deg the same way by the building.
  HeadingOffsetEstimator floored, unfloored;
  floored.Reset(0.0, 5 * kDeg, 15 * kDeg);
  unfloored.Reset(0.0, 5 * kDeg);
  for (int i = 0; i < 400; ++i) {
    floored.Add(20 * kDeg, 40 * kDeg);
    unfloored.Add(20 * kDeg, 40 * kDeg);
  }
  // Unfloored, 400 pieces at 40 deg outweigh the door 4:1 (16 deg); floored,
  // the evidence counts as one 15 deg measurement: 1/10 of the way.
  EXPECT_GT(unfloored.offset_rad(), 14 * kDeg);
  EXPECT_NEAR(floored.offset_rad(), 2.0 * kDeg, 0.3 * kDeg);
  EXPECT_NEAR(floored.sigma_rad(),
              1.0 / std::sqrt(1 / std::pow(5 * kDeg, 2) + 1 / std::pow(15 * kDeg, 2)), 1e-9);
  // Without a prior the floor changes nothing but the sigma.
  HeadingOffsetEstimator alone;
  alone.Reset(std::nullopt, 0.0, 15 * kDeg);
  for (int i = 0; i < 400; ++i) alone.Add(20 * kDeg, 40 * kDeg);
  EXPECT_NEAR(alone.offset_rad(), 20 * kDeg, 1e-9);
  EXPECT_NEAR(alone.sigma_rad(), 15 * kDeg, 1e-9);
  // A new Reset without a floor drops it.
  alone.Reset(0.0, 5 * kDeg);
  for (int i = 0; i < 400; ++i) alone.Add(20 * kDeg, 40 * kDeg);
  EXPECT_GT(alone.offset_rad(), 14 * kDeg);
}

TEST(HeadingOffset, TheEvidencesOwnSigmaLeavesThePriorOutAndKeepsTheFloor) {
  // A door's heading (5 deg) and 400 pieces of evidence at 40 deg each,
  // floored at 15 deg: the offset's sigma is the two combined, the
  // evidence's alone is the floor; unfloored, 40 / sqrt(400) = 2 deg.
  HeadingOffsetEstimator e;
  e.Reset(0.0, 5 * kDeg, 15 * kDeg);
  EXPECT_TRUE(std::isinf(e.evidence_sigma_rad()));  // only the prior
  for (int i = 0; i < 400; ++i) e.Add(20 * kDeg, 40 * kDeg);
  EXPECT_NEAR(e.evidence_sigma_rad(), 15 * kDeg, 1e-9);
  EXPECT_LT(e.sigma_rad(), 5 * kDeg);
  HeadingOffsetEstimator u;
  u.Reset(0.0, 5 * kDeg);
  for (int i = 0; i < 400; ++i) u.Add(20 * kDeg, 40 * kDeg);
  EXPECT_NEAR(u.evidence_sigma_rad(), 2 * kDeg, 1e-9);
  // Evidence scattered three times wider than its sigmas claim: inflated.
  std::mt19937 rng(5);
  std::normal_distribution<double> wide(0.0, 30 * kDeg);
  HeadingOffsetEstimator w;
  for (int i = 0; i < 100; ++i) w.Add(45 * kDeg + wide(rng), 10 * kDeg);
  EXPECT_GT(w.evidence_sigma_rad(), 2.4 * kDeg);
  EXPECT_NEAR(w.evidence_sigma_rad(), w.sigma_rad(), 1e-12);  // no prior: the same
}

TEST(HeadingOffset, PredictFadesOldEvidence) {
  HeadingOffsetEstimator e;
  for (int i = 0; i < 200; ++i) e.Add(0.0, 20 * kDeg);
  const double before = e.sigma_rad();
  e.Predict(std::pow(5 * kDeg, 2));
  EXPECT_GT(e.sigma_rad(), before);
  EXPECT_NEAR(e.sigma_rad(), std::hypot(before, 5 * kDeg), 1e-9);
  // After much fading, new evidence moves the estimate most of the way.
  for (int i = 0; i < 50; ++i) {
    e.Predict(std::pow(3 * kDeg, 2));
    e.Add(60 * kDeg, 20 * kDeg);
  }
  EXPECT_GT(e.offset_rad(), 45 * kDeg);
  EXPECT_EQ(e.evidence_count(), 250);
}

}  // namespace
}  // namespace seamnav::core::pdr
