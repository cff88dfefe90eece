seamnav_core_module(nmea SOURCES nmea.cc fix_assembler.cc DEPS seamnav_core_base)
