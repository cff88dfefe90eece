#include "client/sim/demo_map.h"

#include <cctype>
#include <string>

namespace seamnav::formats {
namespace {

using core::map::DoorSide;

std::string Slug(std::string_view s) {
  std::string out;
  bool dash = false;
  for (const char c : s) {
    if (std::isalnum(static_cast<unsigned char>(c))) {
      if (dash && !out.empty()) out += '-';
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      dash = false;
    } else {
      dash = true;
    }
  }
  return out;
}

std::string LevelPrefix(const char* kind, int level) {
  return std::string(kind) + "-L" + std::to_string(level) + "-";
}

core::map::Point2 ToPoint(const sim::Vec2& v) { return {v.x(), v.y()}; }

const sim::Corridor* FindCorridor(const sim::Level& level, const std::string& name) {
  for (const sim::Corridor& c : level.corridors) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

core::map::Door ConvertDoor(const sim::Door& d, const sim::Level& level,
                            core::map::Traffic traffic) {
  core::map::Door door;
  door.id = LevelPrefix("door", d.level) + Slug(d.text);
  door.text = d.text;
  door.level = d.level;
  door.position = ToPoint(d.position);
  door.corridor_bearing_deg = d.corridor_bearing_deg;
  switch (d.side) {
    case sim::DoorSide::kLeft:
      door.side = DoorSide::kLeft;
      break;
    case sim::DoorSide::kRight:
      door.side = DoorSide::kRight;
      break;
    case sim::DoorSide::kEnd: {
      // Into the corridor: along its bearing from its `from` end, against it
      // from its `to` end.
      if (const sim::Corridor* c = FindCorridor(level, d.corridor)) {
        const bool at_to_end = (d.position - c->to).norm() < (d.position - c->from).norm();
        door.corridor_bearing_deg =
            at_to_end ? core::geo::Wrap360(c->bearing_deg() + 180.0) : c->bearing_deg();
      }
      door.side = traffic == core::map::Traffic::kRightHand ? DoorSide::kRight : DoorSide::kLeft;
      break;
    }
  }
  return door;
}

}  // namespace

core::map::Map CampusToMap(const sim::Campus& campus) {
  core::map::Map map;
  map.traffic = core::map::Traffic::kRightHand;
  map.default_floor_height_m = campus.floor_height_m;
  for (const sim::CampusBuilding& cb : campus.buildings) {
    core::map::Building b;
    b.id = Slug(cb.name);
    b.name = cb.name;
    b.origin = campus.origin;
    for (const sim::Level& l : cb.levels) {
      b.levels.push_back({l.index, l.name, l.height_m, campus.floor_height_m});
    }
    for (const sim::Level& l : cb.levels) {
      for (const sim::Room& r : l.rooms) {
        core::map::Room room;
        room.id = LevelPrefix("room", r.level) + Slug(r.number);
        room.number = r.number;
        room.level = r.level;
        for (const sim::Vec2& v : r.outline) room.polygon.push_back(ToPoint(v));
        b.rooms.push_back(std::move(room));
      }
      for (const sim::VerticalConnector& vc : cb.connectors) {
        for (const int served : vc.levels) {
          if (served != l.index) continue;
          core::map::Room room;
          room.id = LevelPrefix("room", l.index) + Slug(vc.name);
          room.number = vc.name;
          room.level = l.index;
          for (const sim::Vec2& v : vc.outline) room.polygon.push_back(ToPoint(v));
          room.use = vc.kind == sim::ConnectorKind::kLift ? core::map::RoomUse::kLift
                                                          : core::map::RoomUse::kStairs;
          b.rooms.push_back(std::move(room));
        }
      }
    }
    for (const sim::Level& l : cb.levels) {
      for (const sim::Door& d : l.doors) b.doors.push_back(ConvertDoor(d, l, map.traffic));
    }
    for (const sim::Level& l : cb.levels) {
      for (const sim::Corridor& c : l.corridors) {
        b.corridors.push_back(
            {"corridor-" + Slug(c.name), c.level, {ToPoint(c.from), ToPoint(c.to)}});
      }
    }
    map.buildings.push_back(std::move(b));
  }
  return map;
}

}  // namespace seamnav::formats
