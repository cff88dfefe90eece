add_executable(seamnav_core_bench core_bench.cc)
target_include_directories(seamnav_core_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(seamnav_core_bench PRIVATE SEAMNAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(seamnav_core_bench PRIVATE seamnav_core seamnav_replay seamnav_sim benchmark::benchmark)
seamnav_target_settings(seamnav_core_bench)

# Per-session costs of the service: memory, a batch, GetTrack of an hour
# (needs the server; built with it).
if(TARGET seamnav_server AND TARGET seamnav_client)
  add_executable(seamnav_service_bench service_bench.cc)
  target_include_directories(seamnav_service_bench PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(seamnav_service_bench PRIVATE seamnav_server seamnav_client
                                                      benchmark::benchmark)
  seamnav_target_settings(seamnav_service_bench)
endif()

# The store's write path on SQLite and on a private PostgreSQL server.
if(TARGET seamnav_storage)
  add_executable(seamnav_storage_bench storage_bench.cc ${PROJECT_SOURCE_DIR}/tests/util/postgres_server.cc)
  target_include_directories(seamnav_storage_bench PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(seamnav_storage_bench PRIVATE seamnav_storage benchmark::benchmark)
  seamnav_target_settings(seamnav_storage_bench)
endif()
