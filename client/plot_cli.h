// `seamnav plot`: reads a track (a file, or a stored session from a server),
// optionally its ground truth and an indoor map, and draws the picture of
// plot.h.
//
//   seamnav plot (--track TRACK.csv | --server HOST:PORT --session ID) -o OUT.svg|OUT.png
//                [--truth FILE | --ilc WALK.txt --floor-info floor_info.json]
//                [--map MAP.geojson | --floor-plan PLAN.geojson] [--building ID] [--floor N]
//                [--width PX]
//
// Inputs:
//   --track    the track CSV of `seamnav replay`, `simulate --out` or
//              `tracks get` (read by eval_cli.h ReadTrackCsv);
//   --server/--session   a stored session, fetched with Tracks.GetTrack;
//   --truth    what `seamnav eval` scores against, recognised by its first
//              line: a CSV whose first cell is t_s or a number is a
//              simulator truth file (`simulate --record`) or a reference CSV
//              (ReadTruthCsv); anything else is read as an IPIN log's POSI
//              lines (ReadIpinTruth);
//   --ilc      an ILC 2020 path file's waypoints as the truth, placed on the
//              earth by --floor-plan and --floor-info (ReadIlcTruth);
//   --map      an indoor map GeoJSON (docs/map-schema.md), e.g.
//              maps/demo_campus.geojson, its level outlines and obstacles
//              drawn as a floor plan; without it the plan shows only the
//              track and the truth;
//   --floor-plan  a plain GeoJSON floor plan (mapformats/floor_plan_geojson.h:
//              the ILC geojson_map.json files, what floor-plan tools export),
//              as `maps import --format floor-plan` reads it, drawn as level 0.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "client/eval.h"
#include "client/plot.h"
#include "core/map/indoor_map.h"
#include "core/status.h"

namespace seamnav::client {

struct PlotCommandOptions {
  std::filesystem::path track;  // empty: fetch server/session
  std::string server;           // HOST:PORT
  std::string session;
  std::filesystem::path truth;       // empty: none
  std::filesystem::path map;         // empty: none
  std::filesystem::path floor_plan;  // empty: none (excludes map)
  std::filesystem::path ilc;         // ILC walk whose waypoints are the truth
  std::filesystem::path floor_info;  // with ilc
  // A PNG floor_plan's --georef and --image-read (mapformats/floor_plan_image.h).
  std::string georef, image_read;
  std::string building;  // empty: every building near the track
  std::optional<int> floor;
  PlotOptions plot;
};

// Registers the "plot" subcommand, filling *options when it is parsed.
CLI::App* AddPlotCommand(CLI::App& app, PlotCommandOptions* options);

// Any truth input of `seamnav eval`, recognised by the file's first line
// (see above).
core::StatusOr<std::vector<EvalTruthPoint>> ReadAnyTruth(const std::filesystem::path& path);

// Reads an indoor map file (GeoJSON; with floor_plan a plain GeoJSON floor
// plan); supplied by the executable, which may be built without a GeoJSON
// reader.
using MapLoader = std::function<core::StatusOr<std::shared_ptr<const core::map::IndoorMap>>(
    const std::string& path, bool floor_plan)>;

// The command: prints where the picture went and its figures to stdout,
// errors to stderr. Exit code 0, 2 for bad usage, 1 when an input cannot be
// read or the picture cannot be written.
int RunPlot(const PlotCommandOptions& options, const MapLoader& load_map);

}  // namespace seamnav::client
