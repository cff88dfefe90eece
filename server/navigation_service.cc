#include <spdlog/spdlog.h>

#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "server/service.h"

namespace seamnav::server {

namespace {

bool HasDoorImage(const v1::SensorBatch& batch) {
  for (const auto& door : batch.doors()) {
    if (door.has_image()) return true;
  }
  return false;
}

}  // namespace

// ------------------------------------------------------ the Navigate stream

class NavigateReactor;

// What outlives the reactor: strand tasks and store callbacks hold this.
class StreamState final : public StreamOwner, public std::enable_shared_from_this<StreamState> {
 public:
  StreamState(SessionManager* sessions, Principal principal, NavigateReactor* reactor)
      : sessions_(sessions),
        principal_(std::move(principal)),
        reactor_(reactor),
        strand_(std::make_shared<Strand>(&sessions->pool())) {}

  // Called on the reaction thread with a request read.
  void OnRequest(std::unique_ptr<v1::NavigateRequest> request);
  // The answer to request `ticket` (requests are numbered in read order;
  // answers are written in that order, whatever order they complete in).
  void Reply(uint64_t ticket, v1::NavigateResponse response);
  // Request `ticket` ends the stream with `status` (after the answers before it).
  void FailAt(uint64_t ticket, const grpc::Status& status);
  // Ends the stream now (takeover, idle, internal errors) after queued answers.
  void Fail(const grpc::Status& status);
  void Abort(const core::Status& status) override { Fail(ToGrpcStatus(status)); }
  void OnReadDone(bool ok, std::unique_ptr<v1::NavigateRequest> next);
  void OnWriteDone(bool ok);
  void OnCancel();
  void OnDone();
  bool alive();

 private:
  friend class NavigateReactor;
  // Process with exceptions turned into an INTERNAL end of the stream.
  void Run(uint64_t ticket, const v1::NavigateRequest& request);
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

  SessionManager* sessions_;
  const Principal principal_;  // the stream's caller, checked once at its start
  std::mutex mu_;
  NavigateReactor* reactor_;  // null after OnDone
  std::deque<v1::NavigateResponse> out_;
  bool writing_ = false;
  bool read_paused_ = false;
  bool reads_done_ = false;
  bool finished_ = false;
  int inflight_ = 0;
  int strand_tasks_ = 0;        // requests posted to the strand and not yet done
  bool applying_here_ = false;  // OnRequest is applying a batch on the reaction thread
  bool deferred_read_ = false;  // a read to start when that apply is done
  std::optional<grpc::Status> finish_status_;
  uint64_t next_ticket_ = 0;   // given to the next request read
  uint64_t next_to_send_ = 0;  // the ticket whose answer is written next
  struct Completion {
    std::optional<v1::NavigateResponse> response;
    std::optional<grpc::Status> status;
  };
  std::map<uint64_t, Completion> completed_;

  std::shared_ptr<Strand> strand_;
  // Touched only by the request being processed (on the strand or inline in
  // OnRequest; never two at once, see OnRequest) and by the Detach after OnDone.
  std::shared_ptr<LiveSession> session_;
};

class NavigateReactor final
    : public grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse> {
 public:
  NavigateReactor(SessionManager* sessions, Principal principal)
      : state_(std::make_shared<StreamState>(sessions, std::move(principal), this)) {
    sessions->counters().streams++;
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
      ServiceLog()->error("Navigate OnReadDone: {}", e.what());
      state_->Fail(ToGrpcStatus(core::Internal(e.what())));
    }
  }
  void OnWriteDone(bool ok) override {
    try {
      state_->OnWriteDone(ok);
    } catch (const std::exception& e) {
      ServiceLog()->error("Navigate OnWriteDone: {}", e.what());
    }
  }
  void OnCancel() override {
    try {
      state_->OnCancel();
    } catch (const std::exception& e) {
      ServiceLog()->error("Navigate OnCancel: {}", e.what());
    }
  }
  void OnDone() override {
    try {
      state_->OnDone();
    } catch (const std::exception& e) {
      ServiceLog()->error("Navigate OnDone: {}", e.what());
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
  bool here;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finish_status_ || finished_) return;
    ++inflight_;
    ticket = next_ticket_++;
    // A batch is applied right here, on the reaction thread, when nothing of
    // this stream waits on its strand (so the stream's order holds) and it
    // carries no door photo (OCR takes long; it goes to the pool). Opening,
    // resuming (storage reads, rebuilds) and photos run on the strand.
    here = request->has_batch() && strand_tasks_ == 0 && !HasDoorImage(request->batch());
    if (here) {
      applying_here_ = true;
    } else {
      ++strand_tasks_;
    }
    if (inflight_ < sessions_->options().max_inflight_batches) {
      a.read = true;
    } else {
      read_paused_ = true;
    }
  }
  if (here) {
    // No read starts while the batch is applied here (not this one's, nor one
    // an earlier answer would start: Complete defers it to us), so no other
    // request of this stream is applied at the same time, and the batches
    // are applied in their order.
    Run(ticket, *request);
    {
      std::lock_guard<std::mutex> lock(mu_);
      applying_here_ = false;
      if (deferred_read_) {
        deferred_read_ = false;
        a.read = true;
      }
    }
    Act(a);
    return;
  }
  std::shared_ptr<const v1::NavigateRequest> shared(std::move(request));
  strand_->Post([self = shared_from_this(), shared, ticket] {
    self->Run(ticket, *shared);
    std::lock_guard<std::mutex> lock(self->mu_);
    --self->strand_tasks_;
  });
  Act(a);
}

void StreamState::Run(uint64_t ticket, const v1::NavigateRequest& request) {
  try {
    Process(ticket, request);
  } catch (const std::exception& e) {
    ServiceLog()->error("Navigate: {}", e.what());
    FailAt(ticket, ToGrpcStatus(core::Internal(std::string("internal error: ") + e.what())));
  }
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
        inflight_ < sessions_->options().max_inflight_batches) {
      read_paused_ = false;
      // While OnRequest applies a batch on the reaction thread, the read is
      // its to start once the apply is done (see OnRequest).
      if (applying_here_) {
        deferred_read_ = true;
      } else {
        a.read = true;
      }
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
      if (!finish_status_) finish_status_ = ToGrpcStatus(core::Cancelled("write failed"));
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
    if (!finish_status_) finish_status_ = ToGrpcStatus(core::Cancelled("cancelled"));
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
    if (self->session_) self->sessions_->Detach(self->session_, self.get());
    self->session_.reset();
  });
}

void StreamState::Process(uint64_t ticket, const v1::NavigateRequest& request) {
  switch (request.kind_case()) {
    case v1::NavigateRequest::kOpen:
    case v1::NavigateRequest::kResume: {
      if (session_) {
        FailAt(ticket,
               ToGrpcStatus(core::FailedPrecondition(
                   "a session is already open on this stream; open or resume only as the first "
                   "request")));
        return;
      }
      v1::NavigateResponse response;
      std::shared_ptr<LiveSession> session;
      const core::Status s =
          request.kind_case() == v1::NavigateRequest::kOpen
              ? sessions_->Open(principal_, request.open(), shared_from_this(), &session,
                                response.mutable_opened())
              : sessions_->Resume(principal_, request.resume(), shared_from_this(), &session,
                                  response.mutable_opened());
      if (!s.ok()) {
        FailAt(ticket, ToGrpcStatus(s));
        return;
      }
      session_ = std::move(session);
      Reply(ticket, std::move(response));
      return;
    }
    case v1::NavigateRequest::kBatch:
      if (!session_) {
        FailAt(ticket, ToGrpcStatus(core::FailedPrecondition(
                           "the first request must open or resume a session")));
        return;
      }
      ProcessBatch(ticket, request.batch());
      return;
    case v1::NavigateRequest::KIND_NOT_SET:
      break;
  }
  FailAt(ticket, ToGrpcStatus(core::InvalidArgument("request: set one of open, resume, batch")));
}

void StreamState::ProcessBatch(uint64_t ticket, const v1::SensorBatch& batch) {
  sessions_->ApplyBatch(
      session_, this, batch,
      [self = shared_from_this(), ticket](core::StatusOr<v1::BatchUpdate> update) {
        if (!update.ok()) {
          self->FailAt(ticket, ToGrpcStatus(update.status()));
          return;
        }
        v1::NavigateResponse response;
        response.mutable_update()->Swap(&*update);
        self->Reply(ticket, std::move(response));
      });
}

grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse>* NavigationService::Navigate(
    grpc::CallbackServerContext* context) {
  class Refuse final : public grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse> {
   public:
    explicit Refuse(const core::Status& status) { Finish(ToGrpcStatus(status)); }
    void OnDone() override { delete this; }
  };
  if (sessions_->draining()) return new Refuse(core::Unavailable("the server is shutting down"));
  auto principal = CallerOf(*context, *auth_);
  if (!principal.ok()) return new Refuse(principal.status());
  return new NavigateReactor(sessions_, std::move(*principal));
}

}  // namespace seamnav::server
