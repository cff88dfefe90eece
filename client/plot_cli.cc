#include "client/plot_cli.h"

#include <cstdio>
#include <cstdlib>
#include <fstream>

#include "client/client.h"
#include "client/eval_cli.h"
#include "client/logs/ilc_log.h"
#include "client/simulate.h"
#include "core/numeric.h"
#include "mapformats/floor_plan_image.h"

namespace seamnav::client {
namespace {

core::StatusOr<std::vector<EvalTrackPoint>> FetchTrack(const std::string& server,
                                                       const std::string& session) {
  v1::GetTrackRequest request;
  request.set_session_id(session);
  auto points = GetTrack(Connect(server), request);
  if (!points.ok()) return points.status();
  std::vector<EvalTrackPoint> track;
  track.reserve(points->size());
  for (const auto& p : *points) track.push_back(ToEvalTrack(p));
  return track;
}

}  // namespace

CLI::App* AddPlotCommand(CLI::App& app, PlotCommandOptions* o) {
  auto* plot = app.add_subcommand(
      "plot", "draw a track (and its truth) over the indoor map as an SVG or PNG picture");
  auto* track = plot->add_option_function<std::string>(
                        "--track", [o](const std::string& v) { o->track = v; },
                        "the track CSV (seamnav replay, simulate --out, tracks get)")
                    ->check(CLI::ExistingFile);
  auto* server = plot->add_option("--server", o->server,
                                  "fetch the track of --session from this server, HOST:PORT");
  auto* session = plot->add_option("--session", o->session, "the stored session to draw");
  track->excludes(server)->excludes(session);
  server->needs(session);
  session->needs(server);
  plot->add_option_function<std::string>(
          "-o,--out", [o](const std::string& v) { o->plot.out = v; },
          "the picture to write: FILE.svg or FILE.png")
      ->required();
  auto* truth =
      plot->add_option_function<std::string>(
              "--truth", [o](const std::string& v) { o->truth = v; },
              "ground truth: simulator truth CSV (simulate --record), reference CSV or IPIN log")
          ->check(CLI::ExistingFile);
  auto* ilc = plot->add_option_function<std::string>(
                      "--ilc", [o](const std::string& v) { o->ilc = v; },
                      "ground truth: the waypoints of an ILC 2020 path file (needs --floor-plan "
                      "and --floor-info)")
                  ->check(CLI::ExistingFile);
  auto* floor_info = plot->add_option_function<std::string>(
                             "--floor-info", [o](const std::string& v) { o->floor_info = v; },
                             "ILC floor_info.json: places --ilc's waypoints on the earth")
                         ->check(CLI::ExistingFile);
  auto* map = plot->add_option_function<std::string>(
                      "--map", [o](const std::string& v) { o->map = v; },
                      "indoor map GeoJSON to draw under the track (e.g. maps/demo_campus.geojson), "
                      "or an IMDF venue's folder or .zip")
                  ->check(CLI::ExistingPath);
  auto* floor_plan = plot->add_option_function<std::string>(
                             "--floor-plan", [o](const std::string& v) { o->floor_plan = v; },
                             "a plain GeoJSON floor plan to draw under the track (e.g. an ILC "
                             "geojson_map.json), as maps import --format floor-plan reads it")
                         ->check(CLI::ExistingFile);
  auto* georef = plot->add_option_function<std::string>(
      "--georef", [o](const std::string& v) { o->georef = v; },
      "with a PNG --floor-plan: LAT,LON,ROTATION_DEG,M_PER_PX (its centre, up direction "
      "clockwise from north, metres per pixel)");
  plot->add_option_function<std::string>(
          "--image-read", [o](const std::string& v) { o->image_read = v; },
          "with a PNG --floor-plan: how its pixels are read, as for maps import")
      ->needs(georef);
  georef->needs(floor_plan);
  truth->excludes(ilc);
  map->excludes(floor_plan);
  ilc->needs(floor_info)->needs(floor_plan);
  floor_info->needs(ilc);
  plot->add_option("--building", o->building, "draw only this building of the map");
  plot->add_option_function<int>(
      "--floor", [o](const int& v) { o->floor = v; },
      "the level whose rooms are drawn (default: where the track spends most time)");
  plot->add_option("--width", o->plot.width_px, "picture width, px")
      ->capture_default_str()
      ->check(CLI::Range(400, 8000));
  return plot;
}

core::StatusOr<std::vector<EvalTruthPoint>> ReadAnyTruth(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return core::NotFound("cannot read " + path.string());
  std::string line;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") != std::string::npos) break;
  }
  const std::string first_cell = line.substr(0, line.find(','));
  bool csv = false;
  if (line.find(',') != std::string::npos) {
    if (first_cell.find("t_s") != std::string::npos) {
      csv = true;
    } else {
      char* end = nullptr;
      std::strtod(first_cell.c_str(), &end);
      csv = end != first_cell.c_str();
    }
  }
  if (csv) return ReadTruthCsv(path, /*require_header=*/false);
  return ReadIpinTruth(path);
}

int RunPlot(const PlotCommandOptions& options, const MapLoader& load_map) {
  auto fail = [](int code, const std::string& why) {
    std::fprintf(stderr, "seamnav plot: %s\n", why.c_str());
    return code;
  };
  if (options.track.empty() == options.server.empty()) {
    return fail(2, "give either --track FILE or --server HOST:PORT --session ID");
  }
  if (options.server.empty() != options.session.empty()) {
    return fail(2, "--server and --session go together");
  }
  PlotOptions plot = options.plot;
  if (!options.building.empty()) plot.building_id = options.building;
  plot.floor = options.floor;
  if (auto s = plot.Validate(); !s.ok()) return fail(2, s.message());

  PlotInput input;
  auto track = options.track.empty() ? FetchTrack(options.server, options.session)
                                     : ReadTrackCsv(options.track);
  if (!track.ok()) return fail(1, track.status().message());
  input.track = std::move(*track);
  input.title =
      options.track.empty() ? "session " + options.session : options.track.filename().string();
  if (!options.truth.empty()) {
    auto truth = ReadAnyTruth(options.truth);
    if (!truth.ok()) return fail(1, truth.status().message());
    input.truth = std::move(*truth);
  }
  if (!options.ilc.empty()) {
    if (options.floor_plan.empty() || options.floor_info.empty()) {
      return fail(2, "--ilc needs --floor-plan and --floor-info");
    }
    // With the floor's image, the waypoints' box is the floor's size around
    // the image centre; with its GeoJSON plan, the plan's bounding box.
    auto georef = [&]() -> core::StatusOr<logs::IlcGeoref> {
      if (options.georef.empty())
        return logs::ReadIlcGeoref(options.floor_plan, options.floor_info);
      auto g = formats::ParseImageGeoref(options.georef);
      if (!g.ok()) return g.status();
      return logs::ReadIlcGeorefAroundCentre(g->centre_lat_deg, g->centre_lon_deg, g->rotation_deg,
                                             options.floor_info);
    }();
    if (!georef.ok()) return fail(1, georef.status().message());
    auto truth = ReadIlcTruth(options.ilc, *georef);
    if (!truth.ok()) return fail(1, truth.status().message());
    input.truth = std::move(*truth);
  }
  std::shared_ptr<const core::map::IndoorMap> map;
  if (!options.map.empty() && !options.floor_plan.empty()) {
    return fail(2, "give --map or --floor-plan, not both");
  }
  if (!options.map.empty() || !options.floor_plan.empty()) {
    const bool plan = !options.floor_plan.empty();
    auto loaded = load_map((plan ? options.floor_plan : options.map).string(), plan);
    if (!loaded.ok()) return fail(1, loaded.status().message());
    map = *loaded;
    input.map = &map->map();
  } else if (plot.building_id) {
    return fail(2, "--building needs --map or --floor-plan");
  }

  auto summary = RenderPlot(input, plot);
  if (!summary.ok()) return fail(1, summary.status().message());
  const auto& s = *summary;
  std::printf(
      "seamnav plot: %s (%d x %d px): level %d, %.0f m in %.0f s, %d rooms drawn, floor plan: %d "
      "outlines, %d obstacles%s\n",
      plot.out.c_str(), s.width_px, s.height_px, s.floor, s.distance_m, s.duration_s, s.rooms_drawn,
      s.plan_outlines_drawn, s.plan_obstacles_drawn,
      s.plan_image_runs_drawn > 0
          ? (", an image of " + std::to_string(s.plan_image_runs_drawn) + " pixel runs").c_str()
          : "");
  // Times as in the picture: seconds after the first track row.
  auto list = [&](const std::vector<PlotMark>& marks) {
    std::string out;
    for (const auto& m : marks) {
      out += (out.empty() ? "" : ", ") + m.label + " at " +
             core::StrFormat("%.0f s", static_cast<double>(m.t_ns - s.first_t_ns) * 1e-9);
    }
    return out.empty() ? std::string("none") : out;
  };
  std::printf("  starts: %s\n  mode switches: %s\n", list(s.starts).c_str(),
              list(s.mode_switches).c_str());
  if (s.evaluation && s.evaluation->position && s.evaluation->position->points > 0) {
    const auto& p = *s.evaluation->position;
    std::printf("  error against the truth: mean %.2f m, p75 %.2f m, final %.2f m (%d points)\n",
                p.mean_m, p.p75_m, p.final_m, p.points);
  }
  if (s.evaluation && s.evaluation->mode) {
    std::printf("  mode right in %.1f%% of %d s\n", 100.0 * s.evaluation->mode->accuracy(),
                s.evaluation->mode->seconds);
  }
  return 0;
}

}  // namespace seamnav::client
