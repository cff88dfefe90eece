// `seamnav failover`: many simulated walks streamed to a set of replicas
// (one gRPC target naming them all, round-robin), optionally SIGKILLing one
// replica mid-walk, then proof that every walk completed with its stored
// track equal to an uninterrupted run of the same batches.
//
//   seamnav failover --target ipv4:127.0.0.1:5001,127.0.0.1:5002 --walks 200
//                    [--speed X] [--kill-pid PID --kill-after S [--kill-signal 9|15]]
//                    [--seed N]
//
// Each walk is a demo route (sim_batches.h SimulateWalk, routes in turn,
// seeds seed, seed+1, ...) opened with fresh_device and streamed by one
// SessionStream in its own thread, paced at `speed` times real time, the
// walks' starts spread over `ramp_s`. A stream that breaks (its replica
// killed) resumes through the same channel, so on the surviving replica once
// the dead one's lease has expired (SessionStream retries with backoff).
//
// The check, per walk, once every walk has ended:
//   - every batch was acknowledged and the stream closed without error;
//   - the stored session holds every batch (Tracks.ReprocessSession ran them all);
//   - the stored track equals, point for point and byte for byte, an
//     uninterrupted run of the stored batches (ReprocessSession without
//     store: identical_to_stored), and contains every point the walk was
//     answered live (nothing answered was lost or replaced).
// The report gives how many walks broke and resumed, and the time from the
// kill until the last of them had resumed.
#pragma once

#include <cstdint>
#include <string>

#include "core/status.h"

namespace seamnav::client {

struct FailoverOptions {
  std::string target;  // a gRPC target; several replicas: ipv4:HOST:PORT,HOST:PORT
  int walks = 100;
  double speed = 4.0;  // times real time (> 0)
  double ramp_s = 5.0;
  int kill_pid = 0;            // signal this process (a replica on this machine) ...
  double kill_after_s = 20.0;  // ... this long after the first walk started ...
  int kill_signal = 9;         // ... with this (SIGKILL; 15, SIGTERM: a drain)
  uint64_t seed = 1;

  core::Status Validate() const;
};

struct FailoverReport {
  int walks = 0;
  int completed = 0;        // every batch acknowledged, closed cleanly
  int verified = 0;         // stored track equal to the uninterrupted run
  int resumed = 0;          // walks whose stream broke and resumed
  int64_t batches = 0;      // batches streamed (all walks)
  double killed_at_s = -1;  // since the first walk started (-1: no kill)
  int kill_signal = 0;
  double last_resume_after_kill_s = 0;  // kill -> the last broken walk resumed
  double longest_outage_s = 0;          // one stream's break -> its resume
  double wall_s = 0;
  std::string first_failure;  // the first walk's failure, if any

  bool ok() const { return completed == walks && verified == walks; }
  std::string Format() const;
};

core::StatusOr<FailoverReport> RunFailover(const FailoverOptions& options);

}  // namespace seamnav::client
