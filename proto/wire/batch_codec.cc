#include "proto/wire/batch_codec.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <random>
#include <string_view>

#include "core/numeric.h"
#include "proto/wire/batch_pack.h"

namespace seamnav::wire {
namespace {

bool Finite(float v) { return std::isfinite(v); }

const char* StreamField(int stream) {
  static const char* kNames[] = {
      "accel_mps2", "gyro_radps",   "mag_uT",       "mag_uncalibrated_uT",
      "light_lux",  "proximity_cm", "pressure_hPa", "attitude_deg",
      "gnss",       "nmea",         "wifi"};
  return kNames[stream];
}

template <typename Series>
core::Status CheckVector3(const char* field, const Series& s) {
  const int n = s.dt_ns_size();
  if (s.x_size() != n || s.y_size() != n || s.z_size() != n) {
    return core::InvalidArgument(std::string(field) +
                                 ": dt_ns, x, y, z must have equal lengths, got " +
                                 std::to_string(n) + ", " + std::to_string(s.x_size()) + ", " +
                                 std::to_string(s.y_size()) + ", " + std::to_string(s.z_size()));
  }
  return core::Status::Ok();
}

core::Status CheckMagnetic(const char* field, const v1::MagneticSeries& s) {
  const int n = s.dt_ns_size();
  if (s.x_ut_size() != n || s.y_ut_size() != n || s.z_ut_size() != n) {
    return core::InvalidArgument(
        std::string(field) + ": dt_ns, x_uT, y_uT, z_uT must have equal lengths, got " +
        std::to_string(n) + ", " + std::to_string(s.x_ut_size()) + ", " +
        std::to_string(s.y_ut_size()) + ", " + std::to_string(s.z_ut_size()));
  }
  const int b = s.bias_x_ut_size();
  if (s.bias_y_ut_size() != b || s.bias_z_ut_size() != b || (b != 0 && b != n)) {
    return core::InvalidArgument(std::string(field) +
                                 ": bias_x_uT, bias_y_uT, bias_z_uT must be empty or have one "
                                 "value per sample (" +
                                 std::to_string(n) + "), got " + std::to_string(b) + ", " +
                                 std::to_string(s.bias_y_ut_size()) + ", " +
                                 std::to_string(s.bias_z_ut_size()));
  }
  return core::Status::Ok();
}

core::Status CheckScalar(const char* field, const v1::ScalarSeries& s) {
  if (s.value_size() != s.dt_ns_size()) {
    return core::InvalidArgument(
        std::string(field) + ": dt_ns and value must have equal lengths, got " +
        std::to_string(s.dt_ns_size()) + " and " + std::to_string(s.value_size()));
  }
  return core::Status::Ok();
}

std::string Where(const char* field, int index) {
  return std::string(field) + "[" + std::to_string(index) + "]";
}

}  // namespace

// ---------------------------------------------------------------- builder

void BatchBuilder::Touch(int64_t t_ns) {
  if (!have_t0_) {
    batch_.set_t0_ns(t_ns);
    have_t0_ = true;
  }
  ++count_;
}

int64_t BatchBuilder::Delta(Series* series, int64_t t_ns) {
  Touch(t_ns);
  const int64_t base = series->started ? series->last_t_ns : batch_.t0_ns();
  series->started = true;
  series->last_t_ns = t_ns;
  return t_ns - base;
}

void BatchBuilder::Add(const core::AccelSample& s) {
  auto* series = batch_.mutable_accel_mps2();
  series->add_dt_ns(Delta(&accel_, s.t_ns));
  series->add_x(static_cast<float>(s.accel_mps2.x()));
  series->add_y(static_cast<float>(s.accel_mps2.y()));
  series->add_z(static_cast<float>(s.accel_mps2.z()));
}

void BatchBuilder::Add(const core::GyroSample& s) {
  auto* series = batch_.mutable_gyro_radps();
  series->add_dt_ns(Delta(&gyro_, s.t_ns));
  series->add_x(static_cast<float>(s.gyro_radps.x()));
  series->add_y(static_cast<float>(s.gyro_radps.y()));
  series->add_z(static_cast<float>(s.gyro_radps.z()));
}

void BatchBuilder::Add(const core::MagSample& s) {
  auto* series = s.uncalibrated ? batch_.mutable_mag_uncalibrated_ut() : batch_.mutable_mag_ut();
  series->add_dt_ns(Delta(s.uncalibrated ? &mag_uncal_ : &mag_, s.t_ns));
  series->add_x_ut(static_cast<float>(s.mag_uT.x()));
  series->add_y_ut(static_cast<float>(s.mag_uT.y()));
  series->add_z_ut(static_cast<float>(s.mag_uT.z()));
  if (s.bias_uT) {
    // Bias arrays are all-or-nothing per series: pad the samples before.
    while (series->bias_x_ut_size() < series->dt_ns_size() - 1) {
      series->add_bias_x_ut(0.0f);
      series->add_bias_y_ut(0.0f);
      series->add_bias_z_ut(0.0f);
    }
    series->add_bias_x_ut(static_cast<float>(s.bias_uT->x()));
    series->add_bias_y_ut(static_cast<float>(s.bias_uT->y()));
    series->add_bias_z_ut(static_cast<float>(s.bias_uT->z()));
  } else if (series->bias_x_ut_size() > 0) {
    series->add_bias_x_ut(0.0f);
    series->add_bias_y_ut(0.0f);
    series->add_bias_z_ut(0.0f);
  }
}

void BatchBuilder::Add(const core::LightSample& s) {
  auto* series = batch_.mutable_light_lux();
  series->add_dt_ns(Delta(&light_, s.t_ns));
  series->add_value(static_cast<float>(s.lux));
}

void BatchBuilder::Add(const core::ProximitySample& s) {
  auto* series = batch_.mutable_proximity_cm();
  series->add_dt_ns(Delta(&proximity_, s.t_ns));
  series->add_value(static_cast<float>(s.distance_cm));
}

void BatchBuilder::Add(const core::PressureSample& s) {
  auto* series = batch_.mutable_pressure_hpa();
  series->add_dt_ns(Delta(&pressure_, s.t_ns));
  series->add_value(static_cast<float>(s.pressure_hPa));
}

void BatchBuilder::Add(const core::AttitudeSample& s) {
  auto* series = batch_.mutable_attitude_deg();
  series->add_dt_ns(Delta(&attitude_, s.t_ns));
  series->add_yaw_deg(static_cast<float>(s.yaw_deg));
  series->add_pitch_deg(static_cast<float>(s.pitch_deg));
  series->add_roll_deg(static_cast<float>(s.roll_deg));
}

void BatchBuilder::Add(const core::GnssFix& s) {
  Touch(s.t_ns);
  auto* f = batch_.add_gnss();
  f->set_t_ns(s.t_ns);
  f->set_valid(s.valid);
  f->set_lat_deg(s.lat_deg);
  f->set_lon_deg(s.lon_deg);
  if (s.alt_m) f->set_alt_m(*s.alt_m);
  if (s.hdop) f->set_hdop(static_cast<float>(*s.hdop));
  if (s.accuracy_m) f->set_accuracy_m(static_cast<float>(*s.accuracy_m));
  if (s.satellites_used) f->set_satellites_used(*s.satellites_used);
  if (s.satellites_visible) f->set_satellites_visible(*s.satellites_visible);
  if (s.speed_mps) f->set_speed_mps(static_cast<float>(*s.speed_mps));
  if (s.course_deg) f->set_course_deg(static_cast<float>(*s.course_deg));
  if (s.utc_s) f->set_utc_s(*s.utc_s);
}

uint64_t BssidHash(uint64_t salt, std::string_view bssid) {
  // FNV-1a over the salt and the BSSID's hex digits, lower case, then the
  // splitmix64 finaliser to spread the bits.
  uint64_t h = 0xcbf29ce484222325ULL;
  auto mix = [&](unsigned char c) {
    h ^= c;
    h *= 0x100000001b3ULL;
  };
  for (int i = 0; i < 8; ++i) mix(static_cast<unsigned char>(salt >> (8 * i)));
  for (const char c : bssid) {
    if (std::isxdigit(static_cast<unsigned char>(c)) != 0) {
      mix(static_cast<unsigned char>(std::tolower(static_cast<unsigned char>(c))));
    }
  }
  h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ULL;
  h = (h ^ (h >> 27)) * 0x94d049bb133111ebULL;
  return h ^ (h >> 31);
}

void BatchBuilder::Add(const core::WifiScan& s) {
  Touch(s.t_ns);
  auto* scan = batch_.add_wifi();
  scan->set_t_ns(s.t_ns);
  for (const core::WifiAccessPoint& ap : s.access_points) {
    auto* a = scan->add_access_points();
    a->set_bssid_hash(ap.bssid_hash);
    a->set_rssi_dbm(static_cast<float>(ap.rssi_dbm));
    a->set_frequency_mhz(ap.frequency_mhz);
  }
}

void BatchBuilder::AddWifiReading(int64_t t_ns, std::string_view bssid, double rssi_dbm,
                                  int32_t frequency_mhz) {
  if (!have_salt_) {
    std::random_device rd;
    bssid_salt_ = (static_cast<uint64_t>(rd()) << 32) ^ rd();
    have_salt_ = true;
  }
  v1::WifiScan* scan = nullptr;
  if (batch_.wifi_size() > 0 && batch_.wifi(batch_.wifi_size() - 1).t_ns() == t_ns) {
    scan = batch_.mutable_wifi(batch_.wifi_size() - 1);
  } else {
    Touch(t_ns);
    scan = batch_.add_wifi();
    scan->set_t_ns(t_ns);
  }
  auto* a = scan->add_access_points();
  a->set_bssid_hash(BssidHash(bssid_salt_, bssid));
  a->set_rssi_dbm(static_cast<float>(rssi_dbm));
  a->set_frequency_mhz(frequency_mhz);
}

void BatchBuilder::AddNmea(int64_t t_ns, std::string sentence) {
  Touch(t_ns);
  auto* n = batch_.add_nmea();
  n->set_t_ns(t_ns);
  n->set_sentence(std::move(sentence));
}

void BatchBuilder::AddDoorText(int64_t t_ns, std::string text) {
  Touch(t_ns);
  auto* d = batch_.add_doors();
  d->set_t_ns(t_ns);
  d->set_text(std::move(text));
}

void BatchBuilder::AddDoorImage(int64_t t_ns, std::string image_bytes) {
  Touch(t_ns);
  auto* d = batch_.add_doors();
  d->set_t_ns(t_ns);
  d->set_image(std::move(image_bytes));
}

void BatchBuilder::AddAnchor(int64_t t_ns, const v1::StartFix& fix) {
  Touch(t_ns);
  auto* a = batch_.add_anchors();
  a->set_t_ns(t_ns);
  *a->mutable_fix() = fix;
}

v1::SensorBatch BatchBuilder::Take(uint64_t sequence) {
  v1::SensorBatch out;
  out.Swap(&batch_);
  out.set_sequence(sequence);
  *this = BatchBuilder();
  return out;
}

// ---------------------------------------------------------------- decoder

core::Status DecodeLimits::Validate() const {
  if (max_samples == 0) return core::InvalidArgument("max_samples must be > 0");
  if (!(max_accel_mps2 > 0) || !(max_gyro_radps > 0) || !(max_mag_uT > 0) || !(max_lux > 0)) {
    return core::InvalidArgument("sample limits must be > 0");
  }
  if (!(min_pressure_hPa > 0) || !(max_pressure_hPa > min_pressure_hPa)) {
    return core::InvalidArgument("pressure limits must satisfy 0 < min < max");
  }
  if (max_span_ns <= 0 || max_span_ns > kMaxClockNs / 4) {
    return core::InvalidArgument("max_span_ns must be in (0, 2^60]");
  }
  if (max_gap_ns <= 0 || max_gap_ns > kMaxClockNs / 4) {
    return core::InvalidArgument("max_gap_ns must be in (0, 2^60]");
  }
  return core::Status::Ok();
}

int64_t SampleTimeNs(const Sample& s) {
  return std::visit([](const auto& v) { return v.t_ns; }, s);
}

BatchDecoder::BatchDecoder(const DecodeLimits& limits) : limits_(limits) {
  std::fill(std::begin(last_t_ns_), std::end(last_t_ns_), int64_t{0});
  std::fill(std::begin(seen_), std::end(seen_), false);
}

core::Status BatchDecoder::CheckShape(const v1::SensorBatch& b) const {
  if (auto s = CheckVector3("accel_mps2", b.accel_mps2()); !s.ok()) return s;
  if (auto s = CheckVector3("gyro_radps", b.gyro_radps()); !s.ok()) return s;
  if (auto s = CheckMagnetic("mag_uT", b.mag_ut()); !s.ok()) return s;
  if (auto s = CheckMagnetic("mag_uncalibrated_uT", b.mag_uncalibrated_ut()); !s.ok()) return s;
  if (auto s = CheckScalar("light_lux", b.light_lux()); !s.ok()) return s;
  if (auto s = CheckScalar("proximity_cm", b.proximity_cm()); !s.ok()) return s;
  if (auto s = CheckScalar("pressure_hPa", b.pressure_hpa()); !s.ok()) return s;
  const auto& a = b.attitude_deg();
  const int na = a.dt_ns_size();
  if (a.yaw_deg_size() != na || a.pitch_deg_size() != na || a.roll_deg_size() != na) {
    return core::InvalidArgument(
        "attitude_deg: dt_ns, yaw_deg, pitch_deg, roll_deg must have equal lengths");
  }
  const size_t total = static_cast<size_t>(b.accel_mps2().dt_ns_size()) +
                       b.gyro_radps().dt_ns_size() + b.mag_ut().dt_ns_size() +
                       b.mag_uncalibrated_ut().dt_ns_size() + b.light_lux().dt_ns_size() +
                       b.proximity_cm().dt_ns_size() + b.pressure_hpa().dt_ns_size() + na;
  if (total > limits_.max_samples) {
    return core::InvalidArgument("batch holds " + std::to_string(total) +
                                 " series samples, limit " + std::to_string(limits_.max_samples));
  }
  if (static_cast<size_t>(b.gnss_size()) > limits_.max_gnss) {
    return core::InvalidArgument("gnss: " + std::to_string(b.gnss_size()) + " fixes, limit " +
                                 std::to_string(limits_.max_gnss));
  }
  if (static_cast<size_t>(b.nmea_size()) > limits_.max_nmea) {
    return core::InvalidArgument("nmea: " + std::to_string(b.nmea_size()) + " sentences, limit " +
                                 std::to_string(limits_.max_nmea));
  }
  for (int i = 0; i < b.nmea_size(); ++i) {
    if (b.nmea(i).sentence().size() > limits_.max_nmea_bytes) {
      return core::InvalidArgument(Where("nmea", i) +
                                   ".sentence: " + std::to_string(b.nmea(i).sentence().size()) +
                                   " bytes, limit " + std::to_string(limits_.max_nmea_bytes));
    }
  }
  if (static_cast<size_t>(b.doors_size()) > limits_.max_doors) {
    return core::InvalidArgument("doors: " + std::to_string(b.doors_size()) +
                                 " observations, limit " + std::to_string(limits_.max_doors));
  }
  if (static_cast<size_t>(b.wifi_size()) > limits_.max_wifi_scans) {
    return core::InvalidArgument("wifi: " + std::to_string(b.wifi_size()) + " scans, limit " +
                                 std::to_string(limits_.max_wifi_scans));
  }
  for (int i = 0; i < b.wifi_size(); ++i) {
    if (static_cast<size_t>(b.wifi(i).access_points_size()) > limits_.max_wifi_access_points) {
      return core::InvalidArgument(
          Where("wifi", i) + ".access_points: " + std::to_string(b.wifi(i).access_points_size()) +
          ", limit " + std::to_string(limits_.max_wifi_access_points));
    }
  }
  if (static_cast<size_t>(b.anchors_size()) > limits_.max_anchors) {
    return core::InvalidArgument("anchors: " + std::to_string(b.anchors_size()) + ", limit " +
                                 std::to_string(limits_.max_anchors));
  }
  for (int i = 0; i < b.doors_size(); ++i) {
    const auto& d = b.doors(i);
    if (d.observation_case() == v1::DoorObservation::OBSERVATION_NOT_SET) {
      return core::InvalidArgument(Where("doors", i) + ": needs text or image");
    }
    if (d.image().size() > limits_.max_image_bytes) {
      return core::InvalidArgument(Where("doors", i) +
                                   ".image: " + std::to_string(d.image().size()) +
                                   " bytes, limit " + std::to_string(limits_.max_image_bytes));
    }
    if (d.text().size() > limits_.max_door_text_bytes) {
      return core::InvalidArgument(Where("doors", i) + ".text: " + std::to_string(d.text().size()) +
                                   " bytes, limit " + std::to_string(limits_.max_door_text_bytes));
    }
  }
  return core::Status::Ok();
}

void BatchDecoder::Drop(DecodedBatch* out, std::string reason) {
  ++out->dropped;
  if (out->drop_reasons.size() < kMaxDropReasons) out->drop_reasons.push_back(std::move(reason));
}

bool BatchDecoder::AcceptTime(Stream stream, const char* field, int index, int64_t t_ns,
                              DecodedBatch* out) {
  if (seen_[stream] && t_ns < last_t_ns_[stream]) {
    Drop(out, Where(field, index) + ": t_ns " + std::to_string(t_ns) +
                  " goes back in time (previous " + std::to_string(last_t_ns_[stream]) + ")");
    return false;
  }
  seen_[stream] = true;
  last_t_ns_[stream] = t_ns;
  return true;
}

core::Status BatchDecoder::Decode(const v1::SensorBatch& b, DecodedBatch* out) {
  out->samples.clear();
  out->drop_reasons.clear();
  out->dropped = 0;
  out->batch = &b;
  if (auto s = CheckShape(b); !s.ok()) return s;

  // Span check before touching the decoder's state: every series' times.
  const int64_t t0 = b.t0_ns();
  if (t0 > kMaxClockNs || t0 < -kMaxClockNs) {
    return core::InvalidArgument("t0_ns: " + std::to_string(t0) +
                                 " is outside +-2^62 ns (the device clock, ~146 years)");
  }
  int64_t earliest = INT64_MAX;  // the batch's first sample time
  auto span_ok = [&](const google::protobuf::RepeatedField<int64_t>& dts,
                     const char* field) -> core::Status {
    // Deltas are bounded one by one so the running sum cannot overflow.
    int64_t t = t0;
    for (int i = 0; i < dts.size(); ++i) {
      const int64_t d = dts.Get(i);
      if (d > limits_.max_span_ns || d < -limits_.max_span_ns) {
        return core::InvalidArgument(Where(field, i) + ".dt_ns: " + std::to_string(d) +
                                     " exceeds the batch span limit of " +
                                     std::to_string(limits_.max_span_ns) + " ns");
      }
      t += d;
      if (t - t0 > limits_.max_span_ns || t0 - t > limits_.max_span_ns) {
        return core::InvalidArgument(Where(field, i) + ": time is more than " +
                                     std::to_string(limits_.max_span_ns) +
                                     " ns from the batch's t0_ns");
      }
      earliest = std::min(earliest, t);
    }
    return core::Status::Ok();
  };
  // Times given absolutely (GNSS, NMEA, Wi-Fi) keep to the same span.
  auto time_ok = [&](int64_t t, const char* field, int i) -> core::Status {
    if (t > t0 + limits_.max_span_ns || t < t0 - limits_.max_span_ns) {
      return core::InvalidArgument(Where(field, i) + ".t_ns: " + std::to_string(t) +
                                   " is more than " + std::to_string(limits_.max_span_ns) +
                                   " ns from the batch's t0_ns");
    }
    earliest = std::min(earliest, t);
    return core::Status::Ok();
  };
  if (auto s = span_ok(b.accel_mps2().dt_ns(), "accel_mps2"); !s.ok()) return s;
  if (auto s = span_ok(b.gyro_radps().dt_ns(), "gyro_radps"); !s.ok()) return s;
  if (auto s = span_ok(b.mag_ut().dt_ns(), "mag_uT"); !s.ok()) return s;
  if (auto s = span_ok(b.mag_uncalibrated_ut().dt_ns(), "mag_uncalibrated_uT"); !s.ok()) return s;
  if (auto s = span_ok(b.light_lux().dt_ns(), "light_lux"); !s.ok()) return s;
  if (auto s = span_ok(b.proximity_cm().dt_ns(), "proximity_cm"); !s.ok()) return s;
  if (auto s = span_ok(b.pressure_hpa().dt_ns(), "pressure_hPa"); !s.ok()) return s;
  if (auto s = span_ok(b.attitude_deg().dt_ns(), "attitude_deg"); !s.ok()) return s;
  for (int i = 0; i < b.gnss_size(); ++i) {
    if (auto s = time_ok(b.gnss(i).t_ns(), "gnss", i); !s.ok()) return s;
  }
  for (int i = 0; i < b.nmea_size(); ++i) {
    if (auto s = time_ok(b.nmea(i).t_ns(), "nmea", i); !s.ok()) return s;
  }
  for (int i = 0; i < b.wifi_size(); ++i) {
    if (auto s = time_ok(b.wifi(i).t_ns(), "wifi", i); !s.ok()) return s;
  }
  // The pause since the session's last sample.
  int64_t latest = INT64_MIN;
  for (int k = 0; k < kStreamCount; ++k) {
    if (seen_[k]) latest = std::max(latest, last_t_ns_[k]);
  }
  if (latest != INT64_MIN && earliest != INT64_MAX && earliest - latest > limits_.max_gap_ns) {
    return core::InvalidArgument(
        "t0_ns: the batch starts " +
        core::FormatNumber(static_cast<double>(earliest - latest) * 1e-9) +
        " s after the session's last sample; the longest pause is " +
        core::FormatNumber(static_cast<double>(limits_.max_gap_ns) * 1e-9) +
        " s (open a new session after a longer one)");
  }

  auto& samples = out->samples;
  // Where each stream's samples start (MergeTimeRuns), in the order pushed.
  std::array<size_t, 12> bounds{};
  size_t runs = 0;
  auto run_ends = [&] { bounds[++runs] = samples.size(); };
  samples.reserve(static_cast<size_t>(b.accel_mps2().dt_ns_size() + b.gyro_radps().dt_ns_size() +
                                      b.mag_ut().dt_ns_size() +
                                      b.mag_uncalibrated_ut().dt_ns_size() + 16));

  auto vector3 = [&](const v1::Vector3Series& s, Stream stream, int exp, double limit, auto make) {
    const char* field = StreamField(stream);
    int64_t t = t0;
    for (int i = 0; i < s.dt_ns_size(); ++i) {
      t += s.dt_ns(i);
      const float x = QuantiseSample(s.x(i), exp), y = QuantiseSample(s.y(i), exp),
                  z = QuantiseSample(s.z(i), exp);
      if (!Finite(x) || !Finite(y) || !Finite(z)) {
        Drop(out, Where(field, i) + ": value is not finite");
        continue;
      }
      const double norm = std::sqrt(double(x) * x + double(y) * y + double(z) * z);
      if (norm > limit) {
        Drop(out, Where(field, i) + ": magnitude " + core::FormatNumber(norm) +
                      " exceeds the limit " + core::FormatNumber(limit));
        continue;
      }
      if (!AcceptTime(stream, field, i, t, out)) continue;
      samples.push_back(make(t, Eigen::Vector3d(x, y, z)));
    }
  };
  vector3(b.accel_mps2(), kAccel, kAccelStepExp, limits_.max_accel_mps2,
          [](int64_t t, const Eigen::Vector3d& v) {
            return Sample(core::AccelSample{t, v});
          });
  run_ends();
  vector3(b.gyro_radps(), kGyro, kGyroStepExp, limits_.max_gyro_radps,
          [](int64_t t, const Eigen::Vector3d& v) {
            return Sample(core::GyroSample{t, v});
          });
  run_ends();

  auto magnetic = [&](const v1::MagneticSeries& s, Stream stream, bool uncalibrated) {
    const char* field = StreamField(stream);
    const bool with_bias = s.bias_x_ut_size() > 0;
    int64_t t = t0;
    for (int i = 0; i < s.dt_ns_size(); ++i) {
      t += s.dt_ns(i);
      const float x = QuantiseSample(s.x_ut(i), kMagStepExp),
                  y = QuantiseSample(s.y_ut(i), kMagStepExp),
                  z = QuantiseSample(s.z_ut(i), kMagStepExp);
      if (!Finite(x) || !Finite(y) || !Finite(z)) {
        Drop(out, Where(field, i) + ": value is not finite");
        continue;
      }
      const double norm = std::sqrt(double(x) * x + double(y) * y + double(z) * z);
      if (norm > limits_.max_mag_uT) {
        Drop(out, Where(field, i) + ": magnitude " + core::FormatNumber(norm) +
                      " uT exceeds the limit " + core::FormatNumber(limits_.max_mag_uT));
        continue;
      }
      core::MagSample m;
      m.t_ns = t;
      m.mag_uT = Eigen::Vector3d(x, y, z);
      m.uncalibrated = uncalibrated;
      if (with_bias) {
        const float bx = QuantiseSample(s.bias_x_ut(i), kMagStepExp),
                    by = QuantiseSample(s.bias_y_ut(i), kMagStepExp),
                    bz = QuantiseSample(s.bias_z_ut(i), kMagStepExp);
        if (!Finite(bx) || !Finite(by) || !Finite(bz)) {
          Drop(out, Where(field, i) + ": bias is not finite");
          continue;
        }
        m.bias_uT = Eigen::Vector3d(bx, by, bz);
      }
      if (!AcceptTime(stream, field, i, t, out)) continue;
      samples.push_back(m);
    }
  };
  magnetic(b.mag_ut(), kMag, false);
  run_ends();
  magnetic(b.mag_uncalibrated_ut(), kMagUncal, true);
  run_ends();

  auto scalar = [&](const v1::ScalarSeries& s, Stream stream, int exp, double lo, double hi,
                    auto make) {
    const char* field = StreamField(stream);
    int64_t t = t0;
    for (int i = 0; i < s.dt_ns_size(); ++i) {
      t += s.dt_ns(i);
      const float v = QuantiseSample(s.value(i), exp);
      if (!Finite(v)) {
        Drop(out, Where(field, i) + ": value is not finite");
        continue;
      }
      if (v < lo || v > hi) {
        Drop(out, Where(field, i) + ": value " + core::FormatNumber(v) + " outside [" +
                      core::FormatNumber(lo) + ", " + core::FormatNumber(hi) + "]");
        continue;
      }
      if (!AcceptTime(stream, field, i, t, out)) continue;
      samples.push_back(make(t, static_cast<double>(v)));
    }
  };
  scalar(b.light_lux(), kLight, kLightStepExp, 0.0, limits_.max_lux, [](int64_t t, double v) {
    return Sample(core::LightSample{t, v});
  });
  run_ends();
  scalar(b.proximity_cm(), kProximity, kProximityStepExp, 0.0, 1e4, [](int64_t t, double v) {
    return Sample(core::ProximitySample{t, v});
  });
  run_ends();
  scalar(b.pressure_hpa(), kPressure, kPressureStepExp, limits_.min_pressure_hPa,
         limits_.max_pressure_hPa, [](int64_t t, double v) {
           return Sample(core::PressureSample{t, v});
         });
  run_ends();

  {
    const auto& a = b.attitude_deg();
    int64_t t = t0;
    for (int i = 0; i < a.dt_ns_size(); ++i) {
      t += a.dt_ns(i);
      const float yaw = QuantiseSample(a.yaw_deg(i), kAttitudeStepExp),
                  pitch = QuantiseSample(a.pitch_deg(i), kAttitudeStepExp),
                  roll = QuantiseSample(a.roll_deg(i), kAttitudeStepExp);
      if (!Finite(yaw) || !Finite(pitch) || !Finite(roll) || std::abs(yaw) > 720 ||
          std::abs(pitch) > 720 || std::abs(roll) > 720) {
        Drop(out, Where("attitude_deg", i) + ": angles must be finite and within +-720 deg");
        continue;
      }
      if (!AcceptTime(kAttitude, "attitude_deg", i, t, out)) continue;
      samples.push_back(core::AttitudeSample{t, yaw, pitch, roll});
    }
  }
  run_ends();

  for (int i = 0; i < b.gnss_size(); ++i) {
    const auto& f = b.gnss(i);
    core::GnssFix g;
    g.t_ns = f.t_ns();
    g.valid = f.valid();
    g.lat_deg = f.lat_deg();
    g.lon_deg = f.lon_deg();
    std::string problem;
    // An invalid fix's position is passed on as sent (the receiver's last
    // one, or zeros), but never a NaN or an infinity.
    if (!std::isfinite(g.lat_deg) || (f.valid() && std::abs(g.lat_deg) > 90)) {
      problem = "lat_deg " + core::FormatNumber(g.lat_deg) + " outside [-90, 90]";
    } else if (!std::isfinite(g.lon_deg) || (f.valid() && std::abs(g.lon_deg) > 180)) {
      problem = "lon_deg " + core::FormatNumber(g.lon_deg) + " outside [-180, 180]";
    }
    if (problem.empty() && f.has_alt_m()) {
      if (!std::isfinite(f.alt_m()) || std::abs(f.alt_m()) > 1e5) {
        problem = "alt_m " + core::FormatNumber(f.alt_m()) + " outside [-100000, 100000]";
      } else {
        g.alt_m = f.alt_m();
      }
    }
    if (problem.empty() && f.has_hdop()) {
      if (!Finite(f.hdop()) || f.hdop() < 0 || f.hdop() > 100) {
        problem = "hdop " + core::FormatNumber(f.hdop()) + " outside [0, 100]";
      } else {
        g.hdop = f.hdop();
      }
    }
    if (problem.empty() && f.has_accuracy_m()) {
      if (!Finite(f.accuracy_m()) || f.accuracy_m() < 0 || f.accuracy_m() > 1e5) {
        problem = "accuracy_m " + core::FormatNumber(f.accuracy_m()) + " outside [0, 100000]";
      } else {
        g.accuracy_m = f.accuracy_m();
      }
    }
    if (problem.empty() && f.has_satellites_used()) {
      if (f.satellites_used() < 0 || f.satellites_used() > 1000) {
        problem = "satellites_used " + std::to_string(f.satellites_used()) + " outside [0, 1000]";
      } else {
        g.satellites_used = f.satellites_used();
      }
    }
    if (problem.empty() && f.has_satellites_visible()) {
      if (f.satellites_visible() < 0 || f.satellites_visible() > 1000) {
        problem =
            "satellites_visible " + std::to_string(f.satellites_visible()) + " outside [0, 1000]";
      } else {
        g.satellites_visible = f.satellites_visible();
      }
    }
    if (problem.empty() && f.has_speed_mps()) {
      if (!Finite(f.speed_mps()) || f.speed_mps() < 0 || f.speed_mps() > 1000) {
        problem = "speed_mps " + core::FormatNumber(f.speed_mps()) + " outside [0, 1000]";
      } else {
        g.speed_mps = f.speed_mps();
      }
    }
    if (problem.empty() && f.has_course_deg()) {
      if (!Finite(f.course_deg()) || f.course_deg() < -360 || f.course_deg() > 720) {
        problem = "course_deg " + core::FormatNumber(f.course_deg()) + " outside [-360, 720]";
      } else {
        g.course_deg = f.course_deg();
      }
    }
    if (problem.empty() && f.has_utc_s()) {
      if (!std::isfinite(f.utc_s()) || f.utc_s() < 0 || f.utc_s() > 1e10) {
        problem = "utc_s " + core::FormatNumber(f.utc_s()) + " outside [0, 1e10]";
      } else {
        g.utc_s = f.utc_s();
      }
    }
    if (!problem.empty()) {
      Drop(out, Where("gnss", i) + ": " + problem);
      continue;
    }
    if (!AcceptTime(kGnss, "gnss", i, g.t_ns, out)) continue;
    samples.push_back(g);
  }
  run_ends();

  for (int i = 0; i < b.nmea_size(); ++i) {
    const auto& n = b.nmea(i);
    if (!AcceptTime(kNmea, "nmea", i, n.t_ns(), out)) continue;
    std::string_view line = n.sentence();
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
    auto sentence = core::nmea::ParseSentence(line);
    if (!sentence.ok()) {
      if (sentence.status().code() != core::StatusCode::kNotFound) {
        Drop(out, Where("nmea", i) + ": " + sentence.status().message());
      }
      continue;
    }
    auto epoch = nmea_.Add(*sentence, n.t_ns());
    // Phones that send their own fixes and the receiver's NMEA describe the
    // same epochs twice: the fixes win, NMEA is decoded (and checked) only.
    if (epoch && !seen_[kGnss]) samples.push_back(epoch->fix);
  }
  run_ends();

  for (int i = 0; i < b.wifi_size(); ++i) {
    const auto& w = b.wifi(i);
    std::string problem;
    core::WifiScan scan;
    scan.t_ns = w.t_ns();
    scan.access_points.reserve(static_cast<size_t>(w.access_points_size()));
    for (int k = 0; k < w.access_points_size() && problem.empty(); ++k) {
      const auto& a = w.access_points(k);
      if (!Finite(a.rssi_dbm()) || a.rssi_dbm() < -150 || a.rssi_dbm() > 20) {
        problem = ".access_points[" + std::to_string(k) + "].rssi_dBm " +
                  core::FormatNumber(a.rssi_dbm()) + " outside [-150, 20]";
      } else if (a.frequency_mhz() < 0 || a.frequency_mhz() > 100'000) {
        problem = ".access_points[" + std::to_string(k) + "].frequency_MHz " +
                  std::to_string(a.frequency_mhz()) + " outside [0, 100000]";
      } else {
        scan.access_points.push_back({a.bssid_hash(), a.rssi_dbm(), a.frequency_mhz()});
      }
    }
    if (!problem.empty()) {
      Drop(out, Where("wifi", i) + problem);
      continue;
    }
    if (!AcceptTime(kWifi, "wifi", i, scan.t_ns, out)) continue;
    samples.push_back(std::move(scan));
  }

  run_ends();
  MergeTimeRuns(&samples, std::span<const size_t>(bounds.data(), runs + 1), &out->merge_scratch);
  return core::Status::Ok();
}

void MergeTimeRuns(std::vector<Sample>* samples, std::span<const size_t> bounds,
                   std::vector<Sample>* scratch) {
  auto& all = *samples;
  // The runs with samples: where each is and its next sample's time.
  struct Run {
    size_t next, end;
    int64_t t_ns;
  };
  std::array<Run, 16> open{};
  size_t n_open = 0;
  bool in_order = bounds.size() <= open.size() + 1;
  for (size_t k = 0; in_order && k + 1 < bounds.size(); ++k) {
    const size_t begin = bounds[k], end = bounds[k + 1];
    if (begin == end) continue;
    int64_t last = SampleTimeNs(all[begin]);
    for (size_t i = begin + 1; i < end && in_order; ++i) {
      const int64_t t = SampleTimeNs(all[i]);
      in_order = t >= last;
      last = t;
    }
    open[n_open++] = {begin, end, SampleTimeNs(all[begin])};
  }
  if (!in_order) {
    std::stable_sort(all.begin(), all.end(), [](const Sample& a, const Sample& b) {
      return SampleTimeNs(a) < SampleTimeNs(b);
    });
    return;
  }
  if (n_open <= 1) return;  // one run: in order already
  scratch->clear();
  scratch->reserve(all.size());
  while (n_open > 1) {
    // The earliest next sample; on a tie the earlier run's (strict <).
    size_t best = 0;
    for (size_t k = 1; k < n_open; ++k) {
      if (open[k].t_ns < open[best].t_ns) best = k;
    }
    Run& r = open[best];
    scratch->push_back(std::move(all[r.next]));
    if (++r.next < r.end) {
      r.t_ns = SampleTimeNs(all[r.next]);
    } else {
      for (size_t k = best; k + 1 < n_open; ++k) open[k] = open[k + 1];
      --n_open;
    }
  }
  for (size_t i = open[0].next; i < open[0].end; ++i) scratch->push_back(std::move(all[i]));
  all.swap(*scratch);
  scratch->clear();
}

std::optional<core::GnssFix> BatchDecoder::FlushNmea(int64_t t_ns) {
  auto epoch = nmea_.Flush();
  if (!epoch || seen_[kGnss]) return std::nullopt;
  core::GnssFix fix = epoch->fix;
  fix.t_ns = std::max(fix.t_ns, t_ns);
  return fix;
}

}  // namespace seamnav::wire
