# Reader for the Microsoft Indoor Location Competition 2.0 path files (pure
# C++: no gRPC), used by the calibration data test and tools.
add_library(seamnav_ilc_log STATIC ilc_log.cc ilc_georef.cc)
target_include_directories(seamnav_ilc_log PUBLIC ${PROJECT_SOURCE_DIR})
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(seamnav_ilc_log PUBLIC seamnav_core_base seamnav_core_geo Eigen3::Eigen
                                      PRIVATE nlohmann_json::nlohmann_json)
seamnav_target_settings(seamnav_ilc_log)
