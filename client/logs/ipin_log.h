// Reader for GetSensorData logfiles, the IPIN competition format
// (Torres-Sospedra et al., IPIN 2023 Track 3): one sample per line,
// "TYPE;AppTimestamp(s);SensorTimestamp(s);values...", '%' comments.
//
// Time base: every record's t_ns is on the log's AppTimestamp clock (the
// common clock of all lines, POSI included). For inertial, magnetic,
// pressure and light lines the sample spacing comes from SensorTimestamp,
// which the sensor sets exactly: t = App(first of that type) +
// (Sensor - Sensor(first of that type)). GNSS lines carry the fix's UTC time
// in SensorTimestamp; it becomes GnssFix::utc_s. Repeated fixes (each fix
// appears twice) and fixes older than the last one are dropped.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "client/logs/line_reader.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::logs {

// A ground-truth waypoint (IPIN POSI line).
struct TruthPoint {
  int64_t t_ns = 0;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  int floor = 0;
  int building = 0;
};

// One access point of a Wi-Fi scan (WIFI line; the lines of one scan share
// their AppTimestamp). The BSSID is handed on to be hashed before it leaves
// the client (wire::BatchBuilder::AddWifiReading); the SSID is not read.
struct WifiReading {
  int64_t t_ns = 0;
  std::string bssid;
  int32_t frequency_mhz = 0;
  double rssi_dbm = 0.0;
};

using LogRecord = std::variant<core::AccelSample, core::GyroSample, core::MagSample,
                               core::LightSample, core::ProximitySample, core::PressureSample,
                               core::AttitudeSample, core::GnssFix, TruthPoint, WifiReading>;

struct LogWarning {
  int64_t line = 0;
  std::string message;
};

struct IpinReadStats {
  int64_t lines = 0;
  int64_t records = 0;
  int64_t comments = 0;
  int64_t unknown_lines = 0;    // BLE4, SOUN, ... : skipped
  int64_t gnss_duplicates = 0;  // repeated or older fixes: dropped
  int64_t malformed_lines = 0;  // skipped in lenient mode (see warnings)
};

struct IpinReaderOptions {
  // Strict: the first malformed line is an error. Lenient (default): it is
  // skipped, counted and reported as a warning with its line number.
  bool strict = false;
  size_t max_warnings = 20;
};

class IpinReader {
 public:
  static core::StatusOr<IpinReader> Open(const std::filesystem::path& path,
                                         const IpinReaderOptions& options = {});

  // Reads the next record into *out. Returns false at the end of the file;
  // an error (strict mode, or an unreadable file) names the line.
  core::StatusOr<bool> Next(LogRecord* out);

  const IpinReadStats& stats() const { return stats_; }
  const std::vector<LogWarning>& warnings() const { return warnings_; }

  // Parses one line; exposed for tests. Returns false for lines that carry no
  // record (comments, unknown types, duplicate fixes).
  core::StatusOr<bool> ParseLine(std::string_view line, LogRecord* out);

 private:
  IpinReader() = default;
  struct Clock {
    bool set = false;
    double app0_s = 0.0;
    double sensor0_s = 0.0;
    int64_t ToNs(double app_s, double sensor_s);
  };

  std::unique_ptr<LineReader> lines_;
  IpinReaderOptions options_;
  IpinReadStats stats_;
  std::vector<LogWarning> warnings_;
  Clock accel_clock_, gyro_clock_, mag_clock_, pressure_clock_, light_clock_, prox_clock_,
      ahrs_clock_;
  double last_fix_utc_s_ = -1.0;
};

// Reads a whole file, calling on_record for each record in file order.
core::Status ReadIpinFile(const std::filesystem::path& path,
                          const std::function<void(const LogRecord&)>& on_record,
                          IpinReadStats* stats = nullptr,
                          std::vector<LogWarning>* warnings = nullptr,
                          const IpinReaderOptions& options = {});

}  // namespace seamnav::logs
