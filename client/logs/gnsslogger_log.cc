#include "client/logs/gnsslogger_log.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>

namespace seamnav::logs {
namespace {

using Kind = GnssLoggerKind;

constexpr const char* kKindNames[kGnssLoggerKindCount] = {
    "Fix",  "NMEA", "UncalAccel", "Accel", "UncalGyro",      "Gyro", "UncalMag",
    "Mag",  "Raw",  "Status",     "Nav",   "OrientationDeg", "Agc",  "GnssAntennaInfo",
    "other"};

// Field roles of the parsed kinds (indices into Layout::column).
enum SensorField { kUtcMs, kSensorElapsedNs, kX, kY, kZ, kBiasX, kBiasY, kBiasZ, kSensorFields };
// OrientationDeg: the sensor lines' two times (kUtcMs, kSensorElapsedNs), then
// the angles.
enum OrientationField { kYaw = kSensorElapsedNs + 1, kPitch, kRoll, kOrientationFields };
enum FixField {
  kProvider,
  kLat,
  kLon,
  kAlt,
  kSpeed,
  kAccuracy,
  kBearing,
  kUnixMs,
  kFixElapsedNs,
  kMock,
  kFixFields
};

// The newest layouts (GnssLogger v3.0.6.4 headers).
constexpr const char* kDefaultHeaders[] = {
    "Fix,Provider,LatitudeDegrees,LongitudeDegrees,AltitudeMeters,SpeedMps,AccuracyMeters,"
    "BearingDegrees,UnixTimeMillis,SpeedAccuracyMps,BearingAccuracyDegrees,elapsedRealtimeNanos,"
    "VerticalAccuracyMeters,MockLocation,NumberOfUsedSignals,VerticalSpeedAccuracyMps,SolutionType",
    "UncalAccel,utcTimeMillis,elapsedRealtimeNanos,UncalAccelXMps2,UncalAccelYMps2,"
    "UncalAccelZMps2,BiasXMps2,BiasYMps2,BiasZMps2",
    "Accel,utcTimeMillis,elapsedRealtimeNanos,AccelXMps2,AccelYMps2,AccelZMps2",
    "UncalGyro,utcTimeMillis,elapsedRealtimeNanos,UncalGyroXRadPerSec,UncalGyroYRadPerSec,"
    "UncalGyroZRadPerSec,DriftXRadPerSec,DriftYRadPerSec,DriftZRadPerSec",
    "Gyro,utcTimeMillis,elapsedRealtimeNanos,GyroXRadPerSec,GyroYRadPerSec,GyroZRadPerSec",
    "UncalMag,utcTimeMillis,elapsedRealtimeNanos,UncalMagXMicroT,UncalMagYMicroT,UncalMagZMicroT,"
    "BiasXMicroT,BiasYMicroT,BiasZMicroT",
    "Mag,utcTimeMillis,elapsedRealtimeNanos,MagXMicroT,MagYMicroT,MagZMicroT",
    "OrientationDeg,utcTimeMillis,elapsedRealtimeNanos,yawDeg,rollDeg,pitchDeg",
};

bool IsSensor(Kind k) { return k >= Kind::kUncalAccel && k <= Kind::kMag; }
// Lines with utcTimeMillis and elapsedRealtimeNanos (the UTC offset).
bool HasSensorClock(Kind k) { return IsSensor(k) || k == Kind::kOrientationDeg; }
bool HasLayout(Kind k) { return k == Kind::kFix || HasSensorClock(k); }

Kind KindOf(std::string_view name) {
  for (size_t i = 0; i < kGnssLoggerKindCount - 1; ++i) {
    if (name == kKindNames[i]) return static_cast<Kind>(i);
  }
  return Kind::kOther;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.remove_suffix(1);
  return s;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'A' && x <= 'Z') x = static_cast<char>(x - 'A' + 'a');
    if (y >= 'A' && y <= 'Z') y = static_cast<char>(y - 'A' + 'a');
    if (x != y) return false;
  }
  return true;
}

void Split(std::string_view line, std::vector<std::string_view>* out) {
  out->clear();
  size_t start = 0;
  while (true) {
    const size_t c = line.find(',', start);
    if (c == std::string_view::npos) {
      out->push_back(line.substr(start));
      return;
    }
    out->push_back(line.substr(start, c - start));
    start = c + 1;
  }
}

// Loggers write Java's float/double text: "9.886545", "0.", "-6.7132956E-4".
bool ParseDouble(std::string_view s, double* v) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*v);
}

// Integer times (ns since boot exceed a double's exact range after ~104 days
// of uptime); a decimal or exponent form is accepted and rounded.
bool ParseInt64(std::string_view s, int64_t* v) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  if (r.ec == std::errc() && r.ptr == s.data() + s.size()) return true;
  double d;
  if (!ParseDouble(s, &d) || std::abs(d) >= 9.2e18) return false;
  *v = static_cast<int64_t>(std::llround(d));
  return true;
}

// Milliseconds since the Unix epoch as int64 ns; false beyond year ~2262.
bool MillisToNs(int64_t ms, int64_t* ns) {
  if (ms < 0 || ms > 9'000'000'000'000) return false;
  *ns = ms * 1'000'000;
  return true;
}

struct SensorNames {
  const char* value_prefix;
  const char* bias_prefix;  // nullptr: no bias columns
  const char* unit;
};

SensorNames NamesOf(Kind k) {
  switch (k) {
    case Kind::kUncalAccel:
      return {"UncalAccel", "Bias", "Mps2"};
    case Kind::kAccel:
      return {"Accel", nullptr, "Mps2"};
    case Kind::kUncalGyro:
      return {"UncalGyro", "Drift", "RadPerSec"};
    case Kind::kGyro:
      return {"Gyro", nullptr, "RadPerSec"};
    case Kind::kUncalMag:
      return {"UncalMag", "Bias", "MicroT"};
    default:
      return {"Mag", nullptr, "MicroT"};
  }
}

// Candidate column names of each field role, and whether it is required.
struct FieldSpec {
  std::vector<std::string> names;
  bool required = false;
};

std::vector<FieldSpec> SpecsOf(Kind k) {
  if (k == Kind::kFix) {
    std::vector<FieldSpec> s(kFixFields);
    s[kProvider] = {{"Provider"}, true};
    s[kLat] = {{"LatitudeDegrees", "Latitude"}, true};
    s[kLon] = {{"LongitudeDegrees", "Longitude"}, true};
    s[kAlt] = {{"AltitudeMeters", "Altitude"}, false};
    s[kSpeed] = {{"SpeedMps", "Speed"}, false};
    s[kAccuracy] = {{"AccuracyMeters", "Accuracy"}, false};
    s[kBearing] = {{"BearingDegrees", "Bearing"}, false};
    s[kUnixMs] = {{"UnixTimeMillis", "(UTC)TimeInMs", "UtcTimeMillis"}, false};
    s[kFixElapsedNs] = {{"elapsedRealtimeNanos"}, false};
    s[kMock] = {{"MockLocation"}, false};
    return s;
  }
  if (k == Kind::kOrientationDeg) {
    std::vector<FieldSpec> s(kOrientationFields);
    s[kUtcMs] = {{"utcTimeMillis"}, false};
    s[kSensorElapsedNs] = {{"elapsedRealtimeNanos"}, true};
    s[kYaw] = {{"yawDeg"}, true};
    s[kPitch] = {{"pitchDeg"}, true};
    s[kRoll] = {{"rollDeg"}, true};
    return s;
  }
  const SensorNames n = NamesOf(k);
  std::vector<FieldSpec> s(kSensorFields);
  s[kUtcMs] = {{"utcTimeMillis"}, false};
  s[kSensorElapsedNs] = {{"elapsedRealtimeNanos"}, true};
  const char* axes = "XYZ";
  for (int a = 0; a < 3; ++a) {
    s[kX + a] = {{std::string(n.value_prefix) + axes[a] + n.unit}, true};
    if (n.bias_prefix != nullptr) {
      s[kBiasX + a] = {{std::string(n.bias_prefix) + axes[a] + n.unit}, false};
    }
  }
  return s;
}

}  // namespace

const char* GnssLoggerKindName(GnssLoggerKind kind) {
  return kKindNames[static_cast<size_t>(kind)];
}

GnssLoggerReader::GnssLoggerReader() = default;
GnssLoggerReader::GnssLoggerReader(GnssLoggerReader&&) noexcept = default;
GnssLoggerReader& GnssLoggerReader::operator=(GnssLoggerReader&&) noexcept = default;
GnssLoggerReader::~GnssLoggerReader() = default;

GnssLoggerReader::Layout GnssLoggerReader::MakeLayout(GnssLoggerKind kind,
                                                      const std::vector<std::string_view>& names) {
  Layout l;
  for (const auto& n : names) l.names.emplace_back(Trim(n));
  const std::vector<FieldSpec> specs = SpecsOf(kind);
  l.column.assign(specs.size(), -1);
  for (size_t f = 0; f < specs.size(); ++f) {
    for (size_t c = 1; c < l.names.size() && l.column[f] < 0; ++c) {
      for (const auto& candidate : specs[f].names) {
        if (EqualsIgnoreCase(l.names[c], candidate)) {
          l.column[f] = static_cast<int>(c);
          break;
        }
      }
    }
    if (specs[f].required && l.column[f] < 0 && l.usable) {
      l.usable = false;
      l.problem = "no " + specs[f].names.front() + " column";
    }
  }
  if (kind == Kind::kFix && l.usable && l.column[kUnixMs] < 0 && l.column[kFixElapsedNs] < 0) {
    l.usable = false;
    l.problem = "neither a UnixTimeMillis nor an elapsedRealtimeNanos column";
  }
  return l;
}

GnssLoggerReader::Layouts GnssLoggerReader::DefaultLayouts() {
  static const Layouts defaults = [] {
    Layouts l;
    std::vector<std::string_view> names;
    for (const char* header : kDefaultHeaders) {
      Split(header, &names);
      const Kind k = KindOf(names.front());
      l[static_cast<size_t>(k)] = MakeLayout(k, names);
    }
    return l;
  }();
  return defaults;
}

core::StatusOr<GnssLoggerReader> GnssLoggerReader::Open(const std::filesystem::path& path,
                                                        const GnssLoggerReaderOptions& options) {
  GnssLoggerReader r;
  r.path_ = path;
  r.options_ = options;
  r.lines_ = LineReader::Open(path, /*strip_bom=*/true);
  if (r.lines_ == nullptr) return core::NotFound("cannot open log file " + path.string());
  r.Scan();
  r.layouts_ = DefaultLayouts();
  r.fields_.reserve(40);
  return r;
}

bool GnssLoggerReader::ParseComment(std::string_view line, Layouts* layouts, int64_t line_number) {
  while (!line.empty() && (line.front() == '#' || line.front() == ' ' || line.front() == '\t'))
    line.remove_prefix(1);
  line = Trim(line);
  if (line.substr(0, 8) == "Version:") {
    // "Version: v3.0.6.4 Platform: 14 Manufacturer: ..." (or "Not Available").
    std::string_view v = line.substr(8);
    streams_.version = std::string(Trim(v.substr(0, v.find(" Platform:"))));
    return false;
  }
  const size_t comma = line.find(',');
  if (comma == std::string_view::npos) return false;
  const Kind kind = KindOf(Trim(line.substr(0, comma)));
  if (!HasLayout(kind)) return false;
  std::vector<std::string_view> names;
  Split(line, &names);
  Layout& l = (*layouts)[static_cast<size_t>(kind)];
  l = MakeLayout(kind, names);
  if (!l.usable && line_number > 0) {
    Warn(line_number, "line " + std::to_string(line_number) + ": " + GnssLoggerKindName(kind) +
                          " header has " + l.problem + "; its lines are skipped");
  }
  return true;
}

void GnssLoggerReader::Scan() {
  auto scan = LineReader::Open(path_, /*strip_bom=*/true);
  if (scan == nullptr) return;
  Layouts layouts = DefaultLayouts();
  bool uncal[3] = {false, false, false};
  std::string_view line;
  while (scan->Next(&line)) {
    line = Trim(line);
    if (line.empty()) continue;
    if (line.front() == '#') {
      ParseComment(line, &layouts, 0);
      continue;
    }
    const Kind kind = KindOf(line.substr(0, line.find(',')));
    const Layout& l = layouts[static_cast<size_t>(kind)];
    // An uncalibrated stream whose header lacks a needed column leaves the
    // sensor to its calibrated copy.
    if (kind == Kind::kUncalAccel && l.usable) uncal[0] = true;
    if (kind == Kind::kUncalGyro && l.usable) uncal[1] = true;
    if (kind == Kind::kUncalMag && l.usable) uncal[2] = true;
    if (HasSensorClock(kind) && !have_offset_ && l.usable) {
      Split(line, &fields_);
      auto at = [&](int f) {
        const int c = l.column[static_cast<size_t>(f)];
        return c >= 0 && static_cast<size_t>(c) < fields_.size() ? fields_[c] : std::string_view();
      };
      int64_t utc_ms, elapsed_ns, utc_ns;
      if (ParseInt64(at(kUtcMs), &utc_ms) && ParseInt64(at(kSensorElapsedNs), &elapsed_ns) &&
          MillisToNs(utc_ms, &utc_ns)) {
        have_offset_ = true;
        utc_minus_elapsed_ns_ = utc_ns - elapsed_ns;
      }
    }
    if (kind == Kind::kFix && !streams_.gps_fixes && l.usable) {
      Split(line, &fields_);
      auto at = [&](int f) {
        const int c = l.column[static_cast<size_t>(f)];
        return c >= 0 && static_cast<size_t>(c) < fields_.size() ? Trim(fields_[c])
                                                                 : std::string_view();
      };
      const std::string_view mock = at(kMock);
      if (EqualsIgnoreCase(at(kProvider), "gps") && mock != "1" && !EqualsIgnoreCase(mock, "true"))
        streams_.gps_fixes = true;
    }
    const bool all_uncal = uncal[0] && uncal[1] && uncal[2];
    if (have_offset_ && streams_.gps_fixes && (all_uncal || !options_.prefer_uncalibrated)) break;
  }
  streams_.uncalibrated_accel = options_.prefer_uncalibrated && uncal[0];
  streams_.uncalibrated_gyro = options_.prefer_uncalibrated && uncal[1];
  streams_.uncalibrated_mag = options_.prefer_uncalibrated && uncal[2];
  streams_.sensor_clock = have_offset_;
}

void GnssLoggerReader::Warn(int64_t line, std::string message) {
  if (warnings_.size() < options_.max_warnings) warnings_.push_back({line, std::move(message)});
}

core::StatusOr<bool> GnssLoggerReader::Next(GnssLoggerRecord* out) {
  std::string_view line;
  while (lines_->Next(&line)) {
    ++stats_.lines;
    auto parsed = ParseLine(line, out);
    if (!parsed.ok()) {
      ++stats_.malformed_lines;
      std::string msg = "line " + std::to_string(stats_.lines) + ": " + parsed.status().message();
      if (options_.strict) return core::InvalidArgument(std::move(msg));
      Warn(stats_.lines, std::move(msg));
      continue;
    }
    if (*parsed) {
      ++stats_.records;
      return true;
    }
  }
  if (lines_->error()) {
    return core::Status(
        core::StatusCode::kDataLoss,
        "read error on " + path_.string() + " after line " + std::to_string(stats_.lines));
  }
  return false;
}

#define SEAMNAV_TRY(expr)                              \
  do {                                                 \
    if (core::Status s_ = (expr); !s_.ok()) return s_; \
  } while (0)

namespace {

// Field access on one split line of a kind with its layout.
class Fields {
 public:
  Fields(Kind kind, const std::vector<std::string_view>& fields,
         const std::vector<std::string>& names, const std::vector<int>& column)
      : kind_(kind), fields_(fields), names_(names), column_(column) {}

  std::string_view Get(int f) const {
    const int c = column_[static_cast<size_t>(f)];
    if (c < 0 || static_cast<size_t>(c) >= fields_.size()) return {};
    return Trim(fields_[static_cast<size_t>(c)]);
  }
  bool Has(int f) const { return !Get(f).empty(); }

  core::Status Number(int f, double* v) const {
    if (!Has(f)) return Missing(f);
    if (!ParseDouble(Get(f), v)) return Error(f, "is not a finite number: '" + Text(f) + "'");
    return core::Status::Ok();
  }
  core::Status Number(int f, std::optional<double>* v) const {
    if (!Has(f)) return core::Status::Ok();
    double d;
    SEAMNAV_TRY(Number(f, &d));
    *v = d;
    return core::Status::Ok();
  }
  core::Status Integer(int f, int64_t* v) const {
    if (!Has(f)) return Missing(f);
    if (!ParseInt64(Get(f), v) || *v < 0) {
      return Error(f, "is not a non-negative integer: '" + Text(f) + "'");
    }
    return core::Status::Ok();
  }
  core::Status Integer(int f, std::optional<int64_t>* v) const {
    if (!Has(f)) return core::Status::Ok();
    int64_t i;
    SEAMNAV_TRY(Integer(f, &i));
    *v = i;
    return core::Status::Ok();
  }
  core::Status Error(int f, const std::string& what) const {
    const int c = column_[static_cast<size_t>(f)];
    return core::InvalidArgument(std::string(GnssLoggerKindName(kind_)) + " field " +
                                 std::to_string(c) + " (" + names_[static_cast<size_t>(c)] + ") " +
                                 what);
  }

 private:
  std::string Text(int f) const { return std::string(Get(f)); }
  core::Status Missing(int f) const {
    const int c = column_[static_cast<size_t>(f)];
    if (static_cast<size_t>(c) >= fields_.size()) {
      return Error(f, "is missing: the line has " + std::to_string(fields_.size()) + " fields");
    }
    return Error(f, "is empty");
  }

  Kind kind_;
  const std::vector<std::string_view>& fields_;
  const std::vector<std::string>& names_;
  const std::vector<int>& column_;
};

}  // namespace

core::StatusOr<bool> GnssLoggerReader::ParseLine(std::string_view line, GnssLoggerRecord* out) {
  line = Trim(line);
  if (line.empty()) {
    ++stats_.blank_lines;
    return false;
  }
  if (line.front() == '#') {
    ++stats_.comments;
    if (ParseComment(line, &layouts_, stats_.lines)) ++stats_.headers;
    return false;
  }
  const std::string_view type = Trim(line.substr(0, line.find(',')));
  if (type.empty()) return core::InvalidArgument("no record kind before the first comma");
  const Kind kind = KindOf(type);
  ++stats_.lines_by_kind[static_cast<size_t>(kind)];
  switch (kind) {
    case Kind::kNmea:
      return ParseNmea(line, out);
    case Kind::kFix:
    case Kind::kUncalAccel:
    case Kind::kAccel:
    case Kind::kUncalGyro:
    case Kind::kGyro:
    case Kind::kUncalMag:
    case Kind::kMag:
    case Kind::kOrientationDeg:
      break;
    default:
      ++stats_.unused_lines;
      return false;
  }
  if (IsSensor(kind)) {
    const bool uncal =
        kind == Kind::kUncalAccel || kind == Kind::kUncalGyro || kind == Kind::kUncalMag;
    const bool use_uncal =
        kind == Kind::kUncalAccel || kind == Kind::kAccel ? streams_.uncalibrated_accel
        : kind == Kind::kUncalGyro || kind == Kind::kGyro ? streams_.uncalibrated_gyro
                                                          : streams_.uncalibrated_mag;
    if (uncal != use_uncal) {
      ++stats_.other_copy_skipped;
      return false;
    }
  }
  if (!layouts_[static_cast<size_t>(kind)].usable) {
    ++stats_.unused_lines;
    return false;
  }
  Split(line, &fields_);
  if (kind == Kind::kFix) return ParseFix(out);
  if (kind == Kind::kOrientationDeg) return ParseOrientation(out);
  return ParseSensor(kind, out);
}

core::StatusOr<bool> GnssLoggerReader::ParseSensor(GnssLoggerKind kind, GnssLoggerRecord* out) {
  const Layout& l = layouts_[static_cast<size_t>(kind)];
  const Fields f(kind, fields_, l.names, l.column);
  int64_t t_ns;
  std::optional<int64_t> utc_ms;
  Eigen::Vector3d v;
  SEAMNAV_TRY(f.Integer(kSensorElapsedNs, &t_ns));
  SEAMNAV_TRY(f.Integer(kUtcMs, &utc_ms));
  SEAMNAV_TRY(f.Number(kX, &v.x()));
  SEAMNAV_TRY(f.Number(kY, &v.y()));
  SEAMNAV_TRY(f.Number(kZ, &v.z()));
  int64_t utc_ns = 0;
  if (utc_ms && !MillisToNs(*utc_ms, &utc_ns)) return f.Error(kUtcMs, "is out of range");
  if (utc_ms) {
    have_offset_ = true;
    utc_minus_elapsed_ns_ = utc_ns - t_ns;
  }
  switch (kind) {
    case Kind::kUncalAccel:
    case Kind::kAccel:
      *out = core::AccelSample{t_ns, v};
      return true;
    case Kind::kUncalGyro:
    case Kind::kGyro:
      *out = core::GyroSample{t_ns, v};
      return true;
    default:
      break;
  }
  if (v.x() == 0.0 && v.y() == 0.0 && v.z() == 0.0) {
    ++stats_.zero_mag_skipped;
    return false;
  }
  core::MagSample m{t_ns, v, std::nullopt, kind == Kind::kUncalMag};
  if (kind == Kind::kUncalMag && f.Has(kBiasX) && f.Has(kBiasY) && f.Has(kBiasZ)) {
    Eigen::Vector3d b;
    SEAMNAV_TRY(f.Number(kBiasX, &b.x()));
    SEAMNAV_TRY(f.Number(kBiasY, &b.y()));
    SEAMNAV_TRY(f.Number(kBiasZ, &b.z()));
    m.bias_uT = b;
  }
  *out = m;
  return true;
}

core::StatusOr<bool> GnssLoggerReader::ParseOrientation(GnssLoggerRecord* out) {
  const Layout& l = layouts_[static_cast<size_t>(Kind::kOrientationDeg)];
  const Fields f(Kind::kOrientationDeg, fields_, l.names, l.column);
  int64_t t_ns;
  std::optional<int64_t> utc_ms;
  double yaw, pitch, roll;
  SEAMNAV_TRY(f.Integer(kSensorElapsedNs, &t_ns));
  SEAMNAV_TRY(f.Integer(kUtcMs, &utc_ms));
  SEAMNAV_TRY(f.Number(kYaw, &yaw));
  SEAMNAV_TRY(f.Number(kPitch, &pitch));
  SEAMNAV_TRY(f.Number(kRoll, &roll));
  if (std::abs(yaw) > 360) return f.Error(kYaw, "is outside [-360, 360] degrees");
  if (std::abs(pitch) > 180) return f.Error(kPitch, "is outside [-180, 180] degrees");
  if (std::abs(roll) > 180) return f.Error(kRoll, "is outside [-180, 180] degrees");
  int64_t utc_ns = 0;
  if (utc_ms && !MillisToNs(*utc_ms, &utc_ns)) return f.Error(kUtcMs, "is out of range");
  if (utc_ms) {
    have_offset_ = true;
    utc_minus_elapsed_ns_ = utc_ns - t_ns;
  }
  // yawDeg is Android's azimuth (the top edge's heading, clockwise from
  // magnetic north): AttitudeSample's yaw as it is; pitch and roll as logged.
  *out = core::AttitudeSample{t_ns, yaw, pitch, roll};
  return true;
}

core::StatusOr<bool> GnssLoggerReader::ParseFix(GnssLoggerRecord* out) {
  const Layout& l = layouts_[static_cast<size_t>(Kind::kFix)];
  const Fields f(Kind::kFix, fields_, l.names, l.column);
  const std::string_view provider = f.Get(kProvider);
  if (provider.empty()) return f.Error(kProvider, "is empty");
  if (!EqualsIgnoreCase(provider, "gps")) {
    ++stats_.fixes_other_provider;
    return false;
  }
  const std::string_view mock = f.Get(kMock);
  if (mock == "1" || EqualsIgnoreCase(mock, "true")) {
    ++stats_.fixes_mock;
    return false;
  }
  core::GnssFix fix;
  fix.valid = true;
  SEAMNAV_TRY(f.Number(kLat, &fix.lat_deg));
  SEAMNAV_TRY(f.Number(kLon, &fix.lon_deg));
  if (std::abs(fix.lat_deg) > 90) return f.Error(kLat, "is outside [-90, 90]");
  if (std::abs(fix.lon_deg) > 180) return f.Error(kLon, "is outside [-180, 180]");
  SEAMNAV_TRY(f.Number(kAlt, &fix.alt_m));
  SEAMNAV_TRY(f.Number(kSpeed, &fix.speed_mps));
  SEAMNAV_TRY(f.Number(kAccuracy, &fix.accuracy_m));
  SEAMNAV_TRY(f.Number(kBearing, &fix.course_deg));
  if (fix.accuracy_m && !(*fix.accuracy_m > 0)) fix.accuracy_m.reset();  // 0: unknown
  std::optional<int64_t> unix_ms, elapsed_ns;
  SEAMNAV_TRY(f.Integer(kUnixMs, &unix_ms));
  SEAMNAV_TRY(f.Integer(kFixElapsedNs, &elapsed_ns));
  int64_t utc_ns = 0;
  if (unix_ms && !MillisToNs(*unix_ms, &utc_ns)) return f.Error(kUnixMs, "is out of range");
  if (elapsed_ns) {
    fix.t_ns = *elapsed_ns;
  } else if (unix_ms) {
    fix.t_ns = have_offset_ ? utc_ns - utc_minus_elapsed_ns_ : utc_ns;
    ++stats_.fixes_utc_mapped;
  } else {
    return core::InvalidArgument("Fix has neither a UnixTimeMillis nor an elapsedRealtimeNanos");
  }
  if (unix_ms) fix.utc_s = static_cast<double>(*unix_ms) * 1e-3;
  if (have_fix_ && fix.t_ns <= last_fix_t_ns_) {
    ++stats_.fixes_duplicate;
    return false;
  }
  have_fix_ = true;
  last_fix_t_ns_ = fix.t_ns;
  *out = fix;
  return true;
}

core::StatusOr<bool> GnssLoggerReader::ParseNmea(std::string_view line, GnssLoggerRecord* out) {
  if (streams_.gps_fixes) {
    ++stats_.nmea_skipped;
    return false;
  }
  const size_t first = line.find(',');
  const size_t last = line.rfind(',');
  if (first == std::string_view::npos || last == first) {
    return core::InvalidArgument("NMEA needs <sentence>,<timestamp ms>");
  }
  const std::string_view rest = line.substr(first + 1);
  const std::string_view sentence = Trim(rest.substr(0, last - first - 1));
  const std::string_view stamp = Trim(line.substr(last + 1));
  if (sentence.empty() || (sentence.front() != '$' && sentence.front() != '!')) {
    return core::InvalidArgument("NMEA sentence must start with '$': '" + std::string(sentence) +
                                 "'");
  }
  int64_t ms, utc_ns;
  if (!ParseInt64(stamp, &ms) || !MillisToNs(ms, &utc_ns)) {
    return core::InvalidArgument("NMEA timestamp (UTC ms, the last field) is not a time: '" +
                                 std::string(stamp) + "'");
  }
  *out = NmeaRecord{have_offset_ ? utc_ns - utc_minus_elapsed_ns_ : utc_ns, std::string(sentence)};
  return true;
}

#undef SEAMNAV_TRY

}  // namespace seamnav::logs
