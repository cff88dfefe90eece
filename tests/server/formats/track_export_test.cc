// Track export: GPX 1.1 structure and well-formedness (a built-in checker,
// and libxml2 when the build found it), GeoJSON counts and properties, and
// the CSV against client::FormatTrackRow for equivalent NavUpdates.
#include "server/formats/track_export.h"

#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "client/track_csv.h"
#include "core/navigator.h"
#include "tests/server/formats/xml_check.h"

#ifdef SEAMNAV_HAVE_LIBXML2
#include <libxml/parser.h>
#include <libxml/tree.h>
#endif

namespace seamnav::formats {
namespace {

using nlohmann::json;
using seamnav::v1::TrackPoint;
using testing::XmlChecker;
using testing::XmlElement;

constexpr std::string_view kGpxNs = "http://www.topografix.com/GPX/1/1";

// 2024-05-01T08:30:00Z in Unix ms.
constexpr int64_t kCreatedUnixMs = 1714552200000;

// Six points: unpositioned at first, then indoor dead reckoning, then an
// outdoor fused fix, one with NaN position, one far out of range.
std::vector<TrackPoint> SamplePoints() {
  std::vector<TrackPoint> pts;
  TrackPoint p;
  p.set_t_ns(5'000'000'000);
  p.set_at_step(false);
  p.set_mode(seamnav::v1::MODE_UNKNOWN);
  p.set_step_count(0);
  p.set_mag_calibration("none");
  pts.push_back(p);  // 0: nothing known

  p.Clear();
  p.set_t_ns(5'500'000'000);
  p.set_at_step(true);
  p.set_east_m(0.5);
  p.set_north_m(-0.25);
  p.set_lat_deg(32.02631234);
  p.set_lon_deg(118.78472345);
  p.set_floor(1);
  p.set_height_m(4.2);
  p.set_heading_deg(90.123);
  p.set_heading_absolute(true);
  p.set_source(seamnav::v1::POSITION_SOURCE_DEAD_RECKONING);
  p.set_mode(seamnav::v1::MODE_INDOOR);
  p.set_step_count(1);
  p.set_step_length_m(0.7);
  p.set_step_length_confidence(0.5);
  p.set_accuracy_m(2.05);
  p.set_mag_calibration("3d");
  p.set_gnss_vote(seamnav::v1::MODE_INDOOR);
  p.set_light_vote(seamnav::v1::MODE_INDOOR);
  p.set_mag_vote(seamnav::v1::MODE_UNKNOWN);
  pts.push_back(p);  // 1: indoor

  p.set_t_ns(6'000'000'000);
  p.set_at_step(false);
  p.set_east_m(10.0);
  p.set_lat_deg(32.0264);
  p.set_lon_deg(118.7848);
  p.clear_floor();
  p.clear_height_m();
  p.set_source(seamnav::v1::POSITION_SOURCE_FUSED);
  p.set_mode(seamnav::v1::MODE_OUTDOOR);
  p.set_step_count(2);
  p.set_gnss_vote(seamnav::v1::MODE_OUTDOOR);
  p.set_light_vote(seamnav::v1::MODE_OUTDOOR);
  p.set_mag_vote(seamnav::v1::MODE_OUTDOOR);
  pts.push_back(p);  // 2: outdoor

  p.set_t_ns(6'250'000'000);
  p.set_lat_deg(std::numeric_limits<double>::quiet_NaN());
  p.set_accuracy_m(std::numeric_limits<double>::infinity());
  pts.push_back(p);  // 3: NaN latitude: not positioned

  p.set_t_ns(6'500'000'000);
  p.set_lat_deg(95.0);
  p.clear_accuracy_m();
  pts.push_back(p);  // 4: latitude out of range: not positioned

  p.set_t_ns(7'000'000'000);
  p.set_lat_deg(-33.5);
  p.set_lon_deg(-70.25);
  p.set_mode(static_cast<seamnav::v1::Mode>(42));  // a value this build does not know
  pts.push_back(p);                                // 5: positioned, far away
  return pts;
}

ExportMeta SampleMeta() {
  ExportMeta m;
  m.session_id = "s-1 <&\"'>";
  m.device_id = "pixel\x01 \xff\xfe 7";  // a control character and invalid UTF-8
  m.created_unix_ms = kCreatedUnixMs;
  m.clock_offset_ns = ClockOffsetNs(kCreatedUnixMs, 5'000'000'000);
  m.start_alt_m = 10.0;
  return m;
}

std::vector<std::string> Lines(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string l;
  while (std::getline(ss, l)) out.push_back(l);
  return out;
}

TEST(FormatUtc, Iso8601WithMilliseconds) {
  EXPECT_EQ(FormatUtc(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(FormatUtc(int64_t{kCreatedUnixMs} * 1'000'000 + 250'999'999),
            "2024-05-01T08:30:00.250Z");
  EXPECT_EQ(FormatUtc(-1), "1969-12-31T23:59:59.999Z");
  EXPECT_EQ(FormatUtc(951'782'400'000'000'000), "2000-02-29T00:00:00.000Z");
}

TEST(ClockOffset, MapsTheFirstSampleToTheCreationTime) {
  const auto offset = ClockOffsetNs(kCreatedUnixMs, 123'456'789);
  ASSERT_TRUE(offset.has_value());
  EXPECT_EQ(123'456'789 + *offset, kCreatedUnixMs * 1'000'000);
  EXPECT_FALSE(ClockOffsetNs(std::numeric_limits<int64_t>::max() / 1000, 0).has_value());
  EXPECT_FALSE(ClockOffsetNs(-9'000'000'000'000, std::numeric_limits<int64_t>::max()).has_value());
}

// ------------------------------------------------------------------ GPX

TEST(Gpx, IsWellFormedGpx11) {
  const auto points = SamplePoints();
  const std::string gpx = WriteGpx(points, SampleMeta());
  XmlChecker checker;
  auto root = checker.Parse(gpx);
  ASSERT_TRUE(root.has_value()) << checker.error() << "\n" << gpx;
  EXPECT_EQ(root->name, "gpx");
  ASSERT_NE(root->Attr("xmlns"), nullptr);
  EXPECT_EQ(*root->Attr("xmlns"), kGpxNs);
  EXPECT_EQ(*root->Attr("version"), "1.1");
  EXPECT_EQ(*root->Attr("creator"), "seamnav");
  EXPECT_EQ(*root->Attr("xmlns:seamnav"), kGpxExtensionNamespace);
  EXPECT_EQ(*root->Attr("xsi:schemaLocation"),
            "http://www.topografix.com/GPX/1/1 http://www.topografix.com/GPX/1/1/gpx.xsd");

  // GPX 1.1 order: metadata, then trk. Metadata: name, desc, time, bounds.
  ASSERT_EQ(root->children.size(), 2u);
  const XmlElement& meta = root->children[0];
  ASSERT_EQ(meta.name, "metadata");
  ASSERT_EQ(meta.children.size(), 4u);
  EXPECT_EQ(meta.children[0].name, "name");
  EXPECT_EQ(meta.children[0].text, "seamnav session s-1 <&\"'>");  // escaped and read back
  EXPECT_EQ(meta.children[1].name, "desc");
  EXPECT_EQ(meta.children[1].text, "device pixel\xEF\xBF\xBD \xEF\xBF\xBD\xEF\xBF\xBD 7");
  EXPECT_EQ(meta.children[2].name, "time");
  EXPECT_EQ(meta.children[2].text, "2024-05-01T08:30:00.000Z");
  const XmlElement& bounds = meta.children[3];
  EXPECT_EQ(bounds.name, "bounds");
  EXPECT_EQ(*bounds.Attr("minlat"), "-33.50000000");
  EXPECT_EQ(*bounds.Attr("maxlat"), "32.02640000");
  EXPECT_EQ(*bounds.Attr("minlon"), "-70.25000000");
  EXPECT_EQ(*bounds.Attr("maxlon"), "118.78480000");

  const XmlElement& trk = root->children[1];
  ASSERT_EQ(trk.name, "trk");
  ASSERT_EQ(trk.children.size(), 3u);
  EXPECT_EQ(trk.children[0].name, "name");
  EXPECT_EQ(trk.children[1].name, "src");
  const XmlElement& seg = trk.children[2];
  ASSERT_EQ(seg.name, "trkseg");
  const auto trkpts = seg.Children("trkpt");
  ASSERT_EQ(trkpts.size(), 3u);  // points 1, 2 and 5
  ASSERT_EQ(seg.children.size(), 3u);

  const XmlElement& p1 = *trkpts[0];
  EXPECT_EQ(*p1.Attr("lat"), "32.02631234");
  EXPECT_EQ(*p1.Attr("lon"), "118.78472345");
  ASSERT_EQ(p1.children.size(), 3u);
  EXPECT_EQ(p1.children[0].name, "ele");
  EXPECT_EQ(p1.children[0].text, "14.200");  // start 10 m + 4.2 m
  EXPECT_EQ(p1.children[1].name, "time");
  EXPECT_EQ(p1.children[1].text, "2024-05-01T08:30:00.500Z");
  const XmlElement& ext = p1.children[2];
  EXPECT_EQ(ext.name, "extensions");
  auto value = [&ext](const char* name) -> std::string {
    const XmlElement* e = ext.Child(name);
    return e == nullptr ? "<absent>" : e->text;
  };
  EXPECT_EQ(value("seamnav:t_ns"), "5500000000");
  EXPECT_EQ(value("seamnav:at_step"), "true");
  EXPECT_EQ(value("seamnav:mode"), "indoor");
  EXPECT_EQ(value("seamnav:floor"), "1");
  EXPECT_EQ(value("seamnav:height_m"), "4.200");
  EXPECT_EQ(value("seamnav:heading_deg"), "90.12");
  EXPECT_EQ(value("seamnav:heading_absolute"), "true");
  EXPECT_EQ(value("seamnav:source"), "dead_reckoning");
  EXPECT_EQ(value("seamnav:step_count"), "1");
  EXPECT_EQ(value("seamnav:step_length_m"), "0.700");
  EXPECT_EQ(value("seamnav:accuracy_m"), "2.05");
  EXPECT_EQ(value("seamnav:gnss_vote"), "indoor");
  EXPECT_EQ(value("seamnav:light_vote"), "indoor");
  EXPECT_EQ(value("seamnav:mag_vote"), "<absent>");
  for (const XmlElement& e : ext.children) {
    EXPECT_EQ(e.name.rfind("seamnav:", 0), 0u) << e.name;
  }

  // Point 2: no floor or height, so no <ele>; outdoor, fused.
  const XmlElement& p2 = *trkpts[1];
  EXPECT_EQ(p2.Child("ele"), nullptr);
  EXPECT_EQ(p2.Child("extensions")->Child("seamnav:floor"), nullptr);
  EXPECT_EQ(p2.Child("extensions")->Child("seamnav:mode")->text, "outdoor");
  EXPECT_EQ(p2.Child("extensions")->Child("seamnav:source")->text, "fused");
  // Point 5: an unknown mode value is written as "unknown".
  EXPECT_EQ(trkpts[2]->Child("extensions")->Child("seamnav:mode")->text, "unknown");
  EXPECT_EQ(*trkpts[2]->Attr("lat"), "-33.50000000");
}

TEST(Gpx, WithoutClockOrAltitudeThereAreNoTimesOrElevations) {
  ExportMeta meta;
  const std::string gpx = WriteGpx(SamplePoints(), meta);
  XmlChecker checker;
  auto root = checker.Parse(gpx);
  ASSERT_TRUE(root.has_value()) << checker.error();
  const XmlElement& metadata = root->children[0];
  EXPECT_EQ(metadata.children.size(), 2u);  // name, bounds
  EXPECT_EQ(metadata.children[0].text, "seamnav session");
  for (const XmlElement* p : root->Child("trk")->Child("trkseg")->Children("trkpt")) {
    EXPECT_EQ(p->Child("time"), nullptr);
    EXPECT_EQ(p->Child("ele"), nullptr);
  }
}

TEST(Gpx, AntimeridianIsMinus180) {
  TrackPoint p;
  p.set_lat_deg(-16.5);
  p.set_lon_deg(179.999999999);  // rounds to 180.00000000
  const std::string gpx = WriteGpx({&p, 1}, ExportMeta{});
  XmlChecker checker;
  auto root = checker.Parse(gpx);
  ASSERT_TRUE(root.has_value()) << checker.error();
  const auto trkpts = root->Child("trk")->Child("trkseg")->Children("trkpt");
  ASSERT_EQ(trkpts.size(), 1u);
  EXPECT_EQ(*trkpts[0]->Attr("lon"), "-180.00000000");
  EXPECT_EQ(*trkpts[0]->Attr("lat"), "-16.50000000");
}

TEST(Gpx, EmptyTrackIsValid) {
  const std::string gpx = WriteGpx({}, ExportMeta{});
  XmlChecker checker;
  auto root = checker.Parse(gpx);
  ASSERT_TRUE(root.has_value()) << checker.error();
  EXPECT_EQ(root->Child("metadata")->Child("bounds"), nullptr);
  EXPECT_TRUE(root->Child("trk")->Child("trkseg")->children.empty());
}

TEST(XmlChecker, RejectsWhatIsNotWellFormed) {
  for (const char* bad :
       {"<a><b></a></b>", "<a x=1/>", "<a>&nbsp;</a>", "<a>x < y</a>", "<a x='1' x='2'/>",
        "<a/><b/>", "<p:a/>", "<a>\x01</a>", "<a>\xff</a>", "<a>]]></a>", "<a>&#0;</a>", ""}) {
    XmlChecker checker;
    EXPECT_FALSE(checker.Parse(bad).has_value()) << bad;
  }
  XmlChecker checker;
  EXPECT_TRUE(checker.Parse("<?xml version=\"1.0\"?>\n<a xmlns:p=\"u\"><p:b y=\"&amp;\"/></a>\n")
                  .has_value())
      << checker.error();
}

#ifdef SEAMNAV_HAVE_LIBXML2
// Namespace URI of an element, "" if none.
std::string Ns(const xmlNode* n) {
  return n->ns != nullptr && n->ns->href != nullptr ? reinterpret_cast<const char*>(n->ns->href)
                                                    : "";
}
std::string Name(const xmlNode* n) { return reinterpret_cast<const char*>(n->name); }
std::vector<const xmlNode*> Elements(const xmlNode* parent) {
  std::vector<const xmlNode*> out;
  for (const xmlNode* c = parent->children; c != nullptr; c = c->next) {
    if (c->type == XML_ELEMENT_NODE) out.push_back(c);
  }
  return out;
}

TEST(Gpx, Libxml2ParsesItWithTheRightNamespaces) {
  const std::string gpx = WriteGpx(SamplePoints(), SampleMeta());
  xmlDoc* doc = xmlReadMemory(gpx.data(), static_cast<int>(gpx.size()), "track.gpx", nullptr,
                              XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING);
  ASSERT_NE(doc, nullptr) << "libxml2 rejected the GPX";
  const xmlNode* root = xmlDocGetRootElement(doc);
  ASSERT_NE(root, nullptr);
  EXPECT_EQ(Name(root), "gpx");
  EXPECT_EQ(Ns(root), kGpxNs);
  const auto top = Elements(root);
  ASSERT_EQ(top.size(), 2u);
  EXPECT_EQ(Name(top[0]), "metadata");
  EXPECT_EQ(Name(top[1]), "trk");
  const auto trk = Elements(top[1]);
  ASSERT_EQ(trk.size(), 3u);
  const auto trkpts = Elements(trk[2]);
  ASSERT_EQ(trkpts.size(), 3u);
  for (const xmlNode* p : trkpts) {
    EXPECT_EQ(Name(p), "trkpt");
    EXPECT_EQ(Ns(p), kGpxNs);
    for (const xmlNode* c : Elements(p)) {
      EXPECT_EQ(Ns(c), kGpxNs) << Name(c);
      if (Name(c) != "extensions") continue;
      for (const xmlNode* e : Elements(c)) {
        EXPECT_EQ(Ns(e), kGpxExtensionNamespace) << Name(e);
      }
    }
  }
  xmlFreeDoc(doc);
}
#endif

// ------------------------------------------------------------------ GeoJSON

TEST(GeoJsonTrack, OneLineStringAndAFeaturePerPoint) {
  const auto points = SamplePoints();
  const json doc = json::parse(WriteGeoJsonTrack(points, SampleMeta()));
  EXPECT_EQ(doc["type"], "FeatureCollection");
  const json& features = doc["features"];
  ASSERT_EQ(features.size(), 1 + points.size());

  const json& track = features[0];
  EXPECT_EQ(track["type"], "Feature");
  EXPECT_EQ(track["geometry"]["type"], "LineString");
  ASSERT_EQ(track["geometry"]["coordinates"].size(), 3u);
  EXPECT_EQ(track["geometry"]["coordinates"][0], json::array({118.78472345, 32.02631234}));
  const json& tp = track["properties"];
  EXPECT_EQ(tp["feature_type"], "track");
  EXPECT_EQ(tp["session_id"], "s-1 <&\"'>");
  EXPECT_EQ(tp["device_id"], "pixel\x01 \xEF\xBF\xBD\xEF\xBF\xBD 7");
  EXPECT_EQ(tp["created_unix_ms"], kCreatedUnixMs);
  EXPECT_EQ(tp["point_count"], 6);
  EXPECT_EQ(tp["positioned_count"], 3);
  EXPECT_EQ(tp["start_t_ns"], 5'000'000'000);
  EXPECT_EQ(tp["end_t_ns"], 7'000'000'000);
  EXPECT_EQ(tp["start_time"], "2024-05-01T08:30:00.000Z");
  EXPECT_EQ(tp["end_time"], "2024-05-01T08:30:02.000Z");

  int null_geometries = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const json& f = features[1 + i];
    EXPECT_EQ(f["type"], "Feature");
    EXPECT_EQ(f["properties"]["feature_type"], "track_point");
    EXPECT_EQ(f["properties"]["index"], i);
    EXPECT_EQ(f["properties"]["t_ns"], points[i].t_ns());
    if (f["geometry"].is_null()) {
      ++null_geometries;
    } else {
      EXPECT_EQ(f["geometry"]["type"], "Point");
    }
  }
  EXPECT_EQ(null_geometries, 3);

  const json& p0 = features[1]["properties"];
  EXPECT_EQ(p0["mode"], "unknown");
  EXPECT_FALSE(p0.contains("east_m"));
  EXPECT_FALSE(p0.contains("heading_deg"));
  EXPECT_FALSE(p0.contains("gnss_vote"));
  const json& p1 = features[2]["properties"];
  EXPECT_EQ(p1["time"], "2024-05-01T08:30:00.500Z");
  EXPECT_EQ(p1["at_step"], true);
  EXPECT_EQ(p1["east_m"], 0.5);
  EXPECT_EQ(p1["north_m"], -0.25);
  EXPECT_EQ(p1["floor"], 1);
  EXPECT_EQ(p1["height_m"], 4.2);
  EXPECT_EQ(p1["heading_deg"], 90.123);
  EXPECT_EQ(p1["heading_absolute"], true);
  EXPECT_EQ(p1["source"], "dead_reckoning");
  EXPECT_EQ(p1["mode"], "indoor");
  EXPECT_EQ(p1["step_count"], 1);
  EXPECT_EQ(p1["step_length_m"], 0.7);
  EXPECT_EQ(p1["step_length_confidence"], 0.5);
  EXPECT_EQ(p1["accuracy_m"], 2.05);
  EXPECT_EQ(p1["mag_calibration"], "3d");
  EXPECT_EQ(p1["gnss_vote"], "indoor");
  EXPECT_FALSE(p1.contains("mag_vote"));
  // Point 3: NaN latitude and infinite accuracy are left out, not null.
  const json& p3 = features[4]["properties"];
  EXPECT_FALSE(p3.contains("lat_deg"));
  EXPECT_FALSE(p3.contains("accuracy_m"));
  EXPECT_EQ(p3["east_m"], 10.0);
}

TEST(GeoJsonTrack, FewerThanTwoPositionsGiveANullTrackGeometry) {
  std::vector<TrackPoint> points = SamplePoints();
  points.resize(2);
  const json doc = json::parse(WriteGeoJsonTrack(points, ExportMeta{}));
  EXPECT_TRUE(doc["features"][0]["geometry"].is_null());
  EXPECT_EQ(doc["features"][0]["properties"]["positioned_count"], 1);
  EXPECT_FALSE(doc["features"][0]["properties"].contains("start_time"));
  const json empty = json::parse(WriteGeoJsonTrack({}, ExportMeta{}));
  EXPECT_EQ(empty["features"].size(), 1u);
  EXPECT_EQ(empty["features"][0]["properties"]["point_count"], 0);
}

// ------------------------------------------------------------------ CSV

TEST(CsvTrack, HeaderEqualsTheReplayCommands) {
  EXPECT_EQ(kTrackCsvHeader, std::string_view(client::kTrackCsvHeader));
  const auto lines = Lines(WriteCsvTrack({}));
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0], client::kTrackCsvHeader);
}

seamnav::v1::Mode ToProto(core::detect::Mode m) {
  switch (m) {
    case core::detect::Mode::kIndoor:
      return seamnav::v1::MODE_INDOOR;
    case core::detect::Mode::kOutdoor:
      return seamnav::v1::MODE_OUTDOOR;
    case core::detect::Mode::kUnknown:
      break;
  }
  return seamnav::v1::MODE_UNKNOWN;
}

seamnav::v1::Mode ToProto(core::detect::Vote v) {
  switch (v) {
    case core::detect::Vote::kIndoor:
      return seamnav::v1::MODE_INDOOR;
    case core::detect::Vote::kOutdoor:
      return seamnav::v1::MODE_OUTDOOR;
    case core::detect::Vote::kUnusable:
      break;
  }
  return seamnav::v1::MODE_UNKNOWN;
}

// What the navigation service sends for a NavUpdate (the TrackPoint fields
// the CSV reads).
TrackPoint ToTrackPoint(const core::NavUpdate& u) {
  TrackPoint p;
  p.set_t_ns(u.t_ns);
  p.set_at_step(u.trigger == core::NavUpdate::Trigger::kStep);
  if (u.east_m) p.set_east_m(*u.east_m);
  if (u.north_m) p.set_north_m(*u.north_m);
  if (u.lat_deg) p.set_lat_deg(*u.lat_deg);
  if (u.lon_deg) p.set_lon_deg(*u.lon_deg);
  if (u.floor) p.set_floor(*u.floor);
  if (u.height_m) p.set_height_m(*u.height_m);
  if (u.heading_deg) p.set_heading_deg(*u.heading_deg);
  p.set_heading_absolute(u.heading_absolute);
  p.set_mode(ToProto(u.mode));
  p.set_step_count(u.step_count);
  p.set_step_length_m(u.step_length_m);
  p.set_step_length_confidence(u.step_length_confidence);
  if (u.accuracy_m) p.set_accuracy_m(*u.accuracy_m);
  p.set_gnss_vote(ToProto(u.decision.gnss));
  p.set_light_vote(ToProto(u.decision.light));
  p.set_mag_vote(ToProto(u.decision.mag));
  return p;
}

TEST(CsvTrack, RowsEqualFormatTrackRow) {
  std::mt19937_64 rng(20180101);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::bernoulli_distribution present(0.7);
  const core::detect::Vote votes[] = {core::detect::Vote::kUnusable, core::detect::Vote::kIndoor,
                                      core::detect::Vote::kOutdoor};
  const core::detect::Mode modes[] = {core::detect::Mode::kUnknown, core::detect::Mode::kIndoor,
                                      core::detect::Mode::kOutdoor};
  std::vector<core::NavUpdate> updates;
  for (int k = 0; k < 2000; ++k) {
    core::NavUpdate n;
    n.t_ns = static_cast<int64_t>(rng() % 4'000'000'000'000ull) - 1'000'000'000'000;
    n.trigger = rng() % 2 ? core::NavUpdate::Trigger::kStep : core::NavUpdate::Trigger::kTick;
    if (present(rng)) n.east_m = 500.0 * u(rng);
    if (present(rng)) n.north_m = 5.0 * u(rng);
    if (present(rng)) n.lat_deg = 90.0 * u(rng);
    if (present(rng)) n.lon_deg = 180.0 * u(rng);
    if (present(rng)) n.floor = static_cast<int>(rng() % 7) - 3;
    if (present(rng)) n.heading_deg = 180.0 + 180.0 * u(rng);
    n.mode = modes[rng() % 3];
    n.decision.gnss = votes[rng() % 3];
    n.decision.light = votes[rng() % 3];
    n.decision.mag = votes[rng() % 3];
    n.step_count = static_cast<int64_t>(rng() % 100000);
    n.step_length_m = 0.5 + 0.5 * u(rng);
    if (present(rng)) n.accuracy_m = 50.0 + 50.0 * u(rng);
    updates.push_back(n);
  }
  // Rounding edges: exact halves, negative zero, tiny negatives.
  core::NavUpdate edge;
  edge.t_ns = 1'500'000;  // 0.0015 s
  edge.east_m = -0.0004;
  edge.north_m = -0.0;
  edge.lat_deg = 0.000000005;
  edge.lon_deg = -0.000000005;
  edge.heading_deg = 359.995;
  edge.step_length_m = 0.0005;
  edge.accuracy_m = 0.125;
  updates.push_back(edge);
  updates.push_back(core::NavUpdate{});

  std::vector<TrackPoint> points;
  for (const auto& n : updates) points.push_back(ToTrackPoint(n));
  const auto lines = Lines(WriteCsvTrack(points));
  ASSERT_EQ(lines.size(), updates.size() + 1);
  EXPECT_EQ(lines[0], client::kTrackCsvHeader);
  for (size_t i = 0; i < updates.size(); ++i) {
    ASSERT_EQ(lines[i + 1], client::FormatTrackRow(updates[i])) << "update " << i;
  }
}

TEST(CsvTrack, KnownRowsAndNonFiniteCells) {
  const auto lines = Lines(WriteCsvTrack(SamplePoints()));
  ASSERT_EQ(lines.size(), 7u);
  EXPECT_EQ(lines[1], "5.000,,,,,,,unknown,,,,0,0.000,");
  EXPECT_EQ(lines[2],
            "5.500,0.500,-0.250,32.02631234,118.78472345,1,90.12,indoor,0,0,,1,0.700,2.05");
  EXPECT_EQ(lines[3],
            "6.000,10.000,-0.250,32.02640000,118.78480000,,90.12,outdoor,1,1,1,2,0.700,2.05");
  // NaN latitude and infinite accuracy: empty cells.
  EXPECT_EQ(lines[4], "6.250,10.000,-0.250,,118.78480000,,90.12,outdoor,1,1,1,2,0.700,");
  const std::string csv = WriteCsvTrack(SamplePoints());
  EXPECT_EQ(csv.back(), '\n');
}

}  // namespace
}  // namespace seamnav::formats
