#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "server/service.h"
#include "server/sessions/tracks.h"

namespace seamnav::server {

using Clock = std::chrono::steady_clock;

grpc::ServerUnaryReactor* TracksService::ListSessions(grpc::CallbackServerContext* context,
                                                      const v1::ListSessionsRequest* request,
                                                      v1::ListSessionsResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return server::ListSessions(sessions_->store(), principal, *request, response);
                  });
}

namespace {

// Paced playback (playback_speed > 0) sends the points of each 100 ms of
// playback at their time, at least one point per chunk. Slower than 1/1000
// of real time is refused (and would keep a call open for years).
constexpr double kMinPlaybackSpeed = 1e-3;
constexpr double kMaxPlaybackSpeed = 1e6;

class GetTrackReactor final : public grpc::ServerWriteReactor<v1::TrackChunk> {
 public:
  GetTrackReactor(SessionManager* sessions, core::StatusOr<Principal> principal,
                  const v1::GetTrackRequest& request)
      : sessions_(sessions), request_(request), control_(std::make_shared<Control>()) {
    if (!principal.ok()) {
      FinishOnce(ToGrpcStatus(principal.status()));
      return;
    }
    principal_ = std::move(*principal);
    sessions_->pool().Post([this] { Load(); });
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      FinishOnce(ToGrpcStatus(core::Cancelled("client went away")));
      return;
    }
    Next();
  }
  // The client went away or the server is shutting down: end now rather
  // than at the next paced chunk (which may be far off).
  void OnCancel() override { FinishOnce(ToGrpcStatus(core::Cancelled("cancelled"))); }
  void OnDone() override {
    {
      std::lock_guard<std::recursive_mutex> lock(control_->mu);
      control_->done = true;
    }
    delete this;
  }

 private:
  // What a pending timer task needs to know after the reactor is gone.
  struct Control {
    std::recursive_mutex mu;  // reactions may run inline from StartWrite/Finish
    bool done = false;        // OnDone ran: the reactor is deleted
    bool finished = false;    // Finish was called
  };

  void FinishOnce(const grpc::Status& status) {
    {
      std::lock_guard<std::recursive_mutex> lock(control_->mu);
      if (control_->finished || control_->done) return;
      control_->finished = true;
    }
    Finish(status);
  }

  void Load() {
    try {
      const double speed = request_.playback_speed();
      if (!std::isfinite(speed) || speed < 0 || speed > kMaxPlaybackSpeed ||
          (speed > 0 && speed < kMinPlaybackSpeed)) {
        FinishOnce(ToGrpcStatus(core::InvalidArgument(
            "playback_speed must be 0 (as fast as possible) or in [0.001, 1e6]")));
        return;
      }
      if (request_.session_id().empty()) {
        FinishOnce(ToGrpcStatus(core::InvalidArgument("session_id must not be empty")));
        return;
      }
      std::optional<int64_t> from, to;
      if (request_.has_from_t_ns()) from = request_.from_t_ns();
      if (request_.has_to_t_ns()) to = request_.to_t_ns();
      if (auto visible = LoadVisibleSession(sessions_->store(), principal_, request_.session_id());
          !visible.ok()) {
        FinishOnce(ToGrpcStatus(visible.status()));
        return;
      }
      auto points =
          LoadTrack(sessions_->store(), request_.session_id(), from, to, request_.smoothed());
      if (!points.ok()) {
        FinishOnce(ToGrpcStatus(points.status()));
        return;
      }
      points_ = std::move(*points);
      start_ = Clock::now();
      Next();
    } catch (const std::exception& e) {
      FinishOnce(ToGrpcStatus(core::Internal(e.what())));
    }
  }

  // Writes the next chunk: a fixed number of points, or when paced the
  // points of the next 100 ms of playback, at their time.
  void Next() {
    if (next_ >= points_.size()) {
      FinishOnce(grpc::Status::OK);
      return;
    }
    chunk_.Clear();
    const double speed = request_.playback_speed();
    if (speed <= 0) {
      const size_t end = std::min(
          points_.size(), next_ + static_cast<size_t>(sessions_->options().track_chunk_points));
      for (; next_ < end; ++next_) *chunk_.add_points() = points_[next_];
      Write();
      return;
    }
    const int64_t t0 = points_.front().t_ns();
    const int64_t window_end = points_[next_].t_ns() + static_cast<int64_t>(1e8 * speed);
    do {
      *chunk_.add_points() = points_[next_++];
    } while (next_ < points_.size() && points_[next_].t_ns() < window_end);
    // speed >= kMinPlaybackSpeed and a track spans far less than 2^62 ns, so
    // the delay is finite and fits the clock.
    const double delay_ns = static_cast<double>(chunk_.points(0).t_ns() - t0) / speed;
    const auto due =
        start_ + std::chrono::nanoseconds(static_cast<int64_t>(std::min(delay_ns, 9.0e18)));
    auto control = control_;
    sessions_->timer().At(due, [this, control] {
      std::lock_guard<std::recursive_mutex> lock(control->mu);
      if (control->done || control->finished) return;
      StartWrite(&chunk_);
    });
  }

  void Write() {
    std::lock_guard<std::recursive_mutex> lock(control_->mu);
    if (control_->done || control_->finished) return;
    StartWrite(&chunk_);
  }

  SessionManager* sessions_;
  Principal principal_;
  v1::GetTrackRequest request_;
  std::vector<v1::TrackPoint> points_;
  size_t next_ = 0;
  v1::TrackChunk chunk_;
  Clock::time_point start_;
  std::shared_ptr<Control> control_;
};

}  // namespace

grpc::ServerWriteReactor<v1::TrackChunk>* TracksService::GetTrack(
    grpc::CallbackServerContext* context, const v1::GetTrackRequest* request) {
  return new GetTrackReactor(sessions_, CallerOf(*context, *auth_), *request);
}

grpc::ServerUnaryReactor* TracksService::ExportTrack(grpc::CallbackServerContext* context,
                                                     const v1::ExportTrackRequest* request,
                                                     v1::ExportTrackResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return server::ExportTrack(sessions_->store(), principal, *request, response);
                  });
}

grpc::ServerUnaryReactor* TracksService::ReprocessSession(grpc::CallbackServerContext* context,
                                                          const v1::ReprocessRequest* request,
                                                          v1::ReprocessResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return server::ReprocessSession(*sessions_, principal, *request, response);
                  });
}

grpc::ServerUnaryReactor* TracksService::DeleteSession(grpc::CallbackServerContext* context,
                                                       const v1::DeleteSessionRequest* request,
                                                       v1::DeleteSessionResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) {
                    return sessions_->Delete(principal, request->session_id(), response);
                  });
}

}  // namespace seamnav::server
