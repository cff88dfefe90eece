#include "client/sim_batches.h"

#include <cmath>

#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "core/geo/wgs84.h"
#include "proto/wire/batch_codec.h"

namespace seamnav::client {

core::StatusOr<SimulatedWalk> SimulateWalk(const std::string& route_name, uint64_t seed,
                                           int64_t batch_period_ns,
                                           const sim::SimOptions& options) {
  if (batch_period_ns <= 0) return core::InvalidArgument("batch period must be > 0");
  auto route = sim::DemoRoute(route_name);
  if (!route.ok()) return route.status();
  const sim::Campus campus = sim::DemoCampus();
  auto simulator = sim::Simulator::Create(campus, *route, options, seed);
  if (!simulator.ok()) return simulator.status();

  SimulatedWalk walk;
  wire::BatchBuilder builder;
  uint64_t sequence = 0;
  bool have_window = false;
  int64_t window_end = 0;
  simulator->Run(
      [&](const sim::Sample& s) {
        const int64_t t = s.t_ns();
        if (!have_window) {
          have_window = true;
          window_end = t + batch_period_ns;
        } else if (t >= window_end) {
          if (!builder.empty()) walk.batches.push_back(builder.Take(++sequence));
          while (window_end <= t) window_end += batch_period_ns;
        }
        std::visit(
            [&](const auto& v) {
              using T = std::decay_t<decltype(v)>;
              if constexpr (std::is_same_v<T, sim::NmeaSentence>) {
                builder.AddNmea(v.t_ns, v.sentence);
              } else {
                builder.Add(v);
              }
            },
            s.data);
      },
      [&](const sim::GroundTruth& g) { walk.truth.push_back(g); });
  walk.batches.push_back(builder.Take(++sequence));
  walk.batches.back().set_end_of_walk(true);

  const sim::GroundTruth g0 = simulator->TruthAt(simulator->start_t_ns());
  walk.start.set_lat_deg(g0.lat_deg);
  walk.start.set_lon_deg(g0.lon_deg);
  walk.start.set_floor(g0.level);
  walk.start.set_heading_deg(core::geo::RadToDeg(g0.heading_rad));
  walk.start.set_accuracy_m(0.5);
  return walk;
}

v1::SensorBatch RepeatedBatch(const std::vector<v1::SensorBatch>& walk, uint64_t index) {
  const size_t n = walk.size();
  v1::SensorBatch b = walk[index % n];
  const int64_t span = walk.back().t0_ns() - walk.front().t0_ns() + 1'000'000'000;
  const int64_t shift = static_cast<int64_t>(index / n) * span;
  b.set_t0_ns(b.t0_ns() + shift);
  b.set_end_of_walk(false);
  for (auto& g : *b.mutable_gnss()) g.set_t_ns(g.t_ns() + shift);
  for (auto& m : *b.mutable_nmea()) m.set_t_ns(m.t_ns() + shift);
  b.set_sequence(index + 1);
  return b;
}

}  // namespace seamnav::client
