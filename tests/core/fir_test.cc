#include "core/signal/fir.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace seamnav::core::signal {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(BandPass, ResponseAtPassAndStopBands) {
  for (double fs : {50.0, 100.0, 200.0, 400.0}) {
    BandPassDesign d;
    d.sample_rate_hz = fs;
    d.low_hz = 1.0;
    d.high_hz = 3.0;
    d.taps = static_cast<int>(3.0 * fs) | 1;
    auto h = DesignBandPass(d);
    ASSERT_TRUE(h.ok()) << h.status().ToString();
    // Pass band: the walking step rates.
    for (double f : {1.5, 1.8, 2.0})
      EXPECT_NEAR(MagnitudeResponse(*h, f, fs), 1.0, 0.05) << fs << " " << f;
    // Gravity is removed exactly; slow attitude changes and the gait's
    // harmonics and vibration are suppressed.
    EXPECT_LT(MagnitudeResponse(*h, 0.0, fs), 1e-9);
    EXPECT_LT(MagnitudeResponse(*h, 0.1, fs), 0.01);
    EXPECT_LT(MagnitudeResponse(*h, 5.0, fs), 0.01);
    EXPECT_LT(MagnitudeResponse(*h, 10.0, fs), 0.01);
    // The -6 dB edges are where they were asked for.
    EXPECT_NEAR(MagnitudeResponse(*h, 1.0, fs), 0.5, 0.1);
    EXPECT_NEAR(MagnitudeResponse(*h, 3.0, fs), 0.5, 0.1);
  }
}

TEST(BandPass, PaperBandDesign) {
  BandPassDesign d;  // 1-5 Hz at 50 Hz, 101 taps
  d.high_hz = 5.0;
  auto h = DesignBandPass(d);
  ASSERT_TRUE(h.ok());
  EXPECT_NEAR(MagnitudeResponse(*h, std::sqrt(5.0), 50.0), 1.0, 1e-9);
  EXPECT_LT(MagnitudeResponse(*h, 0.0, 50.0), 1e-9);
  EXPECT_LT(MagnitudeResponse(*h, 15.0, 50.0), 0.01);
}

TEST(BandPass, ValidateNamesFieldAndLimit) {
  BandPassDesign d;
  d.high_hz = 30.0;
  auto h = DesignBandPass(d);
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.status().message().find("high_hz"), std::string::npos);
  EXPECT_NE(h.status().message().find("Nyquist"), std::string::npos);
  d = BandPassDesign{};
  d.taps = 100;
  EXPECT_FALSE(DesignBandPass(d).ok());
  d = BandPassDesign{};
  d.low_hz = -1;
  EXPECT_FALSE(d.Validate().ok());
}

TEST(Windows, EndsAndMiddleOfEachWindow) {
  // Hamming: 0.08 at the ends, 1 in the middle; Blackman: 0 and 1; the
  // rectangular window 1 throughout.
  EXPECT_NEAR(WindowValue(Window::kHamming, 0, 101), 0.08, 1e-12);
  EXPECT_NEAR(WindowValue(Window::kHamming, 100, 101), 0.08, 1e-12);
  EXPECT_NEAR(WindowValue(Window::kHamming, 50, 101), 1.0, 1e-12);
  EXPECT_NEAR(WindowValue(Window::kBlackman, 0, 101), 0.0, 1e-12);
  EXPECT_NEAR(WindowValue(Window::kBlackman, 50, 101), 1.0, 1e-12);
  EXPECT_EQ(WindowValue(Window::kRectangular, 7, 101), 1.0);
  EXPECT_EQ(WindowValue(Window::kHamming, 0, 1), 1.0);  // a single tap
}

TEST(LowPass, UnitGainAtZeroAndCutAboveTheCutoff) {
  for (Window w : {Window::kHamming, Window::kBlackman}) {
    auto h = DesignLowPass(50.0, 5.0, 101, w);
    ASSERT_TRUE(h.ok()) << h.status().ToString();
    EXPECT_NEAR(MagnitudeResponse(*h, 0.0, 50.0), 1.0, 1e-12);
    EXPECT_NEAR(MagnitudeResponse(*h, 1.0, 50.0), 1.0, 0.01);
    EXPECT_NEAR(MagnitudeResponse(*h, 5.0, 50.0), 0.5, 0.05);  // -6 dB at the cutoff
    EXPECT_LT(MagnitudeResponse(*h, 10.0, 50.0), 0.01);
  }
  EXPECT_FALSE(DesignLowPass(50.0, 25.0, 101, Window::kHamming).ok());  // at Nyquist
  EXPECT_FALSE(DesignLowPass(50.0, 5.0, 100, Window::kHamming).ok());   // even
}

TEST(StreamingFir, MatchesDirectConvolution) {
  std::vector<double> taps = {0.1, -0.2, 0.3, 0.4, -0.5};
  StreamingFir fir(taps);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> x(50);
  for (double& v : x) v = n(rng);
  for (size_t k = 0; k < x.size(); ++k) {
    double expect = 0;
    for (size_t j = 0; j < taps.size() && j <= k; ++j) expect += taps[j] * x[k - j];
    EXPECT_NEAR(fir.Process(x[k]), expect, 1e-12);
  }
  EXPECT_TRUE(fir.primed());
  EXPECT_EQ(fir.group_delay(), 2);
}

TEST(StreamingFir, SineThroughBandPassKeepsAmplitude) {
  BandPassDesign d;
  d.sample_rate_hz = 100;
  d.high_hz = 3.0;
  d.taps = 301;
  StreamingFir fir(*DesignBandPass(d));
  double peak = 0;
  for (int k = 0; k < 2000; ++k) {
    const double y = fir.Process(9.81 + 2.0 * std::sin(2 * kPi * 1.8 * k / 100.0));
    if (k > 600) peak = std::max(peak, std::abs(y));
  }
  EXPECT_NEAR(peak, 2.0, 0.1);  // gravity gone, gait kept
}

TEST(AveragingResampler, UniformGridFromJitteredInput) {
  AveragingResampler r(20'000'000, 500'000'000);  // 50 Hz
  std::mt19937 rng(3);
  std::uniform_int_distribution<int64_t> jitter(-1'500'000, 1'500'000);
  std::vector<std::pair<int64_t, double>> out;
  for (int k = 0; k < 2000; ++k) {
    const int64_t t = static_cast<int64_t>(k) * 5'000'000 + jitter(rng);  // 200 Hz with jitter
    r.Add(t, std::sin(2 * kPi * 2.0 * t * 1e-9), [&](int64_t tt, double v, bool) {
      out.push_back({tt, v});
    });
  }
  ASSERT_GT(out.size(), 480u);
  for (size_t i = 1; i < out.size(); ++i) EXPECT_EQ(out[i].first - out[i - 1].first, 20'000'000);
  for (const auto& [t, v] : out) EXPECT_NEAR(v, std::sin(2 * kPi * 2.0 * t * 1e-9), 0.08);
}

TEST(AveragingResampler, UpsamplesSlowInputAndRestartsAfterGap) {
  AveragingResampler r(10'000'000, 300'000'000);
  int restarts = 0;
  std::vector<double> vals;
  auto emit = [&](int64_t, double v, bool restarted) {
    restarts += restarted;
    vals.push_back(v);
  };
  r.Add(0, 0.0, emit);
  r.Add(50'000'000, 5.0, emit);  // 5 empty bins interpolated
  ASSERT_EQ(vals.size(), 5u);
  EXPECT_NEAR(vals[0], 0.0, 1e-9);
  EXPECT_NEAR(vals[2], 2.5, 1e-9);
  r.Add(2'000'000'000, 1.0, emit);  // gap: restart, nothing invented
  EXPECT_EQ(vals.size(), 5u);
  r.Add(2'020'000'000, 1.0, emit);
  EXPECT_EQ(restarts, 2);
  r.Add(1'000'000'000, 9.0, emit);  // out of order: dropped
  EXPECT_EQ(vals.size(), 7u);
}

}  // namespace
}  // namespace seamnav::core::signal
