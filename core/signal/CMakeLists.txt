seamnav_core_module(signal SOURCES fir.cc DEPS seamnav_core_base)
