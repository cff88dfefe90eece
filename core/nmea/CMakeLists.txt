seamnav_core_module(nmea SOURCES nmea.cc DEPS seamnav_core_base)
