#include "core/map/start_pose.h"

#include <cmath>

namespace seamnav::core::map {

const char* DoorSideName(DoorSide side) { return side == DoorSide::kLeft ? "left" : "right"; }

const char* TrafficName(Traffic traffic) {
  return traffic == Traffic::kLeftHand ? "left-hand" : "right-hand";
}

double StartHeadingDeg(double corridor_bearing_deg, DoorSide side, Traffic traffic) {
  // The walker faces along the corridor bearing exactly when the door is on
  // the side their traffic keeps doors on.
  const DoorSide kept = traffic == Traffic::kRightHand ? DoorSide::kRight : DoorSide::kLeft;
  return geo::Wrap360(side == kept ? corridor_bearing_deg : corridor_bearing_deg + 180.0);
}

std::optional<DoorOnCorridor> DoorSideFromCorridor(const Point2& door_position,
                                                   std::span<const Point2> corridor_polyline) {
  const auto proj = ProjectOnPolyline(door_position, corridor_polyline);
  if (!proj || std::abs(proj->signed_offset_m) <= kGeometryEpsilonM) return std::nullopt;
  DoorOnCorridor out;
  out.corridor_bearing_deg = proj->bearing_deg;
  out.side = proj->signed_offset_m > 0 ? DoorSide::kRight : DoorSide::kLeft;
  out.distance_m = proj->distance_m;
  return out;
}

}  // namespace seamnav::core::map
