seamnav_core_module(geo SOURCES wgs84.cc wmm.cc DEPS seamnav_core_base)
