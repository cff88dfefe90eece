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
};

struct ReplaySummary {
  int64_t updates = 0;
  int64_t steps = 0;
  int64_t records = 0;
  int64_t indoor_seconds = 0;
  int64_t outdoor_seconds = 0;
  int64_t unknown_seconds = 0;
  std::vector<std::string> warnings;
};

// Replays the log, calling on_update for every update in time order.
core::StatusOr<ReplaySummary> ReplayOffline(
    const ReplayOptions& options, const std::function<void(const core::NavUpdate&)>& on_update);

// Replays into a CSV file with the stable header.
core::StatusOr<ReplaySummary> ReplayOfflineToCsv(const ReplayOptions& options,
                                                 const std::filesystem::path& out_csv);

}  // namespace seamnav::client
