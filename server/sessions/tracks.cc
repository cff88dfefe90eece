#include "server/sessions/tracks.h"

#include <algorithm>
#include <cmath>

#include "proto/wire/convert.h"
#include "server/formats/track_export.h"

namespace seamnav::server {

namespace {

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
    if (!FromRow((*rows)[i], &points[i])) {
      return core::Status(core::StatusCode::kDataLoss,
                          "track_points: point " + std::to_string((*rows)[i].seq) + " of session " +
                              session_id + " does not parse");
    }
  }
  return points;
}

}  // namespace

storage::TrackPointRow ToRow(const v1::TrackPoint& p) {
  storage::TrackPointRow row;
  row.t_ns = p.t_ns();
  if (p.has_lat_deg()) row.lat_deg = p.lat_deg();
  if (p.has_lon_deg()) row.lon_deg = p.lon_deg();
  if (p.has_floor()) row.floor = p.floor();
  row.mode = p.mode();
  // The payload leaves out what the columns hold.
  v1::TrackPoint rest = p;
  rest.clear_t_ns();
  rest.clear_lat_deg();
  rest.clear_lon_deg();
  rest.clear_floor();
  rest.clear_mode();
  row.payload = rest.SerializeAsString();
  return row;
}

bool FromRow(const storage::TrackPointRow& row, v1::TrackPoint* p) {
  // Points stored before the payload left the columns out have them twice
  // (the same values).
  if (!p->ParseFromString(row.payload)) return false;
  p->set_t_ns(row.t_ns);
  if (row.lat_deg) {
    p->set_lat_deg(*row.lat_deg);
  } else {
    p->clear_lat_deg();
  }
  if (row.lon_deg) {
    p->set_lon_deg(*row.lon_deg);
  } else {
    p->clear_lon_deg();
  }
  if (row.floor) {
    p->set_floor(*row.floor);
  } else {
    p->clear_floor();
  }
  p->set_mode(static_cast<v1::Mode>(row.mode));
  return true;
}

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

core::Status ListSessions(storage::Store& store, const Principal& principal,
                          const v1::ListSessionsRequest& request,
                          v1::ListSessionsResponse* response) {
  if (request.limit() < 0 || request.limit() > 10'000) {
    return core::InvalidArgument("limit must be in [0, 10000]");
  }
  storage::SessionFilter filter;
  if (!request.device_id().empty()) filter.device_id = request.device_id();
  if (request.has_from_unix_ms()) filter.created_from_unix_ms = request.from_unix_ms();
  if (request.has_to_unix_ms()) filter.created_to_unix_ms = request.to_unix_ms();
  filter.limit = request.limit() == 0 ? 100 : static_cast<size_t>(request.limit());
  filter.tenant_id = principal.tenant_id;
  if (principal.role == Role::kDevice) filter.owner_key_id = principal.key_id;
  auto sessions = store.ListSessions(filter);
  if (!sessions.ok()) return sessions.status();
  for (const auto& s : *sessions) FillInfo(s, response->add_sessions());
  return core::Status::Ok();
}

core::Status ExportTrack(storage::Store& store, const Principal& principal,
                         const v1::ExportTrackRequest& request, v1::ExportTrackResponse* response) {
  auto record = LoadVisibleSession(store, principal, request.session_id());
  if (!record.ok()) return record.status();
  std::optional<int64_t> from, to;
  if (request.has_from_t_ns()) from = request.from_t_ns();
  if (request.has_to_t_ns()) to = request.to_t_ns();
  auto points = LoadTrack(store, request.session_id(), from, to, request.smoothed());
  if (!points.ok()) return points.status();
  formats::ExportMeta meta;
  meta.session_id = record->session_id;
  meta.device_id = record->device_id;
  meta.created_unix_ms = record->created_unix_ms;
  if (record->first_t_ns) {
    meta.clock_offset_ns = formats::ClockOffsetNs(record->created_unix_ms, *record->first_t_ns);
  }
  v1::OpenSession open;
  if (open.ParseFromString(record->open_request) && open.has_start() && open.start().has_alt_m()) {
    meta.start_alt_m = open.start().alt_m();
  }
  switch (request.format()) {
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
      return core::InvalidArgument("format must be FORMAT_GPX, FORMAT_GEOJSON or FORMAT_CSV");
  }
  response->set_point_count(static_cast<int64_t>(points->size()));
  return core::Status::Ok();
}

core::Status ReprocessSession(SessionManager& sessions, const Principal& principal,
                              const v1::ReprocessRequest& request,
                              v1::ReprocessResponse* response) {
  storage::Store& store = sessions.store();
  auto record = LoadVisibleSession(store, principal, request.session_id());
  if (!record.ok()) return record.status();
  if (!principal.is_admin()) {
    return core::PermissionDenied("reprocessing a session takes an admin key");
  }
  const bool overridden = request.has_options();
  // Stored as a new session holding the same raw batches and the new points.
  storage::SessionRecord copy;
  if (request.store()) {
    copy.session_id = NewSessionId();
    copy.device_id = record->device_id;
    copy.building_id = record->building_id;
    v1::OpenSession open;
    (void)open.ParseFromString(record->open_request);
    if (overridden) *open.mutable_options() = request.options();
    copy.open_request = open.SerializeAsString();
    copy.initial_state = record->initial_state;
    copy.reprocessed_from = record->session_id;
    copy.tenant_id = record->tenant_id;
    copy.owner_key_id = record->owner_key_id;
    if (auto s = store.CreateSessionSync(copy); !s.ok()) return s;
  }
  std::vector<v1::TrackPoint> points;
  int64_t batches = 0;
  auto engine = sessions.Rebuild(
      *record, overridden ? &request.options() : nullptr,
      [&](storage::BatchRow& row, v1::BatchUpdate& update, int64_t first, int64_t last) {
        if (request.store()) {
          std::vector<storage::TrackPointRow> rows;
          for (const auto& p : update.points()) rows.push_back(ToRow(p));
          store.AppendBatch(copy.session_id, row.sequence, std::move(row.payload), std::move(rows),
                            first, last, nullptr);
        }
        for (auto& p : *update.mutable_points()) points.push_back(std::move(p));
      },
      &batches);
  if (!engine.ok()) return engine.status();
  if (request.store()) {
    if (record->closed_unix_ms) store.CloseSession(copy.session_id, NowUnixMs(), nullptr);
    if (auto s = store.Flush(); !s.ok()) return s;
    response->set_new_session_id(copy.session_id);
  }
  response->set_batches(batches);
  response->set_point_count(static_cast<int64_t>(points.size()));

  auto stored = LoadPoints(store, record->session_id, std::nullopt, std::nullopt);
  if (!stored.ok()) return stored.status();
  bool identical = stored->size() == points.size();
  double max_diff = 0.0;
  const size_t n = std::min(stored->size(), points.size());
  for (size_t i = 0; i < n; ++i) {
    const auto& a = (*stored)[i];
    const auto& b = points[i];
    if (a.SerializeAsString() != b.SerializeAsString()) identical = false;
    if (a.has_east_m() && b.has_east_m() && a.has_north_m() && b.has_north_m()) {
      max_diff = std::max(max_diff, std::hypot(a.east_m() - b.east_m(), a.north_m() - b.north_m()));
    }
  }
  response->set_identical_to_stored(identical);
  response->set_max_position_difference_m(max_diff);

  if (request.return_points()) {
    for (auto& p : points) *response->add_points() = std::move(p);
  }
  return core::Status::Ok();
}

}  // namespace seamnav::server
