// Offline replay: runs a recorded log through the navigator and writes the
// track CSV (see track_csv.h).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/navigator.h"
#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::client {

enum class LogFormat { kIpin };

core::StatusOr<LogFormat> ParseLogFormat(const std::string& name);

// "LAT,LON[,FLOOR[,HEADING_DEG]]" -> StartPose, with range checks.
core::StatusOr<core::StartPose> ParseStart(const std::string& text);

struct ReplayOptions {
  LogFormat format = LogFormat::kIpin;
  std::filesystem::path input;
  std::optional<core::StartPose> start;
  // Anchor at the log's first ground-truth point (IPIN POSI), at its time.
  bool start_from_first_posi = false;
  core::NavigatorOptions navigator;
  // The log is cut into batches of this much log time, as a phone sends them.
  int64_t batch_period_ns = 1'000'000'000;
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
};

// Reads the log as the SensorBatches a phone would stream (sequence 1, 2,
// ...; the last one has end_of_walk; the --start-from-first-posi anchor rides
// in the batch at its time) and hands each to `sink`; a sink error stops the
// replay. --start is not in the batches: it belongs to the session's opening.
core::StatusOr<ReplaySummary> ReadLogBatches(
    const ReplayOptions& options, const std::function<core::Status(v1::SensorBatch)>& sink);

// Replays the log through the same path the service uses (batches into a
// wire::SessionEngine), calling on_update for every update in time order.
core::StatusOr<ReplaySummary> ReplayOffline(
    const ReplayOptions& options, const std::function<void(const core::NavUpdate&)>& on_update);

// Replays into a CSV file with the stable header.
core::StatusOr<ReplaySummary> ReplayOfflineToCsv(const ReplayOptions& options,
                                                 const std::filesystem::path& out_csv);

}  // namespace seamnav::client
