// Reader for the text logs of Google's GnssLogger app (gnss_log_*.txt; the
// format of the Android Smartphone Decimeter Challenge logs): one record per
// line, "Kind,field,field,...", '#' comments. Only the kinds the navigator
// uses become records; the others are counted and skipped.
//
// The format (sources):
//   - google/gps-measurement-tools, LOGGING_FORMAT.md: the row kinds (Raw,
//     Fix, Nav, NMEA, UncalAccel/Accel, UncalGyro/Gyro, UncalMag/Mag,
//     OrientationDeg, GnssAntennaInfo, Status, Agc), the header lines and the
//     field definitions (sensor utcTimeMillis = elapsedRealtimeNanos + the
//     NTP-estimated boot time).
//   - The app's writer, GNSSLogger/.../FileLogger.java in the same
//     repository: v1.x wrote "# Fix,Provider,Latitude,Longitude,Altitude,
//     Speed,Accuracy,(UTC)TimeInMs", no sensors, and "NMEA,<sentence>,<ms>"
//     with the OnNmeaMessageListener timestamp (UTC milliseconds).
//   - Real logs in Stanford-NavLab/gnss_lib_py data/unit_test: a v2.0.4.2
//     Pixel 4 log of the 2021 Decimeter Challenge (Fix without
//     elapsedRealtimeNanos, calibrated sensors only, "MagXmicroT"), v3.0.6.4
//     Pixel 7 logs (the header below, both calibrated and uncalibrated
//     sensors, providers "GPS"/"FLP"/"NLP"), a 2023 Challenge log whose Mag
//     lines are all zero.
//   - Kaggle, Google Smartphone Decimeter Challenge 2022 data description:
//     AccuracyMeters is the 68% horizontal radius.
//
// Columns. A header comment "# Kind,col,col,..." sets that kind's column
// positions (names matched case-insensitively, older names accepted:
// Latitude, Accuracy, (UTC)TimeInMs, ...). Kinds without a header use the
// newest layout (v3.0.6.4):
//   UncalAccel,utcTimeMillis,elapsedRealtimeNanos,UncalAccel[XYZ]Mps2,Bias[XYZ]Mps2
//   Accel,utcTimeMillis,elapsedRealtimeNanos,Accel[XYZ]Mps2
//   UncalGyro,utcTimeMillis,elapsedRealtimeNanos,UncalGyro[XYZ]RadPerSec,Drift[XYZ]RadPerSec
//   Gyro,utcTimeMillis,elapsedRealtimeNanos,Gyro[XYZ]RadPerSec
//   UncalMag,utcTimeMillis,elapsedRealtimeNanos,UncalMag[XYZ]MicroT,Bias[XYZ]MicroT
//   Mag,utcTimeMillis,elapsedRealtimeNanos,Mag[XYZ]MicroT
//   OrientationDeg,utcTimeMillis,elapsedRealtimeNanos,yawDeg,rollDeg,pitchDeg
//       (roll before pitch; later versions may add CalibrationAccuracy)
//   Fix,Provider,LatitudeDegrees,LongitudeDegrees,AltitudeMeters,SpeedMps,
//       AccuracyMeters,BearingDegrees,UnixTimeMillis,SpeedAccuracyMps,
//       BearingAccuracyDegrees,elapsedRealtimeNanos,VerticalAccuracyMeters,
//       MockLocation,NumberOfUsedSignals,VerticalSpeedAccuracyMps,SolutionType
//   NMEA,<sentence with its commas>,<UTC ms>   (no header in any version)
// The column names carry the units, which are the core's: m/s^2, rad/s, uT,
// degrees.
// A header that lacks a needed column (e.g. another unit) makes that kind
// unusable: its lines are skipped and counted, with one warning (an unusable
// Uncal* kind leaves its sensor to the calibrated copy).
//
// Time base: t_ns is elapsedRealtimeNanos, the phone's monotonic clock.
// Fix lines without it (v1, v2) and NMEA lines carry UTC milliseconds; they
// are mapped through the offset utcTimeMillis - elapsedRealtimeNanos of the
// latest sensor line (UncalAccel ... Mag, OrientationDeg; before the first
// one: of the file's first sensor line).
// A log without sensor lines keeps UTC (ms since the Unix epoch, in ns) as
// its time base.
//
// Which records (decided per log, before the first record, by a scan of the
// file's line kinds):
//   - One stream per sensor: UncalAccel/UncalGyro/UncalMag when the log has
//     them (the navigator calibrates the magnetometer and tracks the gyro
//     bias itself), else Accel/Gyro/Mag; the other copy is skipped (counted
//     in other_copy_skipped), never both. Uncalibrated values are passed as
//     logged, without subtracting the phone's bias/drift estimates; UncalMag
//     carries its bias estimate as MagSample::bias_uT (uncalibrated = true).
//     Mag lines reading exactly (0, 0, 0) are placeholders, not a field: skipped.
//   - Fix lines of the GPS provider ("GPS", v1/v2 "gps") become GnssFix
//     (valid, accuracy_m = AccuracyMeters, utc_s = UnixTimeMillis / 1000;
//     accuracy 0 means unknown); fused/network fixes (FLP, NLP, "fused",
//     "network"), mock locations and fixes not newer than the last are skipped.
//   - NMEA lines become NmeaRecord only when the log has no GPS Fix line:
//     both describe the same receiver epochs (the batch decoder likewise uses
//     NMEA only while a session has sent no GnssFix).
//   - OrientationDeg lines become AttitudeSample (yaw_deg = yawDeg,
//     pitch_deg = pitchDeg, roll_deg = rollDeg, as logged). LOGGING_FORMAT.md:
//     the angles of SensorManager.getOrientation() (of the rotation vector),
//     in degrees; yawDeg is the azimuth, "the angle between the device's y
//     axis and the magnetic north pole", rotation about -z, i.e. the top
//     edge's heading clockwise from magnetic north (written 0..360; -180..180
//     would mean the same), already the core's convention. Pitch is about x,
//     roll about y, with Android's signs (pitch -90 with the top edge
//     straight up, |roll| 90 on the side). Caveat from the same page: with
//     the app's screen in landscape yawDeg is the azimuth plus the screen
//     rotation (90 or 270), and the line does not say so; the reader cannot
//     undo it. Angles beyond +-360 (yaw) or +-180 (pitch, roll) are malformed.
//   - Raw, Status, Nav, Agc, GnssAntennaInfo and unknown kinds: counted,
//     skipped.
// Lines may end in CR LF; blank lines are skipped; a file may start with a
// UTF-8 byte order mark.
//
// Not thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "client/logs/ipin_log.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::logs {

// One NMEA 0183 sentence ("$GPGGA,...*hh") at its time.
struct NmeaRecord {
  int64_t t_ns = 0;
  std::string sentence;
};

using GnssLoggerRecord = std::variant<core::AccelSample, core::GyroSample, core::MagSample,
                                      core::AttitudeSample, core::GnssFix, NmeaRecord>;

enum class GnssLoggerKind : uint8_t {
  kFix,
  kNmea,
  kUncalAccel,
  kAccel,
  kUncalGyro,
  kGyro,
  kUncalMag,
  kMag,
  kRaw,
  kStatus,
  kNav,
  kOrientationDeg,
  kAgc,
  kGnssAntennaInfo,
  kOther,  // any other kind
};
inline constexpr size_t kGnssLoggerKindCount = static_cast<size_t>(GnssLoggerKind::kOther) + 1;
// The kind as written in the log ("UncalAccel"); "other" for kOther.
const char* GnssLoggerKindName(GnssLoggerKind kind);

struct GnssLoggerReadStats {
  int64_t lines = 0;
  int64_t records = 0;
  int64_t comments = 0;  // '#' lines, headers included
  int64_t headers = 0;   // comments that set a kind's columns
  int64_t blank_lines = 0;
  int64_t malformed_lines = 0;  // skipped in lenient mode (see warnings)
  // Data lines by kind, whatever became of them (malformed ones included).
  std::array<int64_t, kGnssLoggerKindCount> lines_by_kind{};
  // Lines of the copy of a sensor not used (Accel/Gyro/Mag when the log has
  // the Uncal* stream; Uncal* without prefer_uncalibrated).
  int64_t other_copy_skipped = 0;
  int64_t fixes_other_provider = 0;  // FLP, NLP, ...
  int64_t fixes_mock = 0;            // MockLocation set
  int64_t fixes_duplicate = 0;       // not newer than the last GPS fix
  int64_t fixes_utc_mapped = 0;      // time from UnixTimeMillis (no elapsedRealtimeNanos)
  int64_t nmea_skipped = 0;          // the log has GPS Fix lines
  int64_t zero_mag_skipped = 0;      // (0, 0, 0) placeholder readings
  int64_t unused_lines = 0;          // Raw, Status, ..., other kinds, unusable layouts
  int64_t lines_of(GnssLoggerKind k) const { return lines_by_kind[static_cast<size_t>(k)]; }
};

// What the scan before the first record found, and the choices made from it.
struct GnssLoggerStreams {
  std::string version;              // "v3.0.6.4" from "# Version: ...", if present
  bool uncalibrated_accel = false;  // records from UncalAccel (else Accel)
  bool uncalibrated_gyro = false;   // UncalGyro (else Gyro)
  bool uncalibrated_mag = false;    // UncalMag (else Mag)
  bool gps_fixes = false;           // the log has GPS-provider Fix lines (NMEA then skipped)
  bool sensor_clock = false;        // a sensor line gives the UTC offset (else UTC time base)
};

struct GnssLoggerReaderOptions {
  // Strict: the first malformed line is an error. Lenient (default): it is
  // skipped, counted and reported as a warning with its line number.
  bool strict = false;
  size_t max_warnings = 20;
  // false: Accel/Gyro/Mag are used even when the log has Uncal* streams.
  bool prefer_uncalibrated = true;
};

class GnssLoggerReader {
 public:
  // Opens the file and scans it for its line kinds (stopping early once
  // everything it looks for is found). NOT_FOUND if it cannot be read.
  static core::StatusOr<GnssLoggerReader> Open(const std::filesystem::path& path,
                                               const GnssLoggerReaderOptions& options = {});
  GnssLoggerReader(GnssLoggerReader&&) noexcept;
  GnssLoggerReader& operator=(GnssLoggerReader&&) noexcept;
  ~GnssLoggerReader();

  // Reads the next record into *out, in file order. Returns false at the end
  // of the file; an error (strict mode, or a read error) names the line.
  core::StatusOr<bool> Next(GnssLoggerRecord* out);

  const GnssLoggerReadStats& stats() const { return stats_; }
  const std::vector<LogWarning>& warnings() const { return warnings_; }
  const GnssLoggerStreams& streams() const { return streams_; }

 private:
  struct Layout {
    bool usable = true;
    std::string problem;             // why not usable
    std::vector<std::string> names;  // column names, [0] the kind
    std::vector<int> column;         // per field of the kind (-1: absent)
  };
  using Layouts = std::array<Layout, kGnssLoggerKindCount>;

  GnssLoggerReader();
  static Layouts DefaultLayouts();
  static Layout MakeLayout(GnssLoggerKind kind, const std::vector<std::string_view>& names);
  // A '#' line: a header sets *layouts; "Version: ..." sets streams_.version.
  // Returns true for a header.
  bool ParseComment(std::string_view line, Layouts* layouts, int64_t line_number);
  void Scan();
  core::StatusOr<bool> ParseLine(std::string_view line, GnssLoggerRecord* out);
  core::StatusOr<bool> ParseSensor(GnssLoggerKind kind, GnssLoggerRecord* out);
  core::StatusOr<bool> ParseOrientation(GnssLoggerRecord* out);
  core::StatusOr<bool> ParseFix(GnssLoggerRecord* out);
  core::StatusOr<bool> ParseNmea(std::string_view line, GnssLoggerRecord* out);
  void Warn(int64_t line, std::string message);

  std::filesystem::path path_;
  std::unique_ptr<LineReader> lines_;
  GnssLoggerReaderOptions options_;
  GnssLoggerReadStats stats_;
  GnssLoggerStreams streams_;
  std::vector<LogWarning> warnings_;
  Layouts layouts_;
  std::array<bool, kGnssLoggerKindCount> unusable_warned_{};
  std::vector<std::string_view> fields_;  // of the line being parsed
  bool have_offset_ = false;
  int64_t utc_minus_elapsed_ns_ = 0;
  bool have_fix_ = false;
  int64_t last_fix_t_ns_ = 0;
};

}  // namespace seamnav::logs
