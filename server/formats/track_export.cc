#include "server/formats/track_export.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <utility>

#include <nlohmann/json.hpp>

namespace seamnav::formats {
namespace {

using OrderedJson = nlohmann::ordered_json;
using seamnav::v1::TrackPoint;

// Fixed-point, like printf("%.*f") in the C locale (std::to_chars is exact
// and locale-independent, so the CSV matches client::FormatTrackRow).
void AppendFixed(std::string* out, double v, int precision) {
  char buf[400];  // enough for any double with up to 8 decimals ("%.8f" of 1e308)
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, precision);
  if (res.ec == std::errc()) out->append(buf, res.ptr);
}

std::string Fixed(double v, int precision) {
  std::string s;
  AppendFixed(&s, v, precision);
  return s;
}

// A finite optional value, or nullopt.
std::optional<double> Finite(bool has, double v) {
  if (!has || !std::isfinite(v)) return std::nullopt;
  return v;
}

struct LatLon {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
};

std::optional<LatLon> Positioned(const TrackPoint& p) {
  if (!p.has_lat_deg() || !p.has_lon_deg()) return std::nullopt;
  const double lat = p.lat_deg();
  const double lon = p.lon_deg();
  if (!std::isfinite(lat) || !std::isfinite(lon) || std::abs(lat) > 90.0 || std::abs(lon) > 180.0) {
    return std::nullopt;
  }
  return LatLon{lat, lon};
}

const char* ModeName(seamnav::v1::Mode m) {
  switch (m) {
    case seamnav::v1::MODE_INDOOR:
      return "indoor";
    case seamnav::v1::MODE_OUTDOOR:
      return "outdoor";
    default:
      return "unknown";  // MODE_UNKNOWN, or a value this build does not know
  }
}

// A detector vote: "indoor" / "outdoor", nullptr when the detector abstained.
const char* VoteName(seamnav::v1::Mode m) {
  switch (m) {
    case seamnav::v1::MODE_INDOOR:
      return "indoor";
    case seamnav::v1::MODE_OUTDOOR:
      return "outdoor";
    default:
      return nullptr;
  }
}

const char* SourceName(seamnav::v1::PositionSource s) {
  switch (s) {
    case seamnav::v1::POSITION_SOURCE_NONE:
      return "none";
    case seamnav::v1::POSITION_SOURCE_DEAD_RECKONING:
      return "dead_reckoning";
    case seamnav::v1::POSITION_SOURCE_FUSED:
      return "fused";
    default:
      return nullptr;
  }
}

std::optional<int64_t> UnixNs(const ExportMeta& meta, int64_t t_ns) {
  if (!meta.clock_offset_ns) return std::nullopt;
  int64_t unix_ns = 0;
  if (__builtin_add_overflow(t_ns, *meta.clock_offset_ns, &unix_ns)) return std::nullopt;
  return unix_ns;
}

std::optional<int64_t> MsToNs(int64_t unix_ms) {
  int64_t ns = 0;
  if (__builtin_mul_overflow(unix_ms, int64_t{1'000'000}, &ns)) return std::nullopt;
  return ns;
}

// ----------------------------------------------------------------- XML

// GPX longitudes lie in [-180, 180): the antimeridian is written as -180.
std::string GpxLon(double lon_deg) {
  std::string s = Fixed(lon_deg, 8);
  if (s == "180.00000000") s = "-180.00000000";
  return s;
}

// Appends `s` as XML character data / attribute value: markup characters
// escaped, characters XML 1.0 forbids (most C0 controls, U+FFFE/U+FFFF) and
// invalid UTF-8 replaced by U+FFFD.
void AppendXmlText(std::string* out, std::string_view s) {
  static constexpr char kReplacement[] = "\xEF\xBF\xBD";
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      switch (c) {
        case '&':
          *out += "&amp;";
          break;
        case '<':
          *out += "&lt;";
          break;
        case '>':
          *out += "&gt;";
          break;
        case '"':
          *out += "&quot;";
          break;
        case '\'':
          *out += "&apos;";
          break;
        case '\t':
          *out += "&#9;";  // kept through attribute-value normalisation
          break;
        case '\n':
          *out += "&#10;";
          break;
        case '\r':
          *out += "&#13;";
          break;
        default:
          if (c < 0x20 || c == 0x7F) {
            *out += kReplacement;
          } else {
            out->push_back(static_cast<char>(c));
          }
      }
      ++i;
      continue;
    }
    // A UTF-8 sequence: its length, the minimum code point for that length
    // (no overlong forms), and the code point.
    size_t len = 0;
    uint32_t cp = 0;
    uint32_t min = 0;
    if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1F, min = 0x80;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0F, min = 0x800;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07, min = 0x10000;
    }
    bool valid = len > 0 && i + len <= s.size();
    for (size_t k = 1; valid && k < len; ++k) {
      const auto cc = static_cast<unsigned char>(s[i + k]);
      valid = (cc & 0xC0) == 0x80;
      cp = (cp << 6) | (cc & 0x3F);
    }
    valid = valid && cp >= min && cp <= 0x10FFFF && !(cp >= 0xD800 && cp <= 0xDFFF) &&
            cp != 0xFFFE && cp != 0xFFFF;
    if (valid) {
      out->append(s.substr(i, len));
      i += len;
    } else {
      *out += kReplacement;
      ++i;  // resynchronise on the next byte
    }
  }
}

class XmlWriter {
 public:
  std::string& out() { return out_; }
  void Indent(int depth) { out_.append(static_cast<size_t>(2 * depth), ' '); }
  // <name>text</name> on its own line.
  void Element(int depth, std::string_view name, std::string_view text) {
    Indent(depth);
    out_ += '<';
    out_ += name;
    out_ += '>';
    AppendXmlText(&out_, text);
    out_ += "</";
    out_ += name;
    out_ += ">\n";
  }

 private:
  std::string out_;
};

// ----------------------------------------------------------------- JSON

// Rounded to 8 decimals (about 1 mm), as in the CSV.
double Round8(double deg) { return std::round(deg * 1e8) / 1e8; }

OrderedJson PointProperties(const TrackPoint& p, size_t index, const ExportMeta& meta) {
  OrderedJson j = OrderedJson::object();
  j["feature_type"] = "track_point";
  j["index"] = index;
  j["t_ns"] = p.t_ns();
  if (auto unix_ns = UnixNs(meta, p.t_ns())) j["time"] = FormatUtc(*unix_ns);
  j["at_step"] = p.at_step();
  if (auto v = Finite(p.has_east_m(), p.east_m())) j["east_m"] = *v;
  if (auto v = Finite(p.has_north_m(), p.north_m())) j["north_m"] = *v;
  if (auto ll = Positioned(p)) {
    j["lat_deg"] = ll->lat_deg;
    j["lon_deg"] = ll->lon_deg;
  }
  if (p.has_floor()) j["floor"] = p.floor();
  if (auto v = Finite(p.has_height_m(), p.height_m())) j["height_m"] = *v;
  if (auto v = Finite(p.has_heading_deg(), p.heading_deg())) {
    j["heading_deg"] = *v;
    j["heading_absolute"] = p.heading_absolute();
  }
  if (const char* s = SourceName(p.source())) j["source"] = s;
  j["mode"] = ModeName(p.mode());
  j["step_count"] = p.step_count();
  if (std::isfinite(p.step_length_m())) j["step_length_m"] = p.step_length_m();
  if (std::isfinite(p.step_length_confidence())) {
    j["step_length_confidence"] = p.step_length_confidence();
  }
  if (auto v = Finite(p.has_accuracy_m(), p.accuracy_m())) j["accuracy_m"] = *v;
  if (!p.mag_calibration().empty()) j["mag_calibration"] = p.mag_calibration();
  if (const char* v = VoteName(p.gnss_vote())) j["gnss_vote"] = v;
  if (const char* v = VoteName(p.light_vote())) j["light_vote"] = v;
  if (const char* v = VoteName(p.mag_vote())) j["mag_vote"] = v;
  return j;
}

std::string Dump(const OrderedJson& j) {
  return j.dump(-1, ' ', false, OrderedJson::error_handler_t::replace);
}

// ----------------------------------------------------------------- CSV

void AppendOpt(std::string* out, bool has, double v, int precision) {
  if (has && std::isfinite(v)) AppendFixed(out, v, precision);
}

void AppendVote(std::string* out, seamnav::v1::Mode vote) {
  if (vote == seamnav::v1::MODE_OUTDOOR) out->push_back('1');
  if (vote == seamnav::v1::MODE_INDOOR) out->push_back('0');
}

}  // namespace

std::optional<int64_t> ClockOffsetNs(int64_t created_unix_ms, int64_t first_t_ns) {
  const auto created_ns = MsToNs(created_unix_ms);
  int64_t offset = 0;
  if (!created_ns || __builtin_sub_overflow(*created_ns, first_t_ns, &offset)) return std::nullopt;
  return offset;
}

std::string FormatUtc(int64_t unix_ns) {
  using namespace std::chrono;
  const sys_time<nanoseconds> t{nanoseconds(unix_ns)};
  const sys_time<milliseconds> ms = floor<milliseconds>(t);
  const sys_days day = floor<days>(ms);
  const year_month_day ymd{day};
  const hh_mm_ss<milliseconds> hms{ms - day};
  char buf[48];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ",
                static_cast<int>(ymd.year()), static_cast<unsigned>(ymd.month()),
                static_cast<unsigned>(ymd.day()), static_cast<int>(hms.hours().count()),
                static_cast<int>(hms.minutes().count()), static_cast<int>(hms.seconds().count()),
                static_cast<int>(hms.subseconds().count()));
  return buf;
}

std::string WriteGpx(std::span<const TrackPoint> points, const ExportMeta& meta) {
  XmlWriter w;
  std::string& out = w.out();
  out +=
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<gpx version=\"1.1\" creator=\"seamnav\" xmlns=\"http://www.topografix.com/GPX/1/1\" "
      "xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
      "xsi:schemaLocation=\"http://www.topografix.com/GPX/1/1 "
      "http://www.topografix.com/GPX/1/1/gpx.xsd\" xmlns:seamnav=\"";
  out += kGpxExtensionNamespace;
  out += "\">\n";

  const std::string name =
      meta.session_id.empty() ? "seamnav session" : "seamnav session " + meta.session_id;
  std::optional<LatLon> lo;
  std::optional<LatLon> hi;
  for (const TrackPoint& p : points) {
    if (auto ll = Positioned(p)) {
      lo =
          lo ? LatLon{std::min(lo->lat_deg, ll->lat_deg), std::min(lo->lon_deg, ll->lon_deg)} : *ll;
      hi =
          hi ? LatLon{std::max(hi->lat_deg, ll->lat_deg), std::max(hi->lon_deg, ll->lon_deg)} : *ll;
    }
  }
  out += "  <metadata>\n";
  w.Element(2, "name", name);
  if (!meta.device_id.empty()) w.Element(2, "desc", "device " + meta.device_id);
  if (meta.created_unix_ms) {
    if (auto ns = MsToNs(*meta.created_unix_ms)) w.Element(2, "time", FormatUtc(*ns));
  }
  if (lo && hi) {
    out += "    <bounds minlat=\"" + Fixed(lo->lat_deg, 8) + "\" minlon=\"" + GpxLon(lo->lon_deg) +
           "\" maxlat=\"" + Fixed(hi->lat_deg, 8) + "\" maxlon=\"" + GpxLon(hi->lon_deg) + "\"/>\n";
  }
  out += "  </metadata>\n  <trk>\n";
  w.Element(2, "name", name);
  w.Element(2, "src", "seamnav");
  out += "    <trkseg>\n";
  for (const TrackPoint& p : points) {
    const auto ll = Positioned(p);
    if (!ll) continue;
    out +=
        "      <trkpt lat=\"" + Fixed(ll->lat_deg, 8) + "\" lon=\"" + GpxLon(ll->lon_deg) + "\">\n";
    const auto height = Finite(p.has_height_m(), p.height_m());
    if (height && meta.start_alt_m && std::isfinite(*meta.start_alt_m)) {
      w.Element(4, "ele", Fixed(*meta.start_alt_m + *height, 3));
    }
    if (auto unix_ns = UnixNs(meta, p.t_ns())) w.Element(4, "time", FormatUtc(*unix_ns));
    out += "        <extensions>\n";
    w.Element(5, "seamnav:t_ns", std::to_string(p.t_ns()));
    w.Element(5, "seamnav:at_step", p.at_step() ? "true" : "false");
    w.Element(5, "seamnav:mode", ModeName(p.mode()));
    if (p.has_floor()) w.Element(5, "seamnav:floor", std::to_string(p.floor()));
    if (height) w.Element(5, "seamnav:height_m", Fixed(*height, 3));
    if (auto v = Finite(p.has_heading_deg(), p.heading_deg())) {
      w.Element(5, "seamnav:heading_deg", Fixed(*v, 2));
      w.Element(5, "seamnav:heading_absolute", p.heading_absolute() ? "true" : "false");
    }
    if (const char* s = SourceName(p.source())) w.Element(5, "seamnav:source", s);
    w.Element(5, "seamnav:step_count", std::to_string(p.step_count()));
    if (std::isfinite(p.step_length_m())) {
      w.Element(5, "seamnav:step_length_m", Fixed(p.step_length_m(), 3));
    }
    if (auto v = Finite(p.has_accuracy_m(), p.accuracy_m())) {
      w.Element(5, "seamnav:accuracy_m", Fixed(*v, 2));
    }
    if (const char* v = VoteName(p.gnss_vote())) w.Element(5, "seamnav:gnss_vote", v);
    if (const char* v = VoteName(p.light_vote())) w.Element(5, "seamnav:light_vote", v);
    if (const char* v = VoteName(p.mag_vote())) w.Element(5, "seamnav:mag_vote", v);
    out += "        </extensions>\n      </trkpt>\n";
  }
  out += "    </trkseg>\n  </trk>\n</gpx>\n";
  return std::move(out);
}

std::string WriteGeoJsonTrack(std::span<const TrackPoint> points, const ExportMeta& meta) {
  OrderedJson line = OrderedJson::array();
  for (const TrackPoint& p : points) {
    if (auto ll = Positioned(p)) {
      line.push_back(OrderedJson::array({Round8(ll->lon_deg), Round8(ll->lat_deg)}));
    }
  }
  OrderedJson track = OrderedJson::object();
  track["type"] = "Feature";
  if (!meta.session_id.empty()) track["id"] = meta.session_id;
  if (line.size() >= 2) {
    track["geometry"] = {{"type", "LineString"}, {"coordinates", line}};
  } else {
    track["geometry"] = nullptr;  // a LineString needs two positions
  }
  OrderedJson props = OrderedJson::object();
  props["feature_type"] = "track";
  props["session_id"] = meta.session_id;
  props["device_id"] = meta.device_id;
  if (meta.created_unix_ms) props["created_unix_ms"] = *meta.created_unix_ms;
  props["point_count"] = points.size();
  props["positioned_count"] = line.size();
  if (!points.empty()) {
    props["start_t_ns"] = points.front().t_ns();
    props["end_t_ns"] = points.back().t_ns();
    if (auto ns = UnixNs(meta, points.front().t_ns())) props["start_time"] = FormatUtc(*ns);
    if (auto ns = UnixNs(meta, points.back().t_ns())) props["end_time"] = FormatUtc(*ns);
  }
  track["properties"] = std::move(props);

  // One feature per line: large tracks stay readable and diffable.
  std::string out = "{\"type\": \"FeatureCollection\", \"features\": [\n";
  out += Dump(track);
  for (size_t i = 0; i < points.size(); ++i) {
    const TrackPoint& p = points[i];
    OrderedJson f = OrderedJson::object();
    f["type"] = "Feature";
    if (auto ll = Positioned(p)) {
      f["geometry"] = {
          {"type", "Point"},
          {"coordinates", OrderedJson::array({Round8(ll->lon_deg), Round8(ll->lat_deg)})}};
    } else {
      f["geometry"] = nullptr;
    }
    f["properties"] = PointProperties(p, i, meta);
    out += ",\n";
    out += Dump(f);
  }
  out += "\n]}\n";
  return out;
}

std::string WriteCsvTrack(std::span<const TrackPoint> points) {
  std::string out(kTrackCsvHeader);
  out += '\n';
  out.reserve(out.size() + 120 * points.size());
  for (const TrackPoint& p : points) {
    AppendFixed(&out, static_cast<double>(p.t_ns()) * 1e-9, 3);
    out += ',';
    AppendOpt(&out, p.has_east_m(), p.east_m(), 3);
    out += ',';
    AppendOpt(&out, p.has_north_m(), p.north_m(), 3);
    out += ',';
    AppendOpt(&out, p.has_lat_deg(), p.lat_deg(), 8);
    out += ',';
    AppendOpt(&out, p.has_lon_deg(), p.lon_deg(), 8);
    out += ',';
    if (p.has_floor()) out += std::to_string(p.floor());
    out += ',';
    AppendOpt(&out, p.has_heading_deg(), p.heading_deg(), 2);
    out += ',';
    out += ModeName(p.mode());
    out += ',';
    AppendVote(&out, p.gnss_vote());
    out += ',';
    AppendVote(&out, p.light_vote());
    out += ',';
    AppendVote(&out, p.mag_vote());
    out += ',';
    out += std::to_string(p.step_count());
    out += ',';
    AppendOpt(&out, true, p.step_length_m(), 3);
    out += ',';
    AppendOpt(&out, p.has_accuracy_m(), p.accuracy_m(), 2);
    out += '\n';
  }
  return out;
}

}  // namespace seamnav::formats
