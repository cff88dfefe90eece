// The PostgreSQL schema and its numbered migrations: the tables of schema.h
// (same names, columns, keys and units; see postgres_schema.cc for the
// types), versioned the same way.
//
// The version is the one row of `schema_version` (absent or 0 for an empty
// database, N after migration N), where SQLite has PRAGMA user_version.
// Migrations run at open, in order, each in its own transaction together
// with the version bump, under a transaction-level advisory lock so that two
// processes opening one database at once migrate it once. A database whose
// version is newer than this build knows is refused (FAILED_PRECONDITION).
// Migrations are append-only, as schema.h says, and keep the numbering of
// the SQLite ones: migration N brings the same change on both.
#pragma once

#include <cstdint>
#include <span>

#include "core/status.h"
#include "server/storage/postgres.h"
#include "server/storage/schema.h"  // Migration

namespace seamnav::storage {

// This build's PostgreSQL migrations, version ascending; the same count as
// Migrations().
std::span<const Migration> PostgresMigrations();

// The version of `connection`'s database (0 when never migrated).
core::StatusOr<int64_t> PostgresSchemaVersion(pg::Connection& connection);

// Brings the database to the last version of `migrations` (default: this
// build's). INVALID_ARGUMENT for a malformed list; FAILED_PRECONDITION when
// the database is newer than the list; otherwise the failing migration's
// status, naming its version (the database stays at the previous one).
core::Status MigratePostgres(pg::Connection& connection);
core::Status MigratePostgres(pg::Connection& connection, std::span<const Migration> migrations);

}  // namespace seamnav::storage
