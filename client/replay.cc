#include "client/replay.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <variant>

#include <google/protobuf/util/json_util.h>

#include "client/logs/gnsslogger_log.h"
#include "client/logs/ipin_log.h"
#include "client/track_csv.h"
#include "core/geo/wgs84.h"
#include "proto/wire/batch_codec.h"
#include "proto/wire/convert.h"
#include "session/session_engine.h"

namespace seamnav::client {
namespace {

bool ParseNumber(std::string_view s, double* v) {
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*v);
}

// The first POSI of an IPIN log, if any.
core::StatusOr<std::optional<logs::TruthPoint>> FirstTruthPoint(const std::filesystem::path& p) {
  auto reader = logs::IpinReader::Open(p);
  if (!reader.ok()) return reader.status();
  logs::LogRecord rec;
  while (true) {
    auto more = reader->Next(&rec);
    if (!more.ok()) return more.status();
    if (!*more) return std::optional<logs::TruthPoint>();
    if (const auto* t = std::get_if<logs::TruthPoint>(&rec))
      return std::optional<logs::TruthPoint>(*t);
  }
}

}  // namespace

core::StatusOr<LogFormat> ParseLogFormat(const std::string& name) {
  if (name == "ipin") return LogFormat::kIpin;
  if (name == "native") return LogFormat::kNative;
  if (name == "gnsslogger") return LogFormat::kGnssLogger;
  if (name == "ilc") return LogFormat::kIlc;
  return core::InvalidArgument("--format must be one of: ipin, native, gnsslogger, ilc; got '" +
                               name + "'");
}

core::StatusOr<core::StartPose> ParseStart(const std::string& text) {
  std::vector<std::string_view> parts;
  std::string_view rest(text);
  while (true) {
    const size_t c = rest.find(',');
    parts.push_back(rest.substr(0, c));
    if (c == std::string_view::npos) break;
    rest.remove_prefix(c + 1);
  }
  if (parts.size() < 2 || parts.size() > 4) {
    return core::InvalidArgument("--start must be LAT,LON[,FLOOR[,HEADING_DEG]], got '" + text +
                                 "'");
  }
  core::StartPose s;
  if (!ParseNumber(parts[0], &s.lat_deg) || std::abs(s.lat_deg) > 90) {
    return core::InvalidArgument("--start latitude must be a number in [-90, 90], got '" +
                                 std::string(parts[0]) + "'");
  }
  if (!ParseNumber(parts[1], &s.lon_deg) || std::abs(s.lon_deg) > 180) {
    return core::InvalidArgument("--start longitude must be a number in [-180, 180], got '" +
                                 std::string(parts[1]) + "'");
  }
  if (parts.size() > 2 && !parts[2].empty()) {
    double f;
    if (!ParseNumber(parts[2], &f) || f != std::floor(f) || std::abs(f) > 200) {
      return core::InvalidArgument("--start floor must be an integer in [-200, 200], got '" +
                                   std::string(parts[2]) + "'");
    }
    s.floor = static_cast<int>(f);
  }
  if (parts.size() > 3) {
    double h;
    if (!ParseNumber(parts[3], &h) || h < -360 || h > 360) {
      return core::InvalidArgument("--start heading must be degrees in [-360, 360], got '" +
                                   std::string(parts[3]) + "'");
    }
    s.heading_deg = h;
  }
  return s;
}

namespace {

core::StatusOr<ReplaySummary> ReadNativeBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink) {
  if (options.start_from_first_posi) {
    return core::InvalidArgument(
        "--start-from-first-posi needs POSI lines (ipin logs); a native recording carries its "
        "start in its batches");
  }
  std::ifstream in(options.input);
  if (!in) return core::NotFound("cannot read " + options.input.string());
  ReplaySummary summary;
  constexpr size_t kMaxWarnings = 20;
  auto warn = [&](int64_t line, const std::string& what) {
    if (summary.warnings.size() < kMaxWarnings) {
      summary.warnings.push_back("line " + std::to_string(line) + ": " + what);
    }
  };
  // One batch is held back: only the last one ends the walk.
  std::optional<v1::SensorBatch> held;
  uint64_t sequence = 0;
  auto emit = [&](bool last) -> core::Status {
    if (!held) return core::Status::Ok();
    held->set_sequence(++sequence);
    held->set_end_of_walk(last);
    ++summary.batches;
    v1::SensorBatch b = std::move(*held);
    held.reset();
    return sink(std::move(b));
  };
  std::string line;
  int64_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    const size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    v1::SensorBatch batch;
    const auto parsed = google::protobuf::util::JsonStringToMessage(line, &batch);
    if (!parsed.ok()) {
      const auto why = parsed.message();
      warn(n, "not a SensorBatch: " + std::string(why.data(), why.size()));
      continue;
    }
    ++summary.records;
    if (auto s = emit(false); !s.ok()) return s;
    held = std::move(batch);
  }
  if (in.bad())
    return core::Status(core::StatusCode::kDataLoss, "read error on " + options.input.string());
  if (!held) return core::FailedPrecondition(options.input.string() + " holds no SensorBatch");
  if (auto s = emit(true); !s.ok()) return s;
  return summary;
}

// Cuts a time-ordered stream of log records into batches covering
// consecutive windows of batch_period_ns of the log's time, as a phone
// sending every batch_period would; batches go to the sink in order.
class BatchWindows {
 public:
  BatchWindows(int64_t period_ns, const std::function<core::Status(v1::SensorBatch)>& sink,
               ReplaySummary* summary)
      : period_ns_(period_ns), sink_(sink), summary_(summary) {}

  // Before adding a record taken at t_ns: sends the batch its window closes.
  void At(int64_t t_ns) {
    ++summary_->records;
    if (!have_window_) {
      have_window_ = true;
      window_end_ns_ = t_ns + period_ns_;
    } else if (t_ns >= window_end_ns_) {
      Flush(false);
      while (window_end_ns_ <= t_ns) window_end_ns_ += period_ns_;
    }
  }
  wire::BatchBuilder& builder() { return builder_; }
  // False once the sink refused a batch (stop reading).
  bool ok() const { return sink_status_.ok(); }
  // Sends the last batch, marked end_of_walk; the sink's first error.
  core::Status Finish() {
    Flush(true);
    return sink_status_;
  }
  // Reads every record of `reader` (Next(Record*) -> StatusOr<bool>, records
  // a variant of types with t_ns), handing each to `add` in its window, then
  // Finish(): the read error or the sink's first error.
  template <typename Record, typename Reader, typename Add>
  core::Status Pump(Reader& reader, Add&& add) {
    Record rec;
    while (ok()) {
      auto more = reader.Next(&rec);
      if (!more.ok()) return more.status();
      if (!*more) break;
      At(std::visit([](const auto& r) { return r.t_ns; }, rec));
      std::visit(add, rec);
    }
    return Finish();
  }

 private:
  void Flush(bool end_of_walk) {
    if (builder_.empty() && !end_of_walk) return;
    v1::SensorBatch batch = builder_.Take(++sequence_);
    batch.set_end_of_walk(end_of_walk);
    ++summary_->batches;
    if (sink_status_.ok()) sink_status_ = sink_(std::move(batch));
  }

  int64_t period_ns_;
  const std::function<core::Status(v1::SensorBatch)>& sink_;
  ReplaySummary* summary_;
  wire::BatchBuilder builder_;
  uint64_t sequence_ = 0;
  bool have_window_ = false;
  int64_t window_end_ns_ = 0;
  core::Status sink_status_;
};

// A GnssLogger log cut into batches of batch_period_ns of its time.
core::StatusOr<ReplaySummary> ReadGnssLoggerBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink) {
  if (options.start_from_first_posi) {
    return core::InvalidArgument(
        "--start-from-first-posi needs POSI lines (ipin logs); give a GnssLogger log's start "
        "with --start");
  }
  auto reader = logs::GnssLoggerReader::Open(options.input);
  if (!reader.ok()) return reader.status();
  ReplaySummary summary;
  BatchWindows windows(options.batch_period_ns, sink, &summary);
  const core::Status pumped = windows.Pump<logs::GnssLoggerRecord>(*reader, [&](auto& r) {
    using T = std::decay_t<decltype(r)>;
    if constexpr (std::is_same_v<T, logs::NmeaRecord>) {
      windows.builder().AddNmea(r.t_ns, std::move(r.sentence));
    } else {
      windows.builder().Add(r);
    }
  });
  if (!pumped.ok()) return pumped;
  const auto& stats = reader->stats();
  std::string detail = "lines";
  for (size_t k = 0; k < logs::kGnssLoggerKindCount; ++k) {
    if (stats.lines_by_kind[k] == 0) continue;
    detail += " " + std::string(logs::GnssLoggerKindName(static_cast<logs::GnssLoggerKind>(k))) +
              " " + std::to_string(stats.lines_by_kind[k]);
  }
  detail += "; skipped: " + std::to_string(stats.other_copy_skipped) +
            " of the unused sensor copy, " + std::to_string(stats.fixes_other_provider) +
            " fused/network fixes, " + std::to_string(stats.nmea_skipped) +
            " NMEA beside GPS fixes, " + std::to_string(stats.unused_lines) +
            " other (Raw, Status, ...)";
  summary.input_detail = std::move(detail);
  for (const auto& w : reader->warnings()) summary.warnings.push_back(w.message);
  if (stats.malformed_lines > static_cast<int64_t>(reader->warnings().size())) {
    summary.warnings.push_back(std::to_string(stats.malformed_lines) + " malformed lines in all (" +
                               std::to_string(reader->warnings().size()) + " listed)");
  }
  if (!reader->streams().gps_fixes && stats.fixes_other_provider > 0 &&
      stats.lines_of(logs::GnssLoggerKind::kNmea) == 0) {
    summary.warnings.push_back(
        "no GPS-provider Fix line: " + std::to_string(stats.fixes_other_provider) +
        " fused/network fixes (FLP, NLP) are not used");
  }
  if (stats.fixes_mock > 0) {
    summary.warnings.push_back(std::to_string(stats.fixes_mock) +
                               " mock-location fixes are not used");
  }
  return summary;
}

// Android's rotation vector (the vector part of the unit quaternion turning
// the body frame into East-North-Up) as the phone's orientation angles, the
// way SensorManager.getOrientation gives them: the top edge's heading
// clockwise from (magnetic) north, pitch and roll.
core::AttitudeSample AttitudeFromRotationVector(const logs::IlcRotationVector& r) {
  const double x = r.xyz.x(), y = r.xyz.y(), z = r.xyz.z();
  const double w = std::sqrt(std::max(0.0, 1.0 - x * x - y * y - z * z));
  const double r01 = 2 * (x * y - z * w), r11 = 1 - 2 * (x * x + z * z);
  const double r20 = 2 * (x * z - y * w), r21 = 2 * (y * z + x * w), r22 = 1 - 2 * (x * x + y * y);
  constexpr double kDeg = 180.0 / core::geo::kPi;
  core::AttitudeSample a;
  a.t_ns = r.t_ns;
  a.yaw_deg = std::atan2(r01, r11) * kDeg;
  a.pitch_deg = std::asin(std::clamp(-r21, -1.0, 1.0)) * kDeg;
  a.roll_deg = std::atan2(-r20, r22) * kDeg;
  return a;
}

// An ILC path file cut into batches of batch_period_ns of its time.
core::StatusOr<ReplaySummary> ReadIlcBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink) {
  if (options.start_from_first_posi && !options.ilc_georef) {
    return core::InvalidArgument(
        "--start-from-first-posi on an ILC log needs the floor's georeference (--map "
        "FLOOR/geojson_map.json and --floor-info FLOOR/floor_info.json)");
  }
  logs::IlcReadOptions read;
  read.skip_malformed = true;
  auto log = logs::ReadIlcLog(options.input, read);
  if (!log.ok()) return log.status();
  using Record = std::variant<core::AccelSample, core::GyroSample, core::MagSample,
                              core::AttitudeSample, logs::IlcWaypoint, logs::IlcWifiReading>;
  std::vector<Record> records;
  records.reserve(log->accel.size() + log->gyro.size() + log->mag.size() +
                  log->rotation_vector.size() + 1);
  for (const auto& a : log->accel) records.emplace_back(a);
  for (const auto& g : log->gyro) records.emplace_back(g);
  for (const auto& m : log->mag) records.emplace_back(m);
  for (const auto& r : log->rotation_vector) records.emplace_back(AttitudeFromRotationVector(r));
  // A scan lists what the phone heard in the last seconds too; what it heard
  // more than kWifiMaxSeenAgeNs before the scan is not part of this one.
  constexpr int64_t kWifiMaxSeenAgeNs = 5'000'000'000;
  for (const auto& w : log->wifi) {
    if (w.t_ns - w.last_seen_ns <= kWifiMaxSeenAgeNs) records.emplace_back(w);
  }
  if (options.start_from_first_posi) {
    if (log->waypoints.empty()) {
      return core::FailedPrecondition("--start-from-first-posi: the log has no TYPE_WAYPOINT line");
    }
    records.emplace_back(log->waypoints.front());
  }
  // One clock (Unix ms) for all; the sensors interleave in time in the file.
  std::stable_sort(records.begin(), records.end(), [](const Record& a, const Record& b) {
    return std::visit([](const auto& r) { return r.t_ns; }, a) <
           std::visit([](const auto& r) { return r.t_ns; }, b);
  });
  struct VectorReader {
    const std::vector<Record>* records;
    size_t next = 0;
    core::StatusOr<bool> Next(Record* out) {
      if (next >= records->size()) return false;
      *out = (*records)[next++];
      return true;
    }
  } reader{&records};
  ReplaySummary summary;
  BatchWindows windows(options.batch_period_ns, sink, &summary);
  const core::Status pumped = windows.Pump<Record>(reader, [&](const auto& r) {
    using T = std::decay_t<decltype(r)>;
    if constexpr (std::is_same_v<T, logs::IlcWifiReading>) {
      if (options.wifi) {
        windows.builder().AddWifiReading(r.t_ns, r.bssid, r.rssi_dbm, r.frequency_mhz);
      }
    } else if constexpr (std::is_same_v<T, logs::IlcWaypoint>) {
      const core::geo::Geodetic g = options.ilc_georef->ToGeodetic(r.x_m, r.y_m);
      core::StartPose s;
      s.lat_deg = g.lat_deg;
      s.lon_deg = g.lon_deg;
      s.indoors = true;  // a waypoint surveyed on the floor plan
      windows.builder().AddAnchor(r.t_ns, wire::ToProto(s));
    } else {
      windows.builder().Add(r);
    }
  });
  if (!pumped.ok()) return pumped;
  summary.input_detail =
      "ILC " + log->header.site_id + " " + log->header.floor_name + ": " +
      std::to_string(log->accel.size()) + " accelerometer, " + std::to_string(log->gyro.size()) +
      " gyroscope, " + std::to_string(log->mag.size()) + " magnetometer, " +
      std::to_string(log->rotation_vector.size()) + " rotation vector, " +
      std::to_string(log->waypoints.size()) + " waypoints, " + std::to_string(log->wifi.size()) +
      " Wi-Fi readings; " + std::to_string(log->stats.unknown_lines) + " other lines skipped";
  for (const auto& w : log->warnings) summary.warnings.push_back(w);
  return summary;
}

}  // namespace

core::StatusOr<ReplaySummary> ReadLogBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink) {
  if (options.format == LogFormat::kNative) return ReadNativeBatches(options, sink);
  if (options.start && options.start_from_first_posi) {
    return core::InvalidArgument("--start and --start-from-first-posi are mutually exclusive");
  }
  if (options.batch_period_ns <= 0) return core::InvalidArgument("batch period must be > 0");
  if (options.format == LogFormat::kGnssLogger) return ReadGnssLoggerBatches(options, sink);
  if (options.format == LogFormat::kIlc) return ReadIlcBatches(options, sink);
  // The anchor waits for its time in the log (a plain flag: GCC 12 warns
  // spuriously about an optional here).
  bool posi_pending = false;
  logs::TruthPoint posi;
  if (options.start_from_first_posi) {
    auto first = FirstTruthPoint(options.input);
    if (!first.ok()) return first.status();
    if (!*first) {
      return core::FailedPrecondition("--start-from-first-posi: the log has no POSI line");
    }
    posi = **first;
    posi_pending = true;
  }

  ReplaySummary summary;
  BatchWindows windows(options.batch_period_ns, sink, &summary);
  wire::BatchBuilder& builder = windows.builder();
  auto reader = logs::IpinReader::Open(options.input);
  if (!reader.ok()) return reader.status();
  const core::Status pumped = windows.Pump<logs::LogRecord>(*reader, [&](const auto& r) {
    using T = std::decay_t<decltype(r)>;
    if constexpr (std::is_same_v<T, logs::TruthPoint>) {
      // Ground truth is not a sensor: only the --start-from-first-posi anchor uses it.
      if (posi_pending && r.t_ns == posi.t_ns) {
        core::StartPose s;
        s.lat_deg = r.lat_deg;
        s.lon_deg = r.lon_deg;
        s.floor = r.floor;
        s.indoors = true;  // IPIN's ground truth is surveyed in the venue
        builder.AddAnchor(r.t_ns, wire::ToProto(s));
        posi_pending = false;
      }
    } else if constexpr (std::is_same_v<T, logs::WifiReading>) {
      if (options.wifi) builder.AddWifiReading(r.t_ns, r.bssid, r.rssi_dbm, r.frequency_mhz);
    } else {
      builder.Add(r);
    }
  });
  if (!pumped.ok()) return pumped;
  for (const auto& w : reader->warnings()) summary.warnings.push_back(w.message);
  return summary;
}

core::StatusOr<ReplaySummary> ReplayOffline(
    const ReplayOptions& options, const std::function<void(const core::NavUpdate&)>& on_update) {
  session::SessionParams params;
  params.navigator = options.navigator;
  params.start = options.start;
  params.map = options.map;
  params.building_id = options.building_id;
  ReplaySummary counts;
  params.on_update = [&](const core::NavUpdate& u) {
    ++counts.updates;
    if (u.trigger == core::NavUpdate::Trigger::kTick) {
      switch (u.mode) {
        case core::detect::Mode::kIndoor:
          ++counts.indoor_seconds;
          break;
        case core::detect::Mode::kOutdoor:
          ++counts.outdoor_seconds;
          break;
        case core::detect::Mode::kUnknown:
          ++counts.unknown_seconds;
          break;
      }
    }
    on_update(u);
  };
  auto engine = session::SessionEngine::Create(std::move(params));
  if (!engine.ok()) return engine.status();
  v1::BatchUpdate update;
  std::vector<std::string> door_warnings;
  auto summary = ReadLogBatches(options, [&](v1::SensorBatch batch) {
    update.Clear();
    auto s = (*engine)->Apply(batch, &update);
    for (const auto& d : update.doors()) {
      if (!d.applied()) {
        door_warnings.push_back("batch " + std::to_string(batch.sequence()) + ": door '" +
                                d.read_text() + "' not applied: " + d.message());
      }
    }
    return s;
  });
  if (!summary.ok()) return summary.status();
  for (auto& w : door_warnings) summary->warnings.push_back(std::move(w));
  summary->updates = counts.updates;
  summary->indoor_seconds = counts.indoor_seconds;
  summary->outdoor_seconds = counts.outdoor_seconds;
  summary->unknown_seconds = counts.unknown_seconds;
  summary->steps = (*engine)->navigator().step_count();
  return summary;
}

core::StatusOr<ReplaySummary> ReplayOfflineToCsv(const ReplayOptions& options,
                                                 const std::filesystem::path& out_csv) {
  std::FILE* f = std::fopen(out_csv.c_str(), "w");
  if (f == nullptr) return core::FailedPrecondition("cannot write " + out_csv.string());
  std::fprintf(f, "%s\n", kTrackCsvHeader);
  const auto write = [f](const core::NavUpdate& u) {
    const std::string row = FormatTrackRow(u);
    std::fwrite(row.data(), 1, row.size(), f);
    std::fputc('\n', f);
  };
  std::vector<core::NavUpdate> walk;  // --smoothed: the whole walk first
  auto summary = ReplayOffline(options, [&](const core::NavUpdate& u) {
    if (options.smoothed) {
      walk.push_back(u);
    } else {
      write(u);
    }
  });
  if (options.smoothed) {
    core::SmoothUpdates(&walk);
    for (const core::NavUpdate& u : walk) write(u);
  }
  const bool write_ok = std::ferror(f) == 0;
  std::fclose(f);
  if (summary.ok() && !write_ok)
    return core::Status(core::StatusCode::kDataLoss, "write error on " + out_csv.string());
  return summary;
}

}  // namespace seamnav::client
