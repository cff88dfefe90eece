#include "server/service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <exception>
#include <random>
#include <sstream>

#include "proto/wire/convert.h"
#include "mapformats/map_geojson.h"
#include "server/formats/track_export.h"

namespace seamnav::server {

using Clock = std::chrono::steady_clock;

// ------------------------------------------------------------------ helpers

grpc::Status ToGrpcStatus(const core::Status& status) {
  switch (status.code()) {
    case core::StatusCode::kOk:
      return grpc::Status::OK;
    case core::StatusCode::kInvalidArgument:
      return {grpc::StatusCode::INVALID_ARGUMENT, status.message()};
    case core::StatusCode::kOutOfRange:
      return {grpc::StatusCode::OUT_OF_RANGE, status.message()};
    case core::StatusCode::kFailedPrecondition:
      return {grpc::StatusCode::FAILED_PRECONDITION, status.message()};
    case core::StatusCode::kNotFound:
      return {grpc::StatusCode::NOT_FOUND, status.message()};
    case core::StatusCode::kDataLoss:
      return {grpc::StatusCode::DATA_LOSS, status.message()};
    case core::StatusCode::kNumerical:
      return {grpc::StatusCode::INTERNAL, status.message()};
  }
  return {grpc::StatusCode::UNKNOWN, status.message()};
}

namespace {

std::shared_ptr<spdlog::logger> Log() {
  static auto logger = [] {
    auto l = spdlog::get("service");
    if (!l) l = spdlog::default_logger()->clone("service");
    return l;
  }();
  return logger;
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string NewSessionId() {
  static std::mutex mu;
  static std::mt19937_64 rng{std::random_device{}()};
  std::lock_guard<std::mutex> lock(mu);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%016llx%016llx", static_cast<unsigned long long>(rng()),
                static_cast<unsigned long long>(rng()));
  return buf;
}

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

void FillInfo(const storage::SessionRecord& r, v1::SessionInfo* info) {
  info->set_session_id(r.session_id);
  info->set_device_id(r.device_id);
  info->set_building_id(r.building_id.value_or(""));
  info->set_created_unix_ms(r.created_unix_ms);
  if (r.closed_unix_ms) info->set_closed_unix_ms(*r.closed_unix_ms);
  info->set_last_sequence(static_cast<uint64_t>(r.last_sequence));
  info->set_first_t_ns(r.first_t_ns.value_or(0));
  info->set_last_t_ns(r.last_t_ns.value_or(0));
  info->set_point_count(r.point_count);
  info->set_reprocessed_from(r.reprocessed_from.value_or(""));
}

storage::TrackPointRow ToRow(const v1::TrackPoint& p) {
  storage::TrackPointRow row;
  row.t_ns = p.t_ns();
  if (p.has_lat_deg()) row.lat_deg = p.lat_deg();
  if (p.has_lon_deg()) row.lon_deg = p.lon_deg();
  if (p.has_floor()) row.floor = p.floor();
  row.mode = p.mode();
  row.payload = p.SerializeAsString();
  return row;
}

core::StatusOr<std::vector<v1::TrackPoint>> LoadPoints(storage::Store& store,
                                                       const std::string& session_id,
                                                       std::optional<int64_t> from_ns,
                                                       std::optional<int64_t> to_ns) {
  // The API's window is inclusive; the store's upper bound is exclusive.
  std::optional<int64_t> to_exclusive;
  if (to_ns && *to_ns < INT64_MAX) to_exclusive = *to_ns + 1;
  auto rows = store.LoadTrack(session_id, from_ns, to_exclusive);
  if (!rows.ok()) return rows.status();
  std::vector<v1::TrackPoint> points(rows->size());
  for (size_t i = 0; i < rows->size(); ++i) {
    if (!points[i].ParseFromString((*rows)[i].payload)) {
      return core::Status(core::StatusCode::kDataLoss,
                          "track_points: point " + std::to_string((*rows)[i].seq) + " of session " +
                              session_id + " does not parse");
    }
  }
  return points;
}

// The track in [from_ns, to_ns], smoothed (wire::SmoothTrack) when asked: then
// the whole track is smoothed first, since an anchor's final offset may lie
// after the window.
core::StatusOr<std::vector<v1::TrackPoint>> LoadTrack(storage::Store& store,
                                                      const std::string& session_id,
                                                      std::optional<int64_t> from_ns,
                                                      std::optional<int64_t> to_ns, bool smoothed) {
  if (!smoothed) return LoadPoints(store, session_id, from_ns, to_ns);
  auto all = LoadPoints(store, session_id, std::nullopt, std::nullopt);
  if (!all.ok()) return all.status();
  wire::SmoothTrack(&*all);
  std::vector<v1::TrackPoint> window;
  window.reserve(all->size());
  for (v1::TrackPoint& p : *all) {
    if ((from_ns && p.t_ns() < *from_ns) || (to_ns && p.t_ns() > *to_ns)) continue;
    window.push_back(std::move(p));
  }
  return window;
}

// The sample-time span a batch covered, for the sessions table: from the
// engine's last sample before it (or the batch's t0) to its last sample.
std::pair<int64_t, int64_t> BatchSpan(int64_t before_ns, int64_t t0_ns, int64_t last_ns) {
  const int64_t first = std::min(before_ns == 0 ? t0_ns : before_ns, last_ns);
  return {first, std::max(first, last_ns)};
}

}  // namespace

core::Status ServiceOptions::Validate() const {
  if (workers < 1 || workers > 256) return core::InvalidArgument("workers must be in [1, 256]");
  if (max_sessions < 1) return core::InvalidArgument("max_sessions must be >= 1");
  if (max_inflight_batches < 1 || max_inflight_batches > 1024) {
    return core::InvalidArgument("max_inflight_batches must be in [1, 1024]");
  }
  if (idle_timeout.count() < 1) return core::InvalidArgument("idle_timeout must be >= 1 s");
  if (track_chunk_points < 1) return core::InvalidArgument("track_chunk_points must be >= 1");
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

  std::mutex mu;  // guards everything below
  std::unique_ptr<wire::SessionEngine> engine;
  uint64_t applied_seq = 0;  // applied to the engine and queued to the store
  uint64_t durable_seq = 0;  // committed
  bool broken = false;       // a write failed after apply: rebuild from storage
  bool closed = false;
  std::weak_ptr<StreamState> stream;
  Clock::time_point last_activity = Clock::now();
};

// ------------------------------------------------------ the Navigate stream

class NavigateReactor;

// What outlives the reactor: strand tasks and store callbacks hold this.
class StreamState : public std::enable_shared_from_this<StreamState> {
 public:
  StreamState(ServiceCore* core, NavigateReactor* reactor)
      : core_(core), reactor_(reactor), strand_(std::make_shared<Strand>(&core->pool())) {}

  // Called on the reaction thread with a request read.
  void OnRequest(std::unique_ptr<v1::NavigateRequest> request);
  // The answer to request `ticket` (requests are numbered in read order;
  // answers are written in that order, whatever order they complete in).
  void Reply(uint64_t ticket, v1::NavigateResponse response);
  // Request `ticket` ends the stream with `status` (after the answers before it).
  void FailAt(uint64_t ticket, const grpc::Status& status);
  // Ends the stream now (takeover, idle, internal errors) after queued answers.
  void Fail(const grpc::Status& status);
  void OnReadDone(bool ok, std::unique_ptr<v1::NavigateRequest> next);
  void OnWriteDone(bool ok);
  void OnCancel();
  void OnDone();
  bool alive();

 private:
  friend class NavigateReactor;
  void Process(uint64_t ticket, const v1::NavigateRequest& request);
  void ProcessBatch(uint64_t ticket, const v1::SensorBatch& batch);
  // Under mu_: moves completed answers, in ticket order, to the write queue.
  struct Actions;
  void Complete(uint64_t ticket, std::optional<v1::NavigateResponse> response,
                std::optional<grpc::Status> status);
  // Under mu_: what to start after unlocking.
  struct Actions {
    bool read = false;
    const v1::NavigateResponse* write = nullptr;
    std::optional<grpc::Status> finish;
  };
  void Act(const Actions& actions);
  void MaybeFinish(Actions* actions);

  ServiceCore* core_;
  std::mutex mu_;
  NavigateReactor* reactor_;  // null after OnDone
  std::deque<v1::NavigateResponse> out_;
  bool writing_ = false;
  bool read_paused_ = false;
  bool reads_done_ = false;
  bool finished_ = false;
  int inflight_ = 0;
  std::optional<grpc::Status> finish_status_;
  uint64_t next_ticket_ = 0;   // given to the next request read
  uint64_t next_to_send_ = 0;  // the ticket whose answer is written next
  struct Completion {
    std::optional<v1::NavigateResponse> response;
    std::optional<grpc::Status> status;
  };
  std::map<uint64_t, Completion> completed_;

  std::shared_ptr<Strand> strand_;
  std::shared_ptr<LiveSession> session_;  // touched only on the strand
};

class NavigateReactor final
    : public grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse> {
 public:
  NavigateReactor(ServiceCore* core) : state_(std::make_shared<StreamState>(core, this)) {
    core->counters().streams++;
    request_ = std::make_unique<v1::NavigateRequest>();
    StartRead(request_.get());
  }

  void OnReadDone(bool ok) override {
    try {
      auto got = std::move(request_);
      request_ = std::make_unique<v1::NavigateRequest>();
      // The next read (if any) reads into request_; hand over what arrived.
      if (ok) {
        state_->OnRequest(std::move(got));
      } else {
        state_->OnReadDone(false, nullptr);
      }
    } catch (const std::exception& e) {
      Log()->error("Navigate OnReadDone: {}", e.what());
      state_->Fail({grpc::StatusCode::INTERNAL, e.what()});
    }
  }
  void OnWriteDone(bool ok) override {
    try {
      state_->OnWriteDone(ok);
    } catch (const std::exception& e) {
      Log()->error("Navigate OnWriteDone: {}", e.what());
    }
  }
  void OnCancel() override {
    try {
      state_->OnCancel();
    } catch (const std::exception& e) {
      Log()->error("Navigate OnCancel: {}", e.what());
    }
  }
  void OnDone() override {
    try {
      state_->OnDone();
    } catch (const std::exception& e) {
      Log()->error("Navigate OnDone: {}", e.what());
    }
    delete this;
  }

  void DoRead() { StartRead(request_.get()); }

 private:
  std::shared_ptr<StreamState> state_;
  std::unique_ptr<v1::NavigateRequest> request_;
};

void StreamState::Act(const Actions& a) {
  // Outside mu_: reactions may run inline.
  NavigateReactor* r;
  {
    std::lock_guard<std::mutex> lock(mu_);
    r = reactor_;
  }
  if (r == nullptr) return;
  if (a.write != nullptr) r->StartWrite(a.write);
  if (a.read) r->DoRead();
  if (a.finish) r->Finish(*a.finish);
}

void StreamState::MaybeFinish(Actions* a) {
  if (finished_ || writing_) return;
  const bool done = finish_status_.has_value() || (reads_done_ && inflight_ == 0);
  if (!done || !out_.empty()) return;
  finished_ = true;
  a->finish = finish_status_.value_or(grpc::Status::OK);
}

bool StreamState::alive() {
  std::lock_guard<std::mutex> lock(mu_);
  return reactor_ != nullptr && !finished_ && !finish_status_;
}

void StreamState::OnRequest(std::unique_ptr<v1::NavigateRequest> request) {
  Actions a;
  uint64_t ticket;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finish_status_ || finished_) return;
    ++inflight_;
    ticket = next_ticket_++;
    if (inflight_ < core_->options().max_inflight_batches) {
      a.read = true;
    } else {
      read_paused_ = true;
    }
  }
  std::shared_ptr<const v1::NavigateRequest> shared(std::move(request));
  strand_->Post([self = shared_from_this(), shared, ticket] {
    try {
      self->Process(ticket, *shared);
    } catch (const std::exception& e) {
      Log()->error("Navigate: {}", e.what());
      self->FailAt(ticket,
                   {grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what()});
    }
  });
  Act(a);
}

void StreamState::OnReadDone(bool, std::unique_ptr<v1::NavigateRequest>) {
  Actions a;
  {
    std::lock_guard<std::mutex> lock(mu_);
    reads_done_ = true;
    MaybeFinish(&a);
  }
  Act(a);
}

void StreamState::Reply(uint64_t ticket, v1::NavigateResponse response) {
  Complete(ticket, std::move(response), std::nullopt);
}

void StreamState::FailAt(uint64_t ticket, const grpc::Status& status) {
  Complete(ticket, std::nullopt, status);
}

void StreamState::Complete(uint64_t ticket, std::optional<v1::NavigateResponse> response,
                           std::optional<grpc::Status> status) {
  Actions a;
  {
    std::lock_guard<std::mutex> lock(mu_);
    --inflight_;
    if (finished_ || reactor_ == nullptr) return;
    completed_[ticket] = Completion{std::move(response), std::move(status)};
    for (auto it = completed_.begin();
         it != completed_.end() && it->first == next_to_send_ && !finish_status_;
         it = completed_.erase(it), ++next_to_send_) {
      if (it->second.status) {
        finish_status_ = *it->second.status;
      } else {
        out_.push_back(std::move(*it->second.response));
        if (!writing_) {
          writing_ = true;
          a.write = &out_.front();
        }
      }
    }
    if (read_paused_ && !reads_done_ && !finish_status_ &&
        inflight_ < core_->options().max_inflight_batches) {
      read_paused_ = false;
      a.read = true;
    }
    MaybeFinish(&a);
  }
  Act(a);
}

void StreamState::Fail(const grpc::Status& status) {
  Actions a;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!finish_status_) finish_status_ = status;
    MaybeFinish(&a);
  }
  Act(a);
}

void StreamState::OnWriteDone(bool ok) {
  Actions a;
  {
    std::lock_guard<std::mutex> lock(mu_);
    out_.pop_front();
    if (!ok) {
      // The client is gone: nothing more will be written.
      out_.clear();
      if (!finish_status_)
        finish_status_ = grpc::Status(grpc::StatusCode::CANCELLED, "write failed");
    }
    if (!out_.empty()) {
      a.write = &out_.front();
    } else {
      writing_ = false;
    }
    MaybeFinish(&a);
  }
  Act(a);
}

void StreamState::OnCancel() {
  Actions a;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!finish_status_) finish_status_ = grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
    reads_done_ = true;
    MaybeFinish(&a);
  }
  Act(a);
}

void StreamState::OnDone() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    reactor_ = nullptr;
  }
  // Detach on the strand, after the stream's queued work.
  strand_->Post([self = shared_from_this()] {
    if (self->session_) self->core_->Detach(self->session_, self.get());
    self->session_.reset();
  });
}

void StreamState::Process(uint64_t ticket, const v1::NavigateRequest& request) {
  switch (request.kind_case()) {
    case v1::NavigateRequest::kOpen:
    case v1::NavigateRequest::kResume: {
      if (session_) {
        FailAt(ticket,
               {grpc::StatusCode::FAILED_PRECONDITION,
                "a session is already open on this stream; open or resume only as the first "
                "request"});
        return;
      }
      v1::NavigateResponse response;
      std::shared_ptr<LiveSession> session;
      grpc::Status s = request.kind_case() == v1::NavigateRequest::kOpen
                           ? core_->OpenSession(request.open(), shared_from_this(), &session,
                                                response.mutable_opened())
                           : core_->ResumeSession(request.resume(), shared_from_this(), &session,
                                                  response.mutable_opened());
      if (!s.ok()) {
        FailAt(ticket, s);
        return;
      }
      session_ = std::move(session);
      Reply(ticket, std::move(response));
      return;
    }
    case v1::NavigateRequest::kBatch:
      if (!session_) {
        FailAt(ticket, {grpc::StatusCode::FAILED_PRECONDITION,
                        "the first request must open or resume a session"});
        return;
      }
      ProcessBatch(ticket, request.batch());
      return;
    case v1::NavigateRequest::KIND_NOT_SET:
      break;
  }
  FailAt(ticket, {grpc::StatusCode::INVALID_ARGUMENT, "request: set one of open, resume, batch"});
}

void StreamState::ProcessBatch(uint64_t ticket, const v1::SensorBatch& batch) {
  auto& counters = core_->counters();
  auto session = session_;
  v1::NavigateResponse response;
  auto* update = response.mutable_update();
  update->set_sequence(batch.sequence());
  std::unique_lock<std::mutex> lock(session->mu);
  if (session->stream.lock().get() != this) {
    lock.unlock();
    FailAt(ticket, {grpc::StatusCode::ABORTED,
                    "session " + session->id + " was resumed on another stream"});
    return;
  }
  session->last_activity = Clock::now();
  if (session->broken || session->engine == nullptr) {
    lock.unlock();
    FailAt(ticket, {grpc::StatusCode::UNAVAILABLE,
                    "session " + session->id + " lost a write; resume it to continue"});
    return;
  }
  auto refuse = [&](grpc::StatusCode code, const std::string& message) {
    counters.refused_batches++;
    update->mutable_problem()->set_code(static_cast<int32_t>(code));
    update->mutable_problem()->set_message(message);
  };
  const uint64_t seq = batch.sequence();
  if (seq == 0) {
    refuse(grpc::StatusCode::INVALID_ARGUMENT, "batch.sequence must be >= 1");
  } else if (seq <= session->applied_seq) {
    counters.duplicates++;
    update->set_duplicate(true);
  } else if (seq != session->applied_seq + 1) {
    refuse(grpc::StatusCode::FAILED_PRECONDITION, "batch.sequence " + std::to_string(seq) +
                                                      " leaves a gap: expected " +
                                                      std::to_string(session->applied_seq + 1));
  } else if (session->engine->ended()) {
    refuse(grpc::StatusCode::FAILED_PRECONDITION, "the walk ended at batch " +
                                                      std::to_string(session->applied_seq) +
                                                      " (end_of_walk); open a new session");
  } else {
    const int64_t before = session->engine->last_t_ns();
    core::Status applied = session->engine->Apply(batch, update);
    if (!applied.ok()) {
      const std::string message = applied.message();
      update->Clear();
      update->set_sequence(seq);
      refuse(ToGrpcStatus(applied).error_code(), message);
    } else {
      counters.batches++;
      counters.dropped_samples += update->samples().dropped();
      session->applied_seq = seq;
      std::vector<storage::TrackPointRow> rows;
      rows.reserve(static_cast<size_t>(update->points_size()));
      for (const auto& p : update->points()) rows.push_back(ToRow(p));
      const auto [first, last] = BatchSpan(before, batch.t0_ns(), session->engine->last_t_ns());
      const bool ended = session->engine->ended();
      // Queued under the session's lock, so batches reach the store in the
      // order they were applied whichever stream applied them.
      core_->store().AppendBatch(
          session->id, static_cast<int64_t>(seq), batch.SerializeAsString(), std::move(rows), first,
          last,
          [self = shared_from_this(), ticket, session, seq, ended, core = core_,
           response = std::move(response)](core::Status s) mutable {
            {
              std::lock_guard<std::mutex> l(session->mu);
              if (s.ok()) {
                session->durable_seq = std::max(session->durable_seq, seq);
              } else {
                session->broken = true;
              }
            }
            if (!s.ok()) {
              Log()->error("session {}: storing batch {} failed: {}", session->id, seq,
                           s.ToString());
              self->FailAt(ticket,
                           {grpc::StatusCode::UNAVAILABLE,
                            "storing batch " + std::to_string(seq) + " failed: " + s.message()});
              return;
            }
            if (ended) {
              // The walk is over: keep what the device learned, close the session.
              core->pool().Post([core, session] {
                std::lock_guard<std::mutex> l(session->mu);
                if (session->closed) return;
                session->closed = true;
                core->store().CloseSession(session->id, NowUnixMs(), nullptr);
              });
            }
            self->Reply(ticket, std::move(response));
          });
      lock.unlock();
      return;
    }
  }
  lock.unlock();
  Reply(ticket, std::move(response));
}

grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse>* NavigationService::Navigate(
    grpc::CallbackServerContext* /*context*/) {
  if (core_->draining()) {
    class Refuse final : public grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse> {
     public:
      Refuse() { Finish({grpc::StatusCode::UNAVAILABLE, "the server is shutting down"}); }
      void OnDone() override { delete this; }
    };
    return new Refuse();
  }
  return new NavigateReactor(core_);
}

// --------------------------------------------------------------- ServiceCore

ServiceCore::ServiceCore(const ServiceOptions& options, storage::Store* store,
                         wire::DoorReader door_reader)
    : options_(options),
      store_(store),
      door_reader_(std::move(door_reader)),
      pool_(std::make_unique<ThreadPool>(options.workers)),
      timer_(std::make_unique<Timer>()) {
  timer_->After(std::chrono::seconds(1), [this] { Reap(); });
}

ServiceCore::~ServiceCore() {
  stopping_ = true;
  timer_.reset();  // joins: no Reap runs any more
  pool_.reset();   // finishes the queued work while the sessions still exist
}

int ServiceCore::live_sessions() const {
  std::lock_guard<std::mutex> lock(sessions_mu_);
  return static_cast<int>(sessions_.size());
}

core::Status ServiceCore::LoadMap() {
  auto buildings = store_->LoadBuildings();
  if (!buildings.ok()) return buildings.status();
  core::map::Map m;
  for (auto& b : *buildings) m.buildings.push_back(std::move(b.building));
  if (m.buildings.empty()) {
    std::lock_guard<std::mutex> lock(map_mu_);
    map_.reset();
    return core::Status::Ok();
  }
  auto indoor = core::map::IndoorMap::Create(std::move(m));
  if (!indoor.ok()) return indoor.status();
  auto shared = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
  std::lock_guard<std::mutex> lock(map_mu_);
  map_ = std::move(shared);
  return core::Status::Ok();
}

std::shared_ptr<const core::map::IndoorMap> ServiceCore::map() const {
  std::lock_guard<std::mutex> lock(map_mu_);
  return map_;
}

core::StatusOr<v1::ImportMapResponse> ServiceCore::ImportMap(const std::string& geojson) {
  auto parsed = formats::ParseMapGeoJson(geojson);
  if (!parsed.ok()) return parsed.status();
  v1::ImportMapResponse response;
  for (auto& b : parsed->buildings) {
    response.add_building_ids(b.id);
    response.set_levels(response.levels() + static_cast<int32_t>(b.levels.size()));
    response.set_rooms(response.rooms() + static_cast<int32_t>(b.rooms.size()));
    response.set_doors(response.doors() + static_cast<int32_t>(b.doors.size()));
    if (auto s = store_->SaveBuildingSync(std::move(b), geojson); !s.ok()) return s;
  }
  if (auto s = LoadMap(); !s.ok()) return s;
  return response;
}

void ServiceCore::BeginDrain() { draining_ = true; }

void ServiceCore::SaveAndDropAll() {
  std::map<std::string, std::shared_ptr<LiveSession>> sessions;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions.swap(sessions_);
  }
  for (auto& [id, s] : sessions) {
    std::lock_guard<std::mutex> lock(s->mu);
    SaveDevice(*s);
  }
  (void)store_->Flush();
}

void ServiceCore::SaveDevice(LiveSession& session) {
  // Precondition: session.mu held.
  if (session.engine == nullptr || session.broken || session.open.fresh_device()) return;
  storage::DeviceRecord device;
  device.device_id = session.open.device_id();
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

core::StatusOr<wire::SessionParams> ServiceCore::ParamsFor(const v1::OpenSession& open,
                                                           const std::string& initial_state) const {
  wire::SessionParams params;
  params.navigator = options_.navigator;
  params.limits = options_.limits;
  if (auto s = wire::ParamsFromOpen(open, &params); !s.ok()) return s;
  const InitialState state = InitialState::Decode(initial_state);
  params.mag_calibration = state.mag_calibration;
  params.step_length_m = state.step_length_m;
  params.step_length_confidence = state.step_length_confidence;
  params.map = map();
  params.door_reader = door_reader_;
  return params;
}

grpc::Status ServiceCore::OpenSession(const v1::OpenSession& open,
                                      const std::shared_ptr<StreamState>& stream,
                                      std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply) {
  if (draining_) return {grpc::StatusCode::UNAVAILABLE, "the server is shutting down"};
  if (live_sessions() >= options_.max_sessions) {
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "session limit reached (" + std::to_string(options_.max_sessions) + " live sessions)"};
  }
  InitialState state;
  if (!open.device_id().empty() && !open.fresh_device()) {
    auto device = store_->LoadDevice(open.device_id());
    if (!device.ok()) return ToGrpcStatus(device.status());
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
  auto params = ParamsFor(open, initial_state);
  if (!params.ok()) return ToGrpcStatus(params.status());
  auto engine = wire::SessionEngine::Create(std::move(*params));
  if (!engine.ok()) return ToGrpcStatus(engine.status());

  auto session = std::make_shared<LiveSession>();
  session->id = NewSessionId();
  session->open = open;
  session->engine = std::move(*engine);
  session->stream = stream;

  storage::SessionRecord record;
  record.session_id = session->id;
  record.device_id = open.device_id();
  if (open.has_building_id()) record.building_id = open.building_id();
  record.open_request = open.SerializeAsString();
  record.initial_state = initial_state;
  if (auto s = store_->CreateSessionSync(std::move(record)); !s.ok()) return ToGrpcStatus(s);
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions_[session->id] = session;
  }
  counters_.sessions_opened++;
  reply->set_session_id(session->id);
  reply->set_resumed(false);
  reply->set_last_sequence(0);
  reply->set_mag_calibration(state.mag_calibration ? "stored" : "none");
  if (state.step_length_m) reply->set_step_length_m(*state.step_length_m);
  reply->set_building_id(open.building_id());
  *out = std::move(session);
  return grpc::Status::OK;
}

core::StatusOr<std::unique_ptr<wire::SessionEngine>> ServiceCore::Rebuild(
    const storage::SessionRecord& record, const v1::NavigatorOverrides* overrides,
    const BatchFn& on_batch, int64_t* batches) {
  v1::OpenSession open;
  if (!open.ParseFromString(record.open_request)) {
    return core::Status(core::StatusCode::kDataLoss,
                        "sessions: open request of " + record.session_id + " does not parse");
  }
  if (overrides != nullptr) *open.mutable_options() = *overrides;
  auto params = ParamsFor(open, record.initial_state);
  if (!params.ok()) return params.status();
  auto engine = wire::SessionEngine::Create(std::move(*params));
  if (!engine.ok()) return engine.status();
  // In pages, so a long session does not hold every raw batch at once.
  int64_t after = 0;
  int64_t count = 0;
  while (true) {
    auto rows = store_->LoadBatches(record.session_id, after, 256);
    if (!rows.ok()) return rows.status();
    if (rows->empty()) break;
    for (auto& row : *rows) {
      v1::SensorBatch batch;
      if (!batch.ParseFromString(row.payload)) {
        return core::Status(core::StatusCode::kDataLoss, "raw_batches: batch " +
                                                             std::to_string(row.sequence) + " of " +
                                                             record.session_id + " does not parse");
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

grpc::Status ServiceCore::ResumeSession(const v1::ResumeSession& resume,
                                        const std::shared_ptr<StreamState>& stream,
                                        std::shared_ptr<LiveSession>* out,
                                        v1::SessionOpened* reply) {
  if (draining_) return {grpc::StatusCode::UNAVAILABLE, "the server is shutting down"};
  if (resume.session_id().empty()) {
    return {grpc::StatusCode::INVALID_ARGUMENT, "resume.session_id must not be empty"};
  }
  std::shared_ptr<LiveSession> session;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    auto it = sessions_.find(resume.session_id());
    if (it != sessions_.end()) session = it->second;
  }
  if (session) {
    {
      // From here on the previous stream applies nothing more...
      std::lock_guard<std::mutex> lock(session->mu);
      if (auto old = session->stream.lock(); old && old.get() != stream.get()) {
        old->Fail({grpc::StatusCode::ABORTED, "session resumed on another stream"});
      }
      session->stream = stream;
    }
    // ...and what it applied commits now, so last_sequence is exact.
    (void)store_->Flush();
    std::lock_guard<std::mutex> lock(session->mu);
    if (session->closed) {
      return {grpc::StatusCode::FAILED_PRECONDITION,
              "session " + session->id + " ended (end_of_walk); open a new one"};
    }
    if (session->broken) session->engine.reset();
    if (session->engine != nullptr) {
      session->last_activity = Clock::now();
      counters_.sessions_resumed++;
      reply->set_session_id(session->id);
      reply->set_resumed(true);
      reply->set_last_sequence(session->durable_seq);
      reply->set_building_id(session->open.building_id());
      *out = session;
      return grpc::Status::OK;
    }
  }
  // Not in memory (restart, eviction, or a failed write): rebuild from storage.
  auto record = store_->LoadSession(resume.session_id());
  if (!record.ok()) return ToGrpcStatus(record.status());
  if (record->closed_unix_ms) {
    return {grpc::StatusCode::FAILED_PRECONDITION,
            "session " + record->session_id + " ended (end_of_walk); open a new one"};
  }
  if (!session && live_sessions() >= options_.max_sessions) {
    return {grpc::StatusCode::RESOURCE_EXHAUSTED,
            "session limit reached (" + std::to_string(options_.max_sessions) + " live sessions)"};
  }
  int64_t batches = 0;
  auto engine = Rebuild(*record, nullptr, {}, &batches);
  if (!engine.ok()) return ToGrpcStatus(engine.status());
  auto fresh = std::make_shared<LiveSession>();
  fresh->id = record->session_id;
  (void)fresh->open.ParseFromString(record->open_request);
  fresh->engine = std::move(*engine);
  fresh->applied_seq = fresh->durable_seq = static_cast<uint64_t>(record->last_sequence);
  fresh->stream = stream;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    sessions_[fresh->id] = fresh;  // replaces a broken one
  }
  counters_.sessions_rebuilt++;
  Log()->info("session {} rebuilt from {} stored batches", fresh->id, batches);
  reply->set_session_id(fresh->id);
  reply->set_resumed(true);
  reply->set_last_sequence(fresh->durable_seq);
  reply->set_building_id(fresh->open.building_id());
  *out = std::move(fresh);
  return grpc::Status::OK;
}

void ServiceCore::Detach(const std::shared_ptr<LiveSession>& session, const StreamState* stream) {
  bool drop = false;
  {
    std::lock_guard<std::mutex> lock(session->mu);
    if (session->stream.lock().get() == stream || session->stream.expired()) {
      session->stream.reset();
      session->last_activity = Clock::now();
      SaveDevice(*session);
      drop = session->closed;
    }
  }
  if (drop) {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    auto it = sessions_.find(session->id);
    if (it != sessions_.end() && it->second == session) sessions_.erase(it);
  }
}

void ServiceCore::Reap() {
  if (stopping_) return;
  const auto now = Clock::now();
  std::vector<std::shared_ptr<LiveSession>> idle;
  {
    std::lock_guard<std::mutex> lock(sessions_mu_);
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      auto& s = it->second;
      std::unique_lock<std::mutex> l(s->mu, std::try_to_lock);
      if (l.owns_lock() && now - s->last_activity > options_.idle_timeout) {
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
      stream->Fail({grpc::StatusCode::DEADLINE_EXCEEDED,
                    "session " + s->id + " idle for more than " +
                        std::to_string(options_.idle_timeout.count()) + " s"});
    }
    SaveDevice(*s);
    s->engine.reset();
    counters_.sessions_evicted++;
  }
  if (!stopping_) timer_->After(std::chrono::seconds(1), [this] { Reap(); });
}

// -------------------------------------------------------------------- Tracks

namespace {

// Runs fn on the pool and finishes the unary reactor with its status.
template <typename Fn>
grpc::ServerUnaryReactor* RunUnary(grpc::CallbackServerContext* context, ThreadPool& pool, Fn fn) {
  auto* reactor = context->DefaultReactor();
  pool.Post([reactor, fn = std::move(fn)]() mutable {
    grpc::Status status;
    try {
      status = fn();
    } catch (const std::exception& e) {
      status = grpc::Status(grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what());
    }
    reactor->Finish(status);
  });
  return reactor;
}

}  // namespace

grpc::ServerUnaryReactor* TracksService::ListSessions(grpc::CallbackServerContext* context,
                                                      const v1::ListSessionsRequest* request,
                                                      v1::ListSessionsResponse* response) {
  return RunUnary(context, core_->pool(), [this, request, response]() -> grpc::Status {
    if (request->limit() < 0 || request->limit() > 10'000) {
      return {grpc::StatusCode::INVALID_ARGUMENT, "limit must be in [0, 10000]"};
    }
    storage::SessionFilter filter;
    if (!request->device_id().empty()) filter.device_id = request->device_id();
    if (request->has_from_unix_ms()) filter.created_from_unix_ms = request->from_unix_ms();
    if (request->has_to_unix_ms()) filter.created_to_unix_ms = request->to_unix_ms();
    filter.limit = request->limit() == 0 ? 100 : static_cast<size_t>(request->limit());
    auto sessions = core_->store().ListSessions(filter);
    if (!sessions.ok()) return ToGrpcStatus(sessions.status());
    for (const auto& s : *sessions) FillInfo(s, response->add_sessions());
    return grpc::Status::OK;
  });
}

namespace {

class GetTrackReactor final : public grpc::ServerWriteReactor<v1::TrackChunk> {
 public:
  GetTrackReactor(ServiceCore* core, const v1::GetTrackRequest& request)
      : core_(core), request_(request), alive_(std::make_shared<std::atomic<bool>>(true)) {
    core_->pool().Post([this] { Load(); });
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish({grpc::StatusCode::CANCELLED, "client went away"});
      return;
    }
    Next();
  }
  void OnCancel() override {}
  void OnDone() override {
    alive_->store(false);
    delete this;
  }

 private:
  void Load() {
    try {
      const double speed = request_.playback_speed();
      if (!std::isfinite(speed) || speed < 0 || speed > 1e6) {
        Finish({grpc::StatusCode::INVALID_ARGUMENT, "playback_speed must be in [0, 1e6]"});
        return;
      }
      if (request_.session_id().empty()) {
        Finish({grpc::StatusCode::INVALID_ARGUMENT, "session_id must not be empty"});
        return;
      }
      std::optional<int64_t> from, to;
      if (request_.has_from_t_ns()) from = request_.from_t_ns();
      if (request_.has_to_t_ns()) to = request_.to_t_ns();
      auto points = LoadTrack(core_->store(), request_.session_id(), from, to, request_.smoothed());
      if (!points.ok()) {
        Finish(ToGrpcStatus(points.status()));
        return;
      }
      points_ = std::move(*points);
      start_ = Clock::now();
      Next();
    } catch (const std::exception& e) {
      Finish({grpc::StatusCode::INTERNAL, e.what()});
    }
  }

  // Writes the next chunk: a fixed number of points, or when paced the
  // points of the next 100 ms of playback, at their time.
  void Next() {
    if (next_ >= points_.size()) {
      Finish(grpc::Status::OK);
      return;
    }
    chunk_.Clear();
    const double speed = request_.playback_speed();
    if (speed <= 0) {
      const size_t end = std::min(points_.size(),
                                  next_ + static_cast<size_t>(core_->options().track_chunk_points));
      for (; next_ < end; ++next_) *chunk_.add_points() = points_[next_];
      StartWrite(&chunk_);
      return;
    }
    const int64_t t0 = points_.front().t_ns();
    const int64_t window_end = points_[next_].t_ns() + static_cast<int64_t>(1e8 * speed);
    while (next_ < points_.size() && points_[next_].t_ns() < window_end) {
      *chunk_.add_points() = points_[next_++];
    }
    const auto due = start_ + std::chrono::nanoseconds(static_cast<int64_t>(
                                  static_cast<double>(chunk_.points(0).t_ns() - t0) / speed));
    auto alive = alive_;
    core_->timer().At(due, [this, alive] {
      if (alive->load()) StartWrite(&chunk_);
    });
  }

  ServiceCore* core_;
  v1::GetTrackRequest request_;
  std::vector<v1::TrackPoint> points_;
  size_t next_ = 0;
  v1::TrackChunk chunk_;
  Clock::time_point start_;
  std::shared_ptr<std::atomic<bool>> alive_;
};

}  // namespace

grpc::ServerWriteReactor<v1::TrackChunk>* TracksService::GetTrack(
    grpc::CallbackServerContext* /*context*/, const v1::GetTrackRequest* request) {
  return new GetTrackReactor(core_, *request);
}

grpc::ServerUnaryReactor* TracksService::ExportTrack(grpc::CallbackServerContext* context,
                                                     const v1::ExportTrackRequest* request,
                                                     v1::ExportTrackResponse* response) {
  return RunUnary(context, core_->pool(), [this, request, response]() -> grpc::Status {
    auto record = core_->store().LoadSession(request->session_id());
    if (!record.ok()) return ToGrpcStatus(record.status());
    std::optional<int64_t> from, to;
    if (request->has_from_t_ns()) from = request->from_t_ns();
    if (request->has_to_t_ns()) to = request->to_t_ns();
    auto points = LoadTrack(core_->store(), request->session_id(), from, to, request->smoothed());
    if (!points.ok()) return ToGrpcStatus(points.status());
    formats::ExportMeta meta;
    meta.session_id = record->session_id;
    meta.device_id = record->device_id;
    meta.created_unix_ms = record->created_unix_ms;
    if (record->first_t_ns) {
      meta.clock_offset_ns = formats::ClockOffsetNs(record->created_unix_ms, *record->first_t_ns);
    }
    v1::OpenSession open;
    if (open.ParseFromString(record->open_request) && open.has_start() &&
        open.start().has_alt_m()) {
      meta.start_alt_m = open.start().alt_m();
    }
    switch (request->format()) {
      case v1::ExportTrackRequest::FORMAT_GPX:
        response->set_content_type("application/gpx+xml");
        response->set_content(formats::WriteGpx(*points, meta));
        break;
      case v1::ExportTrackRequest::FORMAT_GEOJSON:
        response->set_content_type("application/geo+json");
        response->set_content(formats::WriteGeoJsonTrack(*points, meta));
        break;
      case v1::ExportTrackRequest::FORMAT_CSV:
        response->set_content_type("text/csv");
        response->set_content(formats::WriteCsvTrack(*points));
        break;
      default:
        return {grpc::StatusCode::INVALID_ARGUMENT,
                "format must be FORMAT_GPX, FORMAT_GEOJSON or FORMAT_CSV"};
    }
    response->set_point_count(static_cast<int64_t>(points->size()));
    return grpc::Status::OK;
  });
}

grpc::ServerUnaryReactor* TracksService::ReprocessSession(grpc::CallbackServerContext* context,
                                                          const v1::ReprocessRequest* request,
                                                          v1::ReprocessResponse* response) {
  return RunUnary(context, core_->pool(), [this, request, response]() -> grpc::Status {
    auto record = core_->store().LoadSession(request->session_id());
    if (!record.ok()) return ToGrpcStatus(record.status());
    const bool overridden = request->has_options();
    // Stored as a new session holding the same raw batches and the new points.
    storage::SessionRecord copy;
    if (request->store()) {
      copy.session_id = NewSessionId();
      copy.device_id = record->device_id;
      copy.building_id = record->building_id;
      v1::OpenSession open;
      (void)open.ParseFromString(record->open_request);
      if (overridden) *open.mutable_options() = request->options();
      copy.open_request = open.SerializeAsString();
      copy.initial_state = record->initial_state;
      copy.reprocessed_from = record->session_id;
      if (auto s = core_->store().CreateSessionSync(copy); !s.ok()) return ToGrpcStatus(s);
    }
    std::vector<v1::TrackPoint> points;
    int64_t batches = 0;
    auto engine = core_->Rebuild(
        *record, overridden ? &request->options() : nullptr,
        [&](storage::BatchRow& row, v1::BatchUpdate& update, int64_t first, int64_t last) {
          if (request->store()) {
            std::vector<storage::TrackPointRow> rows;
            for (const auto& p : update.points()) rows.push_back(ToRow(p));
            core_->store().AppendBatch(copy.session_id, row.sequence, std::move(row.payload),
                                       std::move(rows), first, last, nullptr);
          }
          for (auto& p : *update.mutable_points()) points.push_back(std::move(p));
        },
        &batches);
    if (!engine.ok()) return ToGrpcStatus(engine.status());
    if (request->store()) {
      if (record->closed_unix_ms) {
        core_->store().CloseSession(copy.session_id, NowUnixMs(), nullptr);
      }
      if (auto s = core_->store().Flush(); !s.ok()) return ToGrpcStatus(s);
      response->set_new_session_id(copy.session_id);
    }
    response->set_batches(batches);
    response->set_point_count(static_cast<int64_t>(points.size()));

    auto stored = LoadPoints(core_->store(), record->session_id, std::nullopt, std::nullopt);
    if (!stored.ok()) return ToGrpcStatus(stored.status());
    bool identical = stored->size() == points.size();
    double max_diff = 0.0;
    const size_t n = std::min(stored->size(), points.size());
    for (size_t i = 0; i < n; ++i) {
      const auto& a = (*stored)[i];
      const auto& b = points[i];
      if (a.SerializeAsString() != b.SerializeAsString()) identical = false;
      if (a.has_east_m() && b.has_east_m() && a.has_north_m() && b.has_north_m()) {
        max_diff =
            std::max(max_diff, std::hypot(a.east_m() - b.east_m(), a.north_m() - b.north_m()));
      }
    }
    response->set_identical_to_stored(identical);
    response->set_max_position_difference_m(max_diff);

    if (request->return_points()) {
      for (auto& p : points) *response->add_points() = std::move(p);
    }
    return grpc::Status::OK;
  });
}

// ---------------------------------------------------------------------- Maps

grpc::ServerUnaryReactor* MapsService::ImportMap(grpc::CallbackServerContext* context,
                                                 const v1::ImportMapRequest* request,
                                                 v1::ImportMapResponse* response) {
  return RunUnary(context, core_->pool(), [this, request, response]() -> grpc::Status {
    auto result = core_->ImportMap(request->geojson());
    if (!result.ok()) return ToGrpcStatus(result.status());
    *response = std::move(*result);
    return grpc::Status::OK;
  });
}

grpc::ServerUnaryReactor* MapsService::ListBuildings(grpc::CallbackServerContext* context,
                                                     const v1::ListBuildingsRequest* /*request*/,
                                                     v1::ListBuildingsResponse* response) {
  return RunUnary(context, core_->pool(), [this, response]() -> grpc::Status {
    auto map = core_->map();
    if (!map) return grpc::Status::OK;
    for (const auto& b : map->map().buildings) {
      auto* info = response->add_buildings();
      info->set_building_id(b.id);
      info->set_name(b.name);
      info->set_origin_lat_deg(b.origin.lat_deg);
      info->set_origin_lon_deg(b.origin.lon_deg);
      info->set_origin_alt_m(b.origin.alt_m);
      for (const auto& l : b.levels) info->add_levels(l.index);
      info->set_rooms(static_cast<int32_t>(b.rooms.size()));
      info->set_doors(static_cast<int32_t>(b.doors.size()));
    }
    return grpc::Status::OK;
  });
}

grpc::ServerUnaryReactor* MapsService::FindDoor(grpc::CallbackServerContext* context,
                                                const v1::FindDoorRequest* request,
                                                v1::FindDoorResponse* response) {
  return RunUnary(context, core_->pool(), [this, request, response]() -> grpc::Status {
    auto map = core_->map();
    if (!map) return {grpc::StatusCode::FAILED_PRECONDITION, "no indoor map is loaded"};
    if (request->text().size() > 256) {
      return {grpc::StatusCode::INVALID_ARGUMENT, "text: at most 256 bytes"};
    }
    if (request->max_candidates() < 0 || request->max_candidates() > 100) {
      return {grpc::StatusCode::INVALID_ARGUMENT, "max_candidates must be in [0, 100]"};
    }
    core::map::DoorQuery query;
    query.text = request->text();
    if (request->has_building_id()) query.building_id = request->building_id();
    if (request->has_floor()) query.level = request->floor();
    query.max_candidates = request->max_candidates() == 0 ? 5 : request->max_candidates();
    auto candidates = map->FindDoors(query);
    if (!candidates.ok()) return ToGrpcStatus(candidates.status());
    for (const auto& c : *candidates) {
      auto* out = response->add_candidates();
      out->set_building_id(c.building->id);
      out->set_door_id(c.door->id);
      out->set_door_text(c.door->text);
      out->set_floor(c.door->level);
      out->set_score(c.score);
      out->set_reason(c.reason);
      const auto pose = map->StartPoseAt(*c.building, *c.door);
      out->set_lat_deg(pose.geodetic.lat_deg);
      out->set_lon_deg(pose.geodetic.lon_deg);
      out->set_heading_deg(pose.heading_deg);
    }
    return grpc::Status::OK;
  });
}

}  // namespace seamnav::server
