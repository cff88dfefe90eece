#include "server/storage/postgres_schema.h"

#include <string>

namespace seamnav::storage {
namespace {

// Version 1: schema.cc's migration 1 in PostgreSQL types. Integers are
// BIGINT (SQLite's INTEGER is 64-bit), REAL is DOUBLE PRECISION, BLOB is
// BYTEA. Text keys compare bytewise (COLLATE "C"), as in SQLite, so the
// id order of ListBuildings and ListSessions does not depend on the
// database's locale.
constexpr char kMigration1[] = R"sql(
CREATE TABLE buildings (
  id TEXT COLLATE "C" PRIMARY KEY,
  name TEXT NOT NULL,
  origin_lat_deg DOUBLE PRECISION NOT NULL,
  origin_lon_deg DOUBLE PRECISION NOT NULL,
  origin_alt_m DOUBLE PRECISION NOT NULL,  -- above the WGS84 ellipsoid
  traffic TEXT CHECK (traffic IN ('right_hand', 'left_hand')),  -- NULL: the map's default
  imported_unix_ms BIGINT NOT NULL,
  source_geojson TEXT NOT NULL
);

CREATE TABLE levels (
  building_id TEXT COLLATE "C" NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal BIGINT NOT NULL,
  level_index BIGINT NOT NULL,             -- 0 ground, > 0 above, < 0 basement
  name TEXT NOT NULL,
  elevation_m DOUBLE PRECISION,
  height_m DOUBLE PRECISION,
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, level_index)
);

CREATE TABLE rooms (
  building_id TEXT COLLATE "C" NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal BIGINT NOT NULL,
  room_id TEXT COLLATE "C" NOT NULL,
  number TEXT NOT NULL,
  level_index BIGINT NOT NULL,
  polygon BYTEA NOT NULL,                  -- little-endian float64 (east_m, north_m) pairs
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, room_id)
);

CREATE TABLE doors (
  building_id TEXT COLLATE "C" NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal BIGINT NOT NULL,
  door_id TEXT COLLATE "C" NOT NULL,
  text TEXT NOT NULL,                      -- as written on the door
  level_index BIGINT NOT NULL,
  east_m DOUBLE PRECISION NOT NULL,
  north_m DOUBLE PRECISION NOT NULL,
  corridor_bearing_deg DOUBLE PRECISION NOT NULL,  -- clockwise from north, [0, 360)
  side TEXT NOT NULL CHECK (side IN ('left', 'right')),
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, door_id)
);

CREATE TABLE corridors (
  building_id TEXT COLLATE "C" NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal BIGINT NOT NULL,
  corridor_id TEXT COLLATE "C" NOT NULL,
  level_index BIGINT NOT NULL,
  polyline BYTEA NOT NULL,
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, corridor_id)
);

CREATE TABLE devices (
  device_id TEXT COLLATE "C" PRIMARY KEY,
  mag_calibration BYTEA,                   -- core::calib::MagCalibration::Export() text
  step_length_m DOUBLE PRECISION,
  step_length_confidence DOUBLE PRECISION, -- [0, 1]
  updated_unix_ms BIGINT NOT NULL
);

CREATE TABLE sessions (
  session_id TEXT COLLATE "C" PRIMARY KEY,
  device_id TEXT COLLATE "C" NOT NULL,
  building_id TEXT COLLATE "C",
  created_unix_ms BIGINT NOT NULL,
  open_request BYTEA NOT NULL,             -- opaque: the serialized open message
  initial_state BYTEA NOT NULL,            -- opaque: the device state the session started with
  last_sequence BIGINT NOT NULL DEFAULT 0 CHECK (last_sequence >= 0),  -- 0: no batch yet
  first_t_ns BIGINT,                       -- device monotonic clock; NULL until the first batch
  last_t_ns BIGINT,
  point_count BIGINT NOT NULL DEFAULT 0 CHECK (point_count >= 0),
  closed_unix_ms BIGINT,
  reprocessed_from TEXT COLLATE "C" REFERENCES sessions(session_id) ON DELETE SET NULL
);
CREATE INDEX sessions_by_device ON sessions (device_id, created_unix_ms);
CREATE INDEX sessions_by_created ON sessions (created_unix_ms);

CREATE TABLE raw_batches (
  session_id TEXT COLLATE "C" NOT NULL REFERENCES sessions(session_id) ON DELETE CASCADE,
  sequence BIGINT NOT NULL CHECK (sequence > 0),
  received_unix_ms BIGINT NOT NULL,
  payload BYTEA NOT NULL,                  -- opaque: the serialized batch
  PRIMARY KEY (session_id, sequence)
);

CREATE TABLE track_points (
  session_id TEXT COLLATE "C" NOT NULL REFERENCES sessions(session_id) ON DELETE CASCADE,
  seq BIGINT NOT NULL CHECK (seq >= 0),    -- 0-based index in the session
  batch_sequence BIGINT NOT NULL,          -- the raw_batches.sequence it came from
  t_ns BIGINT NOT NULL,                    -- device monotonic clock
  lat_deg DOUBLE PRECISION,
  lon_deg DOUBLE PRECISION,
  floor BIGINT,                            -- level index
  mode BIGINT NOT NULL,
  payload BYTEA NOT NULL,                  -- opaque: the serialized point
  PRIMARY KEY (session_id, seq)
);
CREATE INDEX track_points_by_time ON track_points (session_id, t_ns);
)sql";

// 2: schema.cc's migration 2, a session's resume secret as its SHA-256.
constexpr char kMigration2[] = R"sql(
ALTER TABLE sessions ADD COLUMN resume_secret_sha256 BYTEA;
)sql";

// 3: schema.cc's migration 3, tenants and API keys.
constexpr char kMigration3[] = R"sql(
ALTER TABLE sessions ADD COLUMN tenant_id TEXT NOT NULL DEFAULT 'default';
ALTER TABLE sessions ADD COLUMN owner_key_id TEXT;
CREATE INDEX sessions_by_tenant ON sessions (tenant_id, created_unix_ms);
CREATE TABLE api_keys (
  key_id TEXT PRIMARY KEY NOT NULL,
  tenant_id TEXT NOT NULL,
  role TEXT NOT NULL CHECK (role IN ('device', 'viewer', 'admin')),
  secret_sha256 BYTEA NOT NULL UNIQUE,
  label TEXT NOT NULL,
  created_unix_ms BIGINT NOT NULL,
  revoked_unix_ms BIGINT
);
)sql";

// 4: schema.cc's migration 4, floor plans.
constexpr char kMigration4[] = R"sql(
CREATE TABLE floor_plan_rings (
  building_id TEXT COLLATE "C" NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  level_index BIGINT NOT NULL,
  ordinal BIGINT NOT NULL,
  kind TEXT NOT NULL CHECK (kind IN ('outline', 'obstacle')),
  ring BYTEA NOT NULL,
  PRIMARY KEY (building_id, level_index, ordinal)
);
)sql";

// 5: schema.cc's migration 5, maps per tenant.
constexpr char kMigration5[] = R"sql(
ALTER TABLE buildings ADD COLUMN tenant_id TEXT NOT NULL DEFAULT 'default';
)sql";

// 6: schema.cc's migration 6 (leases, replicas, snapshots).
constexpr char kMigration6[] = R"sql(
ALTER TABLE sessions ADD COLUMN lease_holder TEXT COLLATE "C";
ALTER TABLE sessions ADD COLUMN lease_token BIGINT NOT NULL DEFAULT 0;
CREATE INDEX sessions_by_lease_holder ON sessions (lease_holder) WHERE lease_holder IS NOT NULL;
CREATE TABLE replicas (
  replica_id TEXT COLLATE "C" PRIMARY KEY,
  host TEXT NOT NULL,
  started_unix_ms BIGINT NOT NULL,
  heartbeat_unix_ms BIGINT NOT NULL,
  expires_unix_ms BIGINT NOT NULL
);
CREATE TABLE session_snapshots (
  session_id TEXT COLLATE "C" PRIMARY KEY REFERENCES sessions(session_id) ON DELETE CASCADE,
  sequence BIGINT NOT NULL,
  lease_token BIGINT NOT NULL,
  state BYTEA NOT NULL,
  created_unix_ms BIGINT NOT NULL
);
)sql";

// 7: schema.cc's migration 7, image floor plans (kind 'raster').
constexpr char kMigration7[] = R"sql(
ALTER TABLE floor_plan_rings DROP CONSTRAINT floor_plan_rings_kind_check;
ALTER TABLE floor_plan_rings ADD CONSTRAINT floor_plan_rings_kind_check
  CHECK (kind IN ('outline', 'obstacle', 'raster'));
)sql";

// 8: schema.cc's migration 8, a room's use.
constexpr char kMigration8[] = R"sql(
ALTER TABLE rooms ADD COLUMN room_use TEXT NOT NULL DEFAULT 'room'
  CHECK (room_use IN ('room', 'stairs', 'elevator', 'escalator'));
)sql";

// 9: schema.cc's migration 9 gives SQLite's raw batches and track points an
// integer session key; PostgreSQL keeps the text one (the bytes per
// walker-hour in BENCHMARKS.md are SQLite's). The number is kept so both
// schemas count the same.
constexpr char kMigration9[] = "SELECT 1";

constexpr Migration kMigrations[] = {
    {1, kMigration1}, {2, kMigration2}, {3, kMigration3}, {4, kMigration4}, {5, kMigration5},
    {6, kMigration6}, {7, kMigration7}, {8, kMigration8}, {9, kMigration9},
};

// Serialises migrations of one database across processes (any constant
// shared by every build; pg_advisory_xact_lock releases it at COMMIT).
constexpr char kLock[] = "SELECT pg_advisory_xact_lock(7368610311)";  // "seamnav" on a keypad

core::Status EnsureVersionTable(pg::Connection& c) {
  const std::string context = "schema version table";
  if (core::Status s = c.Exec(std::string("BEGIN; ") + kLock); !s.ok()) {
    (void)c.Exec("ROLLBACK");
    return Annotate(s, context);
  }
  core::Status s = c.Exec(
      "CREATE TABLE IF NOT EXISTS schema_version (version BIGINT NOT NULL); "
      "INSERT INTO schema_version (version) SELECT 0 "
      "WHERE NOT EXISTS (SELECT 1 FROM schema_version)");
  if (s.ok()) s = c.Exec("COMMIT");
  if (!s.ok()) (void)c.Exec("ROLLBACK");
  return Annotate(s, context);
}

core::Status Apply(pg::Connection& c, const Migration& migration) {
  const std::string context = "schema migration " + std::to_string(migration.version);
  if (core::Status s = c.Exec(std::string("BEGIN; ") + kLock); !s.ok()) {
    (void)c.Exec("ROLLBACK");
    return Annotate(s, context);
  }
  auto fail = [&](const core::Status& s) {
    (void)c.Exec("ROLLBACK");
    return Annotate(s, context);
  };
  // Another process may have migrated between our check and the lock.
  core::StatusOr<int64_t> version = PostgresSchemaVersion(c);
  if (!version.ok()) return fail(version.status());
  if (*version >= migration.version) return Annotate(c.Exec("COMMIT"), context);
  if (*version != migration.version - 1) {
    return fail(core::FailedPrecondition("database is at version " + std::to_string(*version)));
  }
  if (core::Status s = c.Exec(migration.sql); !s.ok()) return fail(s);
  core::StatusOr<pg::Result> bump =
      c.QueryOnce("UPDATE schema_version SET version = $1", pg::Params().Int64(migration.version));
  if (!bump.ok()) return fail(bump.status());
  if (core::Status s = c.Exec("COMMIT"); !s.ok()) return fail(s);
  return core::Status::Ok();
}

}  // namespace

std::span<const Migration> PostgresMigrations() { return kMigrations; }

core::StatusOr<int64_t> PostgresSchemaVersion(pg::Connection& c) {
  // to_regclass: NULL, not an error, while the table does not exist.
  core::StatusOr<pg::Result> exists =
      c.QueryOnce("SELECT to_regclass('schema_version') IS NOT NULL");
  if (!exists.ok()) return Annotate(exists.status(), "schema version");
  if (!exists->Bool(0, 0)) return int64_t{0};
  core::StatusOr<pg::Result> version = c.QueryOnce("SELECT max(version) FROM schema_version");
  if (!version.ok()) return Annotate(version.status(), "schema version");
  return version->OptionalInt64(0, 0).value_or(0);
}

core::Status MigratePostgres(pg::Connection& c) { return MigratePostgres(c, PostgresMigrations()); }

core::Status MigratePostgres(pg::Connection& c, std::span<const Migration> migrations) {
  for (size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].version != static_cast<int64_t>(i) + 1 || migrations[i].sql == nullptr) {
      return core::InvalidArgument("schema migrations: entry " + std::to_string(i) +
                                   " has version " + std::to_string(migrations[i].version) +
                                   ", expected " + std::to_string(i + 1));
    }
  }
  core::StatusOr<int64_t> version = PostgresSchemaVersion(c);
  if (!version.ok()) return version.status();
  const auto latest = static_cast<int64_t>(migrations.size());
  if (*version > latest) {
    return core::FailedPrecondition("schema version " + std::to_string(*version) + " of " +
                                    c.description() + " is newer than this build's " +
                                    std::to_string(latest));
  }
  if (*version == latest) return core::Status::Ok();  // the common reopen: nothing to lock
  if (core::Status s = EnsureVersionTable(c); !s.ok()) return s;
  for (const Migration& migration : migrations) {
    if (migration.version <= *version) continue;
    if (core::Status s = Apply(c, migration); !s.ok()) return s;
  }
  return core::Status::Ok();
}

}  // namespace seamnav::storage
