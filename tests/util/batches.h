// Small hand-made batches for service tests.
#pragma once

#include <cstdint>
#include <string>

#include "seamnav/v1/navigation.pb.h"

namespace seamnav::testing {

// One second of 50 Hz accelerometer (a phone lying still) from start_ns.
inline v1::SensorBatch StillSecond(uint64_t sequence, int64_t start_ns) {
  v1::SensorBatch b;
  b.set_sequence(sequence);
  b.set_t0_ns(start_ns);
  auto* a = b.mutable_accel_mps2();
  for (int i = 0; i < 50; ++i) {
    a->add_dt_ns(i == 0 ? 0 : 20'000'000);
    a->add_x(0.1f);
    a->add_y(0.2f);
    a->add_z(9.8f);
  }
  return b;
}

// An open request with a start fix and heading.
inline v1::OpenSession OpenWithStart(const std::string& device_id) {
  v1::OpenSession open;
  open.set_device_id(device_id);
  open.mutable_start()->set_lat_deg(51.75);
  open.mutable_start()->set_lon_deg(-1.25);
  open.mutable_start()->set_heading_deg(0);
  return open;
}

}  // namespace seamnav::testing
