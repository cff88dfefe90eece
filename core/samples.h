// Typed phone samples as the core consumes them. Time is int64 nanoseconds on
// one monotonic clock per session (the device's); units are in the names.
// Body frame: the phone's sensor frame (Android convention: x right, y up the
// screen, z out of the screen). Accelerometer samples include gravity.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

namespace seamnav::core {

struct AccelSample {
  int64_t t_ns = 0;
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();  // specific force incl. gravity
};

struct GyroSample {
  int64_t t_ns = 0;
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();
};

struct MagSample {
  int64_t t_ns = 0;
  Eigen::Vector3d mag_uT = Eigen::Vector3d::Zero();
  // Android's hard-iron estimate for uncalibrated samples, when the phone gives it.
  std::optional<Eigen::Vector3d> bias_uT;
  // True for the raw (uncalibrated) field, which the navigator calibrates
  // itself; false for a field the phone already calibrated (Android
  // TYPE_MAGNETIC_FIELD, IPIN MAGN lines).
  bool uncalibrated = false;
};

struct LightSample {
  int64_t t_ns = 0;
  double lux = 0.0;
};

// Proximity: Android reports a distance (cm); many phones only report 0 (near)
// or their maximum range (far). The paper treats > 0 as "far" (uncovered).
struct ProximitySample {
  int64_t t_ns = 0;
  double distance_cm = 0.0;
};

struct PressureSample {
  int64_t t_ns = 0;
  double pressure_hPa = 0.0;
};

// Device orientation from the phone's own fusion (Android rotation vector or
// IPIN AHRS lines): yaw clockwise from north, pitch, roll in degrees.
struct AttitudeSample {
  int64_t t_ns = 0;
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
};

// One Wi-Fi scan: the access points a phone saw, without identifiers (each
// BSSID only as a salted hash made on the phone; no SSID), their signal and
// channel. t_ns: when the scan completed.
struct WifiAccessPoint {
  uint64_t bssid_hash = 0;
  double rssi_dbm = 0.0;
  int32_t frequency_mhz = 0;
};
struct WifiScan {
  int64_t t_ns = 0;
  std::vector<WifiAccessPoint> access_points;
};

// One GNSS position fix, from NMEA or an Android Location. Quality fields are
// optional because sources differ: NMEA gives HDOP, Android an accuracy radius.
struct GnssFix {
  int64_t t_ns = 0;
  bool valid = false;
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  std::optional<double> alt_m;
  std::optional<double> hdop;
  std::optional<double> accuracy_m;  // Android: 68% horizontal radius
  std::optional<int> satellites_used;
  std::optional<int> satellites_visible;
  std::optional<double> speed_mps;
  std::optional<double> course_deg;  // clockwise from true north
  std::optional<double> utc_s;       // UTC time of the fix, seconds since the Unix epoch
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(t_ns, valid, lat_deg, lon_deg, alt_m, hdop, accuracy_m, satellites_used, satellites_visible,
       speed_mps, course_deg, utc_s);
  }
};

}  // namespace seamnav::core
