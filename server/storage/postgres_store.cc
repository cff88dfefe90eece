#include "server/storage/postgres_store.h"

#include <exception>
#include <utility>

#include "server/storage/postgres.h"
#include "server/storage/postgres_schema.h"
#include "server/storage/postgres_tables.h"
#include "server/storage/sqlite.h"  // Annotate
#include "server/storage/tables.h"

namespace seamnav::storage {

using core::Status;
using core::StatusOr;

namespace {

// The connection went (as opposed to an SQL error on a live one).
bool Lost(const Status& status, const pg::Connection& c) {
  return status.code() == core::StatusCode::kUnavailable || !c.ok();
}

Status CallApply(const std::function<Status(pg::Connection&)>& apply, pg::Connection& c) {
  try {
    return apply(c);
  } catch (const std::exception& e) {
    return core::FailedPrecondition(std::string("storage: write failed with an exception: ") +
                                    e.what());
  } catch (...) {
    return core::FailedPrecondition("storage: write failed with an exception");
  }
}

}  // namespace

// Hands out idle connections, each to one thread at a time; a caller waits
// when all are in use.
class PostgresStore::ReadPool {
 public:
  explicit ReadPool(std::vector<std::unique_ptr<pg::Connection>> connections)
      : owned_(std::move(connections)) {
    for (auto& c : owned_) idle_.push_back(c.get());
  }

  class Lease {
   public:
    explicit Lease(ReadPool* pool) : pool_(pool), connection_(pool->Take()) {}
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease() { pool_->Return(connection_); }
    pg::Connection& connection() { return *connection_; }

   private:
    ReadPool* pool_;
    pg::Connection* connection_;
  };

 private:
  pg::Connection* Take() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return !idle_.empty(); });
    pg::Connection* c = idle_.back();
    idle_.pop_back();
    return c;
  }
  void Return(pg::Connection* c) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      idle_.push_back(c);
    }
    cv_.notify_one();
  }

  std::vector<std::unique_ptr<pg::Connection>> owned_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<pg::Connection*> idle_;
};

PostgresStore::PostgresStore(const StoreOptions& options) : options_(options) {}

StatusOr<std::unique_ptr<PostgresStore>> PostgresStore::Open(const StoreOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  std::unique_ptr<PostgresStore> store(new PostgresStore(options));

  StatusOr<pg::Connection> writer = pg::Connection::Open(options.path, "seamnav writer");
  if (!writer.ok()) return Annotate(writer.status(), "storage");
  store->writer_ = std::make_unique<pg::Connection>(std::move(writer).value());
  const std::string context = "storage: open " + store->writer_->description();
  // SQLite's busy_timeout is the wait for another process's lock; here the
  // writer waits as long for a row lock another client holds.
  if (Status s = store->writer_->Exec("SET lock_timeout = " +
                                      std::to_string(options.busy_timeout.count()));
      !s.ok()) {
    return Annotate(s, context);
  }
  if (Status s = MigratePostgres(*store->writer_); !s.ok()) return Annotate(s, context);

  std::vector<std::unique_ptr<pg::Connection>> readers;
  for (int i = 0; i < options.read_connections; ++i) {
    StatusOr<pg::Connection> reader = pg::Connection::Open(options.path, "seamnav reader");
    if (!reader.ok()) return Annotate(reader.status(), "storage: read connection");
    readers.push_back(std::make_unique<pg::Connection>(std::move(reader).value()));
  }
  store->readers_ = std::make_unique<ReadPool>(std::move(readers));

  PostgresStore* raw = store.get();
  store->writer_thread_ = std::thread([raw] { raw->WriterLoop(); });
  return store;
}

PostgresStore::~PostgresStore() {
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    stop_ = true;
  }
  queue_cv_.notify_all();
  if (writer_thread_.joinable()) writer_thread_.join();
  readers_.reset();
  writer_.reset();
}

int64_t PostgresStore::NowUnixMs() const {
  if (options_.clock_unix_ms) return options_.clock_unix_ms();
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool PostgresStore::OnCallbackThread() const {
  return std::this_thread::get_id() == writer_thread_id_.load();
}

// ---------------------------------------------------------------------------
// Reads

template <typename T, typename Fn>
StatusOr<T> PostgresStore::Read(bool snapshot, Fn&& fn) const {
  ReadPool::Lease lease(readers_.get());
  pg::Connection& c = lease.connection();
  StatusOr<T> result = Status(core::StatusCode::kUnavailable, "storage: read not run");
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!c.ok()) {
      if (Status s = c.Reset(); !s.ok()) return Annotate(s, "storage: read");
    }
    if (snapshot) {
      if (Status s = c.Exec("BEGIN ISOLATION LEVEL REPEATABLE READ READ ONLY"); !s.ok()) {
        if (Lost(s, c) && attempt == 0) continue;
        return Annotate(s, "storage: read");
      }
    }
    result = fn(c);
    // Read only: ending the snapshot either way loses nothing; ROLLBACK
    // also ends a transaction that an error aborted.
    if (snapshot && c.ok()) (void)c.Exec("ROLLBACK");
    if (!result.ok() && Lost(result.status(), c) && attempt == 0) continue;
    break;
  }
  return result;
}

StatusOr<SessionRecord> PostgresStore::LoadSession(std::string_view session_id) const {
  return Read<SessionRecord>(
      false, [&](pg::Connection& c) { return pgtables::ReadSession(c, session_id); });
}

StatusOr<std::vector<SessionRecord>> PostgresStore::ListSessions(
    const SessionFilter& filter) const {
  return Read<std::vector<SessionRecord>>(
      false, [&](pg::Connection& c) { return pgtables::ReadSessions(c, filter); });
}

StatusOr<std::vector<BatchRow>> PostgresStore::LoadBatches(std::string_view session_id,
                                                           int64_t after_sequence,
                                                           size_t limit) const {
  return Read<std::vector<BatchRow>>(true, [&](pg::Connection& c) {
    return pgtables::ReadBatches(c, session_id, after_sequence, limit);
  });
}

StatusOr<std::vector<TrackPointRow>> PostgresStore::LoadTrack(
    std::string_view session_id, std::optional<int64_t> t_from_ns,
    std::optional<int64_t> t_to_ns) const {
  return Read<std::vector<TrackPointRow>>(true, [&](pg::Connection& c) {
    return pgtables::ReadTrack(c, session_id, t_from_ns, t_to_ns);
  });
}

StatusOr<std::optional<DeviceRecord>> PostgresStore::LoadDevice(std::string_view device_id) const {
  return Read<std::optional<DeviceRecord>>(
      false, [&](pg::Connection& c) { return pgtables::ReadDevice(c, device_id); });
}

StatusOr<std::vector<StoredBuilding>> PostgresStore::LoadBuildings(
    bool include_source_geojson) const {
  return Read<std::vector<StoredBuilding>>(
      true, [&](pg::Connection& c) { return pgtables::ReadBuildings(c, include_source_geojson); });
}

StatusOr<StoredBuilding> PostgresStore::LoadBuilding(std::string_view building_id) const {
  return Read<StoredBuilding>(
      true, [&](pg::Connection& c) { return pgtables::ReadBuilding(c, building_id, true); });
}

StatusOr<std::vector<BuildingSummary>> PostgresStore::ListBuildings() const {
  return Read<std::vector<BuildingSummary>>(
      false, [&](pg::Connection& c) { return pgtables::ReadBuildingSummaries(c); });
}

StatusOr<std::vector<ApiKeyRecord>> PostgresStore::LoadApiKeys() const {
  return Read<std::vector<ApiKeyRecord>>(
      false, [&](pg::Connection& c) { return pgtables::ReadApiKeys(c); });
}

// ---------------------------------------------------------------------------
// Writes (queued as in SqliteStore; the checks are tables.h's)

void PostgresStore::Enqueue(Op op) {
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    if (op.precheck.ok() && queue_.size() >= options_.max_queued_ops) {
      op.precheck = core::FailedPrecondition(
          "storage: write queue full (" + std::to_string(queue_.size()) + " operations waiting)");
    }
    if (!op.precheck.ok()) op.apply = nullptr;
    queue_.push_back(std::move(op));
    ++enqueued_count_;
  }
  queue_cv_.notify_one();
}

void PostgresStore::CreateSession(SessionRecord session, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateNewSession(session);
  if (op.precheck.ok()) {
    if (session.created_unix_ms == 0) session.created_unix_ms = NowUnixMs();
    op.apply = [session = std::move(session)](pg::Connection& c) {
      return pgtables::InsertSession(c, session);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::AppendBatch(BatchWrite batch, Callback done) {
  batch.received_unix_ms = NowUnixMs();
  Op op;
  op.done = std::move(done);
  op.rows = 1 + batch.points.size();
  op.precheck = tables::ValidateBatch(batch);
  if (op.precheck.ok()) {
    // shared_ptr: std::function copies its target, a batch must not be copied.
    auto shared = std::make_shared<const tables::BatchWrite>(std::move(batch));
    op.apply = [shared](pg::Connection& c) { return pgtables::AppendBatch(c, *shared); };
  }
  Enqueue(std::move(op));
}

void PostgresStore::Heartbeat(ReplicaRecord replica, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateReplica(replica);
  if (op.precheck.ok()) {
    op.apply = [replica = std::move(replica)](pg::Connection& c) {
      return pgtables::UpsertReplica(c, replica);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::AcquireLease(std::string session_id, std::string replica_id,
                                 int64_t now_unix_ms, LeaseCallback done) {
  auto grant = std::make_shared<LeaseGrant>();
  Op op;
  op.done = [grant, done = std::move(done)](Status s) {
    if (!done) return;
    if (s.ok()) {
      done(*grant);
    } else {
      done(std::move(s));
    }
  };
  if (session_id.empty() || replica_id.empty()) {
    op.precheck = core::InvalidArgument("sessions: lease: session_id and replica_id must be set");
  } else {
    op.apply = [grant, session_id = std::move(session_id), replica_id = std::move(replica_id),
                now_unix_ms](pg::Connection& c) -> Status {
      StatusOr<LeaseGrant> result = pgtables::AcquireLease(c, session_id, replica_id, now_unix_ms);
      if (!result.ok()) return result.status();
      *grant = *result;
      return Status::Ok();
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::ReleaseLease(std::string session_id, std::string replica_id, int64_t token,
                                 Callback done) {
  Op op;
  op.done = std::move(done);
  op.apply = [session_id = std::move(session_id), replica_id = std::move(replica_id),
              token](pg::Connection& c) {
    return pgtables::ReleaseLease(c, session_id, replica_id, token);
  };
  Enqueue(std::move(op));
}

void PostgresStore::RemoveReplica(std::string replica_id, Callback done) {
  Op op;
  op.done = std::move(done);
  op.apply = [replica_id = std::move(replica_id)](pg::Connection& c) {
    return pgtables::RemoveReplica(c, replica_id);
  };
  Enqueue(std::move(op));
}

void PostgresStore::SaveSnapshot(std::string session_id, int64_t sequence, int64_t lease_token,
                                 std::string state, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty() || sequence < 1) {
    op.precheck =
        core::InvalidArgument("session_snapshots: save: session_id must be set and sequence >= 1");
  } else {
    auto shared = std::make_shared<const std::string>(std::move(state));
    op.apply = [session_id = std::move(session_id), sequence, lease_token, shared,
                now = NowUnixMs()](pg::Connection& c) {
      return pgtables::UpsertSnapshot(c, session_id, sequence, lease_token, *shared, now);
    };
  }
  Enqueue(std::move(op));
}

StatusOr<std::optional<SnapshotRow>> PostgresStore::LoadSnapshot(
    std::string_view session_id) const {
  return Read<std::optional<SnapshotRow>>(
      true, [&](pg::Connection& c) { return pgtables::ReadSnapshot(c, session_id); });
}

StatusOr<LeaseGrant> PostgresStore::AcquireLeaseSync(std::string session_id, std::string replica_id,
                                                     int64_t now_unix_ms) {
  if (session_id.empty() || replica_id.empty()) {
    return core::InvalidArgument("sessions: lease: session_id and replica_id must be set");
  }
  // Autocommit: the UPDATE is its own transaction. Retried once on a lost
  // connection like a read; taking a lease twice only moves the token on.
  return Read<LeaseGrant>(false, [&](pg::Connection& c) {
    return pgtables::AcquireLease(c, session_id, replica_id, now_unix_ms);
  });
}

StatusOr<std::vector<StorageUsage>> PostgresStore::LoadStorageUsage() const {
  return Read<std::vector<StorageUsage>>(
      false, [&](pg::Connection& c) { return pgtables::ReadStorageUsage(c); });
}

StatusOr<std::vector<ReplicaRecord>> PostgresStore::ListReplicas() const {
  return Read<std::vector<ReplicaRecord>>(
      false, [&](pg::Connection& c) { return pgtables::ReadReplicas(c); });
}

void PostgresStore::CloseSession(std::string session_id, int64_t closed_unix_ms, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty()) {
    op.precheck = core::InvalidArgument("sessions: close: session_id is empty");
  } else {
    op.apply = [session_id = std::move(session_id), closed_unix_ms](pg::Connection& c) {
      return pgtables::CloseSession(c, session_id, closed_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::SaveDevice(DeviceRecord device, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateDevice(device);
  if (op.precheck.ok()) {
    if (device.updated_unix_ms == 0) device.updated_unix_ms = NowUnixMs();
    op.apply = [device = std::move(device)](pg::Connection& c) {
      return pgtables::UpsertDevice(c, device);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::SaveApiKey(ApiKeyRecord key, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateApiKey(key);
  if (op.precheck.ok()) {
    if (key.created_unix_ms == 0) key.created_unix_ms = NowUnixMs();
    op.apply = [key = std::move(key)](pg::Connection& c) { return pgtables::InsertApiKey(c, key); };
  }
  Enqueue(std::move(op));
}

void PostgresStore::DeleteSession(std::string session_id, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty()) {
    op.precheck = core::InvalidArgument("sessions: delete: session_id is empty");
  } else {
    op.apply = [session_id = std::move(session_id)](pg::Connection& c) {
      return pgtables::DeleteSession(c, session_id);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::RevokeApiKey(std::string key_id, int64_t revoked_unix_ms, Callback done) {
  Op op;
  op.done = std::move(done);
  if (key_id.empty()) {
    op.precheck = core::InvalidArgument("api_keys: revoke: key_id is empty");
  } else {
    op.apply = [key_id = std::move(key_id), revoked_unix_ms](pg::Connection& c) {
      return pgtables::RevokeApiKey(c, key_id, revoked_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

void PostgresStore::SaveBuilding(core::map::Building building, std::string source_geojson,
                                 std::string tenant_id, Callback done) {
  Op op;
  op.done = std::move(done);
  op.rows = 1 + building.levels.size() + building.rooms.size() + building.doors.size() +
            building.corridors.size();
  op.precheck = tables::ValidateBuilding(building);
  if (op.precheck.ok()) {
    struct Args {
      core::map::Building building;
      std::string source_geojson;
      std::string tenant_id;
      int64_t imported_unix_ms;
    };
    auto args = std::make_shared<const Args>(
        Args{std::move(building), std::move(source_geojson), std::move(tenant_id), NowUnixMs()});
    op.apply = [args](pg::Connection& c) {
      return pgtables::ReplaceBuilding(c, args->building, args->source_geojson, args->tenant_id,
                                       args->imported_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

Status PostgresStore::Flush() {
  if (OnCallbackThread()) {
    return core::FailedPrecondition(
        "storage: Flush() from a storage callback would wait for itself");
  }
  std::unique_lock<std::mutex> lock(queue_mu_);
  const uint64_t target = enqueued_count_;
  done_cv_.wait(lock, [&] { return completed_count_ >= target; });
  return Status::Ok();
}

StoreStats PostgresStore::stats() const {
  StoreStats s;
  s.transactions = stat_transactions_.load();
  s.ops_ok = stat_ops_ok_.load();
  s.ops_failed = stat_ops_failed_.load();
  s.rows_written = stat_rows_.load();
  s.max_ops_per_txn = stat_max_ops_.load();
  s.retried_ops = stat_retried_.load();
  std::lock_guard<std::mutex> lock(queue_mu_);
  s.queued = queue_.size();
  return s;
}

// ---------------------------------------------------------------------------
// The writer thread

void PostgresStore::WriterLoop() {
  writer_thread_id_.store(std::this_thread::get_id());
  std::vector<Op> ops;
  std::vector<Status> results;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(queue_mu_);
      queue_cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) break;  // stopping, and everything is applied
    }
    ops.clear();
    results.clear();
    RunTransaction(ops, results);

    uint64_t ok = 0;
    uint64_t rows = 0;
    for (size_t i = 0; i < ops.size(); ++i) {
      if (results[i].ok()) {
        ++ok;
        rows += ops[i].rows;
      }
      if (!ops[i].done) continue;
      try {
        ops[i].done(std::move(results[i]));
      } catch (...) {
        // A callback must not throw; the writer has to go on regardless.
      }
    }
    stat_ops_ok_ += ok;
    stat_ops_failed_ += ops.size() - ok;
    stat_rows_ += rows;
    if (ops.size() > stat_max_ops_.load()) stat_max_ops_.store(ops.size());
    ops.clear();
    {
      std::lock_guard<std::mutex> lock(queue_mu_);
      completed_count_ += results.size();
    }
    done_cv_.notify_all();
  }
}

bool PostgresStore::TakeNext(Op& op, size_t rows_so_far,
                             std::chrono::steady_clock::time_point deadline, bool first) {
  std::lock_guard<std::mutex> lock(queue_mu_);
  if (queue_.empty()) return false;
  if (!first) {
    if (rows_so_far + queue_.front().rows > options_.max_rows_per_txn) return false;
    if (std::chrono::steady_clock::now() >= deadline) return false;
  }
  op = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

Status PostgresStore::Begin() {
  pg::Connection& c = *writer_;
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (!c.ok()) {
      if (Status s = c.Reset(); !s.ok()) return s;
      if (Status s = c.Exec("SET lock_timeout = " + std::to_string(options_.busy_timeout.count()));
          !s.ok()) {
        return s;
      }
    }
    savepoint_open_ = false;
    Status s = c.Exec("BEGIN");
    // A connection that dropped while idle (server restart, a proxy's idle
    // timeout, pg_terminate_backend) shows only now: reconnect once.
    if (s.ok() || !Lost(s, c) || attempt == 1) return s;
  }
  return Status::Ok();
}

Status PostgresStore::ApplyInSavepoint(Op& op) {
  pg::Connection& c = *writer_;
  // The previous op's savepoint is released together with this op's
  // SAVEPOINT (one round trip); the last one goes with the COMMIT.
  const char* sql = savepoint_open_ ? "RELEASE SAVEPOINT op; SAVEPOINT op" : "SAVEPOINT op";
  savepoint_open_ = false;
  if (Status s = c.Exec(sql); !s.ok()) return s;
  Status status = CallApply(op.apply, c);
  if (status.ok()) {
    savepoint_open_ = true;
    return status;
  }
  if (c.ok()) (void)c.Exec("ROLLBACK TO SAVEPOINT op; RELEASE SAVEPOINT op");
  return status;
}

namespace {

Status UnknownOutcome(const Status& commit) {
  return Status(core::StatusCode::kUnavailable,
                "storage: the connection was lost during COMMIT, so whether this write was "
                "stored is unknown (" +
                    commit.message() + ")");
}

}  // namespace

Status PostgresStore::ApplyAlone(Op& op) {
  pg::Connection& c = *writer_;
  if (Status s = Begin(); !s.ok()) return Annotate(s, "storage");
  Status status = CallApply(op.apply, c);
  if (!status.ok()) {
    if (c.ok()) (void)c.Exec("ROLLBACK");
    return status;
  }
  Status commit = c.Exec("COMMIT");
  if (commit.ok()) {
    ++stat_transactions_;
    return commit;
  }
  if (!c.ok()) return UnknownOutcome(commit);
  (void)c.Exec("ROLLBACK");
  return Annotate(commit, "storage");
}

void PostgresStore::RunTransaction(std::vector<Op>& ops, std::vector<Status>& results) {
  pg::Connection& c = *writer_;
  const auto deadline = std::chrono::steady_clock::now() + options_.max_batch_delay;
  const Status begin = Begin();

  size_t rows = 0;
  bool broken = false;
  Op op;
  while (TakeNext(op, rows, deadline, ops.empty())) {
    rows += op.rows;
    Status status = op.precheck;
    if (status.ok()) status = begin.ok() ? ApplyInSavepoint(op) : Annotate(begin, "storage");
    ops.push_back(std::move(op));
    results.push_back(std::move(status));
    if (!begin.ok()) break;  // report this op; the next transaction connects again
    if (!c.ok() || !c.InTransaction()) {
      // The connection went, or the transaction could not be kept (a
      // failed ROLLBACK TO): nothing of it will commit.
      broken = true;
      break;
    }
  }
  if (!begin.ok()) return;

  Status commit =
      broken ? Status(core::StatusCode::kUnavailable, "transaction lost") : c.Exec("COMMIT");
  if (commit.ok()) {
    ++stat_transactions_;
    return;
  }
  if (!broken && !c.ok()) {
    // COMMIT was sent and its answer lost: it may have committed. A retry
    // could apply an operation twice (a session created twice fails as
    // "exists"), so the outcome is reported as unknown instead.
    for (size_t i = 0; i < ops.size(); ++i) {
      if (results[i].ok()) results[i] = UnknownOutcome(commit);
    }
    return;
  }
  if (c.ok()) (void)c.Exec("ROLLBACK");
  // Nothing of this transaction is stored: run each op again on its own
  // (reconnecting first if the connection went).
  for (size_t i = 0; i < ops.size(); ++i) {
    if (!ops[i].precheck.ok()) continue;
    ++stat_retried_;
    results[i] = ApplyAlone(ops[i]);
  }
}

}  // namespace seamnav::storage
