// The SQL of every Store operation on one PostgreSQL connection: tables.h
// for PostgresStore, with the same contracts (statuses, NOT_FOUND and
// duplicate rules, exact round trips). Argument checks and the point blobs
// are tables.h's own (tables::Validate*, EncodePoints, DecodePoints), so
// both backends refuse the same input with the same messages.
//
// Writes expect an open transaction and leave nothing half-done only inside
// a savepoint; reads of several statements want a snapshot transaction.
// Statements are the connection's prepared ones.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "server/storage/postgres.h"
#include "server/storage/records.h"
#include "server/storage/tables.h"

namespace seamnav::storage::pgtables {

core::Status InsertSession(pg::Connection& c, const SessionRecord& session);
core::Status CloseSession(pg::Connection& c, std::string_view session_id, int64_t closed_unix_ms);
core::Status AppendBatch(pg::Connection& c, const tables::BatchWrite& batch);
core::Status UpsertDevice(pg::Connection& c, const DeviceRecord& device);
core::Status UpsertReplica(pg::Connection& c, const ReplicaRecord& replica);
core::StatusOr<LeaseGrant> AcquireLease(pg::Connection& c, std::string_view session_id,
                                        std::string_view replica_id, int64_t now_unix_ms);
core::Status ReleaseLease(pg::Connection& c, std::string_view session_id,
                          std::string_view replica_id, int64_t token);
core::Status RemoveReplica(pg::Connection& c, std::string_view replica_id);
core::Status UpsertSnapshot(pg::Connection& c, std::string_view session_id, int64_t sequence,
                            int64_t lease_token, std::string_view state, int64_t created_unix_ms);
core::StatusOr<std::optional<SnapshotRow>> ReadSnapshot(pg::Connection& c,
                                                        std::string_view session_id);
core::StatusOr<std::vector<ReplicaRecord>> ReadReplicas(pg::Connection& c);
core::StatusOr<std::vector<StorageUsage>> ReadStorageUsage(pg::Connection& c);
core::Status ReplaceBuilding(pg::Connection& c, const core::map::Building& building,
                             std::string_view source_geojson, std::string_view tenant_id,
                             int64_t imported_unix_ms);

core::StatusOr<SessionRecord> ReadSession(pg::Connection& c, std::string_view session_id);
core::StatusOr<std::vector<SessionRecord>> ReadSessions(pg::Connection& c,
                                                        const SessionFilter& filter);
core::StatusOr<std::vector<BatchRow>> ReadBatches(pg::Connection& c, std::string_view session_id,
                                                  int64_t after_sequence, size_t limit);
core::StatusOr<std::vector<TrackPointRow>> ReadTrack(pg::Connection& c, std::string_view session_id,
                                                     std::optional<int64_t> t_from_ns,
                                                     std::optional<int64_t> t_to_ns);
core::StatusOr<std::optional<DeviceRecord>> ReadDevice(pg::Connection& c,
                                                       std::string_view device_id);
core::StatusOr<StoredBuilding> ReadBuilding(pg::Connection& c, std::string_view building_id,
                                            bool include_source_geojson);
core::StatusOr<std::vector<StoredBuilding>> ReadBuildings(pg::Connection& c,
                                                          bool include_source_geojson);
core::StatusOr<std::vector<BuildingSummary>> ReadBuildingSummaries(pg::Connection& c);
core::Status InsertApiKey(pg::Connection& c, const ApiKeyRecord& key);
core::Status RevokeApiKey(pg::Connection& c, std::string_view key_id, int64_t revoked_unix_ms);
core::StatusOr<std::vector<ApiKeyRecord>> ReadApiKeys(pg::Connection& c);
core::Status DeleteSession(pg::Connection& c, std::string_view session_id);

}  // namespace seamnav::storage::pgtables
