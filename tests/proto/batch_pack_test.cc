// proto/wire's stored batch form: PackBatch keeps every field and, for the
// sample series, exactly what the decoder reads (QuantiseBatch); the decoder
// gives the same samples for a batch and for its packed form; batches stored
// as plain protobuf still load; corrupt or truncated bytes are refused, never
// read past; and a second of phone samples packs to a fraction of its
// protobuf size.
#include "proto/wire/batch_pack.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "proto/wire/batch_codec.h"

namespace seamnav::wire {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// One second of a phone at 50 Hz: walking-like accelerometer, gyroscope and
// magnetometer with noise, the uncalibrated field as calibrated + a bias
// (as Android delivers them), light, pressure, attitude, and the times with
// a little jitter.
v1::SensorBatch PhoneSecond(uint32_t seed, int64_t t0_ns = 7'000'000'000) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  v1::SensorBatch b;
  b.set_sequence(3);
  b.set_t0_ns(t0_ns);
  auto* accel = b.mutable_accel_mps2();
  auto* gyro = b.mutable_gyro_radps();
  auto* mag = b.mutable_mag_ut();
  auto* raw = b.mutable_mag_uncalibrated_ut();
  for (int i = 0; i < 50; ++i) {
    const int64_t dt = i == 0 ? 0 : 20'000'000 + static_cast<int64_t>(noise(rng) * 1e5);
    const double t = 0.02 * i;
    const double step = std::sin(2 * M_PI * 1.8 * t);
    for (auto* s : {accel, gyro}) s->add_dt_ns(dt);
    accel->add_x(static_cast<float>(0.8 * step + 0.05 * noise(rng)));
    accel->add_y(static_cast<float>(1.5 * std::cos(2 * M_PI * 1.8 * t) + 0.05 * noise(rng)));
    accel->add_z(static_cast<float>(9.81 + 2.5 * step + 0.05 * noise(rng)));
    gyro->add_x(static_cast<float>(0.3 * step + 0.01 * noise(rng)));
    gyro->add_y(static_cast<float>(0.2 * step + 0.01 * noise(rng)));
    gyro->add_z(static_cast<float>(0.05 + 0.01 * noise(rng)));
    const float mx = static_cast<float>(21.0 + 0.4 * noise(rng));
    const float my = static_cast<float>(-4.0 + 0.4 * noise(rng));
    const float mz = static_cast<float>(-38.5 + 0.4 * noise(rng));
    mag->add_dt_ns(dt);
    mag->add_x_ut(mx);
    mag->add_y_ut(my);
    mag->add_z_ut(mz);
    raw->add_dt_ns(dt);
    raw->add_x_ut(mx + 31.25f);
    raw->add_y_ut(my - 12.5f);
    raw->add_z_ut(mz + 7.75f);
    raw->add_bias_x_ut(31.25f);
    raw->add_bias_y_ut(-12.5f);
    raw->add_bias_z_ut(7.75f);
  }
  for (int i = 0; i < 5; ++i) {
    b.mutable_light_lux()->add_dt_ns(i == 0 ? 0 : 200'000'000);
    b.mutable_light_lux()->add_value(static_cast<float>(312.4 + 3 * noise(rng)));
    b.mutable_pressure_hpa()->add_dt_ns(i == 0 ? 1'000 : 200'000'000);
    b.mutable_pressure_hpa()->add_value(static_cast<float>(1008.37 + 0.01 * noise(rng)));
    b.mutable_attitude_deg()->add_dt_ns(i == 0 ? 0 : 200'000'000);
    b.mutable_attitude_deg()->add_yaw_deg(static_cast<float>(-171.3 + noise(rng)));
    b.mutable_attitude_deg()->add_pitch_deg(static_cast<float>(12.1 + noise(rng)));
    b.mutable_attitude_deg()->add_roll_deg(static_cast<float>(-3.3 + noise(rng)));
  }
  return b;
}

// Every field that is not a sample series, and odd series: a NaN, an
// infinity, a value far beyond any sensor, negative and huge intervals, a
// series with mismatched column lengths (refused by the decoder, but the
// packing keeps whatever it is given), and unknown fields, of the batch and
// of a series.
v1::SensorBatch Everything() {
  v1::SensorBatch b = PhoneSecond(11);
  b.set_sequence(987654321);
  b.set_end_of_walk(true);
  auto* accel = b.mutable_accel_mps2();
  accel->set_x(7, kNaN);
  accel->set_y(9, kInf);
  accel->set_z(11, -1e30f);
  accel->set_dt_ns(12, -5'000'000);
  accel->set_dt_ns(13, int64_t{1} << 61);
  b.mutable_proximity_cm()->add_dt_ns(INT64_MIN);
  b.mutable_proximity_cm()->add_value(5.0f);
  b.mutable_proximity_cm()->add_value(0.0f);  // one more value than times
  auto* fix = b.add_gnss();
  fix->set_t_ns(7'100'000'000);
  fix->set_valid(true);
  fix->set_lat_deg(51.7520123456789);
  fix->set_lon_deg(-1.2577012345678);
  fix->set_alt_m(61.5);
  fix->set_hdop(0.9f);
  auto* nmea = b.add_nmea();
  nmea->set_t_ns(7'100'000'000);
  nmea->set_sentence("$GPGGA,060004.00,3201.55683,N,11847.02593,E,1,14,0.70,8.7,M,3.0,M,,*6B");
  auto* door = b.add_doors();
  door->set_t_ns(7'200'000'000);
  door->set_text("B-204");
  auto* photo = b.add_doors();
  photo->set_t_ns(7'300'000'000);
  photo->set_image(std::string("\xff\xd8\xff\xe0 not really a jpeg", 22));
  auto* anchor = b.add_anchors();
  anchor->set_t_ns(7'400'000'000);
  anchor->mutable_fix()->set_lat_deg(51.75);
  anchor->mutable_fix()->set_lon_deg(-1.25);
  auto* scan = b.add_wifi();
  scan->set_t_ns(7'500'000'000);
  auto* ap = scan->add_access_points();
  ap->set_bssid_hash(0x0123456789abcdefULL);
  ap->set_rssi_dbm(-67.5f);
  ap->set_frequency_mhz(5180);
  // Field 1000, varint 42: unknown to this schema (a newer client's); and
  // field 70, varint 7, in the accelerometer series.
  std::string series = b.accel_mps2().SerializeAsString() + std::string("\xb0\x04\x07", 3);
  EXPECT_TRUE(b.mutable_accel_mps2()->ParseFromString(series));
  std::string bytes = b.SerializeAsString();
  bytes += std::string("\xc0\x3e\x2a", 3);
  v1::SensorBatch with_unknown;
  EXPECT_TRUE(with_unknown.ParseFromString(bytes));
  return with_unknown;
}

std::string Bytes(const v1::SensorBatch& b) {
  std::string out;
  EXPECT_TRUE(b.SerializeToString(&out));
  return out;
}

TEST(QuantiseSample, RoundsToTheStepTiesToEvenAndLeavesWhatHasNoFinerPartAlone) {
  EXPECT_EQ(QuantiseSample(9.80665f, 10), static_cast<float>(10042.0 / 1024));
  EXPECT_EQ(QuantiseSample(-9.80665f, 10), static_cast<float>(-10042.0 / 1024));
  EXPECT_EQ(QuantiseSample(0.75f, 1), 1.0f);    // 1.5 steps: to the even 2
  EXPECT_EQ(QuantiseSample(0.25f, 1), 0.0f);    // 0.5 steps: to the even 0
  EXPECT_EQ(QuantiseSample(1.25f, 1), 1.0f);    // 2.5 steps: to the even 2
  EXPECT_EQ(QuantiseSample(3.0f, 5), 3.0f);     // a multiple already
  EXPECT_EQ(QuantiseSample(1e30f, 10), 1e30f);  // no part finer than the step
  EXPECT_EQ(QuantiseSample(16385.5f, 10), 16385.5f);
  EXPECT_EQ(QuantiseSample(kInf, 10), kInf);
  EXPECT_TRUE(std::isnan(QuantiseSample(kNaN, 10)));
  // Within half a step, and idempotent.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> any(-1200.0f, 1200.0f);
  for (int i = 0; i < 10000; ++i) {
    const float v = any(rng);
    for (int exp : {kAccelStepExp, kGyroStepExp, kMagStepExp, kPressureStepExp}) {
      const float q = QuantiseSample(v, exp);
      EXPECT_LE(std::fabs(static_cast<double>(q) - v), std::ldexp(0.5, -exp)) << v;
      EXPECT_EQ(QuantiseSample(q, exp), q) << v;
    }
  }
}

TEST(BatchPack, EveryFieldComesBackAndEverySeriesValueAsTheDecoderReadsIt) {
  const v1::SensorBatch original = Everything();
  const std::string packed = PackBatch(original);
  EXPECT_TRUE(IsPackedBatch(packed));
  v1::SensorBatch back;
  ASSERT_TRUE(UnpackBatch(packed, &back).ok());
  v1::SensorBatch expected = original;
  QuantiseBatch(&expected);
  EXPECT_EQ(Bytes(back), Bytes(expected));
  // The quantisation moved values (the test would not see a lossless copy
  // otherwise) but kept NaN, infinity and the huge value.
  EXPECT_NE(Bytes(expected), Bytes(original));
  EXPECT_TRUE(std::isnan(back.accel_mps2().x(7)));
  EXPECT_EQ(back.accel_mps2().y(9), kInf);
  EXPECT_EQ(back.accel_mps2().z(11), -1e30f);
  EXPECT_EQ(back.accel_mps2().dt_ns(13), int64_t{1} << 61);
  EXPECT_EQ(back.proximity_cm().dt_ns(0), INT64_MIN);
  EXPECT_EQ(back.proximity_cm().value_size(), 2);
  // Packing what was unpacked gives the same bytes.
  EXPECT_EQ(PackBatch(back), packed);
}

TEST(BatchPack, AnEmptyBatchAndOneWithEmptySeriesComeBack) {
  for (v1::SensorBatch b : {v1::SensorBatch(), [] {
                              v1::SensorBatch e;
                              e.mutable_gyro_radps();  // present, no samples
                              e.mutable_mag_uncalibrated_ut()->add_dt_ns(5);
                              return e;
                            }()}) {
    v1::SensorBatch back;
    ASSERT_TRUE(UnpackBatch(PackBatch(b), &back).ok());
    EXPECT_EQ(Bytes(back), Bytes(b));
    EXPECT_EQ(back.has_gyro_radps(), b.has_gyro_radps());
  }
}

// Shapes the decoder refuses still pack and come back as they were: here
// the uncalibrated field has one more time than values, and the calibrated
// one as many samples as the uncalibrated values (the difference from
// calibrated + bias must be decided alike when packing and unpacking).
TEST(BatchPack, ABatchOfMismatchedLengthsComesBack) {
  v1::SensorBatch b;
  auto* cal = b.mutable_mag_ut();
  auto* raw = b.mutable_mag_uncalibrated_ut();
  for (int i = 0; i < 2; ++i) {
    cal->add_dt_ns(10);
    cal->add_x_ut(20.5f + i);
    cal->add_y_ut(-3.0f);
    cal->add_z_ut(-40.0f);
    raw->add_dt_ns(10);
    raw->add_x_ut(30.5f + i);
    raw->add_y_ut(7.0f);
    raw->add_z_ut(-30.0f);
  }
  raw->add_dt_ns(10);
  v1::SensorBatch back;
  const core::Status s = UnpackBatch(PackBatch(b), &back);
  ASSERT_TRUE(s.ok()) << s.ToString();
  QuantiseBatch(&b);
  EXPECT_EQ(Bytes(back), Bytes(b));
}

// Constant and all-zero columns take a few bits whatever their length (no
// residual at all): they must still come back at full length.
TEST(BatchPack, AStillPhoneComesBackInAFewBytes) {
  v1::SensorBatch b;
  b.set_sequence(1);
  for (auto* s : {b.mutable_accel_mps2(), b.mutable_gyro_radps()}) {
    for (int i = 0; i < 50; ++i) {
      s->add_dt_ns(i == 0 ? 0 : 20'000'000);
      s->add_x(0.0f);
      s->add_y(0.0f);
      s->add_z(s == b.mutable_accel_mps2() ? 9.81f : 0.0f);
    }
  }
  const std::string packed = PackBatch(b);
  EXPECT_LT(packed.size(), 50u);
  v1::SensorBatch back;
  ASSERT_TRUE(UnpackBatch(packed, &back).ok());
  QuantiseBatch(&b);
  EXPECT_EQ(Bytes(back), Bytes(b));
}

// A column that is still but for one sample one step off (the smallest
// residual there is, its sizes summing to 1) is not taken for a still one,
// wherever the sample is and whatever the order of the predictor chosen
// (order 0 for a spike on zeros, 1 for a step on a constant, 2 on a ramp).
TEST(BatchPack, AColumnOneStepOffStillComesBack) {
  const float step = static_cast<float>(Pow2(-kAccelStepExp));
  for (int n : {1, 2, 3, 4, 50}) {
    for (int j = 0; j < n; ++j) {
      v1::SensorBatch b;
      auto* a = b.mutable_accel_mps2();
      for (int i = 0; i < n; ++i) {
        a->add_dt_ns(i == 0 ? 0 : 20'000'000);
        a->add_x(i == j ? step : 0.0f);                                   // a spike
        a->add_y(9.0f + (i >= j ? step : 0.0f));                          // a step
        a->add_z(static_cast<float>(i) * 0.5f + (i == j ? step : 0.0f));  // a ramp
      }
      v1::SensorBatch back;
      ASSERT_TRUE(UnpackBatch(PackBatch(b), &back).ok());
      QuantiseBatch(&b);
      ASSERT_EQ(Bytes(back), Bytes(b)) << "n " << n << ", sample " << j;
    }
  }
}

// The decoder reads the original and its packed form alike: same samples,
// bit for bit, same drops, across several batches of one session.
TEST(BatchPack, DecodingThePackedBatchGivesTheSameSamples) {
  BatchDecoder live, replay;
  for (uint32_t k = 0; k < 4; ++k) {
    v1::SensorBatch b = PhoneSecond(100 + k, 7'000'000'000 + 1'000'000'000 * k);
    b.mutable_gyro_radps()->set_z(5, kNaN);  // dropped in both
    b.mutable_mag_uncalibrated_ut()->set_bias_y_ut(8, kInf);
    v1::SensorBatch unpacked;
    ASSERT_TRUE(UnpackBatch(PackBatch(b), &unpacked).ok());
    DecodedBatch a, r;
    ASSERT_TRUE(live.Decode(b, &a).ok());
    ASSERT_TRUE(replay.Decode(unpacked, &r).ok());
    EXPECT_EQ(a.dropped, 2);
    EXPECT_EQ(r.dropped, a.dropped);
    EXPECT_EQ(r.drop_reasons, a.drop_reasons);
    ASSERT_EQ(r.samples.size(), a.samples.size());
    for (size_t i = 0; i < a.samples.size(); ++i) {
      ASSERT_EQ(r.samples[i].index(), a.samples[i].index()) << i;
      EXPECT_EQ(SampleTimeNs(r.samples[i]), SampleTimeNs(a.samples[i])) << i;
      std::visit(
          [&](const auto& s) {
            using T = std::decay_t<decltype(s)>;
            const T& other = std::get<T>(r.samples[i]);
            if constexpr (std::is_same_v<T, core::AccelSample>) {
              EXPECT_EQ(other.accel_mps2, s.accel_mps2) << i;
            } else if constexpr (std::is_same_v<T, core::GyroSample>) {
              EXPECT_EQ(other.gyro_radps, s.gyro_radps) << i;
            } else if constexpr (std::is_same_v<T, core::MagSample>) {
              EXPECT_EQ(other.mag_uT, s.mag_uT) << i;
              EXPECT_EQ(other.bias_uT, s.bias_uT) << i;
              EXPECT_EQ(other.uncalibrated, s.uncalibrated) << i;
            } else if constexpr (std::is_same_v<T, core::PressureSample>) {
              EXPECT_EQ(other.pressure_hPa, s.pressure_hPa) << i;
            } else if constexpr (std::is_same_v<T, core::LightSample>) {
              EXPECT_EQ(other.lux, s.lux) << i;
            } else if constexpr (std::is_same_v<T, core::AttitudeSample>) {
              EXPECT_EQ(other.yaw_deg, s.yaw_deg) << i;
              EXPECT_EQ(other.pitch_deg, s.pitch_deg) << i;
              EXPECT_EQ(other.roll_deg, s.roll_deg) << i;
            }
          },
          a.samples[i]);
    }
  }
}

TEST(BatchPack, ABatchStoredBeforePackingStillLoads) {
  const v1::SensorBatch original = Everything();
  const std::string plain = Bytes(original);
  EXPECT_FALSE(IsPackedBatch(plain));
  v1::SensorBatch back;
  ASSERT_TRUE(UnpackBatch(plain, &back).ok());
  EXPECT_EQ(Bytes(back), plain);  // as stored: not quantised
  const core::Status bad = UnpackBatch("\x0a\xff", &back);
  EXPECT_EQ(bad.code(), core::StatusCode::kDataLoss);
  EXPECT_EQ(bad.message(), "stored batch does not parse");
}

// Adding a field to SensorBatch or to one of its series must come with
// PackBatch carrying it (the series keep only the columns PackBatch knows).
TEST(BatchPack, SensorBatchHasNoFieldThePackerDoesNotKnow) {
  auto numbers = [](const google::protobuf::Descriptor* d) {
    std::set<int> out;
    for (int i = 0; i < d->field_count(); ++i) out.insert(d->field(i)->number());
    return out;
  };
  EXPECT_EQ(numbers(v1::SensorBatch::descriptor()),
            (std::set<int>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}))
      << "a SensorBatch field was added or removed: carry it in PackBatch";
  EXPECT_EQ(numbers(v1::Vector3Series::descriptor()), (std::set<int>{1, 2, 3, 4}));
  EXPECT_EQ(numbers(v1::MagneticSeries::descriptor()), (std::set<int>{1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(numbers(v1::ScalarSeries::descriptor()), (std::set<int>{1, 2}));
  EXPECT_EQ(numbers(v1::AttitudeSeries::descriptor()), (std::set<int>{1, 2, 3, 4}));
}

TEST(BatchPack, TruncatedOrCorruptBytesAreRefusedAsDataLoss) {
  const std::string packed = PackBatch(Everything());
  v1::SensorBatch back;
  // Every proper prefix is refused (the series need all their bits).
  for (size_t n = 0; n < packed.size(); ++n) {
    const core::Status s = UnpackBatch(std::string_view(packed).substr(0, n), &back);
    if (n == 0) {
      // Empty: a serialized empty batch.
      EXPECT_TRUE(s.ok());
      continue;
    }
    EXPECT_EQ(s.code(), core::StatusCode::kDataLoss) << n;
  }
  std::string future = packed;
  future[1] = 9;
  const core::Status version = UnpackBatch(future, &back);
  EXPECT_EQ(version.code(), core::StatusCode::kDataLoss);
  EXPECT_EQ(version.message(), "packed batch: version 9 is not known (this server reads 1)");
  // Flipped bits: refused or read as some batch, never past the input (the
  // fuzz target stored_batch runs this under ASan).
  std::mt19937 rng(5);
  for (int i = 0; i < 2000; ++i) {
    std::string spoilt = packed;
    const size_t at = 2 + rng() % (spoilt.size() - 2);
    spoilt[at] = static_cast<char>(spoilt[at] ^ (1 << (rng() % 8)));
    (void)UnpackBatch(spoilt, &back);
  }
}

// A packed column of zeros takes a few bits whatever its length, so packed
// bytes could claim millions of values in a few bytes; more than the wire
// could ever carry (16 MiB: 4 Mi floats) in all columns together is refused.
TEST(BatchPack, MoreValuesThanABatchCanHoldAreRefused) {
  v1::SensorBatch b;
  auto* a = b.mutable_accel_mps2();
  constexpr int kSamples = 1'100'000;  // 4.4 M values with the times
  a->mutable_dt_ns()->Resize(kSamples, 0);
  a->mutable_x()->Resize(kSamples, 0.0f);
  a->mutable_y()->Resize(kSamples, 0.0f);
  a->mutable_z()->Resize(kSamples, 0.0f);
  const std::string packed = PackBatch(b);
  EXPECT_LT(packed.size(), 100u);
  v1::SensorBatch back;
  EXPECT_EQ(UnpackBatch(packed, &back).code(), core::StatusCode::kDataLoss);
  a->mutable_z()->Resize(kSamples / 2, 0.0f);  // 3.85 M values: comes back
  ASSERT_TRUE(UnpackBatch(PackBatch(b), &back).ok());
  EXPECT_EQ(back.accel_mps2().z_size(), kSamples / 2);
}

// What the store gains: a second of phone samples in a third of its
// protobuf size or less, and the uncalibrated field (calibrated + bias) at
// a small fraction of the calibrated one's cost.
TEST(BatchPack, ASecondOfPhoneSamplesPacksToAThirdOfItsProtobufSize) {
  const v1::SensorBatch b = PhoneSecond(21);
  const std::string packed = PackBatch(b);
  EXPECT_LT(packed.size() * 3, b.ByteSizeLong()) << packed.size() << " of " << b.ByteSizeLong();
  v1::SensorBatch calibrated_only = b, uncalibrated_only = b, neither = b;
  calibrated_only.clear_mag_uncalibrated_ut();
  uncalibrated_only.clear_mag_ut();
  neither.clear_mag_ut();
  neither.clear_mag_uncalibrated_ut();
  const size_t alone = PackBatch(uncalibrated_only).size() - PackBatch(neither).size();
  const size_t beside = packed.size() - PackBatch(calibrated_only).size();
  EXPECT_LT(beside * 3, alone) << "the uncalibrated field costs " << beside
                               << " bytes beside the calibrated one, " << alone << " alone";
}

}  // namespace
}  // namespace seamnav::wire
