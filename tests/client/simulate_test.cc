// `seamnav simulate`, the native recording and `seamnav eval`.
//
// Integration: every demo route is streamed through a real seamnav-server
// process (loopback gRPC, its own SQLite file); the live track must equal the
// offline replay of the recording made at the same time (the same batches
// through session::SessionEngine, the demo campus map resolving the door start),
// point for point and in the exported CSV; its figures must equal, within 1%,
// those of the same walk run straight through core::Navigator in process; and
// its accuracy must be sane.
// Without a server binary nothing here needs ../shared.
#include "client/simulate.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <variant>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "client/eval_cli.h"
#include "client/replay.h"
#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "client/sim/simulator.h"
#include "client/track_csv.h"
#include "core/navigator.h"
#include "proto/wire/convert.h"
#include "session/session_engine.h"
#include "mapformats/map_geojson.h"
#include "tests/util/files.h"
#include "tests/util/server_process.h"
#include "tests/util/track_points.h"

namespace seamnav {
namespace {

using testing::ExpectSameTrack;
using testing::Lines;
using testing::ReadAll;
using testing::ServerProcess;
using testing::TempDir;
using testing::WriteText;

// The demo campus as the server loads it (maps/demo_campus.geojson).
std::shared_ptr<const core::map::IndoorMap> DemoMap() {
  static const auto map = [] {
    auto m = formats::ParseMapGeoJson(
        ReadAll(std::filesystem::path(SEAMNAV_SOURCE_DIR) / "maps" / "demo_campus.geojson"));
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    auto indoor = core::map::IndoorMap::Create(std::move(*m));
    EXPECT_TRUE(indoor.ok()) << indoor.status().ToString();
    return std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
  }();
  return map;
}

// The offline replay of a native recording, as TrackPoints.
std::vector<v1::TrackPoint> OfflineTrack(const std::filesystem::path& recording,
                                         client::ReplaySummary* summary = nullptr) {
  client::ReplayOptions o;
  o.format = client::LogFormat::kNative;
  o.input = recording;
  o.map = DemoMap();
  std::vector<v1::TrackPoint> points;
  auto s = client::ReplayOffline(
      o, [&](const core::NavUpdate& u) { wire::ToTrackPoint(u, &points.emplace_back()); });
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  if (summary != nullptr && s.ok()) *summary = *s;
  return points;
}

// The same walk (same seed) straight through core::Navigator in process, the
// way `seamnav experiment` runs walks: no batches, no float32 packing, no
// gRPC, no storage. The start is what the service applies: the door's start
// pose from the demo map for a door route, the true pose otherwise.
client::Evaluation DirectEvaluation(const std::string& route, uint64_t seed) {
  client::Evaluation none;
  auto r = sim::DemoRoute(route);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok()) return none;
  auto simulator = sim::Simulator::Create(sim::DemoCampus(), *r, sim::SimOptions{}, seed);
  EXPECT_TRUE(simulator.ok()) << simulator.status().ToString();
  if (!simulator.ok()) return none;
  v1::OpenSession open;
  open.set_device_id("direct");
  open.set_fresh_device(true);
  session::SessionParams params;
  EXPECT_TRUE(session::ParamsFromOpen(open, &params).ok());
  auto nav = core::Navigator::Create(params.navigator);
  EXPECT_TRUE(nav.ok()) << nav.status().ToString();
  if (!nav.ok()) return none;

  core::StartPose start;
  if (auto door = client::StartDoorText(route)) {
    core::map::DoorQuery q;
    q.text = *door;
    q.building_id = "building-a";
    q.level = 0;
    auto pose = DemoMap()->StartPoseFromText(q);
    EXPECT_TRUE(pose.ok()) << pose.status().ToString();
    if (!pose.ok()) return none;
    start = session::DoorStartPose(*pose, params.door_start_accuracy_m);
  } else {
    const sim::GroundTruth g0 = simulator->TruthAt(simulator->start_t_ns());
    start.lat_deg = g0.lat_deg;
    start.lon_deg = g0.lon_deg;
    start.floor = g0.level;
    start.heading_deg = g0.heading_rad * 180.0 / M_PI;
    start.accuracy_m = 0.5;
  }
  nav->SetStart(start);

  std::vector<client::EvalTrackPoint> track;
  std::vector<sim::GroundTruth> truth;
  std::vector<core::NavUpdate> updates;
  int64_t last_t_ns = 0;
  auto take = [&] {
    updates.clear();
    nav->TakeUpdates(&updates);
    for (const auto& u : updates) {
      v1::TrackPoint p;
      wire::ToTrackPoint(u, &p);
      track.push_back(client::ToEvalTrack(p));
    }
  };
  simulator->Run(
      [&](const sim::Sample& s) {
        last_t_ns = s.t_ns();
        std::visit(
            [&](const auto& d) {
              // Fixes come as GnssFix; the service ignores NMEA beside them.
              if constexpr (!std::is_same_v<std::decay_t<decltype(d)>, sim::NmeaSentence>) {
                nav->Add(d);
              }
            },
            s.data);
        take();
      },
      [&](const sim::GroundTruth& g) { truth.push_back(g); });
  nav->Flush(last_t_ns);
  take();
  auto e = client::Evaluate(track, client::ToEvalTruth(truth));
  EXPECT_TRUE(e.ok()) << e.status().ToString();
  return e.ok() ? *e : none;
}

// Within 1% of the direct figure (or 2 cm, for figures near zero).
void ExpectWithinOnePercent(double live, double direct, const char* what) {
  EXPECT_NEAR(live, direct, std::max(0.01 * std::abs(direct), 0.02))
      << what << ": live " << live << " vs in-process " << direct;
}

// ------------------------------------------------------- against a server

struct RouteCase {
  const char* route;
  double max_final_m;     // final error
  double max_mean_m;      // mean error
  double min_floor_rate;  // floor hit rate
  double min_mode_rate;   // share of seconds in the true mode
};

void PrintTo(const RouteCase& c, std::ostream* os) { *os << c.route; }

class SimulateRoute : public ::testing::TestWithParam<RouteCase> {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(TempDir("simulate"));
    server_ = new ServerProcess();
    if (!server_->Start(*dir_ + "/seamnav.db", 0, {"--no-ocr"})) {
      error_ = new std::string(server_->error());
    }
  }
  static void TearDownTestSuite() {
    delete server_;
    delete dir_;
    delete error_;
    server_ = nullptr;
    dir_ = nullptr;
    error_ = nullptr;
  }
  static std::string* dir_;
  static ServerProcess* server_;
  static std::string* error_;
};
std::string* SimulateRoute::dir_ = nullptr;
ServerProcess* SimulateRoute::server_ = nullptr;
std::string* SimulateRoute::error_ = nullptr;

TEST_P(SimulateRoute, LiveTrackEqualsTheOfflineReplayOfItsRecordingAndIsAccurate) {
  ASSERT_EQ(error_, nullptr) << *error_;
  const RouteCase& c = GetParam();
  client::SimulateOptions o;
  o.server = server_->address();
  o.route = c.route;
  o.seed = 1;
  o.record = *dir_ + "/" + c.route + ".jsonl";
  o.out_csv = *dir_ + "/" + c.route + ".csv";
  std::vector<std::string> lines;
  auto r = client::Simulate(o, [&](const std::string& l) { lines.push_back(l); });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  for (const auto& l : lines) std::printf("%s\n", l.c_str());
  std::fputs(client::FormatEvaluationText(r->evaluation).c_str(), stdout);

  // The start: door 103 for the corridor walk, the true pose otherwise.
  if (client::StartDoorText(c.route)) {
    ASSERT_TRUE(r->door.has_value());
    EXPECT_TRUE(r->door->applied()) << r->door->ShortDebugString();
    EXPECT_EQ(r->door->door_text(), "103");
    EXPECT_EQ(r->start, "door 103");
  } else {
    EXPECT_EQ(r->start, "start fix");
    EXPECT_FALSE(r->door.has_value());
  }
  EXPECT_EQ(r->refused_batches, 0);
  EXPECT_EQ(r->dropped_samples, 0);
  // A live line every 10 s of walk time.
  const double walk_s =
      static_cast<double>(r->walk.truth.back().t_ns - r->walk.truth.front().t_ns) * 1e-9;
  EXPECT_GE(static_cast<double>(lines.size()), std::floor(walk_s / 10.0));

  // Live == offline replay of the recording, and the stored track's CSV ==
  // the offline CSV, byte for byte.
  client::ReplaySummary summary;
  const auto offline = OfflineTrack(o.record, &summary);
  EXPECT_TRUE(summary.warnings.empty()) << summary.warnings.front();
  EXPECT_EQ(summary.batches, static_cast<int64_t>(r->walk.batches.size()));
  ExpectSameTrack(r->live, offline);
  const std::string offline_csv = *dir_ + "/" + c.route + ".offline.csv";
  client::ReplayOptions ro;
  ro.format = client::LogFormat::kNative;
  ro.input = o.record;
  ro.map = DemoMap();
  ASSERT_TRUE(client::ReplayOfflineToCsv(ro, offline_csv).ok());
  EXPECT_EQ(ReadAll(o.out_csv), ReadAll(offline_csv));

  // `seamnav eval` of the written files gives the live figures.
  auto track = client::ReadTrackCsv(o.out_csv);
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  auto truth = client::ReadTruthCsv(client::TruthPathFor(o.record), true);
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  auto from_files = client::Evaluate(*track, *truth);
  ASSERT_TRUE(from_files.ok());
  const auto& live = r->evaluation;
  ASSERT_TRUE(live.position.has_value());
  ASSERT_TRUE(from_files->position.has_value());
  EXPECT_EQ(from_files->position->points, live.position->points);
  // The CSV rounds positions to 1e-8 deg (1 mm) and times to 1 ms.
  EXPECT_NEAR(from_files->position->mean_m, live.position->mean_m, 0.01);
  EXPECT_NEAR(from_files->position->final_m, live.position->final_m, 0.01);
  EXPECT_EQ(from_files->position->floor_hits, live.position->floor_hits);
  ASSERT_TRUE(from_files->mode && live.mode);
  EXPECT_NEAR(from_files->mode->accuracy(), live.mode->accuracy(), 0.01);
  ASSERT_TRUE(from_files->steps && live.steps);
  EXPECT_EQ(from_files->steps->error(), live.steps->error());

  // The service reaches the accuracy the navigator reaches in process on the
  // same walk: the same figures within 1%.
  const client::Evaluation direct = DirectEvaluation(c.route, o.seed);
  ASSERT_TRUE(direct.position.has_value());
  std::printf("in process: mean %.3f m, p75 %.3f m, final %.3f m\n", direct.position->mean_m,
              direct.position->p75_m, direct.position->final_m);
  ExpectWithinOnePercent(live.position->mean_m, direct.position->mean_m, "mean error");
  ExpectWithinOnePercent(live.position->p75_m, direct.position->p75_m, "p75 error");
  ExpectWithinOnePercent(live.position->final_m, direct.position->final_m, "final error");
  ExpectWithinOnePercent(live.position->floor_hit_rate(), direct.position->floor_hit_rate(),
                         "floor hit rate");
  ASSERT_TRUE(direct.mode && direct.steps);
  ExpectWithinOnePercent(live.mode->accuracy(), direct.mode->accuracy(), "mode accuracy");
  EXPECT_EQ(live.steps->track_steps, direct.steps->track_steps);

  // Sane accuracy.
  const auto& p = *live.position;
  EXPECT_GT(p.points, 60);
  EXPECT_LT(p.final_m, c.max_final_m);
  EXPECT_LT(p.mean_m, c.max_mean_m);
  EXPECT_GE(p.floor_hit_rate(), c.min_floor_rate);
  EXPECT_GE(live.mode->accuracy(), c.min_mode_rate);
  EXPECT_LT(std::abs(live.steps->error_pct()), 5.0);
}

INSTANTIATE_TEST_SUITE_P(Routes, SimulateRoute,
                         ::testing::Values(RouteCase{"outdoor_loop", 5.0, 5.0, 1.0, 0.95},
                                           RouteCase{"indoor_corridor", 5.0, 5.0, 1.0, 0.95},
                                           RouteCase{"mixed", 8.0, 8.0, 1.0, 0.80},
                                           RouteCase{"two_floor", 10.0, 10.0, 0.85, 0.95}),
                         [](const auto& info) { return std::string(info.param.route); });

TEST(Simulate, WithoutAMapTheDoorStartFallsBackToTheStartFixAndSaysSo) {
  const std::string dir = TempDir("simulate_nomap");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--no-demo-map"})) << server.error();
  client::SimulateOptions o;
  o.server = server.address();
  o.route = "indoor_corridor";
  o.record = dir + "/walk.jsonl";
  std::string said;
  auto r = client::Simulate(o, [&](const std::string& l) { said += l + "\n"; });
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->start, "start fix");
  ASSERT_TRUE(r->door.has_value());
  EXPECT_FALSE(r->door->applied());
  EXPECT_NE(said.find("door 103 gave no start (no indoor map loaded"), std::string::npos) << said;
  // What was recorded is what was streamed the second time: an anchor, no door.
  ASSERT_EQ(r->walk.batches.front().doors_size(), 0);
  ASSERT_EQ(r->walk.batches.front().anchors_size(), 1);
  ExpectSameTrack(r->live, OfflineTrack(o.record));
  ASSERT_TRUE(r->evaluation.position.has_value());
  EXPECT_LT(r->evaluation.position->final_m, 5.0);
}

TEST(Simulate, BadOptionsAreRefusedBeforeConnecting) {
  client::SimulateOptions o;
  o.route = "moon_walk";
  EXPECT_EQ(client::Simulate(o, {}).status().code(), core::StatusCode::kInvalidArgument);
  o.route = "mixed";
  o.speed = -1;
  EXPECT_EQ(client::Simulate(o, {}).status().code(), core::StatusCode::kInvalidArgument);
  o.speed = 0;
  o.imu_rate_hz = 0;
  EXPECT_EQ(client::Simulate(o, {}).status().code(), core::StatusCode::kInvalidArgument);
}

// ------------------------------------------------ the recording round trip

TEST(NativeRecording, RoundTripsTheBatchesAndTheTruth) {
  const std::string dir = TempDir("recording");
  client::SimulateOptions o;
  o.route = "outdoor_loop";
  o.seed = 3;
  o.imu_rate_hz = 100;
  auto walk = client::PrepareWalk(o, /*door_start=*/true);
  ASSERT_TRUE(walk.ok()) << walk.status().ToString();
  EXPECT_FALSE(walk->door_text.has_value());
  ASSERT_EQ(walk->batches.front().anchors_size(), 1);  // the start fix rides in batch 1
  EXPECT_EQ(walk->batches.front().anchors(0).t_ns(), walk->batches.front().t0_ns());
  // --rate is the IMU rate: 100 samples of each per one-second batch.
  EXPECT_EQ(walk->batches[5].accel_mps2().dt_ns_size(), 100);
  EXPECT_EQ(walk->batches[5].gyro_radps().dt_ns_size(), 100);

  const std::filesystem::path file = dir + "/walk.jsonl";
  ASSERT_TRUE(client::WriteRecording(file, walk->batches, walk->truth).ok());
  const auto lines = Lines(file);
  ASSERT_EQ(lines.size(), walk->batches.size());
  EXPECT_EQ(lines.front().front(), '{');
  EXPECT_NE(lines.front().find("\"accelMps2\""), std::string::npos);  // proto3 JSON names

  client::ReplayOptions ro;
  ro.format = client::LogFormat::kNative;
  ro.input = file;
  std::vector<v1::SensorBatch> read;
  auto s = client::ReadLogBatches(ro, [&](v1::SensorBatch b) {
    read.push_back(std::move(b));
    return core::Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_TRUE(s->warnings.empty());
  ASSERT_EQ(read.size(), walk->batches.size());
  for (size_t i = 0; i < read.size(); ++i) {
    ASSERT_EQ(read[i].SerializeAsString(), walk->batches[i].SerializeAsString()) << "batch " << i;
  }
  EXPECT_TRUE(read.back().end_of_walk());

  // The truth file: one row per truth record, readable by `seamnav eval`.
  const auto truth_lines = Lines(client::TruthPathFor(file));
  ASSERT_EQ(truth_lines.size(), walk->truth.size() + 1);
  EXPECT_EQ(truth_lines[0], client::kTruthCsvHeader);
  auto truth = client::ReadTruthCsv(client::TruthPathFor(file), true);
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  const auto want = client::ToEvalTruth(walk->truth);
  ASSERT_EQ(truth->size(), want.size());
  for (size_t i = 0; i < want.size(); i += 37) {
    EXPECT_EQ((*truth)[i].t_ns, want[i].t_ns);  // exact nanoseconds
    EXPECT_NEAR((*truth)[i].lat_deg, want[i].lat_deg, 1e-9);
    EXPECT_NEAR((*truth)[i].lon_deg, want[i].lon_deg, 1e-9);
    EXPECT_EQ((*truth)[i].floor, want[i].floor);
    EXPECT_EQ((*truth)[i].indoor, want[i].indoor);
    EXPECT_EQ((*truth)[i].step_count, want[i].step_count);
    EXPECT_EQ((*truth)[i].score_position, want[i].score_position);
  }
}

TEST(NativeRecording, ReplayResequencesSkipsBadLinesAndEndsACutRecording) {
  const std::string dir = TempDir("recording_cut");
  client::SimulateOptions o;
  o.route = "indoor_corridor";
  auto walk = client::PrepareWalk(o, /*door_start=*/true);
  ASSERT_TRUE(walk.ok());
  ASSERT_EQ(walk->door_text, std::optional<std::string>("103"));
  ASSERT_EQ(walk->batches.front().doors_size(), 1);
  EXPECT_EQ(walk->batches.front().doors(0).text(), "103");
  const std::filesystem::path file = dir + "/cut.jsonl";
  ASSERT_TRUE(client::WriteRecording(file, walk->batches, walk->truth).ok());
  // Keep the first 20 batches, renumbered from 100, with a comment, a blank
  // line and garbage in between.
  auto lines = Lines(file);
  std::string text = "# a cut recording\n";
  for (int i = 0; i < 20; ++i) {
    v1::SensorBatch b = walk->batches[static_cast<size_t>(i)];
    b.set_sequence(100 + i);
    std::string json;
    ASSERT_TRUE(google::protobuf::util::MessageToJsonString(b, &json).ok());
    text += json + "\n";
    if (i == 4) text += "\n{\"sequence\": \"not a number\"}\nnot json at all\n";
  }
  WriteText(file, text);
  client::ReplayOptions ro;
  ro.format = client::LogFormat::kNative;
  ro.input = file;
  std::vector<v1::SensorBatch> read;
  auto s = client::ReadLogBatches(ro, [&](v1::SensorBatch b) {
    read.push_back(std::move(b));
    return core::Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(read.size(), 20u);
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].sequence(), i + 1);
    EXPECT_EQ(read[i].end_of_walk(), i + 1 == read.size());
  }
  ASSERT_EQ(s->warnings.size(), 2u);
  EXPECT_NE(s->warnings[0].find("line 8"), std::string::npos) << s->warnings[0];
  EXPECT_NE(s->warnings[1].find("line 9"), std::string::npos) << s->warnings[1];

  // Offline without a map the door is not applied, and the replay says so.
  auto no_map = client::ReplayOffline(ro, [](const core::NavUpdate&) {});
  ASSERT_TRUE(no_map.ok());
  bool warned = false;
  for (const auto& w : no_map->warnings)
    warned |= w.find("door '103' not applied") != std::string::npos;
  EXPECT_TRUE(warned);
  // With the map it is, and the track is geographic from the start.
  ro.map = DemoMap();
  int geographic = 0, points = 0;
  auto with_map = client::ReplayOffline(ro, [&](const core::NavUpdate& u) {
    ++points;
    geographic += u.lat_deg.has_value();
  });
  ASSERT_TRUE(with_map.ok());
  EXPECT_GT(points, 20);
  EXPECT_EQ(geographic, points);

  ro.start_from_first_posi = true;
  EXPECT_FALSE(client::ReadLogBatches(ro, [](v1::SensorBatch) { return core::Status::Ok(); }).ok());
  EXPECT_EQ(client::ParseLogFormat("native").value(), client::LogFormat::kNative);
}

// ------------------------------------------------------------------ eval

// A synthetic walk north along a meridian at 1 m/s for 40 s (1 deg of
// latitude = 110.9 km here): outdoors to 20 s, indoors after; the track is
// 3 m east of the truth, switches indoors 2 s late, counts 78 steps of 80 and
// has floor 1 in its last 10 s (truth: floor 0 all along).
constexpr double kLat0 = 32.03, kLon0 = 118.78;
constexpr double kDegPerM = 1.0 / 110'900.0;

std::filesystem::path SyntheticTrack(const std::string& dir) {
  std::string csv = std::string(client::kTrackCsvHeader) + "\n";
  // 3 m on the sphere of the scorer's haversine (mean radius 6371008.8 m).
  const double east_deg = 3.0 / (6'371'008.8 * std::cos(kLat0 * M_PI / 180.0)) * 180.0 / M_PI;
  for (int t = 0; t <= 40; ++t) {
    char row[256];
    std::snprintf(row, sizeof row, "%.3f,0,%d,%.8f,%.8f,%d,0.00,%s,1,1,1,%d,0.7,2.0\n", 100.0 + t,
                  t, kLat0 + t * kDegPerM, kLon0 + east_deg, t > 30 ? 1 : 0,
                  t < 22 ? "outdoor" : "indoor", t * 2 - (t > 20 ? 2 : 0));
    csv += row;
  }
  const auto p = std::filesystem::path(dir) / "track.csv";
  WriteText(p, csv);
  return p;
}

std::filesystem::path SyntheticTruth(const std::string& dir) {
  std::string csv = std::string(client::kTruthCsvHeader) + "\n";
  for (int t = 0; t <= 40; ++t) {
    char row[256];
    std::snprintf(row, sizeof row, "%.9f,%.9f,%.9f,0,%s,%d,%.3f,tick,0,%d,0,0,%s,zone,walking\n",
                  100.0 + t, kLat0 + t * kDegPerM, kLon0, t < 20 ? "outdoor" : "indoor", 2 * t,
                  static_cast<double>(t), t, t < 20 ? "open" : "indoor");
    csv += row;
    if (t < 40) {  // a step row between ticks: not scored for position
      std::snprintf(row, sizeof row, "%.9f,%.9f,%.9f,0,%s,%d,%.3f,step,,,,,,,\n", 100.5 + t,
                    kLat0 + 50.0, kLon0, t < 20 ? "outdoor" : "indoor", 2 * t + 1, t + 0.5);
      csv += row;
    }
  }
  const auto p = std::filesystem::path(dir) / "truth.csv";
  WriteText(p, csv);
  return p;
}

TEST(Eval, ScoresASyntheticTrackAgainstASimulatorTruthFile) {
  const std::string dir = TempDir("eval");
  auto track = client::ReadTrackCsv(SyntheticTrack(dir));
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  auto truth = client::ReadTruthCsv(SyntheticTruth(dir), true);
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  ASSERT_EQ(track->size(), 41u);
  ASSERT_EQ(truth->size(), 81u);
  auto e = client::Evaluate(*track, *truth);
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  ASSERT_TRUE(e->position.has_value());
  const auto& p = *e->position;
  EXPECT_EQ(p.points, 41);  // ticks only: the step rows (50 deg away) are not scored
  EXPECT_NEAR(p.mean_m, 3.0, 0.01);
  EXPECT_NEAR(p.median_m, 3.0, 0.01);
  EXPECT_NEAR(p.p75_m, 3.0, 0.01);
  EXPECT_NEAR(p.final_m, 3.0, 0.01);
  EXPECT_NEAR(p.distance_m, 40.0, 1e-9);  // the truth's walked distance
  EXPECT_NEAR(p.final_pct_of_distance, 7.5, 0.03);
  EXPECT_EQ(p.floor_points, 41);
  EXPECT_EQ(p.floor_hits, 31);
  ASSERT_TRUE(e->mode.has_value());
  EXPECT_EQ(e->mode->seconds, 41);
  EXPECT_EQ(e->mode->correct, 39);  // 20 and 21 s: still outdoor
  EXPECT_EQ(e->mode->indoor_as_outdoor, 2);
  EXPECT_EQ(e->mode->truth_indoor_seconds, 21);
  ASSERT_EQ(e->transitions.size(), 1u);
  EXPECT_TRUE(e->transitions[0].to_indoor);
  EXPECT_EQ(e->transitions[0].t_ns, 120'000'000'000);
  ASSERT_TRUE(e->transitions[0].latency_ns.has_value());
  EXPECT_EQ(*e->transitions[0].latency_ns, 2'000'000'000);
  EXPECT_DOUBLE_EQ(*e->mean_abs_latency_s, 2.0);
  ASSERT_TRUE(e->steps.has_value());
  EXPECT_EQ(e->steps->truth_steps, 80);
  EXPECT_EQ(e->steps->track_steps, 78);
  EXPECT_NEAR(e->steps->error_pct(), -2.5, 1e-9);

  const std::string text = client::FormatEvaluationText(*e);
  EXPECT_NE(text.find("mean 3.00 m"), std::string::npos) << text;
  EXPECT_NE(text.find("outdoor->indoor at 120.0 s +2.0 s"), std::string::npos) << text;
  EXPECT_NE(text.find("error -2 (-2.50%)"), std::string::npos) << text;
  const std::string json = client::FormatEvaluationJson(*e);
  const size_t mean_at = json.find("\"mean_m\":");
  ASSERT_NE(mean_at, std::string::npos) << json;
  EXPECT_NEAR(std::stod(json.substr(mean_at + 9)), 3.0, 0.01) << json;
  EXPECT_NE(json.find("\"latency_s\":2.000"), std::string::npos) << json;
  EXPECT_NE(json.find("\"steps\":{\"track\":78,\"truth\":80,\"error\":-2"), std::string::npos)
      << json;
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.substr(json.size() - 2), "}\n");
}

TEST(Eval, ReferenceCsvWithOrWithoutHeaderAndIpinPosiLines) {
  const std::string dir = TempDir("eval_ref");
  const auto track = SyntheticTrack(dir);
  std::string plain, with_header = "t_s,lat_deg,lon_deg,floor\n", ipin = "% POSI only\n";
  for (int t = 0; t <= 40; t += 10) {
    char row[160];
    std::snprintf(row, sizeof row, "%.3f,%.9f,%.9f,0\n", 100.0 + t, kLat0 + t * kDegPerM, kLon0);
    plain += row;
    with_header += row;
    std::snprintf(row, sizeof row, "POSI;%.3f;%d;%.9f;%.9f;0;1\n", 100.0 + t, t / 10,
                  kLat0 + t * kDegPerM, kLon0);
    ipin += row;
  }
  WriteText(dir + "/plain.csv", plain);
  WriteText(dir + "/header.csv", with_header);
  WriteText(dir + "/log.txt", ipin);
  auto tr = client::ReadTrackCsv(track);
  ASSERT_TRUE(tr.ok());
  for (const auto& truth : {client::ReadTruthCsv(dir + "/plain.csv", false),
                            client::ReadTruthCsv(dir + "/header.csv", false),
                            client::ReadIpinTruth(dir + "/log.txt")}) {
    ASSERT_TRUE(truth.ok()) << truth.status().ToString();
    ASSERT_EQ(truth->size(), 5u);
    auto e = client::Evaluate(*tr, *truth);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e->position->points, 5);
    EXPECT_NEAR(e->position->mean_m, 3.0, 0.01);
    EXPECT_EQ(e->position->floor_hits, 4);  // the one at 40 s is on floor 1
    EXPECT_FALSE(e->mode.has_value());      // no indoor/outdoor truth
    EXPECT_FALSE(e->steps.has_value());
  }
  // --truth needs the header; the command reports and exits 1.
  EXPECT_FALSE(client::ReadTruthCsv(dir + "/plain.csv", true).ok());
  client::EvalCommandOptions o;
  o.tracks = {track};
  o.truth = {dir + "/plain.csv"};
  EXPECT_EQ(client::RunEval(o), 1);
  o.truth.clear();
  EXPECT_EQ(client::RunEval(o), 2);  // no truth at all
  o.reference = {dir + "/plain.csv", dir + "/plain.csv"};
  EXPECT_EQ(client::RunEval(o), 2);  // two truths for one track
  o.reference = {dir + "/plain.csv"};
  o.json = true;
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(client::RunEval(o), 0);
  const std::string out = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(out.find("\"points\":5"), std::string::npos) << out;
  EXPECT_NE(out.find("\"mode\":null"), std::string::npos) << out;

  // A set of walks: a line per walk, the errors pooled over all points.
  o.tracks = {track, track};
  o.reference = {dir + "/plain.csv", dir + "/plain.csv"};
  o.json = false;
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(client::RunEval(o), 0);
  const std::string set = ::testing::internal::GetCapturedStdout();
  EXPECT_NE(set.find("all 2 walks"), std::string::npos) << set;
  EXPECT_NE(set.find("10 points: mean 3.00 m"), std::string::npos) << set;
  EXPECT_NE(set.find("8 of 10 points"), std::string::npos) << set;
  o.json = true;
  ::testing::internal::CaptureStdout();
  EXPECT_EQ(client::RunEval(o), 0);
  const std::string set_json = ::testing::internal::GetCapturedStdout();
  EXPECT_EQ(set_json.rfind("{\"walks\":[{\"track\":", 0), 0u) << set_json;
  EXPECT_NE(set_json.find("\"all\":{\"track_rows\""), std::string::npos) << set_json;
  EXPECT_NE(set_json.find("\"points\":10"), std::string::npos) << set_json;
}

TEST(Eval, MalformedFilesNameTheLine) {
  const std::string dir = TempDir("eval_bad");
  WriteText(dir + "/t.csv", std::string(client::kTrackCsvHeader) +
                                "\n1.0,0,0,32,118,0,0,outdoor,,,,1,0.7,\n2.0,0,0,abc,118,0,0,"
                                "outdoor,,,,1,0.7,\n");
  auto t = client::ReadTrackCsv(dir + "/t.csv");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("line 3: lat_deg"), std::string::npos)
      << t.status().message();
  WriteText(dir + "/n.csv", "no,header,here\n");
  EXPECT_FALSE(client::ReadTrackCsv(dir + "/n.csv").ok());
  WriteText(dir + "/r.csv", "1.0,32.0,118.0\n2.0,95.0,118.0\n");
  auto r = client::ReadTruthCsv(dir + "/r.csv", false);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("line 2"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace seamnav
