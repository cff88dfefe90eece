// Track export: a session's seamnav.v1.TrackPoint list as GPX 1.1, GeoJSON
// (RFC 7946) or the CSV of `seamnav replay` (the formats of
// ExportTrackRequest.Format).
//
// Units and frames are those of seamnav.v1.TrackPoint (proto/seamnav/v1/
// common.proto): t_ns on the phone's monotonic clock, lat/lon WGS84 degrees,
// east/north metres in the session's local ENU plane, headings degrees
// clockwise from north, floors level indices, height_m barometric metres
// relative to the start.
//
// Robustness: absent optional fields are left out (GPX, GeoJSON) or written as
// empty cells (CSV); so are non-finite values. A point counts as positioned
// when it has a finite lat/lon with |lat| <= 90 and |lon| <= 180. Strings
// (session and device ids) are escaped for the format and invalid UTF-8 in
// them is replaced by U+FFFD.
//
// Numbers are formatted independently of the C locale. Pure functions,
// thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "seamnav/v1/common.pb.h"

namespace seamnav::formats {

// ExportTrackResponse.content_type of each format.
inline constexpr std::string_view kGpxContentType = "application/gpx+xml";
inline constexpr std::string_view kGeoJsonContentType = "application/geo+json";
inline constexpr std::string_view kCsvContentType = "text/csv";

// The GPX extension namespace (prefix "seamnav").
inline constexpr std::string_view kGpxExtensionNamespace = "https://seamnav.dev/gpx/1";

// What the exporters know about the session besides its points.
struct ExportMeta {
  std::string session_id;  // may be empty
  std::string device_id;   // may be empty
  // When the session was created: UTC milliseconds since the Unix epoch
  // (SessionInfo.created_unix_ms). The file's own time (GPX <metadata><time>).
  std::optional<int64_t> created_unix_ms;
  // The wall clock of the points: a point's UTC time is
  //   t_ns + clock_offset_ns   (nanoseconds since the Unix epoch).
  // Absent: points carry no wall-clock time (only t_ns). See ClockOffsetNs().
  std::optional<int64_t> clock_offset_ns;
  // Height of the session's start above the WGS84 ellipsoid, m (the start
  // fix's alt_m). With a point's height_m (relative to the start) it gives
  // the point's GPX <ele>; absent: no <ele>.
  std::optional<double> start_alt_m;
};

// The mapping the service uses when all it knows is the session record: the
// session's first sample time first_t_ns (SessionInfo.first_t_ns) happened at
// created_unix_ms, so a point's UTC is created_unix_ms + (t_ns - first_t_ns).
// nullopt if that overflows int64 nanoseconds (beyond the years 1678..2262).
std::optional<int64_t> ClockOffsetNs(int64_t created_unix_ms, int64_t first_t_ns);

// ISO 8601 UTC with milliseconds, "2024-05-01T08:30:00.250Z", for a time in
// nanoseconds since the Unix epoch (truncated towards the past to the ms).
std::string FormatUtc(int64_t unix_ns);

// GPX 1.1 (namespace http://www.topografix.com/GPX/1/1):
//   <gpx version="1.1" creator="seamnav" xmlns:seamnav="https://seamnav.dev/gpx/1">
//     <metadata> <name>session ID</name> <desc>device DEVICE</desc>
//                <time>created</time> <bounds .../> </metadata>
//     <trk> <name>session ID</name> <src>seamnav</src> <trkseg>
//       <trkpt lat lon> <ele/> <time/> <extensions> seamnav:... </extensions> </trkpt>
//     </trkseg> </trk>
//   </gpx>
// One <trkpt> per positioned point, in the given order (others are skipped;
// GPX needs lat/lon). lat/lon with 8 decimals (longitude 180 is written as
// -180: GPX longitudes lie in [-180, 180)); <ele> = start_alt_m +
// height_m when both are known; <time> when clock_offset_ns is known. Per
// point extensions, each only when known: seamnav:t_ns, at_step, mode
// ("unknown", "indoor", "outdoor"), floor, height_m, heading_deg,
// heading_absolute, source ("none", "dead_reckoning", "fused"), step_count,
// step_length_m, accuracy_m, gnss_vote, light_vote, mag_vote ("indoor",
// "outdoor"; absent when unusable). <bounds> covers the positioned points.
std::string WriteGpx(std::span<const seamnav::v1::TrackPoint> points, const ExportMeta& meta);

// GeoJSON FeatureCollection: first a "track" feature (LineString through the
// positioned points in order, [lon, lat] with 8 decimals; null geometry when
// fewer than two), with properties feature_type "track", session_id,
// device_id, created_unix_ms, point_count, positioned_count, start_t_ns,
// end_t_ns (and start_time / end_time when the clock is known); then one
// "track_point" feature per point, all of them in order (Point geometry, or
// null geometry when unpositioned), with properties feature_type, index, t_ns,
// time, at_step, east_m, north_m, lat_deg, lon_deg, floor, height_m,
// heading_deg, heading_absolute, source, mode, step_count, step_length_m,
// step_length_confidence, accuracy_m, mag_calibration, gnss_vote, light_vote,
// mag_vote (names as in GPX; absent when unknown). t_ns is a JSON integer:
// exact in the text, but JavaScript doubles lose nanoseconds above 2^53 ns
// (104 days of phone uptime).
std::string WriteGeoJsonTrack(std::span<const seamnav::v1::TrackPoint> points,
                              const ExportMeta& meta);

// The CSV of `seamnav replay` (client/track_csv.h): the header kTrackCsvHeader,
// then one row per point, each line ending in "\n". Columns: t_s = t_ns * 1e-9
// ("%.3f"), east_m / north_m ("%.3f"), lat_deg / lon_deg ("%.8f"), floor,
// heading_deg ("%.2f"), mode ("unknown", "indoor", "outdoor"), g_vote / l_vote
// / m_vote from gnss_vote / light_vote / mag_vote ("1" outdoor, "0" indoor,
// empty unknown), step_count, step_length_m ("%.3f"), accuracy_m ("%.2f").
// The rows equal client::FormatTrackRow() of the equivalent core::NavUpdate.
std::string WriteCsvTrack(std::span<const seamnav::v1::TrackPoint> points);

// The CSV header, without the line end. Must equal client/track_csv.h's
// kTrackCsvHeader (a test checks it).
inline constexpr std::string_view kTrackCsvHeader =
    "t_s,east_m,north_m,lat_deg,lon_deg,floor,heading_deg,mode,g_vote,l_vote,m_vote,step_count,"
    "step_length_m,accuracy_m";

}  // namespace seamnav::formats
