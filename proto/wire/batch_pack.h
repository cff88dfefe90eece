// A SensorBatch as the store keeps it: compact and exact for what the
// navigator reads.
//
// Quantisation. The decoder (batch_codec.h) reads every sensor value of the
// sample series rounded to a fixed power-of-two step per kind (QuantiseSample,
// steps below), finer than the phones' own resolution (accelerometers at
// 8-16 g full scale resolve 2.4-4.8 mm/s^2, gyroscopes at 2000 deg/s
// 1.1 mrad/s, magnetometers 0.06-0.15 uT). The navigator therefore sees only
// quantised values, live and when a stored session is rebuilt, and a stored
// batch needs to keep no more than them.
//
// Packing. PackBatch keeps every field of the batch but the sample series as
// they are (a serialized SensorBatch with those series cleared, unknown fields
// included, the series' own too), and the series as a bit stream: per series its times (dt_ns),
// or a reference to an earlier series with the very same times, and its value
// columns as integers (the values in units of their step). Every integer
// column gets the fixed polynomial predictor of order 0-3 that fits it best,
// and its residuals, divided by their greatest common divisor, are Rice-coded
// (as in FLAC). The uncalibrated magnetometer is kept as its difference from
// the calibrated field plus the bias when both come with the batch (Android
// delivers them so). A column with a value that has no such integer (NaN,
// infinity, 2^40 steps or more) is kept as float32. UnpackBatch gives back the
// batch with every series value replaced by its quantised value, bit for bit
// (QuantiseBatch), so decoding a packed batch gives exactly the samples the
// original gave.
//
// A packed batch starts with a zero byte, which no serialized protobuf
// message does (field number 0 is invalid); IsPackedBatch tells them apart
// and UnpackBatch takes both, so batches stored before packing still load.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::wire {

// The quantisation steps, as 2^-exponent of the series' unit.
inline constexpr int kAccelStepExp = 12;     // m/s^2: 0.24 mm/s^2
inline constexpr int kGyroStepExp = 12;      // rad/s: 0.24 mrad/s (0.014 deg/s)
inline constexpr int kMagStepExp = 5;        // uT: 0.031 uT (field and bias)
inline constexpr int kLightStepExp = 4;      // lux: 1/16
inline constexpr int kProximityStepExp = 4;  // cm: 1/16
inline constexpr int kPressureStepExp = 10;  // hPa: 0.098 Pa (under 1 cm of height)
inline constexpr int kAttitudeStepExp = 8;   // deg: 1/256

// v rounded to a multiple of 2^-exp (ties to even). Exact in float: a value
// of 2^(24 - exp) or more is a multiple already and comes back as it is, as
// do NaN and infinities.
// 2^exp for exp in [-1022, 1023].
constexpr double Pow2(int exp) {
  return std::bit_cast<double>(static_cast<uint64_t>(1023 + exp) << 52);
}
inline float QuantiseSample(float v, int exp) {
  const double scale = Pow2(exp);
  if (!(std::fabs(v) < Pow2(24 - exp))) return v;
  // Rounds to the nearest integer, ties to even (as std::nearbyint in the
  // default rounding mode, without the library call): |v * scale| < 2^24, so
  // adding and taking away 1.5 * 2^52 leaves the integer part only.
  constexpr double kRound = 6755399441055744.0;
  const double steps = (static_cast<double>(v) * scale + kRound) - kRound;
  return static_cast<float>(steps * Pow2(-exp));
}

// First byte of every packed batch, and the format version after it.
inline constexpr char kPackedBatchMark = '\0';
inline constexpr int kPackedBatchVersion = 1;

bool IsPackedBatch(std::string_view bytes);

// Every value of the batch's sample series rounded as the decoder reads it:
// what UnpackBatch(PackBatch(batch)) gives back.
void QuantiseBatch(v1::SensorBatch* batch);

// The stored form of `batch`: as in the file comment. UnpackBatch refuses
// more than 4 Mi values in all series together (more than the wire's 16 MiB
// can carry; the decoder's limits keep applied batches far below).
std::string PackBatch(const v1::SensorBatch& batch);

// A packed batch (IsPackedBatch) or a serialized SensorBatch into *out.
// DATA_LOSS when the bytes are neither (truncated, corrupt, an unknown
// packing version).
core::Status UnpackBatch(std::string_view bytes, v1::SensorBatch* out);

}  // namespace seamnav::wire
