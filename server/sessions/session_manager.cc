#include "server/sessions/session_manager.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "proto/wire/batch_pack.h"
#include "server/sessions/canonical_code.h"
#include "server/sessions/secrets.h"
#include "server/sessions/tracks.h"

namespace seamnav::server {

using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------------ helpers

namespace {

// The device state a session starts from, stored with the session so that a
// rebuild starts from the same state: "key=value" lines.
struct InitialState {
  std::optional<std::string> mag_calibration;
  std::optional<double> step_length_m;
  double step_length_confidence = 0.0;

  std::string Encode() const {
    std::string out;
    if (mag_calibration) out += "mag_calibration=" + *mag_calibration + "\n";
    if (step_length_m) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "step_length_m=%.17g\nstep_length_confidence=%.17g\n",
                    *step_length_m, step_length_confidence);
      out += buf;
    }
    return out;
  }
  static InitialState Decode(const std::string& text) {
    InitialState s;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      const auto eq = line.find('=');
      if (eq == std::string::npos) continue;
      const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
      if (key == "mag_calibration") s.mag_calibration = value;
      if (key == "step_length_m") s.step_length_m = std::strtod(value.c_str(), nullptr);
      if (key == "step_length_confidence") {
        s.step_length_confidence = std::strtod(value.c_str(), nullptr);
      }
    }
    return s;
  }
};

// The sample-time span a batch covered, for the sessions table: from the
// engine's last sample before it (or the batch's t0) to its last sample.
std::pair<int64_t, int64_t> BatchSpan(int64_t before_ns, int64_t t0_ns, int64_t last_ns) {
  const int64_t first = std::min(before_ns == 0 ? t0_ns : before_ns, last_ns);
  return {first, std::max(first, last_ns)};
}

}  // namespace

std::shared_ptr<spdlog::logger> ServiceLog() {
  static auto logger = [] {
    auto l = spdlog::get("service");
    if (!l) l = spdlog::default_logger()->clone("service");
    return l;
  }();
  return logger;
}

std::string NewSessionId() { return RandomHex(16); }

std::string NewResumeSecret() { return RandomHex(32); }

namespace {

std::string HostName() {
  char host[256] = {0};
  if (gethostname(host, sizeof host - 1) != 0) return "";
  return host;
}

}  // namespace

std::string DefaultReplicaId(std::string_view db_path, std::string_view listen_address) {
  if (!storage::IsPostgresUri(db_path)) return std::string(kLocalReplicaId);
  std::string host = HostName();
  if (host.empty()) host = "seamnav";
  const size_t colon = listen_address.rfind(':');
  if (colon == std::string_view::npos) return host;
  return host + ":" + std::string(listen_address.substr(colon + 1));
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

core::Status ServiceOptions::Validate() const {
  if (workers < 1 || workers > 256) return core::InvalidArgument("workers must be in [1, 256]");
  if (max_sessions < 1) return core::InvalidArgument("max_sessions must be >= 1");
  if (max_sessions_per_tenant < 0) {
    return core::InvalidArgument("max_sessions_per_tenant must be >= 0 (0: no limit)");
  }
  if (max_sessions_per_key < 0) {
    return core::InvalidArgument("max_sessions_per_key must be >= 0 (0: no limit)");
  }
  if (retention_days < 0 || retention_days > 36'500) {
    return core::InvalidArgument("retention_days must be in [0, 36500] (0: keep for ever)");
  }
  if (retention_sweep.count() < 1) return core::InvalidArgument("retention_sweep must be >= 1 s");
  if (max_inflight_batches < 1 || max_inflight_batches > 1024) {
    return core::InvalidArgument("max_inflight_batches must be in [1, 1024]");
  }
  if (idle_timeout.count() < 1) return core::InvalidArgument("idle_timeout must be >= 1 s");
  if (detached_timeout.count() < 1) {
    return core::InvalidArgument("detached_timeout must be >= 1 s");
  }
  if (track_chunk_points < 1) return core::InvalidArgument("track_chunk_points must be >= 1");
  if (lease_time.count() < 100 || lease_time.count() > 3'600'000) {
    return core::InvalidArgument("lease_time must be in [100 ms, 1 h]");
  }
  if (snapshot_every < 0) return core::InvalidArgument("snapshot_every must be >= 0 (0: never)");
  if (!replica_id.empty()) {
    if (auto s = session::CheckIdentifier(replica_id, "replica_id"); !s.ok()) return s;
  }
  if (auto s = quotas.Validate(); !s.ok()) return s;
  if (max_batch_bytes < 1024) return core::InvalidArgument("max_batch_bytes must be >= 1024");
  if (auto s = navigator.Validate(); !s.ok())
    return core::InvalidArgument("navigator: " + s.message());
  if (auto s = limits.Validate(); !s.ok()) return core::InvalidArgument("limits: " + s.message());
  return core::Status::Ok();
}

// ------------------------------------------------------------ live sessions

class LiveSession {
 public:
  std::string id;
  v1::OpenSession open;
  std::optional<std::string> resume_secret_sha256;  // as stored
  std::string tenant_id = kDefaultTenant;
  std::optional<std::string> owner_key_id;  // the device key that opened it
  std::string held_by_key;  // the key that opened it or rebuilt it from storage ("": none)

  std::mutex mu;  // guards everything below
  std::unique_ptr<session::SessionEngine> engine;
  uint64_t applied_seq = 0;  // applied to the engine and queued to the store
  uint64_t durable_seq = 0;  // committed
  bool broken = false;       // a write failed after apply: rebuild from storage
  bool closed = false;
  std::weak_ptr<StreamOwner> stream;
  Clock::time_point last_activity = Clock::now();
  // The lease this replica holds on the session (storage/store.h, "Leases"):
  // its fencing token, and whether it is held now (freed when the stream
  // goes; taken again by a resume).
  int64_t lease_token = 0;
  bool leased = false;
};

// ------------------------------------------------------------ the manager

SessionManager::SessionManager(const ServiceOptions& options, storage::Store* store,
                               MapCatalog* maps, session::DoorReader door_reader)
    : options_(options),
      store_(store),
      maps_(maps),
      door_reader_(std::move(door_reader)),
      pool_(std::make_unique<ThreadPool>(options.workers)),
      timer_(std::make_unique<Timer>()),
      quotas_(options.quotas) {
  replica_.replica_id =
      options_.replica_id.empty() ? std::string(kLocalReplicaId) : options_.replica_id;
  replica_.host = HostName();
  replica_.started_unix_ms = NowUnixMs();
  // Queued before any session's write, so it commits first.
  Heartbeat();
  ServiceLog()->info("replica {}: leases last {} ms, snapshots every {} batches",
                     replica_.replica_id, options_.lease_time.count(), options_.snapshot_every);
  timer_->After(std::chrono::seconds(1), [this] { Reap(); });
  if (options_.quotas.limits_storage()) RefreshUsage();
  if (options_.retention_days > 0) {
    timer_->After(std::chrono::seconds(10), [this] { RetentionSweep(); });
  }
}

SessionManager::~SessionManager() {
  stopping_ = true;
  timer_.reset();  // joins: no Reap runs any more
  pool_.reset();   // finishes the queued work while the sessions still exist
}

core::Status SessionManager::RoomForOneMore(const Principal& principal) const {
  std::lock_guard<std::mutex> lock(sessions_mu_);
  if (static_cast<int>(sessions_.size()) >= options_.max_sessions) {
    return core::ResourceExhausted("session limit reached (" +
                                   std::to_string(options_.max_sessions) + " live sessions)");
  }
  const bool per_tenant = options_.max_sessions_per_tenant > 0;
  const bool per_key = options_.max_sessions_per_key > 0 && !principal.key_id.empty();
  if (!per_tenant && !per_key) return core::Status::Ok();
  int tenant = 0, key = 0;
  for (const auto& [id, live] : sessions_) {
    tenant += live->tenant_id == principal.tenant_id;
    key += per_key && live->held_by_key == principal.key_id;
  }
  if (per_tenant && tenant >= options_.max_sessions_per_tenant) {
    return core::ResourceExhausted("tenant " + principal.tenant_id + " holds " +
                                   std::to_string(tenant) +
                                   " live sessions (the limit per tenant, " +
                                   std::to_string(options_.max_sessions_per_tenant) + ")");
  }
  if (per_key && key >= options_.max_sessions_per_key) {
    return core::ResourceExhausted("key " + principal.key_id + " holds " + std::to_string(key) +
                                   " live sessions (the limit per key, " +
                                   std::to_string(options_.max_sessions_per_key) + ")");
  }
  return core::Status::Ok();
}

int SessionManager::live_sessions() const {
  std::lock_guard<std::mutex> lock(sessions_mu_);
  return static_cast<int>(sessions_.size());
}

void SessionManager::BeginDrain() {
  if (draining_.exchange(true)) return;
  std::vector<std::shared_ptr<LiveSession>> live;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    for (auto& [id, s] : sessions_) live.push_back(s);
  }
  for (auto& s : live) {
    std::lock_guard<std::mutex> lock(s->mu);
    if (auto stream = s->stream.lock()) {
      stream->Abort(core::Unavailable("the server is shutting down; resume the session"));
    }
    s->stream.reset();
    s->leased = false;
  }
  // What the streams applied commits before the leases go (a write queued
  // after this is fenced off once another replica takes the session).
  store_->RemoveReplica(replica_.replica_id, nullptr);
  (void)store_->Flush();
  if (!live.empty()) {
    ServiceLog()->info("replica {} draining: {} sessions freed for other replicas",
                       replica_.replica_id, live.size());
  }
}

void SessionManager::SaveAndDropAll() {
  std::map<std::string, std::shared_ptr<LiveSession>> sessions;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions.swap(sessions_);
  }
  for (auto& [id, s] : sessions) {
    std::lock_guard<std::mutex> lock(s->mu);
    SaveDevice(*s);
    s->leased = false;  // all of them, below
  }
  store_->RemoveReplica(replica_.replica_id, nullptr);
  (void)store_->Flush();
}

void SessionManager::Heartbeat() {
  // A draining replica has freed its leases and lets its row expire.
  if (stopping_ || draining_) return;
  const int64_t now = NowUnixMs();
  replica_.heartbeat_unix_ms = now;
  replica_.expires_unix_ms = now + options_.lease_time.count();
  store_->Heartbeat(replica_, [id = replica_.replica_id](core::Status s) {
    if (!s.ok()) ServiceLog()->error("replica {}: heartbeat failed: {}", id, s.ToString());
  });
  if (!stopping_) timer_->After(options_.lease_time / 4, [this] { Heartbeat(); });
}

core::StatusOr<storage::LeaseGrant> SessionManager::AcquireLease(const std::string& session_id) {
  auto grant = store_->AcquireLeaseSync(session_id, replica_.replica_id, NowUnixMs());
  if (grant.ok() || !storage::IsLeaseHeld(grant.status())) return grant;
  counters_.lease_refusals++;
  ServiceLog()->info("session {}: resume refused here: {}", session_id, grant.status().message());
  // Its replica is alive, or died less than lease_time ago: try again.
  return core::Unavailable(grant.status().message() + "; retry (leases last " +
                           std::to_string(options_.lease_time.count()) + " ms)");
}

void SessionManager::ReleaseLease(LiveSession& session) {
  if (!session.leased) return;
  session.leased = false;
  store_->ReleaseLease(session.id, replica_.replica_id, session.lease_token,
                       [id = session.id](core::Status s) {
                         if (!s.ok()) ServiceLog()->warn("session {}: {}", id, s.ToString());
                       });
}

void SessionManager::SaveDevice(LiveSession& session) {
  // Precondition: session.mu held.
  if (session.engine == nullptr || session.broken || session.open.fresh_device()) return;
  storage::DeviceRecord device;
  device.device_id = DeviceKey(session.tenant_id, session.open.device_id());
  if (auto text = session.engine->ExportMagCalibration()) {
    auto cal = core::calib::MagCalibration::Import(*text);
    if (cal.ok()) device.mag_calibration = *cal;
  }
  if (session.engine->step_length_confidence() > 0) {
    device.step_length_m = session.engine->step_length_m();
    device.step_length_confidence = session.engine->step_length_confidence();
  }
  if (!device.mag_calibration && !device.step_length_m) return;
  store_->SaveDevice(std::move(device), nullptr);
}

core::StatusOr<session::SessionParams> SessionManager::ParamsFor(
    const v1::OpenSession& open, const std::string& initial_state,
    const std::string& tenant_id) const {
  session::SessionParams params;
  params.navigator = options_.navigator;
  params.limits = options_.limits;
  if (auto s = session::ParamsFromOpen(open, &params); !s.ok()) return s;
  const InitialState state = InitialState::Decode(initial_state);
  params.mag_calibration = state.mag_calibration;
  params.step_length_m = state.step_length_m;
  params.step_length_confidence = state.step_length_confidence;
  params.map = maps_->map(tenant_id);
  params.door_reader = door_reader_;
  return params;
}

core::Status SessionManager::Open(const Principal& principal, const v1::OpenSession& open,
                                  const std::shared_ptr<StreamOwner>& stream,
                                  std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply) {
  if (draining_) return core::Unavailable("the server is shutting down");
  if (!principal.may_stream()) {
    return core::PermissionDenied("a " + std::string(RoleName(principal.role)) +
                                  " key cannot open sessions (device or admin keys can)");
  }
  if (auto s = RoomForOneMore(principal); !s.ok()) return s;
  const std::optional<std::string> owner_key =
      principal.role == Role::kDevice ? std::optional<std::string>(principal.key_id) : std::nullopt;
  if (auto refused = quotas_.AdmitSession(principal.tenant_id, owner_key)) {
    counters_.storage_refusals++;
    return refused->status;
  }
  InitialState state;
  if (!open.device_id().empty() && !open.fresh_device()) {
    auto device = store_->LoadDevice(DeviceKey(principal.tenant_id, open.device_id()));
    if (!device.ok()) return device.status();
    if (*device) {
      const auto& d = **device;
      if (d.mag_calibration) state.mag_calibration = d.mag_calibration->Export();
      if (d.step_length_m) {
        state.step_length_m = d.step_length_m;
        state.step_length_confidence = d.step_length_confidence.value_or(0.0);
      }
    }
  }
  const std::string initial_state = state.Encode();
  auto params = ParamsFor(open, initial_state, principal.tenant_id);
  if (!params.ok()) return params.status();
  auto engine = session::SessionEngine::Create(std::move(*params));
  if (!engine.ok()) return engine.status();

  auto live = std::make_shared<LiveSession>();
  live->id = NewSessionId();
  live->open = open;
  const std::string secret = NewResumeSecret();
  live->resume_secret_sha256 = Sha256(secret);
  live->engine = std::move(*engine);
  live->stream = stream;
  live->tenant_id = principal.tenant_id;
  if (principal.role == Role::kDevice) live->owner_key_id = principal.key_id;
  live->held_by_key = principal.key_id;

  storage::SessionRecord record;
  record.session_id = live->id;
  record.device_id = open.device_id();
  if (open.has_building_id()) record.building_id = open.building_id();
  record.open_request = open.SerializeAsString();
  record.initial_state = initial_state;
  record.resume_secret_sha256 = live->resume_secret_sha256;
  record.tenant_id = live->tenant_id;
  record.owner_key_id = live->owner_key_id;
  record.lease_holder = replica_.replica_id;
  if (auto s = store_->CreateSessionSync(std::move(record)); !s.ok()) return s;
  live->lease_token = 1;
  live->leased = true;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions_[live->id] = live;
  }
  counters_.sessions_opened++;
  ServiceLog()->info("session {} opened by {}: device {} building {} device state {}", live->id,
                     principal.Describe(), open.device_id(),
                     open.has_building_id() ? open.building_id() : "-",
                     state.mag_calibration || state.step_length_m ? "stored" : "none");
  reply->set_session_id(live->id);
  reply->set_resumed(false);
  reply->set_last_sequence(0);
  reply->set_mag_calibration(state.mag_calibration ? "stored" : "none");
  if (state.step_length_m) reply->set_step_length_m(*state.step_length_m);
  reply->set_building_id(open.building_id());
  reply->set_resume_secret(secret);
  *out = std::move(live);
  return core::Status::Ok();
}

core::StatusOr<std::unique_ptr<session::SessionEngine>> SessionManager::Rebuild(
    const storage::SessionRecord& record, const v1::NavigatorOverrides* overrides,
    const BatchFn& on_batch, int64_t* batches, bool from_snapshot) {
  v1::OpenSession open;
  if (!open.ParseFromString(record.open_request)) {
    return core::Status(core::StatusCode::kDataLoss,
                        "sessions: open request of " + record.session_id + " does not parse");
  }
  if (overrides != nullptr) *open.mutable_options() = *overrides;
  auto params = ParamsFor(open, record.initial_state, record.tenant_id);
  if (!params.ok()) return params.status();
  int64_t after = 0;
  core::StatusOr<std::unique_ptr<session::SessionEngine>> engine =
      core::FailedPrecondition("no snapshot");
  if (from_snapshot && overrides == nullptr && !on_batch) {
    auto snapshot = store_->LoadSnapshot(record.session_id);
    if (!snapshot.ok()) return snapshot.status();
    if (*snapshot && (*snapshot)->sequence <= record.last_sequence) {
      engine = session::SessionEngine::Restore(*params, (*snapshot)->state);
      if (engine.ok()) {
        after = (*snapshot)->sequence;
        counters_.snapshot_restores++;
      } else {
        ServiceLog()->warn("session {}: snapshot at batch {} not used ({}); replaying every batch",
                           record.session_id, (*snapshot)->sequence, engine.status().ToString());
      }
    }
  }
  if (!engine.ok()) engine = session::SessionEngine::Create(std::move(*params));
  if (!engine.ok()) return engine.status();
  // In pages, so a long session does not hold every raw batch at once.
  int64_t count = 0;
  while (true) {
    auto rows = store_->LoadBatches(record.session_id, after, 256);
    if (!rows.ok()) return rows.status();
    if (rows->empty()) break;
    for (auto& row : *rows) {
      v1::SensorBatch batch;
      if (auto s = wire::UnpackBatch(row.payload, &batch); !s.ok()) {
        return core::Status(core::StatusCode::kDataLoss,
                            "raw_batches: batch " + std::to_string(row.sequence) + " of " +
                                record.session_id + ": " + s.message());
      }
      v1::BatchUpdate update;
      const int64_t before = (*engine)->last_t_ns();
      if (auto s = (*engine)->Apply(batch, &update); !s.ok()) {
        // Stored batches were accepted once; refusing now means the options
        // changed the limits. Report it rather than silently skip.
        return core::FailedPrecondition("batch " + std::to_string(row.sequence) +
                                        " is refused now: " + s.message());
      }
      after = row.sequence;
      if (on_batch) {
        const auto [first, last] = BatchSpan(before, batch.t0_ns(), (*engine)->last_t_ns());
        on_batch(row, update, first, last);
      }
      ++count;
    }
  }
  if (batches != nullptr) *batches = count;
  return std::move(*engine);
}

core::Status SessionManager::Resume(const Principal& principal, const v1::ResumeSession& resume,
                                    const std::shared_ptr<StreamOwner>& stream,
                                    std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply) {
  if (draining_) return core::Unavailable("the server is shutting down");
  if (!principal.may_stream()) {
    return core::PermissionDenied("a " + std::string(RoleName(principal.role)) +
                                  " key cannot resume sessions (device or admin keys can)");
  }
  if (resume.session_id().empty()) {
    return core::InvalidArgument("resume.session_id must not be empty");
  }
  std::shared_ptr<LiveSession> live;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    auto it = sessions_.find(resume.session_id());
    if (it != sessions_.end()) live = it->second;
  }
  auto check_secret = [&](const std::optional<std::string>& stored) -> core::Status {
    if (!stored) return core::Status::Ok();  // stored before secrets existed
    if (resume.resume_secret().empty()) {
      return core::PermissionDenied("resume.resume_secret is required to resume session " +
                                    resume.session_id());
    }
    if (!SecretMatches(resume.resume_secret(), *stored)) {
      return core::PermissionDenied("resume.resume_secret does not match session " +
                                    resume.session_id());
    }
    return core::Status::Ok();
  };
  // Another tenant's session, or another device key's, does not exist for
  // this caller: the same answer as an unknown id.
  const auto not_found = [&] { return SessionNotFound(resume.session_id()); };
  if (live) {
    if (!principal.Sees(live->tenant_id, live->owner_key_id)) return not_found();
    // Before anything changes: a stranger must not end the owner's stream.
    if (auto s = check_secret(live->resume_secret_sha256); !s.ok()) {
      ServiceLog()->warn("session {}: resume refused: {}", live->id, s.message());
      return s;
    }
    {
      // From here on the previous stream applies nothing more...
      std::lock_guard<std::mutex> lock(live->mu);
      if (auto old = live->stream.lock(); old && old.get() != stream.get()) {
        old->Abort(core::Aborted("session resumed on another stream"));
      }
      live->stream = stream;
    }
    // ...and what it applied commits now, so last_sequence is exact.
    (void)store_->Flush();
    std::lock_guard<std::mutex> lock(live->mu);
    if (live->closed) {
      return core::FailedPrecondition("session " + live->id +
                                      " ended (end_of_walk); open a new one");
    }
    if (live->broken) live->engine.reset();
    if (live->engine != nullptr && !live->leased) {
      // The lease was freed when its stream went: take it again. If another
      // replica wrote the session meanwhile, the engine here is stale. (Under
      // the session's lock: the flush above has run every callback of its
      // writes, and its old stream applies nothing more.)
      auto grant = AcquireLease(live->id);
      if (!grant.ok()) {
        live->stream.reset();
        return grant.status();
      }
      live->lease_token = grant->token;
      live->leased = true;
      if (grant->last_sequence != static_cast<int64_t>(live->durable_seq)) {
        ServiceLog()->info("session {}: moved on elsewhere (batch {} stored, {} here): rebuilt",
                           live->id, grant->last_sequence, live->durable_seq);
        live->engine.reset();
      }
    }
    if (live->engine != nullptr) {
      live->last_activity = Clock::now();
      counters_.sessions_resumed++;
      ServiceLog()->info("session {} resumed on a new stream at batch {}", live->id,
                         live->durable_seq);
      reply->set_session_id(live->id);
      reply->set_resumed(true);
      reply->set_last_sequence(live->durable_seq);
      reply->set_building_id(live->open.building_id());
      *out = live;
      return core::Status::Ok();
    }
  }
  // Not in memory (restart, eviction, or a failed write): rebuild from storage.
  auto record = LoadVisibleSession(*store_, principal, resume.session_id());
  if (!record.ok()) return record.status();
  if (auto s = check_secret(record->resume_secret_sha256); !s.ok()) {
    ServiceLog()->warn("session {}: resume refused: {}", record->session_id, s.message());
    return s;
  }
  if (record->closed_unix_ms) {
    return core::FailedPrecondition("session " + record->session_id +
                                    " ended (end_of_walk); open a new one");
  }
  if (!live) {
    if (auto s = RoomForOneMore(principal); !s.ok()) return s;
  }
  // The lease first: from here on no other replica writes the session, so
  // the batches read below are all there will be until this one applies more.
  int64_t lease_token = 0;
  const auto resume_started = Clock::now();
  bool still_ours = false;  // a broken session whose lease this replica holds
  if (live) {
    std::lock_guard<std::mutex> lock(live->mu);
    still_ours = live->leased;
    lease_token = live->lease_token;
  }
  if (!still_ours) {
    // Not under the session's lock: the acquisition waits for the store's
    // writer, whose callbacks take that lock.
    auto grant = AcquireLease(record->session_id);
    if (!grant.ok()) return grant.status();
    lease_token = grant->token;
    record->last_sequence = grant->last_sequence;
  }
  const auto release = [&] {
    store_->ReleaseLease(record->session_id, replica_.replica_id, lease_token, nullptr);
  };
  const auto leased_at = Clock::now();
  int64_t batches = 0;
  auto engine = Rebuild(*record, nullptr, {}, &batches, /*from_snapshot=*/true);
  if (!engine.ok()) {
    release();
    return engine.status();
  }
  auto fresh = std::make_shared<LiveSession>();
  fresh->id = record->session_id;
  fresh->resume_secret_sha256 = record->resume_secret_sha256;
  fresh->tenant_id = record->tenant_id;
  fresh->owner_key_id = record->owner_key_id;
  fresh->held_by_key = principal.key_id;
  (void)fresh->open.ParseFromString(record->open_request);
  fresh->engine = std::move(*engine);
  fresh->applied_seq = fresh->durable_seq = static_cast<uint64_t>(record->last_sequence);
  fresh->stream = stream;
  fresh->lease_token = lease_token;
  fresh->leased = true;
  if (live) {
    // The broken one it replaces must not free the lease now held by `fresh`.
    std::lock_guard<std::mutex> lock(live->mu);
    live->leased = false;
  }
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions_[fresh->id] = fresh;  // replaces a broken one
  }
  counters_.sessions_rebuilt++;
  counters_.replayed_batches += batches;
  const auto ms = [](Clock::duration d) {
    return std::chrono::duration<double, std::milli>(d).count();
  };
  ServiceLog()->info(
      "session {} rebuilt: {} stored batches run (of {}); lease {:.1f} ms, rebuild {:.1f} ms",
      fresh->id, batches, record->last_sequence, ms(leased_at - resume_started),
      ms(Clock::now() - leased_at));
  reply->set_session_id(fresh->id);
  reply->set_resumed(true);
  reply->set_last_sequence(fresh->durable_seq);
  reply->set_building_id(fresh->open.building_id());
  *out = std::move(fresh);
  return core::Status::Ok();
}

core::Status SessionManager::Delete(const Principal& principal, const std::string& session_id,
                                    v1::DeleteSessionResponse* response) {
  auto record = LoadVisibleSession(*store_, principal, session_id);
  if (!record.ok()) return record.status();
  if (!principal.is_admin()) return core::PermissionDenied("deleting a session takes an admin key");
  std::shared_ptr<LiveSession> live;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    auto it = sessions_.find(session_id);
    if (it != sessions_.end()) {
      live = it->second;
      sessions_.erase(it);
    }
  }
  if (live) {
    std::lock_guard<std::mutex> lock(live->mu);
    live->closed = true;  // nothing more is applied or saved
    live->engine.reset();
    if (auto stream = live->stream.lock()) stream->Abort(core::Aborted("session deleted"));
    live->stream.reset();
  }
  // What the session's last stream queued commits before the rows go.
  if (auto s = store_->Flush(); !s.ok()) return s;
  auto latest = store_->LoadSession(session_id);
  if (!latest.ok()) return latest.status();
  if (auto s = store_->DeleteSessionSync(session_id); !s.ok()) return s;
  response->set_points(latest->point_count);
  response->set_last_sequence(static_cast<uint64_t>(latest->last_sequence));
  ServiceLog()->info("session {} deleted by {}: {} points, {} batches", session_id,
                     principal.Describe(), latest->point_count, latest->last_sequence);
  return core::Status::Ok();
}

void SessionManager::Detach(const std::shared_ptr<LiveSession>& live, const StreamOwner* stream) {
  bool drop = false;
  {
    std::lock_guard<std::mutex> lock(live->mu);
    if (live->stream.lock().get() == stream || live->stream.expired()) {
      live->stream.reset();
      live->last_activity = Clock::now();
      SaveDevice(*live);
      // Free for a resume on another replica (queued after the stream's
      // batches); a resume here takes it again.
      ReleaseLease(*live);
      drop = live->closed;
    }
  }
  if (drop) {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    auto it = sessions_.find(live->id);
    if (it != sessions_.end() && it->second == live) sessions_.erase(it);
  }
}

void SessionManager::ApplyBatch(const std::shared_ptr<LiveSession>& live, const StreamOwner* stream,
                                const v1::SensorBatch& batch, BatchDone done) {
  v1::BatchUpdate update;
  update.set_sequence(batch.sequence());
  std::unique_lock<std::mutex> lock(live->mu);
  if (live->stream.lock().get() != stream) {
    lock.unlock();
    done(core::Aborted("session " + live->id + " was resumed on another stream"));
    return;
  }
  live->last_activity = Clock::now();
  if (live->broken || live->engine == nullptr) {
    lock.unlock();
    done(core::Unavailable("session " + live->id + " lost a write; resume it to continue"));
    return;
  }
  auto refuse = [&](core::StatusCode code, const std::string& message,
                    std::chrono::milliseconds retry_after = {}) {
    counters_.refused_batches++;
    ServiceLog()->debug("session {}: batch {} refused: {}", live->id, batch.sequence(), message);
    update.mutable_problem()->set_code(CanonicalCode(code));
    update.mutable_problem()->set_message(message);
    if (retry_after.count() > 0) update.mutable_problem()->set_retry_after_ms(retry_after.count());
  };
  const uint64_t seq = batch.sequence();
  const size_t bytes = batch.ByteSizeLong();
  if (bytes > options_.max_batch_bytes) {
    refuse(core::StatusCode::kInvalidArgument,
           "batch is " + std::to_string(bytes) + " bytes; the limit is " +
               std::to_string(options_.max_batch_bytes) + " (max_message_bytes)");
  } else if (seq == 0) {
    refuse(core::StatusCode::kInvalidArgument, "batch.sequence must be >= 1");
  } else if (seq <= live->applied_seq) {
    counters_.duplicates++;
    update.set_duplicate(true);
  } else if (seq != live->applied_seq + 1) {
    refuse(core::StatusCode::kFailedPrecondition, "batch.sequence " + std::to_string(seq) +
                                                      " leaves a gap: expected " +
                                                      std::to_string(live->applied_seq + 1));
  } else if (live->engine->ended()) {
    refuse(core::StatusCode::kFailedPrecondition, "the walk ended at batch " +
                                                      std::to_string(live->applied_seq) +
                                                      " (end_of_walk); open a new session");
  } else if (auto quota = quotas_.AdmitBatch(live->tenant_id, live->held_by_key, live->owner_key_id,
                                             Clock::now())) {
    (quota->retry_after.count() > 0 ? counters_.rate_refusals : counters_.storage_refusals)++;
    refuse(quota->status.code(), quota->status.message(), quota->retry_after);
  } else {
    const int64_t before = live->engine->last_t_ns();
    const auto started = Clock::now();
    core::Status applied = live->engine->Apply(batch, &update);
    const auto navigated = Clock::now();
    counters_.navigate.Add(navigated - started);
    if (!applied.ok()) {
      update.Clear();
      update.set_sequence(seq);
      refuse(applied.code(), applied.message());
    } else {
      counters_.batches++;
      counters_.dropped_samples += update.samples().dropped();
      counters_.samples += update.samples().applied();
      counters_.points += update.points_size();
      live->applied_seq = seq;
      std::vector<storage::TrackPointRow> rows;
      rows.reserve(static_cast<size_t>(update.points_size()));
      storage::BatchWrite write;
      write.payload = wire::PackBatch(batch);
      int64_t stored_bytes = static_cast<int64_t>(write.payload.size());
      for (const auto& p : update.points()) {
        rows.push_back(ToRow(p));
        stored_bytes += static_cast<int64_t>(rows.back().payload.size());
      }
      const auto [first, last] = BatchSpan(before, batch.t0_ns(), live->engine->last_t_ns());
      const bool ended = live->engine->ended();
      write.session_id = live->id;
      write.sequence = static_cast<int64_t>(seq);
      write.points = std::move(rows);
      write.first_t_ns = first;
      write.last_t_ns = last;
      write.lease_token = live->lease_token;
      // Queued under the session's lock, so batches reach the store in the
      // order they were applied whichever stream applied them.
      store_->AppendBatch(std::move(write), [this, live, seq, ended, navigated, stored_bytes,
                                             done = std::move(done),
                                             update = std::move(update)](core::Status s) mutable {
        counters_.commit.Add(Clock::now() - navigated);
        if (s.ok()) quotas_.AddStored(live->tenant_id, live->owner_key_id, stored_bytes);
        {
          std::lock_guard<std::mutex> l(live->mu);
          if (s.ok()) {
            live->durable_seq = std::max(live->durable_seq, seq);
          } else {
            live->broken = true;
            if (storage::IsLeaseLost(s)) live->leased = false;
          }
        }
        if (storage::IsLeaseLost(s)) {
          counters_.leases_lost++;
          ServiceLog()->warn("session {}: batch {} not stored: {}", live->id, seq, s.message());
          done(core::Aborted("session " + live->id + " was taken over by another replica (" +
                             s.message() + ")"));
          return;
        }
        if (!s.ok()) {
          counters_.storage_errors++;
          ServiceLog()->error("session {}: storing batch {} failed: {}", live->id, seq,
                              s.ToString());
          done(core::Unavailable("storing batch " + std::to_string(seq) +
                                 " failed: " + s.message()));
          return;
        }
        if (ended) {
          // The walk is over: keep what the device learned, close the session.
          pool_->Post([this, live, seq] {
            std::lock_guard<std::mutex> l(live->mu);
            if (live->closed) return;
            live->closed = true;
            ServiceLog()->info("session {} ended (end_of_walk) at batch {}", live->id, seq);
            store_->CloseSession(live->id, NowUnixMs(), nullptr);
          });
        }
        done(std::move(update));
      });
      // Every snapshot_every batches the engine's state follows its batch
      // (queued after it, fenced like it), so a rebuild runs only what came
      // after.
      if (options_.snapshot_every > 0 &&
          seq % static_cast<uint64_t>(options_.snapshot_every) == 0 && !ended) {
        counters_.snapshots_saved++;
        store_->SaveSnapshot(live->id, static_cast<int64_t>(seq), live->lease_token,
                             live->engine->SaveState(), [id = live->id, seq](core::Status st) {
                               if (!st.ok()) {
                                 ServiceLog()->warn("session {}: snapshot at batch {}: {}", id, seq,
                                                    st.ToString());
                               }
                             });
      }
      lock.unlock();
      return;
    }
  }
  lock.unlock();
  done(std::move(update));
}

core::StatusOr<int> SessionManager::ExpireSessions(int64_t now_unix_ms, size_t max) {
  if (options_.retention_days <= 0) return 0;
  const int64_t cutoff = now_unix_ms - int64_t{options_.retention_days} * 86'400'000;
  storage::SessionFilter filter;
  filter.created_to_unix_ms = cutoff;
  filter.limit = max;
  auto old = store_->ListSessions(filter);
  if (!old.ok()) return old.status();
  // Sessions leased to a live replica are in use there.
  auto replicas = store_->ListReplicas();
  if (!replicas.ok()) return replicas.status();
  std::set<std::string> live_replicas;
  for (const auto& r : *replicas) {
    if (r.expires_unix_ms > now_unix_ms) live_replicas.insert(r.replica_id);
  }
  int deleted = 0;
  for (const auto& record : *old) {
    {
      std::lock_guard<std::mutex> lock(sessions_mu_);
      if (sessions_.count(record.session_id) > 0) continue;  // in use
    }
    if (record.lease_holder && live_replicas.count(*record.lease_holder) > 0) continue;
    const core::Status s = store_->DeleteSessionSync(record.session_id);
    if (s.code() == core::StatusCode::kNotFound) continue;  // deleted meanwhile
    if (!s.ok()) return s;
    ++deleted;
    counters_.sessions_expired++;
  }
  if (deleted > 0) {
    ServiceLog()->info("retention: {} sessions created more than {} days ago deleted", deleted,
                       options_.retention_days);
  }
  return deleted;
}

void SessionManager::RetentionSweep() {
  if (stopping_) return;
  const int64_t now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  // On the timer thread: a few deletions at a time (each a synchronous
  // write), so the idle reaper and paced playback wait at most for those;
  // a full sweep goes on a second later (50 a second is 180,000 an hour).
  constexpr size_t kPerSweep = 50;
  auto deleted = ExpireSessions(now_ms, kPerSweep);
  if (!deleted.ok()) {
    ServiceLog()->warn("retention: {}", deleted.status().ToString());
  }
  // A full sweep may have left more: go on soon.
  const bool more = deleted.ok() && static_cast<size_t>(*deleted) == kPerSweep;
  if (!stopping_) {
    timer_->After(more ? std::chrono::seconds(1) : options_.retention_sweep,
                  [this] { RetentionSweep(); });
  }
}

void SessionManager::RefreshUsage() {
  if (stopping_) return;
  auto usage = store_->LoadStorageUsage();
  if (usage.ok()) {
    quotas_.SetUsage(*usage);
  } else {
    ServiceLog()->warn("storage quotas: {}", usage.status().ToString());
  }
  if (!stopping_) timer_->After(options_.quotas.usage_refresh, [this] { RefreshUsage(); });
}

void SessionManager::Reap() {
  if (stopping_) return;
  const auto now = Clock::now();
  std::vector<std::shared_ptr<LiveSession>> idle;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      auto& s = it->second;
      std::unique_lock<std::mutex> l(s->mu, std::try_to_lock);
      const auto limit = s->stream.expired()
                             ? std::min(options_.idle_timeout, options_.detached_timeout)
                             : options_.idle_timeout;
      if (l.owns_lock() && now - s->last_activity > limit) {
        idle.push_back(s);
        it = sessions_.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (auto& s : idle) {
    std::lock_guard<std::mutex> l(s->mu);
    if (auto stream = s->stream.lock()) {
      stream->Abort(core::DeadlineExceeded("session " + s->id + " idle for more than " +
                                           std::to_string(options_.idle_timeout.count()) + " s"));
    }
    SaveDevice(*s);
    ReleaseLease(*s);
    s->engine.reset();
    counters_.sessions_evicted++;
    ServiceLog()->info(
        "session {} evicted after {} s idle (resumable)", s->id,
        std::chrono::duration_cast<std::chrono::seconds>(now - s->last_activity).count());
  }
  if (!stopping_) timer_->After(std::chrono::seconds(1), [this] { Reap(); });
}

}  // namespace seamnav::server
