// A simulated walk (client/sim) as the SensorBatches a phone would stream,
// with its ground truth: the engine of `seamnav simulate` and of the
// service's integration tests.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "client/sim/simulator.h"
#include "core/status.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::client {

struct SimulatedWalk {
  std::vector<v1::SensorBatch> batches;  // sequence 1.., the last has end_of_walk
  std::vector<sim::GroundTruth> truth;
  v1::StartFix start;  // the walker's pose at the first sample (a door fix)
};

// route: a DemoRoute name (sim::DemoRouteNames()); batches cover
// batch_period_ns of walk time each.
core::StatusOr<SimulatedWalk> SimulateWalk(const std::string& route, uint64_t seed,
                                           int64_t batch_period_ns,
                                           const sim::SimOptions& options = {});

// Batch `index` (0-based) of the walk repeated without end: walk[index % n]
// with its times moved on by whole repetitions (a repetition lasts the walk's
// span plus one second), sequence index + 1 and end_of_walk cleared. For
// sessions longer than one walk (the load generator, the service benchmark).
v1::SensorBatch RepeatedBatch(const std::vector<v1::SensorBatch>& walk, uint64_t index);

}  // namespace seamnav::client
