// The Store on SQLite: one file (or ":memory:"), WAL, one writer thread
// that groups queued writes into transactions, pooled read connections. The
// threads, durability and errors are those of store.h.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "server/storage/store.h"

namespace seamnav::storage {

class Database;

class SqliteStore final : public Store {
 public:
  // Opens (creating and migrating) the database and starts the writer
  // thread. INVALID_ARGUMENT for bad options; the SQLite error otherwise.
  static core::StatusOr<std::unique_ptr<SqliteStore>> Open(const StoreOptions& options);
  ~SqliteStore() override;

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
  void CloseSession(std::string session_id, int64_t closed_unix_ms, Callback done) override;
  void SaveDevice(DeviceRecord device, Callback done) override;
  void SaveBuilding(core::map::Building building, std::string source_geojson, std::string tenant_id,
                    Callback done) override;
  void SaveApiKey(ApiKeyRecord key, Callback done) override;
  void RevokeApiKey(std::string key_id, int64_t revoked_unix_ms, Callback done) override;
  void DeleteSession(std::string session_id, Callback done) override;

  core::Status Flush() override;
  StoreStats stats() const override;
  const StoreOptions& options() const override { return options_; }

 protected:
  bool OnCallbackThread() const override;

 private:
  struct Connection;
  class ReadPool;
  // A queued write.
  struct Op {
    size_t rows = 1;
    core::Status precheck;  // not OK: reported as is, nothing is applied
    std::function<core::Status(Database&)> apply;
    Callback done;
  };

  explicit SqliteStore(const StoreOptions& options);

  int64_t NowUnixMs() const;
  void Enqueue(Op op);
  void WriterLoop();
  // Runs one write transaction over ops taken from the queue (at least one);
  // fills `ops` and their outcomes, callbacks not yet called.
  void RunTransaction(std::vector<Op>& ops, std::vector<core::Status>& results);
  // The next queued op if it still belongs in the transaction being built.
  bool TakeNext(Op& op, size_t rows_so_far, std::chrono::steady_clock::time_point deadline,
                bool first);
  core::Status ApplyInSavepoint(Database& db, Op& op);
  core::Status ApplyAlone(Database& db, Op& op);

  // Runs fn(Database&) -> StatusOr<T> in a read snapshot on a pooled connection.
  template <typename T, typename Fn>
  core::StatusOr<T> Read(Fn&& fn) const;

  StoreOptions options_;
  std::unique_ptr<Connection> writer_;
  std::unique_ptr<ReadPool> readers_;

  mutable std::mutex queue_mu_;
  std::condition_variable queue_cv_;  // writer: work or stop
  std::condition_variable done_cv_;   // Flush: progress
  std::deque<Op> queue_;
  uint64_t enqueued_count_ = 0;   // ops ever queued
  uint64_t completed_count_ = 0;  // ops ever reported (they complete in queue order)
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
