# seamnav_storage: persistence (maps, devices, sessions, raw batches, tracks)
# on SQLite or PostgreSQL. The only target that links SQLite or libpq.
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL QUIET)
if(NOT PostgreSQL_FOUND)
  # CMake's module wants the server headers on some versions; libpq's
  # pkg-config file is enough for a client.
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
  add_library(PostgreSQL::PostgreSQL ALIAS PkgConfig::LIBPQ)
endif()

add_library(seamnav_storage STATIC sqlite.cc schema.cc tables.cc store.cc sqlite_store.cc
                                   postgres.cc postgres_schema.cc postgres_tables.cc
                                   postgres_store.cc)
target_include_directories(seamnav_storage PUBLIC ${PROJECT_SOURCE_DIR})
# The core modules the records use (Building, MagCalibration, Status).
target_link_libraries(seamnav_storage
  PUBLIC seamnav_core_base seamnav_core_map seamnav_core_calib Threads::Threads
  PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL)
seamnav_target_settings(seamnav_storage)
