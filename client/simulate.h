// `seamnav simulate`: a simulated phone (client/sim) walks one of the demo
// routes and streams its sensors through a real seamnav server, printing the
// live error against the ground truth and, at the end, the same figures as
// `seamnav eval` (eval_cli.h).
//
//   seamnav simulate --server HOST:PORT --route NAME [--seed N] [--rate HZ]
//                    [--speed X | --fast] [--record FILE] [--out TRACK.csv]
//
// The stream. SimulateWalk() (sim_batches.h) cuts the walk into batches of
// one second of phone time; the session is opened with fresh_device (the run
// depends on nothing stored earlier) and no start. The start travels in the
// first batch, at its first sample's time, so that the batches alone hold the
// whole walk:
//   - indoor_corridor starts in front of door 103 (Building A, ground floor):
//     batch 1 carries a DoorObservation with the text "103" (building
//     "building-a", floor 0) and the server starts the walk at that door
//     (the map's right-hand-traffic start pose). If the server does not apply
//     it (no map, no match, another door), the session is abandoned, the
//     reason printed, and the walk is streamed again from a start fix;
//   - every other route: batch 1 carries an Anchor with the walker's true
//     pose at the first sample (sim_batches.h SimulatedWalk::start: position,
//     floor, heading, 0.5 m).
//
// The recording (--record FILE), the project's native format:
//   FILE             one seamnav.v1.SensorBatch per line in proto3 JSON
//                    (google::protobuf::util::MessageToJsonString), exactly the
//                    batches streamed, in order; `seamnav replay --format
//                    native --input FILE` reads it back (replay.h).
//   FILE.truth.csv   the ground truth beside it, one row per simulator truth
//                    record (a tick per second and a row per step), columns
//                    kTruthCsvHeader (eval_cli.h documents them); `seamnav
//                    eval --truth FILE.truth.csv` scores a track against it.
// The truth is a separate CSV rather than JSON lines of its own so that the
// recording stays a plain stream of SensorBatches and the truth opens in any
// spreadsheet or plotting tool; both use the phone's clock (t_ns / t_s).
//
// Pacing: speed 0 (--fast, the default) sends as fast as the service
// acknowledges (a window of unacknowledged batches, SessionStream); speed X
// sends batch k when X times real time has reached its end.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "client/eval.h"
#include "client/sim/simulator.h"
#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::client {

struct SimulateOptions {
  std::string server = "127.0.0.1:50051";  // HOST:PORT
  std::string route = "mixed";             // sim::DemoRouteNames()
  uint64_t seed = 1;
  double imu_rate_hz = 50.0;  // accelerometer and gyroscope (sim::SimOptions::imu_rate_hz)
  double speed = 0.0;         // 0: as fast as possible; > 0: multiple of real time
  int64_t batch_period_ns = 1'000'000'000;
  // Start indoor_corridor from door 103 (else from a start fix, like the others).
  bool door_start = true;
  std::filesystem::path record;   // empty: no recording
  std::filesystem::path out_csv;  // empty: no track CSV (Tracks.ExportTrack CSV)
  std::string device_id = "seamnav-simulate";
  int max_inflight = 8;
  // A live line every this much walk time; <= 0: none.
  double progress_period_s = 10.0;

  // INVALID_ARGUMENT naming the option.
  core::Status Validate() const;
};

// A walk ready to stream: its batches (the start in batch 1) and its truth.
struct PreparedWalk {
  std::vector<v1::SensorBatch> batches;
  std::vector<sim::GroundTruth> truth;
  std::optional<std::string> door_text;  // set: batch 1 carries this door observation
  v1::StartFix start;                    // the true pose at the first sample
};

// The door the route starts in front of ("103" for indoor_corridor), if any.
std::optional<std::string> StartDoorText(const std::string& route);

// SimulateWalk() plus the start in batch 1 (a door observation when
// door_start and the route has a start door, else an anchor).
core::StatusOr<PreparedWalk> PrepareWalk(const SimulateOptions& options, bool door_start);

// Writes FILE (JSON lines) and FILE.truth.csv.
core::Status WriteRecording(const std::filesystem::path& file,
                            const std::vector<v1::SensorBatch>& batches,
                            const std::vector<sim::GroundTruth>& truth);
std::filesystem::path TruthPathFor(const std::filesystem::path& recording);
core::Status WriteTruthCsv(const std::filesystem::path& path,
                           const std::vector<sim::GroundTruth>& truth);

// Conversions for the scorer (eval.h).
std::vector<EvalTruthPoint> ToEvalTruth(const std::vector<sim::GroundTruth>& truth);
EvalTrackPoint ToEvalTrack(const v1::TrackPoint& p);

struct SimulateResult {
  std::string session_id;
  std::string start;  // "door 103" or "start fix"
  // The server's answer to the door observation, if one was sent: applied,
  // or (start "start fix") the refusal that made the walk fall back.
  std::optional<v1::DoorMatch> door;
  PreparedWalk walk;                 // what was streamed
  std::vector<v1::TrackPoint> live;  // every point of every BatchUpdate, in order
  Evaluation evaluation;             // live track against the truth
  int64_t refused_batches = 0;
  int64_t dropped_samples = 0;
  int reconnects = 0;
  double wall_s = 0.0;
};

// Runs the walk against the server. `progress` receives the human-readable
// lines (the live error, the door outcome); may be empty.
core::StatusOr<SimulateResult> Simulate(const SimulateOptions& options,
                                        const std::function<void(const std::string&)>& progress);

// The command: progress and summary on stdout, errors on stderr. Exit code
// 0, 2 for bad options, 1 when the walk could not be streamed or written.
int RunSimulate(const SimulateOptions& options);

}  // namespace seamnav::client
