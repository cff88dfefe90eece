#include "client/remote.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "client/client.h"
#include "mapformats/png_image.h"
#include "mapformats/zip_archive.h"
#include "proto/wire/convert.h"

namespace seamnav::client {
namespace {

int Fail(const char* what, const core::Status& s) {
  std::fprintf(stderr, "seamnav %s: %s\n", what, s.message().c_str());
  return 1;
}

int Fail(const char* what, const grpc::Status& s) { return Fail(what, FromGrpc(s)); }

bool WriteFile(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out.write(content.data(), static_cast<std::streamsize>(content.size()));
  return static_cast<bool>(out);
}

}  // namespace

int ReplayToServer(const ReplayOptions& options, const RemoteReplayOptions& remote,
                   const std::string& out_csv) {
  auto channel = Connect(remote.server);
  v1::OpenSession open;
  open.set_device_id(remote.device_id);
  open.set_client("seamnav-replay");
  open.set_fresh_device(true);  // a log is its own device: no state from earlier runs
  if (remote.building_id) open.set_building_id(*remote.building_id);
  if (options.start) *open.mutable_start() = wire::ToProto(*options.start);
  StreamOptions stream_options;
  stream_options.max_inflight = remote.max_inflight;
  auto stream = SessionStream::Open(channel, open, stream_options);
  if (!stream.ok()) return Fail("replay", stream.status());
  int64_t problems = 0, dropped = 0;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) {
    if (u.has_problem()) {
      ++problems;
      std::fprintf(stderr, "batch %" PRIu64 " refused: %s\n", u.sequence(),
                   u.problem().message().c_str());
    }
    dropped += u.samples().dropped();
  });
  auto summary = ReadLogBatches(
      options, [&](v1::SensorBatch batch) { return (*stream)->Send(std::move(batch)); });
  if (!summary.ok()) return Fail("replay", summary.status());
  if (auto s = (*stream)->Close(); !s.ok()) return Fail("replay", s);
  const std::string session_id = (*stream)->session_id();

  auto stub = v1::Tracks::NewStub(channel);
  grpc::ClientContext context;
  v1::ExportTrackRequest request;
  request.set_session_id(session_id);
  request.set_format(v1::ExportTrackRequest::FORMAT_CSV);
  v1::ExportTrackResponse response;
  if (auto s = stub->ExportTrack(&context, request, &response); !s.ok()) return Fail("replay", s);
  if (!WriteFile(out_csv, response.content())) {
    std::fprintf(stderr, "seamnav replay: cannot write %s\n", out_csv.c_str());
    return 1;
  }
  std::fprintf(stderr,
               "seamnav replay: session %s: %lld records in %lld batches (%d reconnects, %lld "
               "refused, %lld samples dropped), %lld points -> %s\n",
               session_id.c_str(), static_cast<long long>(summary->records),
               static_cast<long long>(summary->batches), (*stream)->reconnects(),
               static_cast<long long>(problems), static_cast<long long>(dropped),
               static_cast<long long>(response.point_count()), out_csv.c_str());
  std::printf("%s\n", session_id.c_str());
  return 0;
}

int TracksList(const std::string& server, const std::string& device_id, int limit) {
  auto stub = v1::Tracks::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::ListSessionsRequest request;
  request.set_device_id(device_id);
  request.set_limit(limit);
  v1::ListSessionsResponse response;
  if (auto s = stub->ListSessions(&context, request, &response); !s.ok()) {
    return Fail("tracks list", s);
  }
  std::printf("%-32s  %-20s  %-15s  %8s  %8s  %s\n", "session", "device", "created_unix_ms",
              "batches", "points", "state");
  for (const auto& s : response.sessions()) {
    std::printf("%-32s  %-20s  %-15lld  %8llu  %8lld  %s\n", s.session_id().c_str(),
                s.device_id().c_str(), static_cast<long long>(s.created_unix_ms()),
                static_cast<unsigned long long>(s.last_sequence()),
                static_cast<long long>(s.point_count()),
                s.has_closed_unix_ms() ? "closed" : "open");
  }
  return 0;
}

int TracksGet(const std::string& server, const std::string& session_id,
              std::optional<int64_t> from_t_ns, std::optional<int64_t> to_t_ns, double speed,
              bool smoothed) {
  auto stub = v1::Tracks::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::GetTrackRequest request;
  request.set_session_id(session_id);
  if (from_t_ns) request.set_from_t_ns(*from_t_ns);
  if (to_t_ns) request.set_to_t_ns(*to_t_ns);
  request.set_playback_speed(speed);
  request.set_smoothed(smoothed);
  auto reader = stub->GetTrack(&context, request);
  v1::TrackChunk chunk;
  std::printf("t_s,lat_deg,lon_deg,floor,heading_deg,mode,step_count,accuracy_m\n");
  while (reader->Read(&chunk)) {
    for (const auto& p : chunk.points()) {
      std::printf("%.3f,", static_cast<double>(p.t_ns()) * 1e-9);
      if (p.has_lat_deg()) std::printf("%.8f", p.lat_deg());
      std::printf(",");
      if (p.has_lon_deg()) std::printf("%.8f", p.lon_deg());
      std::printf(",");
      if (p.has_floor()) std::printf("%d", p.floor());
      std::printf(",");
      if (p.has_heading_deg()) std::printf("%.2f", p.heading_deg());
      std::printf(",%s,%lld,", core::detect::ModeName(wire::FromProto(p.mode())),
                  static_cast<long long>(p.step_count()));
      if (p.has_accuracy_m()) std::printf("%.2f", p.accuracy_m());
      std::printf("\n");
    }
    std::fflush(stdout);
  }
  if (auto s = reader->Finish(); !s.ok()) return Fail("tracks get", s);
  return 0;
}

int TracksExport(const std::string& server, const std::string& session_id,
                 const std::string& format, const std::string& out, bool smoothed) {
  v1::ExportTrackRequest request;
  request.set_session_id(session_id);
  request.set_smoothed(smoothed);
  if (format == "gpx") {
    request.set_format(v1::ExportTrackRequest::FORMAT_GPX);
  } else if (format == "geojson") {
    request.set_format(v1::ExportTrackRequest::FORMAT_GEOJSON);
  } else if (format == "csv") {
    request.set_format(v1::ExportTrackRequest::FORMAT_CSV);
  } else {
    std::fprintf(stderr, "seamnav tracks export: --format must be gpx, geojson or csv\n");
    return 2;
  }
  auto stub = v1::Tracks::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::ExportTrackResponse response;
  if (auto s = stub->ExportTrack(&context, request, &response); !s.ok()) {
    return Fail("tracks export", s);
  }
  if (!WriteFile(out, response.content())) {
    std::fprintf(stderr, "seamnav tracks export: cannot write %s\n", out.c_str());
    return 1;
  }
  std::fprintf(stderr, "seamnav tracks export: %lld points (%s) -> %s\n",
               static_cast<long long>(response.point_count()), response.content_type().c_str(),
               out.c_str());
  return 0;
}

core::StatusOr<std::vector<formats::ImdfFile>> ReadImdfFolder(const std::string& folder) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) {
    return core::InvalidArgument(folder + " is not a folder (unpack an IMDF archive first)");
  }
  std::vector<formats::ImdfFile> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".geojson") continue;
    std::ifstream in(entry.path(), std::ios::binary);
    if (!in) return core::NotFound("cannot read " + entry.path().string());
    std::stringstream text;
    text << in.rdbuf();
    files.push_back({entry.path().filename().string(), text.str()});
  }
  if (ec) return core::NotFound("cannot list " + folder + ": " + ec.message());
  std::sort(files.begin(), files.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  if (files.empty()) return core::InvalidArgument(folder + " holds no .geojson files");
  return files;
}

int MapsImport(const std::string& server, const MapImport& import) {
  v1::ImportMapRequest request;
  std::error_code ec;
  if (import.imdf && std::filesystem::is_directory(import.file, ec)) {
    auto files = ReadImdfFolder(import.file);
    if (!files.ok()) {
      std::fprintf(stderr, "seamnav maps import: %s\n", files.status().message().c_str());
      return 1;
    }
    request.set_format(v1::MAP_FORMAT_IMDF);
    for (auto& f : *files) {
      auto* out = request.add_files();
      out->set_name(std::move(f.name));
      out->set_content(std::move(f.content));
    }
  } else {
    std::ifstream in(import.file, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "seamnav maps import: cannot read %s\n", import.file.c_str());
      return 1;
    }
    std::stringstream text;
    text << in.rdbuf();
    if (import.floor_plan && formats::LooksLikePng(text.view())) {
      if (!import.image) {
        std::fprintf(stderr,
                     "seamnav maps import: %s is a PNG image: give its --georef "
                     "LAT,LON,ROTATION_DEG,M_PER_PX\n",
                     import.file.c_str());
        return 2;
      }
      request.set_image(text.str());
      const formats::ImageGeoref& georef = import.image->georef;
      const formats::ImageClassification& classes = import.image->classes;
      auto* g = request.mutable_image_georef();
      g->set_centre_lat_deg(georef.centre_lat_deg);
      g->set_centre_lon_deg(georef.centre_lon_deg);
      g->set_rotation_deg(georef.rotation_deg);
      g->set_m_per_px(georef.m_per_px);
      g->set_walkable_min_luminance(classes.walkable_min_luminance);
      g->set_min_opaque_alpha(classes.min_opaque_alpha);
      g->set_transparent_walkable(classes.transparent_walkable);
      g->set_outside_from_edge(classes.outside_from_edge);
      g->set_edge_gap_m(classes.edge_gap_m);
      g->set_min_obstacle_m2(classes.min_obstacle_m2);
    } else if (import.image) {
      std::fprintf(stderr, "seamnav maps import: --georef is for a PNG floor-plan image\n");
      return 2;
    } else if (!import.imdf) {
      request.set_geojson(text.str());
    } else if (formats::LooksLikeZip(text.view())) {
      // An IMDF archive: sent as it is, unpacked by the server.
      request.set_format(v1::MAP_FORMAT_IMDF);
      request.set_archive(text.str());
    } else {
      std::fprintf(stderr, "seamnav maps import: %s is neither an IMDF folder nor a ZIP archive\n",
                   import.file.c_str());
      return 2;
    }
  }
  auto stub = v1::Maps::NewStub(Connect(server));
  grpc::ClientContext context;
  if (import.floor_plan) {
    request.set_format(request.has_image_georef() ? v1::MAP_FORMAT_FLOOR_PLAN_IMAGE
                                                  : v1::MAP_FORMAT_FLOOR_PLAN_GEOJSON);
    request.set_building_id(import.building_id);
    request.set_level(import.level);
    request.set_building_name(import.building_name);
    request.set_level_name(import.level_name);
  }
  v1::ImportMapResponse response;
  if (auto s = stub->ImportMap(&context, request, &response); !s.ok()) {
    return Fail("maps import", s);
  }
  for (const auto& id : response.building_ids()) std::printf("imported building %s\n", id.c_str());
  std::printf("%d levels, %d rooms, %d doors, %d floor plans\n", response.levels(),
              response.rooms(), response.doors(), response.floor_plans());
  return 0;
}

int TracksDelete(const std::string& server, const std::string& session_id) {
  auto stub = v1::Tracks::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::DeleteSessionRequest request;
  request.set_session_id(session_id);
  v1::DeleteSessionResponse response;
  if (auto s = stub->DeleteSession(&context, request, &response); !s.ok()) {
    return Fail("tracks delete", s);
  }
  std::fprintf(stderr, "seamnav tracks delete: session %s: %lld points, batches to %llu\n",
               session_id.c_str(), static_cast<long long>(response.points()),
               static_cast<unsigned long long>(response.last_sequence()));
  return 0;
}

int KeysCreate(const std::string& server, const std::string& tenant_id, const std::string& role,
               const std::string& label) {
  auto stub = v1::Keys::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::CreateKeyRequest request;
  request.set_tenant_id(tenant_id);
  request.set_role(role);
  request.set_label(label);
  v1::CreateKeyResponse response;
  if (auto s = stub->CreateKey(&context, request, &response); !s.ok()) {
    return Fail("keys create", s);
  }
  std::fprintf(stderr, "seamnav keys create: key %s, %s of tenant %s (shown once, keep it)\n",
               response.key().key_id().c_str(), response.key().role().c_str(),
               response.key().tenant_id().c_str());
  std::printf("%s\n", response.api_key().c_str());
  return 0;
}

int KeysList(const std::string& server) {
  auto stub = v1::Keys::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::ListKeysResponse response;
  if (auto s = stub->ListKeys(&context, v1::ListKeysRequest(), &response); !s.ok()) {
    return Fail("keys list", s);
  }
  std::printf("%-16s  %-16s  %-6s  %-15s  %-8s  %s\n", "key", "tenant", "role", "created_unix_ms",
              "state", "label");
  for (const auto& k : response.keys()) {
    std::printf("%-16s  %-16s  %-6s  %-15lld  %-8s  %s\n", k.key_id().c_str(),
                k.tenant_id().c_str(), k.role().c_str(),
                static_cast<long long>(k.created_unix_ms()),
                k.has_revoked_unix_ms() ? "revoked" : "active", k.label().c_str());
  }
  return 0;
}

int KeysRevoke(const std::string& server, const std::string& key_id) {
  auto stub = v1::Keys::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::RevokeKeyRequest request;
  request.set_key_id(key_id);
  v1::RevokeKeyResponse response;
  if (auto s = stub->RevokeKey(&context, request, &response); !s.ok()) {
    return Fail("keys revoke", s);
  }
  return 0;
}

int MapsList(const std::string& server) {
  auto stub = v1::Maps::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::ListBuildingsResponse response;
  if (auto s = stub->ListBuildings(&context, v1::ListBuildingsRequest(), &response); !s.ok()) {
    return Fail("maps list", s);
  }
  for (const auto& b : response.buildings()) {
    std::string levels;
    for (int l : b.levels()) levels += (levels.empty() ? "" : ",") + std::to_string(l);
    std::string plans;
    for (int l : b.floor_plan_levels()) plans += (plans.empty() ? "" : ",") + std::to_string(l);
    std::printf(
        "%-16s %-24s origin %.6f,%.6f  levels %s  rooms %d  doors %d  floor plans on levels %s\n",
        b.building_id().c_str(), b.name().c_str(), b.origin_lat_deg(), b.origin_lon_deg(),
        levels.c_str(), b.rooms(), b.doors(), plans.empty() ? "-" : plans.c_str());
  }
  return 0;
}

int MapsFindDoor(const std::string& server, const std::string& text,
                 std::optional<std::string> building_id, std::optional<int> floor) {
  auto stub = v1::Maps::NewStub(Connect(server));
  grpc::ClientContext context;
  v1::FindDoorRequest request;
  request.set_text(text);
  if (building_id) request.set_building_id(*building_id);
  if (floor) request.set_floor(*floor);
  v1::FindDoorResponse response;
  if (auto s = stub->FindDoor(&context, request, &response); !s.ok()) {
    return Fail("maps find-door", s);
  }
  if (response.candidates().empty()) std::printf("no door matches '%s'\n", text.c_str());
  for (const auto& c : response.candidates()) {
    std::printf("%.3f  %-10s %-10s floor %d  at %.7f,%.7f heading %.1f  (%s)\n", c.score(),
                c.building_id().c_str(), c.door_text().c_str(), c.floor(), c.lat_deg(), c.lon_deg(),
                c.heading_deg(), c.reason().c_str());
  }
  return 0;
}

int Health(const std::string& server) {
  auto s = CheckHealth(Connect(server));
  if (!s.ok()) return Fail("health", s);
  std::printf("SERVING\n");
  return 0;
}

}  // namespace seamnav::client
