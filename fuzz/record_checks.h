// Invariants of the core samples the log readers produce: every number they
// hand on is finite (the readers refuse "nan" and "inf" as malformed).
#pragma once

#include <cmath>

#include "core/samples.h"
#include "fuzz_check.h"

namespace seamnav::fuzz {

inline void CheckSample(const core::AccelSample& s) { FUZZ_CHECK(s.accel_mps2.allFinite()); }
inline void CheckSample(const core::GyroSample& s) { FUZZ_CHECK(s.gyro_radps.allFinite()); }
inline void CheckSample(const core::MagSample& s) {
  FUZZ_CHECK(s.mag_uT.allFinite());
  FUZZ_CHECK(!s.bias_uT || s.bias_uT->allFinite());
}
inline void CheckSample(const core::LightSample& s) { FUZZ_CHECK(std::isfinite(s.lux)); }
inline void CheckSample(const core::ProximitySample& s) {
  FUZZ_CHECK(std::isfinite(s.distance_cm));
}
inline void CheckSample(const core::PressureSample& s) {
  FUZZ_CHECK(std::isfinite(s.pressure_hPa));
}
inline void CheckSample(const core::AttitudeSample& s) {
  FUZZ_CHECK(std::isfinite(s.yaw_deg) && std::isfinite(s.pitch_deg) && std::isfinite(s.roll_deg));
}
inline void CheckSample(const core::GnssFix& s) {
  FUZZ_CHECK(std::isfinite(s.lat_deg) && std::isfinite(s.lon_deg));
  FUZZ_CHECK(!s.valid || (std::fabs(s.lat_deg) <= 90.0 && std::fabs(s.lon_deg) <= 180.0));
}

}  // namespace seamnav::fuzz
