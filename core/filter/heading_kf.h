// Outdoor heading Kalman filter of Zeng et al. 2018, section IV.B.1,
// equations (15)-(17). Scalar state phi: the walking heading, radians
// clockwise from (true or magnetic, the caller's choice; the same for all
// inputs) north.
//
//   (15) phi_k = phi_{k-1} + u_{k-1} + w_k          F = G = 1
//   (16) u_{k-1} = integral over (t_{k-1}, t_k] of the gyro heading rate
//   (17) z_k = phi_k + v_k                          H = 1
//
// u is the gyro heading increment since the previous Predict, in the heading
// convention (clockwise positive, see core/pdr/gyro_heading.h: a
// counter-clockwise rotation about "up" decreases it). Feed the increments of
// the eq. (7)-gated heading (GyroHeading::heading_rad() differences, wrapped):
// they are bias-free walking straight, which the process noise defaults
// assume. The ungated integral works too but its gyro bias then makes the
// filter lag by about bias * sqrt(R / q) (R: magnetic variance, q: random walk
// below): raise random_walk_rad2_per_s.
//
// Process noise of one prediction over dt seconds turning by u radians:
//   Q = random_walk_rad2_per_s * dt + turn_variance_rad2_per_rad * |u|
// both linear in their argument, so the filter gives the same answer however
// the caller splits the gyro increments (per sample, per step, per block).
//
// Measurement z: the calibrated, tilt-compensated magnetic heading (corrected
// for declination if the state is in true north), rad, with its variance
// rad^2. Indoors and near steel the magnetic field is disturbed: such readings
// are gated by the Mahalanobis distance of the innovation (see update.h). The
// innovation is wrapped to (-pi, pi], so 359 deg vs 1 deg is a 2 deg error.
// Magnetometer samples at 50 Hz are not independent (disturbances are
// spatial, not white): update at about the step rate or 1 Hz with the
// per-reading variance, or inflate it.
//
// The variance is kept within [min_variance_rad2, max_variance_rad2]: the
// floor keeps the gate from locking onto a wrong heading after many updates,
// the ceiling (pi^2 / 3, a heading uniform on the circle) is where the
// Gaussian stops meaning anything. While magnetic readings are gated, the
// variance grows with Q, so the gate widens and a persistent, genuine heading
// change is eventually accepted, but slowly (with the defaults a 40 deg error
// at 1 Hz, 5 deg readings: ~6 minutes). consecutive_gated() lets the caller
// decide sooner, e.g. re-Initialise from the magnetometer after N gated
// readings while the field is known to be clean (outdoors, low variance).
//
// Time: int64 ns. Predict refuses a time before the filter's (OUT_OF_RANGE,
// state unchanged; equal times are allowed, dt = 0). An update is applied to
// the current state when |m.t_ns - t_ns()| <= max_update_time_offset_ns
// (the caller predicts to the measurement's time first when it can), else
// rejected as kTimeMismatch.
//
// Cost: Predict and Update are a few tens of ns; no allocation.
// Thread safety: not thread-safe; one instance per walker.
#pragma once

#include <cstdint>

#include "core/filter/update.h"
#include "core/status.h"

namespace seamnav::core::filter {

struct HeadingKfOptions {
  // Random-walk part of eq. (15)'s w_k, rad^2/s. The control's error between
  // magnetic updates: body and phone yaw wobble and residual gyro bias,
  // 0.57 deg/sqrt(s). With 5 deg magnetic readings at 1 Hz the steady state is
  // sigma ~1.7 deg and the magnetic noise is averaged over sqrt(R/q) ~9 s.
  double random_walk_rad2_per_s = 1e-4;
  // Turn part of w_k, rad^2 per radian turned: gyro scale-factor and
  // misalignment errors (1-3%) and eq. (7)'s turn-edge residue (~1-4 deg per
  // 90 deg turn, see gyro_heading.h): a 90 deg turn adds 3.2 deg (1 sigma).
  double turn_variance_rad2_per_rad = 2e-3;
  // Variance bounds, rad^2: (0.1 deg)^2 and pi^2 / 3.
  double min_variance_rad2 = 3.0461741978670857e-06;
  double max_variance_rad2 = 3.2898681336964524;
  // Largest |measurement time - filter time| applied, ns.
  int64_t max_update_time_offset_ns = 1'000'000'000;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(random_walk_rad2_per_s, turn_variance_rad2_per_rad, min_variance_rad2, max_variance_rad2,
       max_update_time_offset_ns);
  }
};

class HeadingKf {
 public:
  // Precondition: options.Validate().ok() (use Create() to check).
  explicit HeadingKf(const HeadingKfOptions& options = {});
  static StatusOr<HeadingKf> Create(const HeadingKfOptions& options);

  // Starts (or restarts) the filter at t_ns with heading_rad (clockwise from
  // north, any value; wrapped) and variance_rad2 > 0 (clamped to the bounds).
  // INVALID_ARGUMENT for non-finite input or variance <= 0 (state unchanged).
  Status Initialise(int64_t t_ns, double heading_rad, double variance_rad2);
  // Back to uninitialised (counters kept).
  void Clear();

  // Eqs. (15)-(16): advances to t_ns, turning by heading_increment_rad
  // (clockwise positive). FAILED_PRECONDITION before Initialise, OUT_OF_RANGE
  // for t_ns < t_ns(), INVALID_ARGUMENT for a non-finite increment; the state
  // is unchanged on any error.
  Status Predict(int64_t t_ns, double heading_increment_rad);

  // Eq. (17): magnetic_heading.value in rad clockwise from north (any value),
  // .variance in rad^2.
  UpdateResult Update(const ScalarMeasurement& magnetic_heading);

  bool initialised() const { return initialised_; }
  // Time of the state, ns.
  int64_t t_ns() const { return t_ns_; }
  // Heading, rad clockwise from north, in [0, 2*pi).
  double heading_rad() const { return heading_rad_; }
  double variance_rad2() const { return variance_rad2_; }
  double sigma_rad() const;
  // The filtered heading as a measurement for OutdoorEkf::UpdateHeading (the
  // paper's phi_PDR of eq. 19). Note that successive outputs are correlated
  // (filtered), which the EKF treats as white, as the paper does.
  ScalarMeasurement AsMeasurement(double gate_chi2 = kChi2Dof1P999) const;

  int64_t predict_count() const { return predict_count_; }
  int64_t applied_count() const { return applied_count_; }
  int64_t gated_count() const { return gated_count_; }
  int64_t rejected_count() const { return rejected_count_; }
  // Magnetic readings gated in a row since the last applied one.
  int64_t consecutive_gated() const { return consecutive_gated_; }
  // Numerical failures recovered from (state kept at its last good value).
  int64_t reset_count() const { return reset_count_; }

  const HeadingKfOptions& options() const { return options_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("filter.HeadingKf");
    ar(initialised_, t_ns_, heading_rad_, variance_rad2_, predict_count_, applied_count_,
       gated_count_, rejected_count_, consecutive_gated_, reset_count_);
  }

 private:
  UpdateResult Reject(UpdateReason reason, double mahalanobis_sq);
  double ClampVariance(double variance_rad2) const;

  HeadingKfOptions options_;
  bool initialised_ = false;
  int64_t t_ns_ = 0;
  double heading_rad_ = 0.0;  // [0, 2*pi)
  double variance_rad2_ = 0.0;

  int64_t predict_count_ = 0;
  int64_t applied_count_ = 0;
  int64_t gated_count_ = 0;
  int64_t rejected_count_ = 0;
  int64_t consecutive_gated_ = 0;
  int64_t reset_count_ = 0;
};

}  // namespace seamnav::core::filter
