// Per-sample cost of the navigation core (Google Benchmark).
//   build/bench/seamnav_core_bench
// items_per_second counts IMU samples (accelerometer + gyroscope +
// magnetometer) pushed through the measured path.
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include <benchmark/benchmark.h>

#include "client/logs/ipin_log.h"
#include "client/replay.h"
#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "client/sim/simulator.h"
#include "core/detect/detectors.h"
#include "core/map/geometry.h"
#include "core/map/map_matcher.h"
#include "core/map/walkable.h"
#include "core/navigator.h"
#include "core/pdr/gyro_heading.h"
#include "core/pdr/step_detector.h"

namespace seamnav {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct ImuStream {
  std::vector<core::AccelSample> accel;
  std::vector<core::GyroSample> gyro;
  std::vector<core::MagSample> mag;
};

// An accelerometer, gyroscope or magnetometer sample (what items count).
template <typename Variant>
bool IsImu(const Variant& v) {
  return std::holds_alternative<core::AccelSample>(v) ||
         std::holds_alternative<core::GyroSample>(v) || std::holds_alternative<core::MagSample>(v);
}

// A walk at 50 Hz: gait in the vertical, turns every 20 s, a field with noise.
const ImuStream& Walk() {
  static const ImuStream s = [] {
    ImuStream w;
    std::mt19937 rng(42);
    std::normal_distribution<double> n(0, 0.1);
    const int count = 50 * 600;
    for (int k = 0; k < count; ++k) {
      const int64_t t = static_cast<int64_t>(k) * 20'000'000;
      const double ts = k / 50.0;
      const double vert = 2.0 * std::sin(2 * kPi * 1.8 * ts);
      w.accel.push_back({t, {n(rng), n(rng), 9.81 + vert + n(rng)}});
      const double turn = (std::fmod(ts, 20.0) < 2.0) ? 0.78 : 0.0;
      w.gyro.push_back({t + 1'000'000, {0.05 * n(rng), 0.05 * n(rng), turn + 0.1 * n(rng)}});
      w.mag.push_back({t + 2'000'000, {20 + n(rng), 5 + n(rng), -40 + n(rng)}, std::nullopt});
    }
    return w;
  }();
  return s;
}

void BM_StepDetector(benchmark::State& state) {
  const auto& w = Walk();
  for (auto _ : state) {
    core::pdr::StepDetector det;
    int64_t steps = 0;
    for (const auto& a : w.accel) det.Add(a, [&](const core::pdr::StepEvent&) { ++steps; });
    benchmark::DoNotOptimize(steps);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(w.accel.size()));
}
BENCHMARK(BM_StepDetector)->Unit(benchmark::kMillisecond);

void BM_GyroHeading(benchmark::State& state) {
  const auto& w = Walk();
  const Eigen::Vector3d up(0, 0, 1);
  for (auto _ : state) {
    core::pdr::GyroHeading h;
    for (const auto& g : w.gyro) h.AddGyro(g, up);
    benchmark::DoNotOptimize(h.heading_rad());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(w.gyro.size()));
}
BENCHMARK(BM_GyroHeading)->Unit(benchmark::kMillisecond);

void BM_DetectorMagAndEvaluate(benchmark::State& state) {
  const auto& w = Walk();
  for (auto _ : state) {
    core::detect::EnvironmentDetector d{core::detect::DetectorOptions{}};
    int64_t next = 1'000'000'000;
    for (const auto& m : w.mag) {
      if (m.t_ns >= next) {
        benchmark::DoNotOptimize(d.Evaluate(next));
        next += 1'000'000'000;
      }
      d.AddMag(m);
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(w.mag.size()));
}
BENCHMARK(BM_DetectorMagAndEvaluate)->Unit(benchmark::kMillisecond);

// The complete offline navigator path on in-memory samples.
void BM_NavigatorOffline(benchmark::State& state) {
  const auto& w = Walk();
  std::vector<core::NavUpdate> out;
  for (auto _ : state) {
    core::Navigator nav;
    nav.SetStart({49.46, 11.11, 0.0, 0, 90.0});
    for (size_t i = 0; i < w.accel.size(); ++i) {
      nav.Add(w.accel[i]);
      nav.Add(w.gyro[i]);
      nav.Add(w.mag[i]);
      if (i % 50 == 0) {
        nav.TakeUpdates(&out);
        out.clear();
      }
    }
    benchmark::DoNotOptimize(nav.step_count());
  }
  state.SetItemsProcessed(state.iterations() * 3 * static_cast<int64_t>(w.accel.size()));
}
BENCHMARK(BM_NavigatorOffline)->Unit(benchmark::kMillisecond);

// A simulated phone on the ~400 m outdoor loop (client/sim): raw (hard- and
// soft-iron) magnetometer that the navigator calibrates online, GNSS at 1 Hz,
// light, pressure; the walk the paper's Table III is run on.
void BM_NavigatorSimulatedPhone(benchmark::State& state) {
  static const auto samples = [] {
    std::vector<sim::SampleData> out;
    auto route = sim::DemoRoute("outdoor_loop");
    sim::SimOptions so;
    so.mag.output = sim::MagOutput::kUncalibrated;
    so.mag.report_bias = false;
    auto simulator = sim::Simulator::Create(sim::DemoCampus(), *route, so, 1);
    simulator->Run(
        [&](const sim::Sample& s) {
          if (!std::holds_alternative<sim::NmeaSentence>(s.data)) out.push_back(s.data);
        },
        [](const sim::GroundTruth&) {});
    return out;
  }();
  int64_t imu = 0;
  for (const auto& s : samples) {
    imu += IsImu(s);
  }
  std::vector<core::NavUpdate> out;
  for (auto _ : state) {
    core::Navigator nav;
    for (const auto& s : samples) {
      std::visit(
          [&](const auto& d) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(d)>, sim::NmeaSentence>) nav.Add(d);
          },
          s);
    }
    nav.TakeUpdates(&out);
    out.clear();
  }
  state.SetItemsProcessed(state.iterations() * imu);
}
BENCHMARK(BM_NavigatorSimulatedPhone)->Unit(benchmark::kMillisecond);

// A real IPIN 2023 log, parsed once, then replayed through the navigator.
void BM_NavigatorIpinLog(benchmark::State& state) {
  const std::filesystem::path log =
      std::filesystem::path(SEAMNAV_SOURCE_DIR) /
      "../shared/data/ipin2023/IPIN2023_T3_TrainingTrial51_repetition02.txt";
  if (!std::filesystem::exists(log)) {
    state.SkipWithError("IPIN 2023 recordings not present");
    return;
  }
  std::vector<logs::LogRecord> records;
  int64_t imu = 0;
  (void)logs::ReadIpinFile(log, [&](const logs::LogRecord& r) {
    records.push_back(r);
    imu += IsImu(r);
  });
  std::vector<core::NavUpdate> out;
  for (auto _ : state) {
    core::Navigator nav;
    for (const auto& r : records) {
      std::visit(
          [&](const auto& s) {
            using T = std::decay_t<decltype(s)>;
            if constexpr (!std::is_same_v<T, logs::TruthPoint> &&
                          !std::is_same_v<T, logs::WifiReading>) {
              nav.Add(s);
            }
          },
          r);
    }
    nav.TakeUpdates(&out);
    out.clear();
  }
  state.SetItemsProcessed(state.iterations() * imu);
}
BENCHMARK(BM_NavigatorIpinLog)->Unit(benchmark::kMillisecond);

// Snapshots (Navigator::SaveState / LoadState) of the simulated indoor
// corridor walk half-way; arg 1: on a floor plan around the walk (200 m
// square, map matched). The counter "bytes" is the snapshot's size.
core::Navigator HalfIndoorWalk(bool on_plan) {
  auto route = sim::DemoRoute("indoor_corridor");
  auto simulator = sim::Simulator::Create(sim::DemoCampus(), *route, sim::SimOptions{}, 3);
  const sim::GroundTruth g0 = simulator->TruthAt(simulator->start_t_ns());
  core::Navigator nav;
  if (on_plan) {
    core::map::Map m;
    core::map::Building b;
    b.id = "plan";
    b.origin = {g0.lat_deg, g0.lon_deg, 0.0};
    b.levels.push_back({0, "", std::nullopt, std::nullopt});
    core::map::FloorPlan fp;
    fp.outlines.push_back({{-100, -100}, {100, -100}, {100, 100}, {-100, 100}});
    b.floor_plans.push_back(fp);
    m.buildings.push_back(b);
    nav.SetIndoorMap(std::make_shared<const core::map::IndoorMap>(
        std::move(*core::map::IndoorMap::Create(std::move(m)))));
  }
  nav.SetStart({g0.lat_deg, g0.lon_deg, 0.0, 0, g0.heading_rad * 180.0 / M_PI, 1.0, true});
  std::vector<sim::SampleData> samples;
  simulator->Run(
      [&](const sim::Sample& s) {
        if (!std::holds_alternative<sim::NmeaSentence>(s.data)) samples.push_back(s.data);
      },
      [](const sim::GroundTruth&) {});
  for (size_t i = 0; i < samples.size() / 2; ++i) {
    std::visit(
        [&](const auto& d) {
          if constexpr (!std::is_same_v<std::decay_t<decltype(d)>, sim::NmeaSentence>) nav.Add(d);
        },
        samples[i]);
  }
  return nav;
}

void BM_NavigatorSaveState(benchmark::State& state) {
  const core::Navigator nav = HalfIndoorWalk(state.range(0) != 0);
  size_t bytes = 0;
  for (auto _ : state) {
    const std::string snap = nav.SaveState();
    bytes = snap.size();
    benchmark::DoNotOptimize(snap.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_NavigatorSaveState)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_NavigatorLoadState(benchmark::State& state) {
  const core::Navigator nav = HalfIndoorWalk(state.range(0) != 0);
  const std::string snap = nav.SaveState();
  core::Navigator target = nav;  // the same options and map
  for (auto _ : state) {
    if (!target.LoadState(snap).ok()) state.SkipWithError("LoadState failed");
  }
  state.counters["bytes"] = static_cast<double>(snap.size());
}
BENCHMARK(BM_NavigatorLoadState)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Map matching: one step of the particle filter on a mall-like floor plan
// (200 m x 150 m, a grid of 8 x 6 shop blocks of 19 m x 19 m with 6 m
// corridors between them), walking loops around a block with a heading
// 10 deg off; timed once converged (after 200 steps). Reports the particle
// count and the filter's memory. Argument 1: with a compass at every step
// (25 deg, saying the heading is 5 deg off), as the navigator gives it once
// the walk has magnetic evidence; 0: without.
void BM_MapMatcherStep(benchmark::State& state) {
  using core::map::Point2;
  static const core::map::WalkableGrid grid = [] {
    core::map::LevelPlan plan;
    plan.outlines.push_back({{0, 0}, {200, 0}, {200, 150}, {0, 150}});
    for (int i = 0; i < 8; ++i) {
      for (int j = 0; j < 6; ++j) {
        const double x = 6 + i * 25.0, y = 6 + j * 25.0;
        plan.obstacles.push_back({{x, y}, {x + 19, y}, {x + 19, y + 19}, {x, y + 19}});
      }
    }
    return core::map::WalkableGrid::Build(plan);
  }();
  core::map::MapMatcher m(&grid);
  // A loop around the block at (31..50, 31..50), on the corridors' centre
  // lines (x, y = 28 and 53): 25 m legs of 36 steps of 0.7 m.
  m.Reset({28, 28}, 0.5, 15.0 * kPi / 180.0);
  const double bias = 10.0 * kPi / 180.0;
  int64_t k = 0;
  const bool compass = state.range(0) != 0;
  auto step = [&] {
    const int leg = static_cast<int>((k / 36) % 4);
    ++k;
    if (compass) {
      m.SetCompass(core::map::MapMatcher::Compass{-bias / 2, 25.0 * kPi / 180.0});
    }
    m.Step(0.7, leg * kPi / 2 + bias);
  };
  for (int i = 0; i < 200; ++i) step();
  for (auto _ : state) step();
  state.SetItemsProcessed(state.iterations());
  state.counters["particles"] = static_cast<double>(m.size());
  state.counters["reseeds"] = static_cast<double>(m.reseeds());
  state.counters["state_bytes"] = static_cast<double>(m.state_bytes());
  state.counters["grid_bytes"] = static_cast<double>(grid.bytes());
}
BENCHMARK(BM_MapMatcherStep)->Arg(0)->Arg(1);

// Map import's self-intersection check of one ring of N vertices (a simple
// one, so every candidate pair is looked at): the grid search.
void BM_FindSelfIntersection(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<core::map::Point2> ring;
  for (int k = 0; k < n; ++k) {
    const double a = 2 * M_PI * k / n;
    ring.push_back({50 * std::cos(a), 50 * std::sin(a)});
  }
  for (auto _ : state) benchmark::DoNotOptimize(core::map::FindSelfIntersection(ring));
  state.SetComplexityN(n);
}
BENCHMARK(BM_FindSelfIntersection)
    ->RangeMultiplier(10)
    ->Range(1'000, 100'000)
    ->Unit(benchmark::kMillisecond)
    ->Complexity();

// Parsing plus navigation: the whole `seamnav replay --offline` minus the CSV.
void BM_ReplayIpinFile(benchmark::State& state) {
  const std::filesystem::path log =
      std::filesystem::path(SEAMNAV_SOURCE_DIR) /
      "../shared/data/ipin2023/IPIN2023_T3_TrainingTrial51_repetition02.txt";
  if (!std::filesystem::exists(log)) {
    state.SkipWithError("IPIN 2023 recordings not present");
    return;
  }
  client::ReplayOptions o;
  o.input = log;
  int64_t imu = 0;
  for (auto _ : state) {
    auto s = client::ReplayOffline(o, [](const core::NavUpdate&) {});
    benchmark::DoNotOptimize(s.ok());
  }
  (void)logs::ReadIpinFile(log, [&](const logs::LogRecord& r) { imu += IsImu(r); });
  state.SetItemsProcessed(state.iterations() * imu);
}
BENCHMARK(BM_ReplayIpinFile)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace seamnav

BENCHMARK_MAIN();
