// The seamnav services behind the gRPC edge: Navigation (one bidirectional
// stream per session), Tracks and Maps, on the callback API.
//
// Threads. Reactions run on gRPC's small library pool and only move
// messages: each stream's requests are posted to the stream's strand on the
// navigation pool, where the session engine applies them; the batch and its
// track points are then queued to the store's writer thread, and the update
// is sent (from the writer's callback) once the write committed, so every
// acknowledged batch is durable. Unary and server-streaming calls do their
// reads on the same pool.
//
// Sessions. A live session (engine in memory) is attached to at most one
// stream. When its stream ends without end_of_walk the session stays
// resumable: in memory until idle_timeout, afterwards (or after a restart)
// rebuilt from its stored raw batches, which gives the same engine state
// because the engine is deterministic. Sessions past max_sessions are
// refused with RESOURCE_EXHAUSTED.
//
// Flow control. At most max_inflight_batches requests per stream are being
// processed or waiting for their commit; the next read starts only when one
// of them is answered, so a fast client is slowed to the server's pace
// instead of filling memory.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include <grpcpp/grpcpp.h>

#include "core/map/indoor_map.h"
#include "core/navigator.h"
#include "core/status.h"
#include "proto/wire/session_engine.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"
#include "server/executor.h"
#include "server/storage/store.h"

namespace seamnav::server {

struct ServiceOptions {
  int workers = 2;               // navigation pool threads
  int max_sessions = 10'000;     // live sessions (in memory)
  int max_inflight_batches = 8;  // per stream
  std::chrono::seconds idle_timeout{300};
  core::NavigatorOptions navigator;  // defaults, before per-session overrides
  wire::DecodeLimits limits;
  // GetTrack: points per streamed chunk.
  int track_chunk_points = 2'000;

  core::Status Validate() const;
};

// core::Status -> grpc::Status, the one place codes are chosen.
grpc::Status ToGrpcStatus(const core::Status& status);

struct ServiceCounters {
  std::atomic<int64_t> streams{0};
  std::atomic<int64_t> batches{0};
  std::atomic<int64_t> duplicates{0};
  std::atomic<int64_t> refused_batches{0};
  std::atomic<int64_t> dropped_samples{0};
  std::atomic<int64_t> sessions_opened{0};
  std::atomic<int64_t> sessions_resumed{0};
  std::atomic<int64_t> sessions_rebuilt{0};
  std::atomic<int64_t> sessions_evicted{0};
};

class LiveSession;
class StreamState;

// Shared state of the three services.
class ServiceCore {
 public:
  ServiceCore(const ServiceOptions& options, storage::Store* store, wire::DoorReader door_reader);
  ~ServiceCore();

  // Loads the stored buildings into the in-memory map.
  core::Status LoadMap();
  std::shared_ptr<const core::map::IndoorMap> map() const;
  // Parses, validates and stores a GeoJSON map document, then reloads.
  core::StatusOr<v1::ImportMapResponse> ImportMap(const std::string& geojson);

  // Stops accepting streams (UNAVAILABLE), then waits for queued work.
  void BeginDrain();
  bool draining() const { return draining_.load(); }
  // Saves every live session's device state and drops the sessions.
  void SaveAndDropAll();

  // Navigation.
  grpc::Status OpenSession(const v1::OpenSession& open, const std::shared_ptr<StreamState>& stream,
                           std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply);
  grpc::Status ResumeSession(const v1::ResumeSession& resume,
                             const std::shared_ptr<StreamState>& stream,
                             std::shared_ptr<LiveSession>* out, v1::SessionOpened* reply);
  void Detach(const std::shared_ptr<LiveSession>& session, const StreamState* stream);

  // Builds the engine of a stored session and runs its batches through it
  // (resume after a restart, ReprocessSession); on_batch (may be empty) sees
  // each stored batch with its update and the sample-time span it covered.
  using BatchFn = std::function<void(storage::BatchRow& row, v1::BatchUpdate& update,
                                     int64_t first_t_ns, int64_t last_t_ns)>;
  core::StatusOr<std::unique_ptr<wire::SessionEngine>> Rebuild(
      const storage::SessionRecord& record, const v1::NavigatorOverrides* overrides,
      const BatchFn& on_batch, int64_t* batches);

  ThreadPool& pool() { return *pool_; }
  Timer& timer() { return *timer_; }
  storage::Store& store() { return *store_; }
  const ServiceOptions& options() const { return options_; }
  ServiceCounters& counters() { return counters_; }
  int live_sessions() const;

 private:
  void Reap();
  core::StatusOr<wire::SessionParams> ParamsFor(const v1::OpenSession& open,
                                                const std::string& initial_state) const;
  void SaveDevice(LiveSession& session);

  ServiceOptions options_;
  storage::Store* store_;
  wire::DoorReader door_reader_;
  std::unique_ptr<ThreadPool> pool_;
  std::unique_ptr<Timer> timer_;
  ServiceCounters counters_;
  std::atomic<bool> draining_{false};
  std::atomic<bool> stopping_{false};

  mutable std::mutex map_mu_;
  std::shared_ptr<const core::map::IndoorMap> map_;

  mutable std::mutex sessions_mu_;
  std::map<std::string, std::shared_ptr<LiveSession>> sessions_;
};

class NavigationService final : public v1::Navigation::CallbackService {
 public:
  explicit NavigationService(ServiceCore* core) : core_(core) {}
  grpc::ServerBidiReactor<v1::NavigateRequest, v1::NavigateResponse>* Navigate(
      grpc::CallbackServerContext* context) override;

 private:
  ServiceCore* core_;
};

class TracksService final : public v1::Tracks::CallbackService {
 public:
  explicit TracksService(ServiceCore* core) : core_(core) {}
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
  ServiceCore* core_;
};

class MapsService final : public v1::Maps::CallbackService {
 public:
  explicit MapsService(ServiceCore* core) : core_(core) {}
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
  ServiceCore* core_;
};

}  // namespace seamnav::server
