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
#include "seamnav/v1/keys.grpc.pb.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"
#include "server/sessions/session_manager.h"

namespace seamnav::server {

// core::Status -> grpc::Status, the one place codes are chosen
// (CanonicalCode).
grpc::Status ToGrpcStatus(const core::Status& status);

// The caller of a call: its `authorization` metadata checked once, at the
// edge (Authenticator::Authenticate); UNAUTHENTICATED otherwise.
core::StatusOr<Principal> CallerOf(const grpc::CallbackServerContext& context,
                                   const Authenticator& auth);

class NavigationService final : public v1::Navigation::CallbackService {
 public:
  NavigationService(SessionManager* sessions, const Authenticator* auth)
      : sessions_(sessions), auth_(auth) {}
  grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse>* Navigate(
      grpc::CallbackServerContext* context) override;

 private:
  SessionManager* sessions_;
  const Authenticator* auth_;
};

class TracksService final : public v1::Tracks::CallbackService {
 public:
  TracksService(SessionManager* sessions, const Authenticator* auth)
      : sessions_(sessions), auth_(auth) {}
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
  grpc::ServerUnaryReactor* DeleteSession(grpc::CallbackServerContext* context,
                                          const v1::DeleteSessionRequest* request,
                                          v1::DeleteSessionResponse* response) override;

 private:
  SessionManager* sessions_;
  const Authenticator* auth_;
};

class MapsService final : public v1::Maps::CallbackService {
 public:
  MapsService(SessionManager* sessions, MapCatalog* maps, const Authenticator* auth)
      : sessions_(sessions), maps_(maps), auth_(auth) {}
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
  const Authenticator* auth_;
};

class KeysService final : public v1::Keys::CallbackService {
 public:
  KeysService(SessionManager* sessions, Authenticator* auth) : sessions_(sessions), auth_(auth) {}
  grpc::ServerUnaryReactor* CreateKey(grpc::CallbackServerContext* context,
                                      const v1::CreateKeyRequest* request,
                                      v1::CreateKeyResponse* response) override;
  grpc::ServerUnaryReactor* ListKeys(grpc::CallbackServerContext* context,
                                     const v1::ListKeysRequest* request,
                                     v1::ListKeysResponse* response) override;
  grpc::ServerUnaryReactor* RevokeKey(grpc::CallbackServerContext* context,
                                      const v1::RevokeKeyRequest* request,
                                      v1::RevokeKeyResponse* response) override;

 private:
  SessionManager* sessions_;  // its pool runs the calls
  Authenticator* auth_;
};

// Authenticates the caller, then runs fn(const Principal&) -> core::Status
// on the pool and finishes the unary reactor with its status; an exception
// is INTERNAL.
template <typename Fn>
grpc::ServerUnaryReactor* RunUnary(grpc::CallbackServerContext* context, const Authenticator& auth,
                                   ThreadPool& pool, Fn fn) {
  auto* reactor = context->DefaultReactor();
  auto principal = CallerOf(*context, auth);
  if (!principal.ok()) {
    reactor->Finish(ToGrpcStatus(principal.status()));
    return reactor;
  }
  pool.Post([reactor, principal = std::move(*principal), fn = std::move(fn)]() mutable {
    grpc::Status status;
    try {
      status = ToGrpcStatus(fn(principal));
    } catch (const std::exception& e) {
      status = grpc::Status(grpc::StatusCode::INTERNAL, std::string("internal error: ") + e.what());
    }
    reactor->Finish(status);
  });
  return reactor;
}

}  // namespace seamnav::server
