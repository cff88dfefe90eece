// seamnav-loadgen: many concurrent simulated phones against a seamnav server.
//   seamnav-loadgen --server HOST:PORT --sessions N --imu-hz 50 --batch-hz B --duration S
//                   [--connections C] [--ramp S] [--server-pid PID]
#include <CLI/CLI.hpp>

#include <cstdio>

#include "bench/loadgen/loadgen.h"

int main(int argc, char** argv) {
  seamnav::client::LoadgenOptions o;
  CLI::App app{"seamnav-loadgen: open-loop load of simulated phones against a seamnav server"};
  app.add_option("--server", o.server, "HOST:PORT")->capture_default_str();
  app.add_option("--sessions", o.sessions, "concurrent sessions")->capture_default_str();
  app.add_option("--connections", o.connections, "gRPC connections")->capture_default_str();
  app.add_option("--imu-hz", o.imu_hz, "accelerometer/gyroscope/magnetometer rate")
      ->capture_default_str();
  app.add_option("--batch-hz", o.batch_hz, "batches per second per session")->capture_default_str();
  app.add_option("--duration", o.duration_s, "measured seconds (after the ramp)")
      ->capture_default_str();
  app.add_option("--ramp", o.ramp_s, "seconds over which sessions start")->capture_default_str();
  app.add_option("--server-pid", o.server_pid, "the server's pid, to read its CPU and RSS");
  app.add_option("--seed", o.seed, "simulated walk seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  auto report = seamnav::client::RunLoadgen(o);
  if (!report.ok()) {
    std::fprintf(stderr, "seamnav-loadgen: %s\n", report.status().message().c_str());
    return 2;
  }
  std::fputs(report->Format().c_str(), stdout);
  return report->stream_errors == 0 && report->open_failures == 0 ? 0 : 1;
}
