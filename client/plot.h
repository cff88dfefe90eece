// Pictures of a walk (`seamnav plot`): the estimated track, and its ground
// truth when known, drawn over an indoor map's rooms, corridors and doors,
// with an error-over-time strip beneath. One drawing routine renders either
// an SVG document or a PNG image (cairo), chosen by the output file's
// extension.
//
// What the picture shows, top to bottom:
//   - a title line: the input's name, distance walked along the track and
//     its duration; with truth, the mean / 75th percentile / final position
//     error and the share of seconds in the right mode (eval.h Evaluate());
//   - a legend;
//   - the plan, north up, equal scale in both axes, in a local ENU frame (the
//     chosen building's origin when a map is given, else the first positioned
//     track point): the level's floor plan (walkable outlines in white,
//     obstacles such as shops and pillars grey over them), the rooms of one level (numbered where
//     the number fits; the level links, stairs, lifts and escalators, light blue), corridors as
//     bands, doors as dots (doors that are not room doors, such as
//     entrances, labelled where there is room); the truth as a thin grey line; the track coloured
//     by mode (indoor, outdoor, unknown), faded and dashed where the track is on another level; the
//     track's starts (a door start, labelled with the door, when the start lies on a door of the
//     map, else "start"), its end, and every switch between indoor and outdoor, each marked with a
//     symbol and labelled; a scale bar in metres and a north arrow in the emptiest corner;
//   - the error strip: position error against the truth (m) over the time
//     since the track's first point (s), the background shaded by the true
//     mode and a band on top with the estimated mode; without truth, only the
//     estimated mode.
//
// Inputs are the rows `seamnav eval` reads (eval.h, eval_cli.h): the track's
// t_ns, lat/lon, floor and mode; the truth's position, floor and, from
// simulator truth, indoor/outdoor. The map is core::map's model (e.g. parsed
// from GeoJSON, mapformats/map_geojson.h). Outdoor paths are not part of
// the map schema (docs/map-schema.md), so outdoors the plan shows only the
// track and the truth.
//
// Starts. The track CSV does not say where a position came from, so starts
// are found in the track: its first positioned point and every later point
// that jumps away from the one before (further than 10 m and than 4 m/s
// times the time between them: a new anchor). A start within
// door_start_radius_m of a door of the map (on the same level when both know
// it) is a door start: the service starts a door walk at the door's position
// (core/map/start_pose.h).
//
// RenderPlot is a pure function of its arguments apart from writing the one
// output file; thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "client/eval.h"
#include "core/map/indoor_map.h"
#include "core/status.h"

namespace seamnav::client {

// The mode colours (sRGB, 0-255): lines in the plan, shading in the strip.
struct PlotRgb {
  uint8_t r = 0, g = 0, b = 0;
};
inline constexpr PlotRgb kPlotIndoorRgb{204, 102, 0};    // #cc6600, orange
inline constexpr PlotRgb kPlotOutdoorRgb{0, 102, 204};   // #0066cc, blue
inline constexpr PlotRgb kPlotUnknownRgb{153, 51, 153};  // #993399, purple
inline constexpr PlotRgb kPlotTruthRgb{102, 102, 102};   // #666666, grey

enum class PlotFormat { kSvg, kPng };

// The format for a file name: ".svg" or ".png" (any case); INVALID_ARGUMENT
// naming the file otherwise.
core::StatusOr<PlotFormat> PlotFormatFor(const std::filesystem::path& out);

struct PlotInput {
  // The first words of the title: a file name or "session ID".
  std::string title;
  // Sorted by time. Rows without lat/lon are not drawn but keep their mode
  // in the strip; at least one row must have a position.
  std::vector<EvalTrackPoint> track;
  // Optional (empty: no truth). Sorted by time, on the track's clock.
  std::vector<EvalTruthPoint> truth;
  // Optional; must outlive the call.
  const core::map::Map* map = nullptr;
};

struct PlotOptions {
  std::filesystem::path out;  // .svg or .png
  int width_px = 1200;        // the picture's width; its height follows from the plan
  // Draw only this building's rooms and use its origin as the frame
  // (default: every building near the track, the first building's origin).
  std::optional<std::string> building_id;
  // The level whose rooms are drawn (default: the one the track spends most
  // time on; rows without a floor count as level 0).
  std::optional<int> floor;
  double corridor_width_m = 2.5;     // corridors are centre lines in the map
  double door_start_radius_m = 2.0;  // a start this close to a door is a door start

  // INVALID_ARGUMENT naming the option: width outside [400, 8000], a
  // non-positive or non-finite width or radius, a bad extension.
  core::Status Validate() const;
};

// Something marked in the plan, in the plot frame.
struct PlotMark {
  int64_t t_ns = 0;
  double east_m = 0.0;
  double north_m = 0.0;
  std::string label;  // "door 103", "start", "indoor", "outdoor"
};

struct PlotSummary {
  int width_px = 0;
  int height_px = 0;
  int floor = 0;                         // the level drawn
  double distance_m = 0.0;               // along the positioned track
  double duration_s = 0.0;               // first to last track row
  int64_t first_t_ns = 0;                // the first track row; the picture counts time from it
  std::optional<Evaluation> evaluation;  // with truth
  std::vector<PlotMark> starts;          // door starts and other starts
  std::vector<PlotMark> mode_switches;   // label: the new mode
  int rooms_drawn = 0;
  // Rings of the level's floor plans (Building::floor_plans) drawn.
  int plan_outlines_drawn = 0;
  int plan_obstacles_drawn = 0;
  // Image floor plans: rectangles of pixel runs (floor and blocked) drawn.
  int plan_image_runs_drawn = 0;
};

// Draws the picture into options.out. Errors: INVALID_ARGUMENT for bad
// options, unsorted rows or an unknown building; FAILED_PRECONDITION when no
// track row has a position; DATA_LOSS when the file cannot be written (the
// message names the file and cairo's reason).
core::StatusOr<PlotSummary> RenderPlot(const PlotInput& input, const PlotOptions& options);

}  // namespace seamnav::client
