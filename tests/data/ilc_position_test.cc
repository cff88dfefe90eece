// Map-aided indoor tracking on the walks of the Microsoft Indoor Location
// Competition 2.0 sample data (MIT licence; two floors of Hangzhou malls, 25
// walks each, an OPPO PBCM10 held in front of a walking surveyor). Every walk
// starts at its first waypoint with no heading; the floor's plain GeoJSON
// plan (outline and shops) is the map. Scored at the waypoints, pooled per
// floor, with and without map matching (the place vote of the footprint is
// on in both: the map is loaded either way).
//
// What it guards (figures of this code, printed): map matching at least 10 %
// better than dead reckoning on the same floor, the pooled 75th percentile
// within 5 m, and at least 98 % of the seconds called indoors (no walk leaves
// the building; the logs have neither GNSS nor light).
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "client/eval.h"
#include "client/eval_cli.h"
#include "client/logs/ilc_log.h"
#include "client/replay.h"
#include "mapformats/floor_plan_geojson.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

struct FloorScore {
  double p75_m = 0.0;
  double median_m = 0.0;
  int64_t indoor_s = 0;
  int64_t seconds = 0;
  double worst_walk_indoor_share = 1.0;
};

struct Evidence {
  bool map_matching = true;
  bool place_vote = true;
  bool wifi = true;
};

FloorScore ScoreFloor(const std::filesystem::path& floor, const Evidence& evidence) {
  FloorScore out;
  std::ifstream in(floor / "geojson_map.json");
  std::stringstream text;
  text << in.rdbuf();
  formats::FloorPlanImport import;
  import.building_id = floor.parent_path().filename().string();
  auto plan = formats::ParseFloorPlanGeoJson(text.str(), import);
  EXPECT_TRUE(plan.ok()) << plan.status().message();
  if (!plan.ok()) return out;
  auto indoor = core::map::IndoorMap::Create(std::move(plan->map));
  EXPECT_TRUE(indoor.ok()) << indoor.status().message();
  if (!indoor.ok()) return out;
  auto map = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
  auto georef = logs::ReadIlcGeoref(floor / "geojson_map.json", floor / "floor_info.json");
  EXPECT_TRUE(georef.ok()) << georef.status().message();
  if (!georef.ok()) return out;

  std::vector<std::filesystem::path> walks;
  for (const auto& e : std::filesystem::directory_iterator(floor / "path_data_files")) {
    if (e.path().extension() == ".txt") walks.push_back(e.path());
  }
  std::sort(walks.begin(), walks.end());
  EXPECT_GE(walks.size(), 20u);
  std::vector<client::Evaluation> evals;
  for (const auto& walk : walks) {
    client::ReplayOptions o;
    o.format = client::LogFormat::kIlc;
    o.input = walk;
    o.start_from_first_posi = true;
    o.ilc_georef = *georef;
    o.map = map;
    o.navigator.map_matching = evidence.map_matching;
    o.navigator.place_vote = evidence.place_vote;
    o.wifi = evidence.wifi;
    std::vector<client::EvalTrackPoint> track;
    auto s = client::ReplayOffline(o, [&](const core::NavUpdate& u) {
      client::EvalTrackPoint p;
      p.t_ns = u.t_ns;
      p.lat_deg = u.lat_deg;
      p.lon_deg = u.lon_deg;
      p.mode = u.mode;
      track.push_back(p);
    });
    EXPECT_TRUE(s.ok()) << walk << ": " << s.status().ToString();
    if (!s.ok()) continue;
    const int64_t seconds = s->indoor_seconds + s->outdoor_seconds + s->unknown_seconds;
    out.indoor_s += s->indoor_seconds;
    out.seconds += seconds;
    if (seconds > 0) {
      out.worst_walk_indoor_share =
          std::min(out.worst_walk_indoor_share, static_cast<double>(s->indoor_seconds) / seconds);
    }
    auto truth = client::ReadIlcTruth(walk, *georef);
    EXPECT_TRUE(truth.ok()) << truth.status().message();
    if (!truth.ok()) continue;
    auto e = client::Evaluate(track, *truth);
    EXPECT_TRUE(e.ok()) << walk << ": " << e.status().message();
    if (e.ok()) evals.push_back(std::move(*e));
  }
  const client::Evaluation all = client::PoolEvaluations(evals);
  EXPECT_TRUE(all.position.has_value());
  if (all.position) {
    out.p75_m = all.position->p75_m;
    out.median_m = all.position->median_m;
  }
  return out;
}

TEST(IlcPosition, MapMatchingBeatsDeadReckoningOnBothFloors) {
  SEAMNAV_REQUIRE_DATA("ilc2020");
  int floors = 0;
  for (const char* f : {"site1/F1", "site2/F1"}) {
    const auto floor = data_dir / f;
    if (!std::filesystem::exists(floor / "geojson_map.json")) continue;
    ++floors;
    const FloorScore dr = ScoreFloor(floor, {.map_matching = false});
    const FloorScore mm = ScoreFloor(floor, {});
    std::printf(
        "  %-9s dead reckoning p75 %.2f m (median %.2f), map matching p75 %.2f m "
        "(median %.2f); indoor %lld of %lld s, worst walk %.1f%%\n",
        f, dr.p75_m, dr.median_m, mm.p75_m, mm.median_m, static_cast<long long>(mm.indoor_s),
        static_cast<long long>(mm.seconds), 100 * mm.worst_walk_indoor_share);
    EXPECT_LT(mm.p75_m, 0.9 * dr.p75_m) << f;
    EXPECT_LT(mm.p75_m, 5.0) << f;
    EXPECT_GE(static_cast<double>(mm.indoor_s), 0.98 * static_cast<double>(mm.seconds)) << f;
  }
  EXPECT_GT(floors, 0);
}

// The logs have neither GNSS nor light: Table I alone leaves it to the
// magnetometer, whose quiet mall field calls many seconds outdoor. Each of
// Wi-Fi and the floor plan alone calls them indoors.
TEST(IlcMode, WifiAloneAndTheFloorPlanAloneCallTheWalksIndoors) {
  SEAMNAV_REQUIRE_DATA("ilc2020");
  for (const char* f : {"site1/F1", "site2/F1"}) {
    const auto floor = data_dir / f;
    if (!std::filesystem::exists(floor / "geojson_map.json")) continue;
    const FloorScore neither =
        ScoreFloor(floor, {.map_matching = false, .place_vote = false, .wifi = false});
    const FloorScore wifi = ScoreFloor(floor, {.map_matching = false, .place_vote = false});
    const FloorScore plan = ScoreFloor(floor, {.wifi = false});
    auto share = [](const FloorScore& s) {
      return s.seconds > 0 ? static_cast<double>(s.indoor_s) / s.seconds : 0.0;
    };
    std::printf(
        "  %-9s indoor share: Table I alone %.3f (worst walk %.3f), Wi-Fi %.3f (worst "
        "%.3f), floor plan %.3f (worst %.3f)\n",
        f, share(neither), neither.worst_walk_indoor_share, share(wifi),
        wifi.worst_walk_indoor_share, share(plan), plan.worst_walk_indoor_share);
    EXPECT_LT(share(neither), 0.95) << f;
    EXPECT_GE(share(wifi), 0.99) << f;
    // Every walk: the first seconds, before the phone's first scan, by the
    // indoor start; a quieter stretch of scans by the last decisive scan.
    EXPECT_GE(wifi.worst_walk_indoor_share, 0.99) << f;
    EXPECT_GE(share(plan), 0.99) << f;
    EXPECT_GE(plan.worst_walk_indoor_share, 0.99) << f;
  }
}

}  // namespace
}  // namespace seamnav
