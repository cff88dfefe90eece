// seamnav's persistent store: indoor maps, per-device calibration, sessions,
// their raw sensor batches and estimated tracks. `Store` is the interface,
// with two implementations that Store::Open picks by StoreOptions::path:
//  - SqliteStore (sqlite_store.h), the default: one SQLite file (schema and
//    units: schema.h, schema.cc, records.h);
//  - PostgresStore (postgres_store.h) for a postgresql:// or postgres:// URI:
//    the same tables and migration numbering in an existing PostgreSQL
//    database (postgres_schema.h), through libpq.
// Both keep the contract below; postgres_store.h lists where PostgreSQL's
// behaviour differs in detail (reconnecting, a COMMIT whose answer was
// lost, TEXT that must be UTF-8).
//
// Leases. Several server processes (replicas) may share one database; a
// session is driven by one of them at a time, the holder of its lease. Each
// replica has a `replicas` row that its Heartbeat keeps alive (expires_unix_ms
// in the future); a session's lease_holder names a replica and its
// lease_token counts the acquisitions. AcquireLease takes the lease when it
// is free, already the caller's, or held by a replica whose heartbeat has
// expired (or that is gone), and increments the token; the holder passes the
// token with its writes (BatchWrite::lease_token, SaveSnapshot), and a write
// whose token is no longer the session's is refused (IsLeaseLost). So two
// replicas never both write a session, whatever their clocks say: liveness
// (when a dead replica's sessions may move) depends on the heartbeat expiry
// and on the replicas' clocks agreeing to well within the lease time;
// safety (no double writes) depends on the token only.
//
// Threads. A Store is thread-safe: every method may be called from any
// thread concurrently.
//  - Reads run on the calling thread, on one of `read_connections` pooled
//    connections (SQLite's WAL, or PostgreSQL's MVCC, lets them proceed while
//    the writer writes); each read is one snapshot. With ":memory:" the reads
//    share the writer's connection (a private in-memory database has only
//    one) and wait for its transaction.
//  - Writes are queued and applied, in the order they were queued, by ONE
//    writer thread that groups them into transactions: it keeps taking queued
//    operations into the open transaction and commits when the queue is
//    empty, when the transaction has been open for max_batch_delay, or when
//    it holds max_rows_per_txn rows. Each operation runs inside its own
//    SAVEPOINT, so a failing operation is undone alone and never fails the
//    others; should the whole transaction fail (e.g. COMMIT), each of its
//    operations is retried in a transaction of its own.
//  - `done` callbacks are called exactly once per operation, always on the
//    writer thread (never inline in the queuing call), in queue order, after
//    the operation's transaction committed (OK) or after it was undone (the
//    error). They must be quick and must not throw (an exception is
//    swallowed); they may queue further writes, but Flush() and the *Sync
//    wrappers refuse (FAILED_PRECONDITION) to run there, as they would wait
//    for the thread they are running on.
//
// Durability. An OK callback means committed. SQLite: with WAL and
// synchronous=NORMAL the data survives a crash or SIGKILL of the process; a
// power loss or OS crash may lose the last commits (never corrupts the file).
// PostgreSQL: synchronous_commit=on, so the commit is in the server's WAL on
// disk and survives a crash of this process or of the database server.
//
// Errors (core::Status): INVALID_ARGUMENT for arguments refused before any
// SQL (and, on PostgreSQL, a URI libpq cannot parse or text that is not
// UTF-8); NOT_FOUND for an unknown session/building; FAILED_PRECONDITION for
// a duplicate batch (IsDuplicateBatch, the same on both), an existing
// session id, a closed session, a full queue, or a locked database/row;
// DATA_LOSS for I/O errors or a corrupt file; UNAVAILABLE (PostgreSQL) when
// the server cannot be reached or the connection is lost. Messages name the
// table and operation and carry the database's text (never a password).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/map/indoor_map.h"
#include "core/status.h"
#include "server/storage/records.h"

namespace seamnav::storage {

// Called once with the outcome of a queued write (see the file comment).
using Callback = std::function<void(core::Status)>;

// True for the status AppendBatch reports for a sequence <= the session's
// last_sequence (that batch, or a later one, is already stored).
bool IsDuplicateBatch(const core::Status& status);
// True for a fenced write refused because the session's lease moved on, and
// for AcquireLease refused because another live replica holds the lease.
bool IsLeaseLost(const core::Status& status);
bool IsLeaseHeld(const core::Status& status);

// True for a PostgreSQL connection URI (postgresql://... or postgres://...):
// the paths Store::Open gives to PostgresStore.
bool IsPostgresUri(std::string_view path);
// `path` for logs and messages: a PostgreSQL URI with its password (in the
// user info or a password= parameter) replaced by "***"; a file path as is.
std::string DescribeStorePath(std::string_view path);

struct StoreOptions {
  // Where the data is (migrated to the latest schema at open):
  //  - a PostgreSQL URI, postgresql://[user[:password]@][host][:port]/dbname
  //    [?param=value...] (libpq's syntax, e.g. ?host=/run/postgresql for a
  //    socket directory; postgres:// works too): an existing database;
  //  - otherwise an SQLite file path (created if missing), or ":memory:"
  //    (tests: a private database gone when the Store is).
  std::string path{};
  // Longest a write transaction stays open collecting queued operations
  // while the queue never empties (bounds the latency a steady stream of
  // writes adds to each callback). >= 0; 0 commits after every operation.
  std::chrono::microseconds max_batch_delay{2000};
  // Rows (a batch counts 1 + its points, a building 1 + its elements) after
  // which the transaction commits even if more is queued. >= 1.
  size_t max_rows_per_txn = 20000;
  // Operations waiting for the writer beyond which new writes are refused
  // (FAILED_PRECONDITION, through their callback): backpressure rather than
  // unbounded memory when the disk cannot keep up. >= 1.
  size_t max_queued_ops = 100000;
  // Pooled read connections, >= 1 (SQLite: file databases only; PostgreSQL:
  // connections besides the writer's).
  int read_connections = 2;
  // SQLite page cache per connection, KiB (grows as used), >= 64. Unused by
  // PostgreSQL (the server's shared_buffers). Small on purpose: a commit in
  // which SQLite's B-tree balancing renumbered pages (it parks one at the
  // page number after the 1 GiB lock byte; the interleaved inserts of many
  // sessions split pages often) ends by scanning the whole hash
  // table of the writer's cache, one division per slot in SQLite 3.40, so
  // a commit costs more the larger the cache (BENCHMARKS.md: 32 MiB spent
  // 7% of the server's CPU there); and a reader's cache is dropped whenever
  // a write came between its reads. Pages the cache misses come from the
  // operating system's.
  int64_t cache_size_kib = 4096;
  // How long SQLite waits for a lock held by another process, >= 0. For
  // PostgreSQL: the writer's lock_timeout (a row lock another client holds).
  std::chrono::milliseconds busy_timeout{5000};
  // Wall clock for received_unix_ms, imported_unix_ms and the zero defaults
  // of created_unix_ms / updated_unix_ms. Empty: the system clock.
  std::function<int64_t()> clock_unix_ms{};

  core::Status Validate() const;
};

// Counters since Open (for metrics and tests); a consistent-enough snapshot.
struct StoreStats {
  uint64_t transactions = 0;     // committed write transactions
  uint64_t ops_ok = 0;           // operations whose callback got OK
  uint64_t ops_failed = 0;       // operations whose callback got an error
  uint64_t rows_written = 0;     // rows of the OK operations
  uint64_t max_ops_per_txn = 0;  // largest transaction, in operations
  uint64_t retried_ops = 0;      // operations re-run alone after a transaction failed
  size_t queued = 0;             // operations waiting now
};

// The store's interface: what the service needs from persistence, whatever
// the database behind it. Store::Open picks the implementation (PostgreSQL
// for a postgresql:// or postgres:// URI, SQLite for a file path or
// ":memory:"). Every implementation keeps the contract of the
// file comment: thread-safe; reads on the calling thread; writes queued,
// applied in queue order and grouped into transactions; `done` once per
// write, after its commit, never inline in the queuing call.
class Store {
 public:
  // Opens (creating an SQLite file if missing; migrating either) the
  // database named by options.path. INVALID_ARGUMENT for bad options; the
  // database's error otherwise (UNAVAILABLE: PostgreSQL cannot be reached).
  static core::StatusOr<std::unique_ptr<Store>> Open(const StoreOptions& options);

  Store() = default;
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;
  // Applies everything still queued (calling its callbacks) and closes. No
  // method may be called concurrently with or after the destructor.
  virtual ~Store() = default;

  // ---- Reads (blocking, on the calling thread) -----------------------------

  // NOT_FOUND if absent.
  virtual core::StatusOr<SessionRecord> LoadSession(std::string_view session_id) const = 0;
  // Newest first; see SessionFilter.
  virtual core::StatusOr<std::vector<SessionRecord>> ListSessions(
      const SessionFilter& filter) const = 0;
  // Raw batches with sequence > after_sequence in sequence order, at most
  // `limit` (0 = all). NOT_FOUND for an unknown session.
  virtual core::StatusOr<std::vector<BatchRow>> LoadBatches(std::string_view session_id,
                                                            int64_t after_sequence = 0,
                                                            size_t limit = 0) const = 0;
  // Track points with t_ns in [t_from_ns, t_to_ns) (a missing bound is
  // open), in seq order, seq and batch_sequence filled. NOT_FOUND for an
  // unknown session.
  virtual core::StatusOr<std::vector<TrackPointRow>> LoadTrack(
      std::string_view session_id, std::optional<int64_t> t_from_ns = std::nullopt,
      std::optional<int64_t> t_to_ns = std::nullopt) const = 0;
  // nullopt when the device has no row.
  virtual core::StatusOr<std::optional<DeviceRecord>> LoadDevice(
      std::string_view device_id) const = 0;
  // Every building, id ascending (e.g. to build the core::map::Map at
  // start). source_geojson only when asked for (it can be large).
  virtual core::StatusOr<std::vector<StoredBuilding>> LoadBuildings(
      bool include_source_geojson = false) const = 0;
  // One building with its source GeoJSON; NOT_FOUND if absent.
  virtual core::StatusOr<StoredBuilding> LoadBuilding(std::string_view building_id) const = 0;
  // Id, name, origin and element counts of every building, id ascending.
  virtual core::StatusOr<std::vector<BuildingSummary>> ListBuildings() const = 0;
  // Every API key, revoked ones included, by tenant, then creation.
  virtual core::StatusOr<std::vector<ApiKeyRecord>> LoadApiKeys() const = 0;

  // ---- Writes (queued; `done` as in the file comment; may be empty) --------

  // Inserts the session (see SessionRecord for the fields it takes).
  // FAILED_PRECONDITION if the id exists.
  virtual void CreateSession(SessionRecord session, Callback done) = 0;
  // Atomically: the raw batch, its points (seq continuing from the session's
  // point_count) and the session's last_sequence = sequence, point_count,
  // first_t_ns (if unset) and last_t_ns = last_t_ns. A sequence <= the
  // session's last_sequence is refused (IsDuplicateBatch), so a batch is never
  // applied twice; gaps are allowed. Queue a session's batches from one
  // thread, in sequence order (writes apply in queue order). NOT_FOUND for an
  // unknown session, FAILED_PRECONDITION for a closed one, or (a fenced
  // write) for a stale lease token (IsLeaseLost). first_t_ns <= last_t_ns;
  // lat/lon finite when present. received_unix_ms is the store's clock.
  virtual void AppendBatch(BatchWrite batch, Callback done) = 0;
  // Unfenced (lease_token 0).
  void AppendBatch(std::string session_id, int64_t sequence, std::string payload,
                   std::vector<TrackPointRow> points, int64_t first_t_ns, int64_t last_t_ns,
                   Callback done);
  // Sets closed_unix_ms (closing again keeps the first time). A closed
  // session takes no more batches. NOT_FOUND for an unknown session.
  virtual void CloseSession(std::string session_id, int64_t closed_unix_ms, Callback done) = 0;
  // Inserts or replaces the device's row.
  virtual void SaveDevice(DeviceRecord device, Callback done) = 0;
  // Validates (core::map::ValidateMap) and inserts the building, replacing
  // one with the same id (all its levels, rooms, doors and corridors).
  // imported_unix_ms is the store's clock at the call.
  virtual void SaveBuilding(core::map::Building building, std::string source_geojson,
                            std::string tenant_id, Callback done) = 0;
  // Inserts a key (created_unix_ms 0: the store's clock). FAILED_PRECONDITION
  // for an existing key_id or secret_sha256.
  virtual void SaveApiKey(ApiKeyRecord key, Callback done) = 0;
  // Sets revoked_unix_ms unless already set; NOT_FOUND for an unknown key.
  virtual void RevokeApiKey(std::string key_id, int64_t revoked_unix_ms, Callback done) = 0;
  // Deletes the session with its raw batches and track points (sessions
  // reprocessed from it keep their own rows, reprocessed_from cleared).
  // NOT_FOUND for an unknown session.
  virtual void DeleteSession(std::string session_id, Callback done) = 0;

  // ---- Leases and snapshots (see "Leases" in the file comment) ---------------

  // Inserts or refreshes the replica's row (host and started_unix_ms are
  // kept from the first); forgets replicas expired for a day.
  virtual void Heartbeat(ReplicaRecord replica, Callback done) = 0;
  // Takes the session's lease for replica_id (free, its own, or its holder's
  // heartbeat expired before now_unix_ms): the new token and last_sequence.
  // NOT_FOUND for an unknown session; FAILED_PRECONDITION (IsLeaseHeld,
  // naming the holder) while another live replica holds it.
  using LeaseCallback = std::function<void(core::StatusOr<LeaseGrant>)>;
  virtual void AcquireLease(std::string session_id, std::string replica_id, int64_t now_unix_ms,
                            LeaseCallback done) = 0;
  // Frees the lease if replica_id still holds it with `token` (else nothing).
  virtual void ReleaseLease(std::string session_id, std::string replica_id, int64_t token,
                            Callback done) = 0;
  // Deletes the replica's row and frees every lease it holds (a replica
  // shutting down: its sessions may move at once).
  virtual void RemoveReplica(std::string replica_id, Callback done) = 0;
  // Keeps `state` as the session's snapshot after batch `sequence` unless a
  // later one is kept. sequence <= the session's last_sequence
  // (FAILED_PRECONDITION otherwise); fenced by lease_token like AppendBatch
  // (0: unfenced). NOT_FOUND for an unknown session.
  virtual void SaveSnapshot(std::string session_id, int64_t sequence, int64_t lease_token,
                            std::string state, Callback done) = 0;
  // The session's latest snapshot (nullopt: none); NOT_FOUND for an unknown session.
  virtual core::StatusOr<std::optional<SnapshotRow>> LoadSnapshot(
      std::string_view session_id) const = 0;
  // Every replica row, id ascending.
  virtual core::StatusOr<std::vector<ReplicaRecord>> ListReplicas() const = 0;
  // Bytes stored per tenant and opening device key (the storage quotas).
  virtual core::StatusOr<std::vector<StorageUsage>> LoadStorageUsage() const = 0;

  // Synchronous forms: queue, then wait for the callback's status. For
  // tests and tools; not from a write callback (FAILED_PRECONDITION there).
  core::Status CreateSessionSync(SessionRecord session);
  core::Status AppendBatchSync(std::string session_id, int64_t sequence, std::string payload,
                               std::vector<TrackPointRow> points, int64_t first_t_ns,
                               int64_t last_t_ns);
  core::Status CloseSessionSync(std::string session_id, int64_t closed_unix_ms);
  core::Status SaveDeviceSync(DeviceRecord device);
  core::Status SaveBuildingSync(core::map::Building building, std::string source_geojson,
                                std::string tenant_id = "default");
  core::Status SaveApiKeySync(ApiKeyRecord key);
  core::Status RevokeApiKeySync(std::string key_id, int64_t revoked_unix_ms);
  core::Status DeleteSessionSync(std::string session_id);
  core::Status HeartbeatSync(ReplicaRecord replica);
  // AcquireLease, waiting for the grant. PostgreSQL runs it at once on a
  // pooled connection (one statement, a transaction of its own) rather than
  // behind this store's queued writes, so a resume does not wait for other
  // sessions' batches; writes this store queued earlier for the session
  // apply after it, and being fenced by the older token they are refused.
  virtual core::StatusOr<LeaseGrant> AcquireLeaseSync(std::string session_id,
                                                      std::string replica_id, int64_t now_unix_ms);
  core::Status ReleaseLeaseSync(std::string session_id, std::string replica_id, int64_t token);
  core::Status RemoveReplicaSync(std::string replica_id);
  core::Status SaveSnapshotSync(std::string session_id, int64_t sequence, int64_t lease_token,
                                std::string state);

  // Waits until every write queued before the call has committed (or failed)
  // and its callback returned. FAILED_PRECONDITION from a write callback.
  virtual core::Status Flush() = 0;

  virtual StoreStats stats() const = 0;
  virtual const StoreOptions& options() const = 0;

 protected:
  // True on the thread that runs the write callbacks (where waiting for a
  // write would wait for itself).
  virtual bool OnCallbackThread() const = 0;

 private:
  core::Status Wait(const std::function<void(Callback)>& submit);
};

}  // namespace seamnav::storage
