#include "mapformats/map_geojson.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/geo/wgs84.h"
#include "core/map/geometry.h"
#include "core/map/start_pose.h"

namespace seamnav::formats {
namespace {

using Json = nlohmann::json;
using OrderedJson = nlohmann::ordered_json;
using core::geo::Geodetic;
using core::geo::LocalFrame;
using core::map::Building;
using core::map::Corridor;
using core::map::Door;
using core::map::DoorSide;
using core::map::Level;
using core::map::Map;
using core::map::Point2;
using core::map::Room;
using core::map::Traffic;

constexpr size_t kMaxListedErrors = 10;
// A building's Point geometry and properties.origin must agree this well.
constexpr double kOriginAgreementDeg = 1e-9;  // ~0.1 mm
constexpr double kOriginAgreementAltM = 1e-3;
// Written coordinates are rounded to this many degrees (0.1 um on the ground).
constexpr double kCoordinateScale = 1e12;

// User text inside a message: JSON-quoted, so quotes and control characters
// in ids cannot garble it, and invalid UTF-8 is replaced.
std::string Quoted(std::string_view s) {
  return Json(std::string(s)).dump(-1, ' ', false, Json::error_handler_t::replace);
}

// A short rendering of an offending value for messages.
std::string Shown(const Json& v) {
  std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

const char* TypeName(const Json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "an integer";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_boolean()) return "a boolean";
  if (v.is_array()) return "an array";
  if (v.is_object()) return "an object";
  return "null";
}

class Errors {
 public:
  void Add(std::string message) {
    if (listed_.size() < kMaxListedErrors) listed_.push_back(std::move(message));
    ++total_;
  }
  bool empty() const { return total_ == 0; }
  core::Status ToStatus() const {
    std::string message;
    for (size_t i = 0; i < listed_.size(); ++i) {
      if (i > 0) message += "; ";
      message += listed_[i];
    }
    if (total_ > listed_.size()) {
      message += " (and " + std::to_string(total_ - listed_.size()) + " more)";
    }
    return core::InvalidArgument(std::move(message));
  }

 private:
  std::vector<std::string> listed_;
  size_t total_ = 0;
};

// Member `key` of an object, or nullptr when absent or null (JSON null is
// "not given" throughout the schema).
const Json* Member(const Json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  auto it = object.find(key);
  if (it == object.end() || it->is_null()) return nullptr;
  return &*it;
}

struct LonLat {
  double lon_deg = 0.0;
  double lat_deg = 0.0;
  std::optional<double> alt_m;
};

// Reads one feature, reporting every problem as
//   features[i] (type "id"): <field> <problem>
class FeatureReader {
 public:
  FeatureReader(const Json& feature, size_t index, Errors* errors)
      : feature_(feature), index_(index), errors_(errors) {
    where_ = "features[" + std::to_string(index) + "]";
    if (!feature.is_object()) {
      Fail("", "must be a GeoJSON Feature object (got " + std::string(TypeName(feature)) + ")");
      return;
    }
    const Json* props = Member(feature, "properties");
    if (props != nullptr && props->is_object()) props_ = props;
    if (const Json* ft = props_ ? Member(*props_, "feature_type") : nullptr;
        ft && ft->is_string()) {
      type_ = ft->get<std::string>();
    }
    if (const Json* id = Member(feature, "id"); id != nullptr && id->is_string()) {
      id_ = id->get<std::string>();
    }
    if (!type_.empty() || !id_.empty()) {
      where_ += " (";
      // The type as is when it looks like one, else quoted like ids.
      const bool plain = type_.size() <= 32 && std::all_of(type_.begin(), type_.end(), [](char c) {
                           return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
                         });
      where_ += plain ? type_ : Quoted(type_);
      if (!type_.empty() && !id_.empty()) where_ += " ";
      if (!id_.empty()) where_ += Quoted(id_);
      where_ += ")";
    }

    if (const Json* t = Member(feature, "type"); t == nullptr || *t != "Feature") {
      Fail("type", t == nullptr ? "is missing (must be \"Feature\")"
                                : "must be \"Feature\" (got " + Shown(*t) + ")");
    }
    if (props_ == nullptr) {
      Fail("properties", props == nullptr ? "is missing" : "must be an object");
      return;
    }
    const Json* ft = Member(*props_, "feature_type");
    if (ft == nullptr) {
      Fail("properties.feature_type", "is missing");
    } else if (!ft->is_string() ||
               !(type_ == "building" || type_ == "level" || type_ == "unit" || type_ == "opening" ||
                 type_ == "corridor" || type_ == "obstacle")) {
      Fail("properties.feature_type",
           "must be one of \"building\", \"level\", \"unit\", \"opening\", \"corridor\", "
           "\"obstacle\" (got " +
               Shown(*ft) + ")");
    }
    if (const Json* id = Member(feature, "id"); id != nullptr && !id->is_string()) {
      Fail("id", "must be a string (got " + Shown(*id) + ")");
    }
  }

  // False once the feature's envelope is unusable (no properties, unknown type).
  bool ok() const { return ok_; }
  const std::string& type() const { return type_; }
  const std::string& id() const { return id_; }
  const std::string& where() const { return where_; }
  size_t index() const { return index_; }
  // Precondition: ok().
  const Json& props() const { return *props_; }

  void Error(const std::string& field, const std::string& what) {
    errors_->Add(where_ + ": " + (field.empty() ? what : field + " " + what));
  }

  // The feature's id, required non-empty.
  std::optional<std::string> RequiredId() {
    const Json* id = Member(feature_, "id");
    if (id == nullptr) {
      Error("id", "is missing");
      return std::nullopt;
    }
    if (!id->is_string()) return std::nullopt;  // reported by the constructor
    if (id_.empty()) {
      Error("id", "is empty");
      return std::nullopt;
    }
    return id_;
  }

  std::optional<std::string> String(const char* key, bool required, bool non_empty) {
    const Json* v = Member(*props_, key);
    if (v == nullptr) {
      if (required) Error(Field(key), "is missing");
      return std::nullopt;
    }
    if (!v->is_string()) {
      Error(Field(key), "must be a string (got " + Shown(*v) + ")");
      return std::nullopt;
    }
    std::string s = v->get<std::string>();
    if (non_empty && s.empty()) {
      Error(Field(key), "is empty");
      return std::nullopt;
    }
    return s;
  }

  // A finite number, required or optional. `present` is set when the member
  // exists (even if invalid), so callers can tell "absent" from "bad".
  std::optional<double> Number(const Json& object, const std::string& field, const char* key,
                               bool required, bool* present = nullptr) {
    const Json* v = Member(object, key);
    if (present != nullptr) *present = v != nullptr;
    if (v == nullptr) {
      if (required) Error(field + key, "is missing");
      return std::nullopt;
    }
    if (!v->is_number()) {
      Error(field + key, "must be a number (got " + Shown(*v) + ")");
      return std::nullopt;
    }
    const double d = v->get<double>();
    if (!std::isfinite(d)) {
      Error(field + key, "must be a finite number");
      return std::nullopt;
    }
    return d;
  }
  std::optional<double> Number(const char* key, bool required, bool* present = nullptr) {
    return Number(*props_, "properties.", key, required, present);
  }

  std::optional<int> Int(const char* key, bool required) {
    const Json* v = Member(*props_, key);
    if (v == nullptr) {
      if (required) Error(Field(key), "is missing");
      return std::nullopt;
    }
    if (v->is_number_integer() || v->is_number_unsigned()) {
      // Both signed and unsigned JSON integers fit in the checks below.
      if (v->is_number_unsigned() && v->get<uint64_t>() > uint64_t{INT32_MAX}) {
        Error(Field(key), "is out of range (got " + Shown(*v) + ")");
        return std::nullopt;
      }
      const int64_t i =
          v->is_number_unsigned() ? static_cast<int64_t>(v->get<uint64_t>()) : v->get<int64_t>();
      if (i < INT32_MIN || i > INT32_MAX) {
        Error(Field(key), "is out of range (got " + Shown(*v) + ")");
        return std::nullopt;
      }
      return static_cast<int>(i);
    }
    Error(Field(key), "must be an integer (got " + Shown(*v) + ")");
    return std::nullopt;
  }

  // properties.side / traffic style enumerations.
  template <typename T>
  std::optional<T> Choice(const char* key, const char* a, T va, const char* b, T vb) {
    const Json* v = Member(*props_, key);
    if (v == nullptr) return std::nullopt;
    if (v->is_string() && *v == a) return va;
    if (v->is_string() && *v == b) return vb;
    Error(Field(key),
          "must be \"" + std::string(a) + "\" or \"" + b + "\" (got " + Shown(*v) + ")");
    return std::nullopt;
  }

  // The geometry's type ("" for null or absent geometry); reports a geometry
  // that is not an object with a string "type" and an array "coordinates".
  std::optional<std::string> GeometryType() {
    const Json* g = Member(feature_, "geometry");
    if (g == nullptr) return std::string();
    const Json* t = Member(*g, "type");
    if (!g->is_object() || t == nullptr || !t->is_string()) {
      Error("geometry", "must be null or a GeoJSON geometry object with a \"type\"");
      return std::nullopt;
    }
    const Json* c = Member(*g, "coordinates");
    if (c == nullptr || !c->is_array()) {
      Error("geometry.coordinates", "must be an array");
      return std::nullopt;
    }
    return t->get<std::string>();
  }
  const Json& Coordinates() const { return feature_["geometry"]["coordinates"]; }

  // One [lon, lat] or [lon, lat, alt] position.
  std::optional<LonLat> Position(const Json& p, const std::string& path) {
    if (!p.is_array() || p.size() < 2 || p.size() > 3) {
      Error(path, "must be a position [lon, lat] or [lon, lat, alt] (got " + Shown(p) + ")");
      return std::nullopt;
    }
    for (size_t k = 0; k < p.size(); ++k) {
      if (!p[k].is_number() || !std::isfinite(p[k].get<double>())) {
        Error(path + "[" + std::to_string(k) + "]",
              "must be a finite number (got " + Shown(p[k]) + ")");
        return std::nullopt;
      }
    }
    LonLat out{p[0].get<double>(), p[1].get<double>(), std::nullopt};
    if (p.size() == 3) out.alt_m = p[2].get<double>();
    if (std::abs(out.lon_deg) > 180.0) {
      Error(path + "[0]", "longitude " + Shown(p[0]) + " is outside [-180, 180]");
      return std::nullopt;
    }
    if (std::abs(out.lat_deg) > 90.0) {
      Error(path + "[1]", "latitude " + Shown(p[1]) + " is outside [-90, 90]");
      return std::nullopt;
    }
    return out;
  }

  // An array of positions (LineString coordinates, a polygon ring).
  std::optional<std::vector<LonLat>> Positions(const Json& a, const std::string& path) {
    if (!a.is_array()) {
      Error(path, "must be an array of positions");
      return std::nullopt;
    }
    std::vector<LonLat> out;
    out.reserve(a.size());
    bool ok = true;
    for (size_t k = 0; k < a.size() && ok; ++k) {
      auto p = Position(a[k], path + "[" + std::to_string(k) + "]");
      if (p) out.push_back(*p);
      ok = p.has_value();
    }
    if (!ok) return std::nullopt;
    return out;
  }

  // Polygon coordinates: rings, each an array of positions.
  std::optional<std::vector<std::vector<LonLat>>> Rings(const Json& a, const std::string& path) {
    if (!a.is_array() || a.empty()) {
      Error(path, "must be a non-empty array of linear rings");
      return std::nullopt;
    }
    std::vector<std::vector<LonLat>> out;
    for (size_t k = 0; k < a.size(); ++k) {
      auto ring = Positions(a[k], path + "[" + std::to_string(k) + "]");
      if (!ring) return std::nullopt;
      out.push_back(std::move(*ring));
    }
    return out;
  }

  // A geometry that is informational only (building / level outlines):
  // checked for valid coordinates, not kept.
  void IgnoredOutline(const std::string& type) {
    const Json& c = Coordinates();
    if (type == "Polygon") {
      (void)Rings(c, "geometry.coordinates");
    } else if (type == "MultiPolygon") {
      for (size_t k = 0; k < c.size(); ++k) {
        if (!Rings(c[k], "geometry.coordinates[" + std::to_string(k) + "]")) return;
      }
    }
  }

 private:
  void Fail(const std::string& field, const std::string& what) {
    Error(field, what);
    ok_ = false;
  }
  static std::string Field(const char* key) { return std::string("properties.") + key; }

  const Json& feature_;
  size_t index_;
  const Json* props_ = nullptr;
  Errors* errors_;
  std::string type_;
  std::string id_;
  std::string where_;
  bool ok_ = true;
};

// A position in the building's frame (TangentPlanePoint).
Point2 ToLocal(const LocalFrame& frame, const LonLat& p) {
  return TangentPlanePoint(frame, p.lat_deg, p.lon_deg);
}

std::vector<Point2> ToLocal(const LocalFrame& frame, const std::vector<LonLat>& points) {
  std::vector<Point2> out;
  out.reserve(points.size());
  for (const LonLat& p : points) out.push_back(ToLocal(frame, p));
  return out;
}

// Everything a non-building feature shares: its building and level.
struct Placement {
  size_t building = 0;
  int level = 0;
};

struct PendingDoorSide {
  size_t building = 0;
  size_t door = 0;
  std::string where;
  std::optional<std::string> corridor_id;
};

class MapParser {
 public:
  explicit MapParser(Errors* errors) : errors_(errors) {}

  std::optional<Map> Parse(const Json& doc) {
    if (!doc.is_object()) {
      errors_->Add("document must be a GeoJSON FeatureCollection object");
      return std::nullopt;
    }
    if (const Json* t = Member(doc, "type"); t == nullptr || *t != "FeatureCollection") {
      errors_->Add("type must be \"FeatureCollection\"" +
                   (t == nullptr ? std::string(" (missing)") : " (got " + Shown(*t) + ")"));
    }
    if (const Json* s = Member(doc, "schema");
        s != nullptr && *s != std::string(kMapSchemaVersion)) {
      errors_->Add("schema must be \"" + std::string(kMapSchemaVersion) + "\" (got " + Shown(*s) +
                   ")");
    }
    if (const Json* t = Member(doc, "traffic"); t != nullptr) {
      if (*t == "right") {
        map_.traffic = Traffic::kRightHand;
      } else if (*t == "left") {
        map_.traffic = Traffic::kLeftHand;
      } else {
        errors_->Add("traffic must be \"right\" or \"left\" (got " + Shown(*t) + ")");
      }
    }
    if (const Json* h = Member(doc, "default_floor_height_m"); h != nullptr) {
      if (h->is_number() && std::isfinite(h->get<double>())) {
        map_.default_floor_height_m = h->get<double>();
      } else {
        errors_->Add("default_floor_height_m must be a finite number (got " + Shown(*h) + ")");
      }
    }
    const Json* features = Member(doc, "features");
    if (features == nullptr || !features->is_array()) {
      errors_->Add("features must be an array");
      return std::nullopt;
    }
    if (features->size() > kMaxMapFeatures) {
      errors_->Add("features has " + std::to_string(features->size()) + " entries (limit " +
                   std::to_string(kMaxMapFeatures) + ")");
      return std::nullopt;
    }

    // Pass 1: buildings, so that features may name a building defined later.
    std::vector<FeatureReader> readers;
    readers.reserve(features->size());
    for (size_t i = 0; i < features->size(); ++i) {
      readers.emplace_back((*features)[i], i, errors_);
      if (readers.back().ok() && readers.back().type() == "building") ReadBuilding(readers.back());
    }
    frames_.reserve(map_.buildings.size());
    for (const Building& b : map_.buildings) frames_.emplace_back(b.origin);

    // Pass 2: everything inside the buildings, in document order.
    for (FeatureReader& r : readers) {
      if (!r.ok() || r.type() == "building") continue;
      auto placement = ReadPlacement(r);
      if (r.type() == "level") {
        ReadLevel(r, placement);
      } else if (r.type() == "unit") {
        ReadUnit(r, placement);
      } else if (r.type() == "opening") {
        ReadOpening(r, placement);
      } else if (r.type() == "corridor") {
        ReadCorridor(r, placement);
      } else if (r.type() == "obstacle") {
        ReadObstacle(r, placement);
      }
    }
    // Floor plans, by level, once every level and obstacle is read.
    for (auto& [key, pending] : plans_) {
      Building& b = map_.buildings[key.first];
      core::map::FloorPlan& plan = b.floor_plans.emplace_back(std::move(pending.plan));
      for (auto* rings : {&pending.holes, &pending.obstacles}) {
        for (auto& ring : *rings) plan.obstacles.push_back(std::move(ring));
      }
      if (plan.outlines.empty()) {
        errors_->Add(pending.where + ": level " + std::to_string(key.second) + " of building " +
                     Quoted(b.id) +
                     " has obstacles but no outline (give the level feature a Polygon or "
                     "MultiPolygon geometry)");
      }
    }
    // Pass 3: door sides from corridors, now that all corridors are known.
    for (const PendingDoorSide& p : pending_sides_) DeriveDoorSide(p);
    return std::move(map_);
  }

 private:
  void ReadBuilding(FeatureReader& r) {
    Building b;
    auto id = r.RequiredId();
    if (id) b.id = *id;
    if (auto name = r.String("name", false, false)) b.name = *name;
    b.traffic = r.Choice("traffic", "right", Traffic::kRightHand, "left", Traffic::kLeftHand);

    // properties.origin {lat_deg, lon_deg, alt_m}
    std::optional<Geodetic> from_props;
    const Json* origin = Member(r.props(), "origin");
    if (origin != nullptr && !origin->is_object()) {
      r.Error("properties.origin",
              "must be an object {lat_deg, lon_deg, alt_m} (got " + Shown(*origin) + ")");
    } else if (origin != nullptr) {
      auto lat = r.Number(*origin, "properties.origin.", "lat_deg", true);
      auto lon = r.Number(*origin, "properties.origin.", "lon_deg", true);
      auto alt = r.Number(*origin, "properties.origin.", "alt_m", false);
      if (lat && std::abs(*lat) > 90.0) {
        r.Error("properties.origin.lat_deg", "is outside [-90, 90]");
        lat.reset();
      }
      if (lon && std::abs(*lon) > 180.0) {
        r.Error("properties.origin.lon_deg", "is outside [-180, 180]");
        lon.reset();
      }
      if (lat && lon) from_props = Geodetic{*lat, *lon, alt.value_or(0.0)};
    }

    std::optional<LonLat> point;
    bool geometry_ok = true;
    if (auto type = r.GeometryType()) {
      if (*type == "Point") {
        point = r.Position(r.Coordinates(), "geometry.coordinates");
        geometry_ok = point.has_value();
      } else if (*type == "Polygon" || *type == "MultiPolygon") {
        r.IgnoredOutline(*type);
      } else if (!type->empty()) {
        r.Error("geometry",
                "must be null, a Point (the origin), a Polygon or a MultiPolygon (got " +
                    Quoted(*type) + ")");
      }
    } else {
      geometry_ok = false;
    }

    if (from_props && point) {
      if (std::abs(point->lat_deg - from_props->lat_deg) > kOriginAgreementDeg ||
          std::abs(point->lon_deg - from_props->lon_deg) > kOriginAgreementDeg ||
          (point->alt_m && std::abs(*point->alt_m - from_props->alt_m) > kOriginAgreementAltM)) {
        r.Error("geometry.coordinates", "disagree with properties.origin");
      }
      b.origin = *from_props;
    } else if (from_props) {
      b.origin = *from_props;
    } else if (point) {
      b.origin = Geodetic{point->lat_deg, point->lon_deg, point->alt_m.value_or(0.0)};
    } else if (origin == nullptr && geometry_ok) {
      r.Error("",
              "a building needs properties.origin {lat_deg, lon_deg, alt_m} or a Point geometry");
    }

    if (!b.id.empty()) {
      auto [it, inserted] = building_index_.emplace(b.id, map_.buildings.size());
      if (!inserted) {
        r.Error("id", "duplicates building " + Quoted(b.id) + " of features[" +
                          std::to_string(building_feature_[it->second]) + "]");
        return;
      }
    }
    building_feature_.push_back(r.index());
    map_.buildings.push_back(std::move(b));
  }

  std::optional<Placement> ReadPlacement(FeatureReader& r) {
    auto building_id = r.String("building_id", true, true);
    auto level = r.Int("level", true);
    if (!building_id) return std::nullopt;
    auto it = building_index_.find(*building_id);
    if (it == building_index_.end()) {
      r.Error("properties.building_id",
              Quoted(*building_id) + " is not the id of a building feature of this document");
      return std::nullopt;
    }
    if (!level) return std::nullopt;
    return Placement{it->second, *level};
  }

  void ReadLevel(FeatureReader& r, const std::optional<Placement>& at) {
    Level l;
    if (auto name = r.String("name", false, false)) l.name = *name;
    l.elevation_m = r.Number("elevation_m", false);
    l.height_m = r.Number("height_m", false);
    std::optional<std::vector<std::vector<std::vector<LonLat>>>> polygons;
    if (auto type = r.GeometryType()) {
      if (*type == "Polygon" || *type == "MultiPolygon") {
        polygons = ReadPolygons(r, *type);
      } else if (!type->empty()) {
        r.Error("geometry",
                "must be null, a Polygon or a MultiPolygon (got " + Quoted(*type) + ")");
      }
    }
    if (!at) return;
    l.index = at->level;
    map_.buildings[at->building].levels.push_back(std::move(l));
    if (!polygons) return;
    // The level's outline: where walkers can be (outer rings), minus its holes.
    PendingPlan& plan = PlanOf(*at, r);
    if (!plan.plan.outlines.empty()) {
      r.Error("geometry", "is a second outline of level " + std::to_string(at->level) + " (also " +
                              plan.outline_where + ")");
      return;
    }
    plan.outline_where = r.where();
    for (auto& rings : *polygons) {
      for (size_t k = 0; k < rings.size(); ++k) {
        auto ring = ToLocal(frames_[at->building], rings[k]);
        (k == 0 ? plan.plan.outlines : plan.holes).push_back(std::move(ring));
      }
    }
  }

  void ReadObstacle(FeatureReader& r, const std::optional<Placement>& at) {
    std::optional<std::vector<std::vector<std::vector<LonLat>>>> polygons;
    if (auto type = r.GeometryType()) {
      if (*type == "Polygon" || *type == "MultiPolygon") {
        polygons = ReadPolygons(r, *type);
      } else {
        r.Error("geometry", "must be a Polygon or a MultiPolygon (got " +
                                (type->empty() ? "null" : Quoted(*type)) + ")");
      }
    }
    if (!at || !polygons) return;
    std::vector<std::vector<Point2>> obstacles;
    for (size_t p = 0; p < polygons->size(); ++p) {
      auto& rings = (*polygons)[p];
      if (rings.size() > 1) {
        r.Error(
            "geometry.coordinates" + (polygons->size() > 1 ? "[" + std::to_string(p) + "]" : ""),
            "has " + std::to_string(rings.size()) + " rings; obstacles cannot have holes");
        return;
      }
      obstacles.push_back(ToLocal(frames_[at->building], rings.front()));
    }
    PendingPlan& plan = PlanOf(*at, r);
    for (auto& o : obstacles) plan.obstacles.push_back(std::move(o));
  }

  // A Polygon's or MultiPolygon's rings, closing vertices dropped, each with
  // >= 3 vertices (else an error naming it and nullopt).
  std::optional<std::vector<std::vector<std::vector<LonLat>>>> ReadPolygons(
      FeatureReader& r, const std::string& type) {
    const Json& c = r.Coordinates();
    std::vector<std::vector<std::vector<LonLat>>> out;
    auto one = [&](const Json& a, const std::string& path) {
      auto rings = r.Rings(a, path);
      if (!rings) return false;
      for (size_t k = 0; k < rings->size(); ++k) {
        auto& ring = (*rings)[k];
        if (ring.size() >= 2 && ring.front().lon_deg == ring.back().lon_deg &&
            ring.front().lat_deg == ring.back().lat_deg) {
          ring.pop_back();
        }
        if (ring.size() < 3) {
          r.Error(path + "[" + std::to_string(k) + "]",
                  "has " + std::to_string(ring.size()) + " distinct vertices (need >= 3)");
          return false;
        }
      }
      if (rings->empty()) {
        r.Error(path, "has no rings");
        return false;
      }
      out.push_back(std::move(*rings));
      return true;
    };
    if (type == "Polygon") {
      if (!one(c, "geometry.coordinates")) return std::nullopt;
    } else {
      if (!c.is_array()) {
        r.Error("geometry.coordinates", "must be an array of polygons");
        return std::nullopt;
      }
      for (size_t k = 0; k < c.size(); ++k) {
        if (!one(c[k], "geometry.coordinates[" + std::to_string(k) + "]")) return std::nullopt;
      }
    }
    return out;
  }

  void ReadUnit(FeatureReader& r, const std::optional<Placement>& at) {
    Room room;
    auto id = r.RequiredId();
    auto number = r.String("number", true, true);
    std::optional<std::vector<LonLat>> ring;
    if (auto type = r.GeometryType()) {
      if (*type != "Polygon") {
        r.Error("geometry",
                "must be a Polygon (got " + (type->empty() ? "null" : Quoted(*type)) + ")");
      } else if (auto rings = r.Rings(r.Coordinates(), "geometry.coordinates")) {
        if (rings->size() > 1) {
          r.Error("geometry.coordinates",
                  "has " + std::to_string(rings->size()) + " rings; units cannot have holes");
        } else {
          ring = std::move(rings->front());
          // GeoJSON closes rings; the core keeps them open.
          if (ring->size() >= 2 && ring->front().lon_deg == ring->back().lon_deg &&
              ring->front().lat_deg == ring->back().lat_deg) {
            ring->pop_back();
          }
          if (ring->size() < 3) {
            r.Error("geometry.coordinates[0]",
                    "has " + std::to_string(ring->size()) + " distinct vertices (need >= 3)");
            ring.reset();
          }
        }
      }
    }
    if (!at || !id || !number || !ring) return;
    room.id = *id;
    room.number = *number;
    room.level = at->level;
    room.polygon = ToLocal(frames_[at->building], *ring);
    // IMDF's unit categories: stairs, lifts and escalators link levels;
    // any other category (or none) is a room, as before the links.
    if (const Json* category = Member(r.props(), "category");
        category != nullptr && category->is_string()) {
      room.use = core::map::RoomUseFromName(category->get<std::string>())
                     .value_or(core::map::RoomUse::kRoom);
    }
    map_.buildings[at->building].rooms.push_back(std::move(room));
  }

  void ReadOpening(FeatureReader& r, const std::optional<Placement>& at) {
    Door door;
    auto id = r.RequiredId();
    auto text = r.String("text", true, true);
    bool bearing_given = false;
    bool side_given = Member(r.props(), "side") != nullptr;
    auto bearing = r.Number("corridor_bearing_deg", false, &bearing_given);
    auto side = r.Choice("side", "left", DoorSide::kLeft, "right", DoorSide::kRight);
    auto corridor_id = r.String("corridor_id", false, true);
    if (bearing_given != side_given) {
      r.Error(bearing_given ? "properties.side" : "properties.corridor_bearing_deg",
              "is missing (give corridor_bearing_deg and side together, or neither to derive them "
              "from a corridor)");
    }
    std::optional<LonLat> position;
    if (auto type = r.GeometryType()) {
      if (*type != "Point") {
        r.Error("geometry",
                "must be a Point (got " + (type->empty() ? "null" : Quoted(*type)) + ")");
      } else {
        position = r.Position(r.Coordinates(), "geometry.coordinates");
      }
    }
    if (!at || !id || !text || !position) return;
    if (bearing_given != side_given || (bearing_given && (!bearing || !side))) return;
    door.id = *id;
    door.text = *text;
    door.level = at->level;
    door.position = ToLocal(frames_[at->building], *position);
    Building& b = map_.buildings[at->building];
    if (bearing_given) {
      door.corridor_bearing_deg = *bearing;
      door.side = *side;
    } else {
      pending_sides_.push_back({at->building, b.doors.size(), r.where(), corridor_id});
    }
    b.doors.push_back(std::move(door));
  }

  void ReadCorridor(FeatureReader& r, const std::optional<Placement>& at) {
    Corridor c;
    auto id = r.RequiredId();
    std::optional<std::vector<LonLat>> line;
    if (auto type = r.GeometryType()) {
      if (*type != "LineString") {
        r.Error("geometry",
                "must be a LineString (got " + (type->empty() ? "null" : Quoted(*type)) + ")");
      } else if ((line = r.Positions(r.Coordinates(), "geometry.coordinates")) &&
                 line->size() < 2) {
        r.Error("geometry.coordinates",
                "has " + std::to_string(line->size()) + " positions (need >= 2)");
        line.reset();
      }
    }
    if (!at || !id || !line) return;
    c.id = *id;
    c.level = at->level;
    c.polyline = ToLocal(frames_[at->building], *line);
    map_.buildings[at->building].corridors.push_back(std::move(c));
  }

  void DeriveDoorSide(const PendingDoorSide& p) {
    Building& b = map_.buildings[p.building];
    Door& door = b.doors[p.door];
    const Corridor* best = nullptr;
    if (p.corridor_id) {
      for (const Corridor& c : b.corridors) {
        if (c.id == *p.corridor_id) best = &c;
      }
      if (best == nullptr) {
        errors_->Add(p.where + ": properties.corridor_id " + Quoted(*p.corridor_id) +
                     " is not a corridor of building " + Quoted(b.id));
        return;
      }
    } else {
      double best_distance_m = std::numeric_limits<double>::infinity();
      for (const Corridor& c : b.corridors) {
        if (c.level != door.level) continue;
        auto proj = core::map::ProjectOnPolyline(door.position, c.polyline);
        if (proj && proj->distance_m < best_distance_m) {
          best_distance_m = proj->distance_m;
          best = &c;
        }
      }
      if (best == nullptr) {
        errors_->Add(p.where + ": properties.corridor_bearing_deg and side are missing and level " +
                     std::to_string(door.level) + " of building " + Quoted(b.id) +
                     " has no corridor to derive them from");
        return;
      }
    }
    auto on = core::map::DoorSideFromCorridor(door.position, best->polyline);
    if (!on) {
      errors_->Add(p.where +
                   ": properties.corridor_bearing_deg and side cannot be derived: the door "
                   "lies on the centre line of corridor " +
                   Quoted(best->id));
      return;
    }
    door.corridor_bearing_deg = on->corridor_bearing_deg;
    door.side = on->side;
  }

  // A level's floor plan as it is read: the level's outline and holes, then
  // the obstacle features (the holes come first among the obstacles).
  struct PendingPlan {
    core::map::FloorPlan plan;
    std::vector<std::vector<Point2>> holes;
    std::vector<std::vector<Point2>> obstacles;
    std::string where;          // the first feature of the plan
    std::string outline_where;  // the level feature with the outline
  };
  PendingPlan& PlanOf(const Placement& at, const FeatureReader& r) {
    auto [it, inserted] = plans_.try_emplace({at.building, at.level});
    if (inserted) {
      it->second.plan.level = at.level;
      it->second.where = r.where();
    }
    return it->second;
  }

  Errors* errors_;
  Map map_;
  // By (building, level): std::map keeps them in level order per building.
  std::map<std::pair<size_t, int>, PendingPlan> plans_;
  std::vector<LocalFrame> frames_;  // parallel to map_.buildings
  std::map<std::string, size_t> building_index_;
  std::vector<size_t> building_feature_;  // feature index of each building
  std::vector<PendingDoorSide> pending_sides_;
};

// ------------------------------------------------------------------ writer

double RoundDeg(double deg) { return std::round(deg * kCoordinateScale) / kCoordinateScale; }

OrderedJson Position(const LocalFrame& frame, const Point2& p) {
  const Geodetic g = frame.ToGeodetic(core::geo::Enu{p.east_m, p.north_m, 0.0});
  return OrderedJson::array({RoundDeg(g.lon_deg), RoundDeg(g.lat_deg)});
}

OrderedJson Geometry(const char* type, OrderedJson coordinates) {
  OrderedJson g = OrderedJson::object();
  g["type"] = type;
  g["coordinates"] = std::move(coordinates);
  return g;
}

OrderedJson Feature(const std::string* id, OrderedJson geometry, OrderedJson properties) {
  OrderedJson f = OrderedJson::object();
  f["type"] = "Feature";
  if (id != nullptr) f["id"] = *id;
  f["geometry"] = std::move(geometry);
  f["properties"] = std::move(properties);
  return f;
}

OrderedJson Properties(const char* feature_type, const Building& b, int level) {
  OrderedJson p = OrderedJson::object();
  p["feature_type"] = feature_type;
  p["building_id"] = b.id;
  p["level"] = level;
  return p;
}

const char* TrafficValue(Traffic t) { return t == Traffic::kLeftHand ? "left" : "right"; }

void AppendFeature(const OrderedJson& feature, bool* first, std::string* out) {
  *out += *first ? "\n" : ",\n";
  *first = false;
  *out += feature.dump(-1, ' ', false, OrderedJson::error_handler_t::replace);
}

}  // namespace

Point2 TangentPlanePoint(const LocalFrame& frame, double lat_deg, double lon_deg) {
  // Newton on the height: the up axis at the point differs from the origin's
  // by only distance / earth radius, so two or three steps suffice.
  Geodetic g{lat_deg, lon_deg, frame.origin().alt_m};
  core::geo::Enu e = frame.ToEnu(g);
  for (int k = 0; k < 5 && std::abs(e.up_m) > 1e-9; ++k) {
    g.alt_m -= e.up_m;
    e = frame.ToEnu(g);
  }
  return {e.east_m, e.north_m};
}

core::Status CheckJsonDepth(std::string_view text, const char* what, size_t max_depth) {
  size_t depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character, whatever it is
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) {
        return core::InvalidArgument(std::string(what) + " nests arrays/objects deeper than " +
                                     std::to_string(max_depth) + " levels (at byte " +
                                     std::to_string(i) + ")");
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return core::Status::Ok();
}

core::StatusOr<Map> ParseMapGeoJson(std::string_view text) {
  if (text.size() > kMaxMapDocumentBytes) {
    return core::InvalidArgument("map document is " + std::to_string(text.size()) +
                                 " bytes (limit " + std::to_string(kMaxMapDocumentBytes) + ")");
  }
  if (auto s = CheckJsonDepth(text, "map document"); !s.ok()) return s;
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::exception& e) {
    // e.g. "[json.exception.parse_error.101] parse error at line 3, column 5: ..."
    return core::InvalidArgument(std::string("map document is not valid JSON: ") + e.what());
  }
  Errors errors;
  std::optional<Map> map = MapParser(&errors).Parse(doc);
  if (!errors.empty() || !map) return errors.ToStatus();
  for (std::string& e : core::map::ValidationErrors(*map)) errors.Add(std::move(e));
  if (!errors.empty()) return errors.ToStatus();
  return std::move(*map);
}

std::string WriteMapGeoJson(const Map& map) {
  std::string out = "{\"type\": \"FeatureCollection\", \"schema\": ";
  out += Json(std::string(kMapSchemaVersion)).dump();
  out += ", \"traffic\": ";
  out += Json(TrafficValue(map.traffic)).dump();
  out += ", \"default_floor_height_m\": ";
  out += Json(map.default_floor_height_m).dump();
  out += ",\n\"features\": [";
  bool first = true;
  for (const Building& b : map.buildings) {
    const LocalFrame frame(b.origin);
    OrderedJson props = OrderedJson::object();
    props["feature_type"] = "building";
    props["name"] = b.name;
    props["origin"] = OrderedJson::object(
        {{"lat_deg", b.origin.lat_deg}, {"lon_deg", b.origin.lon_deg}, {"alt_m", b.origin.alt_m}});
    if (b.traffic) props["traffic"] = TrafficValue(*b.traffic);
    AppendFeature(
        Feature(&b.id, Geometry("Point", OrderedJson::array({b.origin.lon_deg, b.origin.lat_deg})),
                std::move(props)),
        &first, &out);

    auto closed_ring = [&](const std::vector<Point2>& points) {
      OrderedJson ring = OrderedJson::array();
      const std::span<const Point2> open = core::map::OpenRing(points);
      for (const Point2& v : open) ring.push_back(Position(frame, v));
      if (!open.empty()) ring.push_back(ring.front());  // GeoJSON rings are closed
      return ring;
    };
    auto plan_of = [&](int level) -> const core::map::FloorPlan* {
      for (const auto& fp : b.floor_plans) {
        if (fp.level == level) return &fp;
      }
      return nullptr;
    };
    for (const Level& l : b.levels) {
      OrderedJson p = Properties("level", b, l.index);
      p["name"] = l.name;
      if (l.elevation_m) p["elevation_m"] = *l.elevation_m;
      if (l.height_m) p["height_m"] = *l.height_m;
      // The floor plan's outlines are the level's geometry; its obstacles
      // follow as obstacle features.
      OrderedJson geometry = nullptr;
      if (const core::map::FloorPlan* fp = plan_of(l.index); fp && !fp->outlines.empty()) {
        OrderedJson polygons = OrderedJson::array();
        for (const auto& ring : fp->outlines) {
          polygons.push_back(OrderedJson::array({closed_ring(ring)}));
        }
        geometry = polygons.size() == 1 ? Geometry("Polygon", std::move(polygons[0]))
                                        : Geometry("MultiPolygon", std::move(polygons));
      }
      AppendFeature(Feature(nullptr, std::move(geometry), std::move(p)), &first, &out);
    }
    for (const auto& fp : b.floor_plans) {
      for (const auto& ring : fp.obstacles) {
        AppendFeature(Feature(nullptr, Geometry("Polygon", OrderedJson::array({closed_ring(ring)})),
                              Properties("obstacle", b, fp.level)),
                      &first, &out);
      }
    }
    for (const Room& r : b.rooms) {
      OrderedJson p = Properties("unit", b, r.level);
      p["number"] = r.number;
      if (r.use != core::map::RoomUse::kRoom)
        p["category"] = std::string(core::map::RoomUseName(r.use));
      OrderedJson ring = OrderedJson::array();
      const std::span<const Point2> open = core::map::OpenRing(r.polygon);
      for (const Point2& v : open) ring.push_back(Position(frame, v));
      if (!open.empty()) ring.push_back(ring.front());  // GeoJSON rings are closed
      AppendFeature(
          Feature(&r.id, Geometry("Polygon", OrderedJson::array({std::move(ring)})), std::move(p)),
          &first, &out);
    }
    for (const Door& d : b.doors) {
      OrderedJson p = Properties("opening", b, d.level);
      p["text"] = d.text;
      p["corridor_bearing_deg"] = d.corridor_bearing_deg;
      p["side"] = d.side == DoorSide::kLeft ? "left" : "right";
      AppendFeature(Feature(&d.id, Geometry("Point", Position(frame, d.position)), std::move(p)),
                    &first, &out);
    }
    for (const Corridor& c : b.corridors) {
      OrderedJson line = OrderedJson::array();
      for (const Point2& v : c.polyline) line.push_back(Position(frame, v));
      AppendFeature(Feature(&c.id, Geometry("LineString", std::move(line)),
                            Properties("corridor", b, c.level)),
                    &first, &out);
    }
  }
  out += "\n]}\n";
  return out;
}

}  // namespace seamnav::formats
