// The storage schema and its numbered migrations.
//
// The schema version is PRAGMA user_version: 0 for a fresh file, N after
// migration N. Migrations run at open, in order, each in its own IMMEDIATE
// transaction together with the user_version bump, so a crash leaves the file
// at the last complete version. A file whose version is newer than this build
// knows is refused (FAILED_PRECONDITION): an older binary must not write a
// newer layout.
//
// Migration 1 creates every table (see schema.cc for the columns and their
// units):
//   buildings, levels, rooms, doors, corridors   an indoor map, normalized
//   devices                                       per-device calibration
//   sessions                                      one row per navigation session
//   raw_batches                                   one row per received batch
//   track_points                                  one row per estimated point
// Migrations are append-only: never edit one that has shipped, add the next.
#pragma once

#include <cstdint>
#include <span>

#include "core/status.h"
#include "server/storage/sqlite.h"

namespace seamnav::storage {

struct Migration {
  int64_t version = 0;        // 1, 2, 3, ... without gaps
  const char* sql = nullptr;  // ';'-separated statements
};

// This build's migrations, version ascending.
std::span<const Migration> Migrations();
// The version Migrations() ends at.
int64_t LatestSchemaVersion();

// Brings `db` to the last version of `migrations` (default: this build's).
// INVALID_ARGUMENT for a malformed list (versions not 1, 2, 3, ...);
// FAILED_PRECONDITION when the file is newer than the list; otherwise the
// failing migration's status, naming its version.
core::Status Migrate(Database& db);
core::Status Migrate(Database& db, std::span<const Migration> migrations);

}  // namespace seamnav::storage
