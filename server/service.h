// The gRPC edge: Navigation (one bidirectional stream per session), Tracks
// and Maps on the callback API, each a thin layer over the transport-free
// session layer (server/sessions/): requests in, core::Status out, turned
// into a grpc::Status in one place (ToGrpcStatus).
//
// Threads. A batch is applied on the gRPC reaction thread that read it
// (one hand-off fewer), unless the stream has work queued on its strand or
// the batch carries a door photo; opening and resuming (storage reads,
// rebuilds), photos (OCR) and the unary and server-streaming calls run on
// the navigation pool, a stream's requests on its strand in order. The
// batch and its track points are then queued to the store's writer thread,
// and the update is sent (from the writer's callback) once the write
// committed, so every acknowledged batch is durable.
//
// Flow control. At most max_inflight_batches requests per stream are being
// processed or waiting for their commit; the next read starts only when one
// of them is answered, so a fast client is slowed to the server's pace
// instead of filling memory.
#pragma once

#include <grpcpp/grpcpp.h>

#include "core/status.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"
#include "server/sessions/session_manager.h"

namespace seamnav::server {

// core::Status -> grpc::Status, the one place codes are chosen
// (CanonicalCode).
grpc::Status ToGrpcStatus(const core::Status& status);

class NavigationService final : public v1::Navigation::CallbackService {
 public:
  explicit NavigationService(SessionManager* sessions) : sessions_(sessions) {}
  grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse>* Navigate(
      grpc::CallbackServerContext* context) override;

 private:
  SessionManager* sessions_;
};

class TracksService final : public v1::Tracks::CallbackService {
 public:
  explicit TracksService(SessionManager* sessions) : sessions_(sessions) {}
  grpc::ServerUnaryReactor* ListSessions(grpc::CallbackServerContext* context,
                                         const v1::ListSessionsRequest* request,
                                         v1::ListSessionsResponse* response) override;
  grpc::ServerWriteReactor<v1::TrackChunk>* GetTrack(grpc::CallbackServerContext* context,
                                                     const v1::GetTrackRequest* request) override;
  grpc::ServerUnaryReactor* ExportTrack(grpc::CallbackServerContext* context,
                                        const v1::ExportTrackRequest* request,
                                        v1::ExportTrackResponse* response) override;
  grpc::ServerUnaryReactor* ReprocessSession(grpc::CallbackServerContext* context,
                                             const v1::ReprocessRequest* request,
                                             v1::ReprocessResponse* response) override;

 private:
  SessionManager* sessions_;
};

class MapsService final : public v1::Maps::CallbackService {
 public:
  MapsService(SessionManager* sessions, MapCatalog* maps) : sessions_(sessions), maps_(maps) {}
  grpc::ServerUnaryReactor* ImportMap(grpc::CallbackServerContext* context,
                                      const v1::ImportMapRequest* request,
                                      v1::ImportMapResponse* response) override;
  grpc::ServerUnaryReactor* ListBuildings(grpc::CallbackServerContext* context,
                                          const v1::ListBuildingsRequest* request,
                                          v1::ListBuildingsResponse* response) override;
  grpc::ServerUnaryReactor* FindDoor(grpc::CallbackServerContext* context,
                                     const v1::FindDoorRequest* request,
                                     v1::FindDoorResponse* response) override;

 private:
  SessionManager* sessions_;  // its pool runs the calls
  MapCatalog* maps_;
};

// Runs fn (-> core::Status) on the pool and finishes the unary reactor with
// its status; an exception is INTERNAL.
template <typename Fn>
grpc::ServerUnaryReactor* RunUnary(grpc::CallbackServerContext* context, ThreadPool& pool, Fn fn) {
  auto* reactor = context->DefaultReactor();
  pool.Post([reactor, fn = std::move(fn)]() mutable {
    grpc::Status status;
    try {
      status = ToGrpcStatus(fn());
    } catch (const std::exception& e) {
      status = grpc::Status(grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what());
    }
    reactor->Finish(status);
  });
  return reactor;
}

}  // namespace seamnav::server
