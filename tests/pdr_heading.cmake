# tests for pdr heading, step length and dead reckoning
seamnav_test(attitude_test SOURCES core/attitude_test.cc LIBS seamnav_core_pdr)
seamnav_test(gyro_heading_test SOURCES core/gyro_heading_test.cc LIBS seamnav_core_pdr)
seamnav_test(step_length_test SOURCES core/step_length_test.cc LIBS seamnav_core_pdr)
seamnav_test(dead_reckoning_test SOURCES core/dead_reckoning_test.cc LIBS seamnav_core_pdr)
seamnav_test(heading_offset_test SOURCES core/heading_offset_test.cc LIBS seamnav_core_pdr)
seamnav_test(walk_axis_test SOURCES core/walk_axis_test.cc LIBS seamnav_core_pdr)
seamnav_test(ipin_walk_axis_data_test SOURCES data/ipin_walk_axis_test.cc LIBS seamnav_core_pdr seamnav_core_calib seamnav_core_geo seamnav_logs)
