// BatchBuilder -> v1::SensorBatch -> BatchDecoder, series by series: every
// kind of sample the codec carries comes back with its exact time and its
// values (as float32, what the wire stores), and a bad sample in the middle
// of a series is dropped alone, named by field and index, without shifting
// the times of the samples after it (each series' times are a running sum of
// dt_ns, which must advance over dropped samples too). BatchDecoderLimits: the
// batch-level limits (sample count, time span), at and one past each.
#include "proto/wire/batch_codec.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include <gtest/gtest.h>

#include "proto/wire/batch_pack.h"
#include "proto/wire/convert.h"

namespace seamnav::wire {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// Irregular sample times: every interval differs (one is 7 ns), so a sample
// moved by any one interval lands on a wrong time, never on a neighbour's.
constexpr int64_t kT0 = 86'400'000'000'123;
const std::vector<int64_t> kTimes = {
    kT0, kT0 + 4'999'871, kT0 + 15'000'002, kT0 + 15'000'009, kT0 + 38'123'456, kT0 + 39'000'000,
};
constexpr int kBad = 2;  // the middle sample the bad-sample cases spoil

// What the wire keeps of a double: its float32 rounding, and for the sample
// series (exp given) the decoder's rounding to a multiple of 2^-exp. Decoded
// values must match it exactly, and the original within half a step.
constexpr int kNoStep = -1000;
void ExpectFloatNear(double expected, double actual, const std::string& what, int exp = kNoStep) {
  const auto wire = static_cast<float>(expected);
  const double tol = 1e-6 * std::max(1.0, std::abs(expected)) +
                     (exp == kNoStep ? 0.0 : 0.5 * std::ldexp(1.0, -exp));
  EXPECT_NEAR(expected, actual, tol) << what;
  EXPECT_EQ(static_cast<double>(exp == kNoStep ? wire : QuantiseSample(wire, exp)), actual) << what;
}

void ExpectVecNear(const Eigen::Vector3d& expected, const Eigen::Vector3d& actual,
                   const std::string& what, int exp) {
  for (int k = 0; k < 3; ++k) {
    ExpectFloatNear(expected[k], actual[k], what + " component " + std::to_string(k), exp);
  }
}

// The decoded samples of type T (all kinds are merged in time order).
template <typename T>
std::vector<T> Of(const DecodedBatch& d) {
  std::vector<T> out;
  for (const Sample& s : d.samples) {
    if (const T* t = std::get_if<T>(&s)) out.push_back(*t);
  }
  return out;
}

std::vector<core::MagSample> MagOf(const DecodedBatch& d, bool uncalibrated) {
  std::vector<core::MagSample> out;
  for (const auto& m : Of<core::MagSample>(d)) {
    if (m.uncalibrated == uncalibrated) out.push_back(m);
  }
  return out;
}

DecodedBatch DecodeOk(const v1::SensorBatch& batch) {
  BatchDecoder decoder;
  DecodedBatch out;
  const core::Status s = decoder.Decode(batch, &out);
  EXPECT_TRUE(s.ok()) << s.ToString();
  return out;
}

// Exactly one drop, with exactly this reason.
void ExpectOneDrop(const DecodedBatch& d, const std::string& reason) {
  EXPECT_EQ(d.dropped, 1);
  ASSERT_EQ(d.drop_reasons.size(), 1u);
  EXPECT_EQ(d.drop_reasons[0], reason);
}

// Exactly one drop whose reason starts with `prefix`.
void ExpectOneDropStartingWith(const DecodedBatch& d, const std::string& prefix) {
  EXPECT_EQ(d.dropped, 1);
  ASSERT_EQ(d.drop_reasons.size(), 1u);
  EXPECT_EQ(d.drop_reasons[0].rfind(prefix, 0), 0u)
      << "reason: " << d.drop_reasons[0] << ", expected prefix: " << prefix;
}

// The times of samples 0..5 without sample `bad`, in order.
std::vector<int64_t> TimesWithout(int bad) {
  std::vector<int64_t> out;
  for (int i = 0; i < static_cast<int>(kTimes.size()); ++i) {
    if (i != bad) out.push_back(kTimes[i]);
  }
  return out;
}

// The original index of the j-th surviving sample when `bad` was dropped.
int Original(int j, int bad) { return j < bad ? j : j + 1; }

template <typename T>
std::vector<int64_t> TimesOf(const std::vector<T>& v) {
  std::vector<int64_t> out;
  for (const auto& s : v) out.push_back(s.t_ns);
  return out;
}

// ------------------------------------------------------------ test data

Eigen::Vector3d AccelValue(int i) {
  return Eigen::Vector3d(0.123 + 0.5 * i, -9.80665 + 0.01 * i * i, 1.0 / (i + 3.0));
}
Eigen::Vector3d GyroValue(int i) {
  return Eigen::Vector3d(-0.0123 * i, 0.3333333 + i, std::sin(0.7 * i));
}
Eigen::Vector3d MagValue(int i) {
  return Eigen::Vector3d(21.7 - 3.1 * i, -4.25 + 0.125 * i, -43.123456 + i);
}
Eigen::Vector3d BiasValue(int i) { return Eigen::Vector3d(-12.5 + i, 7.75 - 0.5 * i, 30.1 * i); }
double LightValue(int i) { return 0.5 + 123.456 * i * i; }
double ProximityValue(int i) { return i % 2 == 0 ? 0.0 : 5.0 + 0.1 * i; }
double PressureValue(int i) { return 1013.25 - 0.037 * i; }
double YawValue(int i) { return -179.9 + 71.3 * i; }
double PitchValue(int i) { return 12.345 - 3.3 * i; }
double RollValue(int i) { return -0.01 * i; }

core::GnssFix FixValue(int i) {
  core::GnssFix f;
  f.t_ns = kTimes[i];
  f.valid = true;
  f.lat_deg = 48.137154321 + 1e-6 * i;
  f.lon_deg = 11.576124123 - 2e-6 * i;
  f.alt_m = 519.25 + i;
  f.hdop = 0.8 + 0.1 * i;
  f.accuracy_m = 3.7 + i;
  f.satellites_used = 7 + i;
  f.satellites_visible = 20 + i;
  f.speed_mps = 1.35 + 0.01 * i;
  f.course_deg = 270.5 - 10 * i;
  f.utc_s = 1'717'171'717.25 + i;
  return f;
}

void ExpectFix(const core::GnssFix& expected, const core::GnssFix& actual,
               const std::string& what) {
  EXPECT_EQ(actual.t_ns, expected.t_ns) << what;
  EXPECT_EQ(actual.valid, expected.valid) << what;
  // Doubles on the wire: exact.
  EXPECT_EQ(actual.lat_deg, expected.lat_deg) << what;
  EXPECT_EQ(actual.lon_deg, expected.lon_deg) << what;
  ASSERT_EQ(actual.alt_m.has_value(), expected.alt_m.has_value()) << what;
  if (expected.alt_m) {
    EXPECT_EQ(*actual.alt_m, *expected.alt_m) << what;
  }
  ASSERT_EQ(actual.utc_s.has_value(), expected.utc_s.has_value()) << what;
  if (expected.utc_s) {
    EXPECT_EQ(*actual.utc_s, *expected.utc_s) << what;
  }
  // Floats on the wire.
  ASSERT_EQ(actual.hdop.has_value(), expected.hdop.has_value()) << what;
  if (expected.hdop) ExpectFloatNear(*expected.hdop, *actual.hdop, what + " hdop");
  ASSERT_EQ(actual.accuracy_m.has_value(), expected.accuracy_m.has_value()) << what;
  if (expected.accuracy_m) {
    ExpectFloatNear(*expected.accuracy_m, *actual.accuracy_m, what + " accuracy_m");
  }
  ASSERT_EQ(actual.speed_mps.has_value(), expected.speed_mps.has_value()) << what;
  if (expected.speed_mps) ExpectFloatNear(*expected.speed_mps, *actual.speed_mps, what + " speed");
  ASSERT_EQ(actual.course_deg.has_value(), expected.course_deg.has_value()) << what;
  if (expected.course_deg) {
    ExpectFloatNear(*expected.course_deg, *actual.course_deg, what + " course");
  }
  // Integers: exact.
  EXPECT_EQ(actual.satellites_used, expected.satellites_used) << what;
  EXPECT_EQ(actual.satellites_visible, expected.satellites_visible) << what;
}

std::string At(int i) { return "sample " + std::to_string(i); }

// ------------------------------------------------------------ accelerometer

TEST(BatchCodecRoundTrip, Accelerometer) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::AccelSample{kTimes[i], AccelValue(i)});
  const v1::SensorBatch batch = b.Take(1);
  EXPECT_EQ(batch.t0_ns(), kT0);
  ASSERT_EQ(batch.accel_mps2().dt_ns_size(), 6);
  EXPECT_EQ(batch.accel_mps2().dt_ns(0), 0);
  EXPECT_EQ(batch.accel_mps2().dt_ns(4), kTimes[4] - kTimes[3]);

  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::AccelSample>(d);
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(d.samples.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectVecNear(AccelValue(i), got[i].accel_mps2, At(i), kAccelStepExp);
  }
}

TEST(BatchCodecRoundTrip, AccelerometerNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3d v = AccelValue(i);
    if (i == kBad) v.y() = kNaN;
    b.Add(core::AccelSample{kTimes[i], v});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "accel_mps2[2]: value is not finite");
  const auto got = Of<core::AccelSample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectVecNear(AccelValue(Original(j, kBad)), got[j].accel_mps2, At(Original(j, kBad)),
                  kAccelStepExp);
  }
}

TEST(BatchCodecRoundTrip, AccelerometerOverLimitInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3d v = AccelValue(i);
    if (i == 3) v = Eigen::Vector3d(150.0, 150.0, 0.0);  // |v| ~212 > 200 m/s^2
    b.Add(core::AccelSample{kTimes[i], v});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDropStartingWith(d, "accel_mps2[3]: magnitude ");
  EXPECT_EQ(TimesOf(Of<core::AccelSample>(d)), TimesWithout(3));
}

// ------------------------------------------------------------ gyroscope

TEST(BatchCodecRoundTrip, Gyroscope) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::GyroSample{kTimes[i], GyroValue(i)});
  const DecodedBatch d = DecodeOk(b.Take(7));
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::GyroSample>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectVecNear(GyroValue(i), got[i].gyro_radps, At(i), kGyroStepExp);
  }
}

TEST(BatchCodecRoundTrip, GyroscopeNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3d v = GyroValue(i);
    if (i == kBad) v.z() = kNaN;
    b.Add(core::GyroSample{kTimes[i], v});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "gyro_radps[2]: value is not finite");
  const auto got = Of<core::GyroSample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectVecNear(GyroValue(Original(j, kBad)), got[j].gyro_radps, At(Original(j, kBad)),
                  kGyroStepExp);
  }
}

TEST(BatchCodecRoundTrip, GyroscopeOverLimitInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    Eigen::Vector3d v = GyroValue(i);
    if (i == 3) v = Eigen::Vector3d(0.0, 0.0, -51.0);  // > 50 rad/s
    b.Add(core::GyroSample{kTimes[i], v});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDropStartingWith(d, "gyro_radps[3]: magnitude ");
  EXPECT_EQ(TimesOf(Of<core::GyroSample>(d)), TimesWithout(3));
}

// ------------------------------------------------------------ magnetometer

TEST(BatchCodecRoundTrip, MagnetometerCalibrated) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m;
    m.t_ns = kTimes[i];
    m.mag_uT = MagValue(i);
    b.Add(m);
  }
  const v1::SensorBatch batch = b.Take(1);
  EXPECT_EQ(batch.mag_ut().dt_ns_size(), 6);
  EXPECT_EQ(batch.mag_ut().bias_x_ut_size(), 0);
  EXPECT_EQ(batch.mag_uncalibrated_ut().dt_ns_size(), 0);
  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 0);
  EXPECT_TRUE(MagOf(d, /*uncalibrated=*/true).empty());
  const auto got = MagOf(d, /*uncalibrated=*/false);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectVecNear(MagValue(i), got[i].mag_uT, At(i), kMagStepExp);
    EXPECT_FALSE(got[i].bias_uT.has_value()) << At(i);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerCalibratedNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m;
    m.t_ns = kTimes[i];
    m.mag_uT = MagValue(i);
    if (i == kBad) m.mag_uT.x() = kNaN;
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "mag_uT[2]: value is not finite");
  const auto got = MagOf(d, false);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectVecNear(MagValue(Original(j, kBad)), got[j].mag_uT, At(Original(j, kBad)), kMagStepExp);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerCalibratedOverLimitInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m;
    m.t_ns = kTimes[i];
    m.mag_uT = i == 3 ? Eigen::Vector3d(4000.0, 0.0, 3001.0) : MagValue(i);  // > 5000 uT
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDropStartingWith(d, "mag_uT[3]: magnitude ");
  EXPECT_EQ(TimesOf(MagOf(d, false)), TimesWithout(3));
}

core::MagSample UncalSample(int i) {
  core::MagSample m;
  m.t_ns = kTimes[i];
  m.mag_uT = MagValue(i);
  m.bias_uT = BiasValue(i);
  m.uncalibrated = true;
  return m;
}

TEST(BatchCodecRoundTrip, MagnetometerUncalibratedWithBias) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(UncalSample(i));
  const v1::SensorBatch batch = b.Take(1);
  EXPECT_EQ(batch.mag_ut().dt_ns_size(), 0);
  ASSERT_EQ(batch.mag_uncalibrated_ut().dt_ns_size(), 6);
  EXPECT_EQ(batch.mag_uncalibrated_ut().bias_x_ut_size(), 6);
  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 0);
  EXPECT_TRUE(MagOf(d, false).empty());
  const auto got = MagOf(d, true);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    EXPECT_TRUE(got[i].uncalibrated) << At(i);
    ExpectVecNear(MagValue(i), got[i].mag_uT, At(i), kMagStepExp);
    ASSERT_TRUE(got[i].bias_uT.has_value()) << At(i);
    ExpectVecNear(BiasValue(i), *got[i].bias_uT, At(i) + " bias", kMagStepExp);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerUncalibratedWithoutBias) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m = UncalSample(i);
    m.bias_uT.reset();
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  EXPECT_EQ(d.dropped, 0);
  const auto got = MagOf(d, true);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectVecNear(MagValue(i), got[i].mag_uT, At(i), kMagStepExp);
    EXPECT_FALSE(got[i].bias_uT.has_value()) << At(i);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerUncalibratedNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m = UncalSample(i);
    if (i == kBad) m.mag_uT.z() = -kInf;
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "mag_uncalibrated_uT[2]: value is not finite");
  const auto got = MagOf(d, true);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    const int i = Original(j, kBad);
    ExpectVecNear(MagValue(i), got[j].mag_uT, At(i), kMagStepExp);
    ASSERT_TRUE(got[j].bias_uT.has_value());
    ExpectVecNear(BiasValue(i), *got[j].bias_uT, At(i) + " bias", kMagStepExp);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerUncalibratedNaNBiasInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m = UncalSample(i);
    if (i == kBad) m.bias_uT->y() = kNaN;
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "mag_uncalibrated_uT[2]: bias is not finite");
  const auto got = MagOf(d, true);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    const int i = Original(j, kBad);
    ASSERT_TRUE(got[j].bias_uT.has_value());
    ExpectVecNear(BiasValue(i), *got[j].bias_uT, At(i) + " bias", kMagStepExp);
  }
}

TEST(BatchCodecRoundTrip, MagnetometerUncalibratedOverLimitInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::MagSample m = UncalSample(i);
    if (i == 3) m.mag_uT = Eigen::Vector3d(0.0, -5001.0, 0.0);
    b.Add(m);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDropStartingWith(d, "mag_uncalibrated_uT[3]: magnitude ");
  EXPECT_EQ(TimesOf(MagOf(d, true)), TimesWithout(3));
}

// ------------------------------------------------------------ scalar series

TEST(BatchCodecRoundTrip, Light) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::LightSample{kTimes[i], LightValue(i)});
  const DecodedBatch d = DecodeOk(b.Take(1));
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::LightSample>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectFloatNear(LightValue(i), got[i].lux, At(i), kLightStepExp);
  }
}

TEST(BatchCodecRoundTrip, LightNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    b.Add(core::LightSample{kTimes[i], i == kBad ? kNaN : LightValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "light_lux[2]: value is not finite");
  const auto got = Of<core::LightSample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectFloatNear(LightValue(Original(j, kBad)), got[j].lux, At(Original(j, kBad)),
                    kLightStepExp);
  }
}

TEST(BatchCodecRoundTrip, LightOutOfRangeInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::LightSample{kTimes[i], i == 3 ? -1.0 : LightValue(i)});
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "light_lux[3]: value -1 outside [0, 300000]");
  EXPECT_EQ(TimesOf(Of<core::LightSample>(d)), TimesWithout(3));
}

TEST(BatchCodecRoundTrip, Proximity) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::ProximitySample{kTimes[i], ProximityValue(i)});
  const DecodedBatch d = DecodeOk(b.Take(1));
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::ProximitySample>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectFloatNear(ProximityValue(i), got[i].distance_cm, At(i), kProximityStepExp);
  }
}

TEST(BatchCodecRoundTrip, ProximityNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    b.Add(core::ProximitySample{kTimes[i], i == kBad ? kInf : ProximityValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "proximity_cm[2]: value is not finite");
  const auto got = Of<core::ProximitySample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectFloatNear(ProximityValue(Original(j, kBad)), got[j].distance_cm, At(Original(j, kBad)),
                    kProximityStepExp);
  }
}

TEST(BatchCodecRoundTrip, ProximityOutOfRangeInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    b.Add(core::ProximitySample{kTimes[i], i == 3 ? 20000.0 : ProximityValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "proximity_cm[3]: value 20000 outside [0, 10000]");
  EXPECT_EQ(TimesOf(Of<core::ProximitySample>(d)), TimesWithout(3));
}

TEST(BatchCodecRoundTrip, Pressure) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::PressureSample{kTimes[i], PressureValue(i)});
  const DecodedBatch d = DecodeOk(b.Take(1));
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::PressureSample>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectFloatNear(PressureValue(i), got[i].pressure_hPa, At(i), kPressureStepExp);
  }
}

TEST(BatchCodecRoundTrip, PressureNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    b.Add(core::PressureSample{kTimes[i], i == kBad ? kNaN : PressureValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "pressure_hPa[2]: value is not finite");
  const auto got = Of<core::PressureSample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectFloatNear(PressureValue(Original(j, kBad)), got[j].pressure_hPa, At(Original(j, kBad)),
                    kPressureStepExp);
  }
}

TEST(BatchCodecRoundTrip, PressureImpossibleInTheMiddleIsDroppedAlone) {
  for (const double bad : {249.0, 1201.0}) {
    BatchBuilder b;
    for (int i = 0; i < 6; ++i) {
      b.Add(core::PressureSample{kTimes[i], i == 3 ? bad : PressureValue(i)});
    }
    const DecodedBatch d = DecodeOk(b.Take(1));
    ExpectOneDrop(d, "pressure_hPa[3]: value " + std::to_string(static_cast<int>(bad)) +
                         " outside [250, 1200]");
    EXPECT_EQ(TimesOf(Of<core::PressureSample>(d)), TimesWithout(3)) << bad;
  }
}

// ------------------------------------------------------------ attitude

TEST(BatchCodecRoundTrip, Attitude) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    b.Add(core::AttitudeSample{kTimes[i], YawValue(i), PitchValue(i), RollValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::AttitudeSample>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(got[i].t_ns, kTimes[i]) << At(i);
    ExpectFloatNear(YawValue(i), got[i].yaw_deg, At(i) + " yaw", kAttitudeStepExp);
    ExpectFloatNear(PitchValue(i), got[i].pitch_deg, At(i) + " pitch", kAttitudeStepExp);
    ExpectFloatNear(RollValue(i), got[i].roll_deg, At(i) + " roll", kAttitudeStepExp);
  }
}

TEST(BatchCodecRoundTrip, AttitudeNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::AttitudeSample a{kTimes[i], YawValue(i), PitchValue(i), RollValue(i)};
    if (i == kBad) a.pitch_deg = kNaN;
    b.Add(a);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "attitude_deg[2]: angles must be finite and within +-720 deg");
  const auto got = Of<core::AttitudeSample>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) {
    ExpectFloatNear(YawValue(Original(j, kBad)), got[j].yaw_deg, At(Original(j, kBad)),
                    kAttitudeStepExp);
  }
}

TEST(BatchCodecRoundTrip, AttitudeOutOfRangeInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::AttitudeSample a{kTimes[i], YawValue(i), PitchValue(i), RollValue(i)};
    if (i == 3) a.roll_deg = -721.0;
    b.Add(a);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "attitude_deg[3]: angles must be finite and within +-720 deg");
  EXPECT_EQ(TimesOf(Of<core::AttitudeSample>(d)), TimesWithout(3));
}

// ------------------------------------------------------------ GNSS

TEST(BatchCodecRoundTrip, GnssFixes) {
  BatchBuilder b;
  std::vector<core::GnssFix> fixes;
  for (int i = 0; i < 6; ++i) fixes.push_back(FixValue(i));
  // One fix with no optional fields, one the receiver reports as invalid.
  fixes[1] = core::GnssFix{};
  fixes[1].t_ns = kTimes[1];
  fixes[1].valid = true;
  fixes[1].lat_deg = -33.8567844;
  fixes[1].lon_deg = 151.213108;
  fixes[4].valid = false;
  for (const auto& f : fixes) b.Add(f);
  const v1::SensorBatch batch = b.Take(1);
  ASSERT_EQ(batch.gnss_size(), 6);
  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 0);
  const auto got = Of<core::GnssFix>(d);
  ASSERT_EQ(got.size(), 6u);
  for (int i = 0; i < 6; ++i) ExpectFix(fixes[i], got[i], At(i));
}

TEST(BatchCodecRoundTrip, GnssFixNaNInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::GnssFix f = FixValue(i);
    if (i == kBad) f.hdop = std::numeric_limits<double>::quiet_NaN();
    b.Add(f);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDropStartingWith(d, "gnss[2]: hdop ");
  const auto got = Of<core::GnssFix>(d);
  ASSERT_EQ(got.size(), 5u);
  EXPECT_EQ(TimesOf(got), TimesWithout(kBad));
  for (int j = 0; j < 5; ++j) ExpectFix(FixValue(Original(j, kBad)), got[j], At(Original(j, kBad)));
}

TEST(BatchCodecRoundTrip, GnssFixImpossibleLatitudeInTheMiddleIsDroppedAlone) {
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) {
    core::GnssFix f = FixValue(i);
    if (i == 3) f.lat_deg = 91.0;
    b.Add(f);
  }
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "gnss[3]: lat_deg 91 outside [-90, 90]");
  EXPECT_EQ(TimesOf(Of<core::GnssFix>(d)), TimesWithout(3));
}

// Found by fuzz/batch_decoder: an invalid fix with a NaN longitude reached
// the decoded samples; non-finite values are dropped whatever the fix says.
TEST(BatchCodecRoundTrip, InvalidGnssFixWithNaNPositionIsDropped) {
  v1::SensorBatch batch;
  batch.set_sequence(1);
  batch.set_t0_ns(1'000'000'000);
  for (const double lon : {std::numeric_limits<double>::quiet_NaN(), 200.0}) {
    auto* f = batch.add_gnss();
    f->set_t_ns(1'500'000'000);
    f->set_valid(false);
    f->set_lat_deg(49.46);
    f->set_lon_deg(lon);
  }
  const DecodedBatch d = DecodeOk(batch);
  ExpectOneDropStartingWith(d, "gnss[0]: lon_deg ");
  // Out of range but finite: an invalid fix's position is not checked.
  const auto got = Of<core::GnssFix>(d);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_FALSE(got[0].valid);
  EXPECT_EQ(got[0].lon_deg, 200.0);
}

// ------------------------------------------------------------ hand-built batches

// The wire is not only written by BatchBuilder: a batch whose series start
// at a non-zero first delta, with a NaN in the middle of every series at
// once, built field by field.
// Wi-Fi: readings of one time form one scan, BSSIDs only as salted hashes
// (one spelling or another, the same hash; another salt, another hash).
TEST(BatchCodecRoundTrip, WifiReadingsBecomeScansOfHashedAccessPoints) {
  BatchBuilder b;
  b.set_bssid_salt(42);
  b.AddWifiReading(1'000, "A8:0C:CA:03:9D:D7", -48.0, 2412);
  b.AddWifiReading(1'000, "74:ee:2a:cd:eb:43", -71.5, 5785);
  b.AddWifiReading(3'000, "a8-0c-ca-03-9d-d7", -52.0, 2412);
  const v1::SensorBatch batch = b.Take(1);
  ASSERT_EQ(batch.wifi_size(), 2);
  EXPECT_EQ(batch.wifi(0).access_points_size(), 2);
  EXPECT_EQ(batch.wifi(0).access_points(0).bssid_hash(), BssidHash(42, "a80cca039dd7"));
  EXPECT_EQ(batch.wifi(1).access_points(0).bssid_hash(),
            batch.wifi(0).access_points(0).bssid_hash());
  EXPECT_NE(BssidHash(43, "a80cca039dd7"), BssidHash(42, "a80cca039dd7"));
  EXPECT_NE(batch.wifi(0).access_points(1).bssid_hash(),
            batch.wifi(0).access_points(0).bssid_hash());
  EXPECT_EQ(batch.SerializeAsString().find("a8:0c"), std::string::npos);
  const DecodedBatch d = DecodeOk(batch);
  const auto scans = Of<core::WifiScan>(d);
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[0].t_ns, 1'000);
  EXPECT_EQ(scans[1].t_ns, 3'000);
  ASSERT_EQ(scans[0].access_points.size(), 2u);
  EXPECT_DOUBLE_EQ(scans[0].access_points[1].rssi_dbm, -71.5);
  EXPECT_EQ(scans[0].access_points[1].frequency_mhz, 5785);
  EXPECT_EQ(d.dropped, 0);
}

TEST(BatchCodecRoundTrip, WifiScanWithAnImpossibleRssiIsDroppedAlone) {
  BatchBuilder b;
  core::WifiScan good, bad, later;
  good.t_ns = 100;
  good.access_points = {{1, -60.0, 2412}};
  bad.t_ns = 200;
  bad.access_points = {{2, -60.0, 2412}, {3, 35.0, 2412}};
  later.t_ns = 300;
  later.access_points = {{4, -90.0, 0}};
  b.Add(good);
  b.Add(bad);
  b.Add(later);
  const DecodedBatch d = DecodeOk(b.Take(1));
  ExpectOneDrop(d, "wifi[1].access_points[1].rssi_dBm 35 outside [-150, 20]");
  const auto scans = Of<core::WifiScan>(d);
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans[0].t_ns, 100);
  EXPECT_EQ(scans[1].t_ns, 300);
  // Too many access points in one scan: the whole batch is refused, by name.
  v1::SensorBatch many;
  auto* scan = many.add_wifi();
  for (int i = 0; i < 1025; ++i) scan->add_access_points()->set_rssi_dbm(-50);
  BatchDecoder decoder;
  DecodedBatch out;
  EXPECT_EQ(decoder.Decode(many, &out).message(), "wifi[0].access_points: 1025, limit 1024");
}

TEST(BatchCodecRoundTrip, HandBuiltBatchWithNaNInEverySeries) {
  v1::SensorBatch batch;
  batch.set_sequence(3);
  const int64_t t0 = kT0 - 1'000;
  batch.set_t0_ns(t0);
  auto add_dts = [&](google::protobuf::RepeatedField<int64_t>* dts) {
    int64_t prev = t0;
    for (int64_t t : kTimes) {
      dts->Add(t - prev);
      prev = t;
    }
  };
  auto v3 = [&](v1::Vector3Series* s) {
    add_dts(s->mutable_dt_ns());
    for (int i = 0; i < 6; ++i) {
      s->add_x(1.0f + i);
      s->add_y(i == kBad ? kNaN : 2.0f);
      s->add_z(-0.5f * i);
    }
  };
  v3(batch.mutable_accel_mps2());
  v3(batch.mutable_gyro_radps());
  auto mag = [&](v1::MagneticSeries* s, bool bias) {
    add_dts(s->mutable_dt_ns());
    for (int i = 0; i < 6; ++i) {
      s->add_x_ut(10.0f + i);
      s->add_y_ut(-20.0f);
      s->add_z_ut(i == kBad ? kNaN : 30.0f);
      if (bias) {
        s->add_bias_x_ut(1.5f * i);
        s->add_bias_y_ut(2.0f);
        s->add_bias_z_ut(-3.0f);
      }
    }
  };
  mag(batch.mutable_mag_ut(), false);
  mag(batch.mutable_mag_uncalibrated_ut(), true);
  auto scalar = [&](v1::ScalarSeries* s, float good) {
    add_dts(s->mutable_dt_ns());
    for (int i = 0; i < 6; ++i) s->add_value(i == kBad ? kNaN : good + i);
  };
  scalar(batch.mutable_light_lux(), 100.0f);
  scalar(batch.mutable_proximity_cm(), 3.0f);
  scalar(batch.mutable_pressure_hpa(), 1000.0f);
  auto* att = batch.mutable_attitude_deg();
  add_dts(att->mutable_dt_ns());
  for (int i = 0; i < 6; ++i) {
    att->add_yaw_deg(i == kBad ? kNaN : 10.0f * i);
    att->add_pitch_deg(1.0f);
    att->add_roll_deg(-2.0f);
  }
  for (int i = 0; i < 6; ++i) {
    auto* f = batch.add_gnss();
    f->set_t_ns(kTimes[i]);
    f->set_valid(true);
    f->set_lat_deg(i == kBad ? std::numeric_limits<double>::quiet_NaN() : 10.0 + i);
    f->set_lon_deg(20.0);
  }

  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 9);
  ASSERT_EQ(d.drop_reasons.size(), BatchDecoder::kMaxDropReasons);
  const std::vector<std::string> expected_reasons = {
      "accel_mps2[2]: value is not finite",
      "gyro_radps[2]: value is not finite",
      "mag_uT[2]: value is not finite",
      "mag_uncalibrated_uT[2]: value is not finite",
      "light_lux[2]: value is not finite",
      "proximity_cm[2]: value is not finite",
      "pressure_hPa[2]: value is not finite",
      "attitude_deg[2]: angles must be finite and within +-720 deg",
  };
  EXPECT_EQ(d.drop_reasons, expected_reasons);

  const std::vector<int64_t> want = TimesWithout(kBad);
  EXPECT_EQ(TimesOf(Of<core::AccelSample>(d)), want) << "accel";
  EXPECT_EQ(TimesOf(Of<core::GyroSample>(d)), want) << "gyro";
  EXPECT_EQ(TimesOf(MagOf(d, false)), want) << "mag";
  EXPECT_EQ(TimesOf(MagOf(d, true)), want) << "mag uncalibrated";
  EXPECT_EQ(TimesOf(Of<core::LightSample>(d)), want) << "light";
  EXPECT_EQ(TimesOf(Of<core::ProximitySample>(d)), want) << "proximity";
  EXPECT_EQ(TimesOf(Of<core::PressureSample>(d)), want) << "pressure";
  EXPECT_EQ(TimesOf(Of<core::AttitudeSample>(d)), want) << "attitude";
  EXPECT_EQ(TimesOf(Of<core::GnssFix>(d)), want) << "gnss";

  const auto light = Of<core::LightSample>(d);
  ASSERT_EQ(light.size(), 5u);
  for (int j = 0; j < 5; ++j) {
    EXPECT_EQ(light[j].lux, 100.0 + Original(j, kBad));
  }
  const auto uncal = MagOf(d, true);
  ASSERT_EQ(uncal.size(), 5u);
  for (int j = 0; j < 5; ++j) {
    ASSERT_TRUE(uncal[j].bias_uT.has_value());
    EXPECT_EQ(uncal[j].bias_uT->x(), 1.5 * Original(j, kBad));
  }
}

// ------------------------------------------------------------ all series together

// One batch with every series: t0_ns is the first sample added (a pressure
// sample, later than the first accelerometer sample), so series may start
// with a negative delta. The merged output is in time order and each series
// keeps its own times.
TEST(BatchCodecRoundTrip, AllSeriesInOneBatch) {
  BatchBuilder b;
  b.Add(core::PressureSample{kTimes[1] + 3, PressureValue(0)});
  for (int i = 0; i < 6; ++i) {
    b.Add(core::AccelSample{kTimes[i], AccelValue(i)});
    b.Add(core::GyroSample{kTimes[i] + 11, GyroValue(i)});
    core::MagSample m;
    m.t_ns = kTimes[i] + 13;
    m.mag_uT = MagValue(i);
    b.Add(m);
    b.Add(UncalSample(i));
    b.Add(core::LightSample{kTimes[i] + 17, LightValue(i)});
    b.Add(core::ProximitySample{kTimes[i] + 19, ProximityValue(i)});
    b.Add(core::AttitudeSample{kTimes[i] + 23, YawValue(i), PitchValue(i), RollValue(i)});
    b.Add(FixValue(i));
  }
  EXPECT_EQ(b.sample_count(), 1u + 6u * 8u);
  const v1::SensorBatch batch = b.Take(42);
  EXPECT_EQ(batch.sequence(), 42u);
  EXPECT_EQ(batch.t0_ns(), kTimes[1] + 3);
  EXPECT_LT(batch.accel_mps2().dt_ns(0), 0);

  const DecodedBatch d = DecodeOk(batch);
  EXPECT_EQ(d.dropped, 0);
  ASSERT_EQ(d.samples.size(), 1u + 6u * 8u);
  for (size_t k = 1; k < d.samples.size(); ++k) {
    EXPECT_LE(SampleTimeNs(d.samples[k - 1]), SampleTimeNs(d.samples[k])) << k;
  }
  const auto pressure = Of<core::PressureSample>(d);
  ASSERT_EQ(pressure.size(), 1u);
  EXPECT_EQ(pressure[0].t_ns, kTimes[1] + 3);
  auto shifted = [](int64_t offset) {
    std::vector<int64_t> out;
    for (int64_t t : kTimes) out.push_back(t + offset);
    return out;
  };
  EXPECT_EQ(TimesOf(Of<core::AccelSample>(d)), shifted(0));
  EXPECT_EQ(TimesOf(Of<core::GyroSample>(d)), shifted(11));
  EXPECT_EQ(TimesOf(MagOf(d, false)), shifted(13));
  EXPECT_EQ(TimesOf(MagOf(d, true)), shifted(0));
  EXPECT_EQ(TimesOf(Of<core::LightSample>(d)), shifted(17));
  EXPECT_EQ(TimesOf(Of<core::ProximitySample>(d)), shifted(19));
  EXPECT_EQ(TimesOf(Of<core::AttitudeSample>(d)), shifted(23));
  EXPECT_EQ(TimesOf(Of<core::GnssFix>(d)), shifted(0));
  const auto accel = Of<core::AccelSample>(d);
  const auto att = Of<core::AttitudeSample>(d);
  ASSERT_EQ(accel.size(), 6u);
  ASSERT_EQ(att.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    ExpectVecNear(AccelValue(i), accel[i].accel_mps2, At(i), kAccelStepExp);
    ExpectFloatNear(YawValue(i), att[i].yaw_deg, At(i), kAttitudeStepExp);
  }
}

// Samples of different streams at the same time come out in the streams'
// order (accelerometer, gyroscope, magnetometer, uncalibrated magnetometer,
// light, proximity, pressure, attitude, GNSS), as a stable sort of the
// streams one after another gives them: the navigator sees them so.
TEST(BatchCodecRoundTrip, SamplesAtTheSameTimeKeepTheStreamOrder) {
  BatchBuilder b;
  for (int i = 0; i < 4; ++i) {
    const int64_t t = kTimes[i];
    b.Add(FixValue(i));  // added first, decoded last of its time
    b.Add(core::AttitudeSample{t, YawValue(i), PitchValue(i), RollValue(i)});
    b.Add(core::PressureSample{t, PressureValue(i)});
    b.Add(core::LightSample{t, LightValue(i)});
    b.Add(UncalSample(i));
    core::MagSample m;
    m.t_ns = t;
    m.mag_uT = MagValue(i);
    b.Add(m);
    b.Add(core::GyroSample{t, GyroValue(i)});
    b.Add(core::AccelSample{t, AccelValue(i)});
  }
  const DecodedBatch d = DecodeOk(b.Take(7));
  ASSERT_EQ(d.samples.size(), 4u * 8u);
  for (size_t k = 0; k < d.samples.size(); ++k) {
    const Sample& s = d.samples[k];
    EXPECT_EQ(SampleTimeNs(s), kTimes[k / 8]) << k;
    // The kind at each place of a time's eight: the variant's index, with
    // the uncalibrated field after the calibrated one.
    const size_t kind = s.index();
    const bool uncal = std::holds_alternative<core::MagSample>(s) &&
                       std::get<core::MagSample>(s).uncalibrated;
    const size_t expected[8] = {0, 1, 2, 2, 3, 5, 6, 7};
    EXPECT_EQ(kind, expected[k % 8]) << k;
    EXPECT_EQ(uncal, k % 8 == 3) << k;
  }
}

// MergeTimeRuns gives what std::stable_sort by time gives, runs in order or
// not: many runs with many equal times, tagged so that a swap of two equal
// times shows.
std::vector<Sample> TaggedRuns(uint32_t seed, int runs, bool spoil, std::vector<size_t>* bounds) {
  std::mt19937 rng(seed);
  std::vector<Sample> all;
  bounds->assign(1, 0);
  double tag = 0.0;
  for (int r = 0; r < runs; ++r) {
    const int n = static_cast<int>(rng() % 12);  // some runs empty
    int64_t t = static_cast<int64_t>(rng() % 5);
    for (int i = 0; i < n; ++i) {
      t += static_cast<int64_t>(rng() % 3);  // 0: a tie within the run too
      all.push_back(core::AccelSample{t, Eigen::Vector3d(tag++, r, i)});
    }
    bounds->push_back(all.size());
  }
  if (spoil && all.size() > 3) {
    std::get<core::AccelSample>(all[all.size() / 2]).t_ns = -1;  // back in time
  }
  return all;
}

TEST(MergeTimeRuns, EqualsAStableSortByTime) {
  for (uint32_t seed = 1; seed <= 200; ++seed) {
    for (const bool spoil : {false, true}) {
      std::vector<size_t> bounds;
      std::vector<Sample> merged = TaggedRuns(seed, 1 + static_cast<int>(seed % 11), spoil, &bounds);
      std::vector<Sample> sorted = merged;
      std::stable_sort(sorted.begin(), sorted.end(), [](const Sample& a, const Sample& b) {
        return SampleTimeNs(a) < SampleTimeNs(b);
      });
      std::vector<Sample> scratch;
      MergeTimeRuns(&merged, bounds, &scratch);
      ASSERT_EQ(merged.size(), sorted.size());
      for (size_t k = 0; k < merged.size(); ++k) {
        const auto& m = std::get<core::AccelSample>(merged[k]);
        const auto& e = std::get<core::AccelSample>(sorted[k]);
        ASSERT_EQ(m.t_ns, e.t_ns) << "seed " << seed << " at " << k;
        ASSERT_EQ(m.accel_mps2.x(), e.accel_mps2.x()) << "seed " << seed << " at " << k;
      }
      EXPECT_TRUE(scratch.empty());
    }
  }
}

// ------------------------------------------------------------ batch-level limits

// A batch over a limit is refused as a whole, before the decoder's state is
// touched: the per-stream times a refused batch carries do not make the next
// good batch's samples look as if they went back in time.
v1::SensorBatch AccelGyroBatch(int accel, int gyro, int64_t t0_ns) {
  BatchBuilder b;
  for (int i = 0; i < accel; ++i) {
    b.Add(core::AccelSample{t0_ns + i * 10'000'000, Eigen::Vector3d(0.1, 0.2, 9.8)});
  }
  for (int i = 0; i < gyro; ++i) {
    b.Add(core::GyroSample{t0_ns + i * 10'000'000, Eigen::Vector3d(0.01, -0.02, 0.3)});
  }
  return b.Take(1);
}

TEST(BatchDecoderLimits, SampleLimitCountsAllSeriesTogether) {
  DecodeLimits limits;
  limits.max_samples = 12;
  BatchDecoder decoder(limits);
  DecodedBatch out;
  // One over the limit (7 + 6): refused, named, nothing decoded.
  v1::SensorBatch over = AccelGyroBatch(7, 6, kT0 + 60'000'000'000);
  core::Status s = decoder.Decode(over, &out);
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "batch holds 13 series samples, limit 12");
  EXPECT_TRUE(out.samples.empty());
  // Exactly at the limit (6 + 6), earlier than the refused batch: all decoded.
  s = decoder.Decode(AccelGyroBatch(6, 6, kT0), &out);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(out.samples.size(), 12u);
  EXPECT_EQ(out.dropped, 0);
  // Any kind counts: one pressure sample on top is one too many.
  BatchBuilder b;
  for (int i = 0; i < 6; ++i) b.Add(core::AccelSample{kTimes[i], AccelValue(i)});
  for (int i = 0; i < 6; ++i) b.Add(core::GyroSample{kTimes[i], GyroValue(i)});
  b.Add(core::PressureSample{kTimes[5], PressureValue(0)});
  EXPECT_EQ(decoder.Decode(b.Take(2), &out).message(), "batch holds 13 series samples, limit 12");

  // The default limit, 20000 per batch.
  BatchDecoder defaults;
  EXPECT_TRUE(defaults.Decode(AccelGyroBatch(10'000, 10'000, kT0), &out).ok());
  EXPECT_EQ(out.samples.size(), 20'000u);
  s = defaults.Decode(AccelGyroBatch(10'001, 10'000, kT0 + 3'600'000'000'000), &out);
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "batch holds 20001 series samples, limit 20000");
}

TEST(BatchDecoderLimits, SpanLimitHoldsBeforeT0AsAfterIt) {
  DecodeLimits limits;
  limits.max_span_ns = 10'000'000'000;  // 10 s
  constexpr int64_t kSecond = 1'000'000'000;
  auto batch_with_dts = [](const std::vector<int64_t>& dts) {
    v1::SensorBatch batch;
    batch.set_sequence(1);
    batch.set_t0_ns(kT0);
    auto* p = batch.mutable_pressure_hpa();
    for (int64_t dt : dts) {
      p->add_dt_ns(dt);
      p->add_value(1000.0f);
    }
    return batch;
  };
  struct Case {
    std::vector<int64_t> dts;
    const char* refusal;  // nullptr: accepted
  };
  const std::vector<Case> cases = {
      // Each delta within the limit, their sum past it: after t0 and before it.
      {{0, 6 * kSecond, 6 * kSecond}, "pressure_hPa[2]: time is more than 10000000000 ns"},
      {{0, -6 * kSecond, -6 * kSecond}, "pressure_hPa[2]: time is more than 10000000000 ns"},
      {{-3 * kSecond, -3 * kSecond, -3 * kSecond, -3 * kSecond},
       "pressure_hPa[3]: time is more than 10000000000 ns"},
      // One delta past it.
      {{-11 * kSecond}, "pressure_hPa[0].dt_ns: -11000000000 exceeds the batch span limit"},
      // At the limit either side of t0: accepted.
      {{-10 * kSecond}, nullptr},
      {{10 * kSecond}, nullptr},
      {{-10 * kSecond, 10 * kSecond, 9 * kSecond}, nullptr},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(::testing::PrintToString(c.dts));
    BatchDecoder decoder(limits);
    DecodedBatch out;
    const core::Status s = decoder.Decode(batch_with_dts(c.dts), &out);
    if (c.refusal == nullptr) {
      EXPECT_TRUE(s.ok()) << s.ToString();
      EXPECT_EQ(out.samples.size(), c.dts.size());
    } else {
      EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
      EXPECT_EQ(s.message().rfind(c.refusal, 0), 0u) << s.message();
      EXPECT_TRUE(out.samples.empty());
    }
  }

  // A phone clock stepping back by 40 minutes twice within one batch, under
  // the default one-hour span: refused, not decoded as samples 80 minutes old.
  BatchBuilder b;
  const int64_t minute = 60 * kSecond;
  b.Add(core::GyroSample{kT0, GyroValue(0)});
  b.Add(core::GyroSample{kT0 - 40 * minute, GyroValue(1)});
  b.Add(core::GyroSample{kT0 - 80 * minute, GyroValue(2)});
  BatchDecoder decoder;
  DecodedBatch out;
  const core::Status s = decoder.Decode(b.Take(1), &out);
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(),
            "gyro_radps[2]: time is more than 3600000000000 ns from the batch's t0_ns");
}

TEST(StartFixRoundTrip, EveryFieldComesBack) {
  core::StartPose s;
  s.lat_deg = 49.461316433032;
  s.lon_deg = 11.110964442580;
  s.alt_m = 312.5;
  s.floor = -1;
  s.heading_deg = 271.25;
  s.accuracy_m = 0.75;
  for (bool indoors : {false, true}) {
    s.indoors = indoors;
    const v1::StartFix wire = ToProto(s);
    core::StatusOr<core::StartPose> back = FromProto(wire, "fix");
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_EQ(back->lat_deg, s.lat_deg);
    EXPECT_EQ(back->lon_deg, s.lon_deg);
    EXPECT_EQ(back->alt_m, s.alt_m);
    EXPECT_EQ(back->floor, s.floor);
    EXPECT_EQ(back->heading_deg, s.heading_deg);
    EXPECT_EQ(back->accuracy_m, s.accuracy_m);
    EXPECT_EQ(back->indoors, indoors);
  }
}

}  // namespace
}  // namespace seamnav::wire
