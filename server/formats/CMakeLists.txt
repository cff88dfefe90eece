# seamnav_formats: the server's file formats. Indoor maps as GeoJSON in the
# project's IMDF-like schema (docs/map-schema.md) and track export as GPX 1.1,
# GeoJSON and the `seamnav replay` CSV. Converts between text, the core's map
# model and the proto TrackPoint; no I/O, no gRPC calls.
find_package(nlohmann_json 3 REQUIRED)

add_library(seamnav_formats STATIC map_geojson.cc floor_plan_geojson.cc track_export.cc)
target_include_directories(seamnav_formats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_formats PUBLIC seamnav_core seamnav_proto
                                      PRIVATE nlohmann_json::nlohmann_json)
seamnav_target_settings(seamnav_formats)

# demo_map.{h,cc} (the simulator's demo campus as a core map) is not part of
# seamnav_formats: it depends on the simulator and is compiled into the tests
# and the generator of maps/demo_campus.geojson (tests/formats.cmake).
