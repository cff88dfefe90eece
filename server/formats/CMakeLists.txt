# seamnav_formats: the server's file formats: track export as GPX 1.1, GeoJSON
# and the `seamnav replay` CSV, from the proto TrackPoint; the map formats it
# imports come from seamnav_mapformats (mapformats/). No I/O, no gRPC calls.
find_package(nlohmann_json 3 REQUIRED)

add_library(seamnav_formats STATIC track_export.cc)
target_include_directories(seamnav_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_formats PUBLIC seamnav_core seamnav_proto seamnav_mapformats
                                      PRIVATE nlohmann_json::nlohmann_json)
seamnav_target_settings(seamnav_formats)

# The simulator's demo campus as a core map (client/sim/demo_map.{h,cc}) is
# compiled into the tests and the generator of maps/demo_campus.geojson
# (tests/formats.cmake).
