// Outdoor PDR/GNSS/magnetic EKF of Zeng et al. 2018, section IV.B.2,
// equations (18)-(22).
//
// State (18), named by StateIndex:
//   x = [E, N, P, phi]^T
//   E, N  position in the local east/north frame (geo::LocalFrame), m
//   P     step length, m
//   phi   walking heading, rad clockwise from north, kept in [0, 2*pi)
//
// Prediction, once per detected step (20), with an optional control input u,
// the gyro heading increment since the previous step (rad, clockwise
// positive, as HeadingKf's):
//   phi_m     = phi_k + u / 2
//   E_{k+1}   = E_k + P_k sin(phi_m) + w_E
//   N_{k+1}   = N_k + P_k cos(phi_m) + w_N
//   P_{k+1}   = P_k + w_P
//   phi_{k+1} = phi_k + u + w_phi
// Heading clockwise from north, so east goes with sin and north with cos (the
// paper writes the step with phi_k). With u = 0, i.e. Predict(t_ns) without a
// control, this is eq. (20) exactly: heading constant, turns enter only
// through heading measurements. With the control (Predict(t_ns, u), beyond
// the paper), the heading follows the gyro between measurements and the step
// is taken along the mid-step heading phi + u/2: for a walk of constant
// curvature over the step that is exactly the chord's direction, so a turn
// within one step costs no cross-track error.
//
// Jacobian (22), d f / d x at x_k (returned by OutdoorTransitionJacobian):
//   [ 1 0 sin(phi_m)  P cos(phi_m) ]
//   [ 0 1 cos(phi_m) -P sin(phi_m) ]
//   [ 0 0 1           0            ]
//   [ 0 0 0           1            ]
// and d f / d u = [P cos(phi_m) / 2, -P sin(phi_m) / 2, 0, 1]^T
// (OutdoorControlJacobian), through which the turn noise enters.
//
// Process noise per step:
//   Q = diag(s_pos^2, s_pos^2, s_P^2, s_phi^2) + G G^T * q_turn * |u|
// with s_phi = heading_sigma_per_step_rad when a control is given and
// uncontrolled_heading_sigma_per_step_rad when not (the paper's constant
// heading must be free to follow a turn through the measurements).
//
// Measurements (21), H selecting rows of x (eq. 19's Z = [Z_GPS Z_PDR]):
//   UpdateGnss:       [E, N] of a GNSS fix (see below for fixes between
//                     steps), 2x2 covariance (see
//                     GnssCovarianceFromHdop / ...FromAndroidAccuracy), gate
//                     chi2(2) 99.9% = 13.8 by default.
//   UpdateStepLength: P, the GNSS-calibrated step length
//                     (pdr::StepLengthEstimator), m, variance m^2.
//   UpdateHeading:    phi, e.g. HeadingKf::AsMeasurement(), rad, variance
//                     rad^2; the innovation is wrapped to (-pi, pi].
// Each update gates on the squared Mahalanobis distance (update.h), then uses
// the Joseph form P = (I - KH) P (I - KH)^T + K R K^T, symmetrises, and solves
// with the Cholesky factor of S (never an explicit inverse). The step length
// is clamped to [min_step_length_m, max_step_length_m] after every operation.
// The KF heading fed to UpdateHeading is itself filtered, so successive
// values are correlated; the EKF treats them as white, as the paper does (a
// conservative heading variance, or a lower update rate, compensates).
//
// Time: int64 ns. Predict refuses a time before the filter's (OUT_OF_RANGE,
// state unchanged; equal allowed). Hold(t_ns) moves the filter's time without
// a step (the walker stood since the last step): state and covariance are
// unchanged, the cadence is broken (the next step's interval does not count),
// and fixes after it are applied at a = 0. Updates are applied to the current
// state (the last step) when |m.t_ns - t_ns()| <= max_update_time_offset_ns,
// else rejected as kTimeMismatch.
//
// GNSS between steps (beyond the paper, gnss_step_extrapolation, default on).
// A 1 Hz fix falls anywhere between two ~0.55 s steps, so the walker is up to
// a step ahead of the last step's state: applied there as in (21), the fixes
// lead the state by half a step on average (~0.4 m, a bias along the track
// that the filter would treat as noise). Instead the fix is modelled at the
// fraction a = (t_fix - t_step) / (last step interval), clamped to [-1, 1], of
// a step along the current heading:
//   h(x) = [E + a P sin(phi), N + a P cos(phi)]
//   H    = [[1, 0, a sin(phi),  a P cos(phi)],
//           [0, 1, a cos(phi), -a P sin(phi)]]
// (a < 0: a fix timed before the last step, delivered late). a = 0 (eq. 21
// exactly) before two steps are known, after a step interval longer than
// max_step_interval_ns (the walker had stopped), and when |t_fix - t_step|
// exceeds 1.5 step intervals (no step came when due: probably standing).
//
// Failures. Input is checked at the boundary (non-finite, non-positive or
// asymmetric covariance, values out of bounds): rejected, state unchanged. A
// numerical failure (S not SPD, non-finite Mahalanobis distance, gain, state
// or covariance) never aborts: the operation is discarded so the filter stays
// at its last good state, reset_count() is incremented and the outcome says
// so. The covariance is re-initialised to the options' reset covariance
// around the last good mean when the current covariance is itself no longer
// SPD, or after max_consecutive_failures failures in a row; a prediction that
// fails is retried once after that re-initialisation (the step did happen),
// and Predict returns NUMERICAL either way.
//
// Cost (g++ 12 -O2, one core of the 2-core CI machine): Predict ~50-70 ns,
// UpdateGnss ~150 ns, UpdateHeading / UpdateStepLength ~100 ns; fixed-size
// Eigen, no allocation.
// Thread safety: not thread-safe; one instance per walker.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "core/filter/update.h"
#include "core/status.h"

namespace seamnav::core::filter {

// Eq. (18) state layout.
enum StateIndex : int {
  kEast = 0,
  kNorth = 1,
  kStepLength = 2,
  kHeading = 3,
};
inline constexpr int kOutdoorStateSize = 4;

using OutdoorState = Eigen::Matrix<double, kOutdoorStateSize, 1>;
using OutdoorCovariance = Eigen::Matrix<double, kOutdoorStateSize, kOutdoorStateSize>;
using OutdoorJacobian = Eigen::Matrix<double, kOutdoorStateSize, kOutdoorStateSize>;
using OutdoorControlVector = Eigen::Matrix<double, kOutdoorStateSize, 1>;

// Largest |east|, |north| accepted, m (far beyond any local tangent plane).
inline constexpr double kMaxAbsPositionM = 1e8;

// Eq. (20) transition f(x, u) (noise-free); the heading is wrapped to
// [0, 2*pi). u = 0 is the paper's exact form.
OutdoorState OutdoorTransition(const OutdoorState& x, double heading_increment_rad);
// Eq. (22): d f / d x at (x, u).
OutdoorJacobian OutdoorTransitionJacobian(const OutdoorState& x, double heading_increment_rad);
// d f / d u at (x, u).
OutdoorControlVector OutdoorControlJacobian(const OutdoorState& x, double heading_increment_rad);

// GNSS measurement function of a fix a fraction step_fraction of a step after
// the state's step (see "GNSS between steps"): [E, N] + a P [sin, cos](phi),
// m, and its Jacobian d h / d x. step_fraction = 0 is eq. (21)'s E, N rows.
Eigen::Vector2d OutdoorGnssPrediction(const OutdoorState& x, double step_fraction);
Eigen::Matrix<double, 2, kOutdoorStateSize> OutdoorGnssJacobian(const OutdoorState& x,
                                                                double step_fraction);

struct OutdoorEkfOptions {
  // Per-step position noise, each of east and north, m. Step-to-step
  // variability of a pedestrian's stride (2-4% of 0.7 m), the centre of mass'
  // lateral sway (+-2-3 cm at the stride frequency) and the jitter between the
  // phone's heading and the walking direction (2-3 deg x 0.7 m): ~0.05 m.
  double position_sigma_per_step_m = 0.05;
  // Step-length random walk per step, m. The walker's mean stride changes
  // slowly (pace, slope, fatigue); step-to-step variability is in the position
  // noise above, not here. 1 mm/step lets P drift 3 cm over 1000 steps of
  // evidence-free walking and gives, with 3 m GNSS at 1 Hz and 0.55 s steps, a
  // steady-state 1-sigma of 1.3% (straight) to 1.6% (with corners) and a
  // time constant of ~60 steps; 2 mm: 2.2%, 1 cm/step (sometimes quoted): 7%.
  double step_length_sigma_per_step_m = 0.001;
  // Per-step heading noise with a gyro control input, rad: the walking
  // direction's wobble around the phone heading and the control's error while
  // walking straight (1 deg).
  double heading_sigma_per_step_rad = 0.017453292519943295;
  // Per-step heading noise without a control (the paper's eq. 20), rad: the
  // heading must follow turns through the measurements alone. 10 deg: with a
  // 5 deg heading measurement per step the gain is ~0.8 and the 99.9% gate
  // accepts jumps up to ~40 deg per step (a 90 deg corner in 3 steps).
  double uncontrolled_heading_sigma_per_step_rad = 0.17453292519943295;
  // Turn noise of the control, rad^2 per radian turned (as HeadingKf's: a
  // 90 deg turn adds 3.2 deg, 1 sigma).
  double turn_variance_rad2_per_rad = 2e-3;
  // Bounds of the step-length state and of step-length measurements, m.
  double min_step_length_m = 0.2;
  double max_step_length_m = 1.5;
  // Largest |measurement time - filter time| applied, ns (about the period of
  // a slow step).
  int64_t max_update_time_offset_ns = 1'000'000'000;
  // Model a GNSS fix between steps at its fraction of a step (see above).
  bool gnss_step_extrapolation = true;
  // Longest step interval taken as walking cadence, ns.
  int64_t max_step_interval_ns = 2'000'000'000;
  // Covariance after a numerical failure (1 sigma): loose enough for GNSS to
  // re-converge, tight enough not to gate the next fixes out.
  double reset_position_sigma_m = 10.0;
  double reset_step_length_sigma_m = 0.1;
  double reset_heading_sigma_rad = 0.3490658503988659;  // 20 deg
  // Numerical failures in a row after which the covariance is re-initialised.
  int max_consecutive_failures = 3;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(position_sigma_per_step_m, step_length_sigma_per_step_m, heading_sigma_per_step_rad,
       uncontrolled_heading_sigma_per_step_rad, turn_variance_rad2_per_rad, min_step_length_m,
       max_step_length_m, max_update_time_offset_ns, gnss_step_extrapolation, max_step_interval_ns,
       reset_position_sigma_m, reset_step_length_sigma_m, reset_heading_sigma_rad,
       max_consecutive_failures);
  }
};

class OutdoorEkf {
 public:
  // Precondition: options.Validate().ok() (use Create() to check).
  explicit OutdoorEkf(const OutdoorEkfOptions& options = {});
  static StatusOr<OutdoorEkf> Create(const OutdoorEkfOptions& options);

  // Starts (or restarts) the filter at t_ns. Heading rad clockwise from north
  // (any value; wrapped). INVALID_ARGUMENT (state unchanged) for non-finite
  // values, |east|/|north| > kMaxAbsPositionM, a step length outside the
  // bounds, or a covariance that is non-finite, asymmetric or not SPD.
  Status Initialise(int64_t t_ns, double east_m, double north_m, double step_length_m,
                    double heading_rad, const OutdoorCovariance& covariance);
  Status Initialise(int64_t t_ns, const OutdoorState& x, const OutdoorCovariance& covariance);
  // diag(sigma^2) in the state layout.
  static OutdoorCovariance DiagonalCovariance(double sigma_east_m, double sigma_north_m,
                                              double sigma_step_length_m, double sigma_heading_rad);
  // Back to uninitialised (counters kept).
  void Clear();

  // One step detected at t_ns. Without a control: eq. (20) as printed
  // (heading constant). With heading_increment_rad (finite, clockwise
  // positive): the gyro heading change since the previous step. Errors:
  // FAILED_PRECONDITION before Initialise, OUT_OF_RANGE for t_ns < t_ns(),
  // INVALID_ARGUMENT for a non-finite increment (state unchanged); NUMERICAL
  // after a recovered numerical failure (see the header comment).
  Status Predict(int64_t t_ns);
  Status Predict(int64_t t_ns, double heading_increment_rad);
  // No step between the filter's time and t_ns: the walker stood still (see
  // "Time" above). FAILED_PRECONDITION before Initialise, OUT_OF_RANGE for
  // t_ns < t_ns() (state unchanged).
  Status Hold(int64_t t_ns);

  // GNSS east/north, m (local frame), covariance m^2.
  UpdateResult UpdateGnss(const PositionMeasurement& gnss);
  // The same with the fix's fraction of a step after the filter's step given
  // by the caller, who knows when the next step came (see "GNSS between
  // steps"; 0 is eq. 21). step_fraction must be finite, in [-1, 1.5].
  UpdateResult UpdateGnss(const PositionMeasurement& gnss, double step_fraction);
  // GNSS-calibrated step length, m, variance m^2; value within the bounds.
  UpdateResult UpdateStepLength(const ScalarMeasurement& step_length);
  // Heading, rad clockwise from north (any value), variance rad^2.
  UpdateResult UpdateHeading(const ScalarMeasurement& heading);

  bool initialised() const { return initialised_; }
  int64_t t_ns() const { return t_ns_; }
  // Interval between the last two steps, ns (0 until known).
  int64_t last_step_interval_ns() const { return last_step_interval_ns_; }
  const OutdoorState& state() const { return x_; }
  const OutdoorCovariance& covariance() const { return p_; }
  double east_m() const { return x_(kEast); }
  double north_m() const { return x_(kNorth); }
  double step_length_m() const { return x_(kStepLength); }
  double heading_rad() const { return x_(kHeading); }  // [0, 2*pi)
  // 1-sigma horizontal position uncertainty, m: sqrt of the LARGER eigenvalue
  // of the east/north covariance block, i.e. the semi-major axis of the
  // 1-sigma error ellipse (conservative: the worst direction).
  double position_sigma_m() const;
  // sqrt(trace / 2) of the same block, m: the per-axis RMS sigma (DRMS /
  // sqrt(2)); <= position_sigma_m().
  double position_rms_sigma_m() const;

  int64_t step_count() const { return step_count_; }
  int64_t applied_count() const { return applied_count_; }
  int64_t gated_count() const { return gated_count_; }
  int64_t rejected_count() const { return rejected_count_; }
  // Numerical failures recovered from (the filter kept its last good state).
  int64_t reset_count() const { return reset_count_; }
  // Of those, how many re-initialised the covariance.
  int64_t reinitialise_count() const { return reinitialise_count_; }

  const OutdoorEkfOptions& options() const { return options_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("filter.OutdoorEkf");
    ar(initialised_, t_ns_, stepped_, last_step_interval_ns_, x_, p_, step_count_, applied_count_,
       gated_count_, rejected_count_, reset_count_, reinitialise_count_, consecutive_failures_);
  }

 private:
  // Eq. (20)-(22) step; u = 0 and s_phi the uncontrolled noise for the
  // paper's form.
  Status PredictImpl(int64_t t_ns, double heading_increment_rad, double heading_sigma_rad);
  // Tentative prediction from the current state into (x, p); false if the
  // result is not finite or has a non-positive variance.
  bool Propagate(double heading_increment_rad, double heading_sigma_rad, OutdoorState* x,
                 OutdoorCovariance* p) const;
  // The EKF update of an M-row measurement with Jacobian h (eq. 21's rows, or
  // the GNSS model between steps): innovation y (angles already wrapped),
  // covariance r.
  template <int M>
  UpdateResult Correct(const Eigen::Matrix<double, M, kOutdoorStateSize>& h,
                       const Eigen::Matrix<double, M, 1>& y, const Eigen::Matrix<double, M, M>& r,
                       double gate_chi2);
  UpdateResult Reject(UpdateReason reason, double mahalanobis_sq);
  // Numerical failure bookkeeping: counts, and re-initialises the covariance
  // when it is unhealthy or failures repeat. Returns the result to hand back.
  UpdateResult Fail(UpdateReason reason, double mahalanobis_sq);
  void ReinitialiseCovariance();
  void ClampStepLength(OutdoorState* x) const;
  void CommitStep(int64_t t_ns, const OutdoorState& x, const OutdoorCovariance& p);
  // The fraction a of a step for a GNSS fix at t_ns (see the header comment).
  double GnssStepFraction(int64_t t_ns) const;
  // UpdateGnss with the caller's step fraction, or (nullptr) the estimated one.
  UpdateResult UpdateGnssImpl(const PositionMeasurement& gnss, const double* step_fraction);

  OutdoorEkfOptions options_;
  bool initialised_ = false;
  int64_t t_ns_ = 0;
  bool stepped_ = false;  // a Predict since Initialise
  int64_t last_step_interval_ns_ = 0;
  OutdoorState x_ = OutdoorState::Zero();
  OutdoorCovariance p_ = OutdoorCovariance::Identity();

  int64_t step_count_ = 0;
  int64_t applied_count_ = 0;
  int64_t gated_count_ = 0;
  int64_t rejected_count_ = 0;
  int64_t reset_count_ = 0;
  int64_t reinitialise_count_ = 0;
  int consecutive_failures_ = 0;
};

}  // namespace seamnav::core::filter
