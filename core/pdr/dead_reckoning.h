// Position by pedestrian dead reckoning, Zeng et al. 2018, section III.B,
// equation (1):
//
//   E_k = E_0 + sum_{i<k} S_i sin(theta_i)
//   N_k = N_0 + sum_{i<k} S_i cos(theta_i)
//
// E, N: east and north in a local tangent plane (geo::LocalFrame), metres.
// S_i: step length, m. theta_i: heading of the step, radians clockwise from
// north (GyroHeading::heading_rad()), so theta = 0 walks north and
// theta = pi/2 walks east.
//
// Thread safety: a value type; not synchronised.
#pragma once

#include <cstdint>

namespace seamnav::core::pdr {

class DeadReckoning {
 public:
  // Starts at (0, 0).
  DeadReckoning() = default;

  // Restarts at (east_m, north_m) (a door fix, the last fused position) and
  // clears the distance and step count. Non-finite input is ignored and
  // counted in rejected_count().
  void Reset(double east_m, double north_m);

  // One step of eq. (1). length_m must be finite and >= 0 and heading_rad
  // finite; otherwise the step is not applied and is counted in
  // rejected_count().
  void Step(double length_m, double heading_rad);

  // Turns the position about (east_m, north_m) by angle_rad (clockwise, the
  // heading convention) and scales its distance from there by scale: the
  // path since an anchor re-expressed with a better heading offset and step
  // scale. Distance and step count are kept. Non-finite input is ignored and
  // counted in rejected_count().
  void RotateAbout(double east_m, double north_m, double angle_rad, double scale = 1.0);

  double east_m() const { return east_m_; }
  double north_m() const { return north_m_; }
  // Sum of the applied step lengths since Reset, m (path length, not displacement).
  double distance_m() const { return distance_m_; }
  int64_t step_count() const { return step_count_; }
  int64_t rejected_count() const { return rejected_count_; }

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.DeadReckoning");
    ar(east_m_, north_m_, distance_m_, step_count_, rejected_count_);
  }

 private:
  double east_m_ = 0.0;
  double north_m_ = 0.0;
  double distance_m_ = 0.0;
  int64_t step_count_ = 0;
  int64_t rejected_count_ = 0;
};

}  // namespace seamnav::core::pdr
