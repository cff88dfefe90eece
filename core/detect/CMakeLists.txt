seamnav_core_module(detect SOURCES detectors.cc sun.cc DEPS seamnav_core_base seamnav_core_geo)
