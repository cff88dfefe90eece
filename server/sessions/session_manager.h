// The service's sessions without the transport: opening, resuming (from
// memory or rebuilt from storage), applying a batch and making it durable,
// idle eviction and draining. Speaks core::Status and the API's messages;
// no gRPC (the gRPC edge, server/navigation_service.cc, converts the status
// once, with ToGrpcStatus).
//
// Threads. Everything here is thread-safe. Batches of one session must come
// from one thread at a time (the stream's strand); a batch's answer is
// given once it is committed, from the store's writer thread.
//
// Sessions. A live session (engine in memory) is attached to at most one
// stream (StreamOwner). When its stream ends without end_of_walk the session
// stays resumable: in memory until idle_timeout (detached_timeout once its
// stream is gone), afterwards (or after a
// restart) rebuilt from its stored raw batches, which gives the same engine
// state because the engine is deterministic. Sessions past max_sessions are
// refused with RESOURCE_EXHAUSTED.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "core/navigator.h"
#include "core/status.h"
#include "proto/wire/batch_codec.h"
#include "seamnav/v1/navigation.pb.h"
#include "seamnav/v1/tracks.pb.h"
#include "server/sessions/auth.h"
#include "server/sessions/executor.h"
#include "server/sessions/map_catalog.h"
#include "server/sessions/quotas.h"
#include "server/storage/store.h"
#include "session/session_engine.h"

namespace spdlog {
class logger;
}

namespace seamnav::server {

// The "service" logger the session layer and the gRPC edge write to.
std::shared_ptr<spdlog::logger> ServiceLog();

struct ServiceOptions {
  int workers = 2;            // navigation pool threads
  int max_sessions = 10'000;  // live sessions (in memory)
  // Live sessions one tenant, or one API key, may hold (0: only max_sessions
  // limits them), so one client cannot take every slot. A resume that takes
  // a live session over counts nothing new.
  int max_sessions_per_tenant = 0;
  int max_sessions_per_key = 0;
  // Batches per second and bytes stored per tenant and per key
  // (server/sessions/quotas.h); a batch over one is refused in its update's
  // problem (RESOURCE_EXHAUSTED), an open over the storage quota refused.
  QuotaOptions quotas;
  // Stored sessions created more than this many days ago are deleted with
  // their raw batches and tracks (0: kept for ever), checked every
  // retention_sweep; a live session is never deleted.
  int retention_days = 0;
  std::chrono::seconds retention_sweep{600};
  int max_inflight_batches = 8;  // per stream
  std::chrono::seconds idle_timeout{300};
  // A session whose stream has gone (a client killed, a network cut) leaves
  // memory after this long without a resume, so abandoned sessions do not
  // hold max_sessions until idle_timeout; it stays resumable from storage.
  std::chrono::seconds detached_timeout{60};
  // Several replicas on one database (storage/store.h, "Leases"). This
  // process's replica id ("": kLocalReplicaId; the server passes
  // DefaultReplicaId); its
  // heartbeat keeps its leases for lease_time and is renewed every quarter
  // of it. A session on a replica that died moves after at most lease_time
  // (a replica that shuts down frees its sessions at once).
  std::string replica_id{};
  std::chrono::milliseconds lease_time{10'000};
  // A session's engine state is stored every this many batches (0: never),
  // so that a resume on another replica, or after a restart or an eviction,
  // replays only the batches after it.
  int snapshot_every = 60;
  core::NavigatorOptions navigator;  // defaults, before per-session overrides
  wire::DecodeLimits limits;
  // GetTrack: points per streamed chunk.
  int track_chunk_points = 2'000;
  // Largest batch applied, serialized bytes; a larger one is refused in the
  // update's problem and the stream goes on (the transport's own limit sits
  // above this one: see ServerOptions::max_message_bytes).
  size_t max_batch_bytes = 16 << 20;

  core::Status Validate() const;
};

// A latency histogram of fixed buckets, lock-free (for the metrics).
class LatencyHistogram {
 public:
  // Upper bounds of the buckets, seconds (the last bucket is +Inf).
  static constexpr double kBoundsS[] = {50e-6, 100e-6, 200e-6, 500e-6, 1e-3, 2e-3,
                                        5e-3,  10e-3,  20e-3,  50e-3,  0.1,  0.5};
  static constexpr size_t kBuckets = std::size(kBoundsS) + 1;

  void Add(std::chrono::nanoseconds d) {
    const double s = std::chrono::duration<double>(d).count();
    size_t b = 0;
    while (b < std::size(kBoundsS) && s > kBoundsS[b]) ++b;
    counts_[b].fetch_add(1, std::memory_order_relaxed);
    sum_ns_.fetch_add(d.count(), std::memory_order_relaxed);
  }
  uint64_t count(size_t bucket) const { return counts_[bucket].load(std::memory_order_relaxed); }
  double sum_s() const { return static_cast<double>(sum_ns_.load()) * 1e-9; }

 private:
  std::atomic<uint64_t> counts_[kBuckets]{};
  std::atomic<int64_t> sum_ns_{0};
};

struct ServiceCounters {
  std::atomic<int64_t> streams{0};
  std::atomic<int64_t> batches{0};
  std::atomic<int64_t> duplicates{0};
  std::atomic<int64_t> refused_batches{0};
  std::atomic<int64_t> rate_refusals{0};     // batches refused: batches per second
  std::atomic<int64_t> storage_refusals{0};  // batches and opens refused: bytes stored
  std::atomic<int64_t> dropped_samples{0};
  std::atomic<int64_t> sessions_opened{0};
  std::atomic<int64_t> sessions_resumed{0};
  std::atomic<int64_t> sessions_rebuilt{0};
  std::atomic<int64_t> sessions_evicted{0};
  std::atomic<int64_t> sessions_expired{0};  // deleted by the retention
  std::atomic<int64_t> lease_refusals{0};    // resumes refused: another replica holds it
  std::atomic<int64_t> leases_lost{0};       // sessions taken over by another replica
  std::atomic<int64_t> snapshots_saved{0};
  std::atomic<int64_t> snapshot_restores{0};  // rebuilds that started from a snapshot
  std::atomic<int64_t> replayed_batches{0};   // batches run again by rebuilds
  std::atomic<int64_t> samples{0};            // applied to navigators
  std::atomic<int64_t> points{0};             // track points produced
  std::atomic<int64_t> storage_errors{0};     // batches whose write failed
  LatencyHistogram navigate;                  // one batch through its engine
  LatencyHistogram commit;                    // a batch's write queued -> committed
};

// The stream a live session is attached to, as the session layer sees it.
class StreamOwner {
 public:
  virtual ~StreamOwner() = default;
  // Ends the stream with `status` after the answers already queued on it
  // (the session was resumed elsewhere: ABORTED; idle: DEADLINE_EXCEEDED).
  // Called with the session's lock held: must not call back into the manager.
  virtual void Abort(const core::Status& status) = 0;
};

class LiveSession;

// A fresh session id: 128 bits from the OS's CSPRNG (getrandom), as 32 hex
// digits; unpredictable from any number of earlier ids.
std::string NewSessionId();
// A fresh resume secret: 256 bits from the OS's CSPRNG, 64 hex digits.
std::string NewResumeSecret();
// The replica id a server takes unless told one. On PostgreSQL (replicas
// share the database): the host name (a pod's name on Kubernetes) and the
// port of its listen address, e.g. "seamnav-7d9f-x2k4:50051", so a process
// restarted in its place takes its sessions back at once, and two replicas
// on one host differ by port. On SQLite (one machine): "local", so whatever
// process opens the file next takes the sessions back at once.
std::string DefaultReplicaId(std::string_view db_path, std::string_view listen_address);
// The replica id on SQLite, and of a manager given none.
inline constexpr std::string_view kLocalReplicaId = "local";
// Wall-clock milliseconds since the Unix epoch.
int64_t NowUnixMs();

class SessionManager {
 public:
  SessionManager(const ServiceOptions& options, storage::Store* store, MapCatalog* maps,
                 session::DoorReader door_reader);
  ~SessionManager();

  // Stops accepting sessions (UNAVAILABLE), ends every attached stream with
  // UNAVAILABLE once what it applied has committed, and frees this
  // replica's leases, so its clients resume on another replica at once.
  void BeginDrain();
  bool draining() const { return draining_.load(); }
  // Saves every live session's device state, drops the sessions and frees
  // this replica's leases.
  void SaveAndDropAll();
  const std::string& replica_id() const { return replica_.replica_id; }

  // Opens a session attached to `stream`; fills *reply.
  // The session belongs to the principal's tenant (and, for a device key,
  // to that key); viewers may not open (PERMISSION_DENIED).
  core::Status Open(const Principal& principal, const v1::OpenSession& open,
                    const std::shared_ptr<StreamOwner>& stream, std::shared_ptr<LiveSession>* out,
                    v1::SessionOpened* reply);
  // Attaches a stored or live session to `stream`, aborting the stream it
  // was attached to; fills *reply (last_sequence: the last durable batch).
  // PERMISSION_DENIED, with nothing changed, without the session's resume
  // secret; NOT_FOUND for a session the principal does not see (another
  // tenant's, another device key's).
  core::Status Resume(const Principal& principal, const v1::ResumeSession& resume,
                      const std::shared_ptr<StreamOwner>& stream, std::shared_ptr<LiveSession>* out,
                      v1::SessionOpened* reply);
  // Deletes a stored session (admins of its tenant; NOT_FOUND for one the
  // principal does not see, PERMISSION_DENIED for other roles): a live one's
  // stream ends with ABORTED and it leaves memory, then its rows go.
  core::Status Delete(const Principal& principal, const std::string& session_id,
                      v1::DeleteSessionResponse* response);
  // The stream is gone: the session stays resumable (or is dropped when it ended).
  void Detach(const std::shared_ptr<LiveSession>& session, const StreamOwner* stream);

  // Applies one batch that arrived on `stream` and calls `done` exactly once:
  // inline with the update for a duplicate or a refused batch (the update's
  // `problem` says why), from the store's writer thread once an applied batch
  // is committed, or with an error that ends the stream (ABORTED: the
  // session was resumed on another stream; UNAVAILABLE: a write was lost).
  using BatchDone = std::function<void(core::StatusOr<v1::BatchUpdate>)>;
  void ApplyBatch(const std::shared_ptr<LiveSession>& session, const StreamOwner* stream,
                  const v1::SensorBatch& batch, BatchDone done);

  // Builds the engine of a stored session and runs its batches through it
  // (resume after a restart, ReprocessSession); on_batch (may be empty) sees
  // each stored batch with its update and the sample-time span it covered.
  // With from_snapshot (a resume; no overrides, no on_batch) the engine
  // starts from the session's stored snapshot when it has a usable one
  // (SessionEngine::Restore; otherwise, e.g. after a map re-import, all its
  // batches run) and only the batches after it run; *batches counts the
  // batches run.
  using BatchFn = std::function<void(storage::BatchRow& row, v1::BatchUpdate& update,
                                     int64_t first_t_ns, int64_t last_t_ns)>;
  core::StatusOr<std::unique_ptr<session::SessionEngine>> Rebuild(
      const storage::SessionRecord& record, const v1::NavigatorOverrides* overrides,
      const BatchFn& on_batch, int64_t* batches, bool from_snapshot = false);

  ThreadPool& pool() { return *pool_; }
  Timer& timer() { return *timer_; }
  storage::Store& store() { return *store_; }
  MapCatalog& maps() { return *maps_; }
  const ServiceOptions& options() const { return options_; }
  ServiceCounters& counters() { return counters_; }
  // Retention: deletes up to `max` stored sessions created before
  // now_unix_ms - retention_days (all tenants; live ones, here or leased
  // to another live replica, are skipped);
  // returns how many. Does nothing when retention_days is 0.
  core::StatusOr<int> ExpireSessions(int64_t now_unix_ms, size_t max = 1000);
  int live_sessions() const;
  const Quotas& quotas() const { return quotas_; }
  // RESOURCE_EXHAUSTED naming the limit when one more live session would pass
  // max_sessions, max_sessions_per_tenant or max_sessions_per_key.
  core::Status RoomForOneMore(const Principal& principal) const;

 private:
  void Reap();
  void RetentionSweep();
  void Heartbeat();
  // Reads the stored bytes per tenant and key for the storage quotas.
  void RefreshUsage();
  // Takes the session's lease for this replica; UNAVAILABLE (retry) while
  // another live replica holds it.
  core::StatusOr<storage::LeaseGrant> AcquireLease(const std::string& session_id);
  // Frees the session's lease (queued) if it holds one. Precondition: its mu held.
  void ReleaseLease(LiveSession& session);
  // The session's map is its tenant's (MapCatalog::map).
  core::StatusOr<session::SessionParams> ParamsFor(const v1::OpenSession& open,
                                                   const std::string& initial_state,
                                                   const std::string& tenant_id) const;
  void SaveDevice(LiveSession& session);

  ServiceOptions options_;
  storage::Store* store_;
  MapCatalog* maps_;
  session::DoorReader door_reader_;
  std::unique_ptr<ThreadPool> pool_;
  std::unique_ptr<Timer> timer_;
  ServiceCounters counters_;
  std::atomic<bool> draining_{false};
  std::atomic<bool> stopping_{false};
  storage::ReplicaRecord replica_;
  Quotas quotas_;

  mutable std::mutex sessions_mu_;
  std::map<std::string, std::shared_ptr<LiveSession>> sessions_;
};

}  // namespace seamnav::server
