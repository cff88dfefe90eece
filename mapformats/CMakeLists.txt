# seamnav_mapformats: indoor map files, read and written by the server
# (Maps.ImportMap) and the command line (replay --map, plot) alike. Maps as
# GeoJSON in the project's IMDF-like schema (docs/map-schema.md), plain
# GeoJSON floor plans (an outline and obstacle polygons, the ILC 2020 maps),
# IMDF venues (OGC 20-094, their files) and floor-plan images (PNG).
# Converts between text and the core's map model; no I/O, no gRPC, no proto.
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)  # IMDF archives (zip_archive.cc), PNG (png_image.cc)

add_library(seamnav_mapformats STATIC map_geojson.cc floor_plan_geojson.cc geojson_geometry.cc
                                      imdf.cc zip_archive.cc png_image.cc
                                      floor_plan_image.cc)
target_include_directories(seamnav_mapformats PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_mapformats PUBLIC seamnav_core
                                         PRIVATE nlohmann_json::nlohmann_json ZLIB::ZLIB)
seamnav_target_settings(seamnav_mapformats)
