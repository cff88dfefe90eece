#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "server/service.h"
#include "server/sessions/tracks.h"

namespace seamnav::server {

using Clock = std::chrono::steady_clock;

grpc::ServerUnaryReactor* TracksService::ListSessions(grpc::CallbackServerContext* context,
                                                      const v1::ListSessionsRequest* request,
                                                      v1::ListSessionsResponse* response) {
  return RunUnary(context, sessions_->pool(), [this, request, response] {
    return server::ListSessions(sessions_->store(), *request, response);
  });
}

namespace {

class GetTrackReactor final : public grpc::ServerWriteReactor<v1::TrackChunk> {
 public:
  GetTrackReactor(SessionManager* sessions, const v1::GetTrackRequest& request)
      : sessions_(sessions), request_(request), alive_(std::make_shared<std::atomic<bool>>(true)) {
    sessions_->pool().Post([this] { Load(); });
  }

  void OnWriteDone(bool ok) override {
    if (!ok) {
      Finish(ToGrpcStatus(core::Cancelled("client went away")));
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
        Finish(ToGrpcStatus(core::InvalidArgument("playback_speed must be in [0, 1e6]")));
        return;
      }
      if (request_.session_id().empty()) {
        Finish(ToGrpcStatus(core::InvalidArgument("session_id must not be empty")));
        return;
      }
      std::optional<int64_t> from, to;
      if (request_.has_from_t_ns()) from = request_.from_t_ns();
      if (request_.has_to_t_ns()) to = request_.to_t_ns();
      auto points =
          LoadTrack(sessions_->store(), request_.session_id(), from, to, request_.smoothed());
      if (!points.ok()) {
        Finish(ToGrpcStatus(points.status()));
        return;
      }
      points_ = std::move(*points);
      start_ = Clock::now();
      Next();
    } catch (const std::exception& e) {
      Finish(ToGrpcStatus(core::Internal(e.what())));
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
      const size_t end = std::min(
          points_.size(), next_ + static_cast<size_t>(sessions_->options().track_chunk_points));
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
    sessions_->timer().At(due, [this, alive] {
      if (alive->load()) StartWrite(&chunk_);
    });
  }

  SessionManager* sessions_;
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
  return new GetTrackReactor(sessions_, *request);
}

grpc::ServerUnaryReactor* TracksService::ExportTrack(grpc::CallbackServerContext* context,
                                                     const v1::ExportTrackRequest* request,
                                                     v1::ExportTrackResponse* response) {
  return RunUnary(context, sessions_->pool(), [this, request, response] {
    return server::ExportTrack(sessions_->store(), *request, response);
  });
}

grpc::ServerUnaryReactor* TracksService::ReprocessSession(grpc::CallbackServerContext* context,
                                                          const v1::ReprocessRequest* request,
                                                          v1::ReprocessResponse* response) {
  return RunUnary(context, sessions_->pool(), [this, request, response] {
    return server::ReprocessSession(*sessions_, *request, response);
  });
}

}  // namespace seamnav::server
