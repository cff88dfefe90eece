# tests for floor
seamnav_test(floor_tracker_test SOURCES core/floor_tracker_test.cc LIBS seamnav_core_floor)
seamnav_test(ipin_floor_data_test SOURCES data/ipin_floor_test.cc LIBS seamnav_core_floor seamnav_logs)
