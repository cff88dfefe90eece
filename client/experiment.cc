#include "client/experiment.h"

#include <cmath>
#include <cstdio>
#include <optional>

#include "client/eval.h"
#include "client/sim/campus.h"
#include "client/sim/demo_map.h"
#include "client/sim/route.h"
#include "client/sim/simulator.h"
#include "core/geo/wgs84.h"
#include "core/numeric.h"

namespace seamnav::client {

core::StatusOr<WalkScore> RunSimulatedWalk(const SimulatedWalkOptions& options) {
  auto route = sim::DemoRoute(options.route);
  if (!route.ok()) return route.status();
  const sim::Campus campus = sim::DemoCampus();
  sim::SimOptions so;
  // The phone reports its raw field only: the navigator calibrates it
  // (eqs. 8-14) from a short calibration turn at the start.
  so.mag.output = sim::MagOutput::kUncalibrated;
  so.mag.report_bias = false;
  so.motion.calibration_dance_s = 15.0;
  so.motion.carry = options.carry;
  so.motion.walker.hold_yaw_deg = options.hold_yaw_deg;
  so.motion.pocket_from_s = options.pocket_from_s;
  if (options.carry != sim::Carry::kHandFlat || options.hold_yaw_deg != 0.0) {
    so.mag.output = sim::MagOutput::kCalibrated;
    so.motion.calibration_dance_s = 0.0;
  }
  auto simulator = sim::Simulator::Create(campus, *route, so, options.seed);
  if (!simulator.ok()) return simulator.status();

  auto nav = core::Navigator::Create(options.navigator);
  if (!nav.ok()) return nav.status();
  if (options.indoor_map) nav->SetIndoorMap(options.indoor_map);
  // The walk starts where the calibration turn ended: the walker's pose there
  // is the start fix (as a door fix would be), and only the walk is scored.
  bool walking = false;
  auto start_at = [&](const sim::GroundTruth& g) {
    core::StartPose start;
    start.lat_deg = g.lat_deg;
    start.lon_deg = g.lon_deg;
    start.floor = g.level;
    if (options.start_heading) {
      start.heading_deg =
          core::geo::Wrap360(core::geo::RadToDeg(g.heading_rad) + options.start_heading_error_deg);
    }
    start.accuracy_m = 0.5;
    nav->SetStart(start);
  };
  std::vector<TrackPoint> track;
  std::vector<TruthPoint> truth;
  std::vector<TruthPoint> covered_truth;  // semi-open and indoor points
  double distance_m = 0.0;
  std::vector<core::NavUpdate> updates;
  simulator->Run(
      [&](const sim::Sample& s) {
        std::visit(
            [&](const auto& d) {
              using T = std::decay_t<decltype(d)>;
              if constexpr (!std::is_same_v<T, sim::NmeaSentence>) nav->Add(d);
            },
            s.data);
        nav->TakeUpdates(&updates);
        for (const auto& u : updates) {
          if (walking && u.lat_deg && u.lon_deg)
            track.push_back({u.t_ns, *u.lat_deg, *u.lon_deg, u.floor});
        }
        updates.clear();
      },
      [&](const sim::GroundTruth& g) {
        if (!walking && g.activity == sim::Activity::kWalking) {
          walking = true;
          start_at(g);
          truth.push_back({g.t_ns, g.lat_deg, g.lon_deg, g.level});
        }
        if (!walking || g.trigger != sim::GroundTruth::Trigger::kTick) return;
        truth.push_back({g.t_ns, g.lat_deg, g.lon_deg, g.level});
        if (g.environment == sim::EnvironmentClass::kSemiOpen ||
            g.environment == sim::EnvironmentClass::kIndoor) {
          covered_truth.push_back({g.t_ns, g.lat_deg, g.lon_deg, g.level});
        }
        distance_m = g.distance_m;
      });
  auto score = ScoreTrack(track, truth);
  if (!score.ok()) return score.status();
  WalkScore w;
  w.label = options.route;
  w.distance_m = distance_m;
  w.final_error_m = score->final_m;
  w.final_pct = distance_m > 0 ? 100.0 * score->final_m / distance_m : 0.0;
  w.mean_error_m = score->mean_m;
  w.p75_error_m = score->p75_m;
  if (!covered_truth.empty()) {
    auto covered = ScoreTrack(track, covered_truth);
    if (covered.ok()) w.covered_mean_error_m = covered->mean_m;
  }
  return w;
}

namespace {

// `walk` over seeds first_seed, first_seed + 1, ... (its own seed unused).
core::StatusOr<WalkScore> Averaged(const std::string& label, const SimulatedWalkOptions& walk,
                                   int seeds, uint64_t first_seed, double paper_error_m = 0.0,
                                   double paper_pct = 0.0) {
  WalkScore avg;
  avg.label = label;
  avg.paper_error_m = paper_error_m;
  avg.paper_pct = paper_pct;
  for (int i = 0; i < seeds; ++i) {
    SimulatedWalkOptions o = walk;
    o.seed = first_seed + static_cast<uint64_t>(i);
    auto w = RunSimulatedWalk(o);
    if (!w.ok()) return w.status();
    avg.distance_m += w->distance_m / seeds;
    avg.final_error_m += w->final_error_m / seeds;
    avg.final_pct += w->final_pct / seeds;
    avg.mean_error_m += w->mean_error_m / seeds;
    avg.p75_error_m += w->p75_error_m / seeds;
    avg.covered_mean_error_m += w->covered_mean_error_m / seeds;
  }
  return avg;
}

}  // namespace

core::StatusOr<PaperTables> RunPaperTables(int seeds, uint64_t first_seed) {
  if (seeds < 1 || seeds > 1000) return core::InvalidArgument("seeds must be in [1, 1000]");
  PaperTables t;
  t.seeds = seeds;
  t.first_seed = first_seed;
  struct Rung {
    const char* label;
    core::FusionLevel level;
    double paper_m, paper_pct;
  };
  const Rung rungs[] = {
      {"Pure inertial PDR", core::FusionLevel::kPdr, 15.6, 3.90},
      {"Magnetic sensor + PDR", core::FusionLevel::kPdrMagnetic, 3.46, 0.87},
      {"Heading KF", core::FusionLevel::kHeadingKf, 1.72, 0.44},
      {"GNSS + Magnetic sensor + PDR", core::FusionLevel::kFull, 0.95, 0.23},
  };
  for (const Rung& r : rungs) {
    core::NavigatorOptions o;
    o.fusion = r.level;
    SimulatedWalkOptions walk;
    walk.route = "outdoor_loop";
    walk.navigator = o;
    auto w = Averaged(r.label, walk, seeds, first_seed, r.paper_m, r.paper_pct);
    if (!w.ok()) return w.status();
    t.table3.push_back(*w);
  }
  struct Detection {
    const char* label;
    core::detect::Fusion fusion;
    double paper_m, paper_pct;
  };
  const Detection detections[] = {
      {"GNSS-only detection", core::detect::Fusion::kGnssOnly, 6.96, 2.36},
      {"Comprehensive detection", core::detect::Fusion::kComprehensive, 3.16, 1.07},
  };
  for (const Detection& d : detections) {
    core::NavigatorOptions o;
    o.detect.fusion = d.fusion;
    SimulatedWalkOptions walk;
    walk.route = "mixed";
    walk.navigator = o;
    auto w = Averaged(d.label, walk, seeds, first_seed, d.paper_m, d.paper_pct);
    if (!w.ok()) return w.status();
    t.table4.push_back(*w);
  }
  return t;
}

std::string FormatPaperTables(const PaperTables& t) {
  std::string out;
  char line[256];
  auto table = [&](const char* title, const std::vector<WalkScore>& rows) {
    out += title;
    out += "\n";
    std::snprintf(line, sizeof line, "  %-30s %10s %8s %10s %8s %11s %10s %9s\n", "", "final err",
                  "% dist", "mean err", "p75 err", "covered err", "paper err", "paper %");
    out += line;
    for (const auto& r : rows) {
      std::snprintf(line, sizeof line,
                    "  %-30s %8.2f m %7.2f%% %8.2f m %6.2f m %9.2f m %8.2f m %8.2f%%\n",
                    r.label.c_str(), r.final_error_m, r.final_pct, r.mean_error_m, r.p75_error_m,
                    r.covered_mean_error_m, r.paper_error_m, r.paper_pct);
      out += line;
    }
  };
  std::snprintf(
      line, sizeof line,
      "Simulated walks, %d seeds from %llu (demo campus; distances %.0f m and %.0f m)\n\n", t.seeds,
      static_cast<unsigned long long>(t.first_seed),
      t.table3.empty() ? 0.0 : t.table3[0].distance_m,
      t.table4.empty() ? 0.0 : t.table4[0].distance_m);
  out += line;
  table("Table III: outdoor loop, positioning error by sensors used", t.table3);
  out += "\n";
  table("Table IV: mixed route with a semi-open passage, by detection method", t.table4);
  return out;
}

core::StatusOr<MapMatchingTable> RunMapMatchingExperiment(int seeds, uint64_t first_seed,
                                                          double start_heading_error_deg) {
  if (seeds < 1 || seeds > 1000) return core::InvalidArgument("seeds must be in [1, 1000]");
  // The campus map, each building level with its footprint as the plan's
  // outline (the rooms are walled, open at their doors).
  const sim::Campus campus = sim::DemoCampus();
  core::map::Map map = formats::CampusToMap(campus);
  for (size_t i = 0; i < campus.buildings.size() && i < map.buildings.size(); ++i) {
    core::map::Building& b = map.buildings[i];
    std::vector<core::map::Point2> outline;
    for (const auto& v : campus.buildings[i].footprint) outline.push_back({v.x(), v.y()});
    for (const auto& level : b.levels) {
      core::map::FloorPlan plan;
      plan.level = level.index;
      plan.outlines.push_back(outline);
      b.floor_plans.push_back(std::move(plan));
    }
  }
  auto indoor = core::map::IndoorMap::Create(std::move(map));
  if (!indoor.ok()) return indoor.status();
  const auto shared = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));

  MapMatchingTable t;
  t.seeds = seeds;
  t.first_seed = first_seed;
  t.start_heading_error_deg = start_heading_error_deg;
  for (const char* route : {"indoor_corridor", "two_floor"}) {
    MapMatchingRow row;
    row.route = route;
    for (const bool matched : {false, true}) {
      SimulatedWalkOptions walk;
      walk.route = route;
      walk.start_heading_error_deg = start_heading_error_deg;
      walk.indoor_map = shared;
      walk.navigator.map_matching = matched;
      auto avg = Averaged(matched ? "map matching" : "dead reckoning", walk, seeds, first_seed);
      if (!avg.ok()) return avg.status();
      (matched ? row.map_matched : row.dead_reckoning) = std::move(*avg);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

core::StatusOr<CarryTable> RunCarryExperiment(int seeds, uint64_t first_seed) {
  if (seeds < 1 || seeds > 1000) return core::InvalidArgument("seeds must be in [1, 1000]");
  CarryTable t;
  t.seeds = seeds;
  t.first_seed = first_seed;
  struct Carrying {
    const char* name;
    sim::Carry carry;
    double hold_yaw_deg, pocket_from_s;
  };
  const Carrying carryings[] = {{"hand, ahead", sim::Carry::kHandFlat, 0.0, 0.0},
                                {"hand, sideways", sim::Carry::kHandFlat, 90.0, 0.0},
                                {"pocket", sim::Carry::kPocket, 0.0, 0.0},
                                {"swinging", sim::Carry::kSwinging, 0.0, 0.0},
                                {"hand, then pocket", sim::Carry::kHandFlat, 0.0, 60.0}};
  for (const bool start_heading : {false, true}) {
    for (const char* route : {"indoor_corridor", "two_floor", "outdoor_loop"}) {
      for (const Carrying& c : carryings) {
        CarryRow row;
        row.route = route;
        row.carry = c.name;
        row.start_heading = start_heading;
        for (const bool estimated : {false, true}) {
          SimulatedWalkOptions walk;
          walk.route = route;
          walk.carry = c.carry;
          walk.hold_yaw_deg = c.hold_yaw_deg;
          walk.pocket_from_s = c.pocket_from_s;
          walk.start_heading = start_heading;
          walk.navigator.carry_misalignment = estimated;
          auto avg = Averaged(c.name, walk, seeds, first_seed);
          if (!avg.ok()) return avg.status();
          (estimated ? row.estimated : row.fixed_axis) = std::move(*avg);
        }
        t.rows.push_back(std::move(row));
      }
    }
  }
  return t;
}

std::string FormatCarryTable(const CarryTable& t) {
  std::string out = core::StrFormat("Carrying positions on the demo campus, seeds %llu-%llu\n",
                                    static_cast<unsigned long long>(t.first_seed),
                                    static_cast<unsigned long long>(t.first_seed + t.seeds - 1));
  std::optional<bool> block;
  for (const auto& r : t.rows) {
    if (block != r.start_heading) {
      block = r.start_heading;
      out += r.start_heading ? "\nstarted with the walker's heading (a door)\n"
                             : "\nstarted without a heading (the first magnetic headings)\n";
      out += core::StrFormat("%-16s %-18s %9s  %-26s  %-26s\n", "route", "carried", "walked",
                             "along the phone mean/final", "carry estimated mean/final");
    }
    out += core::StrFormat("%-16s %-18s %7.0f m  %10.2f m / %8.2f m  %10.2f m / %8.2f m\n",
                           r.route.c_str(), r.carry.c_str(), r.fixed_axis.distance_m,
                           r.fixed_axis.mean_error_m, r.fixed_axis.final_error_m,
                           r.estimated.mean_error_m, r.estimated.final_error_m);
  }
  return out;
}

std::string FormatMapMatchingTable(const MapMatchingTable& t) {
  std::string out = core::StrFormat(
      "Map matching on the demo campus: start heading %+.0f deg wrong, seeds %llu-%llu\n",
      t.start_heading_error_deg, static_cast<unsigned long long>(t.first_seed),
      static_cast<unsigned long long>(t.first_seed + t.seeds - 1));
  out += core::StrFormat("%-16s %9s  %-22s  %-22s  %s\n", "route", "walked",
                         "dead reckoning mean/final", "map matching mean/final", "ratio of means");
  for (const auto& r : t.rows) {
    out += core::StrFormat("%-16s %7.0f m  %8.2f m / %8.2f m  %8.2f m / %8.2f m  %.0f%%\n",
                           r.route.c_str(), r.dead_reckoning.distance_m,
                           r.dead_reckoning.mean_error_m, r.dead_reckoning.final_error_m,
                           r.map_matched.mean_error_m, r.map_matched.final_error_m,
                           r.dead_reckoning.mean_error_m > 0
                               ? 100.0 * r.map_matched.mean_error_m / r.dead_reckoning.mean_error_m
                               : 0.0);
  }
  return out;
}

}  // namespace seamnav::client
