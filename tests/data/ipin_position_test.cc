// Position and floor at the ground-truth points of the IPIN 2023 Track 3
// training logs (Torres-Sospedra et al., doi:10.5281/zenodo.8362205), started
// from each log's first POSI point. Reports mean / median / 75th-percentile
// error and the floor hit rate per log; the three-floor trial (51) must get
// the floor right at >= 90% of its POSI points. `seamnav eval` over the
// replay CSVs of all 13 logs (what scripts/eval-ipin runs) must reproduce the
// same figures.
#include <cstdio>

#include <gtest/gtest.h>

#include "client/eval.h"
#include "client/eval_cli.h"
#include "client/logs/ipin_log.h"
#include "client/replay.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

TEST(IpinPosition, ErrorAtPosiPointsAndFloors) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  ASSERT_EQ(logs.size(), 13u);
  std::printf("  %-44s %6s %8s %8s %8s %7s\n", "log", "points", "mean_m", "median_m", "p75_m",
              "floor");
  std::vector<double> all;
  std::vector<client::Evaluation> from_files;
  const auto dir = std::filesystem::temp_directory_path() / "seamnav_ipin_position_test";
  std::filesystem::create_directories(dir);
  for (const auto& log : logs) {
    client::ReplayOptions o;
    o.input = log;
    o.start_from_first_posi = true;
    std::vector<client::TrackPoint> track;
    auto s = client::ReplayOffline(o, [&](const core::NavUpdate& u) {
      if (u.lat_deg && u.lon_deg) track.push_back({u.t_ns, *u.lat_deg, *u.lon_deg, u.floor});
    });
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    std::vector<client::TruthPoint> truth;
    ASSERT_TRUE(logs::ReadIpinFile(log, [&](const logs::LogRecord& r) {
                  if (const auto* t = std::get_if<logs::TruthPoint>(&r)) {
                    truth.push_back({t->t_ns, t->lat_deg, t->lon_deg, t->floor});
                  }
                }).ok());
    auto score = client::ScoreTrack(track, truth);
    ASSERT_TRUE(score.ok()) << score.status().ToString();
    std::printf("  %-44s %6d %8.2f %8.2f %8.2f %6.0f%%\n", log.filename().string().c_str(),
                score->points, score->mean_m, score->median_m, score->p75_m,
                100 * score->floor_hit_rate());
    all.insert(all.end(), score->errors_m.begin(), score->errors_m.end());

    // The same walk as `seamnav replay --offline --start-from-first-posi`
    // writes it and `seamnav eval --ipin` reads it.
    const auto csv = dir / (log.stem().string() + ".csv");
    ASSERT_TRUE(client::ReplayOfflineToCsv(o, csv).ok());
    auto track_rows = client::ReadTrackCsv(csv);
    ASSERT_TRUE(track_rows.ok()) << track_rows.status().ToString();
    auto posi = client::ReadIpinTruth(log);
    ASSERT_TRUE(posi.ok()) << posi.status().ToString();
    auto e = client::Evaluate(*track_rows, *posi);
    ASSERT_TRUE(e.ok()) << e.status().ToString();
    ASSERT_TRUE(e->position.has_value());
    EXPECT_EQ(e->position->points, score->points) << log;
    from_files.push_back(std::move(*e));
    EXPECT_GT(score->points, 5);
    if (log.filename().string().find("Trial51") != std::string::npos) {
      EXPECT_GE(score->floor_hit_rate(), 0.9) << "three-floor trial";
    }
  }
  double sum = 0;
  for (double e : all) sum += e;
  std::printf("  all logs: %zu points, mean %.2f m, median %.2f m, p75 %.2f m\n", all.size(),
              sum / all.size(), client::Percentile(all, 50), client::Percentile(all, 75));

  // The CSV rounds positions to 1e-8 degrees and times to 1 ms.
  const client::Evaluation pooled = client::PoolEvaluations(from_files);
  ASSERT_TRUE(pooled.position.has_value());
  EXPECT_EQ(pooled.position->points, static_cast<int>(all.size()));
  EXPECT_NEAR(pooled.position->mean_m, sum / all.size(), 0.01);
  EXPECT_NEAR(pooled.position->median_m, client::Percentile(all, 50), 0.01);
  EXPECT_NEAR(pooled.position->p75_m, client::Percentile(all, 75), 0.01);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

// The smoothed track (replay --smoothed, Tracks `smoothed`: the fixed-lag
// smoother) is the better one to hand back for a finished walk: pooled over
// the 13 logs its 75th percentile and its mean are below the live track's.
TEST(IpinPosition, TheSmoothedTrackBeatsTheLiveOne) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  const auto dir = std::filesystem::temp_directory_path() / "seamnav_ipin_smoothed_test";
  std::filesystem::create_directories(dir);
  std::vector<client::Evaluation> live, smoothed;
  for (const auto& log : logs) {
    auto posi = client::ReadIpinTruth(log);
    ASSERT_TRUE(posi.ok()) << posi.status().ToString();
    for (bool smooth : {false, true}) {
      client::ReplayOptions o;
      o.input = log;
      o.start_from_first_posi = true;
      o.smoothed = smooth;
      const auto csv = dir / (log.stem().string() + (smooth ? "_smoothed.csv" : ".csv"));
      ASSERT_TRUE(client::ReplayOfflineToCsv(o, csv).ok());
      auto rows = client::ReadTrackCsv(csv);
      ASSERT_TRUE(rows.ok()) << rows.status().ToString();
      auto e = client::Evaluate(*rows, *posi);
      ASSERT_TRUE(e.ok()) << e.status().ToString();
      (smooth ? smoothed : live).push_back(std::move(*e));
    }
  }
  const client::Evaluation l = client::PoolEvaluations(live);
  const client::Evaluation s = client::PoolEvaluations(smoothed);
  ASSERT_TRUE(l.position && s.position);
  std::printf("  live: p75 %.2f m, median %.2f m, mean %.2f m; smoothed: %.2f, %.2f, %.2f m\n",
              l.position->p75_m, l.position->median_m, l.position->mean_m, s.position->p75_m,
              s.position->median_m, s.position->mean_m);
  EXPECT_EQ(s.position->points, l.position->points);
  EXPECT_LT(s.position->p75_m, l.position->p75_m);
  EXPECT_LT(s.position->mean_m, l.position->mean_m);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
}

}  // namespace
}  // namespace seamnav
