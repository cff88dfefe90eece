#include "core/detect/detectors.h"

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/geo/wgs84.h"
#include "core/geo/wmm.h"

#include "tests/util/alloc_counter.h"

namespace seamnav::core::detect {
namespace {

constexpr int64_t kSec = kNsPerSecond;
constexpr int64_t kMs = 1'000'000;
constexpr Vote U = Vote::kUnusable;
constexpr Vote I = Vote::kIndoor;
constexpr Vote O = Vote::kOutdoor;

// A fix that passes every criterion of section II-C.
GnssFix GoodFix(int64_t t_ns, double lat_deg = 49.4613, double lon_deg = 11.1110) {
  GnssFix f;
  f.t_ns = t_ns;
  f.valid = true;
  f.lat_deg = lat_deg;
  f.lon_deg = lon_deg;
  f.hdop = 0.9;
  f.satellites_used = 10;
  return f;
}

// Latitude north_m metres north of lat_deg on the haversine sphere.
double NorthBy(double lat_deg, double north_m) {
  constexpr double kMeanRadiusM = 6371008.8;
  return lat_deg + geo::RadToDeg(north_m / kMeanRadiusM);
}

// --------------------------------------------------------------------------
// Names.

TEST(Names, ModeVoteAndReasons) {
  EXPECT_STREQ(ModeName(Mode::kUnknown), "unknown");
  EXPECT_STREQ(ModeName(Mode::kIndoor), "indoor");
  EXPECT_STREQ(ModeName(Mode::kOutdoor), "outdoor");
  EXPECT_STREQ(VoteName(U), "unusable");
  EXPECT_STREQ(VoteName(I), "indoor");
  EXPECT_STREQ(VoteName(O), "outdoor");
  EXPECT_EQ(static_cast<int>(U), -1);
  EXPECT_EQ(static_cast<int>(I), 0);
  EXPECT_EQ(static_cast<int>(O), 1);
  EXPECT_STREQ(GnssReasonName(GnssReason::kJump), "jump");
  EXPECT_STREQ(LightReasonName(LightReason::kCovered), "covered");
  EXPECT_STREQ(MagReasonName(MagReason::kOk), "ok");
  EXPECT_STREQ(MagReasonName(MagReason::kFewSamples), "few_samples");
  EXPECT_STREQ(MagReasonName(MagReason::kVariance), "variance");
  EXPECT_STREQ(MagReasonName(MagReason::kField), "field");
  EXPECT_STREQ(FusionName(Fusion::kComprehensive), "comprehensive");
  EXPECT_STREQ(FusionName(Fusion::kGnssOnly), "gnss_only");
}

// --------------------------------------------------------------------------
// Table I, row by row.

TEST(TableI, Rows1And2SatelliteAndLightAvailable) {
  EXPECT_EQ(FuseTableI(O, O, O), Mode::kOutdoor);  // row 1: G(1), L(1), M(1)
  // Row 2: every other combination of 0/1 votes.
  for (Vote g : {I, O}) {
    for (Vote l : {I, O}) {
      for (Vote m : {I, O}) {
        if (g == O && l == O && m == O) continue;
        EXPECT_EQ(FuseTableI(g, l, m), Mode::kIndoor)
            << VoteName(g) << " " << VoteName(l) << " " << VoteName(m);
      }
    }
  }
}

TEST(TableI, Rows3And4SatelliteOnly) {
  EXPECT_EQ(FuseTableI(O, U, O), Mode::kOutdoor);  // row 3: G(1), M(1)
  EXPECT_EQ(FuseTableI(O, U, I), Mode::kIndoor);   // row 4: other
  EXPECT_EQ(FuseTableI(I, U, O), Mode::kIndoor);
  EXPECT_EQ(FuseTableI(I, U, I), Mode::kIndoor);
}

TEST(TableI, Rows5And6LightOnly) {
  EXPECT_EQ(FuseTableI(U, O, O), Mode::kOutdoor);  // row 5: L(1), M(1)
  EXPECT_EQ(FuseTableI(U, O, I), Mode::kIndoor);   // row 6: other
  EXPECT_EQ(FuseTableI(U, I, O), Mode::kIndoor);
  EXPECT_EQ(FuseTableI(U, I, I), Mode::kIndoor);
}

TEST(TableI, Rows7And8MagneticOnly) {
  EXPECT_EQ(FuseTableI(U, U, O), Mode::kOutdoor);  // row 7: M(1)
  EXPECT_EQ(FuseTableI(U, U, I), Mode::kIndoor);   // row 8: M(0)
}

TEST(TableI, MagneticUnusable) {
  // G and L: AND of the two.
  EXPECT_EQ(FuseTableI(O, O, U), Mode::kOutdoor);
  EXPECT_EQ(FuseTableI(O, I, U), Mode::kIndoor);
  EXPECT_EQ(FuseTableI(I, O, U), Mode::kIndoor);
  EXPECT_EQ(FuseTableI(I, I, U), Mode::kIndoor);
  // G alone, L alone.
  EXPECT_EQ(FuseTableI(O, U, U), Mode::kOutdoor);
  EXPECT_EQ(FuseTableI(I, U, U), Mode::kIndoor);
  EXPECT_EQ(FuseTableI(U, O, U), Mode::kOutdoor);
  EXPECT_EQ(FuseTableI(U, I, U), Mode::kIndoor);
  // Nothing usable.
  EXPECT_EQ(FuseTableI(U, U, U), Mode::kUnknown);
}

// --------------------------------------------------------------------------
// Light, II-A.

TEST(Light, ThresholdIsStrictlyAbove500Lux) {
  EXPECT_EQ(LightVote(500.0, 8.0), I);
  EXPECT_EQ(LightVote(std::nextafter(500.0, 1e9), 8.0), O);
  EXPECT_EQ(LightVote(2000.0, 8.0), O);
  EXPECT_EQ(LightVote(150.0, 8.0), I);
}

TEST(Light, ProximityNearMakesLightUnusable) {
  EXPECT_EQ(LightVote(2000.0, 0.0), U);  // in the pocket: distance sensor 0
  EXPECT_EQ(LightVote(2000.0, 0.001), O);
  LightInput in;
  in.lux = 2000.0;
  in.proximity_cm = 0.0;
  EXPECT_EQ(CheckLight(in, {}).reason, LightReason::kCovered);
  DetectorOptions o;
  o.proximity_far_cm = 4.0;  // a phone that reports 4 cm when something is near
  EXPECT_EQ(LightVote(2000.0, 4.0, o), U);
  EXPECT_EQ(LightVote(2000.0, 5.0, o), O);
}

TEST(Light, PhoneWithoutProximityNeedsSomeLight) {
  EXPECT_EQ(LightVote(0.0, std::nullopt), U);  // covered: ~0 lux
  EXPECT_EQ(LightVote(4.99, std::nullopt), U);
  EXPECT_EQ(LightVote(5.0, std::nullopt), I);  // a dim room: usable, indoor
  EXPECT_EQ(LightVote(300.0, std::nullopt), I);
  EXPECT_EQ(LightVote(3000.0, std::nullopt), O);
  LightInput in;
  in.lux = 1.0;
  EXPECT_EQ(CheckLight(in, {}).reason, LightReason::kTooDark);
  // With a proximity sensor reading far, a dark room is a real indoor vote.
  EXPECT_EQ(LightVote(0.0, 8.0), I);
}

TEST(Light, StaleMissingAndLowSun) {
  DetectorOptions o;
  LightInput in;
  EXPECT_EQ(CheckLight(in, o).reason, LightReason::kNoReading);
  in.lux = 1000.0;
  in.proximity_cm = 8.0;
  in.age_ns = o.light_max_age_ns;
  EXPECT_EQ(CheckLight(in, o).vote, O);
  in.age_ns = o.light_max_age_ns + 1;
  EXPECT_EQ(CheckLight(in, o).vote, U);
  EXPECT_EQ(CheckLight(in, o).reason, LightReason::kStale);
  in.age_ns = 0;
  in.sun_elevation_deg = o.light_min_sun_elevation_deg;
  EXPECT_EQ(CheckLight(in, o).vote, O);
  in.sun_elevation_deg = o.light_min_sun_elevation_deg - 0.1;
  EXPECT_EQ(CheckLight(in, o).vote, U);
  EXPECT_EQ(CheckLight(in, o).reason, LightReason::kLowSun);
  o.light_daylight_rule = false;
  EXPECT_EQ(CheckLight(in, o).vote, O);
}

// --------------------------------------------------------------------------
// Magnetic, II-B.

TEST(Mag, ThresholdIsStrictlyBelow4) {
  EXPECT_EQ(MagVote(4.0, 50), I);
  EXPECT_EQ(MagVote(std::nextafter(4.0, 0.0), 50), O);
  EXPECT_EQ(MagVote(2.5, 50), O);
  EXPECT_EQ(MagVote(6.0, 50), I);
}

TEST(Mag, NeedsEnoughSamplesAndAFiniteVariance) {
  EXPECT_EQ(MagVote(1.0, 4), U);
  EXPECT_EQ(MagVote(1.0, 5), O);
  EXPECT_EQ(MagVote(std::numeric_limits<double>::quiet_NaN(), 50), U);
  EXPECT_EQ(MagVote(-1.0, 50), U);
  DetectorOptions o;
  o.mag_min_samples = 2;
  EXPECT_EQ(MagVote(1.0, 2, o), O);
  EXPECT_EQ(MagVote(1.0, 1, o), U);
}

// Direct two-pass total variance (per-axis sample variance, n - 1) in double.
double DirectTotalVariance(const std::vector<Eigen::Vector3d>& v) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : v) mean += x;
  mean /= static_cast<double>(v.size());
  double sq = 0.0;
  for (const auto& x : v) sq += (x - mean).squaredNorm();
  return sq / static_cast<double>(v.size() - 1);
}

TEST(MagWindow, MatchesDirectComputationOverSlidingWindows) {
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 1.3);
  MagWindow w(401);
  std::vector<int64_t> ts;
  std::vector<Eigen::Vector3d> xs;
  int64_t t = 5 * kSec;
  for (int i = 0; i < 2000; ++i) {
    t += 9 * kMs + (i % 3) * kMs;  // ~100 Hz with jitter
    // Earth's field plus a slow rotation and noise: large mean, small spread.
    const double a = 0.002 * i;
    const Eigen::Vector3d x(30.0 * std::cos(a) + noise(rng), 30.0 * std::sin(a) + noise(rng),
                            -40.0 + noise(rng));
    w.Push(t, x);
    // The stored values are floats: compare against the same rounding.
    ts.push_back(t);
    xs.emplace_back(static_cast<float>(x.x()), static_cast<float>(x.y()),
                    static_cast<float>(x.z()));
    if (i % 97 == 0 && i > 10) {
      for (int64_t lag : {int64_t{0}, 150 * kMs}) {
        const int64_t to = t - lag;
        const int64_t from = to - kSec;
        std::vector<Eigen::Vector3d> in;
        for (size_t j = 0; j < ts.size(); ++j) {
          if (ts[j] > from && ts[j] <= to) in.push_back(xs[j]);
        }
        const MagWindow::Stats s = w.Compute(from, to);
        ASSERT_EQ(s.n, static_cast<int>(in.size()));
        ASSERT_GE(s.n, 2);
        EXPECT_NEAR(s.total_variance_uT2, DirectTotalVariance(in), 1e-9);
      }
    }
  }
}

TEST(MagWindow, AWindowThatForgetsAnswersAsOneThatKeepsEverythingAndStaysSmall) {
  // The detector's use: a 1 s window evaluated every second, Forget(from)
  // after each evaluation; the phone's rate goes 50 Hz -> 400 Hz (the
  // capacity's rate) -> 25 Hz. Every answer equals that of a window of the
  // same capacity that never forgets, to the last bit.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.3);
  MagWindow keeping(401), forgetting(401);
  int64_t t = 3 * kSec, next_eval = 4 * kSec, forgotten = 0;
  int most_slots_at_50hz = 0, most_slots = 0;
  for (int i = 0; i < 12000; ++i) {
    const int64_t step = i < 3000 ? 20 * kMs : i < 9000 ? 2500'000 : 40 * kMs;
    t += step + (i % 3 - 1) * (step / 10);
    const Eigen::Vector3d x(30.0 + noise(rng), -5.0 + noise(rng), -40.0 + noise(rng));
    keeping.Push(t, x);
    forgetting.Push(t, x);
    int& most = i < 3000 ? most_slots_at_50hz : most_slots;
    most = std::max(most, forgetting.slots());
    while (next_eval <= t) {
      // The last two windows, and the oldest still promised (from the last
      // Forget on).
      for (const auto& [from, to] : {std::pair{next_eval - kSec, next_eval},
                                     std::pair{next_eval - 1300 * kMs, next_eval - 300 * kMs},
                                     std::pair{forgotten, next_eval}}) {
        const MagWindow::Stats a = keeping.Compute(from, to);
        const MagWindow::Stats b = forgetting.Compute(from, to);
        ASSERT_EQ(a.n, b.n) << "at " << to;
        if (a.n >= 2) {
          ASSERT_EQ(a.total_variance_uT2, b.total_variance_uT2) << "at " << to;
        }
        if (a.n >= 1) {
          ASSERT_EQ(a.mean_field_uT, b.mean_field_uT) << "at " << to;
        }
      }
      forgotten = next_eval - 1300 * kMs;
      forgetting.Forget(forgotten);
      next_eval += kSec;
    }
  }
  EXPECT_EQ(keeping.slots(), 401);
  // At 50 Hz, about 2.3 s of samples at most (a second between evaluations,
  // 1.3 s promised back): 128 slots, not 401.
  EXPECT_LE(most_slots_at_50hz, 128);
  EXPECT_EQ(most_slots, 401);  // at 400 Hz the capacity bounds it, as before
  EXPECT_LE(forgetting.slots(), 401);
}

TEST(MagWindow, ConstantFieldHasZeroVarianceAndFewSamplesNaN) {
  MagWindow w(16);
  EXPECT_TRUE(std::isnan(w.Compute(0, 100).total_variance_uT2));
  w.Push(1, {48.123, -12.5, 30.0});
  EXPECT_EQ(w.Compute(0, 100).n, 1);
  EXPECT_TRUE(std::isnan(w.Compute(0, 100).total_variance_uT2));
  for (int i = 2; i < 40; ++i) w.Push(i, {48.123, -12.5, 30.0});
  const MagWindow::Stats s = w.Compute(0, 100);
  EXPECT_EQ(s.n, 16);  // capacity bound: only the newest 16 are kept
  EXPECT_DOUBLE_EQ(s.total_variance_uT2, 0.0);
  w.Clear();
  EXPECT_EQ(w.size(), 0);
}

TEST(MagWindow, ExactlyFourUt2ThroughTheDetector) {
  // Alternating +-a on x: sample variance = n a^2 / (n - 1). Choose a so that
  // the total variance is exactly 4 with n = 50 (a^2 = 4 * 49 / 50 = 3.92).
  EnvironmentDetector det;
  const double a = std::sqrt(3.92);
  for (int i = 0; i < 50; ++i) {
    det.AddMag({kSec + (i + 1) * 20 * kMs, Eigen::Vector3d(i % 2 ? a : -a, 20.0, -40.0), {}});
  }
  const Decision d = det.Evaluate(2 * kSec);
  EXPECT_EQ(d.mag_samples, 50);
  EXPECT_NEAR(d.mag_variance_uT2, 4.0, 1e-5);
  EXPECT_TRUE(d.mag_usable);
  // 1.95 uT^2 well under the threshold: outdoor.
  EnvironmentDetector quiet;
  for (int i = 0; i < 50; ++i) {
    quiet.AddMag({kSec + (i + 1) * 20 * kMs, Eigen::Vector3d(i % 2 ? 1.0 : -1.0, 20.0, -40.0), {}});
  }
  EXPECT_EQ(quiet.Evaluate(2 * kSec).mag, O);
  EXPECT_NEAR(quiet.Evaluate(2 * kSec).mag_variance_uT2, 50.0 / 49.0, 1e-6);
}

// --------------------------------------------------------------------------
// Magnetic field magnitude, beyond the paper.

MagInput QuietWindow(double mean_field_uT, std::optional<double> reference_uT) {
  MagInput in;
  in.n = 50;
  in.variance_uT2 = 1.0;
  in.mean_field_uT = mean_field_uT;
  in.reference_field_uT = reference_uT;
  return in;
}

TEST(MagField, WithinToleranceOfTheReferenceIsOutdoor) {
  const DetectorOptions o;  // tolerance 0.25
  for (double f : {48.6, 40.0, 55.0, 48.6 * 0.76, 48.6 * 1.24}) {
    const MagCheck c = CheckMag(QuietWindow(f, 48.6), o);
    EXPECT_EQ(c.vote, O) << f;
    EXPECT_EQ(c.reason, MagReason::kOk) << f;
  }
  // The boundary is inclusive: exactly 25 % off still passes (0.25 and 0.5
  // are exact in binary, so 40 / 32 - 1 is exactly 0.25).
  EXPECT_EQ(CheckMag(QuietWindow(40.0, 32.0), o).vote, O);
  EXPECT_EQ(CheckMag(QuietWindow(std::nextafter(40.0, 100.0), 32.0), o).vote, I);
}

TEST(MagField, OffTheReferenceIsIndoor) {
  const DetectorOptions o;
  // The IPIN 2023 museum: 24-36 uT where the model says ~48.6 uT.
  for (double f : {24.0, 30.0, 36.0, 48.6 * 0.74, 48.6 * 1.26, 80.0}) {
    const MagCheck c = CheckMag(QuietWindow(f, 48.6), o);
    EXPECT_EQ(c.vote, I) << f;
    EXPECT_EQ(c.reason, MagReason::kField) << f;
  }
  // A NaN mean fails the criterion.
  EXPECT_EQ(CheckMag(QuietWindow(std::numeric_limits<double>::quiet_NaN(), 48.6), o).reason,
            MagReason::kField);
  // A wider tolerance admits the museum's upper end.
  DetectorOptions wide;
  wide.mag_field_tolerance_fraction = 0.3;
  EXPECT_EQ(CheckMag(QuietWindow(36.0, 48.6), wide).vote, O);
}

TEST(MagField, NoReferenceSkipsTheCriterion) {
  const DetectorOptions o;
  for (double f : {24.0, 48.6, 80.0, std::numeric_limits<double>::quiet_NaN()}) {
    const MagCheck c = CheckMag(QuietWindow(f, std::nullopt), o);
    EXPECT_EQ(c.vote, O) << f;
    EXPECT_EQ(c.reason, MagReason::kOk) << f;
  }
}

TEST(MagField, VarianceAndSampleCountDecideFirst) {
  const DetectorOptions o;
  MagInput in = QuietWindow(30.0, 48.6);  // the field would fail too
  in.variance_uT2 = 6.0;
  EXPECT_EQ(CheckMag(in, o).vote, I);
  EXPECT_EQ(CheckMag(in, o).reason, MagReason::kVariance);
  in.n = 4;
  EXPECT_EQ(CheckMag(in, o).vote, U);
  EXPECT_EQ(CheckMag(in, o).reason, MagReason::kFewSamples);
  in.n = 50;
  in.variance_uT2 = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CheckMag(in, o).reason, MagReason::kFewSamples);
  // MagVote is CheckMag without a reference.
  EXPECT_EQ(MagVote(1.0, 50, o), O);
}

TEST(MagWindow, MeanFieldIsTheMeanOfTheMagnitudes) {
  MagWindow w(16);
  EXPECT_TRUE(std::isnan(w.Compute(0, 100).mean_field_uT));
  w.Push(1, {3.0, 4.0, 0.0});  // |B| = 5
  EXPECT_EQ(w.Compute(0, 100).n, 1);
  EXPECT_NEAR(w.Compute(0, 100).mean_field_uT, 5.0, 1e-6);  // defined for one sample
  w.Push(2, {0.0, 0.0, -7.0});                              // |B| = 7
  EXPECT_NEAR(w.Compute(0, 100).mean_field_uT, 6.0, 1e-6);  // not |mean B| = 4.3
  w.Push(3, {100.0, 0.0, 0.0}, 9.0);                        // an explicit magnitude wins
  EXPECT_NEAR(w.Compute(0, 100).mean_field_uT, 7.0, 1e-6);
  EXPECT_NEAR(w.Compute(1, 100).mean_field_uT, 8.0, 1e-6);  // the window (1, 100]
}

// Samples of a field of magnitude field_uT with a small alternating spread.
void AddFieldMag(EnvironmentDetector& det, int64_t from_ns, int64_t to_ns, double field_uT,
                 const Eigen::Vector3d& bias_uT = Eigen::Vector3d::Zero(), bool with_bias = false) {
  const Eigen::Vector3d dir = Eigen::Vector3d(0.3, 0.1, -0.9).normalized();
  int i = 0;
  for (int64_t t = from_ns; t < to_ns; t += 20 * kMs, ++i) {
    const Eigen::Vector3d b = dir * (field_uT + (i % 2 ? 0.3 : -0.3));
    MagSample s{t, b + bias_uT, {}};
    if (with_bias) s.bias_uT = bias_uT;
    det.AddMag(s);
  }
}

TEST(Detector, FieldMagnitudeVetoesAQuietIndoorField) {
  EnvironmentDetector det;
  AddFieldMag(det, 10 * kMs, kSec, 30.0);  // quiet but weak: a steel-framed hall
  Decision d = det.Evaluate(kSec);
  EXPECT_TRUE(std::isnan(d.mag_reference_uT));
  EXPECT_NEAR(d.mag_field_uT, 30.0, 0.01);
  EXPECT_LT(d.mag_variance_uT2, 4.0);
  EXPECT_EQ(d.mag, O);  // no reference: the paper's variance test alone
  EXPECT_EQ(d.mag_reason, MagReason::kOk);

  det.SetReferenceFieldMagnitude(48.6);
  ASSERT_TRUE(det.reference_field_uT().has_value());
  d = det.Evaluate(kSec);
  EXPECT_DOUBLE_EQ(d.mag_reference_uT, 48.6);
  EXPECT_EQ(d.mag, I);
  EXPECT_EQ(d.mag_reason, MagReason::kField);
  EXPECT_EQ(d.raw, Mode::kIndoor);

  // Out in the open: the model's magnitude.
  AddFieldMag(det, kSec + 10 * kMs, 2 * kSec, 47.9);
  d = det.Evaluate(2 * kSec);
  EXPECT_NEAR(d.mag_field_uT, 47.9, 0.01);
  EXPECT_EQ(d.mag, O);
  EXPECT_EQ(d.mag_reason, MagReason::kOk);

  det.ClearReferenceFieldMagnitude();
  EXPECT_FALSE(det.reference_field_uT().has_value());
  EXPECT_TRUE(std::isnan(det.Evaluate(2 * kSec).mag_reference_uT));
}

TEST(Detector, NoMagSamplesGiveANaNField) {
  EnvironmentDetector det;
  det.SetReferenceFieldMagnitude(48.6);
  const Decision d = det.Evaluate(kSec);
  EXPECT_TRUE(std::isnan(d.mag_field_uT));
  EXPECT_EQ(d.mag, U);
  EXPECT_EQ(d.mag_reason, MagReason::kFewSamples);
}

TEST(Detector, UncalibratedSamplesUseTheBiasForTheMagnitude) {
  const Eigen::Vector3d hard_iron(60.0, -35.0, 20.0);
  EnvironmentDetector with_bias;
  EnvironmentDetector calibrated;
  with_bias.SetReferenceFieldMagnitude(48.6);
  calibrated.SetReferenceFieldMagnitude(48.6);
  AddFieldMag(with_bias, 10 * kMs, kSec, 48.0, hard_iron, true);
  AddFieldMag(calibrated, 10 * kMs, kSec, 48.0);
  const Decision a = with_bias.Evaluate(kSec);
  const Decision b = calibrated.Evaluate(kSec);
  EXPECT_NEAR(a.mag_field_uT, b.mag_field_uT, 1e-4);
  EXPECT_NEAR(a.mag_variance_uT2, b.mag_variance_uT2, 1e-4);  // an offset leaves it alone
  EXPECT_EQ(a.mag, O);
  // Without the bias the raw magnitude is meaningless (here ~98 uT): this is
  // why the reference should stay unset for raw samples without a bias.
  EnvironmentDetector raw;
  raw.SetReferenceFieldMagnitude(48.6);
  AddFieldMag(raw, 10 * kMs, kSec, 48.0, hard_iron, false);
  EXPECT_EQ(raw.Evaluate(kSec).mag_reason, MagReason::kField);
}

TEST(Detector, ReferenceFromTheWorldMagneticModel) {
  EnvironmentDetector det;
  det.SetPositionForFieldModel(49.4613, 11.1110, 350.0, 2025.5);  // Nuremberg
  ASSERT_TRUE(det.reference_field_uT().has_value());
  EXPECT_DOUBLE_EQ(*det.reference_field_uT(),
                   geo::WorldMagneticModel(49.4613, 11.1110, 350.0, 2025.5).total_uT);
  EXPECT_NEAR(*det.reference_field_uT(), 49.1, 0.5);
  // The IPIN 2023 museum's 24-36 uT is indoor; the open-air model value outdoor.
  AddFieldMag(det, 10 * kMs, kSec, 33.0);
  EXPECT_EQ(det.Evaluate(kSec).mag_reason, MagReason::kField);
  AddFieldMag(det, kSec + 10 * kMs, 2 * kSec, 48.6);
  EXPECT_EQ(det.Evaluate(2 * kSec).mag, O);
  // The daylight position is not touched.
  det.SetUtc(0, 1718884800.0);
  EXPECT_TRUE(std::isnan(det.Evaluate(2 * kSec).sun_elevation_deg));
}

TEST(Detector, BadReferencesAreDroppedAndCounted) {
  EnvironmentDetector det;
  det.SetReferenceFieldMagnitude(48.6);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  det.SetReferenceFieldMagnitude(nan);
  det.SetReferenceFieldMagnitude(48600.0);  // nT by mistake
  det.SetReferenceFieldMagnitude(0.486);    // gauss by mistake
  det.SetReferenceFieldMagnitude(-48.6);
  det.SetPositionForFieldModel(nan, 11.0, 0.0, 2025.0);
  det.SetPositionForFieldModel(95.0, 11.0, 0.0, 2025.0);
  det.SetPositionForFieldModel(49.0, 11.0, 0.0, std::numeric_limits<double>::infinity());
  EXPECT_EQ(det.stats().invalid, 7);
  ASSERT_TRUE(det.reference_field_uT().has_value());
  EXPECT_DOUBLE_EQ(*det.reference_field_uT(), 48.6);  // the last valid one stays
}

TEST(Detector, AddMagAndEvaluateDoNotAllocate) {
  EnvironmentDetector det;
  det.SetReferenceFieldMagnitude(48.6);
  det.AddGnss(GoodFix(0));
  det.AddLight({0, 3000.0});
  // The window's buffers grow to the rate in the first seconds (MagWindow);
  // from then on nothing allocates.
  long before = 0;
  int64_t t = 0;
  for (int s = 1; s <= 10; ++s) {
    if (s == 6) before = g_allocations.load();
    for (; t < s * kSec; t += 10 * kMs) {
      det.AddMag({t, Eigen::Vector3d(20.0, 5.0, -43.0), Eigen::Vector3d(1.0, 2.0, 3.0)});
    }
    (void)det.Evaluate(s * kSec);
  }
  EXPECT_EQ(g_allocations.load(), before);
}

// --------------------------------------------------------------------------
// GNSS, II-C.

TEST(Gnss, HdopStrictlyBelow3) {
  GnssFix f = GoodFix(0);
  f.hdop = 3.0;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, I);
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kHdop);
  f.hdop = 2.99;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
  f.hdop = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kHdop);
}

TEST(Gnss, SatellitesUsedAtLeast4) {
  GnssFix f = GoodFix(0);
  f.satellites_used = 3;
  f.satellites_visible = 12;  // used wins over visible
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kSatellites);
  f.satellites_used = 4;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
  // Only visible satellites reported: that count is checked.
  f.satellites_used.reset();
  f.satellites_visible = 3;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kSatellites);
  f.satellites_visible = 4;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
  // Neither: not checked.
  f.satellites_visible.reset();
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
}

TEST(Gnss, AccuracyUsedOnlyWithoutHdop) {
  GnssFix f = GoodFix(0);
  f.hdop.reset();
  f.accuracy_m = 10.0;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
  f.accuracy_m = 10.01;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kAccuracy);
  f.hdop = 1.0;  // HDOP present: the accuracy radius is ignored
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).vote, O);
  f.hdop.reset();
  f.accuracy_m.reset();
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kNoPrecision);
}

TEST(Gnss, InvalidFix) {
  GnssFix f = GoodFix(0);
  f.valid = false;
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kNoFix);
  f = GoodFix(0, std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kNoFix);
  f = GoodFix(0, 91.0, 0.0);
  EXPECT_EQ(CheckGnssFix(f, nullptr, {}).reason, GnssReason::kNoFix);
}

TEST(Gnss, JumpWithinWalkingReach) {
  const GnssFix last = GoodFix(10 * kSec);
  const double lat = last.lat_deg;
  ASSERT_NEAR(geo::HaversineDistanceM(lat, last.lon_deg, NorthBy(lat, 2.99), last.lon_deg), 2.99,
              1e-6);
  EXPECT_EQ(CheckGnssFix(GoodFix(11 * kSec, NorthBy(lat, 2.99)), &last, {}).vote, O);
  const GnssCheck over = CheckGnssFix(GoodFix(11 * kSec, NorthBy(lat, 3.01)), &last, {});
  EXPECT_EQ(over.vote, I);
  EXPECT_EQ(over.reason, GnssReason::kJump);
  // Reach scales with the elapsed time: 5.9 m in 2 s is 2.95 m/s.
  EXPECT_EQ(CheckGnssFix(GoodFix(12 * kSec, NorthBy(lat, 5.9)), &last, {}).vote, O);
  // A repeated fix (same time, same place) passes; same time, moved, fails.
  EXPECT_EQ(CheckGnssFix(GoodFix(10 * kSec), &last, {}).vote, O);
  EXPECT_EQ(CheckGnssFix(GoodFix(10 * kSec, NorthBy(lat, 0.5)), &last, {}).vote, I);
  // Runners.
  DetectorOptions run;
  run.gnss_max_speed_mps = 6.0;
  EXPECT_EQ(CheckGnssFix(GoodFix(11 * kSec, NorthBy(lat, 5.0)), &last, run).vote, O);
}

TEST(Detector, GnssNeverSeenIsUnusableAndNoFixReportMakesItAvailable) {
  EnvironmentDetector det;
  Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.gnss, U);
  EXPECT_FALSE(d.gnss_usable);
  EXPECT_EQ(d.gnss_reason, GnssReason::kNeverSeen);
  EXPECT_EQ(d.raw, Mode::kUnknown);
  EXPECT_EQ(d.mode, Mode::kUnknown);
  GnssFix none;
  none.t_ns = kSec + 500 * kMs;
  det.AddGnss(none);
  d = det.Evaluate(2 * kSec);
  EXPECT_EQ(d.gnss, I);
  EXPECT_TRUE(d.gnss_usable);
  EXPECT_EQ(d.gnss_reason, GnssReason::kNoFix);
  EXPECT_EQ(d.raw, Mode::kIndoor);
  // Long silence keeps GNSS available (receiver on, no fix): indoor.
  d = det.Evaluate(600 * kSec);
  EXPECT_EQ(d.gnss, I);
  EXPECT_EQ(d.gnss_reason, GnssReason::kStale);
}

TEST(Detector, GnssStaleFixVotesIndoor) {
  EnvironmentDetector det;
  det.AddGnss(GoodFix(10 * kSec));
  EXPECT_EQ(det.Evaluate(10 * kSec).gnss, O);
  EXPECT_EQ(det.Evaluate(12 * kSec).gnss, O);  // exactly the 2 s timeout: still current
  const Decision d = det.Evaluate(12 * kSec + 1);
  EXPECT_EQ(d.gnss, I);
  EXPECT_EQ(d.gnss_reason, GnssReason::kStale);
}

TEST(Detector, GnssAvailabilityCanExpire) {
  DetectorOptions o;
  o.gnss_availability_timeout_ns = 30 * kSec;
  ASSERT_TRUE(o.Validate().ok());
  EnvironmentDetector det(o);
  det.AddGnss(GoodFix(0));
  EXPECT_EQ(det.Evaluate(10 * kSec).gnss_reason, GnssReason::kStale);
  const Decision d = det.Evaluate(31 * kSec);
  EXPECT_EQ(d.gnss, U);
  EXPECT_EQ(d.gnss_reason, GnssReason::kExpired);
}

TEST(Detector, JumpReferenceIsTheLastAcceptedFix) {
  EnvironmentDetector det;
  const double lat = 49.4613;
  det.AddGnss(GoodFix(10 * kSec, lat));
  det.AddGnss(GoodFix(11 * kSec, NorthBy(lat, 20.0)));  // outlier: rejected
  EXPECT_EQ(det.Evaluate(11 * kSec).gnss_reason, GnssReason::kJump);
  // 5 m from the accepted fix after 2 s: accepted although 15 m from the outlier.
  det.AddGnss(GoodFix(12 * kSec, NorthBy(lat, 5.0)));
  EXPECT_EQ(det.Evaluate(12 * kSec).gnss, O);
}

// --------------------------------------------------------------------------
// Detector: light evidence.

TEST(Detector, ProximityNearFar) {
  EnvironmentDetector det;
  det.AddProximity({0, 8.0});
  det.AddLight({kSec, 2500.0});
  Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.light, O);
  EXPECT_DOUBLE_EQ(d.lux, 2500.0);
  det.AddProximity({kSec + 1, 0.0});  // into the pocket
  det.AddLight({2 * kSec, 0.0});
  d = det.Evaluate(2 * kSec);
  EXPECT_EQ(d.light, U);
  EXPECT_EQ(d.light_reason, LightReason::kCovered);
  EXPECT_DOUBLE_EQ(d.lux, 0.0);  // still reported as evidence
}

TEST(Detector, NoProximityPhone) {
  EnvironmentDetector det;
  det.AddLight({kSec, 1.0});
  Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.light, U);
  EXPECT_EQ(d.light_reason, LightReason::kTooDark);
  det.AddLight({2 * kSec, 120.0});
  EXPECT_EQ(det.Evaluate(2 * kSec).light, I);
  det.AddLight({3 * kSec, 8000.0});
  EXPECT_EQ(det.Evaluate(3 * kSec).light, O);
  // Stale after 5 s of silence.
  EXPECT_EQ(det.Evaluate(8 * kSec).light, O);
  EXPECT_EQ(det.Evaluate(8 * kSec + 1).light_reason, LightReason::kStale);
}

TEST(Detector, DaylightRule) {
  constexpr double kNoonUtc = 1718884800.0;  // 2024-06-20 12:00 UTC
  EnvironmentDetector det;
  det.SetUtc(100 * kSec, kNoonUtc);
  det.AddLight({100 * kSec, 30000.0});
  Decision d = det.Evaluate(100 * kSec);
  EXPECT_TRUE(std::isnan(d.sun_elevation_deg));  // no position yet: rule skipped
  EXPECT_EQ(d.light, O);
  det.SetPosition(49.4613, 11.1110);  // Nuremberg: sun ~63 deg at noon
  d = det.Evaluate(100 * kSec);
  EXPECT_GT(d.sun_elevation_deg, 55.0);
  EXPECT_EQ(d.light, O);
  // Twelve hours later it is night: a lamp's 30000 lux says nothing.
  const int64_t midnight = 100 * kSec + 12 * 3600 * kSec;
  det.AddLight({midnight, 30000.0});
  d = det.Evaluate(midnight);
  EXPECT_LT(d.sun_elevation_deg, -10.0);
  EXPECT_EQ(d.light, U);
  EXPECT_EQ(d.light_reason, LightReason::kLowSun);
  // The position can also come from a GNSS fix (here: Sydney, where it is day).
  det.AddGnss(GoodFix(midnight, -33.87, 151.21));
  d = det.Evaluate(midnight);
  EXPECT_GT(d.sun_elevation_deg, 20.0);
  EXPECT_EQ(d.light, O);
}

// --------------------------------------------------------------------------
// Detector: fusion end to end.

void AddQuietMag(EnvironmentDetector& det, int64_t from_ns, int64_t to_ns, double spread_uT) {
  int i = 0;
  for (int64_t t = from_ns; t < to_ns; t += 20 * kMs, ++i) {
    det.AddMag({t, Eigen::Vector3d(20.0 + (i % 2 ? spread_uT : -spread_uT), 5.0, -40.0), {}});
  }
}

TEST(Detector, MagnetometerlessPhoneStillDecidesFromGnssAndLight) {
  EnvironmentDetector det;
  det.AddGnss(GoodFix(kSec));
  Decision d = det.Evaluate(kSec);
  EXPECT_FALSE(d.mag_usable);
  EXPECT_EQ(d.raw, Mode::kOutdoor);
  det.AddProximity({kSec, 5.0});
  det.AddLight({kSec + 1, 200.0});
  d = det.Evaluate(kSec + 1);
  EXPECT_EQ(d.raw, Mode::kIndoor);  // L vetoes
}

TEST(Detector, AllThreeOutdoorGivesOutdoor) {
  EnvironmentDetector det;
  det.AddProximity({0, 8.0});
  AddQuietMag(det, 0, kSec, 0.5);
  det.AddLight({kSec - 10 * kMs, 5000.0});
  det.AddGnss(GoodFix(kSec - 5 * kMs));
  Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.gnss, O);
  EXPECT_EQ(d.light, O);
  EXPECT_EQ(d.mag, O);
  EXPECT_TRUE(d.gnss_usable && d.light_usable && d.mag_usable);
  EXPECT_EQ(d.raw, Mode::kOutdoor);
  EXPECT_EQ(d.mode, Mode::kOutdoor);
  // A disturbed field (variance well over 4) vetoes.
  AddQuietMag(det, kSec, 2 * kSec, 3.0);
  det.AddGnss(GoodFix(2 * kSec - 5 * kMs));
  det.AddLight({2 * kSec - 10 * kMs, 5000.0});
  d = det.Evaluate(2 * kSec);
  EXPECT_EQ(d.mag, I);
  EXPECT_GT(d.mag_variance_uT2, 4.0);
  EXPECT_EQ(d.raw, Mode::kIndoor);
  EXPECT_EQ(d.mode, Mode::kIndoor);  // default hysteresis: outdoor -> indoor at once
}

// --------------------------------------------------------------------------
// Fusion strategies: Table I and the paper's GNSS-only baseline (Table IV).

TEST(Fusion, ComprehensiveIsTableI) {
  // Every combination of the G, L and M votes, written out: outdoor iff every
  // usable vote says outdoor; unknown iff no vote is usable (detectors.h).
  constexpr Mode kIn = Mode::kIndoor, kOut = Mode::kOutdoor, kUnk = Mode::kUnknown;
  struct Row {
    Vote g, l, m;
    Mode want;
  };
  const Row rows[] = {
      // Satellite and light available (Table I rows 1-2, and the M-less AND).
      {O, O, O, kOut},
      {O, O, I, kIn},
      {O, I, O, kIn},
      {O, I, I, kIn},
      {I, O, O, kIn},
      {I, O, I, kIn},
      {I, I, O, kIn},
      {I, I, I, kIn},
      {O, O, U, kOut},
      {O, I, U, kIn},
      {I, O, U, kIn},
      {I, I, U, kIn},
      // Satellite only (rows 3-4).
      {O, U, O, kOut},
      {O, U, I, kIn},
      {I, U, O, kIn},
      {I, U, I, kIn},
      {O, U, U, kOut},
      {I, U, U, kIn},
      // Light only (rows 5-6).
      {U, O, O, kOut},
      {U, O, I, kIn},
      {U, I, O, kIn},
      {U, I, I, kIn},
      {U, O, U, kOut},
      {U, I, U, kIn},
      // Neither (rows 7-8).
      {U, U, O, kOut},
      {U, U, I, kIn},
      // No usable vote at all.
      {U, U, U, kUnk},
  };
  ASSERT_EQ(std::size(rows), 27u);
  for (const Row& r : rows) {
    SCOPED_TRACE(std::string("G=") + VoteName(r.g) + " L=" + VoteName(r.l) + " M=" + VoteName(r.m));
    EXPECT_EQ(FuseTableI(r.g, r.l, r.m), r.want);
    EXPECT_EQ(Fuse(Fusion::kComprehensive, r.g, r.l, r.m), r.want);
  }
  // The 27 rows are all distinct, so they are every combination.
  for (size_t i = 0; i < std::size(rows); ++i) {
    for (size_t j = i + 1; j < std::size(rows); ++j) {
      EXPECT_FALSE(rows[i].g == rows[j].g && rows[i].l == rows[j].l && rows[i].m == rows[j].m)
          << "rows " << i << " and " << j << " repeat a combination";
    }
  }
}

TEST(Fusion, GnssOnlyIsTheGVoteAlone) {
  for (Vote l : {U, I, O}) {
    for (Vote m : {U, I, O}) {
      EXPECT_EQ(Fuse(Fusion::kGnssOnly, O, l, m), Mode::kOutdoor);
      EXPECT_EQ(Fuse(Fusion::kGnssOnly, I, l, m), Mode::kIndoor);
      EXPECT_EQ(Fuse(Fusion::kGnssOnly, U, l, m), Mode::kUnknown);
    }
  }
}

TEST(Detector, GnssOnlyFusionIgnoresLightAndMagnetometer) {
  DetectorOptions o;
  o.fusion = Fusion::kGnssOnly;
  o.gnss_availability_timeout_ns = 10 * kSec;
  ASSERT_TRUE(o.Validate().ok());
  EnvironmentDetector det(o);
  // Before any GNSS: unknown, whatever light and magnetometer say.
  det.AddProximity({0, 8.0});
  det.AddLight({0, 100.0});
  AddQuietMag(det, 10 * kMs, kSec, 3.0);
  Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.light, I);
  EXPECT_EQ(d.mag, I);
  EXPECT_EQ(d.raw, Mode::kUnknown);
  EXPECT_EQ(d.mode, Mode::kUnknown);
  // A good fix in a semi-open area: outdoor although L and M say indoor (the
  // comprehensive detector would say indoor from the same votes).
  det.AddGnss(GoodFix(2 * kSec));
  d = det.Evaluate(2 * kSec);
  EXPECT_EQ(d.gnss, O);
  EXPECT_EQ(d.raw, Mode::kOutdoor);
  EXPECT_EQ(d.mode, Mode::kOutdoor);
  EXPECT_EQ(FuseTableI(d.gnss, d.light, d.mag), Mode::kIndoor);
  // A stale fix votes indoor.
  d = det.Evaluate(5 * kSec);
  EXPECT_EQ(d.raw, Mode::kIndoor);
  EXPECT_EQ(d.mode, Mode::kIndoor);
  // GNSS availability expired: G unusable, the mode is kept.
  d = det.Evaluate(13 * kSec);
  EXPECT_EQ(d.gnss, U);
  EXPECT_EQ(d.raw, Mode::kUnknown);
  EXPECT_EQ(d.mode, Mode::kIndoor);
}

// --------------------------------------------------------------------------
// Hysteresis.

TEST(Hysteresis, FirstDecisionSetsTheModeDirectly) {
  ModeHysteresis h(2.0, 2.0, kSec);
  EXPECT_EQ(h.Update(0, Mode::kUnknown), Mode::kUnknown);
  EXPECT_EQ(h.Update(kSec, Mode::kIndoor), Mode::kIndoor);
}

TEST(Hysteresis, AModeSetFromOutsideHoldsLikeAnyOther) {
  ModeHysteresis h(3.0, 2.0, kSec);
  h.Set(Mode::kIndoor);  // before any decision: the first one no longer decides alone
  EXPECT_EQ(h.Update(1 * kSec, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(2 * kSec, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(3 * kSec, Mode::kOutdoor), Mode::kOutdoor);
  // Set mid-streak: the streak starts again.
  EXPECT_EQ(h.Update(4 * kSec, Mode::kIndoor), Mode::kOutdoor);
  h.Set(Mode::kIndoor);
  EXPECT_EQ(h.Update(5 * kSec, Mode::kOutdoor), Mode::kIndoor);
}

TEST(Hysteresis, NoFlappingOnAlternatingDecisions) {
  ModeHysteresis h(2.0, 2.0, kSec);
  h.Update(0, Mode::kIndoor);
  for (int i = 1; i < 60; ++i) {
    EXPECT_EQ(h.Update(i * kSec, i % 2 ? Mode::kOutdoor : Mode::kIndoor), Mode::kIndoor) << i;
  }
}

TEST(Hysteresis, SwitchesAfterTheConfiguredHold) {
  ModeHysteresis h(3.0, 2.0, kSec);
  h.Update(0, Mode::kIndoor);
  // Indoor -> outdoor needs 3 consecutive 1 Hz evaluations.
  EXPECT_EQ(h.Update(1 * kSec, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(2 * kSec, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(3 * kSec, Mode::kOutdoor), Mode::kOutdoor);
  // Outdoor -> indoor needs 2.
  EXPECT_EQ(h.Update(4 * kSec, Mode::kIndoor), Mode::kOutdoor);
  EXPECT_EQ(h.Update(5 * kSec, Mode::kIndoor), Mode::kIndoor);
  // Jitter: evaluations ~0.98 s apart; the third one still switches.
  EXPECT_EQ(h.Update(10 * kSec, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(10 * kSec + 980 * kMs, Mode::kOutdoor), Mode::kIndoor);
  EXPECT_EQ(h.Update(11 * kSec + 960 * kMs, Mode::kOutdoor), Mode::kOutdoor);
}

TEST(Hysteresis, UnknownBreaksTheStreakAndKeepsTheMode) {
  ModeHysteresis h(2.0, 2.0, kSec);
  h.Update(0, Mode::kOutdoor);
  EXPECT_EQ(h.Update(1 * kSec, Mode::kIndoor), Mode::kOutdoor);
  EXPECT_EQ(h.Update(2 * kSec, Mode::kUnknown), Mode::kOutdoor);
  EXPECT_EQ(h.Update(3 * kSec, Mode::kIndoor), Mode::kOutdoor);
  EXPECT_EQ(h.Update(4 * kSec, Mode::kIndoor), Mode::kIndoor);
}

TEST(Hysteresis, ZeroOrOneWindowHoldSwitchesImmediately) {
  for (double hold : {0.0, 1.0}) {
    ModeHysteresis h(hold, hold, kSec);
    h.Update(0, Mode::kIndoor);
    EXPECT_EQ(h.Update(kSec, Mode::kOutdoor), Mode::kOutdoor);
    EXPECT_EQ(h.Update(2 * kSec, Mode::kIndoor), Mode::kIndoor);
  }
}

TEST(Detector, DefaultHysteresisIsAsymmetric) {
  EnvironmentDetector det;
  det.AddGnss(GoodFix(0));
  EXPECT_EQ(det.Evaluate(0).mode, Mode::kOutdoor);
  // GNSS lost (no-fix reports): raw indoor from t = 1 s, the mode follows at
  // once (outdoor -> indoor: one window).
  for (int s = 1; s <= 3; ++s) {
    GnssFix none;
    none.t_ns = s * kSec;
    det.AddGnss(none);
    const Decision d = det.Evaluate(s * kSec);
    EXPECT_EQ(d.raw, Mode::kIndoor);
    EXPECT_EQ(d.mode, Mode::kIndoor) << s;
  }
  // GNSS back (walking 1 m/s): raw outdoor from t = 4 s, the mode follows only
  // on the third agreeing second (indoor -> outdoor: 3 s).
  for (int s = 4; s <= 7; ++s) {
    det.AddGnss(GoodFix(s * kSec, NorthBy(49.4613, s - 4.0)));
    const Decision d = det.Evaluate(s * kSec);
    EXPECT_EQ(d.raw, Mode::kOutdoor) << s;
    EXPECT_EQ(d.mode, s >= 6 ? Mode::kOutdoor : Mode::kIndoor) << s;
  }
}

// A semi-open area (arcade, doorway, skylit atrium): the raw decision says
// outdoor two seconds in three. With the defaults the walker stays indoor, so
// GNSS cannot drag the track (Table IV); a symmetric 2 s hold would flip.
TEST(Hysteresis, DefaultsKeepASemiOpenAreaIndoor) {
  const DetectorOptions o;
  ModeHysteresis defaults(o.hysteresis_outdoor_s, o.hysteresis_indoor_s, o.window_ns);
  ModeHysteresis symmetric(2.0, 2.0, o.window_ns);
  defaults.Update(0, Mode::kIndoor);
  symmetric.Update(0, Mode::kIndoor);
  bool symmetric_flipped = false;
  for (int i = 1; i < 60; ++i) {
    const Mode raw = i % 3 == 0 ? Mode::kIndoor : Mode::kOutdoor;
    EXPECT_EQ(defaults.Update(i * kSec, raw), Mode::kIndoor) << i;
    symmetric_flipped = symmetric_flipped || symmetric.Update(i * kSec, raw) == Mode::kOutdoor;
  }
  EXPECT_TRUE(symmetric_flipped);
}

// --------------------------------------------------------------------------
// Options.

TEST(Options, DefaultsAreThePapersAndValid) {
  const DetectorOptions o;
  EXPECT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  EXPECT_EQ(o.fusion, Fusion::kComprehensive);
  EXPECT_EQ(o.mag_field_tolerance_fraction, 0.25);
  EXPECT_EQ(o.hysteresis_outdoor_s, 3.0);
  EXPECT_EQ(o.hysteresis_indoor_s, 1.0);
  EXPECT_EQ(o.light_outdoor_lux, 500.0);
  EXPECT_EQ(o.proximity_far_cm, 0.0);
  EXPECT_EQ(o.mag_variance_outdoor_uT2, 4.0);
  EXPECT_EQ(o.gnss_max_hdop, 3.0);
  EXPECT_EQ(o.gnss_min_satellites, 4);
  EXPECT_EQ(o.gnss_max_speed_mps, 3.0);
  EXPECT_EQ(o.window_ns, kSec);
}

TEST(Options, ValidateNamesTheFieldAndLimit) {
  struct Case {
    const char* field;
    void (*mutate)(DetectorOptions&);
  };
  const Case cases[] = {
      {"window_ns", [](DetectorOptions& o) { o.window_ns = 0; }},
      {"light_outdoor_lux", [](DetectorOptions& o) { o.light_outdoor_lux = -1.0; }},
      {"light_outdoor_lux",
       [](DetectorOptions& o) { o.light_outdoor_lux = std::numeric_limits<double>::quiet_NaN(); }},
      {"proximity_far_cm", [](DetectorOptions& o) { o.proximity_far_cm = -0.5; }},
      {"light_min_uncovered_lux", [](DetectorOptions& o) { o.light_min_uncovered_lux = 600.0; }},
      {"light_max_age_ns", [](DetectorOptions& o) { o.light_max_age_ns = 0; }},
      {"light_min_sun_elevation_deg",
       [](DetectorOptions& o) { o.light_min_sun_elevation_deg = 95.0; }},
      {"mag_variance_outdoor_uT2", [](DetectorOptions& o) { o.mag_variance_outdoor_uT2 = 0.0; }},
      {"mag_min_samples", [](DetectorOptions& o) { o.mag_min_samples = 1; }},
      {"mag_min_samples", [](DetectorOptions& o) { o.mag_min_samples = 100000; }},
      {"mag_max_rate_hz", [](DetectorOptions& o) { o.mag_max_rate_hz = 0.0; }},
      {"mag_max_rate_hz", [](DetectorOptions& o) { o.mag_max_rate_hz = 1e6; }},
      {"mag_field_tolerance_fraction",
       [](DetectorOptions& o) { o.mag_field_tolerance_fraction = 0.0; }},
      {"mag_field_tolerance_fraction",
       [](DetectorOptions& o) { o.mag_field_tolerance_fraction = 1.5; }},
      {"mag_field_tolerance_fraction",
       [](DetectorOptions& o) {
         o.mag_field_tolerance_fraction = std::numeric_limits<double>::quiet_NaN();
       }},
      {"fusion", [](DetectorOptions& o) { o.fusion = static_cast<Fusion>(7); }},
      {"gnss_max_hdop", [](DetectorOptions& o) { o.gnss_max_hdop = 0.0; }},
      {"gnss_max_accuracy_m",
       [](DetectorOptions& o) { o.gnss_max_accuracy_m = std::numeric_limits<double>::infinity(); }},
      {"gnss_min_satellites", [](DetectorOptions& o) { o.gnss_min_satellites = -1; }},
      {"gnss_max_speed_mps", [](DetectorOptions& o) { o.gnss_max_speed_mps = -3.0; }},
      {"gnss_fix_timeout_ns", [](DetectorOptions& o) { o.gnss_fix_timeout_ns = -1; }},
      {"gnss_availability_timeout_ns",
       [](DetectorOptions& o) { o.gnss_availability_timeout_ns = kSec; }},
      {"hysteresis_outdoor_s", [](DetectorOptions& o) { o.hysteresis_outdoor_s = -1.0; }},
      {"hysteresis_indoor_s", [](DetectorOptions& o) { o.hysteresis_indoor_s = 1e9; }},
  };
  for (const Case& c : cases) {
    DetectorOptions o;
    c.mutate(o);
    const Status s = o.Validate();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_NE(s.message().find(c.field), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("must be"), std::string::npos) << s.message();
    // Create refuses what Validate refuses; the constructor must not crash.
    EXPECT_FALSE(EnvironmentDetector::Create(o).ok());
    EnvironmentDetector det(o);
    det.AddMag({0, Eigen::Vector3d(1, 2, 3), {}});
    det.AddLight({0, 100.0});
    det.AddGnss(GoodFix(0));
    (void)det.Evaluate(kSec);
  }
  EXPECT_TRUE(EnvironmentDetector::Create({}).ok());
}

// --------------------------------------------------------------------------
// Out-of-order and invalid samples.

TEST(Detector, OutOfOrderSamplesAreDroppedAndCounted) {
  EnvironmentDetector det;
  AddQuietMag(det, 100 * kMs, kSec, 0.5);
  const Decision before = det.Evaluate(kSec);
  det.AddMag({500 * kMs, Eigen::Vector3d(500.0, 0.0, 0.0), {}});  // late and wild
  det.AddLight({kSec, 700.0});
  det.AddLight({kSec - 1, 10.0});
  det.AddProximity({kSec, 8.0});
  det.AddProximity({kSec - 1, 0.0});
  det.AddGnss(GoodFix(kSec));
  det.AddGnss(GoodFix(kSec - 1));
  EXPECT_EQ(det.stats().out_of_order, 4);
  const Decision d = det.Evaluate(kSec);
  EXPECT_DOUBLE_EQ(d.mag_variance_uT2, before.mag_variance_uT2);
  EXPECT_DOUBLE_EQ(d.lux, 700.0);
  EXPECT_EQ(d.light, O);  // proximity still far
  // An evaluation back in time is refused and returns the previous decision.
  const Decision back = det.Evaluate(kSec - 1);
  EXPECT_EQ(back.t_ns, kSec);
  EXPECT_EQ(det.stats().out_of_order, 5);
  EXPECT_EQ(det.stats().evaluations, 2);
}

TEST(Detector, InvalidSamplesAreDroppedAndCounted) {
  EnvironmentDetector det;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  det.AddMag({0, Eigen::Vector3d(nan, 0.0, 0.0), {}});
  det.AddLight({0, -3.0});
  det.AddLight({0, nan});
  det.AddProximity({0, nan});
  det.SetPosition(nan, 0.0);
  det.SetUtc(0, std::numeric_limits<double>::infinity());
  EXPECT_EQ(det.stats().invalid, 6);
  const Decision d = det.Evaluate(kSec);
  EXPECT_EQ(d.mag_samples, 0);
  EXPECT_TRUE(std::isnan(d.lux));
  EXPECT_TRUE(std::isnan(d.mag_variance_uT2));
}

TEST(Detector, ExtremeTimestampsDoNotOverflow) {
  EnvironmentDetector det;
  const int64_t lo = std::numeric_limits<int64_t>::min();
  const int64_t hi = std::numeric_limits<int64_t>::max();
  det.AddMag({lo, Eigen::Vector3d(1, 2, 3), {}});
  det.AddLight({lo, 100.0});
  det.AddGnss(GoodFix(lo));
  (void)det.Evaluate(lo);
  det.AddGnss(GoodFix(hi));
  det.AddMag({hi, Eigen::Vector3d(1, 2, 3), {}});
  const Decision d = det.Evaluate(hi);
  EXPECT_EQ(d.light_reason, LightReason::kStale);
  EXPECT_EQ(d.mag_samples, 1);
}

TEST(Detector, HighRateMagnetometerIsBoundedByCapacity) {
  EnvironmentDetector det;  // sized for 400 Hz: 401 samples
  for (int i = 0; i < 5000; ++i) det.AddMag({i * kMs, Eigen::Vector3d(i % 2, 0.0, 0.0), {}});
  const Decision d = det.Evaluate(5 * kSec);
  EXPECT_EQ(d.mag_samples, 401);
  EXPECT_TRUE(d.mag_usable);
}

// --------------------------------------------------------------------------
// Sun elevation. Reference values derive from geometry, not from another
// implementation: at a pole the elevation equals the declination; at local
// solar noon it is 90 - |lat - decl|; solar noon at Greenwich is 12:00 UTC
// minus the equation of time.

constexpr double kJuneSolstice2024 = 1718916660.0;  // 2024-06-20 20:51 UTC
constexpr double kMarchEquinox2024 = 1710903960.0;  // 2024-03-20 03:06 UTC

// Maximum elevation and its time over [from, to] sampled every step seconds.
std::pair<double, double> MaxElevation(double from, double to, double step, double lat,
                                       double lon) {
  double best = -100.0;
  double at = from;
  for (double t = from; t <= to; t += step) {
    const double e = SunElevationDeg(t, lat, lon);
    if (e > best) {
      best = e;
      at = t;
    }
  }
  return {best, at};
}

TEST(Sun, PoleSeesTheDeclination) {
  // Obliquity of the ecliptic in 2024: 23.436 deg.
  EXPECT_NEAR(SunElevationDeg(kJuneSolstice2024, 90.0, 0.0), 23.436, 0.02);
  EXPECT_NEAR(SunElevationDeg(kJuneSolstice2024 + 6 * 3600, 90.0, 77.0), 23.436, 0.02);
  EXPECT_NEAR(SunElevationDeg(kJuneSolstice2024, -90.0, 0.0), -23.436, 0.02);
  EXPECT_NEAR(SunElevationDeg(kMarchEquinox2024, 90.0, 0.0), 0.0, 0.02);
}

TEST(Sun, EquinoxNoonAtTheEquatorIsOverhead) {
  // At 135.4 E local solar noon (12:00 + 7.5 min equation of time - 9 h 1.6 min)
  // falls on the equinox instant itself.
  const auto [best, at] =
      MaxElevation(kMarchEquinox2024 - 1800, kMarchEquinox2024 + 1800, 1.0, 0.0, 135.4);
  EXPECT_GT(best, 89.9);
  EXPECT_NEAR((at - kMarchEquinox2024) / 60.0, 0.0, 3.0);
  // Twelve hours later: nearly straight down.
  EXPECT_LT(SunElevationDeg(at + 12 * 3600, 0.0, 135.4), -89.5);
}

TEST(Sun, GreenwichSolsticeNoonAndMidnight) {
  constexpr double kLat = 51.4769;
  const double best = MaxElevation(1718884800.0 - 1800, 1718884800.0 + 1800, 1.0, kLat, 0.0).first;
  EXPECT_NEAR(best, 90.0 - kLat + 23.435, 0.05);
  EXPECT_NEAR(SunElevationDeg(1718928000.0, kLat, 0.0), kLat + 23.435 - 90.0, 0.1);  // 00:00 UTC
}

TEST(Sun, SolarNoonFollowsTheEquationOfTime) {
  // Extremes of the equation of time: -14.2 min around 11 February, +16.4 min
  // around 3 November.
  const auto feb = MaxElevation(1707652800.0 - 3600, 1707652800.0 + 3600, 1.0, 20.0, 0.0);
  EXPECT_NEAR((feb.second - 1707652800.0) / 60.0, 14.2, 0.5);
  const auto nov = MaxElevation(1730635200.0 - 3600, 1730635200.0 + 3600, 1.0, 20.0, 0.0);
  EXPECT_NEAR((nov.second - 1730635200.0) / 60.0, -16.4, 0.5);
  // Longitude shifts noon by 4 min per degree.
  const auto east = MaxElevation(1707652800.0 - 3 * 3600, 1707652800.0, 1.0, 20.0, 15.0);
  EXPECT_NEAR((east.second - 1707652800.0) / 60.0, 14.2 - 60.0, 0.5);
}

// --------------------------------------------------------------------------
// The place vote P (a floor plan's footprint) beside Table I.

TEST(PlaceVote, IgnoredWhereGnssOrLightIsUsable) {
  // Rows 1-6: the paper's decision whatever W and P say.
  for (Vote g : {U, I, O}) {
    for (Vote l : {U, I, O}) {
      if (!IsUsable(g) && !IsUsable(l)) continue;
      for (Vote m : {U, I, O}) {
        for (Vote p : {U, I}) {
          for (Vote w : {U, I, O}) {
            EXPECT_EQ(Fuse(Fusion::kComprehensive, g, l, m, w, p), FuseTableI(g, l, m))
                << VoteName(g) << " " << VoteName(l) << " " << VoteName(m) << " " << VoteName(p);
          }
        }
      }
    }
  }
}

TEST(PlaceVote, DecidesIndoorWhereOnlyTheMagnetometerCouldSpeak) {
  // Rows 7-8: the quiet field of a mall says outdoor; inside the footprint
  // the place says indoor and wins.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, O, U, I), Mode::kIndoor);
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, I, U, I), Mode::kIndoor);
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, U, U, I), Mode::kIndoor);
  // Near an entrance or off the plan it argues nothing: Table I.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, O, U, U), Mode::kOutdoor);
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, U, U, U), Mode::kUnknown);
  // GNSS-only fusion is the G vote alone.
  EXPECT_EQ(Fuse(Fusion::kGnssOnly, U, U, O, I, I), Mode::kUnknown);
}

TEST(PlaceVote, DetectorReportsAndUsesIt) {
  EnvironmentDetector d;
  // A quiet, Earth-like field and nothing else: outdoor by Table I row 8.
  for (int i = 0; i < 100; ++i) {
    MagSample m;
    m.t_ns = i * 10'000'000LL;
    m.mag_uT = Eigen::Vector3d(20, 0, -40);
    d.AddMag(m);
  }
  d.SetPlace(Vote::kIndoor, 12.5);
  const Decision a = d.Evaluate(1'000'000'000);
  EXPECT_EQ(a.place, Vote::kIndoor);
  EXPECT_DOUBLE_EQ(a.place_depth_m, 12.5);
  EXPECT_EQ(a.raw, Mode::kIndoor);
  d.SetPlace(Vote::kOutdoor, 0.0);  // the place never says outdoor: unusable
  const Decision b = d.Evaluate(2'000'000'000);
  EXPECT_EQ(b.place, Vote::kUnusable);
}

TEST(WifiVote, StrongWeakBetweenAndStale) {
  DetectorOptions o;
  std::optional<WifiInput> none;
  EXPECT_EQ(CheckWifi(none, o).reason, WifiReason::kNoScan);
  WifiInput w;
  w.access_points = 40;
  w.strong_access_points = 3;
  w.strongest_dbm = -50;
  EXPECT_EQ(CheckWifi(w, o).vote, Vote::kIndoor);
  w.strong_access_points = 2;  // one short of wifi_indoor_strong_aps
  EXPECT_EQ(CheckWifi(w, o).reason, WifiReason::kBetween);
  w.strongest_dbm = -85.5;
  w.strong_access_points = 0;
  EXPECT_EQ(CheckWifi(w, o).vote, Vote::kOutdoor);
  w.strongest_dbm = -85.0;  // at the bound: not weak
  EXPECT_EQ(CheckWifi(w, o).vote, Vote::kUnusable);
  WifiInput empty;  // a scan that saw nothing
  EXPECT_EQ(CheckWifi(empty, o).reason, WifiReason::kWeak);
  w.strong_access_points = 5;
  w.age_ns = o.wifi_max_age_ns + 1;
  EXPECT_EQ(CheckWifi(w, o).reason, WifiReason::kStale);
  w.age_ns = o.wifi_max_age_ns;
  EXPECT_EQ(CheckWifi(w, o).reason, WifiReason::kStrong);
}

TEST(WifiVote, JoinsTheAndOfRows7And8Only) {
  // Strong APs indoors overrule a quiet field when only M could speak.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, O, I, U), Mode::kIndoor);
  // Weak Wi-Fi and a quiet field: outdoor; weak Wi-Fi alone: outdoor.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, O, O, U), Mode::kOutdoor);
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, U, O, U), Mode::kOutdoor);
  // Inside a footprint weak Wi-Fi does not make it outdoor.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, U, U, O, O, I), Mode::kIndoor);
  // With GNSS usable, Table I as it is: strong Wi-Fi does not veto outdoor.
  EXPECT_EQ(Fuse(Fusion::kComprehensive, O, U, O, I, U), Mode::kOutdoor);
}

TEST(WifiVote, ADecisiveScanHoldsThroughTheScansInBetween) {
  EnvironmentDetector d;
  auto scan = [](int64_t t_ns, std::initializer_list<double> rssi) {
    WifiScan s;
    s.t_ns = t_ns;
    for (double r : rssi) s.access_points.push_back({0x99, r, 2412});
    return s;
  };
  d.AddWifi(scan(0, {-50, -60, -65, -80}));  // strong: indoor
  EXPECT_EQ(d.Evaluate(kSec).wifi_reason, WifiReason::kStrong);
  d.AddWifi(scan(2 * kSec, {-66, -72, -75}));  // in between: the strong scan's vote holds
  Decision held = d.Evaluate(3 * kSec);
  EXPECT_EQ(held.wifi, Vote::kIndoor);
  EXPECT_EQ(held.wifi_reason, WifiReason::kHeld);
  EXPECT_EQ(held.raw, Mode::kIndoor);
  // ... for wifi_max_age_ns after the decisive scan, not after the latest.
  d.AddWifi(scan(9 * kSec, {-66, -72}));
  EXPECT_EQ(d.Evaluate(10 * kSec).wifi_reason, WifiReason::kHeld);
  const Decision expired = d.Evaluate(10 * kSec + 1);
  EXPECT_EQ(expired.wifi, Vote::kUnusable);
  EXPECT_EQ(expired.wifi_reason, WifiReason::kBetween);
  // A weak scan replaces the held vote at once, and holds in turn.
  d.AddWifi(scan(11 * kSec, {-70.5}));  // strongest -70.5: in between again
  d.AddWifi(scan(12 * kSec, {-88, -90}));
  EXPECT_EQ(d.Evaluate(12 * kSec).wifi, Vote::kOutdoor);
  d.AddWifi(scan(14 * kSec, {-66}));
  const Decision weak_held = d.Evaluate(14 * kSec);
  EXPECT_EQ(weak_held.wifi, Vote::kOutdoor);
  EXPECT_EQ(weak_held.wifi_reason, WifiReason::kHeld);
  EXPECT_STREQ(WifiReasonName(WifiReason::kHeld), "held");
}

TEST(WifiVote, AnIndoorFixSetsTheModeUntilTheEvidenceHasArguedForTheHold) {
  DetectorOptions o;
  EnvironmentDetector d(o);
  d.SetMode(Mode::kIndoor);
  // No evidence but W, and W weak: outdoor, yet only after the outdoor hold.
  WifiScan weak;
  weak.t_ns = 0;
  weak.access_points.push_back({0x1, -90.0, 2412});
  d.AddWifi(weak);
  EXPECT_EQ(d.Evaluate(kSec).raw, Mode::kOutdoor);
  EXPECT_EQ(d.Evaluate(kSec).mode, Mode::kIndoor);
  const int64_t hold_ns = static_cast<int64_t>(o.hysteresis_outdoor_s * 1e9);
  EXPECT_EQ(d.Evaluate(kSec + hold_ns).mode, Mode::kOutdoor);
}

TEST(WifiVote, DetectorCountsTheLatestScan) {
  EnvironmentDetector d;
  WifiScan scan;
  scan.t_ns = 500'000'000;
  for (double rssi : {-45.0, -60.0, -69.9, -70.0, -80.0, std::nan("")}) {
    scan.access_points.push_back({0x1234, rssi, 2412});
  }
  d.AddWifi(scan);
  const Decision a = d.Evaluate(1'000'000'000);
  EXPECT_EQ(a.wifi_access_points, 5);  // the NaN is not counted
  EXPECT_EQ(a.wifi_strong_access_points, 4);
  EXPECT_EQ(a.wifi, Vote::kIndoor);
  EXPECT_EQ(a.raw, Mode::kIndoor);                // only W is usable
  const Decision b = d.Evaluate(11'000'000'000);  // 10.5 s later: stale
  EXPECT_EQ(b.wifi_reason, WifiReason::kStale);
  // An older scan than the latest is dropped.
  WifiScan old;
  old.t_ns = 100'000'000;
  d.AddWifi(old);
  EXPECT_EQ(d.stats().out_of_order, 1);
}

}  // namespace
}  // namespace seamnav::core::detect
