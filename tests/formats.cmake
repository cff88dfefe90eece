# tests of seamnav_formats: map GeoJSON, track export, and maps/demo_campus.geojson
# against the simulator's DemoCampus(). The CSV test compares with the replay
# command's own formatter (seamnav_replay); client/sim/demo_map.cc (the
# campus conversion) needs the simulator, so it is compiled here and not into
# seamnav_formats.
find_package(nlohmann_json 3 REQUIRED)
# Optional: libxml2 double-checks the GPX (namespaces included); the built-in
# well-formedness checker (server/formats/xml_check.h) always runs.
find_package(LibXml2 QUIET)

seamnav_test(formats_test
  SOURCES server/formats/map_geojson_test.cc server/formats/track_export_test.cc
          server/formats/floor_plan_geojson_test.cc server/formats/imdf_test.cc
          server/formats/floor_plan_image_test.cc
          server/formats/demo_map_test.cc ${PROJECT_SOURCE_DIR}/client/sim/demo_map.cc
  LIBS seamnav_formats seamnav_sim seamnav_replay nlohmann_json::nlohmann_json)
if(LibXml2_FOUND)
  target_link_libraries(formats_test PRIVATE LibXml2::LibXml2)
  target_compile_definitions(formats_test PRIVATE SEAMNAV_HAVE_LIBXML2=1)
endif()

# Generator of maps/demo_campus.geojson (docs/map-schema.md):
#   ninja -C build formats_write_demo_map && build/tests/formats_write_demo_map > maps/demo_campus.geojson
add_executable(formats_write_demo_map server/formats/write_demo_map.cc
                                      ${PROJECT_SOURCE_DIR}/client/sim/demo_map.cc)
target_link_libraries(formats_write_demo_map PRIVATE seamnav_formats seamnav_sim)
seamnav_target_settings(formats_write_demo_map)
