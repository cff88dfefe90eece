# module floor: barometric height and floor tracking.
seamnav_core_module(floor SOURCES floor_tracker.cc DEPS seamnav_core_base)
