// Reader for the path files of the Microsoft Indoor Location Competition 2.0
// (ILC 2.0, Microsoft Research; sample data and format description MIT
// licensed, Copyright (c) 2017-2020 XYZ10, Inc.; https://aka.ms/location20).
//
// One record per line, tab separated, the first column the time in Unix
// milliseconds (SensorEvent.timestamp for sensors, system time for scans):
//   t_ms  TYPE_ACCELEROMETER               x y z accuracy          (m/s^2)
//   t_ms  TYPE_GYROSCOPE                   x y z accuracy          (rad/s)
//   t_ms  TYPE_MAGNETIC_FIELD              x y z accuracy          (uT, Android-calibrated)
//   t_ms  TYPE_MAGNETIC_FIELD_UNCALIBRATED x y z bx by bz accuracy
//                                          (uT, raw + Android's hard-iron bias)
//   t_ms  TYPE_ROTATION_VECTOR             x y z accuracy  (unit-quaternion vector part)
//   t_ms  TYPE_WAYPOINT                    x y             (m, floor-plan frame)
//   t_ms  TYPE_WIFI  ssid bssid rssi frequency last_seen_ms (dBm, MHz; the SSID
//                                          is not read)
// Header and footer lines start with '#' ("#\tstartTime:...", "#\tBrand:...").
// Other types (TYPE_BEACON, TYPE_*_UNCALIBRATED of the inertial
// sensors, ...) are counted and skipped. The body frame is Android's (x right,
// y up the screen, z out of the screen), the same as core/samples.h.
//
// Time: t_ns = t_ms * 1e6, so every record of a file is on one clock (the
// Unix epoch). Records keep file order; the sensors are interleaved in time
// order in the files, and no reordering is done.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/geo/wgs84.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::logs {

// A ground-truth position labelled by the surveyor on the floor plan.
struct IlcWaypoint {
  int64_t t_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
};

// One access point of a Wi-Fi scan (TYPE_WIFI; the lines of one scan share
// their time). last_seen_ns: when the phone last heard it (Android's
// ScanResult timestamp, on the same Unix clock); a scan lists APs it heard
// earlier too. The BSSID is handed on to be hashed on the client.
struct IlcWifiReading {
  int64_t t_ns = 0;
  std::string bssid;
  double rssi_dbm = 0.0;
  int32_t frequency_mhz = 0;
  int64_t last_seen_ns = 0;
};

// Android's rotation vector: the vector part of the unit quaternion that
// rotates the body frame into East-North-Up (x sin(theta/2), ...).
struct IlcRotationVector {
  int64_t t_ns = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
};

// The '#' lines that describe the recording (empty when absent).
struct IlcHeader {
  int64_t start_ms = 0;
  int64_t end_ms = 0;
  std::string site_id;
  std::string floor_name;
  std::string brand;
  std::string model;
};

struct IlcReadStats {
  int64_t lines = 0;
  int64_t records = 0;
  int64_t comments = 0;         // '#' lines
  int64_t unknown_lines = 0;    // types this reader does not read: skipped
  int64_t malformed_lines = 0;  // skipped when IlcReadOptions::skip_malformed
};

struct IlcReadOptions {
  // false (default): the first malformed line of a known type is an error that
  // names its line number. true: such lines are counted and skipped, and the
  // first max_warnings are kept as messages.
  bool skip_malformed = false;
  size_t max_warnings = 20;
};

struct IlcLog {
  IlcHeader header;
  std::vector<core::AccelSample> accel;
  std::vector<core::GyroSample> gyro;
  // TYPE_MAGNETIC_FIELD: Android's calibrated field (bias_uT empty).
  std::vector<core::MagSample> mag;
  // TYPE_MAGNETIC_FIELD_UNCALIBRATED: the raw field, bias_uT = Android's
  // hard-iron estimate at that sample (raw - bias = Android's calibrated field).
  std::vector<core::MagSample> mag_uncalibrated;
  std::vector<IlcRotationVector> rotation_vector;
  std::vector<IlcWaypoint> waypoints;
  std::vector<IlcWifiReading> wifi;
  IlcReadStats stats;
  std::vector<std::string> warnings;  // "line N: ..." for skipped malformed lines
};

// Where an ILC floor is on the earth. Waypoints are metres east and north of
// the south-west corner of the bounding box of every coordinate of the
// floor's geojson_map.json, and floor_info.json's map_info.width/height are
// that box's size in metres (checked on the ILC 2020 sample floors: every
// waypoint inside the outline, none in a shop). So
//   lon = lon_min + x / width * (lon_max - lon_min), and lat likewise with y.
struct IlcGeoref {
  double lon_min = 0.0, lat_min = 0.0, lon_max = 0.0, lat_max = 0.0;  // degrees
  double width_m = 0.0, height_m = 0.0;
  core::geo::Geodetic ToGeodetic(double x_m, double y_m) const;
};
// From the two files' text. INVALID_ARGUMENT naming the file and the field.
core::StatusOr<IlcGeoref> ParseIlcGeoref(std::string_view geojson_map, std::string_view floor_info);
// For a floor-plan image of the floor centred on (lat, lon): the box of
// floor_info's size around that centre (the ILC floor images cover the box).
core::StatusOr<IlcGeoref> IlcGeorefAroundCentre(double centre_lat_deg, double centre_lon_deg,
                                                std::string_view floor_info);
// The same from the file, for an image placed with rotation_deg: it must be
// north-up (0), as the ILC images are. INVALID_ARGUMENT otherwise.
core::StatusOr<IlcGeoref> ReadIlcGeorefAroundCentre(double centre_lat_deg, double centre_lon_deg,
                                                    double rotation_deg,
                                                    const std::filesystem::path& floor_info);
// From the two files (NotFound when one cannot be read).
core::StatusOr<IlcGeoref> ReadIlcGeoref(const std::filesystem::path& geojson_map,
                                        const std::filesystem::path& floor_info);

// A whole file's bytes. NotFound "cannot open <what><path>", DataLoss on a
// read error.
core::StatusOr<std::string> ReadWholeFile(const std::filesystem::path& path,
                                          std::string_view what = "");

// Parses a whole path file. Errors: NotFound (cannot open), DataLoss (read
// error), InvalidArgument "line N: ..." for a malformed line (unless skipped).
core::StatusOr<IlcLog> ReadIlcLog(const std::filesystem::path& path,
                                  const IlcReadOptions& options = {});

// The same from text in memory (for tests and for callers that hold the file).
core::StatusOr<IlcLog> ParseIlcLog(std::string_view text, const IlcReadOptions& options = {});

}  // namespace seamnav::logs
