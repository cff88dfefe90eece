#include "client/sim/route.h"

#include <cmath>

#include "client/sim/rng.h"

namespace seamnav::sim {

const char* MotionName(Motion motion) {
  switch (motion) {
    case Motion::kWalk:
      return "walk";
    case Motion::kStairs:
      return "stairs";
    case Motion::kLift:
      return "lift";
  }
  return "unknown";
}

const char* CarryName(Carry carry) {
  switch (carry) {
    case Carry::kHandFlat:
      return "hand_flat";
    case Carry::kPocket:
      return "pocket";
    case Carry::kSwinging:
      return "swinging";
  }
  return "unknown";
}

double Route::PolylineLengthM() const {
  double total = 0.0;
  for (size_t i = 1; i < waypoints.size(); ++i) {
    total += std::hypot(waypoints[i].east_m - waypoints[i - 1].east_m,
                        waypoints[i].north_m - waypoints[i - 1].north_m);
  }
  return total;
}

core::Status Route::Validate() const {
  using core::InvalidArgument;
  if (waypoints.size() < 2) return InvalidArgument("route '" + name + "': fewer than 2 waypoints");
  if (!(floor_height_m > 0.0) || !std::isfinite(floor_height_m)) {
    return InvalidArgument("route '" + name + "': floor_height_m must be > 0");
  }
  if (!(turn_radius_m >= 0.0) || !std::isfinite(turn_radius_m)) {
    return InvalidArgument("route '" + name + "': turn_radius_m must be >= 0");
  }
  bool any_horizontal = false;
  for (size_t i = 0; i < waypoints.size(); ++i) {
    const Waypoint& w = waypoints[i];
    const std::string where = "route '" + name + "' waypoint " + std::to_string(i);
    if (!std::isfinite(w.east_m) || !std::isfinite(w.north_m) || !std::isfinite(HeightOf(w))) {
      return InvalidArgument(where + ": non-finite coordinate");
    }
    if (!(w.pause_s >= 0.0) || !std::isfinite(w.pause_s)) {
      return InvalidArgument(where + ": pause_s must be >= 0");
    }
    if (w.turn_radius_m && (!(*w.turn_radius_m >= 0.0) || !std::isfinite(*w.turn_radius_m))) {
      return InvalidArgument(where + ": turn_radius_m must be >= 0");
    }
    if (i + 1 == waypoints.size()) break;
    const Waypoint& n = waypoints[i + 1];
    const double horizontal = std::hypot(n.east_m - w.east_m, n.north_m - w.north_m);
    const double rise = HeightOf(n) - HeightOf(w);
    switch (w.to_next) {
      case Motion::kLift:
        if (horizontal > 1e-6)
          return InvalidArgument(where + ": a lift leg must not move horizontally");
        if (std::abs(rise) < 0.1) return InvalidArgument(where + ": a lift leg must change height");
        break;
      case Motion::kStairs:
        if (horizontal < 0.3)
          return InvalidArgument(where + ": a stairs leg needs >= 0.3 m horizontally");
        any_horizontal = true;
        break;
      case Motion::kWalk:
        if (horizontal < 1e-6) {
          return InvalidArgument(where + ": a walking leg must move horizontally (use a pause)");
        }
        any_horizontal = true;
        break;
    }
  }
  if (!any_horizontal) return InvalidArgument("route '" + name + "': no horizontal leg");
  return core::Status::Ok();
}

core::Status WalkerProfile::Validate() const {
  using core::InvalidArgument;
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(step_length_m, 0.2, 1.5))
    return InvalidArgument("walker.step_length_m must be in [0.2, 1.5]");
  if (!in(step_frequency_hz, 0.5, 3.5)) {
    return InvalidArgument("walker.step_frequency_hz must be in [0.5, 3.5]");
  }
  if (!in(stairs_step_length_m, 0.1, 1.0)) {
    return InvalidArgument("walker.stairs_step_length_m must be in [0.1, 1.0]");
  }
  if (!in(stairs_step_frequency_hz, 0.5, 3.5)) {
    return InvalidArgument("walker.stairs_step_frequency_hz must be in [0.5, 3.5]");
  }
  if (!in(step_length_jitter, 0.0, 0.2) || !in(step_period_jitter, 0.0, 0.2) ||
      !in(step_amplitude_jitter, 0.0, 0.5)) {
    return InvalidArgument("walker jitters must be in [0, 0.2] (amplitude [0, 0.5])");
  }
  if (!in(first_step_factor, 0.2, 1.0) || !in(last_step_factor, 0.2, 1.0)) {
    return InvalidArgument("walker.first/last_step_factor must be in [0.2, 1]");
  }
  if (!in(speed_modulation, 0.0, 0.5))
    return InvalidArgument("walker.speed_modulation must be in [0, 0.5]");
  if (!in(vertical_amplitude_mps2, 0.0, 10.0) || !in(lateral_amplitude_mps2, 0.0, 5.0) ||
      !in(second_harmonic_ratio, 0.0, 1.0) || !std::isfinite(second_harmonic_phase_rad)) {
    return InvalidArgument("walker gait amplitudes out of range");
  }
  if (!in(hold_pitch_deg, -60.0, 60.0) || !in(hold_roll_deg, -60.0, 60.0) ||
      !in(hold_yaw_deg, -180.0, 180.0)) {
    return InvalidArgument("walker hold angles out of range");
  }
  if (!in(sway_yaw_deg, 0.0, 20.0) || !in(sway_roll_deg, 0.0, 20.0) ||
      !in(sway_pitch_deg, 0.0, 20.0)) {
    return InvalidArgument("walker sway amplitudes must be in [0, 20] deg");
  }
  if (!in(thigh_swing_deg, 0.0, 60.0) || !in(pocket_yaw_deg, -180.0, 180.0) ||
      !in(hip_to_pocket_m, 0.0, 1.0)) {
    return InvalidArgument("walker pocket parameters out of range");
  }
  if (!in(arm_swing_deg, 0.0, 60.0) || !in(shoulder_to_hand_m, 0.0, 1.2)) {
    return InvalidArgument("walker arm swing parameters out of range");
  }
  if (!in(pivot_rate_dps, 10.0, 720.0))
    return InvalidArgument("walker.pivot_rate_dps must be in [10, 720]");
  if (!in(lift_speed_mps, 0.2, 10.0) || !in(lift_accel_mps2, 0.1, 3.0) ||
      !in(lift_door_wait_s, 0.0, 60.0)) {
    return InvalidArgument("walker lift parameters out of range");
  }
  if (!in(phone_height_hand_m, 0.0, 2.5) || !in(phone_height_pocket_m, 0.0, 2.5)) {
    return InvalidArgument("walker phone heights must be in [0, 2.5] m");
  }
  return core::Status::Ok();
}

WalkerProfile RandomWalker(uint64_t seed) {
  Rng rng(DeriveSeed(seed, 0x57414C4BULL));  // "WALK"
  WalkerProfile w;
  // Step length and cadence are not independent: a person's walk ratio
  // (step length / step rate) is nearly constant, 0.0055-0.0075 m per step/min
  // across adults (Sekiya & Nagasaki, Gait & Posture 1998).
  const double walk_ratio_m_per_spm = rng.Uniform(0.0060, 0.0070);
  w.step_frequency_hz = rng.Uniform(1.6, 2.0);
  w.step_length_m = walk_ratio_m_per_spm * 60.0 * w.step_frequency_hz;
  w.stairs_step_frequency_hz = rng.Uniform(1.4, 1.8);
  w.vertical_amplitude_mps2 = rng.Uniform(1.5, 3.0);
  w.second_harmonic_ratio = rng.Uniform(0.15, 0.4);
  w.second_harmonic_phase_rad = rng.Uniform(0.0, 2.0 * core::geo::kPi);
  w.lateral_amplitude_mps2 = rng.Uniform(0.3, 0.8);
  w.hold_pitch_deg = rng.Uniform(0.0, 8.0);
  w.hold_roll_deg = rng.Uniform(-3.0, 3.0);
  w.hold_yaw_deg = rng.Uniform(-3.0, 3.0);
  w.sway_yaw_deg = rng.Uniform(1.0, 2.0);
  w.sway_roll_deg = rng.Uniform(1.0, 2.0);
  w.sway_pitch_deg = rng.Uniform(0.5, 1.5);
  return w;
}

namespace {

Waypoint W(double e, double n, int level = 0) {
  Waypoint w;
  w.east_m = e;
  w.north_m = n;
  w.level = level;
  return w;
}

Waypoint WithHeight(Waypoint w, double height_m) {
  w.height_m = height_m;
  return w;
}
Waypoint Then(Waypoint w, Motion m) {
  w.to_next = m;
  return w;
}
Waypoint Radius(Waypoint w, double r) {
  w.turn_radius_m = r;
  return w;
}
Waypoint Pause(Waypoint w, double s) {
  w.pause_s = s;
  return w;
}

// Walking lines in Building A's corridors: right-hand traffic, 0.6 m off the
// centre line (main corridor y = 12, cross corridor x = 48).
constexpr double kEastbound = 11.4;
constexpr double kWestbound = 12.6;
constexpr double kNorthbound = 48.6;
constexpr double kSouthbound = 47.4;
// Door centres (Building A room width 7.75 m from x = 8 / 49.25).
constexpr double kDoor103 = 19.625;  // and 104, 203, 204
constexpr double kDoor116 = 68.625;

}  // namespace

Route OutdoorLoopRoute() {
  Route r;
  r.name = "outdoor_loop";
  r.turn_radius_m = 2.0;
  r.waypoints = {W(-90.0, -40.0), W(-30.0, -40.0),  W(-30.0, 40.0),
                 W(-150.0, 40.0), W(-150.0, -40.0), W(-90.0, -40.0)};
  return r;
}

Route IndoorCorridorRoute() {
  Route r;
  r.name = "indoor_corridor";
  r.turn_radius_m = 1.0;
  r.waypoints = {
      W(kDoor103, kEastbound),     // in front of door 103, heading east
      W(75.0, kEastbound),         // U-turn over 1.2 m
      W(75.0, kWestbound),         //
      W(kNorthbound, kWestbound),  // right turn into the cross corridor
      W(kNorthbound, 22.0),        // U-turn before the Passage door
      W(kSouthbound, 22.0),        //
      W(kSouthbound, 3.0),         // U-turn in the South Entrance hall
      W(kNorthbound, 3.0),         //
      W(kNorthbound, kWestbound),  // left turn, west along the main corridor
      W(kDoor103, kWestbound),     // in front of door 104
  };
  return r;
}

Route MixedRoute() {
  Route r;
  r.name = "mixed";
  r.turn_radius_m = 1.5;
  r.waypoints = {
      W(-60.0, -40.0),  // the playground's south side, heading east
      W(-30.0, -40.0),
      W(-30.0, 62.0),                       // up its east side and on north
      W(48.0, 62.0),                        // north of the passage (near Wing B)
      W(48.0, 24.0),                        // through the covered passage to the Passage door
      Radius(W(48.0, kWestbound), 1.0),     // right turn into the main corridor
      Pause(W(kDoor103, kWestbound), 3.0),  // west to door 104, stop there
  };
  return r;
}

Route CampusTourRoute() {
  Route r;
  r.name = "campus_tour";
  r.turn_radius_m = 1.5;
  r.waypoints = {
      W(-30.0, 20.0),  // east side of the playground, heading north
      W(-30.0, 62.0),
      W(48.0, 62.0),                        // north of the passage (near Wing B)
      W(48.0, 24.0),                        // through the covered passage to the Passage door
      Radius(W(48.0, kWestbound), 1.0),     // right turn into the main corridor
      Pause(W(kDoor103, kWestbound), 3.0),  // look at door 104, turn round
      W(88.0, kWestbound),                  // out of the East Entrance
      W(96.0, kWestbound),                  // along Building A, 6-8 m off its walls
      W(96.0, -6.0),
      W(-30.0, -6.0),
      W(-30.0, 20.0),  // back on the playground's east side
  };
  return r;
}

Route TwoFloorRoute() {
  Route r;
  r.name = "two_floor";
  r.turn_radius_m = 1.0;
  r.waypoints = {
      W(kDoor116, kWestbound),             // in front of door 116, heading west
      W(2.5, kWestbound),                  // left turn to the stairs door
      Then(W(2.5, 9.0), Motion::kStairs),  // flight 1, 13 treads, 0 -> 2 m
      WithHeight(W(2.5, 5.0), 2.0),
      Radius(WithHeight(W(2.5, 3.5), 2.0), 0.6),  // landing
      Then(Radius(WithHeight(W(5.5, 3.5), 2.0), 0.6), Motion::kWalk),
      Then(WithHeight(W(5.5, 5.0), 2.0), Motion::kStairs),  // flight 2, 2 -> 4 m
      W(5.5, 9.0, 1),
      W(5.5, kEastbound, 1),  // out of the first-floor stairs door, right turn
      W(60.0, kEastbound, 1),
      W(60.0, kWestbound, 1),                // U-turn
      W(4.0, kWestbound, 1),                 // right turn into the lift
      Then(W(4.0, 17.0, 1), Motion::kLift),  // turn round, ride down
      W(4.0, 17.0, 0),
      W(4.0, kWestbound, 0),  // out of the lift, left turn
      W(30.0, kWestbound, 0),
  };
  return r;
}

core::StatusOr<Route> DemoRoute(std::string_view name) {
  if (name == "outdoor_loop") return OutdoorLoopRoute();
  if (name == "indoor_corridor") return IndoorCorridorRoute();
  if (name == "mixed") return MixedRoute();
  if (name == "two_floor") return TwoFloorRoute();
  if (name == "campus_tour") return CampusTourRoute();
  return core::NotFound("no demo route named '" + std::string(name) + "'");
}

std::vector<std::string> DemoRouteNames() {
  return {"outdoor_loop", "indoor_corridor", "mixed", "two_floor", "campus_tour"};
}

}  // namespace seamnav::sim
