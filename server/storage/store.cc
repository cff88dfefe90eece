#include "server/storage/store.h"

#include <future>
#include <utility>

#include "server/storage/postgres_store.h"
#include "server/storage/sqlite_store.h"
#include "server/storage/tables.h"

namespace seamnav::storage {

using core::Status;
using core::StatusOr;

bool IsDuplicateBatch(const Status& status) { return tables::IsDuplicateBatch(status); }
bool IsLeaseLost(const Status& status) { return tables::IsLeaseLost(status); }
bool IsLeaseHeld(const Status& status) { return tables::IsLeaseHeld(status); }

Status StoreOptions::Validate() const {
  if (path.empty()) return core::InvalidArgument("StoreOptions: path is empty");
  if (max_batch_delay.count() < 0) {
    return core::InvalidArgument("StoreOptions: max_batch_delay must be >= 0");
  }
  if (max_rows_per_txn < 1)
    return core::InvalidArgument("StoreOptions: max_rows_per_txn must be >= 1");
  if (max_queued_ops < 1) return core::InvalidArgument("StoreOptions: max_queued_ops must be >= 1");
  if (read_connections < 1 || read_connections > 64) {
    return core::InvalidArgument("StoreOptions: read_connections must be in [1, 64]");
  }
  if (cache_size_kib < 64)
    return core::InvalidArgument("StoreOptions: cache_size_kib must be >= 64");
  if (busy_timeout.count() < 0)
    return core::InvalidArgument("StoreOptions: busy_timeout must be >= 0");
  return Status::Ok();
}

bool IsPostgresUri(std::string_view path) {
  return path.starts_with("postgresql://") || path.starts_with("postgres://");
}

std::string DescribeStorePath(std::string_view path) {
  if (!IsPostgresUri(path)) return std::string(path);
  // postgresql://[user[:password]@]host...[?password=...&...]: the password
  // is replaced wherever the URI form allows it.
  std::string out(path);
  const size_t authority = out.find("://") + 3;
  const size_t end = out.find_first_of("/?", authority);
  const size_t at = out.rfind('@', end == std::string::npos ? out.size() : end);
  if (at != std::string::npos && at >= authority) {
    const size_t colon = out.find(':', authority);
    if (colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
  }
  for (size_t q = out.find_first_of("?&"); q != std::string::npos;
       q = out.find_first_of("&", q + 1)) {
    if (out.compare(q + 1, 9, "password=") != 0) continue;
    const size_t value = q + 10;
    const size_t next = out.find('&', value);
    out.replace(value, (next == std::string::npos ? out.size() : next) - value, "***");
  }
  return out;
}

StatusOr<std::unique_ptr<Store>> Store::Open(const StoreOptions& options) {
  if (IsPostgresUri(options.path)) {
    auto postgres = PostgresStore::Open(options);
    if (!postgres.ok()) return postgres.status();
    return std::unique_ptr<Store>(std::move(*postgres));
  }
  auto sqlite = SqliteStore::Open(options);
  if (!sqlite.ok()) return sqlite.status();
  return std::unique_ptr<Store>(std::move(*sqlite));
}

Status Store::Wait(const std::function<void(Callback)>& submit) {
  if (OnCallbackThread()) {
    return core::FailedPrecondition(
        "storage: a synchronous write from a storage callback would wait for itself");
  }
  auto promise = std::make_shared<std::promise<Status>>();
  std::future<Status> result = promise->get_future();
  submit([promise](Status status) { promise->set_value(std::move(status)); });
  return result.get();
}

Status Store::CreateSessionSync(SessionRecord session) {
  return Wait([&](Callback done) { CreateSession(std::move(session), std::move(done)); });
}

void Store::AppendBatch(std::string session_id, int64_t sequence, std::string payload,
                        std::vector<TrackPointRow> points, int64_t first_t_ns, int64_t last_t_ns,
                        Callback done) {
  BatchWrite batch;
  batch.session_id = std::move(session_id);
  batch.sequence = sequence;
  batch.payload = std::move(payload);
  batch.points = std::move(points);
  batch.first_t_ns = first_t_ns;
  batch.last_t_ns = last_t_ns;
  AppendBatch(std::move(batch), std::move(done));
}

Status Store::AppendBatchSync(std::string session_id, int64_t sequence, std::string payload,
                              std::vector<TrackPointRow> points, int64_t first_t_ns,
                              int64_t last_t_ns) {
  return Wait([&](Callback done) {
    AppendBatch(std::move(session_id), sequence, std::move(payload), std::move(points), first_t_ns,
                last_t_ns, std::move(done));
  });
}

Status Store::CloseSessionSync(std::string session_id, int64_t closed_unix_ms) {
  return Wait(
      [&](Callback done) { CloseSession(std::move(session_id), closed_unix_ms, std::move(done)); });
}

Status Store::SaveDeviceSync(DeviceRecord device) {
  return Wait([&](Callback done) { SaveDevice(std::move(device), std::move(done)); });
}

Status Store::SaveBuildingSync(core::map::Building building, std::string source_geojson,
                               std::string tenant_id) {
  return Wait([&](Callback done) {
    SaveBuilding(std::move(building), std::move(source_geojson), std::move(tenant_id),
                 std::move(done));
  });
}

Status Store::SaveApiKeySync(ApiKeyRecord key) {
  return Wait([&](Callback done) { SaveApiKey(std::move(key), std::move(done)); });
}

Status Store::DeleteSessionSync(std::string session_id) {
  return Wait([&](Callback done) { DeleteSession(std::move(session_id), std::move(done)); });
}

Status Store::RevokeApiKeySync(std::string key_id, int64_t revoked_unix_ms) {
  return Wait(
      [&](Callback done) { RevokeApiKey(std::move(key_id), revoked_unix_ms, std::move(done)); });
}

Status Store::HeartbeatSync(ReplicaRecord replica) {
  return Wait([&](Callback done) { Heartbeat(std::move(replica), std::move(done)); });
}

StatusOr<LeaseGrant> Store::AcquireLeaseSync(std::string session_id, std::string replica_id,
                                             int64_t now_unix_ms) {
  LeaseGrant grant;
  Status status = Wait([&](Callback done) {
    AcquireLease(std::move(session_id), std::move(replica_id), now_unix_ms,
                 [&grant, done = std::move(done)](StatusOr<LeaseGrant> result) {
                   if (result.ok()) grant = *result;
                   done(result.status());
                 });
  });
  if (!status.ok()) return status;
  return grant;
}

Status Store::ReleaseLeaseSync(std::string session_id, std::string replica_id, int64_t token) {
  return Wait([&](Callback done) {
    ReleaseLease(std::move(session_id), std::move(replica_id), token, std::move(done));
  });
}

Status Store::RemoveReplicaSync(std::string replica_id) {
  return Wait([&](Callback done) { RemoveReplica(std::move(replica_id), std::move(done)); });
}

Status Store::SaveSnapshotSync(std::string session_id, int64_t sequence, int64_t lease_token,
                               std::string state) {
  return Wait([&](Callback done) {
    SaveSnapshot(std::move(session_id), sequence, lease_token, std::move(state), std::move(done));
  });
}

}  // namespace seamnav::storage
