# module map: indoor map model, validation, door lookup, start pose (section III.A).
seamnav_core_module(map
  SOURCES geometry.cc door_text.cc start_pose.cc occupancy.cc walkable.cc map_matcher.cc indoor_map.cc
  DEPS seamnav_core_base seamnav_core_geo)
