// Offline replay: runs a recorded log through the navigator and writes the
// track CSV (see track_csv.h).
//
// Log formats:
//   ipin    GetSensorData (IPIN competition) logs, client/logs/ipin_log.h.
//   native  the project's own recording (`seamnav simulate --record`): one
//           seamnav.v1.SensorBatch per line in proto3 JSON (the canonical
//           JSON mapping, google::protobuf::util::MessageToJsonString, one
//           line per message), in the order the batches were sent. Blank
//           lines and lines starting with '#' are skipped. The batches are
//           replayed as recorded (batch_period_ns does not apply), re-sequenced
//           1, 2, ... and only the last keeps end_of_walk (it is set there if
//           the recording was cut short). Times are the phone's t_ns.
//   gnsslogger  Google GnssLogger text logs (gnss_log_*.txt, v1.x to v3),
//           client/logs/gnsslogger_log.h: UncalAccel/UncalGyro/UncalMag (else
//           Accel/Gyro/Mag), GPS-provider Fix lines, NMEA lines when the log
//           has no GPS Fix. Times are elapsedRealtimeNanos (the phone's
//           monotonic clock); the track's t_s is in that base.
//   ilc     Microsoft Indoor Location Competition 2.0 path files,
//           client/logs/ilc_log.h: accelerometer, gyroscope, Android's
//           calibrated magnetic field and its rotation vector (as the phone's
//           yaw, pitch and roll). --start-from-first-posi anchors at the first
//           TYPE_WAYPOINT, placed on the earth by ilc_georef. Times are the
//           log's Unix milliseconds; the track's t_s is Unix seconds.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client/logs/ilc_log.h"
#include "core/map/indoor_map.h"
#include "core/navigator.h"
#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::client {

enum class LogFormat { kIpin, kNative, kGnssLogger, kIlc };

core::StatusOr<LogFormat> ParseLogFormat(const std::string& name);

// "LAT,LON[,FLOOR[,HEADING_DEG]]" -> StartPose, with range checks.
core::StatusOr<core::StartPose> ParseStart(const std::string& text);

struct ReplayOptions {
  LogFormat format = LogFormat::kIpin;
  std::filesystem::path input;
  std::optional<core::StartPose> start;
  // Anchor at the log's first ground-truth point (IPIN POSI, ILC waypoint), at
  // its time, as a fix inside the building (StartPose::indoors): both formats'
  // ground truth is surveyed in the venue.
  bool start_from_first_posi = false;
  core::NavigatorOptions navigator;
  // The log is cut into batches of this much log time, as a phone sends them
  // (ipin, gnsslogger; a native recording keeps its own batches).
  int64_t batch_period_ns = 1'000'000'000;
  // Resolves the door observations of a native recording offline (the
  // server uses its own maps); may be null: doors are then not applied and
  // a warning says so.
  std::shared_ptr<const core::map::IndoorMap> map;
  std::optional<std::string> building_id;  // door lookup hint, as OpenSession's
  // ILC logs: where the floor is (its waypoints as WGS84), for
  // --start-from-first-posi.
  std::optional<logs::IlcGeoref> ilc_georef;
  // Send the logs' Wi-Fi scans (ipin WIFI, ilc TYPE_WIFI lines; BSSIDs
  // hashed, no SSID); false: as if the phone logged none.
  bool wifi = true;
  // Write the smoothed track (core::SmoothUpdates: each dead-reckoned stretch
  // drawn with the heading offset held 20 s later) instead of the live one
  // (--offline).
  bool smoothed = false;
};

struct ReplaySummary {
  int64_t updates = 0;
  int64_t steps = 0;
  int64_t records = 0;
  int64_t batches = 0;
  int64_t indoor_seconds = 0;
  int64_t outdoor_seconds = 0;
  int64_t unknown_seconds = 0;
  std::vector<std::string> warnings;
  // What the reader took from the log, one line (GnssLogger: data lines per
  // kind and what was skipped); empty for the other formats.
  std::string input_detail;
};

// Reads the log as the SensorBatches a phone would stream (sequence 1, 2,
// ...; the last one has end_of_walk; the --start-from-first-posi anchor rides
// in the batch at its time) and hands each to `sink`; a sink error stops the
// replay. --start is not in the batches: it belongs to the session's opening.
// Native recordings: a line that is not a SensorBatch is skipped with a
// warning naming the line (records counts the batches read);
// start_from_first_posi is INVALID_ARGUMENT (they have no POSI lines).
// GnssLogger logs: malformed lines are skipped with a warning naming the line
// and the field (records counts the records read); start_from_first_posi is
// INVALID_ARGUMENT.
core::StatusOr<ReplaySummary> ReadLogBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink);

// Replays the log through the same path the service uses (batches into a
// session::SessionEngine), calling on_update for every update in time order.
core::StatusOr<ReplaySummary> ReplayOffline(
    const ReplayOptions& options, const std::function<void(const core::NavUpdate&)>& on_update);

// Replays into a CSV file with the stable header.
core::StatusOr<ReplaySummary> ReplayOfflineToCsv(const ReplayOptions& options,
                                                 const std::filesystem::path& out_csv);

}  // namespace seamnav::client
