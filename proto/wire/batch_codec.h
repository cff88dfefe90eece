// SensorBatch <-> core samples: how phone samples travel on the wire.
//
// Encoding (BatchBuilder, the client side): samples of each kind become one
// packed series of the batch (seamnav/v1/navigation.proto), values as float
// (what phones' sensor APIs deliver), times as sint64 deltas: the first
// relative to the batch's t0_ns, each further one to the previous sample of
// the same series.
//
// Decoding (BatchDecoder, the server side and the offline replay): checks the
// batch's shape, expands the series, reads every value rounded to its kind's
// step (QuantiseSample, batch_pack.h: what a stored batch keeps), drops and
// counts bad samples, and merges all kinds into one time-ordered list for
// the navigator. Decoding keeps the last accepted time of every stream across
// batches, so a sample going back in time relative to its own stream is
// dropped (streams of different kinds may interleave freely: phones deliver
// them in separate callbacks).
//
// Batch-level errors (the batch is refused as a whole, INVALID_ARGUMENT):
// parallel arrays of different lengths, more samples than the limits, an
// image or NMEA sentence over its size limit. Sample-level problems (dropped,
// counted, the first few described): NaN/Inf, values outside the physical
// limits below, times going backwards, malformed NMEA.
//
// NMEA sentences are assembled into fixes (core/nmea FixAssembler, one
// epoch late) only while the session has sent no GnssFix of its own: a phone
// that sends both describes the same receiver epochs twice.
//
// Not thread-safe: one decoder per session.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <variant>
#include <span>
#include <vector>

#include "core/nmea/nmea.h"
#include "core/samples.h"
#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::wire {

// Accumulates samples into a batch. Add in any order per kind; each kind's
// samples should be in time order (a series stores deltas, negative deltas
// are legal on the wire but the decoder drops samples going back in time).
class BatchBuilder {
 public:
  void Add(const core::AccelSample& s);
  void Add(const core::GyroSample& s);
  void Add(const core::MagSample& s);  // uncalibrated -> mag_uncalibrated_uT
  void Add(const core::LightSample& s);
  void Add(const core::ProximitySample& s);
  void Add(const core::PressureSample& s);
  void Add(const core::AttitudeSample& s);
  void Add(const core::GnssFix& s);
  void AddNmea(int64_t t_ns, std::string sentence);
  void AddDoorText(int64_t t_ns, std::string text);
  void AddDoorImage(int64_t t_ns, std::string image_bytes);
  void AddAnchor(int64_t t_ns, const v1::StartFix& fix);
  // A scan whose BSSIDs are already hashed.
  void Add(const core::WifiScan& s);
  // One access point of a scan completed at t_ns (readings with the same
  // t_ns in a row form one scan). The BSSID is hashed here with the
  // builder's salt (BssidHash) and not kept; no SSID is taken at all.
  void AddWifiReading(int64_t t_ns, std::string_view bssid, double rssi_dbm, int32_t frequency_mhz);
  // The salt of BssidHash; without one, a random salt is drawn at the first
  // reading (so hashes differ between runs and cannot be looked up).
  void set_bssid_salt(uint64_t salt) {
    bssid_salt_ = salt;
    have_salt_ = true;
  }

  size_t sample_count() const { return count_; }
  bool empty() const { return count_ == 0; }
  // The accumulated samples as a batch (t0_ns: the first sample added);
  // the builder starts over.
  v1::SensorBatch Take(uint64_t sequence);

 private:
  struct Series {
    int64_t last_t_ns = 0;
    bool started = false;
  };
  int64_t Delta(Series* series, int64_t t_ns);
  void Touch(int64_t t_ns);

  v1::SensorBatch batch_;
  bool have_t0_ = false;
  size_t count_ = 0;
  Series accel_, gyro_, mag_, mag_uncal_, light_, proximity_, pressure_, attitude_;
  uint64_t bssid_salt_ = 0;
  bool have_salt_ = false;
};

// A salted 64-bit hash of a BSSID (case and separators ignored: "A8:0C:CA:03:9D:D7",
// "a8-0c-ca-03-9d-d7" and "a80cca039dd7" hash alike). It hides identifiers
// from the store; it is not a MAC against an attacker who knows the salt.
uint64_t BssidHash(uint64_t salt, std::string_view bssid);

// Sample times are nanoseconds on the device's clock; |t0_ns| beyond this
// (2^62 ns, about 146 years) is refused, so no time arithmetic can overflow.
inline constexpr int64_t kMaxClockNs = int64_t{1} << 62;

struct DecodeLimits {
  size_t max_samples = 20'000;       // all series together, per batch
  size_t max_gnss = 600;             // fixes per batch
  size_t max_nmea = 2'000;           // sentences per batch
  size_t max_nmea_bytes = 200;       // per sentence (NMEA 0183 allows 82)
  size_t max_doors = 4;              // door observations per batch
  size_t max_image_bytes = 8 << 20;  // per door image
  size_t max_door_text_bytes = 256;
  size_t max_anchors = 16;
  size_t max_wifi_scans = 32;             // per batch
  size_t max_wifi_access_points = 1'024;  // per scan
  // Physical limits of phone sensors; beyond them a sample is impossible.
  double max_accel_mps2 = 200.0;    // ~20 g (phones saturate at 8-16 g)
  double max_gyro_radps = 50.0;     // ~2900 deg/s (phones: 2000 deg/s)
  double max_mag_uT = 5'000.0;      // phone magnetometers saturate near 4900 uT
  double max_lux = 300'000.0;       // direct sunlight is ~120000
  double min_pressure_hPa = 250.0;  // ~10 km altitude
  double max_pressure_hPa = 1'200.0;
  // Maximum span of one batch's sample times around its t0_ns (guards
  // against t0/dt garbage); GNSS, NMEA and Wi-Fi times included.
  int64_t max_span_ns = 3'600'000'000'000;  // one hour
  // Longest pause between the last sample of one batch and the first of the
  // next: past it the batch is refused (the navigator would otherwise walk
  // the gap second by second). After a longer pause, open a new session.
  int64_t max_gap_ns = 3'600'000'000'000;  // one hour

  core::Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(max_samples, max_gnss, max_nmea, max_nmea_bytes, max_doors, max_image_bytes,
       max_door_text_bytes, max_anchors, max_wifi_scans, max_wifi_access_points, max_accel_mps2,
       max_gyro_radps, max_mag_uT, max_lux, min_pressure_hPa, max_pressure_hPa, max_span_ns,
       max_gap_ns);
  }
};

// One decoded sample in time order.
using Sample = std::variant<core::AccelSample, core::GyroSample, core::MagSample, core::LightSample,
                            core::ProximitySample, core::PressureSample, core::AttitudeSample,
                            core::GnssFix, core::WifiScan>;

int64_t SampleTimeNs(const Sample& s);

struct DecodedBatch {
  std::vector<Sample> samples;             // all kinds merged, time order (stable by kind)
  const v1::SensorBatch* batch = nullptr;  // doors are read from here
  int32_t dropped = 0;
  std::vector<std::string> drop_reasons;  // the first few
  std::vector<Sample> merge_scratch;       // MergeTimeRuns' buffer, its capacity kept
};

// Puts *samples, made of the runs [bounds[k], bounds[k + 1]), into time
// order with the result of std::stable_sort by SampleTimeNs (equal times
// keep their order: an earlier run's sample first). Runs already in time
// order (the decoder's streams are: each drops what goes back in time) are
// merged in one pass, the samples moved through *scratch; otherwise the
// whole is stable-sorted. `bounds` starts at 0 and ends at samples->size().
void MergeTimeRuns(std::vector<Sample>* samples, std::span<const size_t> bounds,
                   std::vector<Sample>* scratch);

class BatchDecoder {
 public:
  explicit BatchDecoder(const DecodeLimits& limits = {});

  // Decodes `batch` into *out (cleared first). A batch-level problem is
  // returned as INVALID_ARGUMENT and leaves the decoder's state unchanged.
  core::Status Decode(const v1::SensorBatch& batch, DecodedBatch* out);
  // At the end of a walk: the GNSS epoch still being assembled from NMEA.
  std::optional<core::GnssFix> FlushNmea(int64_t t_ns);

  static constexpr size_t kMaxDropReasons = 8;

  // What carries from batch to batch, for a session's snapshot
  // (core/state_archive.h): every stream's last time and the NMEA epoch in
  // progress; not the limits (the session's parameters).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("wire.BatchDecoder");
    for (int i = 0; i < kStreamCount; ++i) ar(last_t_ns_[i], seen_[i]);
    ar(nmea_);
  }

 private:
  enum Stream {
    kAccel,
    kGyro,
    kMag,
    kMagUncal,
    kLight,
    kProximity,
    kPressure,
    kAttitude,
    kGnss,
    kNmea,
    kWifi,
    kStreamCount
  };
  core::Status CheckShape(const v1::SensorBatch& batch) const;
  // Accepts t_ns for the stream (not going back in time) or records a drop.
  bool AcceptTime(Stream stream, const char* field, int index, int64_t t_ns, DecodedBatch* out);
  void Drop(DecodedBatch* out, std::string reason);

  DecodeLimits limits_;
  int64_t last_t_ns_[kStreamCount];
  bool seen_[kStreamCount];
  core::nmea::FixAssembler nmea_;
};

}  // namespace seamnav::wire
