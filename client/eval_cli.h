// `seamnav eval`: reads a track and its ground truth from files, scores them
// with Evaluate() (eval.h) and reports the figures as text or JSON.
//
//   seamnav eval --track TRACK.csv (--ipin LOG | --truth TRUTH.csv | --reference REF.csv) [--json]
//   seamnav eval --track A.csv --track B.csv ... --ipin A.txt --ipin B.txt ...   (a set of walks)
//
// Inputs. All times are seconds on the clock track and truth share (the
// device clock of a simulated walk, an IPIN log's AppTimestamp).
//   track      the `seamnav replay` CSV (track_csv.h); columns are found by
//              their header names, so the shorter `seamnav tracks get` CSV
//              reads too. Used: t_s, lat_deg, lon_deg, floor, mode,
//              step_count, accuracy_m; empty cells are "not known".
//   --ipin     a GetSensorData (IPIN) log: its POSI lines (position, floor).
//   --ilc      an Indoor Location Competition 2.0 path file: its
//              TYPE_WAYPOINT lines, placed on the earth by the floor's
//              --map geojson_map.json and --floor-info floor_info.json
//              (client/logs/ilc_log.h IlcGeoref); every second of an ILC walk
//              is indoors (the walks are inside a mall), so the mode is scored
//              too. The first waypoint, the replay's start, is scored as well.
//   --truth    the simulator truth file `seamnav simulate --record FILE`
//              writes beside the recording (FILE.truth.csv, kTruthCsvHeader).
//   --reference a CSV of reference points t_s,lat_deg,lon_deg[,floor], with
//              or without that header line; with a header, the optional
//              truth-file columns (mode, step_count, distance_m, trigger)
//              are used too.
//
// The simulator truth file, one row per GroundTruth record (client/sim
// simulator.h: a tick every second and a row at every completed step), in
// time order, '.' decimals, empty cells for "not known":
//   t_s          device time, s (9 decimals: exact nanoseconds)
//   lat_deg, lon_deg   WGS84 of the walker
//   floor        level index (0 ground)
//   mode         "indoor" (inside a building) or "outdoor" (open sky, near a
//                building, the semi-open passage)
//   step_count   completed steps since the start
//   distance_m   walked since the start, m
//   trigger      "tick" or "step" (step rows are not scored for position)
//   east_m, north_m, height_m   campus ENU metres, walking surface height
//   heading_deg  walking direction, clockwise from true north
//   environment  open, near_building, semi_open, indoor
//   zone         the campus zone's name (commas replaced by ';')
//   activity     standing, walking, stairs, lift, ... (sim::ActivityName)
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "client/eval.h"
#include "client/logs/ilc_log.h"
#include "core/status.h"

namespace seamnav::client {

inline constexpr const char* kTruthCsvHeader =
    "t_s,lat_deg,lon_deg,floor,mode,step_count,distance_m,trigger,east_m,north_m,height_m,"
    "heading_deg,environment,zone,activity";

// The track CSV. INVALID_ARGUMENT names the line and the column of the first
// malformed row; FAILED_PRECONDITION without a t_s column.
core::StatusOr<std::vector<EvalTrackPoint>> ReadTrackCsv(const std::filesystem::path& path);

// The POSI lines of an IPIN log (position and floor, nothing else).
core::StatusOr<std::vector<EvalTruthPoint>> ReadIpinTruth(const std::filesystem::path& path);

// The waypoints of an ILC path file as truth (indoor, no floor).
core::StatusOr<std::vector<EvalTruthPoint>> ReadIlcTruth(const std::filesystem::path& path,
                                                         const logs::IlcGeoref& georef);

// A truth file or a reference CSV. require_header: the first line must be a
// header naming t_s, lat_deg and lon_deg (the --truth file); otherwise a
// first line of numbers is read as data in the order t_s,lat_deg,lon_deg
// [,floor].
core::StatusOr<std::vector<EvalTruthPoint>> ReadTruthCsv(const std::filesystem::path& path,
                                                         bool require_header);

// The report: one labelled line per figure (text), or one JSON object whose
// absent figures are null (metres, seconds, shares in [0, 1]).
std::string FormatEvaluationText(const Evaluation& e);
std::string FormatEvaluationJson(const Evaluation& e);

struct EvalCommandOptions {
  // One or more tracks, each with its truth: exactly one of ipin, truth and
  // reference is given, with as many files as tracks, paired in order.
  std::vector<std::filesystem::path> tracks;
  std::vector<std::filesystem::path> ipin, truth, reference, ilc;
  // For ilc: the floor's geojson_map.json and floor_info.json.
  std::filesystem::path ilc_map, ilc_floor_info;
  bool json = false;
};

// The command: prints the report to stdout. With several tracks: a line per
// walk, then the pooled figures (PoolEvaluations); JSON {"walks": [...],
// "all": {...}} with each walk's "track" path. Exit code 0, 2 for bad usage,
// 1 when a file cannot be read or scored (the reason, naming the file, on
// stderr).
int RunEval(const EvalCommandOptions& options);

}  // namespace seamnav::client
