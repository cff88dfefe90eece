#include "core/filter/update.h"

#include <cmath>
#include <string>
#include <utility>

#include "core/geo/wgs84.h"

namespace seamnav::core::filter {

const char* UpdateOutcomeName(UpdateOutcome outcome) {
  switch (outcome) {
    case UpdateOutcome::kApplied:
      return "applied";
    case UpdateOutcome::kGated:
      return "gated";
    case UpdateOutcome::kRejected:
      return "rejected";
  }
  return "unknown";
}

const char* UpdateReasonName(UpdateReason reason) {
  switch (reason) {
    case UpdateReason::kNone:
      return "none";
    case UpdateReason::kMahalanobisGate:
      return "mahalanobis distance above the gate";
    case UpdateReason::kNotInitialised:
      return "filter not initialised";
    case UpdateReason::kNonFiniteValue:
      return "non-finite measurement value";
    case UpdateReason::kNonFiniteCovariance:
      return "non-finite measurement covariance";
    case UpdateReason::kNonPositiveVariance:
      return "measurement covariance not positive definite";
    case UpdateReason::kAsymmetricCovariance:
      return "measurement covariance not symmetric";
    case UpdateReason::kInvalidGate:
      return "invalid gate (NaN or <= 0)";
    case UpdateReason::kValueOutOfBounds:
      return "measurement value out of bounds";
    case UpdateReason::kTimeMismatch:
      return "measurement time too far from the filter time";
    case UpdateReason::kInnovationNotSpd:
      return "innovation covariance not positive definite";
    case UpdateReason::kNonFiniteResult:
      return "non-finite result";
  }
  return "unknown";
}

Status ToStatus(const UpdateResult& result) {
  if (result.outcome != UpdateOutcome::kRejected) return Status::Ok();
  std::string message = std::string("update rejected: ") + UpdateReasonName(result.reason);
  switch (result.reason) {
    case UpdateReason::kNotInitialised:
      return FailedPrecondition(std::move(message));
    case UpdateReason::kTimeMismatch:
    case UpdateReason::kValueOutOfBounds:
      return OutOfRange(std::move(message));
    case UpdateReason::kInnovationNotSpd:
    case UpdateReason::kNonFiniteResult:
      return {StatusCode::kNumerical, std::move(message)};
    default:
      return InvalidArgument(std::move(message));
  }
}

Eigen::Matrix2d GnssCovarianceFromHdop(double hdop, double uere_m) {
  if (!(std::isfinite(hdop) && std::isfinite(uere_m) && hdop > 0.0 && uere_m > 0.0)) {
    return Eigen::Matrix2d::Zero();
  }
  const double horizontal_m = hdop * uere_m;
  return Eigen::Matrix2d::Identity() * (0.5 * horizontal_m * horizontal_m);
}

Eigen::Matrix2d GnssCovarianceFromAndroidAccuracy(double accuracy_m) {
  if (!(std::isfinite(accuracy_m) && accuracy_m > 0.0)) return Eigen::Matrix2d::Zero();
  // sqrt(-2 ln(1 - 0.68)).
  static const double kRadius68PerSigma = std::sqrt(-2.0 * std::log(0.32));
  const double sigma_m = accuracy_m / kRadius68PerSigma;
  return Eigen::Matrix2d::Identity() * (sigma_m * sigma_m);
}

double WrapTwoPi(double angle_rad) {
  constexpr double kTwoPi = 2.0 * geo::kPi;
  // Fast paths for the common case, a wrapped heading plus a small turn. Both
  // are exact: a - 2 pi for a in [2 pi, 4 pi) by Sterbenz' lemma.
  if (angle_rad >= 0.0 && angle_rad < kTwoPi) return angle_rad;
  if (angle_rad >= kTwoPi && angle_rad < 2.0 * kTwoPi) return angle_rad - kTwoPi;
  double a = std::fmod(angle_rad, kTwoPi);  // NaN stays NaN
  if (a < 0.0) a += kTwoPi;
  // fmod of a tiny negative value plus 2 pi can round up to exactly 2 pi.
  if (a >= kTwoPi) a = 0.0;
  return a;
}

bool TimesWithin(int64_t a_ns, int64_t b_ns, int64_t tolerance_ns) {
  if (tolerance_ns < 0) return false;
  // Unsigned arithmetic is modular, so the distance is exact.
  const uint64_t distance = a_ns >= b_ns
                                ? static_cast<uint64_t>(a_ns) - static_cast<uint64_t>(b_ns)
                                : static_cast<uint64_t>(b_ns) - static_cast<uint64_t>(a_ns);
  return distance <= static_cast<uint64_t>(tolerance_ns);
}

double ElapsedSeconds(int64_t from_ns, int64_t to_ns) {
  return static_cast<double>(static_cast<uint64_t>(to_ns) - static_cast<uint64_t>(from_ns)) * 1e-9;
}

namespace {

UpdateReason ValidateGate(double gate_chi2) {
  // +inf is allowed (no gate); NaN fails the comparison.
  if (!(gate_chi2 > 0.0)) return UpdateReason::kInvalidGate;
  return UpdateReason::kNone;
}

}  // namespace

UpdateReason ValidateScalar(const ScalarMeasurement& m) {
  if (!std::isfinite(m.value)) return UpdateReason::kNonFiniteValue;
  if (!std::isfinite(m.variance)) return UpdateReason::kNonFiniteCovariance;
  if (!(m.variance > 0.0)) return UpdateReason::kNonPositiveVariance;
  return ValidateGate(m.gate_chi2);
}

UpdateReason ValidatePosition(const PositionMeasurement& m) {
  if (!m.value_m.allFinite()) return UpdateReason::kNonFiniteValue;
  const Eigen::Matrix2d& r = m.covariance_m2;
  if (!r.allFinite()) return UpdateReason::kNonFiniteCovariance;
  const double scale = std::abs(r(0, 0)) + std::abs(r(1, 1));
  if (std::abs(r(0, 1) - r(1, 0)) > 1e-9 * scale) return UpdateReason::kAsymmetricCovariance;
  // 2x2 SPD <=> positive diagonal and positive determinant (Sylvester).
  const double off = 0.5 * (r(0, 1) + r(1, 0));
  if (!(r(0, 0) > 0.0 && r(1, 1) > 0.0 && r(0, 0) * r(1, 1) - off * off > 0.0)) {
    return UpdateReason::kNonPositiveVariance;
  }
  return ValidateGate(m.gate_chi2);
}

}  // namespace seamnav::core::filter
