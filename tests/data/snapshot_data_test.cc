// Snapshots on real recordings: a few IPIN 2023 logs (a phone's own GNSS,
// light, pressure, Wi-Fi) and ILC 2020 walks on their floor plan (map
// matched), replayed as the eval scripts replay them. Each is cut at several
// batches, restored from SessionEngine::SaveState and run on: every
// BatchUpdate equals the uninterrupted run's byte for byte. Skipped when the
// recordings are absent (../shared/data).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/logs/ilc_log.h"
#include "client/replay.h"
#include "mapformats/floor_plan_geojson.h"
#include "session/session_engine.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

std::string Apply(session::SessionEngine& e, const v1::SensorBatch& b) {
  v1::BatchUpdate u;
  const core::Status s = e.Apply(b, &u);
  return s.ok() ? u.SerializeAsString() : "refused: " + s.ToString();
}

// Reads the log's batches as the offline replay does, then checks the cuts.
void CheckLog(const client::ReplayOptions& o, const std::string& name) {
  SCOPED_TRACE(name);
  std::vector<v1::SensorBatch> batches;
  auto read = client::ReadLogBatches(o, [&](v1::SensorBatch b) {
    batches.push_back(std::move(b));
    return core::Status::Ok();
  });
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_GT(batches.size(), 10u);
  session::SessionParams params;
  params.navigator = o.navigator;
  params.start = o.start;
  params.map = o.map;
  params.building_id = o.building_id;

  const size_t n = batches.size();
  const std::vector<size_t> cuts = {1, n / 5, n / 2, 4 * n / 5, n - 1, n};
  std::vector<std::string> updates;
  std::vector<std::pair<size_t, std::string>> snapshots;
  {
    auto e = session::SessionEngine::Create(params);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    for (size_t i = 0; i < n; ++i) {
      updates.push_back(Apply(**e, batches[i]));
      if (std::find(cuts.begin(), cuts.end(), i + 1) != cuts.end()) {
        snapshots.emplace_back(i + 1, (*e)->SaveState());
      }
    }
  }
  for (const auto& [k, snap] : snapshots) {
    SCOPED_TRACE("cut after batch " + std::to_string(k) + " of " + std::to_string(n));
    auto r = session::SessionEngine::Restore(params, snap);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE((*r)->SaveState() == snap);
    for (size_t i = k; i < n; ++i)
      ASSERT_EQ(Apply(**r, batches[i]), updates[i]) << "batch " << i + 1;
  }
}

TEST(SnapshotData, IpinLogsRestoredAnywhereGoOnExactly) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  ASSERT_FALSE(logs.empty());
  // Three logs spread over the set.
  for (const size_t i : {size_t{0}, logs.size() / 2, logs.size() - 1}) {
    client::ReplayOptions o;
    o.format = client::LogFormat::kIpin;
    o.input = logs[i];
    o.start_from_first_posi = true;
    CheckLog(o, logs[i].filename().string());
  }
}

TEST(SnapshotData, IlcWalksOnTheirFloorPlanRestoredAnywhereGoOnExactly) {
  SEAMNAV_REQUIRE_DATA("ilc2020");
  int floors = 0;
  for (const char* f : {"site1/F1", "site2/F1"}) {
    const auto floor = data_dir / f;
    if (!std::filesystem::exists(floor / "geojson_map.json")) continue;
    ++floors;
    std::ifstream in(floor / "geojson_map.json");
    std::stringstream text;
    text << in.rdbuf();
    formats::FloorPlanImport import;
    import.building_id = floor.parent_path().filename().string();
    auto plan = formats::ParseFloorPlanGeoJson(text.str(), import);
    ASSERT_TRUE(plan.ok()) << plan.status().message();
    auto indoor = core::map::IndoorMap::Create(std::move(plan->map));
    ASSERT_TRUE(indoor.ok()) << indoor.status().message();
    auto map = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
    auto georef = logs::ReadIlcGeoref(floor / "geojson_map.json", floor / "floor_info.json");
    ASSERT_TRUE(georef.ok()) << georef.status().message();
    const std::vector<std::filesystem::path> walks =
        testing::FilesWithExtension(floor / "path_data_files", ".txt");
    ASSERT_GE(walks.size(), 2u);
    for (const auto& walk : {walks.front(), walks[walks.size() / 2]}) {
      client::ReplayOptions o;
      o.format = client::LogFormat::kIlc;
      o.input = walk;
      o.start_from_first_posi = true;
      o.ilc_georef = *georef;
      o.map = map;
      CheckLog(o, std::string(f) + "/" + walk.filename().string());
    }
  }
  if (floors == 0) GTEST_SKIP() << "no ILC floors with a geojson_map.json";
}

}  // namespace
}  // namespace seamnav
