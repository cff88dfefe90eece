// The Store on PostgreSQL (libpq): the database named by a postgresql:// or
// postgres:// URI, one writer connection whose thread groups queued writes
// into transactions, a pool of read connections. The threads, durability
// and errors are those of store.h; what differs from SqliteStore:
//  - The database must exist (the tables are created in it by the
//    migrations of postgres_schema.h, under its default search_path).
//  - Reads on a pool connection run in a REPEATABLE READ READ ONLY
//    transaction when they take several statements (one snapshot); a single
//    statement is its own snapshot.
//  - Acknowledged = committed: synchronous_commit is on for the store's
//    connections, so an OK callback's commit is flushed to the server's WAL
//    (it survives a crash of this process and of the server).
//  - busy_timeout is the writer's lock_timeout (a row lock held by another
//    client: FAILED_PRECONDITION after that long); cache_size_kib is unused.
//  - A lost connection is UNAVAILABLE. Reads reconnect and retry once; the
//    writer reconnects before its next transaction. Operations of a
//    transaction that broke before COMMIT are retried alone like any failed
//    transaction's; when the connection is lost during COMMIT itself the
//    outcome is unknown and each operation that had succeeded gets
//    UNAVAILABLE (a retried AppendBatch then tells: IsDuplicateBatch if it
//    was stored).
//  - Text (ids, names, GeoJSON) must be valid UTF-8 without NUL bytes
//    (PostgreSQL's TEXT): INVALID_ARGUMENT otherwise. Blobs are BYTEA.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "server/storage/store.h"

namespace seamnav::storage {

namespace pg {
class Connection;
}

class PostgresStore final : public Store {
 public:
  // Connects (options.path is the URI), migrates and starts the writer
  // thread. INVALID_ARGUMENT for bad options or a URI libpq cannot parse;
  // UNAVAILABLE when the server cannot be reached; the migration's error
  // otherwise. Messages name the database without its password.
  static core::StatusOr<std::unique_ptr<PostgresStore>> Open(const StoreOptions& options);
  ~PostgresStore() override;

  core::StatusOr<SessionRecord> LoadSession(std::string_view session_id) const override;
  core::StatusOr<std::vector<SessionRecord>> ListSessions(
      const SessionFilter& filter) const override;
  core::StatusOr<std::vector<BatchRow>> LoadBatches(std::string_view session_id,
                                                    int64_t after_sequence,
                                                    size_t limit) const override;
  core::StatusOr<std::vector<TrackPointRow>> LoadTrack(
      std::string_view session_id, std::optional<int64_t> t_from_ns,
      std::optional<int64_t> t_to_ns) const override;
  core::StatusOr<std::optional<DeviceRecord>> LoadDevice(std::string_view device_id) const override;
  core::StatusOr<std::vector<StoredBuilding>> LoadBuildings(
      bool include_source_geojson) const override;
  core::StatusOr<StoredBuilding> LoadBuilding(std::string_view building_id) const override;
  core::StatusOr<std::vector<BuildingSummary>> ListBuildings() const override;
  core::StatusOr<std::vector<ApiKeyRecord>> LoadApiKeys() const override;

  void CreateSession(SessionRecord session, Callback done) override;
  using Store::AppendBatch;
  void AppendBatch(BatchWrite batch, Callback done) override;
  void Heartbeat(ReplicaRecord replica, Callback done) override;
  void AcquireLease(std::string session_id, std::string replica_id, int64_t now_unix_ms,
                    LeaseCallback done) override;
  void ReleaseLease(std::string session_id, std::string replica_id, int64_t token,
                    Callback done) override;
  void RemoveReplica(std::string replica_id, Callback done) override;
  void SaveSnapshot(std::string session_id, int64_t sequence, int64_t lease_token,
                    std::string state, Callback done) override;
  core::StatusOr<std::optional<SnapshotRow>> LoadSnapshot(
      std::string_view session_id) const override;
  core::StatusOr<std::vector<ReplicaRecord>> ListReplicas() const override;
  core::StatusOr<std::vector<StorageUsage>> LoadStorageUsage() const override;
  core::StatusOr<LeaseGrant> AcquireLeaseSync(std::string session_id, std::string replica_id,
                                              int64_t now_unix_ms) override;
  void CloseSession(std::string session_id, int64_t closed_unix_ms, Callback done) override;
  void SaveDevice(DeviceRecord device, Callback done) override;
  void SaveApiKey(ApiKeyRecord key, Callback done) override;
  void RevokeApiKey(std::string key_id, int64_t revoked_unix_ms, Callback done) override;
  void DeleteSession(std::string session_id, Callback done) override;
  void SaveBuilding(core::map::Building building, std::string source_geojson, std::string tenant_id,
                    Callback done) override;

  core::Status Flush() override;
  StoreStats stats() const override;
  const StoreOptions& options() const override { return options_; }

 protected:
  bool OnCallbackThread() const override;

 private:
  class ReadPool;
  // A queued write.
  struct Op {
    size_t rows = 1;
    core::Status precheck;  // not OK: reported as is, nothing is applied
    std::function<core::Status(pg::Connection&)> apply;
    Callback done;
  };

  explicit PostgresStore(const StoreOptions& options);

  int64_t NowUnixMs() const;
  void Enqueue(Op op);
  void WriterLoop();
  void RunTransaction(std::vector<Op>& ops, std::vector<core::Status>& results);
  bool TakeNext(Op& op, size_t rows_so_far, std::chrono::steady_clock::time_point deadline,
                bool first);
  // Reconnects the writer if its connection was lost, then BEGIN.
  core::Status Begin();
  core::Status ApplyInSavepoint(Op& op);
  core::Status ApplyAlone(Op& op);

  // Runs fn(pg::Connection&) -> StatusOr<T> on a pooled connection; in one
  // snapshot transaction when `snapshot`. Retried once on a new connection
  // when the connection was lost.
  template <typename T, typename Fn>
  core::StatusOr<T> Read(bool snapshot, Fn&& fn) const;

  StoreOptions options_;
  std::unique_ptr<pg::Connection> writer_;  // the writer thread's only
  bool savepoint_open_ = false;             // writer thread: the last op's, not yet released
  std::unique_ptr<ReadPool> readers_;

  mutable std::mutex queue_mu_;
  std::condition_variable queue_cv_;  // writer: work or stop
  std::condition_variable done_cv_;   // Flush: progress
  std::deque<Op> queue_;
  uint64_t enqueued_count_ = 0;
  uint64_t completed_count_ = 0;
  bool stop_ = false;

  std::thread writer_thread_;
  std::atomic<std::thread::id> writer_thread_id_;

  std::atomic<uint64_t> stat_transactions_{0};
  std::atomic<uint64_t> stat_ops_ok_{0};
  std::atomic<uint64_t> stat_ops_failed_{0};
  std::atomic<uint64_t> stat_rows_{0};
  std::atomic<uint64_t> stat_max_ops_{0};
  std::atomic<uint64_t> stat_retried_{0};
};

}  // namespace seamnav::storage
