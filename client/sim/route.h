// Routes (polylines of waypoints with levels and a speed profile) and the
// walker who walks them.
//
// A Route is a list of waypoints in the campus's ENU metres. Each waypoint
// says how the walker gets to the next one (walking, climbing stairs, riding
// a lift), may ask for a pause on arrival, and may override the radius of the
// turn made there. The trajectory (trajectory.h) rounds corners with circular
// arcs of that radius, and turns on the spot (a pivot, no steps) where the
// direction reverses (> 150 deg), after a pause, or where a lift is entered.
//
// The five demo routes on DemoCampus() (polyline length / walked length with
// rounded corners / duration at the default walker, 1.30 m/s, including 5 s
// of standstills where the route has them):
//   outdoor_loop    the paper's Table III walk: around the playground, 120 x 80
//                   m, counter-clockwise from the middle of the south side, 4
//                   left turns (r = 2 m), back to the start: 400.0 / 396.6 m,
//                   311 s, all open sky.
//   indoor_corridor starts in front of door 103 (Building A, ground floor,
//                   door on the right, heading east), east along the main
//                   corridor, U-turn, north up the cross corridor, U-turn,
//                   south into the South Entrance hall, U-turn, back north and
//                   west along the main corridor to door 104: 152.3 / 150.0 m,
//                   121 s, all indoors (right-hand traffic, 0.6 m off centre).
//   mixed           the paper's Table IV walk ("indoor positioning results"
//                   after a semi-open area, scored by the last position): from
//                   the playground's south side, north up its east side and
//                   east along the north path (open, briefly near Wing B),
//                   south through the 36 m covered passage (semi-open), in by
//                   the Passage door, cross corridor, west along the main
//                   corridor to door 104, where the walker stops (3 s):
//                   287.8 / 285.4 m, 229 s; 39 m indoor, 36 m semi-open, 7 m
//                   near building, 203 m open (the paper's walk: 295.5 m).
//   two_floor       from door 116 west along the ground-floor main corridor,
//                   up the switch-back stairs (two 2 m flights, 0.3 m treads),
//                   east along the first-floor corridor and back, into the
//                   lift (turn round, 4 m down), out and east: 232.6 / 229.9 m,
//                   208 s, all indoors.
//   campus_tour     from the playground's east side the mixed route's way to
//                   door 104 (3 s pause, turn on the spot), then east and out
//                   of the East Entrance, outdoors
//                   along Building A's east and south sides (6-8 m off the
//                   walls) back to the playground's east side: both
//                   transitions in one walk, 444.8 / 441.1 m, 352 s; 108 m
//                   indoor, 36 m semi-open, 139 m near building, 159 m open.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "client/sim/campus.h"
#include "core/status.h"

namespace seamnav::sim {

// How the walker gets from a waypoint to the next.
enum class Motion : uint8_t {
  kWalk,    // level walking (height interpolated linearly if it differs: a ramp)
  kStairs,  // stair steps: short horizontal step, height linear along the leg
  kLift,    // standing in a lift: the next waypoint has the same east/north
};
const char* MotionName(Motion motion);

struct Waypoint {
  double east_m = 0.0;
  double north_m = 0.0;
  int level = 0;
  // Height of the walking surface above the campus ground; default
  // level * floor height. Set it for landings between floors.
  std::optional<double> height_m;
  Motion to_next = Motion::kWalk;
  double pause_s = 0.0;  // standing still on arrival
  // Corner radius of the turn made here; default Route::turn_radius_m.
  std::optional<double> turn_radius_m;
};

struct Route {
  std::string name;
  std::vector<Waypoint> waypoints;
  double floor_height_m = 4.0;
  double turn_radius_m = 1.0;  // default corner radius

  double HeightOf(const Waypoint& w) const { return w.height_m.value_or(w.level * floor_height_m); }
  // Sum of the horizontal leg lengths (the polyline, corners not rounded).
  double PolylineLengthM() const;
  // INVALID_ARGUMENT naming the first bad waypoint: fewer than two waypoints,
  // non-finite values, negative pause or radius, a lift leg that moves
  // horizontally or does not change height, a stairs leg without horizontal
  // length, or no horizontal leg at all.
  core::Status Validate() const;
};

// How the phone is carried.
enum class Carry : uint8_t {
  kHandFlat,  // the paper's: in the hand, screen up, top edge forward (default)
  kPocket,    // trouser pocket: upright, screen sideways, swinging with the thigh
  kSwinging,  // in the hand of the swinging arm: upright, screen sideways
};
const char* CarryName(Carry carry);

// The walker: gait, speed and how the phone moves in the hand. Defaults are a
// typical adult (1.30 m/s); RandomWalker() draws a plausible individual.
struct WalkerProfile {
  // --- speed profile ----------------------------------------------------------
  double step_length_m = 0.72;         // level walking, per-walker value (0.65-0.8 typical)
  double step_frequency_hz = 1.8;      // steps per second (1.6-2.0 typical)
  double stairs_step_length_m = 0.30;  // horizontal advance per stair step (the tread)
  double stairs_step_frequency_hz = 1.6;
  double step_length_jitter = 0.03;  // per-step relative stddev of the length
  double step_period_jitter = 0.02;  // per-step relative stddev of the duration
  // Starting and stopping: the first step after a stop and the last before one
  // are shorter (these factors) and 15 % slower.
  double first_step_factor = 0.6;
  double last_step_factor = 0.7;
  // Forward speed oscillates within each step: v = L/T (1 + m cos(2 pi u)),
  // fastest at heel strike (double support, the body lowest) and slowest at
  // mid-stance (highest), as an inverted pendulum trades speed for height
  // (Cavagna & Margaria 1966). So the forward acceleration leads the
  // vertical one by a quarter step, as on real phones (pdr/walk_axis.h).
  double speed_modulation = 0.10;

  // --- gait acceleration (walker frame, m/s^2) --------------------------------
  // Vertical: A (cos(2 pi u) + r2 cos(4 pi u + phase2)), u = phase in the step,
  // u = 0 at heel strike; A is scaled by 0.6 on the first and last steps.
  double vertical_amplitude_mps2 = 2.0;
  double second_harmonic_ratio = 0.3;
  double second_harmonic_phase_rad = 0.6;
  // Lateral sway at the stride frequency (half the step frequency).
  double lateral_amplitude_mps2 = 0.5;
  double step_amplitude_jitter = 0.08;  // per-step relative stddev of A

  // --- phone in the hand (kHandFlat) ------------------------------------------
  double hold_pitch_deg = 3.0;  // top edge raised (towards the face)
  double hold_roll_deg = 0.0;   // right edge lowered
  double hold_yaw_deg = 0.0;    // phone top edge relative to the walking direction
  // Sway amplitudes: yaw and roll at the stride frequency, pitch at the step frequency.
  double sway_yaw_deg = 1.5;
  double sway_roll_deg = 1.5;
  double sway_pitch_deg = 1.0;

  // --- phone in the pocket (kPocket) -------------------------------------------
  double thigh_swing_deg = 20.0;  // amplitude of the thigh's fore-aft swing (stride frequency)
  double pocket_yaw_deg = 15.0;   // rotation of the phone about its long axis in the pocket
  double hip_to_pocket_m = 0.25;  // lever arm of the swing

  // --- phone in the swinging hand (kSwinging) ------------------------------------
  // The arm swings fore and aft at the stride frequency against the leg of its
  // side, a pendulum (Collins, Adamczyk & Kuo, Proc. R. Soc. B 2009), the
  // phone in the hand upright with its screen sideways, as in the pocket.
  double arm_swing_deg = 20.0;      // amplitude of the arm's swing
  double shoulder_to_hand_m = 0.6;  // lever arm of the swing

  // --- turning on the spot and lifts ------------------------------------------
  double pivot_rate_dps = 90.0;  // average yaw rate of a pivot (plus 0.5 s)
  double lift_speed_mps = 1.0;
  double lift_accel_mps2 = 0.6;
  double lift_door_wait_s = 3.0;  // standing in the car before and after the ride

  // Height of the phone above the walking surface (magnetic field lookups,
  // barometer): 1.1 m in the hand, 0.8 m in a pocket or a swinging hand.
  double phone_height_hand_m = 1.1;
  double phone_height_pocket_m = 0.8;

  // INVALID_ARGUMENT naming the first out-of-range field.
  core::Status Validate() const;
};

// A plausible individual: step frequency U(1.6, 2.0) Hz and a walk ratio
// (step length / step rate) U(0.0060, 0.0070) m per step/min, i.e. step
// length 0.58-0.84 m growing with the cadence as people's does, vertical amplitude U(1.5, 3.0) m/s^2, sway and hold angles
// varied around the defaults. Deterministic in `seed`.
WalkerProfile RandomWalker(uint64_t seed);

// The demo routes on DemoCampus() (see the top of this file).
Route OutdoorLoopRoute();
Route IndoorCorridorRoute();
Route MixedRoute();
Route TwoFloorRoute();
Route CampusTourRoute();
// "outdoor_loop", "indoor_corridor", "mixed", "two_floor", "campus_tour";
// NOT_FOUND otherwise.
core::StatusOr<Route> DemoRoute(std::string_view name);
std::vector<std::string> DemoRouteNames();

}  // namespace seamnav::sim
