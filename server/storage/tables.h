// The SQL of every Store operation on one connection, without threads or
// queues: Store runs the writes on its writer connection inside batched
// transactions and the reads on its read connections. Usable directly by
// tools and tests that own a migrated Database.
//
// Writes expect an open transaction (or run in autocommit) and leave nothing
// half-done only if the caller wraps them in a Savepoint/Transaction: a
// failure may come after some rows were written. Reads that run several
// statements should be wrapped in a read Transaction for one snapshot.
// Statements are the connection's cached ones. Not thread-safe (see sqlite.h).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "server/storage/records.h"
#include "server/storage/sqlite.h"

namespace seamnav::storage::tables {

using storage::BatchWrite;

// Argument checks that need no database (INVALID_ARGUMENT naming the field).
core::Status ValidateNewSession(const SessionRecord& session);
core::Status ValidateBatch(const BatchWrite& batch);
core::Status ValidateDevice(const DeviceRecord& device);
// core::map::ValidateMap of a map holding just this building.
core::Status ValidateBuilding(const core::map::Building& building);

// The status AppendBatch returns for a sequence <= sessions.last_sequence:
// FAILED_PRECONDITION whose message starts with kDuplicateBatchPrefix. Every
// backend builds it with DuplicateBatch (and nothing else starts a message
// with the prefix: other errors begin with their table's context), so
// IsDuplicateBatch recognises it whichever database refused the batch.
inline constexpr std::string_view kDuplicateBatchPrefix = "duplicate batch";
core::Status DuplicateBatch(std::string_view session_id, int64_t sequence, int64_t last_sequence);
bool IsDuplicateBatch(const core::Status& status);

// Leases, built the same way by every backend: FAILED_PRECONDITION starting
// with kLeaseLostPrefix for a fenced write whose token is no longer the
// session's, with kLeaseHeldPrefix when AcquireLease finds the session held
// by another live replica.
inline constexpr std::string_view kLeaseLostPrefix = "lease lost";
inline constexpr std::string_view kLeaseHeldPrefix = "lease held";
core::Status LeaseLost(std::string_view session_id, int64_t token, int64_t current);
core::Status LeaseHeld(std::string_view session_id, std::string_view holder,
                       std::optional<int64_t> expires_in_ms);
bool IsLeaseLost(const core::Status& status);
bool IsLeaseHeld(const core::Status& status);
core::Status ValidateReplica(const ReplicaRecord& replica);

// INSERT; FAILED_PRECONDITION if the id exists (or reprocessed_from does not).
core::Status InsertSession(Database& db, const SessionRecord& session);
// Sets closed_unix_ms unless already set (closing twice keeps the first
// time); NOT_FOUND for an unknown session.
core::Status CloseSession(Database& db, std::string_view session_id, int64_t closed_unix_ms);
// Inserts the raw batch and its points (seq = point_count, point_count + 1,
// ...) and advances the session's last_sequence, point_count, first_t_ns (if
// unset) and last_t_ns. NOT_FOUND: unknown session; FAILED_PRECONDITION:
// closed session, or a duplicate (IsDuplicateBatch).
core::Status AppendBatch(Database& db, const BatchWrite& batch);
// Leases and snapshots (Store's methods of the same names). A heartbeat
// also forgets replicas whose heartbeat expired kForgetReplicaAfterMs ago.
inline constexpr int64_t kForgetReplicaAfterMs = 86'400'000;
core::Status UpsertReplica(Database& db, const ReplicaRecord& replica);
core::StatusOr<LeaseGrant> AcquireLease(Database& db, std::string_view session_id,
                                        std::string_view replica_id, int64_t now_unix_ms);
core::Status ReleaseLease(Database& db, std::string_view session_id, std::string_view replica_id,
                          int64_t token);
core::Status RemoveReplica(Database& db, std::string_view replica_id);
core::Status UpsertSnapshot(Database& db, std::string_view session_id, int64_t sequence,
                            int64_t lease_token, std::string_view state, int64_t created_unix_ms);
core::StatusOr<std::optional<SnapshotRow>> ReadSnapshot(Database& db, std::string_view session_id);
core::StatusOr<std::vector<ReplicaRecord>> ReadReplicas(Database& db);
// Bytes of raw batch and track point payloads per (tenant, opening device
// key).
core::StatusOr<std::vector<StorageUsage>> ReadStorageUsage(Database& db);
// INSERT or replace the whole row.
core::Status UpsertDevice(Database& db, const DeviceRecord& device);
// Deletes the building (and, by cascade, its levels, rooms, doors and
// corridors) if it exists, then inserts it.
core::Status ReplaceBuilding(Database& db, const core::map::Building& building,
                             std::string_view source_geojson, std::string_view tenant_id,
                             int64_t imported_unix_ms);

// NOT_FOUND for an unknown id.
core::StatusOr<SessionRecord> ReadSession(Database& db, std::string_view session_id);
core::StatusOr<std::vector<SessionRecord>> ReadSessions(Database& db, const SessionFilter& filter);
// Batches with sequence > after_sequence, ascending; at most `limit` (0 = all).
// NOT_FOUND for an unknown session.
core::StatusOr<std::vector<BatchRow>> ReadBatches(Database& db, std::string_view session_id,
                                                  int64_t after_sequence, size_t limit);
// Points with t_ns in [t_from_ns, t_to_ns) (unbounded sides when absent), in
// seq order. NOT_FOUND for an unknown session.
core::StatusOr<std::vector<TrackPointRow>> ReadTrack(Database& db, std::string_view session_id,
                                                     std::optional<int64_t> t_from_ns,
                                                     std::optional<int64_t> t_to_ns);
core::StatusOr<std::optional<DeviceRecord>> ReadDevice(Database& db, std::string_view device_id);
// NOT_FOUND for an unknown id. DATA_LOSS for rows this code cannot have
// written (bad point blobs, unknown enum text, calibration text Import refuses).
core::StatusOr<StoredBuilding> ReadBuilding(Database& db, std::string_view building_id,
                                            bool include_source_geojson);
// All buildings, id ascending.
core::StatusOr<std::vector<StoredBuilding>> ReadBuildings(Database& db,
                                                          bool include_source_geojson);
core::StatusOr<std::vector<BuildingSummary>> ReadBuildingSummaries(Database& db);

// API keys. INSERT (FAILED_PRECONDITION for an existing id or secret);
// revoking sets revoked_unix_ms unless already set (NOT_FOUND for an unknown
// id); all keys, revoked ones included, by tenant, then creation.
core::Status ValidateApiKey(const ApiKeyRecord& key);
core::Status InsertApiKey(Database& db, const ApiKeyRecord& key);
core::Status RevokeApiKey(Database& db, std::string_view key_id, int64_t revoked_unix_ms);
// Deletes the session (its batches and points by cascade); NOT_FOUND if absent.
core::Status DeleteSession(Database& db, std::string_view session_id);
core::StatusOr<std::vector<ApiKeyRecord>> ReadApiKeys(Database& db);

// Point lists as BLOBs: little-endian float64 (east_m, north_m) pairs.
std::string EncodePoints(std::span<const core::map::Point2> points);
// DATA_LOSS when the size is not a multiple of 16 bytes.
core::StatusOr<std::vector<core::map::Point2>> DecodePoints(std::string_view bytes);
// rooms.room_use as a core::map::RoomUse; DATA_LOSS for an unknown one.
core::StatusOr<core::map::RoomUse> RoomUseColumn(std::string_view text);
// One row of floor_plan_rings (read by level, then ordinal) into its
// building's floor plans; DATA_LOSS for an unknown kind or a bad ring.
core::Status AddFloorPlanRing(core::map::Building* building, int level, std::string_view kind,
                              std::string_view ring);

}  // namespace seamnav::storage::tables
