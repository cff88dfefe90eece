# tests for map
seamnav_test(map_door_lookup_test SOURCES core/map_door_lookup_test.cc LIBS seamnav_core_map)
seamnav_test(map_model_test SOURCES core/map_model_test.cc LIBS seamnav_core_map)
seamnav_test(map_matcher_test SOURCES core/map_matcher_test.cc LIBS seamnav_core_map)
seamnav_test(map_occupancy_test SOURCES core/map_occupancy_test.cc LIBS seamnav_core_map)
