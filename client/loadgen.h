// `seamnav loadgen`: many concurrent simulated phones against a server.
//
// Each session is one Navigate stream (gRPC callback API) that opens a
// session and then sends a batch every 1/batch_hz seconds, open loop: the
// send times are fixed in advance, a slow server does not slow the offered
// load, it shows as latency (and as a write queue). The batches are those of
// a simulated outdoor walk at imu_hz (accelerometer, gyroscope and
// magnetometer; GNSS once a second), replayed in a loop with continuing
// times. Sessions are spread over `connections` channels.
//
// Latency: from the moment a batch was due to be sent to the moment its
// BatchUpdate arrived (includes client-side queueing, as an open-loop
// measurement should). Server CPU and RSS are read from /proc when the
// server runs on this machine (server_pid).
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"

namespace seamnav::client {

struct LoadgenOptions {
  std::string server = "127.0.0.1:50051";
  int sessions = 100;
  int connections = 4;
  double imu_hz = 50.0;
  double batch_hz = 1.0;
  double duration_s = 30.0;
  double ramp_s = 5.0;  // sessions start spread over this long
  int server_pid = 0;   // 0: do not measure the server
  uint64_t seed = 1;
  // Only the accelerometer, gyroscope, calibrated magnetometer and GNSS
  // fixes (the storage target's "50 Hz IMU + 1 Hz GNSS"); otherwise the
  // simulated phone's every stream (raw magnetometer with its bias, NMEA,
  // light, proximity, pressure, attitude, Wi-Fi too).
  bool imu_gnss_only = false;

  core::Status Validate() const;
};

struct LoadgenReport {
  int sessions_opened = 0;
  int open_failures = 0;
  int64_t batches_sent = 0;
  int64_t updates = 0;
  int64_t problems = 0;        // updates refusing their batch
  int64_t stream_errors = 0;   // streams that ended with an error
  int64_t unanswered = 0;      // batches sent without an update at the end
  double measured_s = 0.0;     // the steady window (after the ramp)
  double updates_per_s = 0.0;  // in the steady window
  double p50_ms = 0.0, p99_ms = 0.0, p999_ms = 0.0, max_ms = 0.0;
  // The load generator itself, over the steady window.
  double generator_cpu_s = 0.0;
  double generator_cpu_us_per_update = 0.0;
  // Server, over the steady window (0 when not measured).
  double server_cpu_s = 0.0;
  double server_cpu_us_per_update = 0.0;
  double server_rss_mib = 0.0;
  double server_rss_kib_per_session = 0.0;  // (RSS at the end - RSS before) / sessions

  std::string Format() const;
};

core::StatusOr<LoadgenReport> RunLoadgen(const LoadgenOptions& options);

}  // namespace seamnav::client
