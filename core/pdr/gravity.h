// Gravity direction from the accelerometer: a first-order low-pass whose time
// constant is in seconds, so it behaves the same at 50 Hz and at 400 Hz and
// tolerates jittered sample spacing.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "core/samples.h"

namespace seamnav::core::pdr {

class GravityEstimator {
 public:
  // time_constant_s: how quickly the estimate follows a change of phone attitude.
  explicit GravityEstimator(double time_constant_s = 1.0) : tau_s_(time_constant_s) {}

  void Add(const AccelSample& s);
  void Reset() { *this = GravityEstimator(tau_s_); }

  bool ready() const { return count_ > 0; }
  // Gravity reaction in the body frame (points "up" in the phone frame when the
  // phone is still: accelerometers read +g upward), m/s^2.
  const Eigen::Vector3d& gravity_mps2() const { return g_mps2_; }
  // Unit vector along gravity_mps2(); (0,0,1) until the first sample.
  Eigen::Vector3d up_unit() const;

 private:
  double tau_s_;
  Eigen::Vector3d g_mps2_ = Eigen::Vector3d(0, 0, 9.80665);
  int64_t last_t_ns_ = 0;
  int64_t count_ = 0;
};

}  // namespace seamnav::core::pdr
