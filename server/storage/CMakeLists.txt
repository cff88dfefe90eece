# seamnav_storage: SQLite persistence (maps, devices, sessions, raw batches,
# tracks). The only target that links SQLite.
find_package(SQLite3 REQUIRED)

add_library(seamnav_storage STATIC sqlite.cc schema.cc tables.cc store.cc sqlite_store.cc)
target_include_directories(seamnav_storage PUBLIC ${PROJECT_SOURCE_DIR})
# The core modules the records use (Building, MagCalibration, Status).
target_link_libraries(seamnav_storage
  PUBLIC seamnav_core_base seamnav_core_map seamnav_core_calib Threads::Threads
  PRIVATE SQLite::SQLite3)
seamnav_target_settings(seamnav_storage)
