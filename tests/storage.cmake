# tests of seamnav_storage (SQLite and PostgreSQL; the PostgreSQL ones start
# a private server, tests/util/postgres_server.h, or skip saying why)
seamnav_test(storage_test SOURCES server/storage/storage_test.cc util/postgres_server.cc
             LIBS seamnav_storage)
