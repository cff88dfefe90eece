// The batch decoder from raw bytes, as the server gets them: the input
// parsed as a seamnav.v1.SensorBatch, then wire::BatchDecoder::Decode. The
// same decoder decodes the batch twice (its state carries over, as in a
// session), and the second decoding must keep every stream's time order.
#include <cmath>
#include <variant>

#include "fuzz_check.h"
#include "proto/wire/batch_codec.h"
#include "record_checks.h"
#include "seamnav/v1/navigation.pb.h"

namespace wire = seamnav::wire;
namespace core = seamnav::core;

namespace {

constexpr size_t kKinds = std::variant_size_v<wire::Sample>;

void CheckDecoded(const wire::DecodeLimits& limits, const seamnav::v1::SensorBatch& batch,
                  const wire::DecodedBatch& out, int64_t (&last_t_ns)[kKinds],
                  bool (&seen)[kKinds]) {
  FUZZ_CHECK(out.batch == &batch);
  FUZZ_CHECK(out.dropped >= 0);
  FUZZ_CHECK(out.drop_reasons.size() <= wire::BatchDecoder::kMaxDropReasons);
  FUZZ_CHECK(out.drop_reasons.size() <= static_cast<size_t>(out.dropped));
  // Series samples, fixes, one fix per NMEA sentence at most, scans.
  FUZZ_CHECK(out.samples.size() <=
             limits.max_samples + limits.max_gnss + limits.max_nmea + limits.max_wifi_scans);
  int64_t previous = INT64_MIN;
  for (const auto& sample : out.samples) {
    const int64_t t = wire::SampleTimeNs(sample);
    FUZZ_CHECK(t >= previous);  // merged in time order
    previous = t;
    const size_t kind = sample.index();
    // Fixes assembled from NMEA carry the time of their epoch's first
    // sentence, which may be an earlier batch's.
    if (!std::holds_alternative<core::GnssFix>(sample)) {
      FUZZ_CHECK(t >= batch.t0_ns() - limits.max_span_ns &&
                 t <= batch.t0_ns() + limits.max_span_ns);
    }
    std::visit(
        [&](const auto& s) {
          using T = std::decay_t<decltype(s)>;
          if constexpr (std::is_same_v<T, core::AccelSample>) {
            FUZZ_CHECK(s.accel_mps2.allFinite());
            FUZZ_CHECK(s.accel_mps2.norm() <= limits.max_accel_mps2 * 1.0001);
          } else if constexpr (std::is_same_v<T, core::GyroSample>) {
            FUZZ_CHECK(s.gyro_radps.allFinite());
            FUZZ_CHECK(s.gyro_radps.norm() <= limits.max_gyro_radps * 1.0001);
          } else if constexpr (std::is_same_v<T, core::PressureSample>) {
            FUZZ_CHECK(s.pressure_hPa >= limits.min_pressure_hPa &&
                       s.pressure_hPa <= limits.max_pressure_hPa);
          } else if constexpr (std::is_same_v<T, core::WifiScan>) {
            FUZZ_CHECK(s.access_points.size() <= limits.max_wifi_access_points);
            for (const auto& ap : s.access_points) FUZZ_CHECK(std::isfinite(ap.rssi_dbm));
          } else {
            seamnav::fuzz::CheckSample(s);
          }
        },
        sample);
    // Per stream (kind), never back in time, across batches too; magnetometer
    // samples are two streams (calibrated, raw) and fixes two sources.
    if (!std::holds_alternative<core::MagSample>(sample) &&
        !std::holds_alternative<core::GnssFix>(sample)) {
      FUZZ_CHECK(!seen[kind] || t >= last_t_ns[kind]);
      seen[kind] = true;
      last_t_ns[kind] = t;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  seamnav::v1::SensorBatch batch;
  if (!batch.ParseFromArray(data, static_cast<int>(size))) return 0;
  const wire::DecodeLimits limits;
  wire::BatchDecoder decoder(limits);
  wire::DecodedBatch out;
  int64_t last_t_ns[kKinds] = {};
  bool seen[kKinds] = {};
  const auto first = decoder.Decode(batch, &out);
  if (!first.ok()) {
    FUZZ_CHECK(first.code() == core::StatusCode::kInvalidArgument);
    FUZZ_CHECK(out.samples.empty());
  } else {
    CheckDecoded(limits, batch, out, last_t_ns, seen);
  }
  // A refused batch leaves the state unchanged, so it is refused again.
  const auto second = decoder.Decode(batch, &out);
  FUZZ_CHECK(first.ok() == second.ok());
  if (second.ok()) CheckDecoded(limits, batch, out, last_t_ns, seen);
  if (auto fix = decoder.FlushNmea(batch.t0_ns())) seamnav::fuzz::CheckSample(*fix);
  return 0;
}
