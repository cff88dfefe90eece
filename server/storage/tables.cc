#include "server/storage/tables.h"

#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "server/storage/early_return.h"

namespace seamnav::storage::tables {
namespace {

using core::Status;
using core::StatusOr;
using core::map::Building;
using core::map::Corridor;
using core::map::Door;
using core::map::DoorSide;
using core::map::FloorPlan;
using core::map::Level;
using core::map::Point2;
using core::map::Room;
using core::map::Traffic;

std::string Quote(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out += '"';
  out += s;
  out += '"';
  return out;
}

const char* TrafficText(Traffic traffic) {
  return traffic == Traffic::kLeftHand ? "left_hand" : "right_hand";
}

std::optional<Traffic> TrafficFromText(std::string_view text) {
  if (text == "right_hand") return Traffic::kRightHand;
  if (text == "left_hand") return Traffic::kLeftHand;
  return std::nullopt;
}

const char* SideText(DoorSide side) { return side == DoorSide::kLeft ? "left" : "right"; }

std::optional<DoorSide> SideFromText(std::string_view text) {
  if (text == "left") return DoorSide::kLeft;
  if (text == "right") return DoorSide::kRight;
  return std::nullopt;
}

void PutF64(std::string& out, double value) {
  const auto bits = std::bit_cast<uint64_t>(value);
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xffu));
}

double GetF64(const char* p) {
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) {
    bits |= static_cast<uint64_t>(static_cast<unsigned char>(p[i])) << (8 * i);
  }
  return std::bit_cast<double>(bits);
}

int64_t ToInt64(size_t n) { return static_cast<int64_t>(n); }

constexpr char kSessionColumns[] =
    "session_id, device_id, building_id, created_unix_ms, open_request, initial_state, "
    "last_sequence, first_t_ns, last_t_ns, point_count, closed_unix_ms, reprocessed_from, "
    "resume_secret_sha256, tenant_id, owner_key_id, lease_holder, lease_token";

SessionRecord SessionFromRow(const Statement& row) {
  SessionRecord s;
  s.session_id = row.ColumnText(0);
  s.device_id = row.ColumnText(1);
  s.building_id = row.ColumnOptionalText(2);
  s.created_unix_ms = row.ColumnInt64(3);
  s.open_request = row.ColumnBlob(4);
  s.initial_state = row.ColumnBlob(5);
  s.last_sequence = row.ColumnInt64(6);
  s.first_t_ns = row.ColumnOptionalInt64(7);
  s.last_t_ns = row.ColumnOptionalInt64(8);
  s.point_count = row.ColumnInt64(9);
  s.closed_unix_ms = row.ColumnOptionalInt64(10);
  s.reprocessed_from = row.ColumnOptionalText(11);
  s.resume_secret_sha256 = row.ColumnOptionalBlob(12);
  s.tenant_id = row.ColumnText(13);
  s.owner_key_id = row.ColumnOptionalText(14);
  s.lease_holder = row.ColumnOptionalText(15);
  s.lease_token = row.ColumnInt64(16);
  return s;
}

// NOT_FOUND unless the session has a row.
// The session's integer key (raw_batches and track_points name it by that).
StatusOr<int64_t> SessionKey(Database& db, std::string_view session_id,
                             const std::string& context) {
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                           db.Cached("SELECT session_key FROM sessions WHERE session_id = ?1"),
                           context);
  ResetOnExit reset(stmt);
  stmt->BindText(1, session_id);
  STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
  if (!row) return core::NotFound(context + ": no such session");
  return stmt->ColumnInt64(0);
}

// Runs a statement expected to return nothing.
Status Run(Statement* stmt) { return stmt->Run(); }

}  // namespace

// ---------------------------------------------------------------------------
// Validation

Status ValidateNewSession(const SessionRecord& s) {
  const std::string context = "sessions: create " + Quote(s.session_id);
  if (s.session_id.empty()) return core::InvalidArgument("sessions: create: session_id is empty");
  if (s.device_id.empty()) return core::InvalidArgument(context + ": device_id is empty");
  if (s.tenant_id.empty()) return core::InvalidArgument(context + ": tenant_id is empty");
  if (s.last_sequence != 0 || s.point_count != 0 || s.first_t_ns || s.last_t_ns ||
      s.closed_unix_ms) {
    return core::InvalidArgument(context +
                                 ": last_sequence, point_count, first_t_ns, last_t_ns and "
                                 "closed_unix_ms are maintained by the store; leave them unset");
  }
  if (s.reprocessed_from && *s.reprocessed_from == s.session_id) {
    return core::InvalidArgument(context + ": reprocessed_from names the session itself");
  }
  return Status::Ok();
}

Status ValidateBatch(const BatchWrite& b) {
  const std::string context = "raw_batches: append session " + Quote(b.session_id) + " sequence " +
                              std::to_string(b.sequence);
  if (b.session_id.empty())
    return core::InvalidArgument("raw_batches: append: session_id is empty");
  if (b.sequence <= 0) return core::InvalidArgument(context + ": sequence must be > 0");
  if (b.first_t_ns > b.last_t_ns) {
    return core::InvalidArgument(context + ": first_t_ns " + std::to_string(b.first_t_ns) +
                                 " > last_t_ns " + std::to_string(b.last_t_ns));
  }
  for (size_t i = 0; i < b.points.size(); ++i) {
    const TrackPointRow& p = b.points[i];
    // SQLite would store NaN as NULL: refuse instead of changing the value.
    if (p.lat_deg && !(std::isfinite(*p.lat_deg) && std::fabs(*p.lat_deg) <= 90.0)) {
      return core::InvalidArgument(context + ": points[" + std::to_string(i) +
                                   "].lat_deg is not a finite latitude");
    }
    if (p.lon_deg && !(std::isfinite(*p.lon_deg) && std::fabs(*p.lon_deg) <= 180.0)) {
      return core::InvalidArgument(context + ": points[" + std::to_string(i) +
                                   "].lon_deg is not a finite longitude");
    }
  }
  return Status::Ok();
}

Status ValidateDevice(const DeviceRecord& d) {
  const std::string context = "devices: save " + Quote(d.device_id);
  if (d.device_id.empty()) return core::InvalidArgument("devices: save: device_id is empty");
  if (d.mag_calibration) {
    STORAGE_RETURN_IF_ERROR(d.mag_calibration->Validate(), context + ": mag_calibration");
  }
  if (d.step_length_m && !(std::isfinite(*d.step_length_m) && *d.step_length_m > 0.0)) {
    return core::InvalidArgument(context + ": step_length_m must be finite and > 0");
  }
  if (d.step_length_confidence &&
      !(*d.step_length_confidence >= 0.0 && *d.step_length_confidence <= 1.0)) {
    return core::InvalidArgument(context + ": step_length_confidence must be in [0, 1]");
  }
  return Status::Ok();
}

Status ValidateBuilding(const Building& building) {
  core::map::Map map;
  map.buildings.push_back(building);
  return Annotate(core::map::ValidateMap(map), "buildings: save " + Quote(building.id));
}

Status DuplicateBatch(std::string_view session_id, int64_t sequence, int64_t last_sequence) {
  return core::FailedPrecondition(std::string(kDuplicateBatchPrefix) + ": session " +
                                  Quote(session_id) + " sequence " + std::to_string(sequence) +
                                  " <= last_sequence " + std::to_string(last_sequence) +
                                  " (already stored)");
}

bool IsDuplicateBatch(const Status& status) {
  return status.code() == core::StatusCode::kFailedPrecondition &&
         status.message().starts_with(kDuplicateBatchPrefix);
}

Status LeaseLost(std::string_view session_id, int64_t token, int64_t current) {
  return core::FailedPrecondition(std::string(kLeaseLostPrefix) + ": session " + Quote(session_id) +
                                  " lease token " + std::to_string(token) + " is stale (now " +
                                  std::to_string(current) +
                                  ": another replica took the session over)");
}

Status LeaseHeld(std::string_view session_id, std::string_view holder,
                 std::optional<int64_t> expires_in_ms) {
  std::string message = std::string(kLeaseHeldPrefix) + ": session " + Quote(session_id) +
                        " is held by replica " + Quote(holder);
  if (expires_in_ms) {
    message += " (its heartbeat expires in " + std::to_string(*expires_in_ms) + " ms)";
  }
  return core::FailedPrecondition(message);
}

bool IsLeaseLost(const Status& status) {
  return status.code() == core::StatusCode::kFailedPrecondition &&
         status.message().starts_with(kLeaseLostPrefix);
}

bool IsLeaseHeld(const Status& status) {
  return status.code() == core::StatusCode::kFailedPrecondition &&
         status.message().starts_with(kLeaseHeldPrefix);
}

Status ValidateReplica(const ReplicaRecord& r) {
  if (r.replica_id.empty())
    return core::InvalidArgument("replicas: heartbeat: replica_id is empty");
  if (r.expires_unix_ms < r.heartbeat_unix_ms) {
    return core::InvalidArgument("replicas: heartbeat " + Quote(r.replica_id) +
                                 ": expires_unix_ms is before heartbeat_unix_ms");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Writes

Status InsertSession(Database& db, const SessionRecord& s) {
  const std::string context = "sessions: create " + Quote(s.session_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("INSERT INTO sessions (session_id, device_id, building_id, created_unix_ms, "
                "open_request, initial_state, reprocessed_from, resume_secret_sha256, "
                "tenant_id, owner_key_id, lease_holder, lease_token, session_key) "
                "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, "
                "(SELECT COALESCE(MAX(k), 0) + 1 FROM (SELECT MAX(session_key) AS k FROM "
                "sessions UNION ALL SELECT MAX(session_key) FROM raw_batches UNION ALL "
                "SELECT MAX(session_key) FROM track_points)))"),
      context);
  stmt->BindText(1, s.session_id);
  stmt->BindText(2, s.device_id);
  stmt->BindOptionalText(3, s.building_id);
  stmt->BindInt64(4, s.created_unix_ms);
  stmt->BindBlob(5, s.open_request);
  stmt->BindBlob(6, s.initial_state);
  stmt->BindOptionalText(7, s.reprocessed_from);
  stmt->BindOptionalBlob(8, s.resume_secret_sha256);
  stmt->BindText(9, s.tenant_id);
  stmt->BindOptionalText(10, s.owner_key_id);
  stmt->BindOptionalText(11, s.lease_holder);
  stmt->BindInt64(12, s.lease_holder ? 1 : 0);
  return Annotate(Run(stmt), context);
}

Status CloseSession(Database& db, std::string_view session_id, int64_t closed_unix_ms) {
  const std::string context = "sessions: close " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("UPDATE sessions SET closed_unix_ms = COALESCE(closed_unix_ms, ?2) "
                "WHERE session_id = ?1"),
      context);
  stmt->BindText(1, session_id);
  stmt->BindInt64(2, closed_unix_ms);
  STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  if (db.Changes() == 0) return core::NotFound(context + ": no such session");
  return Status::Ok();
}

Status AppendBatch(Database& db, const BatchWrite& b) {
  const std::string context = "raw_batches: append session " + Quote(b.session_id) + " sequence " +
                              std::to_string(b.sequence);
  int64_t last_sequence = 0;
  int64_t point_count = 0;
  int64_t key = 0;
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("SELECT last_sequence, point_count, closed_unix_ms, lease_token, session_key "
                  "FROM sessions WHERE session_id = ?1"),
        context);
    ResetOnExit reset(stmt);
    stmt->BindText(1, b.session_id);
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) return core::NotFound(context + ": no such session");
    last_sequence = stmt->ColumnInt64(0);
    point_count = stmt->ColumnInt64(1);
    if (!stmt->ColumnIsNull(2)) {
      return core::FailedPrecondition(context + ": session was closed at unix ms " +
                                      std::to_string(stmt->ColumnInt64(2)));
    }
    const int64_t token = stmt->ColumnInt64(3);
    if (b.lease_token != 0 && token != b.lease_token) {
      return LeaseLost(b.session_id, b.lease_token, token);
    }
    key = stmt->ColumnInt64(4);
  }
  if (b.sequence <= last_sequence) return DuplicateBatch(b.session_id, b.sequence, last_sequence);
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO raw_batches (session_key, sequence, received_unix_ms, payload) "
                  "VALUES (?1, ?2, ?3, ?4)"),
        context);
    stmt->BindInt64(1, key);
    stmt->BindInt64(2, b.sequence);
    stmt->BindInt64(3, b.received_unix_ms);
    stmt->BindBlob(4, b.payload);
    STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  }
  if (!b.points.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO track_points (session_key, seq, batch_sequence, t_ns, lat_deg, "
                  "lon_deg, floor, mode, payload) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)"),
        context);
    for (size_t i = 0; i < b.points.size(); ++i) {
      const TrackPointRow& p = b.points[i];
      stmt->BindInt64(1, key);
      stmt->BindInt64(2, point_count + ToInt64(i));
      stmt->BindInt64(3, b.sequence);
      stmt->BindInt64(4, p.t_ns);
      stmt->BindOptionalDouble(5, p.lat_deg);
      stmt->BindOptionalDouble(6, p.lon_deg);
      stmt->BindOptionalInt64(7, p.floor ? std::optional<int64_t>(*p.floor) : std::nullopt);
      stmt->BindInt64(8, p.mode);
      stmt->BindBlob(9, p.payload);
      STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": track_points[" + std::to_string(i) + "]");
    }
  }
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("UPDATE sessions SET last_sequence = ?2, point_count = ?3, "
                "first_t_ns = COALESCE(first_t_ns, ?4), last_t_ns = ?5 WHERE session_id = ?1"),
      context);
  stmt->BindText(1, b.session_id);
  stmt->BindInt64(2, b.sequence);
  stmt->BindInt64(3, point_count + ToInt64(b.points.size()));
  stmt->BindInt64(4, b.first_t_ns);
  stmt->BindInt64(5, b.last_t_ns);
  return Annotate(Run(stmt), context + ": sessions");
}

Status UpsertReplica(Database& db, const ReplicaRecord& r) {
  const std::string context = "replicas: heartbeat " + Quote(r.replica_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("INSERT INTO replicas (replica_id, host, started_unix_ms, heartbeat_unix_ms, "
                "expires_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (replica_id) DO UPDATE "
                "SET heartbeat_unix_ms = excluded.heartbeat_unix_ms, "
                "expires_unix_ms = excluded.expires_unix_ms"),
      context);
  stmt->BindText(1, r.replica_id);
  stmt->BindText(2, r.host);
  stmt->BindInt64(3, r.started_unix_ms);
  stmt->BindInt64(4, r.heartbeat_unix_ms);
  stmt->BindInt64(5, r.expires_unix_ms);
  STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  // Replicas gone for a day are forgotten (their leases were void long ago).
  STORAGE_ASSIGN_OR_RETURN(Statement * prune,
                           db.Cached("DELETE FROM replicas WHERE expires_unix_ms < ?1"), context);
  prune->BindInt64(1, r.heartbeat_unix_ms - kForgetReplicaAfterMs);
  return Annotate(Run(prune), context + ": prune");
}

StatusOr<LeaseGrant> AcquireLease(Database& db, std::string_view session_id,
                                  std::string_view replica_id, int64_t now_unix_ms) {
  const std::string context = "sessions: lease " + Quote(session_id) + " for " + Quote(replica_id);
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("UPDATE sessions SET lease_holder = ?2, lease_token = lease_token + 1 "
                  "WHERE session_id = ?1 AND (lease_holder IS NULL OR lease_holder = ?2 OR "
                  "NOT EXISTS (SELECT 1 FROM replicas WHERE replica_id = sessions.lease_holder "
                  "AND expires_unix_ms > ?3)) RETURNING lease_token, last_sequence"),
        context);
    ResetOnExit reset(stmt);
    stmt->BindText(1, session_id);
    stmt->BindText(2, replica_id);
    stmt->BindInt64(3, now_unix_ms);
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (row) {
      LeaseGrant grant{stmt->ColumnInt64(0), stmt->ColumnInt64(1)};
      STORAGE_ASSIGN_OR_RETURN(bool more, stmt->Step(), context);
      (void)more;
      return grant;
    }
  }
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT s.lease_holder, r.expires_unix_ms FROM sessions s LEFT JOIN replicas r "
                "ON r.replica_id = s.lease_holder WHERE s.session_id = ?1"),
      context);
  ResetOnExit reset(stmt);
  stmt->BindText(1, session_id);
  STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
  if (!row) return core::NotFound(context + ": no such session");
  std::optional<int64_t> expires_in;
  if (!stmt->ColumnIsNull(1)) expires_in = stmt->ColumnInt64(1) - now_unix_ms;
  return LeaseHeld(session_id, stmt->ColumnOptionalText(0).value_or(""), expires_in);
}

Status ReleaseLease(Database& db, std::string_view session_id, std::string_view replica_id,
                    int64_t token) {
  const std::string context = "sessions: release lease " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("UPDATE sessions SET lease_holder = NULL WHERE session_id = ?1 AND "
                "lease_holder = ?2 AND lease_token = ?3"),
      context);
  stmt->BindText(1, session_id);
  stmt->BindText(2, replica_id);
  stmt->BindInt64(3, token);
  return Annotate(Run(stmt), context);
}

Status RemoveReplica(Database& db, std::string_view replica_id) {
  const std::string context = "replicas: remove " + Quote(replica_id);
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("UPDATE sessions SET lease_holder = NULL WHERE lease_holder = ?1"), context);
    stmt->BindText(1, replica_id);
    STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": sessions");
  }
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                           db.Cached("DELETE FROM replicas WHERE replica_id = ?1"), context);
  stmt->BindText(1, replica_id);
  return Annotate(Run(stmt), context);
}

Status UpsertSnapshot(Database& db, std::string_view session_id, int64_t sequence,
                      int64_t lease_token, std::string_view state, int64_t created_unix_ms) {
  const std::string context =
      "session_snapshots: save " + Quote(session_id) + " at batch " + std::to_string(sequence);
  int64_t token = 0;
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("SELECT last_sequence, lease_token FROM sessions WHERE session_id = ?1"),
        context);
    ResetOnExit reset(stmt);
    stmt->BindText(1, session_id);
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) return core::NotFound(context + ": no such session");
    if (stmt->ColumnInt64(0) < sequence) {
      return core::FailedPrecondition(context + ": the session's last_sequence is " +
                                      std::to_string(stmt->ColumnInt64(0)));
    }
    token = stmt->ColumnInt64(1);
  }
  if (lease_token != 0 && token != lease_token) return LeaseLost(session_id, lease_token, token);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("INSERT INTO session_snapshots (session_id, sequence, lease_token, state, "
                "created_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5) ON CONFLICT (session_id) DO UPDATE "
                "SET sequence = excluded.sequence, lease_token = excluded.lease_token, "
                "state = excluded.state, created_unix_ms = excluded.created_unix_ms "
                "WHERE excluded.sequence > session_snapshots.sequence"),
      context);
  stmt->BindText(1, session_id);
  stmt->BindInt64(2, sequence);
  stmt->BindInt64(3, token);
  stmt->BindBlob(4, state);
  stmt->BindInt64(5, created_unix_ms);
  return Annotate(Run(stmt), context);
}

Status UpsertDevice(Database& db, const DeviceRecord& d) {
  const std::string context = "devices: save " + Quote(d.device_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("INSERT INTO devices (device_id, mag_calibration, step_length_m, "
                "step_length_confidence, updated_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5) "
                "ON CONFLICT (device_id) DO UPDATE SET "
                "mag_calibration = excluded.mag_calibration, "
                "step_length_m = excluded.step_length_m, "
                "step_length_confidence = excluded.step_length_confidence, "
                "updated_unix_ms = excluded.updated_unix_ms"),
      context);
  std::optional<std::string> calibration;
  if (d.mag_calibration) calibration = d.mag_calibration->Export();
  stmt->BindText(1, d.device_id);
  stmt->BindOptionalBlob(2, calibration);
  stmt->BindOptionalDouble(3, d.step_length_m);
  stmt->BindOptionalDouble(4, d.step_length_confidence);
  stmt->BindInt64(5, d.updated_unix_ms);
  return Annotate(Run(stmt), context);
}

Status ReplaceBuilding(Database& db, const Building& b, std::string_view source_geojson,
                       std::string_view tenant_id, int64_t imported_unix_ms) {
  const std::string context = "buildings: save " + Quote(b.id);
  {
    STORAGE_ASSIGN_OR_RETURN(Statement * stmt, db.Cached("DELETE FROM buildings WHERE id = ?1"),
                             context);
    stmt->BindText(1, b.id);
    STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": delete old");
  }
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO buildings (id, name, origin_lat_deg, origin_lon_deg, "
                  "origin_alt_m, traffic, imported_unix_ms, source_geojson, tenant_id) "
                  "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)"),
        context);
    stmt->BindText(1, b.id);
    stmt->BindText(2, b.name);
    stmt->BindDouble(3, b.origin.lat_deg);
    stmt->BindDouble(4, b.origin.lon_deg);
    stmt->BindDouble(5, b.origin.alt_m);
    if (b.traffic) {
      stmt->BindText(6, TrafficText(*b.traffic));
    } else {
      stmt->BindNull(6);
    }
    stmt->BindInt64(7, imported_unix_ms);
    stmt->BindText(8, source_geojson);
    stmt->BindText(9, tenant_id);
    STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  }
  if (!b.levels.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO levels (building_id, ordinal, level_index, name, elevation_m, "
                  "height_m) VALUES (?1, ?2, ?3, ?4, ?5, ?6)"),
        context);
    for (size_t i = 0; i < b.levels.size(); ++i) {
      const Level& l = b.levels[i];
      stmt->BindText(1, b.id);
      stmt->BindInt64(2, ToInt64(i));
      stmt->BindInt64(3, l.index);
      stmt->BindText(4, l.name);
      stmt->BindOptionalDouble(5, l.elevation_m);
      stmt->BindOptionalDouble(6, l.height_m);
      STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": levels[" + std::to_string(i) + "]");
    }
  }
  if (!b.rooms.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO rooms (building_id, ordinal, room_id, number, level_index, "
                  "polygon, room_use) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)"),
        context);
    for (size_t i = 0; i < b.rooms.size(); ++i) {
      const Room& r = b.rooms[i];
      const std::string polygon = EncodePoints(r.polygon);
      stmt->BindText(1, b.id);
      stmt->BindInt64(2, ToInt64(i));
      stmt->BindText(3, r.id);
      stmt->BindText(4, r.number);
      stmt->BindInt64(5, r.level);
      stmt->BindBlob(6, polygon);
      stmt->BindText(7, core::map::RoomUseName(r.use));
      STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": rooms[" + std::to_string(i) + "]");
    }
  }
  if (!b.doors.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO doors (building_id, ordinal, door_id, text, level_index, east_m, "
                  "north_m, corridor_bearing_deg, side) "
                  "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)"),
        context);
    for (size_t i = 0; i < b.doors.size(); ++i) {
      const Door& d = b.doors[i];
      stmt->BindText(1, b.id);
      stmt->BindInt64(2, ToInt64(i));
      stmt->BindText(3, d.id);
      stmt->BindText(4, d.text);
      stmt->BindInt64(5, d.level);
      stmt->BindDouble(6, d.position.east_m);
      stmt->BindDouble(7, d.position.north_m);
      stmt->BindDouble(8, d.corridor_bearing_deg);
      stmt->BindText(9, SideText(d.side));
      STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": doors[" + std::to_string(i) + "]");
    }
  }
  if (!b.corridors.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO corridors (building_id, ordinal, corridor_id, level_index, "
                  "polyline) VALUES (?1, ?2, ?3, ?4, ?5)"),
        context);
    for (size_t i = 0; i < b.corridors.size(); ++i) {
      const Corridor& c = b.corridors[i];
      const std::string polyline = EncodePoints(c.polyline);
      stmt->BindText(1, b.id);
      stmt->BindInt64(2, ToInt64(i));
      stmt->BindText(3, c.id);
      stmt->BindInt64(4, c.level);
      stmt->BindBlob(5, polyline);
      STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": corridors[" + std::to_string(i) + "]");
    }
  }
  if (!b.floor_plans.empty()) {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("INSERT INTO floor_plan_rings (building_id, level_index, ordinal, kind, ring) "
                  "VALUES (?1, ?2, ?3, ?4, ?5)"),
        context);
    for (const FloorPlan& plan : b.floor_plans) {
      int64_t ordinal = 0;
      for (const auto* rings : {&plan.outlines, &plan.obstacles}) {
        const char* kind = rings == &plan.outlines ? "outline" : "obstacle";
        for (const auto& ring : *rings) {
          const std::string bytes = EncodePoints(ring);
          stmt->BindText(1, b.id);
          stmt->BindInt64(2, plan.level);
          stmt->BindInt64(3, ordinal++);
          stmt->BindText(4, kind);
          stmt->BindBlob(5, bytes);
          STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": floor plan of level " +
                                                 std::to_string(plan.level) + ", ring " +
                                                 std::to_string(ordinal - 1));
        }
      }
      if (plan.raster) {
        const std::string bytes = core::map::EncodeRaster(*plan.raster);
        stmt->BindText(1, b.id);
        stmt->BindInt64(2, plan.level);
        stmt->BindInt64(3, ordinal++);
        stmt->BindText(4, "raster");
        stmt->BindBlob(5, bytes);
        STORAGE_RETURN_IF_ERROR(Run(stmt), context + ": floor plan of level " +
                                               std::to_string(plan.level) + ", raster");
      }
    }
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// Reads

StatusOr<std::optional<SnapshotRow>> ReadSnapshot(Database& db, std::string_view session_id) {
  const std::string context = "session_snapshots: read " + Quote(session_id);
  STORAGE_RETURN_IF_ERROR(SessionKey(db, session_id, context).status(), "");
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT sequence, lease_token, state, created_unix_ms FROM session_snapshots "
                "WHERE session_id = ?1"),
      context);
  ResetOnExit reset(stmt);
  stmt->BindText(1, session_id);
  STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
  if (!row) return std::optional<SnapshotRow>();
  SnapshotRow snapshot;
  snapshot.sequence = stmt->ColumnInt64(0);
  snapshot.lease_token = stmt->ColumnInt64(1);
  snapshot.state = stmt->ColumnBlob(2);
  snapshot.created_unix_ms = stmt->ColumnInt64(3);
  return std::optional<SnapshotRow>(std::move(snapshot));
}

StatusOr<std::vector<ReplicaRecord>> ReadReplicas(Database& db) {
  const std::string context = "replicas: list";
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT replica_id, host, started_unix_ms, heartbeat_unix_ms, expires_unix_ms "
                "FROM replicas ORDER BY replica_id"),
      context);
  ResetOnExit reset(stmt);
  std::vector<ReplicaRecord> replicas;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    replicas.push_back({stmt->ColumnText(0), stmt->ColumnText(1), stmt->ColumnInt64(2),
                        stmt->ColumnInt64(3), stmt->ColumnInt64(4)});
  }
  return replicas;
}

StatusOr<std::vector<StorageUsage>> ReadStorageUsage(Database& db) {
  static constexpr char kStorageUsageSql[] =
      "SELECT s.tenant_id, s.owner_key_id, "
      "CAST(COALESCE(SUM((SELECT COALESCE(SUM(LENGTH(b.payload)), 0) FROM raw_batches b "
      "WHERE b.session_key = s.session_key) + "
      "(SELECT COALESCE(SUM(LENGTH(p.payload)), 0) FROM track_points p "
      "WHERE p.session_key = s.session_key)), 0) AS BIGINT) "
      "FROM sessions s GROUP BY s.tenant_id, s.owner_key_id";
  const std::string context = "sessions: storage usage";
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt, db.Cached(kStorageUsageSql), context);
  ResetOnExit reset(stmt);
  std::vector<StorageUsage> usage;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    usage.push_back({stmt->ColumnText(0), stmt->ColumnOptionalText(1), stmt->ColumnInt64(2)});
  }
  return usage;
}

StatusOr<SessionRecord> ReadSession(Database& db, std::string_view session_id) {
  const std::string context = "sessions: load " + Quote(session_id);
  static const std::string kSql =
      std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE session_id = ?1";
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt, db.Cached(kSql), context);
  ResetOnExit reset(stmt);
  stmt->BindText(1, session_id);
  STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
  if (!row) return core::NotFound(context + ": no such session");
  return SessionFromRow(*stmt);
}

StatusOr<std::vector<SessionRecord>> ReadSessions(Database& db, const SessionFilter& filter) {
  const std::string context = "sessions: list";
  static const std::string kByDevice =
      std::string("SELECT ") + kSessionColumns +
      " FROM sessions WHERE device_id = ?1 AND created_unix_ms >= ?2 AND created_unix_ms < ?3 "
      "AND (?5 IS NULL OR tenant_id = ?5) AND (?6 IS NULL OR owner_key_id = ?6) "
      "ORDER BY created_unix_ms DESC, session_id DESC LIMIT ?4";
  static const std::string kAll =
      std::string("SELECT ") + kSessionColumns +
      " FROM sessions WHERE created_unix_ms >= ?2 AND created_unix_ms < ?3 "
      "AND (?5 IS NULL OR tenant_id = ?5) AND (?6 IS NULL OR owner_key_id = ?6) "
      "ORDER BY created_unix_ms DESC, session_id DESC LIMIT ?4";
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt, db.Cached(filter.device_id ? kByDevice : kAll),
                           context);
  ResetOnExit reset(stmt);
  if (filter.device_id) stmt->BindText(1, *filter.device_id);
  stmt->BindInt64(2, filter.created_from_unix_ms.value_or(std::numeric_limits<int64_t>::min()));
  stmt->BindInt64(3, filter.created_to_unix_ms.value_or(std::numeric_limits<int64_t>::max()));
  stmt->BindInt64(4, filter.limit == 0 ? -1 : ToInt64(filter.limit));
  stmt->BindOptionalText(5, filter.tenant_id);
  stmt->BindOptionalText(6, filter.owner_key_id);
  std::vector<SessionRecord> sessions;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    sessions.push_back(SessionFromRow(*stmt));
  }
  return sessions;
}

StatusOr<std::vector<BatchRow>> ReadBatches(Database& db, std::string_view session_id,
                                            int64_t after_sequence, size_t limit) {
  const std::string context = "raw_batches: load session " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(int64_t key, SessionKey(db, session_id, context), "");
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT sequence, received_unix_ms, payload FROM raw_batches "
                "WHERE session_key = ?1 AND sequence > ?2 ORDER BY sequence LIMIT ?3"),
      context);
  ResetOnExit reset(stmt);
  stmt->BindInt64(1, key);
  stmt->BindInt64(2, after_sequence);
  stmt->BindInt64(3, limit == 0 ? -1 : ToInt64(limit));
  std::vector<BatchRow> batches;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    BatchRow& batch = batches.emplace_back();
    batch.sequence = stmt->ColumnInt64(0);
    batch.received_unix_ms = stmt->ColumnInt64(1);
    batch.payload = stmt->ColumnBlob(2);
  }
  return batches;
}

StatusOr<std::vector<TrackPointRow>> ReadTrack(Database& db, std::string_view session_id,
                                               std::optional<int64_t> t_from_ns,
                                               std::optional<int64_t> t_to_ns) {
  const std::string context = "track_points: load session " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(int64_t key, SessionKey(db, session_id, context), "");
  const bool windowed = t_from_ns.has_value() || t_to_ns.has_value();
  // Without a window the primary key (session_key, seq) gives the order for free.
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached(windowed ? "SELECT seq, batch_sequence, t_ns, lat_deg, lon_deg, floor, mode, "
                           "payload FROM track_points WHERE session_key = ?1 AND t_ns >= ?2 "
                           "AND t_ns < ?3 ORDER BY seq"
                         : "SELECT seq, batch_sequence, t_ns, lat_deg, lon_deg, floor, mode, "
                           "payload FROM track_points WHERE session_key = ?1 ORDER BY seq"),
      context);
  ResetOnExit reset(stmt);
  stmt->BindInt64(1, key);
  if (windowed) {
    stmt->BindInt64(2, t_from_ns.value_or(std::numeric_limits<int64_t>::min()));
    stmt->BindInt64(3, t_to_ns.value_or(std::numeric_limits<int64_t>::max()));
  }
  std::vector<TrackPointRow> points;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    TrackPointRow& p = points.emplace_back();
    p.seq = stmt->ColumnInt64(0);
    p.batch_sequence = stmt->ColumnInt64(1);
    p.t_ns = stmt->ColumnInt64(2);
    p.lat_deg = stmt->ColumnOptionalDouble(3);
    p.lon_deg = stmt->ColumnOptionalDouble(4);
    p.floor = stmt->ColumnOptionalInt(5);
    p.mode = stmt->ColumnInt(6);
    p.payload = stmt->ColumnBlob(7);
  }
  return points;
}

StatusOr<std::optional<DeviceRecord>> ReadDevice(Database& db, std::string_view device_id) {
  const std::string context = "devices: load " + Quote(device_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT mag_calibration, step_length_m, step_length_confidence, "
                "updated_unix_ms FROM devices WHERE device_id = ?1"),
      context);
  ResetOnExit reset(stmt);
  stmt->BindText(1, device_id);
  STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
  if (!row) return std::optional<DeviceRecord>();
  DeviceRecord d;
  d.device_id = std::string(device_id);
  if (std::optional<std::string> text = stmt->ColumnOptionalBlob(0)) {
    StatusOr<core::calib::MagCalibration> calibration = core::calib::MagCalibration::Import(*text);
    if (!calibration.ok()) {
      return Status(core::StatusCode::kDataLoss,
                    context + ": mag_calibration: " + calibration.status().message());
    }
    d.mag_calibration = std::move(calibration).value();
  }
  d.step_length_m = stmt->ColumnOptionalDouble(1);
  d.step_length_confidence = stmt->ColumnOptionalDouble(2);
  d.updated_unix_ms = stmt->ColumnInt64(3);
  return std::optional<DeviceRecord>(std::move(d));
}

StatusOr<StoredBuilding> ReadBuilding(Database& db, std::string_view building_id,
                                      bool include_source_geojson) {
  const std::string context = "buildings: load " + Quote(building_id);
  auto data_loss = [&](const std::string& what) {
    return Status(core::StatusCode::kDataLoss, context + ": " + what);
  };
  StoredBuilding stored;
  Building& b = stored.building;
  {
    // The CASE keeps SQLite from reading a large source it is not asked for.
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("SELECT id, name, origin_lat_deg, origin_lon_deg, origin_alt_m, traffic, "
                  "imported_unix_ms, CASE WHEN ?2 THEN source_geojson ELSE '' END, tenant_id "
                  "FROM buildings WHERE id = ?1"),
        context);
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    stmt->BindInt64(2, include_source_geojson ? 1 : 0);
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) return core::NotFound(context + ": no such building");
    b.id = stmt->ColumnText(0);
    b.name = stmt->ColumnText(1);
    b.origin.lat_deg = stmt->ColumnDouble(2);
    b.origin.lon_deg = stmt->ColumnDouble(3);
    b.origin.alt_m = stmt->ColumnDouble(4);
    if (std::optional<std::string> traffic = stmt->ColumnOptionalText(5)) {
      b.traffic = TrafficFromText(*traffic);
      if (!b.traffic) return data_loss("unknown traffic " + Quote(*traffic));
    }
    stored.imported_unix_ms = stmt->ColumnInt64(6);
    stored.source_geojson = stmt->ColumnText(7);
    stored.tenant_id = stmt->ColumnText(8);
  }
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("SELECT level_index, name, elevation_m, height_m FROM levels "
                  "WHERE building_id = ?1 ORDER BY ordinal"),
        context + ": levels");
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context + ": levels");
      if (!row) break;
      Level& l = b.levels.emplace_back();
      l.index = stmt->ColumnInt(0);
      l.name = stmt->ColumnText(1);
      l.elevation_m = stmt->ColumnOptionalDouble(2);
      l.height_m = stmt->ColumnOptionalDouble(3);
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                             db.Cached("SELECT room_id, number, level_index, polygon, room_use "
                                       "FROM rooms WHERE building_id = ?1 ORDER BY ordinal"),
                             context + ": rooms");
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context + ": rooms");
      if (!row) break;
      Room& r = b.rooms.emplace_back();
      r.id = stmt->ColumnText(0);
      r.number = stmt->ColumnText(1);
      r.level = stmt->ColumnInt(2);
      STORAGE_ASSIGN_OR_RETURN(r.polygon, DecodePoints(stmt->ColumnBlob(3)),
                               context + ": room " + Quote(r.id) + " polygon");
      STORAGE_ASSIGN_OR_RETURN(r.use, RoomUseColumn(stmt->ColumnText(4)),
                               context + ": room " + Quote(r.id));
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(
        Statement * stmt,
        db.Cached("SELECT door_id, text, level_index, east_m, north_m, corridor_bearing_deg, "
                  "side FROM doors WHERE building_id = ?1 ORDER BY ordinal"),
        context + ": doors");
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context + ": doors");
      if (!row) break;
      Door& d = b.doors.emplace_back();
      d.id = stmt->ColumnText(0);
      d.text = stmt->ColumnText(1);
      d.level = stmt->ColumnInt(2);
      d.position.east_m = stmt->ColumnDouble(3);
      d.position.north_m = stmt->ColumnDouble(4);
      d.corridor_bearing_deg = stmt->ColumnDouble(5);
      const std::string side = stmt->ColumnText(6);
      std::optional<DoorSide> parsed = SideFromText(side);
      if (!parsed) return data_loss("door " + Quote(d.id) + ": unknown side " + Quote(side));
      d.side = *parsed;
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                             db.Cached("SELECT corridor_id, level_index, polyline FROM corridors "
                                       "WHERE building_id = ?1 ORDER BY ordinal"),
                             context + ": corridors");
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context + ": corridors");
      if (!row) break;
      Corridor& c = b.corridors.emplace_back();
      c.id = stmt->ColumnText(0);
      c.level = stmt->ColumnInt(1);
      STORAGE_ASSIGN_OR_RETURN(c.polyline, DecodePoints(stmt->ColumnBlob(2)),
                               context + ": corridor " + Quote(c.id) + " polyline");
    }
  }
  {
    STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                             db.Cached("SELECT level_index, kind, ring FROM floor_plan_rings "
                                       "WHERE building_id = ?1 ORDER BY level_index, ordinal"),
                             context + ": floor plans");
    ResetOnExit reset(stmt);
    stmt->BindText(1, building_id);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context + ": floor plans");
      if (!row) break;
      STORAGE_RETURN_IF_ERROR(
          AddFloorPlanRing(&b, stmt->ColumnInt(0), stmt->ColumnText(1), stmt->ColumnBlob(2)),
          context);
    }
  }
  return stored;
}

StatusOr<std::vector<StoredBuilding>> ReadBuildings(Database& db, bool include_source_geojson) {
  const std::string context = "buildings: load all";
  std::vector<std::string> ids;
  {
    STORAGE_ASSIGN_OR_RETURN(Statement * stmt, db.Cached("SELECT id FROM buildings ORDER BY id"),
                             context);
    ResetOnExit reset(stmt);
    while (true) {
      STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
      if (!row) break;
      ids.push_back(stmt->ColumnText(0));
    }
  }
  std::vector<StoredBuilding> buildings;
  buildings.reserve(ids.size());
  for (const std::string& id : ids) {
    STORAGE_ASSIGN_OR_RETURN(StoredBuilding b, ReadBuilding(db, id, include_source_geojson),
                             context);
    buildings.push_back(std::move(b));
  }
  return buildings;
}

StatusOr<std::vector<BuildingSummary>> ReadBuildingSummaries(Database& db) {
  const std::string context = "buildings: list";
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT b.id, b.name, b.origin_lat_deg, b.origin_lon_deg, b.origin_alt_m, "
                "b.imported_unix_ms, "
                "(SELECT count(*) FROM levels WHERE building_id = b.id), "
                "(SELECT count(*) FROM rooms WHERE building_id = b.id), "
                "(SELECT count(*) FROM doors WHERE building_id = b.id), "
                "(SELECT count(*) FROM corridors WHERE building_id = b.id) "
                "FROM buildings AS b ORDER BY b.id"),
      context);
  ResetOnExit reset(stmt);
  std::vector<BuildingSummary> summaries;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    BuildingSummary& s = summaries.emplace_back();
    s.id = stmt->ColumnText(0);
    s.name = stmt->ColumnText(1);
    s.origin = {stmt->ColumnDouble(2), stmt->ColumnDouble(3), stmt->ColumnDouble(4)};
    s.imported_unix_ms = stmt->ColumnInt64(5);
    s.level_count = static_cast<size_t>(stmt->ColumnInt64(6));
    s.room_count = static_cast<size_t>(stmt->ColumnInt64(7));
    s.door_count = static_cast<size_t>(stmt->ColumnInt64(8));
    s.corridor_count = static_cast<size_t>(stmt->ColumnInt64(9));
  }
  return summaries;
}

// ---------------------------------------------------------------------------
// API keys

Status ValidateApiKey(const ApiKeyRecord& k) {
  const std::string context = "api_keys: create " + Quote(k.key_id);
  if (k.key_id.empty()) return core::InvalidArgument("api_keys: create: key_id is empty");
  if (k.tenant_id.empty()) return core::InvalidArgument(context + ": tenant_id is empty");
  if (k.role != "device" && k.role != "viewer" && k.role != "admin") {
    return core::InvalidArgument(context + ": role must be device, viewer or admin, got " +
                                 Quote(k.role));
  }
  if (k.secret_sha256.size() != 32) {
    return core::InvalidArgument(context + ": secret_sha256 must be 32 bytes, got " +
                                 std::to_string(k.secret_sha256.size()));
  }
  if (k.revoked_unix_ms) return core::InvalidArgument(context + ": a new key is not revoked");
  return Status::Ok();
}

Status InsertApiKey(Database& db, const ApiKeyRecord& k) {
  const std::string context = "api_keys: create " + Quote(k.key_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("INSERT INTO api_keys (key_id, tenant_id, role, secret_sha256, label, "
                "created_unix_ms) VALUES (?1, ?2, ?3, ?4, ?5, ?6)"),
      context);
  stmt->BindText(1, k.key_id);
  stmt->BindText(2, k.tenant_id);
  stmt->BindText(3, k.role);
  stmt->BindBlob(4, k.secret_sha256);
  stmt->BindText(5, k.label);
  stmt->BindInt64(6, k.created_unix_ms);
  return Annotate(Run(stmt), context);
}

Status RevokeApiKey(Database& db, std::string_view key_id, int64_t revoked_unix_ms) {
  const std::string context = "api_keys: revoke " + Quote(key_id);
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("UPDATE api_keys SET revoked_unix_ms = COALESCE(revoked_unix_ms, ?2) "
                "WHERE key_id = ?1"),
      context);
  stmt->BindText(1, key_id);
  stmt->BindInt64(2, revoked_unix_ms);
  STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  if (db.Changes() == 0) return core::NotFound(context + ": no such key");
  return Status::Ok();
}

Status DeleteSession(Database& db, std::string_view session_id) {
  const std::string context = "sessions: delete " + Quote(session_id);
  STORAGE_ASSIGN_OR_RETURN(Statement * stmt,
                           db.Cached("DELETE FROM sessions WHERE session_id = ?1"), context);
  stmt->BindText(1, session_id);
  STORAGE_RETURN_IF_ERROR(Run(stmt), context);
  if (db.Changes() == 0) return core::NotFound(context + ": no such session");
  // The freed pages go back to the file system (auto_vacuum=INCREMENTAL,
  // set when the database was made; without it this does nothing and the
  // pages are reused by later writes).
  STORAGE_RETURN_IF_ERROR(db.Exec("PRAGMA incremental_vacuum"), context + ": reclaim space");
  return Status::Ok();
}

StatusOr<std::vector<ApiKeyRecord>> ReadApiKeys(Database& db) {
  const std::string context = "api_keys: list";
  STORAGE_ASSIGN_OR_RETURN(
      Statement * stmt,
      db.Cached("SELECT key_id, tenant_id, role, secret_sha256, label, created_unix_ms, "
                "revoked_unix_ms FROM api_keys ORDER BY tenant_id, created_unix_ms, key_id"),
      context);
  ResetOnExit reset(stmt);
  std::vector<ApiKeyRecord> keys;
  while (true) {
    STORAGE_ASSIGN_OR_RETURN(bool row, stmt->Step(), context);
    if (!row) break;
    ApiKeyRecord& k = keys.emplace_back();
    k.key_id = stmt->ColumnText(0);
    k.tenant_id = stmt->ColumnText(1);
    k.role = stmt->ColumnText(2);
    k.secret_sha256 = stmt->ColumnBlob(3);
    k.label = stmt->ColumnText(4);
    k.created_unix_ms = stmt->ColumnInt64(5);
    k.revoked_unix_ms = stmt->ColumnOptionalInt64(6);
  }
  return keys;
}

// ---------------------------------------------------------------------------
// Point blobs

std::string EncodePoints(std::span<const Point2> points) {
  std::string out;
  out.reserve(points.size() * 16);
  for (const Point2& p : points) {
    PutF64(out, p.east_m);
    PutF64(out, p.north_m);
  }
  return out;
}

Status AddFloorPlanRing(Building* building, int level, std::string_view kind,
                        std::string_view ring) {
  const std::string where = "floor plan of level " + std::to_string(level);
  if (kind != "outline" && kind != "obstacle" && kind != "raster") {
    return Status(core::StatusCode::kDataLoss, where + ": unknown ring kind " + Quote(kind));
  }
  auto& plans = building->floor_plans;
  if (kind == "raster") {
    auto raster = core::map::DecodeRaster(ring);
    if (!raster.ok()) return Annotate(raster.status(), where);
    if (plans.empty() || plans.back().level != level) plans.emplace_back().level = level;
    plans.back().raster = std::move(*raster);
    return Status::Ok();
  }
  auto points = DecodePoints(ring);
  if (!points.ok()) return Annotate(points.status(), where);
  if (plans.empty() || plans.back().level != level) plans.emplace_back().level = level;
  auto& rings = kind == "outline" ? plans.back().outlines : plans.back().obstacles;
  rings.push_back(std::move(*points));
  return Status::Ok();
}

StatusOr<core::map::RoomUse> RoomUseColumn(std::string_view text) {
  if (auto use = core::map::RoomUseFromName(text)) return *use;
  return Status(core::StatusCode::kDataLoss, "room_use " + Quote(text) + " is not a room use");
}

StatusOr<std::vector<Point2>> DecodePoints(std::string_view bytes) {
  if (bytes.size() % 16 != 0) {
    return Status(core::StatusCode::kDataLoss,
                  "point list of " + std::to_string(bytes.size()) +
                      " bytes is not a whole number of 16-byte points");
  }
  std::vector<Point2> points(bytes.size() / 16);
  for (size_t i = 0; i < points.size(); ++i) {
    points[i].east_m = GetF64(bytes.data() + 16 * i);
    points[i].north_m = GetF64(bytes.data() + 16 * i + 8);
  }
  return points;
}

}  // namespace seamnav::storage::tables
