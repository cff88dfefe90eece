// The Tracks service without the transport: listing sessions, loading a
// track (raw or smoothed), exporting it, and re-running a stored session.
// Speaks core::Status and the API's messages; no gRPC.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "seamnav/v1/tracks.pb.h"
#include "server/sessions/session_manager.h"
#include "server/storage/records.h"
#include "server/storage/store.h"

namespace seamnav::server {

// A track point as stored: the queryable columns and the serialised point
// without the fields the columns hold; FromRow puts them back (false when
// the payload does not parse).
storage::TrackPointRow ToRow(const v1::TrackPoint& point);
bool FromRow(const storage::TrackPointRow& row, v1::TrackPoint* point);

// The stored points with t_ns in [from_ns, to_ns] (inclusive, a missing bound
// is open), smoothed (wire::SmoothTrack) when asked: then the whole track is
// smoothed first, since an anchor's final offset may lie after the window.
core::StatusOr<std::vector<v1::TrackPoint>> LoadTrack(storage::Store& store,
                                                      const std::string& session_id,
                                                      std::optional<int64_t> from_ns,
                                                      std::optional<int64_t> to_ns, bool smoothed);

// Each call sees only what `principal` may see (Principal::Sees): another
// tenant's session is NOT_FOUND, as an unknown one is.
core::Status ListSessions(storage::Store& store, const Principal& principal,
                          const v1::ListSessionsRequest& request,
                          v1::ListSessionsResponse* response);
core::Status ExportTrack(storage::Store& store, const Principal& principal,
                         const v1::ExportTrackRequest& request, v1::ExportTrackResponse* response);
// Runs the session's stored batches through a new engine (with the
// request's option overrides), compares with the stored track, and stores
// the result as a new session when asked. Admins only (PERMISSION_DENIED).
core::Status ReprocessSession(SessionManager& sessions, const Principal& principal,
                              const v1::ReprocessRequest& request, v1::ReprocessResponse* response);

}  // namespace seamnav::server
