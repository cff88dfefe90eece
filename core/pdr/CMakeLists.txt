seamnav_core_module(pdr
  SOURCES gravity.cc step_detector.cc attitude.cc gyro_heading.cc step_length.cc dead_reckoning.cc
    heading_offset.cc walk_axis.cc
  DEPS seamnav_core_base seamnav_core_geo seamnav_core_signal)
