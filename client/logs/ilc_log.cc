#include "client/logs/ilc_log.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <memory>

namespace seamnav::logs {
namespace {

constexpr size_t kMaxFields = 12;

// Splits on '\t' into at most kMaxFields fields (the rest stays in the last).
size_t SplitTabs(std::string_view line, std::string_view (&fields)[kMaxFields]) {
  size_t n = 0;
  size_t start = 0;
  for (size_t i = 0; i < line.size() && n + 1 < kMaxFields; ++i) {
    if (line[i] == '\t') {
      fields[n++] = line.substr(start, i - start);
      start = i + 1;
    }
  }
  fields[n++] = line.substr(start);
  return n;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool ParseDouble(std::string_view s, double* out) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
}

bool ParseInt(std::string_view s, int64_t* out) {
  s = Trim(s);
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// A record's Unix milliseconds: non-negative and at most 9e12 (year 2255), so
// that t_ms * 1e6 fits in int64 nanoseconds.
bool ParseUnixMs(std::string_view s, int64_t* out) {
  return ParseInt(s, out) && *out >= 0 && *out <= int64_t{9'000'000'000'000};
}

// "#\tkey:value\tkey:value..." header lines.
void ParseHeaderLine(std::string_view line, IlcHeader* h) {
  std::string_view f[kMaxFields];
  const size_t n = SplitTabs(line, f);
  for (size_t i = 1; i < n; ++i) {
    const std::string_view kv = Trim(f[i]);
    const size_t colon = kv.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string_view key = kv.substr(0, colon);
    const std::string_view value = kv.substr(colon + 1);
    int64_t v = 0;
    if (key == "startTime" && ParseInt(value, &v)) h->start_ms = v;
    if (key == "endTime" && ParseInt(value, &v)) h->end_ms = v;
    if (key == "SiteID") h->site_id = std::string(value);
    if (key == "FloorName") h->floor_name = std::string(value);
    if (key == "Brand") h->brand = std::string(value);
    if (key == "Model") h->model = std::string(value);
  }
}

// Parses one data line into *log. Returns false (no error) for types that are
// not read.
core::StatusOr<bool> ParseRecord(std::string_view line, IlcLog* log) {
  std::string_view f[kMaxFields];
  const size_t n = SplitTabs(line, f);
  if (n < 2)
    return core::InvalidArgument("expected 'unix_ms<TAB>TYPE...', got '" + std::string(line) + "'");
  const std::string_view type = Trim(f[1]);
  if (type == "TYPE_WIFI") {
    int64_t t_ms = 0, seen_ms = 0;
    double rssi = 0.0, freq = 0.0;
    if (n < 7) {
      return core::InvalidArgument("TYPE_WIFI needs ssid, bssid, rssi, frequency, last_seen; got " +
                                   std::to_string(n - 2) + " fields");
    }
    if (!ParseUnixMs(f[0], &t_ms) || !ParseUnixMs(f[6], &seen_ms)) {
      return core::InvalidArgument("TYPE_WIFI: time or last_seen is not Unix milliseconds");
    }
    if (!ParseDouble(Trim(f[4]), &rssi) || !ParseDouble(Trim(f[5]), &freq)) {
      return core::InvalidArgument("TYPE_WIFI: rssi or frequency is not a finite number");
    }
    if (Trim(f[3]).empty()) return core::InvalidArgument("TYPE_WIFI: bssid is empty");
    log->wifi.push_back({t_ms * 1'000'000, std::string(Trim(f[3])), rssi,
                         static_cast<int32_t>(std::lround(freq)), seen_ms * 1'000'000});
    return true;
  }
  enum class Kind { kAccel, kGyro, kMag, kMagUncal, kRotation, kWaypoint, kOther };
  struct TypeInfo {
    std::string_view name;
    Kind kind;
    size_t values;
  };
  static constexpr TypeInfo kTypes[] = {
      {"TYPE_ACCELEROMETER", Kind::kAccel, 3},
      {"TYPE_GYROSCOPE", Kind::kGyro, 3},
      {"TYPE_MAGNETIC_FIELD", Kind::kMag, 3},
      {"TYPE_MAGNETIC_FIELD_UNCALIBRATED", Kind::kMagUncal, 6},
      {"TYPE_ROTATION_VECTOR", Kind::kRotation, 3},
      {"TYPE_WAYPOINT", Kind::kWaypoint, 2},
  };
  Kind kind = Kind::kOther;
  size_t values = 0;
  for (const TypeInfo& t : kTypes) {
    if (type == t.name) {
      kind = t.kind;
      values = t.values;
    }
  }
  if (kind == Kind::kOther) return false;

  int64_t t_ms = 0;
  if (!ParseUnixMs(f[0], &t_ms)) {
    return core::InvalidArgument(std::string(type) + ": time '" + std::string(f[0]) +
                                 "' is not a Unix time in milliseconds");
  }
  if (n < 2 + values) {
    return core::InvalidArgument(std::string(type) + " needs " + std::to_string(values) +
                                 " values, got " + std::to_string(n - 2));
  }
  double v[6] = {};
  for (size_t i = 0; i < values; ++i) {
    if (!ParseDouble(f[2 + i], &v[i])) {
      return core::InvalidArgument(std::string(type) + " value " + std::to_string(i + 1) +
                                   " is not a finite number: '" + std::string(f[2 + i]) + "'");
    }
  }
  const int64_t t_ns = t_ms * 1'000'000;
  const Eigen::Vector3d xyz(v[0], v[1], v[2]);
  switch (kind) {
    case Kind::kAccel:
      log->accel.push_back({t_ns, xyz});
      break;
    case Kind::kGyro:
      log->gyro.push_back({t_ns, xyz});
      break;
    case Kind::kMag:
      log->mag.push_back({t_ns, xyz, std::nullopt});
      break;
    case Kind::kMagUncal:
      log->mag_uncalibrated.push_back({t_ns, xyz, Eigen::Vector3d(v[3], v[4], v[5])});
      break;
    case Kind::kRotation:
      log->rotation_vector.push_back({t_ns, xyz});
      break;
    case Kind::kWaypoint:
      log->waypoints.push_back({t_ns, v[0], v[1]});
      break;
    case Kind::kOther:
      break;
  }
  return true;
}

}  // namespace

core::StatusOr<IlcLog> ParseIlcLog(std::string_view text, const IlcReadOptions& options) {
  IlcLog log;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) nl = text.size();
    std::string_view line = text.substr(pos, nl - pos);
    pos = nl + 1;
    ++log.stats.lines;
    while (!line.empty() && (line.back() == '\r' || line.back() == '\t' || line.back() == ' ')) {
      line.remove_suffix(1);
    }
    if (line.empty()) continue;
    if (line.front() == '#') {
      ++log.stats.comments;
      ParseHeaderLine(line, &log.header);
      continue;
    }
    auto parsed = ParseRecord(line, &log);
    if (!parsed.ok()) {
      const std::string msg =
          "line " + std::to_string(log.stats.lines) + ": " + parsed.status().message();
      if (!options.skip_malformed) return core::InvalidArgument(msg);
      ++log.stats.malformed_lines;
      if (log.warnings.size() < options.max_warnings) log.warnings.push_back(msg);
      continue;
    }
    if (*parsed) {
      ++log.stats.records;
    } else {
      ++log.stats.unknown_lines;
    }
  }
  return log;
}

core::StatusOr<std::string> ReadWholeFile(const std::filesystem::path& path,
                                          std::string_view what) {
  struct Closer {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  std::unique_ptr<std::FILE, Closer> file(std::fopen(path.c_str(), "rb"));
  if (file == nullptr) return core::NotFound("cannot open " + std::string(what) + path.string());
  std::string text;
  char chunk[1 << 16];
  size_t got = 0;
  while ((got = std::fread(chunk, 1, sizeof(chunk), file.get())) > 0) text.append(chunk, got);
  if (std::ferror(file.get()) != 0) {
    return core::Status(core::StatusCode::kDataLoss, "read error in " + path.string());
  }
  return text;
}

core::StatusOr<IlcLog> ReadIlcLog(const std::filesystem::path& path,
                                  const IlcReadOptions& options) {
  auto text = ReadWholeFile(path, "ILC path file ");
  if (!text.ok()) return text.status();
  auto log = ParseIlcLog(*text, options);
  if (!log.ok())
    return core::InvalidArgument(path.filename().string() + ": " + log.status().message());
  return log;
}

}  // namespace seamnav::logs
