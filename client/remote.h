// The `seamnav` commands that talk to a server: replay --server, tracks,
// maps and health. Each returns a process exit code and prints errors to
// stderr (2: bad usage, 1: the operation failed).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "client/replay.h"
#include "core/status.h"
#include "mapformats/floor_plan_image.h"
#include "mapformats/imdf.h"

namespace seamnav::client {

struct RemoteReplayOptions {
  std::string server;  // HOST:PORT
  std::string device_id = "seamnav-replay";
  std::optional<std::string> building_id;
  int max_inflight = 8;
};
// Streams the log's batches to the server as one session, then writes the
// stored track (Tracks.ExportTrack CSV, byte-identical to --offline's) to
// out_csv. Prints the session id.
int ReplayToServer(const ReplayOptions& options, const RemoteReplayOptions& remote,
                   const std::string& out_csv);

int TracksList(const std::string& server, const std::string& device_id, int limit);
// smoothed: the stored track smoothed (GetTrackRequest.smoothed).
int TracksGet(const std::string& server, const std::string& session_id,
              std::optional<int64_t> from_t_ns, std::optional<int64_t> to_t_ns, double speed,
              bool smoothed = false);
int TracksExport(const std::string& server, const std::string& session_id,
                 const std::string& format, const std::string& out, bool smoothed = false);
// Deletes a stored session (admin keys).
int TracksDelete(const std::string& server, const std::string& session_id);
// What `seamnav maps import` sends: a seamnav.map/1 document, or a plain
// GeoJSON floor plan of one level of a building.
struct MapImport {
  std::string file;  // a GeoJSON file; with imdf a folder of IMDF files
  // With floor_plan: a plain GeoJSON plan, or a PNG image placed and read
  // by `image` (its georef and classes; its plan part is the fields below).
  bool floor_plan = false;
  std::optional<formats::FloorPlanImageImport> image;
  bool imdf = false;
  std::string building_id;
  int level = 0;
  std::string building_name;
  std::string level_name;
};
int MapsImport(const std::string& server, const MapImport& import);
// The .geojson files of an IMDF folder (an unpacked IMDF archive), by name.
core::StatusOr<std::vector<formats::ImdfFile>> ReadImdfFolder(const std::string& folder);
int MapsList(const std::string& server);
int MapsFindDoor(const std::string& server, const std::string& text,
                 std::optional<std::string> building_id, std::optional<int> floor);
int Health(const std::string& server);
// API keys (admin keys only). KeysCreate prints the new key once on stdout.
int KeysCreate(const std::string& server, const std::string& tenant_id, const std::string& role,
               const std::string& label);
int KeysList(const std::string& server);
int KeysRevoke(const std::string& server, const std::string& key_id);

}  // namespace seamnav::client
