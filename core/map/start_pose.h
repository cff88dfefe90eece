// Start pose from a photographed door (Zeng et al. 2018, section III.A.2):
// "pedestrians generally walk on the right side of the road in China
// mainland, which means that the door number on the right side can be easily
// captured. The initial heading can be determined combined with the direction
// of the corridor according to the indoor map database."
//
// Plan view, north up. The corridor runs along corridor_bearing_deg (here 90:
// east). A door's side is as seen by someone walking ALONG that bearing.
//
//                 N
//                 ^         +---------+
//                 |         |  room   |      door A: side = kLeft
//    =======================+---[A]---+==========================
//                                 corridor  ----------->  corridor_bearing_deg = 90
//    ===================+---[B]---+================================
//                       |  room   |          door B: side = kRight
//                       +---------+
//
// Right-hand traffic (the paper; Traffic::kRightHand, default): the walker who
// photographed the door keeps it on their RIGHT, so they face
//   side == kRight: heading = corridor_bearing_deg          (door B: 90, east)
//   side == kLeft : heading = corridor_bearing_deg + 180    (door A: 270, west)
// Left-hand traffic (Traffic::kLeftHand): the door is on the walker's LEFT:
//   side == kLeft : heading = corridor_bearing_deg          (door A: 90)
//   side == kRight: heading = corridor_bearing_deg + 180    (door B: 270)
// Headings are degrees clockwise from north, wrapped to [0, 360). The start
// position is the door's (Door::position, where the walker stands).
#pragma once

#include <optional>
#include <span>
#include <string>

#include "core/geo/wgs84.h"
#include "core/map/geometry.h"

namespace seamnav::core::map {

enum class DoorSide { kLeft, kRight };
enum class Traffic { kRightHand, kLeftHand };

const char* DoorSideName(DoorSide side);
const char* TrafficName(Traffic traffic);

// The rule above. corridor_bearing_deg need not be wrapped; the result is.
double StartHeadingDeg(double corridor_bearing_deg, DoorSide side, Traffic traffic);

struct StartPose {
  std::string building_id;
  std::string door_id;
  int level = 0;             // Level::index
  Point2 position;           // building frame, m
  double elevation_m = 0.0;  // the level's floor above the building origin, m
  geo::Geodetic geodetic;    // the same point in WGS84 (alt: origin alt + elevation_m)
  double heading_deg = 0.0;  // clockwise from north, [0, 360)
};

// For importers that have corridor centre lines but no per-door side: the
// corridor bearing at the door (direction of the nearest segment of the
// polyline, in its vertex order) and the side of the door for that bearing.
// nullopt if the polyline has < 2 distinct vertices or the door lies on it.
struct DoorOnCorridor {
  double corridor_bearing_deg = 0.0;
  DoorSide side = DoorSide::kRight;
  double distance_m = 0.0;  // door to centre line
};
std::optional<DoorOnCorridor> DoorSideFromCorridor(const Point2& door_position,
                                                   std::span<const Point2> corridor_polyline);

}  // namespace seamnav::core::map
