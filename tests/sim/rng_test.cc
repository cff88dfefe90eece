#include "client/sim/rng.h"

#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include <gtest/gtest.h>

namespace seamnav::sim {
namespace {

TEST(SimRng, EngineIsTheStandardMt19937_64) {
  // The C++ standard fixes mt19937_64's sequence: with the default seed 5489
  // the first output is 14514284786278117030 and the 10000th 9981545732273789042.
  Rng rng(5489);
  EXPECT_EQ(rng.Next(), 14514284786278117030ULL);
  for (int i = 2; i < 10000; ++i) rng.Next();
  EXPECT_EQ(rng.Next(), 9981545732273789042ULL);
}

TEST(SimRng, UniformIsTheTop53Bits) {
  Rng a(7), b(7);
  for (int i = 0; i < 100; ++i) {
    const double u = a.Uniform();
    EXPECT_EQ(u, static_cast<double>(b.Next() >> 11) * 0x1.0p-53);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(SimRng, SameSeedSameNumbersDifferentSeedDifferent) {
  Rng a(123), b(123), c(124);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.Normal();
    EXPECT_EQ(x, b.Normal());
    differ += x != c.Normal();
  }
  EXPECT_GT(differ, 990);
}

TEST(SimRng, NormalMoments) {
  Rng rng(99);
  const int n = 400000;
  double sum = 0.0, sum2 = 0.0, sum4 = 0.0;
  int beyond3 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal();
    sum += x;
    sum2 += x * x;
    sum4 += x * x * x * x;
    beyond3 += std::abs(x) > 3.0;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(sum2 / n, 1.0, 0.01);
  EXPECT_NEAR(sum4 / n, 3.0, 0.05);  // Gaussian kurtosis
  EXPECT_NEAR(static_cast<double>(beyond3) / n, 0.0027, 0.0005);
}

TEST(SimRng, ClippedNormalStaysInside) {
  Rng rng(5);
  for (int i = 0; i < 100000; ++i) {
    const double x = rng.ClippedNormal(2.0);
    ASSERT_LE(std::abs(x), 2.0);
  }
}

TEST(SimRng, DerivedStreamsAreDistinct) {
  std::set<uint64_t> seeds;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    for (uint64_t stream = 0; stream < 20; ++stream) seeds.insert(DeriveSeed(seed, stream));
  }
  EXPECT_EQ(seeds.size(), 400u);
  EXPECT_EQ(DeriveSeed(1, 2), DeriveSeed(1, 2));
}

TEST(SimRng, GaussMarkovVarianceAndCorrelation) {
  Rng rng(11);
  const double tau = 10.0, dt = 1.0;
  GaussMarkov gm(tau, rng);
  const int n = 200000;
  double sum2 = 0.0, lag1 = 0.0;
  double prev = gm.value();
  for (int i = 0; i < n; ++i) {
    const double x = gm.Step(dt, rng);
    sum2 += x * x;
    lag1 += x * prev;
    prev = x;
  }
  EXPECT_NEAR(sum2 / n, 1.0, 0.05);
  EXPECT_NEAR(lag1 / n, std::exp(-dt / tau), 0.03);
}

}  // namespace
}  // namespace seamnav::sim
