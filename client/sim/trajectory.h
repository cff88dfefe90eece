// The true motion of a walker (and of the phone) along a Route, at any time.
//
// Geometry. Each corner of the route's polyline is rounded by a circular arc
// of the waypoint's turn radius (shrunk if the adjacent legs are too short:
// an arc never uses more than half of a leg). The walker turns on the spot
// instead (a pivot, smooth in time, no steps) where the direction reverses by
// more than 150 deg, after a pause, and before a lift ride (to face the door).
//
// Timeline (all of it deterministic in the seed):
//   standstill (initial_standstill_s)
//   [calibration dance (calibration_dance_s), standstill 1 s]
//   walking runs separated by stops (pauses, pivots, lift rides)
//   standstill (final_standstill_s)
// A run is cut into steps: their number follows from the run's length and
// the walker's step length (stairs legs use the stair step length); each
// step's length and duration carry independent jitter, and the first and
// last steps of a run are shorter and slower (starting, stopping). A step
// spans heel strike to heel strike; it is "completed" at its end.
//
// Kinematics. Along a step, the distance walked follows s(u) with u in [0, 1)
// the phase in the step: the speed oscillates by WalkerProfile::
// speed_modulation around the step's mean speed (fastest at heel strike),
// is continuous from step to step, and rises from / falls to zero in the
// first / last step of a run. The horizontal acceleration (tangential s''
// and centripetal s'^2 kappa on arcs) is therefore exactly the second
// derivative of the true position (vertically, the speed steps where a
// stair flight begins or ends). The gait's vertical oscillation
// (WalkerProfile: A (cos 2 pi u + r2 cos(4 pi u + phase2))) and lateral sway
// (at half the step frequency) are added to the acceleration but not to the
// position (their displacement is ~2 cm). Lift rides accelerate vertically
// (trapezoidal speed profile).
//
// Attitude (R_enu_body: Android body axes x right, y up the screen, z out of
// the screen -> ENU), hand-held flat:
//   R = Rz(-(psi + yaw_hold + yaw_sway)) * Rx(pitch_hold + pitch_sway) *
//       Ry(roll_hold + roll_sway),
// psi = walking heading clockwise from north, Rz/Rx/Ry the usual
// right-handed rotations about ENU up and the body x (pitch: top edge up) and
// y (roll: right edge down) axes; yaw and roll sway are sin(pi (k + u)) (the
// stride), pitch sway sin(2 pi u). In a pocket the phone stands upright
// (x forward, y up, z to the walker's right), turned by pocket_yaw_deg about
// its long axis, and swings with the thigh (amplitude thigh_swing_deg at the
// stride frequency about the walker's lateral axis, with the lever arm's
// acceleration added); in a swinging hand (kSwinging) the same upright phone,
// not turned, swings with the arm (arm_swing_deg, opposite the thigh of its
// side, lever shoulder_to_hand_m). The calibration dance rotates the phone through two
// full turns of yaw while pitching (+-70 deg) and rolling (+-110 deg) at
// incommensurate periods, faded in and out, so the body-frame field sweeps
// most of the sphere.
//
// Time is the device clock (int64 ns); internally seconds since the start.
// Thread safety: immutable after Build; const methods are safe to share.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "client/sim/route.h"
#include "core/status.h"

namespace seamnav::sim {

enum class Activity : uint8_t {
  kStanding,
  kCalibrationDance,
  kWalking,
  kStairs,
  kPivot,  // turning on the spot
  kLift,   // standing in a lift car (moving or not)
};
const char* ActivityName(Activity activity);

struct TrajectoryOptions {
  Carry carry = Carry::kHandFlat;
  WalkerProfile walker;
  double initial_standstill_s = 3.0;
  // Magnetometer calibration dance before walking, seconds (0 = none; 10-20 s
  // gives an ellipsoid fit full coverage). Hand-held only.
  double calibration_dance_s = 0.0;
  double final_standstill_s = 2.0;
  // The phone goes from the hand into the pocket (Carry::kPocket's pose) at
  // this time from the start, seconds (0: never; carry must be kHandFlat): a
  // change of carrying position during the walk. The change is instant.
  double pocket_from_s = 0.0;

  core::Status Validate() const;
};

struct StepEvent {
  int64_t start_t_ns = 0;
  int64_t t_ns = 0;       // completion (the heel strike that ends the step)
  int64_t index = 0;      // 1-based over the whole walk
  double length_m = 0.0;  // horizontal distance covered
  Motion motion = Motion::kWalk;
};

// The true state at one instant.
struct Kinematics {
  int64_t t_ns = 0;
  // The walker's path point: east, north, and up = the walking surface's
  // height above the campus ground (0 outdoors and on the ground floor).
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();  // of the path point, ENU
  // The phone's kinematic acceleration, ENU, gravity excluded: path +
  // gait + lift (+ thigh lever arm in a pocket).
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_enu_body = Eigen::Matrix3d::Identity();  // phone attitude
  double heading_rad = 0.0;  // walking direction, clockwise from true north, [0, 2 pi)
  double phone_up_m = 0.0;   // the phone's height above the campus ground
  double distance_m = 0.0;   // walked along the route so far
  int64_t steps = 0;         // completed steps
  Activity activity = Activity::kStanding;
};

class Trajectory {
 public:
  // INVALID_ARGUMENT if the route or the options do not validate.
  static core::StatusOr<Trajectory> Build(const Route& route, const TrajectoryOptions& options,
                                          uint64_t seed, int64_t start_t_ns);

  int64_t start_t_ns() const { return start_t_ns_; }
  int64_t end_t_ns() const;
  double duration_s() const { return duration_s_; }
  // Length of the walked path (corners rounded).
  double length_m() const { return length_m_; }
  const std::vector<StepEvent>& steps() const { return step_events_; }
  const Route& route() const { return route_; }
  const TrajectoryOptions& options() const { return options_; }

  // The state at t_ns (clamped to [start, end]).
  Kinematics At(int64_t t_ns) const;
  // The phone attitude at t_ns + offset_s.
  Eigen::Matrix3d AttitudeAt(int64_t t_ns, double offset_s = 0.0) const;
  // The phone's angular rate relative to ENU, in body axes (rad/s): the
  // derivative of the attitude (central difference over +-0.1 ms).
  Eigen::Vector3d BodyRateAt(int64_t t_ns) const;

 private:
  struct Piece {
    Eigen::Vector2d p0 = Eigen::Vector2d::Zero();
    double psi0 = 0.0;   // heading at the start, clockwise from north
    double kappa = 0.0;  // d psi / d s (1/m), 0 on lines
    double s0 = 0.0;
    double len = 0.0;
    double h0 = 0.0;
    double h1 = 0.0;
    Motion motion = Motion::kWalk;
  };
  enum class PhaseKind : uint8_t { kStand, kDance, kWalk, kPivot, kLift };
  struct Phase {
    PhaseKind kind = PhaseKind::kStand;
    double t0 = 0.0;
    double t1 = 0.0;
    double s = 0.0;      // path position (stops; walk: run start)
    double psi = 0.0;    // heading (stops; pivot: at the start)
    double dpsi = 0.0;   // pivot
    double h0 = 0.0;     // surface height (lift: at the start)
    double h1 = 0.0;     // lift: at the end
    int step_begin = 0;  // walk: steps [step_begin, step_end)
    int step_end = 0;
    int64_t steps_before = 0;
  };
  struct Step {
    double t0 = 0.0;
    double t1 = 0.0;
    double s0 = 0.0;
    double s1 = 0.0;
    int shape = 0;        // 0 interior, 1 first, 2 last, 3 single
    double amp = 1.0;     // gait amplitude factor
    double v0_mps = 0.0;  // speed at the start and end of the step
    double v1_mps = 0.0;
    Motion motion = Motion::kWalk;
  };
  struct PathPoint {
    Eigen::Vector2d p;
    double psi;
    double kappa;
    double h;
    double dh_ds;
  };
  // The phone attitude relative to the walker frame (x right, y forward,
  // z up) and the heading, at time t (seconds since the start).
  struct Pose {
    double psi = 0.0;
    Eigen::Matrix3d R_walker_body = Eigen::Matrix3d::Identity();
  };

  Trajectory() = default;
  PathPoint PathAt(double s) const;
  int PhaseIndex(double t) const;
  Pose PoseAt(double t) const;
  double LiftHeight(const Phase& ph, double t, double* v, double* a) const;

  Route route_;
  TrajectoryOptions options_;
  int64_t start_t_ns_ = 0;
  double duration_s_ = 0.0;
  double length_m_ = 0.0;
  std::vector<Piece> pieces_;
  std::vector<Phase> phases_;
  std::vector<Step> steps_;
  std::vector<StepEvent> step_events_;
};

}  // namespace seamnav::sim
