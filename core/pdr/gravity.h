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
  explicit GravityEstimator(double time_constant_s = 1.0) : tau_s_(time_constant_s) { UpdateUp(); }

  void Add(const AccelSample& s);
  void Reset() { *this = GravityEstimator(tau_s_); }

  bool ready() const { return count_ > 0; }
  // Gravity reaction in the body frame (points "up" in the phone frame when the
  // phone is still: accelerometers read +g upward), m/s^2.
  const Eigen::Vector3d& gravity_mps2() const { return g_mps2_; }
  // Unit vector along gravity_mps2(); (0,0,1) until the first sample.
  const Eigen::Vector3d& up_unit() const { return up_unit_; }

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.GravityEstimator");
    ar(tau_s_, g_mps2_, up_unit_, last_t_ns_, count_, alpha_dt_ns_, alpha_);
  }

 private:
  // Every accelerometer, gyroscope and magnetometer sample reads the unit
  // vector: it is normalised once per accelerometer sample instead.
  void UpdateUp();

  double tau_s_;
  Eigen::Vector3d g_mps2_ = Eigen::Vector3d(0, 0, 9.80665);
  Eigen::Vector3d up_unit_ = Eigen::Vector3d::UnitZ();
  int64_t last_t_ns_ = 0;
  int64_t count_ = 0;
  // The low-pass gain of the last interval: phones mostly repeat the same
  // spacing, and the exp() is then the same too. (The initial pair is
  // consistent: a negative interval clamps to 0 s, whose gain is 0.)
  int64_t alpha_dt_ns_ = -1;
  double alpha_ = 0.0;
};

}  // namespace seamnav::core::pdr
