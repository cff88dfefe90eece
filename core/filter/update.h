// The one measurement/update shape of the filters (after robot_localization's
// FilterBase and OpenVINS' Updater): a measurement carries its time, value,
// covariance and a gate; every update returns an UpdateResult that says
// whether it was applied, gated (a plausible-looking but statistically
// inconsistent measurement: an outlier) or rejected (bad input at the boundary,
// or a numerical failure), and why.
//
// Gate: a measurement is gated when its squared Mahalanobis distance
//   d2 = y^T S^-1 y,   y = z - h(x) (angles wrapped),  S = H P H^T + R
// exceeds gate_chi2. The defaults are the 99.9% quantiles of chi-square with
// the measurement's degrees of freedom (a good measurement is gated once in a
// thousand). gate_chi2 = +infinity disables the gate; NaN or <= 0 is invalid.
//
// Thread safety: plain values; the helpers are pure.
#pragma once

#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "core/status.h"

namespace seamnav::core::filter {

// Chi-square 99.9% quantiles: P(chi2(dof) > q) = 0.001.
inline constexpr double kChi2Dof1P999 = 10.827566170662733;
inline constexpr double kChi2Dof2P999 = 13.815510557964274;  // = -2 ln(0.001)

enum class UpdateOutcome {
  kApplied,   // the state and covariance were updated
  kGated,     // valid input, d2 > gate_chi2: an outlier, state unchanged
  kRejected,  // invalid input or numerical failure, state unchanged
};

enum class UpdateReason {
  kNone,                  // kApplied
  kMahalanobisGate,       // kGated
  kNotInitialised,        // kRejected: Initialise() first
  kNonFiniteValue,        // kRejected: NaN/Inf in the value
  kNonFiniteCovariance,   // kRejected: NaN/Inf in the covariance
  kNonPositiveVariance,   // kRejected: a variance <= 0, or a covariance not SPD
  kAsymmetricCovariance,  // kRejected: covariance not symmetric
  kInvalidGate,           // kRejected: gate_chi2 NaN or <= 0
  kValueOutOfBounds,      // kRejected: e.g. a step length outside the options' bounds
  kTimeMismatch,          // kRejected: |t_ns - filter time| above the options' tolerance
  // Numerical failures: the update is discarded (the filter keeps its last good
  // state) and counted as a reset; the covariance may have been re-initialised
  // (UpdateResult::filter_reset).
  kInnovationNotSpd,  // kRejected: Cholesky of S failed
  kNonFiniteResult,   // kRejected: non-finite d2, gain, state or covariance
};

const char* UpdateOutcomeName(UpdateOutcome outcome);
const char* UpdateReasonName(UpdateReason reason);

struct UpdateResult {
  using Outcome = UpdateOutcome;

  Outcome outcome = Outcome::kRejected;
  // Squared Mahalanobis distance of the innovation (dimensionless); NaN when it
  // was not computed (input rejected before it).
  double mahalanobis_sq = std::numeric_limits<double>::quiet_NaN();
  UpdateReason reason = UpdateReason::kNone;
  // True when this call hit a numerical failure and the filter was reset to
  // its last good state (and possibly had its covariance re-initialised).
  bool filter_reset = false;

  bool applied() const { return outcome == Outcome::kApplied; }
  bool gated() const { return outcome == Outcome::kGated; }
  bool rejected() const { return outcome == Outcome::kRejected; }
  // Numerical failure (kInnovationNotSpd, kNonFiniteResult).
  bool numerical_failure() const {
    return reason == UpdateReason::kInnovationNotSpd || reason == UpdateReason::kNonFiniteResult;
  }
};

// Applied and gated -> OK (a gated outlier is a normal event); bad input ->
// INVALID_ARGUMENT (FAILED_PRECONDITION before Initialise, OUT_OF_RANGE for a
// time mismatch or bounds); numerical failure -> NUMERICAL. Allocates the
// message only when not OK.
Status ToStatus(const UpdateResult& result);

// One scalar measurement: value in the filter's units (documented by each
// Update* function), variance in those units squared.
struct ScalarMeasurement {
  int64_t t_ns = 0;
  double value = 0.0;
  double variance = 0.0;  // must be set: 0 is rejected
  double gate_chi2 = kChi2Dof1P999;
};

// A horizontal position in the local east/north frame (geo::LocalFrame), m;
// covariance m^2 (row/column 0 east, 1 north).
struct PositionMeasurement {
  int64_t t_ns = 0;
  Eigen::Vector2d value_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();  // must be set
  double gate_chi2 = kChi2Dof2P999;
};

// GNSS covariance helpers (isotropic, east/north uncorrelated).
//
// From HDOP and a user-equivalent range error (1-sigma pseudorange error,
// m; 3-6 m for phone chipsets): HDOP is defined by
// sqrt(sigma_E^2 + sigma_N^2) = HDOP * UERE, so each axis gets
// (HDOP * UERE)^2 / 2. Preconditions: hdop > 0, uere_m > 0 (else a zero matrix
// is returned, which the updates reject).
Eigen::Matrix2d GnssCovarianceFromHdop(double hdop, double uere_m);
// From Android Location.getAccuracy(): the radius of 68% horizontal
// confidence, m. For an isotropic 2-D Gaussian, P(r <= a) = 1 - exp(-a^2 /
// (2 sigma^2)) = 0.68 gives sigma = a / sqrt(-2 ln 0.32) = a / 1.5096 per
// axis. Precondition: accuracy_m > 0 (else a zero matrix).
Eigen::Matrix2d GnssCovarianceFromAndroidAccuracy(double accuracy_m);

// Wraps an angle to [0, 2*pi) (the reporting convention of headings).
double WrapTwoPi(double angle_rad);

// |a_ns - b_ns| <= tolerance_ns, without signed overflow for any int64 pair.
bool TimesWithin(int64_t a_ns, int64_t b_ns, int64_t tolerance_ns);
// (to_ns - from_ns) in seconds, the difference taken in integers (exact,
// no overflow) and converted once. Precondition: to_ns >= from_ns.
double ElapsedSeconds(int64_t from_ns, int64_t to_ns);

// Boundary checks shared by the filters (kNone when valid).
UpdateReason ValidateScalar(const ScalarMeasurement& m);
UpdateReason ValidatePosition(const PositionMeasurement& m);

}  // namespace seamnav::core::filter
