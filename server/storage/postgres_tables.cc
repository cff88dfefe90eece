#include "server/storage/postgres_tables.h"

#include <limits>
#include <string>
#include <utility>

#include "server/storage/early_return.h"

namespace seamnav::storage::pgtables {
namespace {

using core::Status;
using core::StatusOr;
using core::map::Building;
using core::map::Corridor;
using core::map::Door;
using core::map::DoorSide;
using core::map::FloorPlan;
using core::map::Level;
using core::map::Room;
using core::map::Traffic;

std::string Quote(std::string_view s) { return "\"" + std::string(s) + "\""; }

int64_t ToInt64(size_t n) { return static_cast<int64_t>(n); }

constexpr char kSessionColumns[] =
    "session_id, device_id, building_id, created_unix_ms, open_request, initial_state, "
    "last_sequence, first_t_ns, last_t_ns, point_count, closed_unix_ms, reprocessed_from, "
    "resume_secret_sha256, tenant_id, owner_key_id, lease_holder, lease_token";

SessionRecord SessionFromRow(const pg::Result& r, int row) {
  SessionRecord s;
  s.session_id = r.Text(row, 0);
  s.device_id = r.Text(row, 1);
  s.building_id = r.OptionalText(row, 2);
  s.created_unix_ms = r.Int64(row, 3);
  s.open_request = r.Bytes(row, 4);
  s.initial_state = r.Bytes(row, 5);
  s.last_sequence = r.Int64(row, 6);
  s.first_t_ns = r.OptionalInt64(row, 7);
  s.last_t_ns = r.OptionalInt64(row, 8);
  s.point_count = r.Int64(row, 9);
  s.closed_unix_ms = r.OptionalInt64(row, 10);
  s.reprocessed_from = r.OptionalText(row, 11);
  s.resume_secret_sha256 = r.OptionalBytes(row, 12);
  s.tenant_id = r.Text(row, 13);
  s.owner_key_id = r.OptionalText(row, 14);
  s.lease_holder = r.OptionalText(row, 15);
  s.lease_token = r.Int64(row, 16);
  return s;
}

Status CheckSessionExists(pg::Connection& c, std::string_view session_id,
                          const std::string& context) {
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("SELECT 1 FROM sessions WHERE session_id = $1", pg::Params().Text(session_id)),
      context);
  if (r.rows() == 0) return core::NotFound(context + ": no such session");
  return Status::Ok();
}

Status Run(pg::Connection& c, const std::string& sql, const pg::Params& params,
           const std::string& context) {
  StatusOr<pg::Result> r = c.Query(sql, params);
  return r.ok() ? Status::Ok() : Annotate(r.status(), context);
}

const char* TrafficText(Traffic traffic) {
  return traffic == Traffic::kLeftHand ? "left_hand" : "right_hand";
}

std::optional<Traffic> TrafficFromText(std::string_view text) {
  if (text == "right_hand") return Traffic::kRightHand;
  if (text == "left_hand") return Traffic::kLeftHand;
  return std::nullopt;
}

std::optional<DoorSide> SideFromText(std::string_view text) {
  if (text == "left") return DoorSide::kLeft;
  if (text == "right") return DoorSide::kRight;
  return std::nullopt;
}

}  // namespace

// ---------------------------------------------------------------------------
// Writes

Status InsertSession(pg::Connection& c, const SessionRecord& s) {
  return Run(c,
             "INSERT INTO sessions (session_id, device_id, building_id, created_unix_ms, "
             "open_request, initial_state, reprocessed_from, resume_secret_sha256, tenant_id, "
             "owner_key_id, lease_holder, lease_token) "
             "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12)",
             pg::Params()
                 .Text(s.session_id)
                 .Text(s.device_id)
                 .OptionalText(s.building_id)
                 .Int64(s.created_unix_ms)
                 .Bytes(s.open_request)
                 .Bytes(s.initial_state)
                 .OptionalText(s.reprocessed_from)
                 .OptionalBytes(s.resume_secret_sha256)
                 .Text(s.tenant_id)
                 .OptionalText(s.owner_key_id)
                 .OptionalText(s.lease_holder)
                 .Int64(s.lease_holder ? 1 : 0),
             "sessions: create " + Quote(s.session_id));
}

Status CloseSession(pg::Connection& c, std::string_view session_id, int64_t closed_unix_ms) {
  const std::string context = "sessions: close " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("UPDATE sessions SET closed_unix_ms = COALESCE(closed_unix_ms, $2) "
              "WHERE session_id = $1",
              pg::Params().Text(session_id).Int64(closed_unix_ms)),
      context);
  if (r.affected() == 0) return core::NotFound(context + ": no such session");
  return Status::Ok();
}

Status AppendBatch(pg::Connection& c, const tables::BatchWrite& b) {
  const std::string context = "raw_batches: append session " + Quote(b.session_id) + " sequence " +
                              std::to_string(b.sequence);
  pg::ArrayParam t_ns(pg::kInt8);
  pg::ArrayParam lat(pg::kFloat8);
  pg::ArrayParam lon(pg::kFloat8);
  pg::ArrayParam floor(pg::kInt8);
  pg::ArrayParam mode(pg::kInt8);
  pg::ArrayParam payload(pg::kBytea);
  for (const TrackPointRow& p : b.points) {
    t_ns.AddInt64(p.t_ns);
    lat.AddOptionalDouble(p.lat_deg);
    lon.AddOptionalDouble(p.lon_deg);
    floor.AddOptionalInt64(p.floor ? std::optional<int64_t>(*p.floor) : std::nullopt);
    mode.AddInt64(p.mode);
    payload.AddBytes(p.payload);
  }
  // One statement, one round trip, for tables.cc's five: lock the session
  // row (FOR UPDATE: another writer cannot move last_sequence between the
  // check and the write), and only if it is open and the sequence new
  // (`ok`), insert the raw batch and all its points (unnest of one array
  // per column, seq from the ordinality) and advance the session. The
  // session as it was comes back, and says which refusal applies.
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result session,
      c.Query(
          "WITH s AS (SELECT last_sequence, point_count, closed_unix_ms, lease_token FROM sessions "
          "WHERE session_id = $1 FOR UPDATE), "
          "ok AS (SELECT point_count FROM s WHERE closed_unix_ms IS NULL AND last_sequence < $2 "
          "AND ($14 = 0 OR lease_token = $14)), "
          "raw AS (INSERT INTO raw_batches (session_id, sequence, received_unix_ms, payload) "
          "SELECT $1, $2, $3, $4 FROM ok), "
          "points AS (INSERT INTO track_points (session_id, seq, batch_sequence, t_ns, lat_deg, "
          "lon_deg, floor, mode, payload) "
          "SELECT $1, ok.point_count + p.ord - 1, $2, p.t_ns, p.lat_deg, p.lon_deg, p.floor, "
          "p.mode, p.payload FROM ok, unnest($5::int8[], $6::float8[], $7::float8[], $8::int8[], "
          "$9::int8[], $10::bytea[]) WITH ORDINALITY AS p(t_ns, lat_deg, lon_deg, floor, mode, "
          "payload, ord)), "
          "advance AS (UPDATE sessions SET last_sequence = $2, "
          "point_count = ok.point_count + $11, first_t_ns = COALESCE(first_t_ns, $12), "
          "last_t_ns = $13 FROM ok WHERE session_id = $1) "
          "SELECT last_sequence, point_count, closed_unix_ms, lease_token FROM s",
          pg::Params()
              .Text(b.session_id)
              .Int64(b.sequence)
              .Int64(b.received_unix_ms)
              .Bytes(b.payload)
              .Array(pg::kInt8Array, t_ns)
              .Array(pg::kFloat8Array, lat)
              .Array(pg::kFloat8Array, lon)
              .Array(pg::kInt8Array, floor)
              .Array(pg::kInt8Array, mode)
              .Array(pg::kByteaArray, payload)
              .Int64(ToInt64(b.points.size()))
              .Int64(b.first_t_ns)
              .Int64(b.last_t_ns)
              .Int64(b.lease_token)),
      context);
  if (session.rows() == 0) return core::NotFound(context + ": no such session");
  if (!session.IsNull(0, 2)) {
    return core::FailedPrecondition(context + ": session was closed at unix ms " +
                                    std::to_string(session.Int64(0, 2)));
  }
  const int64_t token = session.Int64(0, 3);
  if (b.lease_token != 0 && token != b.lease_token) {
    return tables::LeaseLost(b.session_id, b.lease_token, token);
  }
  const int64_t last_sequence = session.Int64(0, 0);
  if (b.sequence <= last_sequence) {
    return tables::DuplicateBatch(b.session_id, b.sequence, last_sequence);
  }
  return Status::Ok();
}

Status UpsertReplica(pg::Connection& c, const ReplicaRecord& r) {
  const std::string context = "replicas: heartbeat " + Quote(r.replica_id);
  STORAGE_RETURN_IF_ERROR(
      Run(c,
          "INSERT INTO replicas (replica_id, host, started_unix_ms, heartbeat_unix_ms, "
          "expires_unix_ms) VALUES ($1, $2, $3, $4, $5) ON CONFLICT (replica_id) DO UPDATE "
          "SET heartbeat_unix_ms = excluded.heartbeat_unix_ms, "
          "expires_unix_ms = excluded.expires_unix_ms",
          pg::Params()
              .Text(r.replica_id)
              .Text(r.host)
              .Int64(r.started_unix_ms)
              .Int64(r.heartbeat_unix_ms)
              .Int64(r.expires_unix_ms),
          context),
      "");
  return Run(c, "DELETE FROM replicas WHERE expires_unix_ms < $1",
             pg::Params().Int64(r.heartbeat_unix_ms - tables::kForgetReplicaAfterMs),
             context + ": prune");
}

StatusOr<LeaseGrant> AcquireLease(pg::Connection& c, std::string_view session_id,
                                  std::string_view replica_id, int64_t now_unix_ms) {
  const std::string context = "sessions: lease " + Quote(session_id) + " for " + Quote(replica_id);
  // One statement: the row lock orders concurrent acquisitions (the second
  // re-checks the condition on the row the first wrote, and is refused).
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result granted,
      c.Query("UPDATE sessions SET lease_holder = $2, lease_token = lease_token + 1 "
              "WHERE session_id = $1 AND (lease_holder IS NULL OR lease_holder = $2 OR "
              "NOT EXISTS (SELECT 1 FROM replicas WHERE replica_id = sessions.lease_holder "
              "AND expires_unix_ms > $3)) RETURNING lease_token, last_sequence",
              pg::Params().Text(session_id).Text(replica_id).Int64(now_unix_ms)),
      context);
  if (granted.rows() > 0) return LeaseGrant{granted.Int64(0, 0), granted.Int64(0, 1)};
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result held,
      c.Query("SELECT s.lease_holder, r.expires_unix_ms FROM sessions s LEFT JOIN replicas r "
              "ON r.replica_id = s.lease_holder WHERE s.session_id = $1",
              pg::Params().Text(session_id)),
      context);
  if (held.rows() == 0) return core::NotFound(context + ": no such session");
  std::optional<int64_t> expires_in;
  if (!held.IsNull(0, 1)) expires_in = held.Int64(0, 1) - now_unix_ms;
  return tables::LeaseHeld(session_id, held.OptionalText(0, 0).value_or(""), expires_in);
}

Status ReleaseLease(pg::Connection& c, std::string_view session_id, std::string_view replica_id,
                    int64_t token) {
  return Run(c,
             "UPDATE sessions SET lease_holder = NULL WHERE session_id = $1 AND "
             "lease_holder = $2 AND lease_token = $3",
             pg::Params().Text(session_id).Text(replica_id).Int64(token),
             "sessions: release lease " + Quote(session_id));
}

Status RemoveReplica(pg::Connection& c, std::string_view replica_id) {
  const std::string context = "replicas: remove " + Quote(replica_id);
  STORAGE_RETURN_IF_ERROR(Run(c, "UPDATE sessions SET lease_holder = NULL WHERE lease_holder = $1",
                              pg::Params().Text(replica_id), context + ": sessions"),
                          "");
  return Run(c, "DELETE FROM replicas WHERE replica_id = $1", pg::Params().Text(replica_id),
             context);
}

Status UpsertSnapshot(pg::Connection& c, std::string_view session_id, int64_t sequence,
                      int64_t lease_token, std::string_view state, int64_t created_unix_ms) {
  const std::string context =
      "session_snapshots: save " + Quote(session_id) + " at batch " + std::to_string(sequence);
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result session,
      c.Query("SELECT last_sequence, lease_token FROM sessions WHERE session_id = $1 FOR SHARE",
              pg::Params().Text(session_id)),
      context);
  if (session.rows() == 0) return core::NotFound(context + ": no such session");
  if (session.Int64(0, 0) < sequence) {
    return core::FailedPrecondition(context + ": the session's last_sequence is " +
                                    std::to_string(session.Int64(0, 0)));
  }
  const int64_t token = session.Int64(0, 1);
  if (lease_token != 0 && token != lease_token) {
    return tables::LeaseLost(session_id, lease_token, token);
  }
  return Run(c,
             "INSERT INTO session_snapshots (session_id, sequence, lease_token, state, "
             "created_unix_ms) VALUES ($1, $2, $3, $4, $5) ON CONFLICT (session_id) DO UPDATE "
             "SET sequence = excluded.sequence, lease_token = excluded.lease_token, "
             "state = excluded.state, created_unix_ms = excluded.created_unix_ms "
             "WHERE excluded.sequence > session_snapshots.sequence",
             pg::Params()
                 .Text(session_id)
                 .Int64(sequence)
                 .Int64(token)
                 .Bytes(state)
                 .Int64(created_unix_ms),
             context);
}

Status UpsertDevice(pg::Connection& c, const DeviceRecord& d) {
  std::optional<std::string> calibration;
  if (d.mag_calibration) calibration = d.mag_calibration->Export();
  return Run(c,
             "INSERT INTO devices (device_id, mag_calibration, step_length_m, "
             "step_length_confidence, updated_unix_ms) VALUES ($1, $2, $3, $4, $5) "
             "ON CONFLICT (device_id) DO UPDATE SET "
             "mag_calibration = excluded.mag_calibration, "
             "step_length_m = excluded.step_length_m, "
             "step_length_confidence = excluded.step_length_confidence, "
             "updated_unix_ms = excluded.updated_unix_ms",
             pg::Params()
                 .Text(d.device_id)
                 .OptionalBytes(calibration)
                 .OptionalDouble(d.step_length_m)
                 .OptionalDouble(d.step_length_confidence)
                 .Int64(d.updated_unix_ms),
             "devices: save " + Quote(d.device_id));
}

Status ReplaceBuilding(pg::Connection& c, const Building& b, std::string_view source_geojson,
                       std::string_view tenant_id, int64_t imported_unix_ms) {
  const std::string context = "buildings: save " + Quote(b.id);
  if (Status s = Run(c, "DELETE FROM buildings WHERE id = $1", pg::Params().Text(b.id),
                     context + ": delete old");
      !s.ok()) {
    return s;
  }
  pg::Params building;
  building.Text(b.id)
      .Text(b.name)
      .Double(b.origin.lat_deg)
      .Double(b.origin.lon_deg)
      .Double(b.origin.alt_m);
  if (b.traffic) {
    building.Text(TrafficText(*b.traffic));
  } else {
    building.Null(pg::kText);
  }
  building.Int64(imported_unix_ms).Text(source_geojson).Text(tenant_id);
  if (Status s = Run(c,
                     "INSERT INTO buildings (id, name, origin_lat_deg, origin_lon_deg, "
                     "origin_alt_m, traffic, imported_unix_ms, source_geojson, tenant_id) "
                     "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9)",
                     building, context);
      !s.ok()) {
    return s;
  }
  for (size_t i = 0; i < b.levels.size(); ++i) {
    const Level& l = b.levels[i];
    if (Status s = Run(c,
                       "INSERT INTO levels (building_id, ordinal, level_index, name, elevation_m, "
                       "height_m) VALUES ($1, $2, $3, $4, $5, $6)",
                       pg::Params()
                           .Text(b.id)
                           .Int64(ToInt64(i))
                           .Int64(l.index)
                           .Text(l.name)
                           .OptionalDouble(l.elevation_m)
                           .OptionalDouble(l.height_m),
                       context + ": levels[" + std::to_string(i) + "]");
        !s.ok()) {
      return s;
    }
  }
  for (size_t i = 0; i < b.rooms.size(); ++i) {
    const Room& r = b.rooms[i];
    if (Status s = Run(c,
                       "INSERT INTO rooms (building_id, ordinal, room_id, number, level_index, "
                       "polygon, room_use) VALUES ($1, $2, $3, $4, $5, $6, $7)",
                       pg::Params()
                           .Text(b.id)
                           .Int64(ToInt64(i))
                           .Text(r.id)
                           .Text(r.number)
                           .Int64(r.level)
                           .Bytes(tables::EncodePoints(r.polygon))
                           .Text(std::string(core::map::RoomUseName(r.use))),
                       context + ": rooms[" + std::to_string(i) + "]");
        !s.ok()) {
      return s;
    }
  }
  for (size_t i = 0; i < b.doors.size(); ++i) {
    const Door& d = b.doors[i];
    if (Status s = Run(c,
                       "INSERT INTO doors (building_id, ordinal, door_id, text, level_index, "
                       "east_m, north_m, corridor_bearing_deg, side) "
                       "VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9)",
                       pg::Params()
                           .Text(b.id)
                           .Int64(ToInt64(i))
                           .Text(d.id)
                           .Text(d.text)
                           .Int64(d.level)
                           .Double(d.position.east_m)
                           .Double(d.position.north_m)
                           .Double(d.corridor_bearing_deg)
                           .Text(d.side == DoorSide::kLeft ? "left" : "right"),
                       context + ": doors[" + std::to_string(i) + "]");
        !s.ok()) {
      return s;
    }
  }
  for (size_t i = 0; i < b.corridors.size(); ++i) {
    const Corridor& k = b.corridors[i];
    if (Status s = Run(c,
                       "INSERT INTO corridors (building_id, ordinal, corridor_id, level_index, "
                       "polyline) VALUES ($1, $2, $3, $4, $5)",
                       pg::Params()
                           .Text(b.id)
                           .Int64(ToInt64(i))
                           .Text(k.id)
                           .Int64(k.level)
                           .Bytes(tables::EncodePoints(k.polyline)),
                       context + ": corridors[" + std::to_string(i) + "]");
        !s.ok()) {
      return s;
    }
  }
  for (const FloorPlan& plan : b.floor_plans) {
    int64_t ordinal = 0;
    for (const auto* rings : {&plan.outlines, &plan.obstacles}) {
      const char* kind = rings == &plan.outlines ? "outline" : "obstacle";
      for (const auto& ring : *rings) {
        if (Status s = Run(c,
                           "INSERT INTO floor_plan_rings (building_id, level_index, ordinal, "
                           "kind, ring) VALUES ($1, $2, $3, $4, $5)",
                           pg::Params()
                               .Text(b.id)
                               .Int64(plan.level)
                               .Int64(ordinal)
                               .Text(kind)
                               .Bytes(tables::EncodePoints(ring)),
                           context + ": floor plan of level " + std::to_string(plan.level) +
                               ", ring " + std::to_string(ordinal));
            !s.ok()) {
          return s;
        }
        ++ordinal;
      }
    }
    if (plan.raster) {
      if (Status s =
              Run(c,
                  "INSERT INTO floor_plan_rings (building_id, level_index, ordinal, "
                  "kind, ring) VALUES ($1, $2, $3, 'raster', $4)",
                  pg::Params()
                      .Text(b.id)
                      .Int64(plan.level)
                      .Int64(ordinal)
                      .Bytes(core::map::EncodeRaster(*plan.raster)),
                  context + ": floor plan of level " + std::to_string(plan.level) + ", raster");
          !s.ok()) {
        return s;
      }
    }
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Reads

StatusOr<std::optional<SnapshotRow>> ReadSnapshot(pg::Connection& c, std::string_view session_id) {
  const std::string context = "session_snapshots: read " + Quote(session_id);
  STORAGE_RETURN_IF_ERROR(CheckSessionExists(c, session_id, context), "");
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("SELECT sequence, lease_token, state, created_unix_ms FROM session_snapshots "
              "WHERE session_id = $1",
              pg::Params().Text(session_id)),
      context);
  if (r.rows() == 0) return std::optional<SnapshotRow>();
  return std::optional<SnapshotRow>(
      SnapshotRow{r.Int64(0, 0), r.Int64(0, 1), r.Bytes(0, 2), r.Int64(0, 3)});
}

StatusOr<std::vector<ReplicaRecord>> ReadReplicas(pg::Connection& c) {
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("SELECT replica_id, host, started_unix_ms, heartbeat_unix_ms, expires_unix_ms "
              "FROM replicas ORDER BY replica_id",
              pg::Params()),
      "replicas: list");
  std::vector<ReplicaRecord> replicas;
  for (int i = 0; i < r.rows(); ++i) {
    replicas.push_back({r.Text(i, 0), r.Text(i, 1), r.Int64(i, 2), r.Int64(i, 3), r.Int64(i, 4)});
  }
  return replicas;
}

StatusOr<std::vector<StorageUsage>> ReadStorageUsage(pg::Connection& c) {
  // PostgreSQL's rows name their session by its id (schema.cc's migration 9
  // gave SQLite's an integer key).
  static constexpr char kStorageUsageSql[] =
      "SELECT s.tenant_id, s.owner_key_id, "
      "CAST(COALESCE(SUM((SELECT COALESCE(SUM(LENGTH(b.payload)), 0) FROM raw_batches b "
      "WHERE b.session_id = s.session_id) + "
      "(SELECT COALESCE(SUM(LENGTH(p.payload)), 0) FROM track_points p "
      "WHERE p.session_id = s.session_id)), 0) AS BIGINT) "
      "FROM sessions s GROUP BY s.tenant_id, s.owner_key_id";
  STORAGE_ASSIGN_OR_RETURN(pg::Result r, c.Query(kStorageUsageSql, pg::Params()),
                           "sessions: storage usage");
  std::vector<StorageUsage> usage;
  for (int i = 0; i < r.rows(); ++i) {
    usage.push_back({r.Text(i, 0), r.OptionalText(i, 1), r.Int64(i, 2)});
  }
  return usage;
}

StatusOr<SessionRecord> ReadSession(pg::Connection& c, std::string_view session_id) {
  const std::string context = "sessions: load " + Quote(session_id);
  static const std::string kSql =
      std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE session_id = $1";
  STORAGE_ASSIGN_OR_RETURN(pg::Result r, c.Query(kSql, pg::Params().Text(session_id)), context);
  if (r.rows() == 0) return core::NotFound(context + ": no such session");
  return SessionFromRow(r, 0);
}

StatusOr<std::vector<SessionRecord>> ReadSessions(pg::Connection& c, const SessionFilter& filter) {
  const std::string context = "sessions: list";
  // Absent bounds are the int64 extremes (as in tables.cc); LIMIT NULL is no limit.
  static const std::string kByDevice =
      std::string("SELECT ") + kSessionColumns +
      " FROM sessions WHERE device_id = $1 AND created_unix_ms >= $2 AND created_unix_ms < $3 "
      "AND ($5::TEXT IS NULL OR tenant_id = $5) AND ($6::TEXT IS NULL OR owner_key_id = $6) "
      "ORDER BY created_unix_ms DESC, session_id DESC LIMIT $4";
  static const std::string kAll =
      std::string("SELECT ") + kSessionColumns +
      " FROM sessions WHERE created_unix_ms >= $1 AND created_unix_ms < $2 "
      "AND ($4::TEXT IS NULL OR tenant_id = $4) AND ($5::TEXT IS NULL OR owner_key_id = $5) "
      "ORDER BY created_unix_ms DESC, session_id DESC LIMIT $3";
  pg::Params params;
  if (filter.device_id) params.Text(*filter.device_id);
  params.Int64(filter.created_from_unix_ms.value_or(std::numeric_limits<int64_t>::min()))
      .Int64(filter.created_to_unix_ms.value_or(std::numeric_limits<int64_t>::max()))
      .OptionalInt64(filter.limit == 0 ? std::nullopt
                                       : std::optional<int64_t>(ToInt64(filter.limit)))
      .OptionalText(filter.tenant_id)
      .OptionalText(filter.owner_key_id);
  STORAGE_ASSIGN_OR_RETURN(pg::Result r, c.Query(filter.device_id ? kByDevice : kAll, params),
                           context);
  std::vector<SessionRecord> sessions;
  sessions.reserve(static_cast<size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) sessions.push_back(SessionFromRow(r, i));
  return sessions;
}

StatusOr<std::vector<BatchRow>> ReadBatches(pg::Connection& c, std::string_view session_id,
                                            int64_t after_sequence, size_t limit) {
  const std::string context = "raw_batches: load session " + Quote(session_id);
  if (Status s = CheckSessionExists(c, session_id, context); !s.ok()) return s;
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query(
          "SELECT sequence, received_unix_ms, payload FROM raw_batches "
          "WHERE session_id = $1 AND sequence > $2 ORDER BY sequence LIMIT $3",
          pg::Params()
              .Text(session_id)
              .Int64(after_sequence)
              .OptionalInt64(limit == 0 ? std::nullopt : std::optional<int64_t>(ToInt64(limit)))),
      context);
  std::vector<BatchRow> batches(static_cast<size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    batches[i].sequence = r.Int64(i, 0);
    batches[i].received_unix_ms = r.Int64(i, 1);
    batches[i].payload = r.Bytes(i, 2);
  }
  return batches;
}

StatusOr<std::vector<TrackPointRow>> ReadTrack(pg::Connection& c, std::string_view session_id,
                                               std::optional<int64_t> t_from_ns,
                                               std::optional<int64_t> t_to_ns) {
  const std::string context = "track_points: load session " + Quote(session_id);
  if (Status s = CheckSessionExists(c, session_id, context); !s.ok()) return s;
  const bool windowed = t_from_ns.has_value() || t_to_ns.has_value();
  pg::Params params;
  params.Text(session_id);
  if (windowed) {
    params.Int64(t_from_ns.value_or(std::numeric_limits<int64_t>::min()))
        .Int64(t_to_ns.value_or(std::numeric_limits<int64_t>::max()));
  }
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query(windowed ? "SELECT seq, batch_sequence, t_ns, lat_deg, lon_deg, floor, mode, "
                         "payload FROM track_points WHERE session_id = $1 AND t_ns >= $2 "
                         "AND t_ns < $3 ORDER BY seq"
                       : "SELECT seq, batch_sequence, t_ns, lat_deg, lon_deg, floor, mode, "
                         "payload FROM track_points WHERE session_id = $1 ORDER BY seq",
              params),
      context);
  std::vector<TrackPointRow> points(static_cast<size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    TrackPointRow& p = points[i];
    p.seq = r.Int64(i, 0);
    p.batch_sequence = r.Int64(i, 1);
    p.t_ns = r.Int64(i, 2);
    p.lat_deg = r.OptionalDouble(i, 3);
    p.lon_deg = r.OptionalDouble(i, 4);
    p.floor = r.OptionalInt(i, 5);
    p.mode = r.Int(i, 6);
    p.payload = r.Bytes(i, 7);
  }
  return points;
}

StatusOr<std::optional<DeviceRecord>> ReadDevice(pg::Connection& c, std::string_view device_id) {
  const std::string context = "devices: load " + Quote(device_id);
  STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                           c.Query("SELECT mag_calibration, step_length_m, step_length_confidence, "
                                   "updated_unix_ms FROM devices WHERE device_id = $1",
                                   pg::Params().Text(device_id)),
                           context);
  if (r.rows() == 0) return std::optional<DeviceRecord>();
  DeviceRecord d;
  d.device_id = std::string(device_id);
  if (std::optional<std::string> text = r.OptionalBytes(0, 0)) {
    StatusOr<core::calib::MagCalibration> calibration = core::calib::MagCalibration::Import(*text);
    if (!calibration.ok()) {
      return Status(core::StatusCode::kDataLoss,
                    context + ": mag_calibration: " + calibration.status().message());
    }
    d.mag_calibration = std::move(calibration).value();
  }
  d.step_length_m = r.OptionalDouble(0, 1);
  d.step_length_confidence = r.OptionalDouble(0, 2);
  d.updated_unix_ms = r.Int64(0, 3);
  return std::optional<DeviceRecord>(std::move(d));
}

StatusOr<StoredBuilding> ReadBuilding(pg::Connection& c, std::string_view building_id,
                                      bool include_source_geojson) {
  const std::string context = "buildings: load " + Quote(building_id);
  auto data_loss = [&](const std::string& what) {
    return Status(core::StatusCode::kDataLoss, context + ": " + what);
  };
  StoredBuilding stored;
  Building& b = stored.building;
  {
    STORAGE_ASSIGN_OR_RETURN(
        pg::Result r,
        c.Query("SELECT id, name, origin_lat_deg, origin_lon_deg, origin_alt_m, traffic, "
                "imported_unix_ms, CASE WHEN $2 THEN source_geojson ELSE '' END, tenant_id "
                "FROM buildings WHERE id = $1",
                pg::Params().Text(building_id).Bool(include_source_geojson)),
        context);
    if (r.rows() == 0) return core::NotFound(context + ": no such building");
    b.id = r.Text(0, 0);
    b.name = r.Text(0, 1);
    b.origin.lat_deg = r.Double(0, 2);
    b.origin.lon_deg = r.Double(0, 3);
    b.origin.alt_m = r.Double(0, 4);
    if (std::optional<std::string> traffic = r.OptionalText(0, 5)) {
      b.traffic = TrafficFromText(*traffic);
      if (!b.traffic) return data_loss("unknown traffic " + Quote(*traffic));
    }
    stored.imported_unix_ms = r.Int64(0, 6);
    stored.source_geojson = r.Text(0, 7);
    stored.tenant_id = r.Text(0, 8);
  }
  {
    STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                             c.Query("SELECT level_index, name, elevation_m, height_m FROM levels "
                                     "WHERE building_id = $1 ORDER BY ordinal",
                                     pg::Params().Text(building_id)),
                             context + ": levels");
    for (int i = 0; i < r.rows(); ++i) {
      Level& l = b.levels.emplace_back();
      l.index = r.Int(i, 0);
      l.name = r.Text(i, 1);
      l.elevation_m = r.OptionalDouble(i, 2);
      l.height_m = r.OptionalDouble(i, 3);
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                             c.Query("SELECT room_id, number, level_index, polygon, room_use "
                                     "FROM rooms WHERE building_id = $1 ORDER BY ordinal",
                                     pg::Params().Text(building_id)),
                             context + ": rooms");
    for (int i = 0; i < r.rows(); ++i) {
      Room& room = b.rooms.emplace_back();
      room.id = r.Text(i, 0);
      room.number = r.Text(i, 1);
      room.level = r.Int(i, 2);
      STORAGE_ASSIGN_OR_RETURN(room.polygon, tables::DecodePoints(r.Bytes(i, 3)),
                               context + ": room " + Quote(room.id) + " polygon");
      STORAGE_ASSIGN_OR_RETURN(room.use, tables::RoomUseColumn(r.Text(i, 4)),
                               context + ": room " + Quote(room.id));
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(
        pg::Result r,
        c.Query("SELECT door_id, text, level_index, east_m, north_m, corridor_bearing_deg, "
                "side FROM doors WHERE building_id = $1 ORDER BY ordinal",
                pg::Params().Text(building_id)),
        context + ": doors");
    for (int i = 0; i < r.rows(); ++i) {
      Door& d = b.doors.emplace_back();
      d.id = r.Text(i, 0);
      d.text = r.Text(i, 1);
      d.level = r.Int(i, 2);
      d.position.east_m = r.Double(i, 3);
      d.position.north_m = r.Double(i, 4);
      d.corridor_bearing_deg = r.Double(i, 5);
      const std::string side = r.Text(i, 6);
      std::optional<DoorSide> parsed = SideFromText(side);
      if (!parsed) return data_loss("door " + Quote(d.id) + ": unknown side " + Quote(side));
      d.side = *parsed;
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                             c.Query("SELECT corridor_id, level_index, polyline FROM corridors "
                                     "WHERE building_id = $1 ORDER BY ordinal",
                                     pg::Params().Text(building_id)),
                             context + ": corridors");
    for (int i = 0; i < r.rows(); ++i) {
      Corridor& k = b.corridors.emplace_back();
      k.id = r.Text(i, 0);
      k.level = r.Int(i, 1);
      STORAGE_ASSIGN_OR_RETURN(k.polyline, tables::DecodePoints(r.Bytes(i, 2)),
                               context + ": corridor " + Quote(k.id) + " polyline");
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                             c.Query("SELECT level_index, kind, ring FROM floor_plan_rings "
                                     "WHERE building_id = $1 ORDER BY level_index, ordinal",
                                     pg::Params().Text(building_id)),
                             context + ": floor plans");
    for (int i = 0; i < r.rows(); ++i) {
      STORAGE_RETURN_IF_ERROR(
          tables::AddFloorPlanRing(&b, r.Int(i, 0), r.Text(i, 1), r.Bytes(i, 2)), context);
    }
  }
  return stored;
}

StatusOr<std::vector<StoredBuilding>> ReadBuildings(pg::Connection& c,
                                                    bool include_source_geojson) {
  const std::string context = "buildings: load all";
  STORAGE_ASSIGN_OR_RETURN(pg::Result ids, c.Query("SELECT id FROM buildings ORDER BY id"),
                           context);
  std::vector<StoredBuilding> buildings;
  buildings.reserve(static_cast<size_t>(ids.rows()));
  for (int i = 0; i < ids.rows(); ++i) {
    STORAGE_ASSIGN_OR_RETURN(StoredBuilding b,
                             ReadBuilding(c, ids.Text(i, 0), include_source_geojson), context);
    buildings.push_back(std::move(b));
  }
  return buildings;
}

StatusOr<std::vector<BuildingSummary>> ReadBuildingSummaries(pg::Connection& c) {
  const std::string context = "buildings: list";
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("SELECT b.id, b.name, b.origin_lat_deg, b.origin_lon_deg, b.origin_alt_m, "
              "b.imported_unix_ms, "
              "(SELECT count(*) FROM levels WHERE building_id = b.id), "
              "(SELECT count(*) FROM rooms WHERE building_id = b.id), "
              "(SELECT count(*) FROM doors WHERE building_id = b.id), "
              "(SELECT count(*) FROM corridors WHERE building_id = b.id) "
              "FROM buildings AS b ORDER BY b.id"),
      context);
  std::vector<BuildingSummary> summaries(static_cast<size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) {
    BuildingSummary& s = summaries[i];
    s.id = r.Text(i, 0);
    s.name = r.Text(i, 1);
    s.origin = {r.Double(i, 2), r.Double(i, 3), r.Double(i, 4)};
    s.imported_unix_ms = r.Int64(i, 5);
    s.level_count = static_cast<size_t>(r.Int64(i, 6));
    s.room_count = static_cast<size_t>(r.Int64(i, 7));
    s.door_count = static_cast<size_t>(r.Int64(i, 8));
    s.corridor_count = static_cast<size_t>(r.Int64(i, 9));
  }
  return summaries;
}

// ---------------------------------------------------------------------------
// API keys

Status InsertApiKey(pg::Connection& c, const ApiKeyRecord& k) {
  return Run(c,
             "INSERT INTO api_keys (key_id, tenant_id, role, secret_sha256, label, "
             "created_unix_ms) VALUES ($1, $2, $3, $4, $5, $6)",
             pg::Params()
                 .Text(k.key_id)
                 .Text(k.tenant_id)
                 .Text(k.role)
                 .Bytes(k.secret_sha256)
                 .Text(k.label)
                 .Int64(k.created_unix_ms),
             "api_keys: create " + Quote(k.key_id));
}

Status RevokeApiKey(pg::Connection& c, std::string_view key_id, int64_t revoked_unix_ms) {
  const std::string context = "api_keys: revoke " + Quote(key_id);
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("UPDATE api_keys SET revoked_unix_ms = COALESCE(revoked_unix_ms, "
              "$2) WHERE key_id = $1",
              pg::Params().Text(key_id).Int64(revoked_unix_ms)),
      context);
  if (r.affected() == 0) return core::NotFound(context + ": no such key");
  return Status::Ok();
}

Status DeleteSession(pg::Connection& c, std::string_view session_id) {
  const std::string context = "sessions: delete " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(
      pg::Result r,
      c.Query("DELETE FROM sessions WHERE session_id = $1", pg::Params().Text(session_id)),
      context);
  if (r.affected() == 0) return core::NotFound(context + ": no such session");
  return Status::Ok();
}

StatusOr<std::vector<ApiKeyRecord>> ReadApiKeys(pg::Connection& c) {
  const std::string context = "api_keys: list";
  STORAGE_ASSIGN_OR_RETURN(pg::Result r,
                           c.Query("SELECT key_id, tenant_id, role, secret_sha256, label, "
                                   "created_unix_ms, revoked_unix_ms FROM api_keys "
                                   "ORDER BY tenant_id, created_unix_ms, key_id"),
                           context);
  std::vector<ApiKeyRecord> keys;
  for (int i = 0; i < r.rows(); ++i) {
    ApiKeyRecord& k = keys.emplace_back();
    k.key_id = r.Text(i, 0);
    k.tenant_id = r.Text(i, 1);
    k.role = r.Text(i, 2);
    k.secret_sha256 = r.Bytes(i, 3);
    k.label = r.Text(i, 4);
    k.created_unix_ms = r.Int64(i, 5);
    k.revoked_unix_ms = r.OptionalInt64(i, 6);
  }
  return keys;
}

}  // namespace seamnav::storage::pgtables
