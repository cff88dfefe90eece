#include "mapformats/geojson_geometry.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/map/geometry.h"
#include "mapformats/map_geojson.h"

namespace seamnav::formats::geojson {
namespace {
constexpr size_t kMaxErrors = 10;
}  // namespace

using core::map::Point2;

void Errors::Add(std::string e) {
  ++count_;
  if (list_.size() < kMaxErrors) list_.push_back(std::move(e));
}

core::Status Errors::ToStatus() const {
  std::string m;
  for (const auto& e : list_) m += (m.empty() ? "" : "; ") + e;
  if (count_ > list_.size()) m += " (and " + std::to_string(count_ - list_.size()) + " more)";
  return core::InvalidArgument(m);
}

bool ReadPosition(const Json& j, LonLat* out) {
  if (!j.is_array() || j.size() < 2 || !j[0].is_number() || !j[1].is_number()) return false;
  out->lon = j[0].get<double>();
  out->lat = j[1].get<double>();
  return std::isfinite(out->lon) && std::isfinite(out->lat) && std::abs(out->lat) <= 90 &&
         std::abs(out->lon) <= 180;
}

std::optional<Ring> ReadRing(const Json& j, const std::string& where, Errors* errors) {
  if (!j.is_array()) {
    errors->Add(where + " is not an array of positions");
    return std::nullopt;
  }
  Ring ring;
  ring.reserve(j.size());
  for (size_t k = 0; k < j.size(); ++k) {
    LonLat p;
    if (!ReadPosition(j[k], &p)) {
      errors->Add(where + "[" + std::to_string(k) +
                  "] is not a position [lon, lat] with lon in [-180, 180] and lat in [-90, 90]");
      return std::nullopt;
    }
    if (!ring.empty() && p.lon == ring.back().lon && p.lat == ring.back().lat) continue;
    ring.push_back(p);
  }
  if (ring.size() > 1 && ring.front().lon == ring.back().lon &&
      ring.front().lat == ring.back().lat) {
    ring.pop_back();
  }
  return ring;
}

std::optional<std::vector<PolygonRings>> ReadPolygons(const Json& geometry,
                                                      const std::string& where, Errors* errors) {
  if (!geometry.is_object()) return std::nullopt;
  const auto type = geometry.find("type");
  const auto coords = geometry.find("coordinates");
  if (type == geometry.end() || !type->is_string() || coords == geometry.end()) return std::nullopt;
  const std::string t = type->get<std::string>();
  std::vector<const Json*> polygons;
  if (t == "Polygon") {
    polygons.push_back(&*coords);
  } else if (t == "MultiPolygon") {
    if (!coords->is_array()) {
      errors->Add(where + ".coordinates is not an array of polygons");
      return std::vector<PolygonRings>{};
    }
    for (const Json& p : *coords) polygons.push_back(&p);
  } else {
    return std::nullopt;
  }
  std::vector<PolygonRings> out;
  for (size_t i = 0; i < polygons.size(); ++i) {
    const std::string pw =
        where + ".coordinates" + (t == "MultiPolygon" ? "[" + std::to_string(i) + "]" : "");
    if (!polygons[i]->is_array()) {
      errors->Add(pw + " is not an array of rings");
      continue;
    }
    PolygonRings rings;
    for (size_t r = 0; r < polygons[i]->size(); ++r) {
      auto ring = ReadRing((*polygons[i])[r], pw + "[" + std::to_string(r) + "]", errors);
      if (ring) rings.push_back(std::move(*ring));
    }
    if (!rings.empty()) out.push_back(std::move(rings));
  }
  return out;
}

namespace {

void AddBoundsAt(const Json& j, GeoBox* box, bool* any, int depth) {
  if (depth > 8 || !j.is_array()) return;
  LonLat p;
  if (j.size() >= 2 && j[0].is_number() && j[1].is_number()) {
    if (!ReadPosition(j, &p)) return;
    if (!*any) {
      *box = {p.lon, p.lat, p.lon, p.lat};
      *any = true;
    }
    box->lon_min = std::min(box->lon_min, p.lon);
    box->lat_min = std::min(box->lat_min, p.lat);
    box->lon_max = std::max(box->lon_max, p.lon);
    box->lat_max = std::max(box->lat_max, p.lat);
    return;
  }
  for (const Json& e : j) AddBoundsAt(e, box, any, depth + 1);
}

}  // namespace

void AddBounds(const Json& coordinates, GeoBox* box, bool* any) {
  AddBoundsAt(coordinates, box, any, 0);
}

core::StatusOr<Json> ParseDocument(std::string_view text, const char* what) {
  if (text.size() > kMaxMapDocumentBytes) {
    return core::InvalidArgument(std::string(what) + " is " + std::to_string(text.size()) +
                                 " bytes (limit " + std::to_string(kMaxMapDocumentBytes) + ")");
  }
  if (auto s = CheckJsonDepth(text, what); !s.ok()) return s;
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    return core::InvalidArgument(std::string(what) + " is not valid JSON: " + e.what());
  }
}

std::optional<GeoBox> Bounds(const Json& features) {
  GeoBox box;
  bool any = false;
  for (const Json& f : features) {
    if (!f.is_object()) continue;
    const auto g = f.find("geometry");
    if (g == f.end() || !g->is_object()) continue;
    const auto c = g->find("coordinates");
    if (c != g->end()) AddBounds(*c, &box, &any);
  }
  if (!any) return std::nullopt;
  return box;
}

std::vector<Point2> ToLocal(const core::geo::LocalFrame& frame, const Ring& ring) {
  std::vector<Point2> out_ring;
  out_ring.reserve(ring.size());
  for (const LonLat& p : ring) {
    const Point2 q = TangentPlanePoint(frame, p.lat, p.lon);
    if (!out_ring.empty() &&
        std::hypot(q.east_m - out_ring.back().east_m, q.north_m - out_ring.back().north_m) <=
            core::map::kGeometryEpsilonM) {
      continue;
    }
    out_ring.push_back(q);
  }
  while (out_ring.size() > 1 && std::hypot(out_ring.front().east_m - out_ring.back().east_m,
                                           out_ring.front().north_m - out_ring.back().north_m) <=
                                    core::map::kGeometryEpsilonM) {
    out_ring.pop_back();
  }
  return out_ring;
}

}  // namespace seamnav::formats::geojson
