#include "server/storage/sqlite_store.h"

#include <exception>
#include <utility>

#include "server/storage/schema.h"
#include "server/storage/sqlite.h"
#include "server/storage/tables.h"

namespace seamnav::storage {

using core::Status;
using core::StatusOr;

// A connection and the mutex that gives one thread at a time its use.
struct SqliteStore::Connection {
  explicit Connection(Database database) : db(std::move(database)) {}
  Database db;
  std::mutex mu;
};

// Hands out idle connections; a caller waits when all are in use.
class SqliteStore::ReadPool {
 public:
  ReadPool(std::vector<std::unique_ptr<Connection>> owned, std::vector<Connection*> connections)
      : owned_(std::move(owned)), idle_(std::move(connections)) {}

  class Lease {
   public:
    Lease(ReadPool* pool, Connection* connection)
        : pool_(pool), connection_(connection), lock_(connection->mu) {}
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease() {
      lock_.unlock();
      pool_->Return(connection_);
    }
    Database& db() { return connection_->db; }

   private:
    ReadPool* pool_;
    Connection* connection_;
    std::unique_lock<std::mutex> lock_;  // the connection's own mutex (shared with the
                                         // writer when reads use its connection)
  };

  Connection* Take() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return !idle_.empty(); });
    Connection* connection = idle_.back();
    idle_.pop_back();
    return connection;
  }

 private:
  void Return(Connection* connection) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      idle_.push_back(connection);
    }
    cv_.notify_one();
  }

  std::vector<std::unique_ptr<Connection>> owned_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Connection*> idle_;
};

SqliteStore::SqliteStore(const StoreOptions& options) : options_(options) {}

StatusOr<std::unique_ptr<SqliteStore>> SqliteStore::Open(const StoreOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const std::string context = "storage: open \"" + options.path + "\"";
  std::unique_ptr<SqliteStore> store(new SqliteStore(options));

  DatabaseOptions writer_options;
  writer_options.busy_timeout = options.busy_timeout;
  writer_options.cache_size_kib = options.cache_size_kib;
  StatusOr<Database> writer = Database::Open(options.path, writer_options);
  if (!writer.ok()) return Annotate(writer.status(), "storage");
  store->writer_ = std::make_unique<Connection>(std::move(writer).value());
  if (Status s = Migrate(store->writer_->db); !s.ok()) return Annotate(s, context);

  std::vector<std::unique_ptr<Connection>> owned;
  std::vector<Connection*> readers;
  if (options.path == ":memory:") {
    // A private in-memory database exists only on its own connection.
    readers.push_back(store->writer_.get());
  } else {
    DatabaseOptions reader_options;
    reader_options.create = false;
    reader_options.query_only = true;
    reader_options.wal = false;  // the writer set it; it persists in the file
    reader_options.busy_timeout = options.busy_timeout;
    reader_options.cache_size_kib = options.cache_size_kib;
    for (int i = 0; i < options.read_connections; ++i) {
      StatusOr<Database> reader = Database::Open(options.path, reader_options);
      if (!reader.ok()) return Annotate(reader.status(), "storage: read connection");
      owned.push_back(std::make_unique<Connection>(std::move(reader).value()));
      readers.push_back(owned.back().get());
    }
  }
  store->readers_ = std::make_unique<ReadPool>(std::move(owned), std::move(readers));

  SqliteStore* raw = store.get();
  store->writer_thread_ = std::thread([raw] { raw->WriterLoop(); });
  return store;
}

SqliteStore::~SqliteStore() {
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    stop_ = true;
  }
  queue_cv_.notify_all();
  if (writer_thread_.joinable()) writer_thread_.join();
  readers_.reset();
  writer_.reset();
}

int64_t SqliteStore::NowUnixMs() const {
  if (options_.clock_unix_ms) return options_.clock_unix_ms();
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool SqliteStore::OnCallbackThread() const {
  return std::this_thread::get_id() == writer_thread_id_.load();
}

// ---------------------------------------------------------------------------
// Reads

template <typename T, typename Fn>
StatusOr<T> SqliteStore::Read(Fn&& fn) const {
  ReadPool::Lease lease(readers_.get(), readers_->Take());
  Database& db = lease.db();
  // One snapshot for all the statements of the read.
  StatusOr<Transaction> tx = Transaction::Begin(db, Transaction::Mode::kDeferred);
  if (!tx.ok()) return Annotate(tx.status(), "storage: read");
  StatusOr<T> result = fn(db);
  (void)tx->Commit();  // nothing was written; ending the snapshot cannot lose data
  return result;
}

StatusOr<SessionRecord> SqliteStore::LoadSession(std::string_view session_id) const {
  return Read<SessionRecord>([&](Database& db) { return tables::ReadSession(db, session_id); });
}

StatusOr<std::vector<SessionRecord>> SqliteStore::ListSessions(const SessionFilter& filter) const {
  return Read<std::vector<SessionRecord>>(
      [&](Database& db) { return tables::ReadSessions(db, filter); });
}

StatusOr<std::vector<BatchRow>> SqliteStore::LoadBatches(std::string_view session_id,
                                                         int64_t after_sequence,
                                                         size_t limit) const {
  return Read<std::vector<BatchRow>>(
      [&](Database& db) { return tables::ReadBatches(db, session_id, after_sequence, limit); });
}

StatusOr<std::vector<TrackPointRow>> SqliteStore::LoadTrack(std::string_view session_id,
                                                            std::optional<int64_t> t_from_ns,
                                                            std::optional<int64_t> t_to_ns) const {
  return Read<std::vector<TrackPointRow>>(
      [&](Database& db) { return tables::ReadTrack(db, session_id, t_from_ns, t_to_ns); });
}

StatusOr<std::optional<DeviceRecord>> SqliteStore::LoadDevice(std::string_view device_id) const {
  return Read<std::optional<DeviceRecord>>(
      [&](Database& db) { return tables::ReadDevice(db, device_id); });
}

StatusOr<std::vector<StoredBuilding>> SqliteStore::LoadBuildings(
    bool include_source_geojson) const {
  return Read<std::vector<StoredBuilding>>(
      [&](Database& db) { return tables::ReadBuildings(db, include_source_geojson); });
}

StatusOr<StoredBuilding> SqliteStore::LoadBuilding(std::string_view building_id) const {
  return Read<StoredBuilding>(
      [&](Database& db) { return tables::ReadBuilding(db, building_id, true); });
}

StatusOr<std::vector<BuildingSummary>> SqliteStore::ListBuildings() const {
  return Read<std::vector<BuildingSummary>>(
      [&](Database& db) { return tables::ReadBuildingSummaries(db); });
}

StatusOr<std::vector<ApiKeyRecord>> SqliteStore::LoadApiKeys() const {
  return Read<std::vector<ApiKeyRecord>>([&](Database& db) { return tables::ReadApiKeys(db); });
}

// ---------------------------------------------------------------------------
// Writes

void SqliteStore::Enqueue(Op op) {
  {
    std::lock_guard<std::mutex> lock(queue_mu_);
    if (op.precheck.ok() && queue_.size() >= options_.max_queued_ops) {
      op.precheck = core::FailedPrecondition(
          "storage: write queue full (" + std::to_string(queue_.size()) + " operations waiting)");
    }
    if (!op.precheck.ok()) op.apply = nullptr;  // frees the payload now
    queue_.push_back(std::move(op));
    ++enqueued_count_;
  }
  queue_cv_.notify_one();
}

void SqliteStore::CreateSession(SessionRecord session, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateNewSession(session);
  if (op.precheck.ok()) {
    if (session.created_unix_ms == 0) session.created_unix_ms = NowUnixMs();
    op.apply = [session = std::move(session)](Database& db) {
      return tables::InsertSession(db, session);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::AppendBatch(BatchWrite batch, Callback done) {
  batch.received_unix_ms = NowUnixMs();
  Op op;
  op.done = std::move(done);
  op.rows = 1 + batch.points.size();
  op.precheck = tables::ValidateBatch(batch);
  if (op.precheck.ok()) {
    // shared_ptr: std::function copies its target, a batch must not be copied.
    auto shared = std::make_shared<const tables::BatchWrite>(std::move(batch));
    op.apply = [shared](Database& c) { return tables::AppendBatch(c, *shared); };
  }
  Enqueue(std::move(op));
}

void SqliteStore::Heartbeat(ReplicaRecord replica, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateReplica(replica);
  if (op.precheck.ok()) {
    op.apply = [replica = std::move(replica)](Database& c) {
      return tables::UpsertReplica(c, replica);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::AcquireLease(std::string session_id, std::string replica_id, int64_t now_unix_ms,
                               LeaseCallback done) {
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
                now_unix_ms](Database& c) -> Status {
      StatusOr<LeaseGrant> result = tables::AcquireLease(c, session_id, replica_id, now_unix_ms);
      if (!result.ok()) return result.status();
      *grant = *result;
      return Status::Ok();
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::ReleaseLease(std::string session_id, std::string replica_id, int64_t token,
                               Callback done) {
  Op op;
  op.done = std::move(done);
  op.apply = [session_id = std::move(session_id), replica_id = std::move(replica_id), token](
                 Database& c) { return tables::ReleaseLease(c, session_id, replica_id, token); };
  Enqueue(std::move(op));
}

void SqliteStore::RemoveReplica(std::string replica_id, Callback done) {
  Op op;
  op.done = std::move(done);
  op.apply = [replica_id = std::move(replica_id)](Database& c) {
    return tables::RemoveReplica(c, replica_id);
  };
  Enqueue(std::move(op));
}

void SqliteStore::SaveSnapshot(std::string session_id, int64_t sequence, int64_t lease_token,
                               std::string state, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty() || sequence < 1) {
    op.precheck =
        core::InvalidArgument("session_snapshots: save: session_id must be set and sequence >= 1");
  } else {
    auto shared = std::make_shared<const std::string>(std::move(state));
    op.apply = [session_id = std::move(session_id), sequence, lease_token, shared,
                now = NowUnixMs()](Database& c) {
      return tables::UpsertSnapshot(c, session_id, sequence, lease_token, *shared, now);
    };
  }
  Enqueue(std::move(op));
}

StatusOr<std::optional<SnapshotRow>> SqliteStore::LoadSnapshot(std::string_view session_id) const {
  return Read<std::optional<SnapshotRow>>(
      [&](Database& c) { return tables::ReadSnapshot(c, session_id); });
}

StatusOr<std::vector<StorageUsage>> SqliteStore::LoadStorageUsage() const {
  return Read<std::vector<StorageUsage>>([&](Database& c) { return tables::ReadStorageUsage(c); });
}

StatusOr<std::vector<ReplicaRecord>> SqliteStore::ListReplicas() const {
  return Read<std::vector<ReplicaRecord>>([&](Database& c) { return tables::ReadReplicas(c); });
}

void SqliteStore::CloseSession(std::string session_id, int64_t closed_unix_ms, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty()) {
    op.precheck = core::InvalidArgument("sessions: close: session_id is empty");
  } else {
    op.apply = [session_id = std::move(session_id), closed_unix_ms](Database& db) {
      return tables::CloseSession(db, session_id, closed_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::SaveApiKey(ApiKeyRecord key, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateApiKey(key);
  if (op.precheck.ok()) {
    if (key.created_unix_ms == 0) key.created_unix_ms = NowUnixMs();
    op.apply = [key = std::move(key)](Database& db) { return tables::InsertApiKey(db, key); };
  }
  Enqueue(std::move(op));
}

void SqliteStore::DeleteSession(std::string session_id, Callback done) {
  Op op;
  op.done = std::move(done);
  if (session_id.empty()) {
    op.precheck = core::InvalidArgument("sessions: delete: session_id is empty");
  } else {
    op.apply = [session_id = std::move(session_id)](Database& db) {
      return tables::DeleteSession(db, session_id);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::RevokeApiKey(std::string key_id, int64_t revoked_unix_ms, Callback done) {
  Op op;
  op.done = std::move(done);
  if (key_id.empty()) {
    op.precheck = core::InvalidArgument("api_keys: revoke: key_id is empty");
  } else {
    op.apply = [key_id = std::move(key_id), revoked_unix_ms](Database& db) {
      return tables::RevokeApiKey(db, key_id, revoked_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::SaveDevice(DeviceRecord device, Callback done) {
  Op op;
  op.done = std::move(done);
  op.precheck = tables::ValidateDevice(device);
  if (op.precheck.ok()) {
    if (device.updated_unix_ms == 0) device.updated_unix_ms = NowUnixMs();
    op.apply = [device = std::move(device)](Database& db) {
      return tables::UpsertDevice(db, device);
    };
  }
  Enqueue(std::move(op));
}

void SqliteStore::SaveBuilding(core::map::Building building, std::string source_geojson,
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
    op.apply = [args](Database& db) {
      return tables::ReplaceBuilding(db, args->building, args->source_geojson, args->tenant_id,
                                     args->imported_unix_ms);
    };
  }
  Enqueue(std::move(op));
}

Status SqliteStore::Flush() {
  if (OnCallbackThread()) {
    return core::FailedPrecondition(
        "storage: Flush() from a storage callback would wait for itself");
  }
  std::unique_lock<std::mutex> lock(queue_mu_);
  const uint64_t target = enqueued_count_;
  done_cv_.wait(lock, [&] { return completed_count_ >= target; });
  return Status::Ok();
}

StoreStats SqliteStore::stats() const {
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

void SqliteStore::WriterLoop() {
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
    ops.clear();  // release payloads and callbacks before waiting again
    {
      std::lock_guard<std::mutex> lock(queue_mu_);
      completed_count_ += results.size();
    }
    done_cv_.notify_all();
  }
}

bool SqliteStore::TakeNext(Op& op, size_t rows_so_far,
                           std::chrono::steady_clock::time_point deadline, bool first) {
  std::lock_guard<std::mutex> lock(queue_mu_);
  if (queue_.empty()) return false;  // drained: commit now
  if (!first) {
    if (rows_so_far + queue_.front().rows > options_.max_rows_per_txn) return false;
    if (std::chrono::steady_clock::now() >= deadline) return false;
  }
  op = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

namespace {

Status CallApply(const std::function<Status(Database&)>& apply, Database& db) {
  try {
    return apply(db);
  } catch (const std::exception& e) {
    return core::FailedPrecondition(std::string("storage: write failed with an exception: ") +
                                    e.what());
  } catch (...) {
    return core::FailedPrecondition("storage: write failed with an exception");
  }
}

}  // namespace

Status SqliteStore::ApplyInSavepoint(Database& db, Op& op) {
  StatusOr<Savepoint> savepoint = Savepoint::Begin(db, "op");
  if (!savepoint.ok()) return savepoint.status();
  Status status = CallApply(op.apply, db);
  if (status.ok()) return savepoint->Release();
  (void)savepoint->RollbackTo();
  return status;
}

Status SqliteStore::ApplyAlone(Database& db, Op& op) {
  StatusOr<Transaction> tx = Transaction::Begin(db, Transaction::Mode::kImmediate);
  if (!tx.ok()) return Annotate(tx.status(), "storage");
  Status status = CallApply(op.apply, db);
  if (!status.ok()) return status;  // ~Transaction rolls back
  status = tx->Commit();
  if (status.ok()) ++stat_transactions_;
  return Annotate(status, "storage");
}

void SqliteStore::RunTransaction(std::vector<Op>& ops, std::vector<Status>& results) {
  std::lock_guard<std::mutex> connection_lock(writer_->mu);
  Database& db = writer_->db;
  const auto deadline = std::chrono::steady_clock::now() + options_.max_batch_delay;
  StatusOr<Transaction> tx = Transaction::Begin(db, Transaction::Mode::kImmediate);

  size_t rows = 0;
  bool broken = false;
  Op op;
  while (TakeNext(op, rows, deadline, ops.empty())) {
    rows += op.rows;
    Status status = op.precheck;
    if (status.ok()) status = tx.ok() ? ApplyInSavepoint(db, op) : Annotate(tx.status(), "storage");
    ops.push_back(std::move(op));
    results.push_back(std::move(status));
    if (!tx.ok()) break;  // report this op; the next transaction tries BEGIN again
    if (!db.InTransaction()) {
      // SQLite rolled everything back by itself (disk full, I/O error, ...).
      broken = true;
      break;
    }
  }
  if (!tx.ok()) return;

  Status commit =
      broken ? core::FailedPrecondition("transaction rolled back by SQLite") : tx->Commit();
  if (commit.ok()) {
    ++stat_transactions_;
    return;
  }
  (void)tx->Rollback();
  // Nothing of this transaction is stored: run each op again on its own, so
  // one op that breaks the transaction cannot fail the others.
  for (size_t i = 0; i < ops.size(); ++i) {
    if (!ops[i].precheck.ok()) continue;
    ++stat_retried_;
    results[i] = ApplyAlone(db, ops[i]);
  }
}

}  // namespace seamnav::storage
