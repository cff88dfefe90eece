#include "server/storage/schema.h"

#include <string>

namespace seamnav::storage {
namespace {

// Version 1. Tables are STRICT (a wrong type is an error, not a silent
// conversion). Geometry of a building is in its local ENU frame, metres;
// `ordinal` keeps the vector order of the core::map::Building it came from.
// Point lists (room polygons, corridor polylines) are BLOBs of little-endian
// IEEE-754 float64 pairs (east_m, north_m): exact and compact.
// No foreign key from sessions to devices or buildings: a session may start
// before its device has a row, and buildings are replaced by re-import.
constexpr char kMigration1[] = R"sql(
CREATE TABLE buildings (
  id TEXT PRIMARY KEY NOT NULL,
  name TEXT NOT NULL,
  origin_lat_deg REAL NOT NULL,
  origin_lon_deg REAL NOT NULL,
  origin_alt_m REAL NOT NULL,          -- above the WGS84 ellipsoid
  traffic TEXT CHECK (traffic IN ('right_hand', 'left_hand')),  -- NULL: the map's default
  imported_unix_ms INTEGER NOT NULL,
  source_geojson TEXT NOT NULL
) STRICT;

CREATE TABLE levels (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal INTEGER NOT NULL,
  level_index INTEGER NOT NULL,        -- 0 ground, > 0 above, < 0 basement
  name TEXT NOT NULL,
  elevation_m REAL,
  height_m REAL,
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, level_index)
) STRICT;

CREATE TABLE rooms (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal INTEGER NOT NULL,
  room_id TEXT NOT NULL,
  number TEXT NOT NULL,
  level_index INTEGER NOT NULL,
  polygon BLOB NOT NULL,
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, room_id)
) STRICT;

CREATE TABLE doors (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal INTEGER NOT NULL,
  door_id TEXT NOT NULL,
  text TEXT NOT NULL,                  -- as written on the door
  level_index INTEGER NOT NULL,
  east_m REAL NOT NULL,
  north_m REAL NOT NULL,
  corridor_bearing_deg REAL NOT NULL,  -- clockwise from north, [0, 360)
  side TEXT NOT NULL CHECK (side IN ('left', 'right')),
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, door_id)
) STRICT;

CREATE TABLE corridors (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  ordinal INTEGER NOT NULL,
  corridor_id TEXT NOT NULL,
  level_index INTEGER NOT NULL,
  polyline BLOB NOT NULL,
  PRIMARY KEY (building_id, ordinal),
  UNIQUE (building_id, corridor_id)
) STRICT;

CREATE TABLE devices (
  device_id TEXT PRIMARY KEY NOT NULL,
  mag_calibration BLOB,                -- core::calib::MagCalibration::Export() text
  step_length_m REAL,
  step_length_confidence REAL,         -- [0, 1]
  updated_unix_ms INTEGER NOT NULL
) STRICT;

CREATE TABLE sessions (
  session_id TEXT PRIMARY KEY NOT NULL,
  device_id TEXT NOT NULL,
  building_id TEXT,
  created_unix_ms INTEGER NOT NULL,
  open_request BLOB NOT NULL,          -- opaque: the serialized open message
  initial_state BLOB NOT NULL,         -- opaque: the device state the session started with
  last_sequence INTEGER NOT NULL DEFAULT 0 CHECK (last_sequence >= 0),  -- 0: no batch yet
  first_t_ns INTEGER,                  -- device monotonic clock; NULL until the first batch
  last_t_ns INTEGER,
  point_count INTEGER NOT NULL DEFAULT 0 CHECK (point_count >= 0),
  closed_unix_ms INTEGER,
  reprocessed_from TEXT REFERENCES sessions(session_id) ON DELETE SET NULL
) STRICT;
CREATE INDEX sessions_by_device ON sessions (device_id, created_unix_ms);
CREATE INDEX sessions_by_created ON sessions (created_unix_ms);

CREATE TABLE raw_batches (
  session_id TEXT NOT NULL REFERENCES sessions(session_id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL CHECK (sequence > 0),
  received_unix_ms INTEGER NOT NULL,
  payload BLOB NOT NULL,               -- opaque: the serialized batch
  PRIMARY KEY (session_id, sequence)
) STRICT;

CREATE TABLE track_points (
  session_id TEXT NOT NULL REFERENCES sessions(session_id) ON DELETE CASCADE,
  seq INTEGER NOT NULL CHECK (seq >= 0),  -- 0-based index in the session
  batch_sequence INTEGER NOT NULL,     -- the raw_batches.sequence it came from
  t_ns INTEGER NOT NULL,               -- device monotonic clock
  lat_deg REAL,
  lon_deg REAL,
  floor INTEGER,                       -- level index
  mode INTEGER NOT NULL,
  payload BLOB NOT NULL,               -- opaque: the serialized point
  PRIMARY KEY (session_id, seq)
) STRICT, WITHOUT ROWID;
CREATE INDEX track_points_by_time ON track_points (session_id, t_ns);
)sql";

// 2: a session's resume secret, as its SHA-256 (NULL for sessions opened
// before: those resume without one).
constexpr char kMigration2[] = R"sql(
ALTER TABLE sessions ADD COLUMN resume_secret_sha256 BLOB;
)sql";

// 3: tenants and API keys. A session belongs to a tenant and, when opened
// with a device key, to that key (sessions stored before keys existed belong
// to the 'default' tenant and to no key). Keys are stored as the SHA-256 of
// their secret; a revoked key keeps its row (revoked_unix_ms) so its id is
// never reused.
constexpr char kMigration3[] = R"sql(
ALTER TABLE sessions ADD COLUMN tenant_id TEXT NOT NULL DEFAULT 'default';
ALTER TABLE sessions ADD COLUMN owner_key_id TEXT;
CREATE INDEX sessions_by_tenant ON sessions (tenant_id, created_unix_ms);
CREATE TABLE api_keys (
  key_id TEXT PRIMARY KEY NOT NULL,
  tenant_id TEXT NOT NULL,
  role TEXT NOT NULL CHECK (role IN ('device', 'viewer', 'admin')),
  secret_sha256 BLOB NOT NULL UNIQUE,
  label TEXT NOT NULL,
  created_unix_ms INTEGER NOT NULL,
  revoked_unix_ms INTEGER
) STRICT;
)sql";

// 4: floor plans (core::map::FloorPlan), for map matching: each level's
// walkable outlines and obstacles, one ring (EncodePoints) per row, in the
// building's frame like rooms.
constexpr char kMigration4[] = R"sql(
CREATE TABLE floor_plan_rings (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  level_index INTEGER NOT NULL,
  ordinal INTEGER NOT NULL,            -- the ring's place in its level's plan
  kind TEXT NOT NULL CHECK (kind IN ('outline', 'obstacle')),
  ring BLOB NOT NULL,
  PRIMARY KEY (building_id, level_index, ordinal)
) STRICT;
)sql";

// 5: maps per tenant: a building belongs to the tenant whose admin imported
// it ('default': shared with every tenant; buildings stored before are).
constexpr char kMigration5[] = R"sql(
ALTER TABLE buildings ADD COLUMN tenant_id TEXT NOT NULL DEFAULT 'default';
)sql";

// 6: several replicas on one database. A session is driven by the replica
// holding its lease (lease_holder, a replicas row) and every write it makes
// is fenced by lease_token, incremented at each acquisition, so a replica
// that lost the lease cannot write any more. A lease holds while its
// replica's heartbeat (expires_unix_ms) is in the future. A session's latest
// engine snapshot lets a replica rebuild it from the batches after it.
constexpr char kMigration6[] = R"sql(
ALTER TABLE sessions ADD COLUMN lease_holder TEXT;
ALTER TABLE sessions ADD COLUMN lease_token INTEGER NOT NULL DEFAULT 0;
CREATE INDEX sessions_by_lease_holder ON sessions (lease_holder) WHERE lease_holder IS NOT NULL;
CREATE TABLE replicas (
  replica_id TEXT PRIMARY KEY NOT NULL,
  host TEXT NOT NULL,
  started_unix_ms INTEGER NOT NULL,
  heartbeat_unix_ms INTEGER NOT NULL,
  expires_unix_ms INTEGER NOT NULL
) STRICT;
CREATE TABLE session_snapshots (
  session_id TEXT PRIMARY KEY NOT NULL REFERENCES sessions(session_id) ON DELETE CASCADE,
  sequence INTEGER NOT NULL,           -- the last batch the state has applied
  lease_token INTEGER NOT NULL,        -- of the lease holder that wrote it
  state BLOB NOT NULL,
  created_unix_ms INTEGER NOT NULL
) STRICT;
)sql";

// 7: a floor plan may be an image's occupancy raster (kind 'raster', the
// ring column holding core::map::EncodeRaster). SQLite cannot change a CHECK
// in place: the table is rebuilt.
constexpr char kMigration7[] = R"sql(
CREATE TABLE floor_plan_rings_v7 (
  building_id TEXT NOT NULL REFERENCES buildings(id) ON DELETE CASCADE,
  level_index INTEGER NOT NULL,
  ordinal INTEGER NOT NULL,            -- the ring's place in its level's plan
  kind TEXT NOT NULL CHECK (kind IN ('outline', 'obstacle', 'raster')),
  ring BLOB NOT NULL,
  PRIMARY KEY (building_id, level_index, ordinal)
) STRICT;
INSERT INTO floor_plan_rings_v7 (building_id, level_index, ordinal, kind, ring)
  SELECT building_id, level_index, ordinal, kind, ring FROM floor_plan_rings;
DROP TABLE floor_plan_rings;
ALTER TABLE floor_plan_rings_v7 RENAME TO floor_plan_rings;
)sql";

// 8: what a room is (core::map::RoomUse by its IMDF category): stairs, lifts
// and escalators are where map matching lets a walk change level.
constexpr char kMigration8[] = R"sql(
ALTER TABLE rooms ADD COLUMN room_use TEXT NOT NULL DEFAULT 'room'
  CHECK (room_use IN ('room', 'stairs', 'elevator', 'escalator'));
)sql";

// 9: raw batches and track points name their session by an integer key
// (sessions.session_key, given at creation as one more than the largest any
// table holds, so rows a connection without foreign keys left behind are
// never a new session's)
// instead of its 32-character id, which every row and index entry repeated:
// 3.7 instead of 4.4 MB per walker-hour of 50 Hz IMU and 1 Hz GNSS
// (BENCHMARKS.md). The two tables are rebuilt with their rows.
constexpr char kMigration9[] = R"sql(
ALTER TABLE sessions ADD COLUMN session_key INTEGER CHECK (session_key > 0);
UPDATE sessions SET session_key = rowid;
CREATE UNIQUE INDEX sessions_by_key ON sessions (session_key);
CREATE TABLE raw_batches_v9 (
  session_key INTEGER NOT NULL REFERENCES sessions(session_key) ON DELETE CASCADE,
  sequence INTEGER NOT NULL CHECK (sequence > 0),
  received_unix_ms INTEGER NOT NULL,
  payload BLOB NOT NULL,               -- opaque: the stored batch (wire::PackBatch)
  PRIMARY KEY (session_key, sequence)
) STRICT;
INSERT INTO raw_batches_v9 (session_key, sequence, received_unix_ms, payload)
  SELECT s.session_key, b.sequence, b.received_unix_ms, b.payload
  FROM raw_batches b JOIN sessions s ON s.session_id = b.session_id;
DROP TABLE raw_batches;
ALTER TABLE raw_batches_v9 RENAME TO raw_batches;
CREATE TABLE track_points_v9 (
  session_key INTEGER NOT NULL REFERENCES sessions(session_key) ON DELETE CASCADE,
  seq INTEGER NOT NULL CHECK (seq >= 0),  -- 0-based index in the session
  batch_sequence INTEGER NOT NULL,     -- the raw_batches.sequence it came from
  t_ns INTEGER NOT NULL,               -- device monotonic clock
  lat_deg REAL,
  lon_deg REAL,
  floor INTEGER,                       -- level index
  mode INTEGER NOT NULL,
  payload BLOB NOT NULL,               -- opaque: the point but its columns
  PRIMARY KEY (session_key, seq)
) STRICT, WITHOUT ROWID;
INSERT INTO track_points_v9 (session_key, seq, batch_sequence, t_ns, lat_deg, lon_deg, floor,
                             mode, payload)
  SELECT s.session_key, p.seq, p.batch_sequence, p.t_ns, p.lat_deg, p.lon_deg, p.floor, p.mode,
         p.payload
  FROM track_points p JOIN sessions s ON s.session_id = p.session_id;
DROP TABLE track_points;
ALTER TABLE track_points_v9 RENAME TO track_points;
CREATE INDEX track_points_by_time ON track_points (session_key, t_ns);
)sql";

constexpr Migration kMigrations[] = {
    {1, kMigration1}, {2, kMigration2}, {3, kMigration3}, {4, kMigration4}, {5, kMigration5},
    {6, kMigration6}, {7, kMigration7}, {8, kMigration8}, {9, kMigration9},
};

core::Status Apply(Database& db, const Migration& migration) {
  const std::string context = "schema migration " + std::to_string(migration.version);
  core::StatusOr<Transaction> tx = Transaction::Begin(db, Transaction::Mode::kImmediate);
  if (!tx.ok()) return Annotate(tx.status(), context);
  // Another process may have migrated between our check and the write lock.
  core::StatusOr<int64_t> version = db.UserVersion();
  if (!version.ok()) return Annotate(version.status(), context);
  if (*version >= migration.version) return core::Status::Ok();
  if (*version != migration.version - 1) {
    return core::FailedPrecondition(context + ": database is at version " +
                                    std::to_string(*version));
  }
  if (core::Status s = db.Exec(migration.sql); !s.ok()) return Annotate(s, context);
  // PRAGMA takes no parameters; the version is our own integer.
  if (core::Status s = db.Exec("PRAGMA user_version=" + std::to_string(migration.version));
      !s.ok()) {
    return Annotate(s, context);
  }
  return Annotate(tx->Commit(), context);
}

}  // namespace

std::span<const Migration> Migrations() { return kMigrations; }

int64_t LatestSchemaVersion() { return kMigrations[std::size(kMigrations) - 1].version; }

core::Status Migrate(Database& db) { return Migrate(db, Migrations()); }

core::Status Migrate(Database& db, std::span<const Migration> migrations) {
  for (size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].version != static_cast<int64_t>(i) + 1 || migrations[i].sql == nullptr) {
      return core::InvalidArgument("schema migrations: entry " + std::to_string(i) +
                                   " has version " + std::to_string(migrations[i].version) +
                                   ", expected " + std::to_string(i + 1));
    }
  }
  core::StatusOr<int64_t> version = db.UserVersion();
  if (!version.ok()) return Annotate(version.status(), "schema version");
  const auto latest = static_cast<int64_t>(migrations.size());
  if (*version > latest) {
    return core::FailedPrecondition("schema version " + std::to_string(*version) + " of \"" +
                                    db.path() + "\" is newer than this build's " +
                                    std::to_string(latest));
  }
  for (const Migration& migration : migrations) {
    if (migration.version <= *version) continue;
    if (core::Status s = Apply(db, migration); !s.ok()) return s;
  }
  return core::Status::Ok();
}

}  // namespace seamnav::storage
