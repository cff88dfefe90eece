// Plain rows of the storage tables (see schema.cc), as the Store reads and
// writes them. Values, cheap to move; no invariants beyond those documented.
//
// Times: *_unix_ms are wall-clock milliseconds since the Unix epoch; *_t_ns
// are nanoseconds on the device's monotonic clock (the sensor time base).
// Blobs (payload, open_request, initial_state) are opaque bytes to storage.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/calib/mag_calibrator.h"
#include "core/map/indoor_map.h"

namespace seamnav::storage {

// One estimated track point. lat/lon/floor are stored as columns (queryable,
// exported); everything else the server needs is in `payload`.
struct TrackPointRow {
  int64_t t_ns = 0;
  std::optional<double> lat_deg{};  // WGS84; finite when present
  std::optional<double> lon_deg{};
  std::optional<int> floor{};  // level index (0 ground, < 0 basement)
  int mode = 0;                // the navigator's mode enum, stored as its integer
  std::string payload{};       // opaque serialized point
  // Filled by Store::LoadTrack; ignored by Store::AppendBatch.
  int64_t seq = 0;             // 0-based index of the point in its session
  int64_t batch_sequence = 0;  // the raw batch the point was appended with
};

// One row of `sessions`.
struct SessionRecord {
  std::string session_id{};                  // non-empty, unique
  std::string device_id{};                   // non-empty
  std::optional<std::string> building_id{};  // not checked against `buildings`
  int64_t created_unix_ms = 0;               // 0 at CreateSession: the store's clock
  std::string open_request{};                // opaque: the serialized open message
  std::string initial_state{};               // opaque: device state the session started with
  // Maintained by AppendBatch (must be at their defaults for CreateSession):
  int64_t last_sequence = 0;                // highest durable batch sequence, 0 = none
  std::optional<int64_t> first_t_ns{};      // first_t_ns of the first batch
  std::optional<int64_t> last_t_ns{};       // last_t_ns of the latest batch
  int64_t point_count = 0;                  // track points stored, = next point's seq
  std::optional<int64_t> closed_unix_ms{};  // set by CloseSession
  // The session whose raw batches this one re-ran; must exist when given.
  std::optional<std::string> reprocessed_from{};
  // SHA-256 of the secret a resume must present (never the secret itself);
  // absent for sessions stored before secrets existed and for reprocessed
  // copies (they are never streamed).
  std::optional<std::string> resume_secret_sha256{};
  // The tenant the session belongs to (non-empty), and the API key that
  // opened it when that was a device key (its own sessions).
  std::string tenant_id = "default";
  std::optional<std::string> owner_key_id{};
  // The session's lease (store.h, "Leases"): the replica driving it (absent:
  // none) and the fencing token, which every acquisition increments.
  // CreateSession takes lease_holder (the session is then leased with token
  // 1) and ignores lease_token.
  std::optional<std::string> lease_holder{};
  int64_t lease_token = 0;
};

// A batch to append (Store::AppendBatch's arguments).
struct BatchWrite {
  std::string session_id;
  int64_t sequence = 0;          // > 0
  int64_t received_unix_ms = 0;  // set by the store
  std::string payload;
  std::vector<TrackPointRow> points;  // seq/batch_sequence are assigned, not read
  int64_t first_t_ns = 0;             // sample time range of the batch, first <= last
  int64_t last_t_ns = 0;
  // > 0: applied only while the session's lease_token equals it (otherwise
  // refused, IsLeaseLost); 0: not fenced (tools, reprocessed copies).
  int64_t lease_token = 0;
};

// One row of `replicas`: a server process sharing the database. Its leases
// hold while expires_unix_ms is in the future (Store::Heartbeat moves it on).
struct ReplicaRecord {
  std::string replica_id{};  // non-empty, unique per process start
  std::string host{};        // for operators: where it runs
  int64_t started_unix_ms = 0;
  int64_t heartbeat_unix_ms = 0;
  int64_t expires_unix_ms = 0;
};

// What Store::AcquireLease grants: the new fencing token and the session's
// last durable batch at that moment.
struct LeaseGrant {
  int64_t token = 0;
  int64_t last_sequence = 0;
};

// Bytes stored (raw batch and track point payloads) by the sessions of one
// tenant opened by one device key (none: opened without a device key).
struct StorageUsage {
  std::string tenant_id{};
  std::optional<std::string> owner_key_id{};
  int64_t bytes = 0;
};

// One row of `session_snapshots`: the session's engine state after batch
// `sequence` (opaque bytes to storage), written by the lease holder `lease_token`.
struct SnapshotRow {
  int64_t sequence = 0;
  int64_t lease_token = 0;
  std::string state{};
  int64_t created_unix_ms = 0;
};

// One row of `api_keys`: an API key as stored (never its secret).
struct ApiKeyRecord {
  std::string key_id{};         // non-empty, unique, public (shown in lists and logs)
  std::string tenant_id{};      // non-empty
  std::string role{};           // "device", "viewer" or "admin"
  std::string secret_sha256{};  // 32 bytes, unique
  std::string label{};          // the operator's note
  int64_t created_unix_ms = 0;  // 0 at SaveApiKey: the store's clock
  std::optional<int64_t> revoked_unix_ms{};
};

// Which sessions ListSessions returns: created_unix_ms in [from, to), newest
// first (created_unix_ms, then session_id, descending).
struct SessionFilter {
  std::optional<std::string> device_id{};
  std::optional<std::string> tenant_id{};
  std::optional<std::string> owner_key_id{};
  std::optional<int64_t> created_from_unix_ms{};  // inclusive
  std::optional<int64_t> created_to_unix_ms{};    // exclusive
  size_t limit = 100;                             // 0 = no limit
};

// One row of `raw_batches`.
struct BatchRow {
  int64_t sequence = 0;  // > 0
  int64_t received_unix_ms = 0;
  std::string payload{};  // opaque serialized batch
};

// One row of `devices`. SaveDevice replaces the whole row.
struct DeviceRecord {
  std::string device_id{};  // non-empty
  // Stored as MagCalibration::Export() text (10 significant digits, so a
  // round trip is exact to that precision, not bit for bit).
  std::optional<core::calib::MagCalibration> mag_calibration{};
  std::optional<double> step_length_m{};           // > 0 when present
  std::optional<double> step_length_confidence{};  // [0, 1] when present
  int64_t updated_unix_ms = 0;                     // 0 at SaveDevice: the store's clock
};

// A building as stored: the map model (an exact round trip of what was
// saved, optional fields and vector order included) and its import source.
struct StoredBuilding {
  core::map::Building building{};
  std::string tenant_id = "default";  // the tenant whose admins imported it
  std::string source_geojson{};       // empty when not requested
  int64_t imported_unix_ms = 0;
};

// For listing without loading geometry.
struct BuildingSummary {
  std::string id{};
  std::string name{};
  core::geo::Geodetic origin{};
  size_t level_count = 0;
  size_t room_count = 0;
  size_t door_count = 0;
  size_t corridor_count = 0;
  int64_t imported_unix_ms = 0;
};

}  // namespace seamnav::storage
