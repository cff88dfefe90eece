// IMDF, the Indoor Mapping Data Format (OGC Community Standard 20-094): a
// venue as a set of GeoJSON files (venue, building, level, unit, opening,
// fixture, ... .geojson), the files of an IMDF archive or folder.
//
// What becomes of each file:
//   building.geojson  one core::map::Building per feature (id, name); none:
//                     one building for the whole venue (the venue's id, else
//                     "imdf")
//   level.geojson     a Level of each building in properties.building_ids
//                     (index = properties.ordinal, name = short_name or name);
//                     its Polygon / MultiPolygon is the level's FloorPlan
//                     outline (outer rings), its holes obstacles
//   unit.geojson      by properties.category:
//                     - walls and voids (structure, column, brick, concrete,
//                       drywall, glass, wood, opentobelow, water, vegetation)
//                       are obstacles of the level's plan;
//                     - open areas (walkway, lobby, unenclosedarea, footbridge,
//                       ramp, platform, parking, road, terrace, movingwalkway,
//                       fieldofplay) are walkable and add nothing;
//                     - everything else (room, office, restroom, stairs,
//                       elevator, ...) is a Room, its walls open at its doors,
//                       numbered by its name (else its category); stairs,
//                       elevator and escalator units are level links
//                       (core::map::RoomUse)
//   opening.geojson   a Door of the room it lies on (within 0.5 m of the room's
//                     boundary, a named room first): at the middle of the
//                     opening's LineString, corridor_bearing_deg along it, side
//                     the room's side, text the room's number (else the
//                     opening's name, else its category); a passage in the
//                     room's walls for map matching
//   fixture.geojson   obstacles of the level's plan (furniture, desks, ...)
//   relationship.geojson  the rooms a stairs, elevator or escalator
//                     relationship names (origin, intermediary, destination
//                     references of feature_type unit) are level links of
//                     that kind, unless their own category makes them a link
//                     already (obstacles and open areas stay what they are)
// Other files (venue's geometry, footprint, section, amenity, anchor,
// occupant, kiosk, address, manifest) are not needed and are counted as
// skipped. Labels ({"en": "..."}) give their "en" value, else their first.
// Stairs and lifts are rooms of each level they are on (one unit per level).
//
// Frames: each building's origin is the centre of the bounding box of its
// levels' coordinates (altitude 0); coordinates become its metres as in
// map_geojson.h (TangentPlanePoint). Errors are INVALID_ARGUMENT naming the
// file, the feature (index and id) and the problem, then the map's own
// validation. kMaxMapDocumentBytes per file, kMaxMapFeatures in all.
//
// Thread safety: pure functions.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "mapformats/zip_archive.h"

namespace seamnav::formats {

// Its name is "level.geojson" and the like; a directory part is ignored.
using ImdfFile = NamedFile;

struct ImdfDocument {
  core::map::Map map;
  size_t units = 0;     // read (rooms, obstacles or open areas)
  size_t openings = 0;  // that became doors
  size_t fixtures = 0;
  size_t skipped_openings = 0;  // on no room
  std::vector<std::string> skipped_files;
};

// At most this many files in one import.
inline constexpr size_t kMaxImdfFiles = 64;

core::StatusOr<ImdfDocument> ParseImdf(const std::vector<ImdfFile>& files);

}  // namespace seamnav::formats
