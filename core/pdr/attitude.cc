#include "core/pdr/attitude.h"

#include <algorithm>
#include <cmath>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {

double WrapTwoPi(double angle_rad) {
  constexpr double kTwoPi = 2.0 * geo::kPi;
  // Most angles are in range already, and fmod would return them unchanged.
  if (angle_rad >= 0.0 && angle_rad < kTwoPi) return angle_rad;
  double a = std::fmod(angle_rad, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  if (a >= kTwoPi) a -= kTwoPi;  // fmod of a tiny negative can round up to 2*pi
  return a;
}

Attitude Attitude::FromEuler(double heading_rad, double pitch_rad, double roll_rad) {
  const double cp = std::cos(0.5 * heading_rad), sp = std::sin(0.5 * heading_rad);  // psi
  const double ct = std::cos(0.5 * pitch_rad), st = std::sin(0.5 * pitch_rad);      // theta
  const double cf = std::cos(0.5 * roll_rad), sf = std::sin(0.5 * roll_rad);        // phi
  // Eq. (3), row by row as printed.
  const double q0 = cp * ct * cf + sp * st * sf;
  const double q1 = cp * ct * sf - sp * st * cf;
  const double q2 = cp * st * cf + sp * ct * sf;
  const double q3 = sp * ct * cf - cp * st * sf;
  return Attitude(Eigen::Quaterniond(q0, q1, q2, q3).normalized());
}

StatusOr<Attitude> Attitude::FromQuaternion(const Eigen::Vector4d& q0123) {
  const double n = q0123.norm();
  if (!std::isfinite(n) || n < 1e-12) {
    return InvalidArgument("Attitude::FromQuaternion: zero or non-finite quaternion");
  }
  const Eigen::Vector4d u = q0123 / n;
  return Attitude(Eigen::Quaterniond(u[0], u[1], u[2], u[3]));
}

StatusOr<Attitude> Attitude::FromGravity(const Eigen::Vector3d& up_android, double heading_rad) {
  const double n = up_android.norm();
  if (!std::isfinite(n) || n < 1e-9 || !std::isfinite(heading_rad)) {
    return InvalidArgument("Attitude::FromGravity: zero or non-finite gravity or heading");
  }
  // A still accelerometer reads f_b = C_n^b (0, 0, -g) = g (sin th, -cos th sin ph, -cos th cos
  // ph).
  const Eigen::Vector3d f = AndroidToBody(up_android) / n;
  const double pitch = std::atan2(f.x(), std::hypot(f.y(), f.z()));
  const double roll = std::atan2(-f.y(), -f.z());
  return FromEuler(heading_rad, pitch, roll);
}

void Attitude::Propagate(const Eigen::Vector3d& omega_b_radps, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s) || !omega_b_radps.allFinite()) return;
  // exp of the pure quaternion h = 1/2 w dt: [cos|h|, sin|h|/|h| h].
  const Eigen::Vector3d h = (0.5 * dt_s) * omega_b_radps;
  const double a2 = h.squaredNorm();
  double c = 0.0;
  double s_over_a = 0.0;
  if (a2 < 0.01) {  // |h| < 0.1: Taylor series, truncation error < 3e-13
    c = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0));
    s_over_a = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0));
  } else {
    const double a = std::sqrt(a2);
    c = std::cos(a);
    s_over_a = std::sin(a) / a;
  }
  const Eigen::Quaterniond dq(c, s_over_a * h.x(), s_over_a * h.y(), s_over_a * h.z());
  q_b_to_n_ = q_b_to_n_ * dq;  // body rates compose on the right (eq. 4)
  q_b_to_n_.normalize();
}

Eigen::Matrix3d Attitude::C_n_b() const {
  const double q0 = q_b_to_n_.w(), q1 = q_b_to_n_.x(), q2 = q_b_to_n_.y(), q3 = q_b_to_n_.z();
  Eigen::Matrix3d c;
  // Eq. (5) as printed.
  c << 1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 + q0 * q3), 2.0 * (q1 * q3 - q0 * q2),
      2.0 * (q1 * q2 - q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 + q0 * q1),
      2.0 * (q1 * q3 + q0 * q2), 2.0 * (q2 * q3 - q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2);
  return c;
}

double Attitude::heading_rad() const {
  const double q0 = q_b_to_n_.w(), q1 = q_b_to_n_.x(), q2 = q_b_to_n_.y(), q3 = q_b_to_n_.z();
  const double c11 = 1.0 - 2.0 * (q2 * q2 + q3 * q3);
  const double c12 = 2.0 * (q1 * q2 + q0 * q3);
  return WrapTwoPi(std::atan2(c12, c11));  // eq. (6)
}

double Attitude::pitch_rad() const {
  const double q0 = q_b_to_n_.w(), q1 = q_b_to_n_.x(), q2 = q_b_to_n_.y(), q3 = q_b_to_n_.z();
  const double c13 = 2.0 * (q1 * q3 - q0 * q2);
  return std::asin(std::clamp(-c13, -1.0, 1.0));
}

double Attitude::roll_rad() const {
  const double q0 = q_b_to_n_.w(), q1 = q_b_to_n_.x(), q2 = q_b_to_n_.y(), q3 = q_b_to_n_.z();
  const double c23 = 2.0 * (q2 * q3 + q0 * q1);
  const double c33 = 1.0 - 2.0 * (q1 * q1 + q2 * q2);
  return std::atan2(c23, c33);
}

Eigen::Vector3d Attitude::up_body() const {
  // -(third column of C_n^b) = C_n^b (0, 0, -1).
  const double q0 = q_b_to_n_.w(), q1 = q_b_to_n_.x(), q2 = q_b_to_n_.y(), q3 = q_b_to_n_.z();
  return {-2.0 * (q1 * q3 - q0 * q2), -2.0 * (q2 * q3 + q0 * q1),
          -(1.0 - 2.0 * (q1 * q1 + q2 * q2))};
}

void Attitude::SetHeading(double heading_rad) {
  if (!std::isfinite(heading_rad)) return;
  *this = FromEuler(heading_rad, pitch_rad(), roll_rad());
}

}  // namespace seamnav::core::pdr
