// Quaternion attitude of the phone, after Zeng et al. 2018, section III.B,
// equations (3)-(6).
//
// Frames. The paper does not name its frames; its equations (3)-(6) are the
// standard aerospace Z-Y-X (yaw-pitch-roll) set, and we adopt the frames in
// which they make the heading clockwise from north, as eq. (1) needs:
//   n  navigation frame, North-East-Down: x_n north, y_n east, z_n down.
//   b  the paper's carrier frame, Forward-Right-Down, fixed to the phone:
//        x_b = the phone's top edge       = Android +y,
//        y_b = the phone's right edge     = Android +x,
//        z_b = into the screen            = Android -z.
//      AndroidToBody() / BodyToAndroid() convert vectors (an axis
//      permutation with one sign flip; proper rotation, its own inverse).
// Euler angles (Z-Y-X): C_b^n = Rz(psi) * Ry(theta) * Rx(phi), where
//   psi   heading: azimuth of x_b (the top edge) clockwise from north seen
//         from above, reported in [0, 2*pi) radians;
//   theta pitch: positive when the top edge is raised, [-pi/2, pi/2];
//   phi   roll: positive when the right edge is lowered, (-pi, pi].
// Phone flat, screen up, top edge north: psi = theta = phi = 0, q = [1 0 0 0].
// Turning that phone clockwise seen from above increases psi.
//
// Quaternion. q = [q0 q1 q2 q3] = [w x y z], scalar first, Hamilton product,
// unit norm. It is the rotation b -> n: v_n = q (x) v_b (x) q*, so the
// rotation matrix R(q) is C_b^n and eq. (5)'s matrix is C_n^b = R(q)^T.
// Stored as Eigen::Quaterniond (which stores x,y,z,w internally but is the
// same Hamilton quaternion; Quaterniond(w, x, y, z) = [q0 q1 q2 q3]).
//
// Findings on the printed equations: (3), (4), (5) and (6) are mutually
// consistent in these frames (tests check each one against independent
// rotations): (3) equals qz(psi) (x) qy(theta) (x) qx(phi); (4) is
// q_dot = 1/2 q (x) [0, w_b]; (5) is the transpose of R(q); (6) returns psi
// provided arctan is read as the quadrant-correct atan2. The gyro rate in (4)
// is omega_nb^b; the Earth rate (7.3e-5 rad/s) is below MEMS noise and is
// ignored, so the gyro output is used directly. Android's gyro is expressed
// in Android axes: pass it through AndroidToBody() first. In particular
// Android's z rate is minus the paper's z rate (Android z points out of the
// screen), see gyro_heading.h for the consequence on eq. (7).
//
// Thread safety: a value type; const methods are safe to share.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/status.h"

namespace seamnav::core::pdr {

// Wraps an angle to [0, 2*pi).
double WrapTwoPi(double angle_rad);

// Android sensor axes (x right, y up the screen, z out of the screen) -> the
// paper's body frame b (x top edge, y right edge, z into the screen), and back.
inline Eigen::Vector3d AndroidToBody(const Eigen::Vector3d& v_android) {
  return {v_android.y(), v_android.x(), -v_android.z()};
}
inline Eigen::Vector3d BodyToAndroid(const Eigen::Vector3d& v_body) {
  return {v_body.y(), v_body.x(), -v_body.z()};
}

class Attitude {
 public:
  // Identity: flat, screen up, top edge north.
  Attitude() = default;

  // Eq. (3): the quaternion of heading psi, pitch theta and roll phi (radians,
  // conventions above), with the printed products.
  static Attitude FromEuler(double heading_rad, double pitch_rad, double roll_rad);

  // From [q0 q1 q2 q3] (scalar first). Normalised; a zero or non-finite vector
  // is InvalidArgument.
  static StatusOr<Attitude> FromQuaternion(const Eigen::Vector4d& q0123);

  // Initial attitude from the accelerometer: roll and pitch from the gravity
  // reaction (the accelerometer of a still phone, or GravityEstimator's
  // gravity_mps2()/up_unit()), given in ANDROID axes; any positive scale. Plus
  // the heading psi (radians clockwise from north) from elsewhere (a door, a
  // fused state). theta = atan2(f_x, hypot(f_y, f_z)), phi = atan2(-f_y, -f_z)
  // with f = AndroidToBody(up). Zero or non-finite up is InvalidArgument.
  static StatusOr<Attitude> FromGravity(const Eigen::Vector3d& up_android, double heading_rad);

  // Eq. (4): integrates q_dot = 1/2 Omega(w) q over dt_s for a body rate
  // omega_b_radps (paper body frame b, rad/s) held constant over the interval,
  // in closed form: q <- q (x) exp(1/2 w dt) (the exact solution of (4) for a
  // constant rate), then renormalised. Non-positive or non-finite dt_s, or a
  // non-finite rate, leaves the attitude unchanged. No allocation, no trig for
  // rotation increments below 0.2 rad.
  void Propagate(const Eigen::Vector3d& omega_b_radps, double dt_s);

  // Eq. (5): direction-cosine matrix C_n^b (n -> b: v_b = C_n^b v_n), built
  // from q0..q3 with the printed entries.
  Eigen::Matrix3d C_n_b() const;
  // C_b^n = C_n^b transposed.
  Eigen::Matrix3d C_b_n() const { return C_n_b().transpose(); }

  // Eq. (6): psi = atan2(C12, C11) of C_n^b, wrapped to [0, 2*pi): clockwise
  // from north. Undefined (returns atan2(0,0) = 0) at pitch = +-90 deg.
  double heading_rad() const;
  // theta = asin(-C13), clamped; phi = atan2(C23, C33).
  double pitch_rad() const;
  double roll_rad() const;

  // Up (-z_n) expressed in the body frame b: the direction the gravity
  // reaction would have for this attitude (unit).
  Eigen::Vector3d up_body() const;

  // Replaces the heading, keeping pitch and roll.
  void SetHeading(double heading_rad);

  // [q0 q1 q2 q3], scalar first.
  Eigen::Vector4d q0123() const {
    return {q_b_to_n_.w(), q_b_to_n_.x(), q_b_to_n_.y(), q_b_to_n_.z()};
  }
  // The same rotation b -> n as an Eigen quaternion.
  const Eigen::Quaterniond& quaternion() const { return q_b_to_n_; }

  template <class Ar>
  void VisitState(Ar& ar) {
    ar(q_b_to_n_);
  }

 private:
  explicit Attitude(const Eigen::Quaterniond& q) : q_b_to_n_(q) {}

  Eigen::Quaterniond q_b_to_n_ = Eigen::Quaterniond::Identity();
};

}  // namespace seamnav::core::pdr
