# Server-side modules, each its own target.
add_subdirectory(storage)  # seamnav_storage: SQLite persistence
add_subdirectory(formats)  # seamnav_formats: track export (GPX/GeoJSON/CSV)
add_subdirectory(ocr)      # seamnav_ocr: door-number OCR (Tesseract)

find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED)  # SHA-256 of resume secrets (libssl-dev)
find_package(prometheus-cpp CONFIG REQUIRED)  # /metrics (prometheus-cpp-dev)

# seamnav_sessions: the session layer without the transport (sessions, the
# Tracks and Maps logic, the executors); core::Status and the API's messages,
# no gRPC.
add_library(seamnav_sessions STATIC sessions/session_manager.cc sessions/map_catalog.cc
                                    sessions/tracks.cc sessions/executor.cc sessions/secrets.cc
                                    sessions/auth.cc sessions/quotas.cc)
target_include_directories(seamnav_sessions PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_sessions PUBLIC seamnav_session seamnav_storage seamnav_formats
                                              seamnav_mapformats spdlog::spdlog Threads::Threads
                                       PRIVATE OpenSSL::Crypto)
seamnav_target_settings(seamnav_sessions)

# The demo campus map, compiled in (imported into an empty database).
set(demo_map_src ${PROJECT_SOURCE_DIR}/maps/demo_campus.geojson)
set(demo_map_cc ${CMAKE_CURRENT_BINARY_DIR}/demo_campus_geojson.cc)
add_custom_command(
  OUTPUT ${demo_map_cc}
  COMMAND ${CMAKE_COMMAND} -DIN=${demo_map_src} -DOUT=${demo_map_cc} -DSYMBOL=kDemoCampusGeoJson
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFile.cmake
  DEPENDS ${demo_map_src} ${PROJECT_SOURCE_DIR}/cmake/EmbedFile.cmake
  COMMENT "embedding maps/demo_campus.geojson")

add_library(seamnav_server STATIC server.cc navigation_service.cc tracks_service.cc caller.cc keys_service.cc
                                  maps_service.cc grpc_status.cc metrics.cc call_metrics.cc ${demo_map_cc})
target_include_directories(seamnav_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(seamnav_server PUBLIC seamnav_core seamnav_grpc seamnav_sessions seamnav_storage
                                            seamnav_formats seamnav_ocr gRPC::grpc++
                                            gRPC::grpc++_reflection spdlog::spdlog Threads::Threads
                                     PRIVATE prometheus-cpp::pull)
seamnav_target_settings(seamnav_server)

find_package(CLI11 CONFIG REQUIRED)
add_executable(seamnav-server main.cc)
target_link_libraries(seamnav-server PRIVATE seamnav_server CLI11::CLI11)
seamnav_target_settings(seamnav-server)
