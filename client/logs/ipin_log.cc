#include "client/logs/ipin_log.h"

#include <charconv>
#include <cmath>
#include <cstring>

namespace seamnav::logs {
namespace {

// Splits on ';' into at most N fields in one pass, without allocating.
template <size_t N>
size_t Split(std::string_view line, std::string_view (&fields)[N]) {
  size_t n = 0;
  const char* p = line.data();
  const char* end = p + line.size();
  const char* start = p;
  for (; p != end && n + 1 < N; ++p) {
    if (*p == ';') {
      fields[n++] = std::string_view(start, static_cast<size_t>(p - start));
      start = p + 1;
    }
  }
  fields[n++] = std::string_view(start, static_cast<size_t>(end - start));
  return n;
}

// Decimal numbers as loggers write them ("-1.01514", "976.2273"): digits with
// an optional sign and point are assembled exactly in an integer and divided
// once by an exact power of ten, which rounds correctly (so the result equals
// from_chars'). Anything else (exponents, long mantissas) goes to from_chars.
bool ParseDouble(std::string_view s, double* out) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  if (s.empty()) return false;
  static constexpr double kPow10[] = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};
  size_t i = 0;
  const bool negative = s[0] == '-';
  if (s[0] == '-' || s[0] == '+') i = 1;
  uint64_t mantissa = 0;
  int digits = 0, frac_digits = 0;
  bool point = false, simple = i < s.size();
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (c >= '0' && c <= '9') {
      mantissa = mantissa * 10 + static_cast<uint64_t>(c - '0');
      ++digits;
      frac_digits += point;
    } else if (c == '.' && !point) {
      point = true;
    } else {
      simple = false;
      break;
    }
  }
  if (simple && digits > 0 && digits <= 15 && frac_digits < 16) {
    const double v = static_cast<double>(mantissa) / kPow10[frac_digits];
    *out = negative ? -v : v;
    return true;
  }
  const char* first = s.data() + (s[0] == '+' ? 1 : 0);
  const auto r = std::from_chars(first, s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
}

}  // namespace

int64_t IpinReader::Clock::ToNs(double app_s, double sensor_s) {
  if (!set) {
    set = true;
    app0_s = app_s;
    sensor0_s = sensor_s;
  }
  return static_cast<int64_t>(std::llround((app0_s + (sensor_s - sensor0_s)) * 1e9));
}

core::StatusOr<IpinReader> IpinReader::Open(const std::filesystem::path& path,
                                            const IpinReaderOptions& options) {
  IpinReader r;
  r.lines_ = LineReader::Open(path);
  if (r.lines_ == nullptr) return core::NotFound("cannot open log file " + path.string());
  r.options_ = options;
  return r;
}

core::StatusOr<bool> IpinReader::Next(LogRecord* out) {
  std::string_view line;
  while (lines_->Next(&line)) {
    ++stats_.lines;
    auto parsed = ParseLine(line, out);
    if (!parsed.ok()) {
      ++stats_.malformed_lines;
      const std::string msg =
          "line " + std::to_string(stats_.lines) + ": " + parsed.status().message();
      if (options_.strict) return core::InvalidArgument(msg);
      if (warnings_.size() < options_.max_warnings) warnings_.push_back({stats_.lines, msg});
      continue;
    }
    if (*parsed) {
      ++stats_.records;
      return true;
    }
  }
  if (lines_->error()) return core::Status(core::StatusCode::kDataLoss, "read error");
  return false;
}

core::StatusOr<bool> IpinReader::ParseLine(std::string_view line, LogRecord* out) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.remove_suffix(1);
  if (line.empty()) return false;
  if (line.front() == '%') {
    ++stats_.comments;
    return false;
  }
  std::string_view f[16];
  const size_t n = Split(line, f);
  const std::string_view type = f[0];
  auto need = [&](size_t count, const char* layout) -> core::Status {
    if (n < count) {
      return core::InvalidArgument(std::string(type) + " needs " + std::to_string(count) +
                                   " fields (" + layout + "), got " + std::to_string(n));
    }
    return core::Status::Ok();
  };
  auto num = [&](size_t i, const char* name, double* v) -> core::Status {
    if (!ParseDouble(f[i], v)) {
      return core::InvalidArgument(std::string(type) + " field " + std::to_string(i) + " (" + name +
                                   ") is not a finite number: '" + std::string(f[i]) + "'");
    }
    return core::Status::Ok();
  };
#define SEAMNAV_TRY(expr)                              \
  do {                                                 \
    if (core::Status s_ = (expr); !s_.ok()) return s_; \
  } while (0)

  double app = 0, sensor = 0;
  if (type == "ACCE" || type == "GYRO" || type == "MAGN") {
    SEAMNAV_TRY(need(6, "App;Sensor;X;Y;Z"));
    double x, y, z;
    SEAMNAV_TRY(num(1, "AppTimestamp", &app));
    SEAMNAV_TRY(num(2, "SensorTimestamp", &sensor));
    SEAMNAV_TRY(num(3, "X", &x));
    SEAMNAV_TRY(num(4, "Y", &y));
    SEAMNAV_TRY(num(5, "Z", &z));
    if (type == "ACCE") {
      *out = core::AccelSample{accel_clock_.ToNs(app, sensor), {x, y, z}};
    } else if (type == "GYRO") {
      *out = core::GyroSample{gyro_clock_.ToNs(app, sensor), {x, y, z}};
    } else {
      *out = core::MagSample{mag_clock_.ToNs(app, sensor), {x, y, z}, std::nullopt};
    }
    return true;
  }
  if (type == "PRES" || type == "LIGH" || type == "PROX") {
    SEAMNAV_TRY(need(4, "App;Sensor;Value"));
    double v;
    SEAMNAV_TRY(num(1, "AppTimestamp", &app));
    SEAMNAV_TRY(num(2, "SensorTimestamp", &sensor));
    SEAMNAV_TRY(num(3, "value", &v));
    if (type == "PRES") {
      *out = core::PressureSample{pressure_clock_.ToNs(app, sensor), v};
    } else if (type == "LIGH") {
      *out = core::LightSample{light_clock_.ToNs(app, sensor), v};
    } else {
      *out = core::ProximitySample{prox_clock_.ToNs(app, sensor), v};
    }
    return true;
  }
  if (type == "AHRS") {
    SEAMNAV_TRY(need(6, "App;Sensor;PitchX;RollY;YawZ"));
    double pitch, roll, yaw;
    SEAMNAV_TRY(num(1, "AppTimestamp", &app));
    SEAMNAV_TRY(num(2, "SensorTimestamp", &sensor));
    SEAMNAV_TRY(num(3, "PitchX", &pitch));
    SEAMNAV_TRY(num(4, "RollY", &roll));
    SEAMNAV_TRY(num(5, "YawZ", &yaw));
    // GetSensorData's YawZ is the rotation about the vertical, counter-clockwise
    // positive, from magnetic north (Android's azimuth negated; checked against
    // the tilt-compensated MAGN heading of the same logs): the top edge's
    // heading is its negation.
    *out = core::AttitudeSample{ahrs_clock_.ToNs(app, sensor), -yaw, pitch, roll};
    return true;
  }
  if (type == "GNSS") {
    SEAMNAV_TRY(need(11, "App;Sensor;Lat;Lon;Alt;Bearing;Accuracy;Speed;SatInView;SatInUse"));
    double utc, lat, lon, alt, bearing, acc, speed, in_view, in_use;
    SEAMNAV_TRY(num(1, "AppTimestamp", &app));
    SEAMNAV_TRY(num(2, "SensorTimestamp", &utc));
    SEAMNAV_TRY(num(3, "Latitude", &lat));
    SEAMNAV_TRY(num(4, "Longitude", &lon));
    SEAMNAV_TRY(num(5, "Altitude", &alt));
    SEAMNAV_TRY(num(6, "Bearing", &bearing));
    SEAMNAV_TRY(num(7, "Accuracy", &acc));
    SEAMNAV_TRY(num(8, "Speed", &speed));
    SEAMNAV_TRY(num(9, "SatInView", &in_view));
    SEAMNAV_TRY(num(10, "SatInUse", &in_use));
    if (std::abs(lat) > 90 || std::abs(lon) > 180) {
      return core::InvalidArgument("GNSS latitude/longitude out of range: " + std::string(f[3]) +
                                   ", " + std::string(f[4]));
    }
    // The counts become int: a value outside int's range would not convert.
    if (!(in_view >= 0 && in_view <= 1000 && in_use >= 0 && in_use <= 1000)) {
      return core::InvalidArgument("GNSS satellite counts out of [0, 1000]: " + std::string(f[9]) +
                                   ", " + std::string(f[10]));
    }
    if (utc <= last_fix_utc_s_) {
      ++stats_.gnss_duplicates;
      return false;
    }
    last_fix_utc_s_ = utc;
    core::GnssFix fix;
    fix.t_ns = static_cast<int64_t>(std::llround(app * 1e9));
    fix.valid = true;
    fix.lat_deg = lat;
    fix.lon_deg = lon;
    fix.alt_m = alt;
    fix.accuracy_m = acc;
    fix.speed_mps = speed;
    fix.course_deg = bearing;
    fix.satellites_visible = static_cast<int>(in_view);
    fix.satellites_used = static_cast<int>(in_use);
    fix.utc_s = utc;
    *out = fix;
    return true;
  }
  if (type == "WIFI") {
    SEAMNAV_TRY(need(7, "AppTimestamp;SensorTimeStamp;Name_SSID;MAC_BSSID;Frequency;RSS"));
    double freq, rss;
    SEAMNAV_TRY(num(1, "AppTimestamp", &app));
    SEAMNAV_TRY(num(5, "Frequency", &freq));
    SEAMNAV_TRY(num(6, "RSS", &rss));
    if (f[4].empty()) return core::InvalidArgument("WIFI field 4 (MAC_BSSID) is empty");
    *out = WifiReading{static_cast<int64_t>(std::llround(app * 1e9)), std::string(f[4]),
                       static_cast<int32_t>(std::lround(freq)), rss};
    return true;
  }
  if (type == "POSI") {
    SEAMNAV_TRY(need(6, "Timestamp;Counter;Latitude;Longitude;Floor;Building"));
    double lat, lon, floor, building = 0;
    SEAMNAV_TRY(num(1, "Timestamp", &app));
    SEAMNAV_TRY(num(3, "Latitude", &lat));
    SEAMNAV_TRY(num(4, "Longitude", &lon));
    SEAMNAV_TRY(num(5, "Floor", &floor));
    if (n > 6 && !f[6].empty()) SEAMNAV_TRY(num(6, "Building", &building));
    // Both become int: a value outside int's range would not convert.
    if (std::abs(floor) > 1000 || std::abs(building) > 1e9) {
      return core::InvalidArgument("POSI floor/building out of range: " + std::string(f[5]) + ", " +
                                   std::string(n > 6 ? f[6] : ""));
    }
    *out = TruthPoint{static_cast<int64_t>(std::llround(app * 1e9)), lat, lon,
                      static_cast<int>(floor), static_cast<int>(building)};
    return true;
  }
#undef SEAMNAV_TRY
  ++stats_.unknown_lines;
  return false;
}

core::Status ReadIpinFile(const std::filesystem::path& path,
                          const std::function<void(const LogRecord&)>& on_record,
                          IpinReadStats* stats, std::vector<LogWarning>* warnings,
                          const IpinReaderOptions& options) {
  auto reader = IpinReader::Open(path, options);
  if (!reader.ok()) return reader.status();
  LogRecord rec;
  while (true) {
    auto more = reader->Next(&rec);
    if (!more.ok()) return more.status();
    if (!*more) break;
    on_record(rec);
  }
  if (stats != nullptr) *stats = reader->stats();
  if (warnings != nullptr) *warnings = reader->warnings();
  return core::Status::Ok();
}

}  // namespace seamnav::logs
