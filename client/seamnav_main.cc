// seamnav: the command line.
//   seamnav replay (--offline | --server HOST:PORT) --format ipin|native|gnsslogger|ilc
//                  --input LOG --out TRACK.csv [--start LAT,LON[,FLOOR[,HEADING_DEG]]]
//                  [--start-from-first-posi] [--map GEOJSON] [--building ID]
//                  [--floor-info FLOOR_INFO.json] [--no-map-matching] [--matcher-seed N]
//   seamnav simulate --server HOST:PORT --route NAME [--seed N] [--rate HZ] [--speed X | --fast]
//                  [--record FILE] [--out TRACK.csv]
//   seamnav eval --track TRACK.csv (--ipin LOG | --truth TRUTH.csv | --reference REF.csv) [--json]
//                (--track and its truth repeated: a set of walks, pooled)
//   seamnav tracks list|get|export|delete --server HOST:PORT ...
//   seamnav maps import|list|find-door --server HOST:PORT ...
//   seamnav plot (--track TRACK.csv | --server HOST:PORT --session ID) -o OUT.svg|OUT.png
//                [--truth FILE] [--map GEOJSON] [--building ID] [--floor N] [--width PX]
//   seamnav failover --target ipv4:HOST:PORT,HOST:PORT --walks N [--kill-pid PID --kill-after S]
//   seamnav loadgen --server HOST:PORT --sessions N --imu-hz 50 --batch-hz B --duration S
//   seamnav health --server HOST:PORT
//   seamnav keys create|list|revoke --server HOST:PORT ...   (an admin key: --api-key or
//                                                            SEAMNAV_API_KEY)
//   seamnav experiment paper-tables [--seeds N] [--seed S]
//   seamnav experiment map-matching [--seeds N] [--seed S] [--heading-error DEG]
//   seamnav experiment carry [--seeds N] [--seed S]
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>

#include "client/eval_cli.h"
#include "client/experiment.h"
#include "client/failover.h"
#include "client/loadgen.h"
#include "client/plot_cli.h"
#include "client/remote.h"
#include "client/replay.h"
#include "client/sim/route.h"
#include "client/simulate.h"
#include "mapformats/floor_plan_geojson.h"
#include "mapformats/floor_plan_image.h"
#include "mapformats/imdf.h"
#include "mapformats/map_geojson.h"
#include "mapformats/png_image.h"
#include "mapformats/zip_archive.h"

namespace {

constexpr const char* kImageReadHelp =
    "how a PNG floor plan's pixels are read (with --georef), comma-separated: "
    "transparent-walkable (transparent pixels are floor, not outside), outside-from-edge (floor "
    "connected to the image's edge is outside the drawn outline), edge-gap-m=M (openings in "
    "the outline narrower than this are closed for that; 3), min-obstacle-m2=A (blocked "
    "specks smaller than this are floor: labels; 0), min-luminance=N (pixels at least "
    "this bright are floor; 240), min-alpha=N (less opaque is transparent; 128)";

// A map file's text: a floor-plan image (a PNG, placed and read by `image`), an IMDF
// archive (a ZIP), or with `floor_plan` a plain
// GeoJSON floor plan (the ILC maps) of level 0 of building `building_id`,
// else the project's schema (docs/map-schema.md).
seamnav::core::StatusOr<seamnav::core::map::Map> ParseMapText(
    std::string_view text, bool floor_plan, const std::string& building_id,
    const std::optional<seamnav::formats::FloorPlanImageImport>& image) {
  if (seamnav::formats::LooksLikePng(text)) {
    if (!image) {
      return seamnav::core::InvalidArgument(
          "the map is a PNG image: give its --georef LAT,LON,ROTATION_DEG,M_PER_PX");
    }
    seamnav::formats::FloorPlanImageImport import = *image;
    import.plan.building_id = building_id.empty() ? "floor-plan" : building_id;
    auto plan = seamnav::formats::ParseFloorPlanImage(text, import);
    if (!plan.ok()) return plan.status();
    return std::move(plan->map);
  }
  if (image) return seamnav::core::InvalidArgument("--georef is for a PNG floor-plan image");
  if (!floor_plan && seamnav::formats::LooksLikeZip(text)) {
    auto entries = seamnav::formats::ReadZip(text);
    if (!entries.ok()) return entries.status();
    auto venue = seamnav::formats::ParseImdf(*entries);
    if (!venue.ok()) return venue.status();
    return std::move(venue->map);
  }
  if (floor_plan) {
    seamnav::formats::FloorPlanImport import;
    import.building_id = building_id.empty() ? "floor-plan" : building_id;
    auto plan = seamnav::formats::ParseFloorPlanGeoJson(text, import);
    if (!plan.ok()) return plan.status();
    return std::move(plan->map);
  }
  return seamnav::formats::ParseMapGeoJson(text);
}

// An indoor map from a file (ParseMapText) or an IMDF venue's folder.
seamnav::core::StatusOr<std::shared_ptr<const seamnav::core::map::IndoorMap>> LoadMap(
    const std::string& path, bool floor_plan = false, const std::string& building_id = "",
    const std::optional<seamnav::formats::FloorPlanImageImport>& image = std::nullopt) {
  seamnav::core::StatusOr<seamnav::core::map::Map> map = seamnav::core::Status::Ok();
  std::error_code ec;
  if (!floor_plan && std::filesystem::is_directory(path, ec)) {
    auto files = seamnav::client::ReadImdfFolder(path);
    if (!files.ok()) return files.status();
    auto venue = seamnav::formats::ParseImdf(*files);
    if (!venue.ok()) return venue.status();
    map = std::move(venue->map);
  } else {
    std::ifstream in(path, std::ios::binary);
    if (!in) return seamnav::core::NotFound("cannot read " + path);
    std::stringstream text;
    text << in.rdbuf();
    map = ParseMapText(text.view(), floor_plan, building_id, image);
  }
  if (!map.ok()) return map.status();
  auto indoor = seamnav::core::map::IndoorMap::Create(std::move(*map));
  if (!indoor.ok()) return indoor.status();
  return std::make_shared<const seamnav::core::map::IndoorMap>(std::move(*indoor));
}

// --georef and --image-read: how a PNG map is placed and read (nullopt
// without --georef). Prints the problem and returns false on bad input.
bool ImageOptions(const char* command, const std::string& georef, const std::string& read,
                  std::optional<seamnav::formats::FloorPlanImageImport>* out) {
  if (georef.empty()) {
    if (read.empty()) return true;
    std::fprintf(stderr, "%s: --image-read needs --georef (a PNG floor-plan image)\n", command);
    return false;
  }
  auto g = seamnav::formats::ParseImageGeoref(georef);
  auto c = seamnav::formats::ParseImageClassification(read);
  for (const seamnav::core::Status& s : {g.status(), c.status()}) {
    if (!s.ok()) {
      std::fprintf(stderr, "%s: %s\n", command, s.message().c_str());
      return false;
    }
  }
  seamnav::formats::FloorPlanImageImport image;
  image.georef = *g;
  image.classes = *c;
  *out = image;
  return true;
}

int RunReplay(bool offline, const std::string& server, const std::string& format,
              const std::string& input, const std::string& out, const std::string& start,
              bool first_posi, const std::string& map_file, const std::string& building,
              bool smoothed, const std::string& floor_info, bool no_map_matching, bool no_wifi,
              bool no_place_vote, const std::string& georef_text, const std::string& image_read,
              std::optional<uint64_t> matcher_seed) {
  using seamnav::client::ReplayOptions;
  if (offline == !server.empty()) {
    std::fprintf(stderr, "seamnav replay: give exactly one of --offline and --server\n");
    return 2;
  }
  ReplayOptions o;
  auto fmt = seamnav::client::ParseLogFormat(format);
  if (!fmt.ok()) {
    std::fprintf(stderr, "seamnav replay: %s\n", fmt.status().message().c_str());
    return 2;
  }
  o.format = *fmt;
  o.input = input;
  if (!start.empty()) {
    auto s = seamnav::client::ParseStart(start);
    if (!s.ok()) {
      std::fprintf(stderr, "seamnav replay: %s\n", s.status().message().c_str());
      return 2;
    }
    o.start = *s;
  }
  o.start_from_first_posi = first_posi;
  o.smoothed = smoothed;
  o.navigator.map_matching = !no_map_matching;
  o.wifi = !no_wifi;
  o.navigator.place_vote = !no_place_vote;
  if (matcher_seed) {
    if (!server.empty()) {
      std::fprintf(stderr,
                   "seamnav replay: --matcher-seed is for --offline (a server's matcher is its "
                   "own)\n");
      return 2;
    }
    o.navigator.matcher.seed = *matcher_seed;
  }
  const bool ilc = o.format == seamnav::client::LogFormat::kIlc;
  std::optional<seamnav::formats::FloorPlanImageImport> image;
  if (!ImageOptions("seamnav replay", georef_text, image_read, &image)) return 2;
  if (!floor_info.empty()) {
    if (!ilc || map_file.empty()) {
      std::fprintf(stderr,
                   "seamnav replay: --floor-info is for --format ilc, with the floor's --map\n");
      return 2;
    }
    // With the floor's image, the waypoints' box is the floor's size around
    // the image centre; with its GeoJSON plan, the plan's bounding box.
    auto georef = image ? seamnav::logs::ReadIlcGeorefAroundCentre(
                              image->georef.centre_lat_deg, image->georef.centre_lon_deg,
                              image->georef.rotation_deg, floor_info)
                        : seamnav::logs::ReadIlcGeoref(map_file, floor_info);
    if (!georef.ok()) {
      std::fprintf(stderr, "seamnav replay: %s\n", georef.status().message().c_str());
      return 1;
    }
    o.ilc_georef = *georef;
  }
  if (!building.empty()) o.building_id = building;
  if (!server.empty()) {
    if (smoothed) {
      std::fprintf(stderr,
                   "seamnav replay: --smoothed is for --offline (with a server: seamnav tracks "
                   "get --smoothed)\n");
      return 2;
    }
    if (!map_file.empty() && floor_info.empty()) {
      // (With --format ilc and --floor-info, --map only places the waypoints
      // on the earth; the server matches the walk to its own imported plan.)
      std::fprintf(stderr, "seamnav replay: --map is for --offline (the server has its maps)\n");
      return 2;
    }
    seamnav::client::RemoteReplayOptions remote;
    remote.server = server;
    if (!building.empty()) remote.building_id = building;
    return seamnav::client::ReplayToServer(o, remote, out);
  }
  if (!map_file.empty()) {
    auto map = LoadMap(map_file, /*floor_plan=*/ilc, building, image);
    if (!map.ok()) {
      std::fprintf(stderr, "seamnav replay: %s\n", map.status().message().c_str());
      return 1;
    }
    o.map = *map;
  }
  auto summary = seamnav::client::ReplayOfflineToCsv(o, out);
  if (!summary.ok()) {
    std::fprintf(stderr, "seamnav replay: %s\n", summary.status().ToString().c_str());
    return 1;
  }
  for (const auto& w : summary->warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (!summary->input_detail.empty()) {
    std::fprintf(stderr, "seamnav replay: %s\n", summary->input_detail.c_str());
  }
  std::fprintf(stderr,
               "seamnav replay: %lld records, %lld updates, %lld steps; seconds indoor %lld, "
               "outdoor %lld, unknown %lld -> %s\n",
               static_cast<long long>(summary->records), static_cast<long long>(summary->updates),
               static_cast<long long>(summary->steps),
               static_cast<long long>(summary->indoor_seconds),
               static_cast<long long>(summary->outdoor_seconds),
               static_cast<long long>(summary->unknown_seconds), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"seamnav: seamless indoor/outdoor pedestrian navigation"};
  app.fallthrough();  // global options (--api-key) after the subcommand too
  app.require_subcommand(1);

  auto* replay = app.add_subcommand("replay", "run a recorded log through the navigator");
  bool offline = false, first_posi = false;
  std::string format = "ipin", input, out, start, replay_server;
  replay->add_flag("--offline", offline, "run the navigator in this process (no server)");
  replay->add_option("--server", replay_server, "stream to a seamnav server at HOST:PORT");
  replay
      ->add_option("--format", format,
                   "log format: ipin (GetSensorData), native (seamnav simulate --record), "
                   "gnsslogger (Google GnssLogger gnss_log_*.txt), ilc (Indoor Location "
                   "Competition 2.0 path files)")
      ->capture_default_str();
  replay->add_option("--input", input, "the recorded log")->required()->check(CLI::ExistingFile);
  replay->add_option("--out", out, "the track CSV to write")->required();
  auto* start_opt =
      replay->add_option("--start", start, "start pose LAT,LON[,FLOOR[,HEADING_DEG]]");
  replay
      ->add_flag("--start-from-first-posi", first_posi,
                 "anchor at the log's first ground-truth point (IPIN POSI, ILC waypoint), "
                 "a point inside the building")
      ->excludes(start_opt);
  std::string replay_map, replay_building;
  replay->add_option(
      "--map", replay_map,
      "indoor map GeoJSON for door observations (--offline; e.g. "
      "maps/demo_campus.geojson, or an IMDF venue's folder or .zip); with --format ilc the "
      "floor's plan (with "
      "--server only to place the waypoints: the server matches the walk to the "
      "plan it imported)");
  replay->add_option("--building", replay_building, "building id hint for door lookup");
  std::string replay_georef;
  replay->add_option("--georef", replay_georef,
                     "a PNG --map's placement: LAT,LON,ROTATION_DEG,M_PER_PX (the image centre, "
                     "its up direction clockwise from north, metres per pixel)");
  std::string replay_image_read;
  replay->add_option("--image-read", replay_image_read, kImageReadHelp);
  std::string replay_floor_info;
  bool no_map_matching = false;
  replay->add_option("--floor-info", replay_floor_info,
                     "ILC floor_info.json: with --format ilc, --map is the floor's plain GeoJSON "
                     "plan (geojson_map.json) and places the log's waypoints on the earth");
  replay->add_flag("--no-map-matching", no_map_matching,
                   "dead reckoning only, even where the map has a floor plan");
  std::optional<uint64_t> matcher_seed;
  replay->add_option("--matcher-seed", matcher_seed,
                     "the map matcher's random numbers start from this seed (--offline; the "
                     "tracks are as reproducible as with the default seed, the figures show how "
                     "much they owe to it)");
  bool no_wifi = false, no_place_vote = false;
  replay->add_flag("--no-place-vote", no_place_vote,
                   "do not count being inside a floor plan's footprint as indoor evidence");
  replay->add_flag("--no-wifi", no_wifi, "leave the log's Wi-Fi scans out (as if it had none)");
  bool replay_smoothed = false;
  replay->add_flag("--smoothed", replay_smoothed,
                   "write the smoothed track: each dead-reckoned stretch drawn with the heading "
                   "offset held 20 s later (--offline; default: the live track)");

  auto* simulate =
      app.add_subcommand("simulate", "stream a simulated walk through a server and score it live");
  seamnav::client::SimulateOptions sim;
  bool fast = false;
  std::string record, sim_out;
  simulate->add_option("--server", sim.server, "the seamnav server, HOST:PORT")
      ->capture_default_str();
  simulate->add_option("--route", sim.route, "demo route")
      ->required()
      ->check(CLI::IsMember(seamnav::sim::DemoRouteNames()));
  simulate->add_option("--seed", sim.seed, "simulation seed")->capture_default_str();
  simulate->add_option("--rate", sim.imu_rate_hz, "IMU (accelerometer, gyroscope) rate, Hz")
      ->capture_default_str()
      ->check(CLI::Range(10.0, 1000.0));
  auto* speed_opt =
      simulate
          ->add_option("--speed", sim.speed, "pace at this multiple of real time (1: real time)")
          ->check(CLI::PositiveNumber);
  simulate->add_flag("--fast", fast, "send as fast as the server answers (default)")
      ->excludes(speed_opt);
  simulate->add_option("--record", record,
                       "write the stream (SensorBatch JSON lines) to FILE and its truth to "
                       "FILE.truth.csv");
  simulate->add_option("--out", sim_out, "write the stored track CSV here");
  simulate->add_flag("!--no-door-start", sim.door_start,
                     "indoor_corridor: start from a start fix, not from door 103");

  auto* eval = app.add_subcommand("eval", "score a track CSV against ground truth");
  seamnav::client::EvalCommandOptions eval_options;
  std::vector<std::string> eval_tracks, eval_ipin, eval_truth, eval_reference;
  eval->add_option("--track", eval_tracks,
                   "the track CSV (seamnav replay / simulate --out); repeat for a set of walks")
      ->required()
      ->check(CLI::ExistingFile);
  auto* ipin_opt =
      eval->add_option("--ipin", eval_ipin, "an IPIN log: its POSI lines (one per --track)")
          ->check(CLI::ExistingFile);
  auto* truth_opt = eval->add_option("--truth", eval_truth,
                                     "a simulator truth file, simulate --record (one per --track)")
                        ->check(CLI::ExistingFile);
  auto* reference_opt =
      eval->add_option("--reference", eval_reference,
                       "reference points t_s,lat_deg,lon_deg[,floor] (one per --track)")
          ->check(CLI::ExistingFile);
  std::vector<std::string> eval_ilc;
  std::string eval_ilc_map, eval_ilc_floor_info;
  auto* ilc_opt =
      eval->add_option("--ilc", eval_ilc, "an ILC 2.0 path file: its waypoints (one per --track)")
          ->check(CLI::ExistingFile);
  eval->add_option("--map", eval_ilc_map, "with --ilc: the floor's geojson_map.json")
      ->check(CLI::ExistingFile);
  eval->add_option("--floor-info", eval_ilc_floor_info, "with --ilc: the floor's floor_info.json")
      ->check(CLI::ExistingFile);
  ipin_opt->excludes(truth_opt)->excludes(reference_opt)->excludes(ilc_opt);
  truth_opt->excludes(reference_opt)->excludes(ilc_opt);
  reference_opt->excludes(ilc_opt);
  eval->add_flag("--json", eval_options.json, "one JSON object instead of text");

  auto* experiment = app.add_subcommand("experiment", "regenerate the paper's experiments");
  experiment->require_subcommand(1);
  auto* tables = experiment->add_subcommand(
      "paper-tables", "Tables III and IV of Zeng et al. 2018 on seeded simulated walks");
  int seeds = 5;
  uint64_t seed = 1;
  tables->add_option("--seeds", seeds, "number of seeded runs averaged per row")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  tables->add_option("--seed", seed, "first seed")->capture_default_str();
  auto* map_matching = experiment->add_subcommand(
      "map-matching",
      "the demo campus's indoor routes started with a wrong heading, dead reckoned and "
      "map-matched on the campus with floor plans");
  auto* carry = experiment->add_subcommand(
      "carry",
      "the demo campus's routes with the phone held ahead, sideways, in a pocket and in a "
      "swinging hand, started "
      "without a heading, with the carrying position estimated and without");
  carry->add_option("--seeds", seeds, "number of seeded runs averaged per row")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  carry->add_option("--seed", seed, "first seed")->capture_default_str();
  double heading_error_deg = 90.0;
  map_matching->add_option("--seeds", seeds, "number of seeded runs averaged per row")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  map_matching->add_option("--seed", seed, "first seed")->capture_default_str();
  map_matching
      ->add_option("--heading-error", heading_error_deg, "added to the start heading, degrees")
      ->capture_default_str()
      ->check(CLI::Range(-180.0, 180.0));

  std::string server = "127.0.0.1:50051";
  auto add_server = [&](CLI::App* cmd) {
    cmd->add_option("--server", server, "the seamnav server, HOST:PORT")->capture_default_str();
  };

  auto* tracks = app.add_subcommand("tracks", "stored sessions and their tracks");
  tracks->require_subcommand(1);
  auto* tracks_list = tracks->add_subcommand("list", "list sessions, newest first");
  std::string device;
  int limit = 100;
  add_server(tracks_list);
  tracks_list->add_option("--device", device, "only this device");
  tracks_list->add_option("--limit", limit, "at most this many")->capture_default_str();
  auto* tracks_get = tracks->add_subcommand("get", "print a track as CSV");
  std::string session;
  int64_t from_t_ns = 0, to_t_ns = 0;
  double speed = 0.0;
  add_server(tracks_get);
  tracks_get->add_option("--session", session, "session id")->required();
  auto* from_opt = tracks_get->add_option("--from-t-ns", from_t_ns, "window start (device clock)");
  auto* to_opt = tracks_get->add_option("--to-t-ns", to_t_ns, "window end (device clock)");
  tracks_get->add_option("--speed", speed, "replay at this multiple of real time (0: at once)");
  bool tracks_smoothed = false;
  tracks_get->add_flag("--smoothed", tracks_smoothed,
                       "the smoothed track (each dead-reckoned stretch drawn with the heading "
                       "offset held 20 s later); default: the live track");
  auto* tracks_export = tracks->add_subcommand("export", "export a track as GPX, GeoJSON or CSV");
  std::string export_format = "gpx", export_out;
  add_server(tracks_export);
  tracks_export->add_option("--session", session, "session id")->required();
  tracks_export->add_option("--format", export_format, "gpx, geojson or csv")
      ->capture_default_str();
  tracks_export->add_option("--out", export_out, "file to write")->required();
  tracks_export->add_flag("--smoothed", tracks_smoothed, "the smoothed track (as tracks get)");

  auto* tracks_delete =
      tracks->add_subcommand("delete", "delete a session, its raw batches and track (admin)");
  add_server(tracks_delete);
  tracks_delete->add_option("--session", session, "session id")->required();

  auto* maps = app.add_subcommand("maps", "indoor maps");
  maps->require_subcommand(1);
  auto* maps_import = maps->add_subcommand(
      "import",
      "import a map: a seamnav.map/1 document (docs/map-schema.md), a level's plain GeoJSON "
      "floor plan or floor-plan image (--format floor-plan, e.g. an ILC 2020 geojson_map.json, "
      "or a PNG with --georef) for map matching, or "
      "an IMDF venue (--format imdf, its folder or .zip archive)");
  seamnav::client::MapImport map_import;
  std::string map_format = "seamnav";
  add_server(maps_import);
  maps_import->add_option("--file", map_import.file, "the GeoJSON file (imdf: the folder or .zip)")
      ->required()
      ->check(CLI::ExistingPath);
  maps_import
      ->add_option("--format", map_format,
                   "seamnav (seamnav.map/1), floor-plan (a floor outline and obstacle "
                   "polygons, or a PNG image with --georef; needs --building and --level) or "
                   "imdf (an IMDF folder or .zip)")
      ->check(CLI::IsMember({"seamnav", "floor-plan", "imdf"}))
      ->capture_default_str();
  maps_import->add_option("--building", map_import.building_id,
                          "floor-plan: the building id (an existing building gets the level's "
                          "plan added; otherwise a new building)");
  maps_import->add_option("--level", map_import.level, "floor-plan: the level index (0 ground)");
  std::string map_georef;
  maps_import->add_option("--georef", map_georef,
                          "floor-plan from a PNG image: LAT,LON,ROTATION_DEG,M_PER_PX (the image "
                          "centre, its up direction clockwise from north, metres per pixel)");
  std::string map_image_read;
  maps_import->add_option("--image-read", map_image_read, kImageReadHelp);
  maps_import->add_option("--building-name", map_import.building_name,
                          "floor-plan: a new building's name");
  maps_import->add_option("--level-name", map_import.level_name,
                          "floor-plan: the level's name as signed");
  auto* maps_list = maps->add_subcommand("list", "list buildings");
  add_server(maps_list);
  auto* maps_find = maps->add_subcommand("find-door", "look a door up by its text");
  std::string door_text, building;
  int floor = 0;
  add_server(maps_find);
  maps_find->add_option("--text", door_text, "what the door says, e.g. \"Room 112\"")->required();
  auto* building_opt = maps_find->add_option("--building", building, "building id hint");
  auto* floor_opt = maps_find->add_option("--floor", floor, "level hint");

  auto* health = app.add_subcommand("health", "exit 0 when the server is SERVING");
  add_server(health);

  auto* keys = app.add_subcommand("keys", "API keys (takes an admin key)");
  keys->require_subcommand(1);
  auto* keys_create = keys->add_subcommand("create", "make a key; printed once on stdout");
  std::string key_tenant, key_role, key_label, key_id;
  add_server(keys_create);
  keys_create->add_option("--role", key_role, "device, viewer or admin")
      ->required()
      ->check(CLI::IsMember({"device", "viewer", "admin"}));
  keys_create->add_option("--tenant", key_tenant, "tenant id (default: the caller's)");
  keys_create->add_option("--label", key_label, "a note, e.g. who holds the key");
  auto* keys_list = keys->add_subcommand("list", "list keys (never their secrets)");
  add_server(keys_list);
  auto* keys_revoke = keys->add_subcommand("revoke", "revoke a key by its id");
  add_server(keys_revoke);
  keys_revoke->add_option("--key-id", key_id, "the key's id (keys list)")->required();

  std::string api_key;
  app.add_option("--api-key", api_key,
                 "API key for the server commands (default: env SEAMNAV_API_KEY, or the file "
                 "SEAMNAV_API_KEY_FILE names)");
  std::string tls_ca, tls_cert, tls_key;
  app.add_option("--tls-ca", tls_ca,
                 "speak TLS to the server, trusting this PEM CA (env SEAMNAV_TLS_CA)");
  app.add_option("--tls-cert", tls_cert,
                 "client certificate for mutual TLS, PEM (env SEAMNAV_TLS_CERT)");
  app.add_option("--tls-key", tls_key, "its private key, PEM (env SEAMNAV_TLS_KEY)");

  seamnav::client::PlotCommandOptions plot_options;
  auto* plot = seamnav::client::AddPlotCommand(app, &plot_options);

  seamnav::client::FailoverOptions fail;
  auto* failover = app.add_subcommand(
      "failover",
      "simulated walks over several replicas, one SIGKILLed mid-walk: every stored track must "
      "equal an uninterrupted run (deploy/README.md)");
  failover
      ->add_option("--target", fail.target,
                   "gRPC target naming every replica, e.g. ipv4:127.0.0.1:5001,127.0.0.1:5002")
      ->required();
  failover->add_option("--walks", fail.walks, "concurrent simulated walks")->capture_default_str();
  failover->add_option("--speed", fail.speed, "times real time")->capture_default_str();
  failover->add_option("--ramp", fail.ramp_s, "seconds over which the walks start")
      ->capture_default_str();
  failover->add_option("--kill-pid", fail.kill_pid, "signal this replica's process ...");
  failover
      ->add_option("--kill-signal", fail.kill_signal, "... with 9 (SIGKILL) or 15 (SIGTERM) ...")
      ->capture_default_str();
  failover->add_option("--kill-after", fail.kill_after_s, "... this many seconds in")
      ->capture_default_str();
  failover->add_option("--seed", fail.seed, "first walk's seed")->capture_default_str();

  seamnav::client::LoadgenOptions load;
  auto* loadgen = app.add_subcommand(
      "loadgen", "open-loop load of many simulated phones against a server (BENCHMARKS.md)");
  loadgen->add_option("--server", load.server, "HOST:PORT")->capture_default_str();
  loadgen->add_option("--sessions", load.sessions, "concurrent sessions")->capture_default_str();
  loadgen->add_option("--connections", load.connections, "gRPC connections")->capture_default_str();
  loadgen->add_option("--imu-hz", load.imu_hz, "accelerometer, gyroscope and magnetometer rate")
      ->capture_default_str();
  loadgen->add_option("--batch-hz", load.batch_hz, "batches per second per session")
      ->capture_default_str();
  loadgen->add_option("--duration", load.duration_s, "measured seconds (after the ramp)")
      ->capture_default_str();
  loadgen->add_option("--ramp", load.ramp_s, "seconds over which the sessions start")
      ->capture_default_str();
  loadgen->add_option("--server-pid", load.server_pid,
                      "the server's pid, to read its CPU time and RSS from /proc");
  loadgen->add_option("--seed", load.seed, "simulated walk seed")->capture_default_str();
  loadgen->add_flag("--imu-gnss-only", load.imu_gnss_only,
                    "send only the accelerometer, gyroscope, calibrated magnetometer and GNSS "
                    "fixes (no raw magnetometer, NMEA, light, proximity, pressure, attitude or "
                    "Wi-Fi)");

  CLI11_PARSE(app, argc, argv);
  // Every channel the commands open reads them (client::Connect).
  if (!api_key.empty()) setenv("SEAMNAV_API_KEY", api_key.c_str(), 1);
  if (!tls_ca.empty()) setenv("SEAMNAV_TLS_CA", tls_ca.c_str(), 1);
  if (!tls_cert.empty()) setenv("SEAMNAV_TLS_CERT", tls_cert.c_str(), 1);
  if (!tls_key.empty()) setenv("SEAMNAV_TLS_KEY", tls_key.c_str(), 1);
  namespace c = seamnav::client;
  if (replay->parsed()) {
    return RunReplay(offline, replay_server, format, input, out, start, first_posi, replay_map,
                     replay_building, replay_smoothed, replay_floor_info, no_map_matching, no_wifi,
                     no_place_vote, replay_georef, replay_image_read, matcher_seed);
  }
  if (simulate->parsed()) {
    sim.record = record;
    sim.out_csv = sim_out;
    if (fast) sim.speed = 0.0;
    return c::RunSimulate(sim);
  }
  if (eval->parsed()) {
    eval_options.tracks.assign(eval_tracks.begin(), eval_tracks.end());
    eval_options.ipin.assign(eval_ipin.begin(), eval_ipin.end());
    eval_options.truth.assign(eval_truth.begin(), eval_truth.end());
    eval_options.reference.assign(eval_reference.begin(), eval_reference.end());
    eval_options.ilc.assign(eval_ilc.begin(), eval_ilc.end());
    eval_options.ilc_map = eval_ilc_map;
    eval_options.ilc_floor_info = eval_ilc_floor_info;
    return c::RunEval(eval_options);
  }
  if (tracks_list->parsed()) return c::TracksList(server, device, limit);
  if (tracks_get->parsed()) {
    return c::TracksGet(
        server, session, from_opt->count() ? std::optional<int64_t>(from_t_ns) : std::nullopt,
        to_opt->count() ? std::optional<int64_t>(to_t_ns) : std::nullopt, speed, tracks_smoothed);
  }
  if (tracks_export->parsed()) {
    return c::TracksExport(server, session, export_format, export_out, tracks_smoothed);
  }
  if (tracks_delete->parsed()) return c::TracksDelete(server, session);
  if (maps_import->parsed()) {
    map_import.floor_plan = map_format == "floor-plan";
    map_import.imdf = map_format == "imdf";
    std::optional<seamnav::formats::FloorPlanImageImport> image;
    if (!ImageOptions("seamnav maps import", map_georef, map_image_read, &image)) return 2;
    if (image) map_import.image = *image;
    if (map_import.floor_plan && map_import.building_id.empty()) {
      std::fprintf(stderr, "seamnav maps import: --format floor-plan needs --building\n");
      return 2;
    }
    if (!map_import.floor_plan &&
        (!map_import.building_id.empty() || !map_import.building_name.empty() ||
         !map_import.level_name.empty() || maps_import->count("--level") > 0)) {
      std::fprintf(stderr,
                   "seamnav maps import: --building, --level, --building-name and --level-name "
                   "are for --format floor-plan\n");
      return 2;
    }
    return c::MapsImport(server, map_import);
  }
  if (maps_list->parsed()) return c::MapsList(server);
  if (maps_find->parsed()) {
    return c::MapsFindDoor(
        server, door_text,
        building_opt->count() ? std::optional<std::string>(building) : std::nullopt,
        floor_opt->count() ? std::optional<int>(floor) : std::nullopt);
  }
  if (health->parsed()) return c::Health(server);
  if (keys_create->parsed()) return c::KeysCreate(server, key_tenant, key_role, key_label);
  if (keys_list->parsed()) return c::KeysList(server);
  if (keys_revoke->parsed()) return c::KeysRevoke(server, key_id);
  if (plot->parsed())
    return c::RunPlot(
        plot_options,
        [&](const std::string& p, bool floor_plan)
            -> seamnav::core::StatusOr<std::shared_ptr<const seamnav::core::map::IndoorMap>> {
          std::optional<seamnav::formats::FloorPlanImageImport> image;
          if (!ImageOptions("seamnav plot", plot_options.georef, plot_options.image_read, &image)) {
            return seamnav::core::InvalidArgument("bad --georef or --image-read");
          }
          return LoadMap(p, floor_plan, "", image);
        });
  if (failover->parsed()) {
    auto report = c::RunFailover(fail);
    if (!report.ok()) {
      std::fprintf(stderr, "seamnav failover: %s\n", report.status().ToString().c_str());
      return 2;
    }
    std::fputs(report->Format().c_str(), stdout);
    return report->ok() ? 0 : 1;
  }
  if (loadgen->parsed()) {
    auto report = c::RunLoadgen(load);
    if (!report.ok()) {
      std::fprintf(stderr, "seamnav loadgen: %s\n", report.status().ToString().c_str());
      return 2;
    }
    std::fputs(report->Format().c_str(), stdout);
    return report->stream_errors == 0 && report->open_failures == 0 ? 0 : 1;
  }
  if (carry->parsed()) {
    auto t = seamnav::client::RunCarryExperiment(seeds, seed);
    if (!t.ok()) {
      std::fprintf(stderr, "seamnav experiment: %s\n", t.status().ToString().c_str());
      return 1;
    }
    std::fputs(seamnav::client::FormatCarryTable(*t).c_str(), stdout);
    return 0;
  }
  if (map_matching->parsed()) {
    auto t = seamnav::client::RunMapMatchingExperiment(seeds, seed, heading_error_deg);
    if (!t.ok()) {
      std::fprintf(stderr, "seamnav experiment: %s\n", t.status().ToString().c_str());
      return 1;
    }
    std::fputs(seamnav::client::FormatMapMatchingTable(*t).c_str(), stdout);
    return 0;
  }
  if (tables->parsed()) {
    auto t = seamnav::client::RunPaperTables(seeds, seed);
    if (!t.ok()) {
      std::fprintf(stderr, "seamnav experiment: %s\n", t.status().ToString().c_str());
      return 1;
    }
    std::fputs(seamnav::client::FormatPaperTables(*t).c_str(), stdout);
    return 0;
  }
  return 2;
}
