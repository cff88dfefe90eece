# Reader for the Microsoft Indoor Location Competition 2.0 path files (pure
# C++: no gRPC), used by the calibration data test and tools.
add_library(seamnav_ilc_log STATIC ilc_log.cc)
target_include_directories(seamnav_ilc_log PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_ilc_log PUBLIC seamnav_core_base Eigen3::Eigen)
seamnav_target_settings(seamnav_ilc_log)
