// IMDF venues (mapformats/imdf.h): ParseImdf over up to six files, the
// input split at NUL bytes into level, unit, opening, fixture, building and
// venue .geojson in that order; an input that starts like a ZIP archive is
// unpacked (mapformats/zip_archive.h) and its entries are the files. A venue that parses is a valid
// map whose doors lie on their levels and whose plans have outlines.
#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <vector>

#include "core/map/indoor_map.h"
#include "fuzz_check.h"
#include "mapformats/imdf.h"
#include "mapformats/zip_archive.h"

namespace map = seamnav::core::map;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const char* kNames[] = {"level.geojson",   "unit.geojson",     "opening.geojson",
                                 "fixture.geojson", "building.geojson", "venue.geojson"};
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<seamnav::formats::ImdfFile> files;
  if (seamnav::formats::LooksLikeZip(text)) {
    seamnav::formats::ZipLimits limits;
    limits.max_file_bytes = size_t{1} << 20;  // a fuzz input is small; so are its files
    limits.max_total_bytes = size_t{4} << 20;
    auto entries = seamnav::formats::ReadZip(text, limits);
    if (!entries.ok()) {
      FUZZ_CHECK(entries.status().code() == seamnav::core::StatusCode::kInvalidArgument);
      return 0;
    }
    size_t total = 0;
    for (const auto& e : *entries) {
      FUZZ_CHECK(e.content.size() <= limits.max_file_bytes);
      total += e.content.size();
    }
    FUZZ_CHECK(total <= limits.max_total_bytes);
    files = std::move(*entries);
  } else {
    size_t start = 0;
    for (const char* name : kNames) {
      if (start > text.size()) break;
      const size_t end = std::min(text.find('\0', start), text.size());
      files.push_back({name, std::string(text.substr(start, end - start))});
      start = end + 1;
    }
  }
  auto parsed = seamnav::formats::ParseImdf(files);
  if (!parsed.ok()) {
    FUZZ_CHECK(parsed.status().code() == seamnav::core::StatusCode::kInvalidArgument);
    FUZZ_CHECK(!parsed.status().message().empty());
    return 0;
  }
  FUZZ_CHECK(map::ValidateMap(parsed->map).ok());
  FUZZ_CHECK(!parsed->map.buildings.empty());
  size_t doors = 0;
  for (const auto& b : parsed->map.buildings) {
    doors += b.doors.size();
    FUZZ_CHECK(!b.levels.empty());
    FUZZ_CHECK(std::isfinite(b.origin.lat_deg) && std::fabs(b.origin.lat_deg) <= 90.0);
    for (const auto& d : b.doors) {
      FUZZ_CHECK(map::IndoorMap::FindLevel(b, d.level) != nullptr);
      FUZZ_CHECK(!d.text.empty());
      FUZZ_CHECK(d.corridor_bearing_deg >= 0.0 && d.corridor_bearing_deg < 360.0);
    }
    for (const auto& plan : b.floor_plans) FUZZ_CHECK(!plan.outlines.empty());
  }
  FUZZ_CHECK(doors == parsed->openings);  // one door per opening on a room
  return 0;
}
