// The simulator's demo campus (client/sim/campus.h, DemoCampus()) as an
// indoor map: the source of maps/demo_campus.geojson.
//
// Not part of seamnav_formats (it needs the simulator, seamnav_sim): compiled
// into the formats tests and the file's generator (tests/formats.cmake).
//
// Conversion. Every campus building becomes a core::map::Building with the
// campus origin as its origin, so the simulator's ENU metres are the
// building's local frame unchanged. Ids are slugs (lower case, runs of other
// characters as "-"):
//   building   slug(name)                      "building-a", "wing-b"
//   room       "room-L<level>-" + slug(number)  "room-L0-101", "room-L1-lift-a"
//   door       "door-L<level>-" + slug(text)    "door-L0-112", "door-L0-east-entrance"
//   corridor   "corridor-" + slug(name)         "corridor-a-l0-main-corridor"
// Levels: index and name as in the campus, elevation_m = the level's height
// above the campus ground, height_m = Campus::floor_height_m. Stairs and lift
// (VerticalConnector) become rooms numbered by their name on every level they
// serve, of use kStairs or kLift (the level links). Doors keep their text,
// level and position (the centre of the opening, on the wall line). Room
// doors, stairs and lift doors keep the simulator's corridor bearing and side
// (right-hand convention: odd rooms on the south side are on the right
// walking east along bearing 90). Doors
// across a corridor end (sim::DoorSide::kEnd: entrances, passage doors) get
// the bearing pointing from the door into their corridor and the side the
// map's traffic (right-hand) keeps doors on, so their start heading is "into
// the building along the corridor".
#pragma once

#include "client/sim/campus.h"
#include "core/map/indoor_map.h"

namespace seamnav::formats {

core::map::Map CampusToMap(const sim::Campus& campus);

}  // namespace seamnav::formats
