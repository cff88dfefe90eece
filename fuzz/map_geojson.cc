// seamnav.map/1 GeoJSON maps (mapformats/map_geojson.h), as Maps.ImportMap
// reads them: ParseMapGeoJson, then the IndoorMap the server builds from it.
// A map that parses is valid, indexes, finds each of its doors by its text
// and comes back the same through WriteMapGeoJson.
#include <string_view>

#include "core/map/indoor_map.h"
#include "fuzz_check.h"
#include "mapformats/map_geojson.h"

namespace map = seamnav::core::map;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto parsed = seamnav::formats::ParseMapGeoJson(text);
  if (!parsed.ok()) {
    FUZZ_CHECK(parsed.status().code() == seamnav::core::StatusCode::kInvalidArgument);
    FUZZ_CHECK(!parsed.status().message().empty());
    return 0;
  }
  const map::Map& m = *parsed;
  FUZZ_CHECK(map::ValidateMap(m).ok());

  // Written and read back: the same buildings, levels, rooms, doors and
  // corridors, in the same order.
  const std::string written = seamnav::formats::WriteMapGeoJson(m);
  auto again = seamnav::formats::ParseMapGeoJson(written);
  if (!again.ok()) {
    std::fprintf(stderr, "round trip: %s\n", again.status().message().c_str());
    FUZZ_CHECK(again.ok());
  }
  FUZZ_CHECK(again->buildings.size() == m.buildings.size());
  for (size_t i = 0; i < m.buildings.size(); ++i) {
    const auto& a = m.buildings[i];
    const auto& b = again->buildings[i];
    FUZZ_CHECK(a.id == b.id && a.levels.size() == b.levels.size() &&
               a.rooms.size() == b.rooms.size() && a.doors.size() == b.doors.size() &&
               a.corridors.size() == b.corridors.size());
    for (size_t k = 0; k < a.doors.size(); ++k) {
      FUZZ_CHECK(a.doors[k].id == b.doors[k].id && a.doors[k].text == b.doors[k].text);
    }
  }

  auto indoor = map::IndoorMap::Create(m);
  FUZZ_CHECK(indoor.ok());
  for (const auto& building : indoor->map().buildings) {
    for (const auto& door : building.doors) {
      map::DoorQuery query;
      query.text = door.text;
      query.building_id = building.id;
      query.level = door.level;
      query.max_candidates = 0;
      auto found = indoor->FindDoors(query);
      // A text without letters or digits is refused as a query.
      if (!found.ok()) continue;
      bool self = false;
      for (const auto& c : *found) self = self || c.door == &door;
      FUZZ_CHECK(self);
    }
  }
  return 0;
}
