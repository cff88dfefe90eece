# The navigation core: pure C++20 + Eigen. Nothing here may include gRPC,
# protobuf, SQLite or spdlog.
seamnav_core_module(base SOURCES status.cc)

add_subdirectory(geo)
add_subdirectory(signal)
add_subdirectory(nmea)
add_subdirectory(detect)
add_subdirectory(pdr)
add_subdirectory(calib)
add_subdirectory(filter)
add_subdirectory(map)
add_subdirectory(floor)

seamnav_core_module(navigator SOURCES navigator.cc navigator_state.cc
  DEPS seamnav_core_base seamnav_core_geo seamnav_core_signal seamnav_core_detect seamnav_core_pdr
       seamnav_core_nmea seamnav_core_calib seamnav_core_filter seamnav_core_floor seamnav_core_map)

# Everything of the core, for consumers that want all of it.
add_library(seamnav_core INTERFACE)
target_link_libraries(seamnav_core INTERFACE seamnav_core_navigator)
