// Writes the simulator's demo campus (client/sim/campus.h) as a map GeoJSON
// document to stdout: the generator of maps/demo_campus.geojson.
//   build/tests/formats_write_demo_map > maps/demo_campus.geojson
#include <cstdio>
#include <string>

#include "client/sim/campus.h"
#include "core/map/indoor_map.h"
#include "client/sim/demo_map.h"
#include "mapformats/map_geojson.h"

int main() {
  const seamnav::core::map::Map map = seamnav::formats::CampusToMap(seamnav::sim::DemoCampus());
  if (const seamnav::core::Status s = seamnav::core::map::ValidateMap(map); !s.ok()) {
    std::fprintf(stderr, "the demo campus is not a valid map: %s\n", s.ToString().c_str());
    return 1;
  }
  const std::string text = seamnav::formats::WriteMapGeoJson(map);
  if (std::fwrite(text.data(), 1, text.size(), stdout) != text.size() || std::fflush(stdout) != 0) {
    std::fprintf(stderr, "cannot write the map\n");
    return 1;
  }
  return 0;
}
