#include "core/nmea/nmea.h"

#include <charconv>
#include <cmath>
#include <system_error>

namespace seamnav::core::nmea {
namespace {

constexpr double kKnotToMps = 1852.0 / 3600.0;
constexpr double kKmhToMps = 1000.0 / 3600.0;
constexpr int64_t kNsPerSecond = 1'000'000'000;

bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsUpperAlnum(char c) { return (c >= 'A' && c <= 'Z') || IsDigit(c); }

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// Renders a field for an error message: quoted, shortened, non-printables escaped.
std::string Quote(std::string_view s) {
  constexpr std::size_t kMaxShown = 24;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      constexpr char kHex[] = "0123456789ABCDEF";
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 0xf]);
    }
  }
  if (s.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

// The fields of one sentence after the address: fields[1] is NMEA field 1.
struct Fields {
  std::array<std::string_view, kMaxFields> v{};
  int n = 0;  // including the address field v[0]
  // Field i, or empty when the sentence is shorter (callers check counts first).
  std::string_view operator[](int i) const { return i < n ? v[i] : std::string_view(); }
  int data_count() const { return n - 1; }
};

// Field decoding with error messages of the form
//   "GGA field 2 (latitude): '4961.000' has minutes >= 60".
class Reader {
 public:
  Reader(std::string_view type, const Fields& f) : type_(type), f_(f) {}

  std::string_view operator[](int i) const { return f_[i]; }

  Status Fail(StatusCode code, int i, const char* name, std::string_view what) const {
    std::string msg;
    msg.reserve(64);
    msg.append(type_).append(" field ").append(std::to_string(i)).append(" (").append(name);
    msg.append("): ").append(Quote(f_[i])).append(" ").append(what);
    return {code, std::move(msg)};
  }
  Status Syntax(int i, const char* name, std::string_view what) const {
    return Fail(StatusCode::kInvalidArgument, i, name, what);
  }
  Status Range(int i, const char* name, std::string_view what) const {
    return Fail(StatusCode::kOutOfRange, i, name, what);
  }

  // A decimal number; empty -> nullopt. Accepts a leading '+' or '-'.
  Status Double(int i, const char* name, double min, double max, std::optional<double>* out) const {
    out->reset();
    std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.front() == '+') s.remove_prefix(1);
    // from_chars would also take "inf"/"nan"; NMEA numbers are digits only.
    for (const char c : s) {
      if (!IsDigit(c) && c != '.' && c != '-') return Syntax(i, name, "is not a number");
    }
    double v = 0.0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size() || s.empty()) {
      return Syntax(i, name, "is not a number");
    }
    if (!std::isfinite(v) || v < min || v > max) {
      return Range(i, name, "is out of range [" + Short(min) + ", " + Short(max) + "]");
    }
    *out = v;
    return Status::Ok();
  }

  // A non-negative integer (digits only); empty -> nullopt.
  Status Int(int i, const char* name, int min, int max, std::optional<int>* out) const {
    out->reset();
    const std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.size() > 9) return Range(i, name, "is too long");
    int v = 0;
    for (const char c : s) {
      if (!IsDigit(c)) return Syntax(i, name, "is not an unsigned integer");
      v = v * 10 + (c - '0');
    }
    if (v < min || v > max) {
      return Range(i, name,
                   "is out of range [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    *out = v;
    return Status::Ok();
  }

  // A required integer.
  Status RequiredInt(int i, const char* name, int min, int max, int* out) const {
    if (f_[i].empty()) return Syntax(i, name, "is empty");
    std::optional<int> v;
    if (Status s = Int(i, name, min, max, &v); !s.ok()) return s;
    *out = *v;
    return Status::Ok();
  }

  // One hexadecimal digit (system / signal ID); empty -> nullopt.
  Status HexDigit(int i, const char* name, std::optional<int>* out) const {
    out->reset();
    const std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.size() != 1 || HexValue(s[0]) < 0) return Syntax(i, name, "is not one hex digit");
    *out = HexValue(s[0]);
    return Status::Ok();
  }

  // A single character out of `allowed`; empty -> '\0'.
  Status Char(int i, const char* name, std::string_view allowed, char* out) const {
    *out = '\0';
    const std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.size() != 1 || allowed.find(s[0]) == std::string_view::npos) {
      return Syntax(i, name, std::string("is not one of ").append(allowed));
    }
    *out = s[0];
    return Status::Ok();
  }

  // hhmmss[.s...] -> ns since midnight; empty -> nullopt.
  Status Time(int i, std::optional<int64_t>* out) const {
    static constexpr const char* kName = "UTC time";
    out->reset();
    const std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.size() < 6) return Syntax(i, kName, "is not hhmmss[.sss]");
    for (int k = 0; k < 6; ++k) {
      if (!IsDigit(s[k])) return Syntax(i, kName, "is not hhmmss[.sss]");
    }
    const int hh = (s[0] - '0') * 10 + (s[1] - '0');
    const int mm = (s[2] - '0') * 10 + (s[3] - '0');
    const int ss = (s[4] - '0') * 10 + (s[5] - '0');
    if (hh > 23) return Range(i, kName, "has hour > 23");
    if (mm > 59) return Range(i, kName, "has minute > 59");
    if (ss > 60) return Range(i, kName, "has second > 60");
    int64_t frac_ns = 0;
    if (s.size() > 6) {
      if (s[6] != '.') return Syntax(i, kName, "is not hhmmss[.sss]");
      int64_t scale = kNsPerSecond / 10;
      for (std::size_t k = 7; k < s.size(); ++k) {
        if (!IsDigit(s[k])) return Syntax(i, kName, "is not hhmmss[.sss]");
        frac_ns += (s[k] - '0') * scale;  // digits beyond 1 ns are ignored
        scale /= 10;
      }
    }
    *out = ((hh * 60 + mm) * 60 + ss) * kNsPerSecond + frac_ns;
    return Status::Ok();
  }

  // ddmmyy; empty -> nullopt.
  Status Date(int i, std::optional<UtcDate>* out) const {
    static constexpr const char* kName = "date";
    out->reset();
    const std::string_view s = f_[i];
    if (s.empty()) return Status::Ok();
    if (s.size() != 6) return Syntax(i, kName, "is not ddmmyy");
    for (const char c : s) {
      if (!IsDigit(c)) return Syntax(i, kName, "is not ddmmyy");
    }
    UtcDate d;
    d.day = (s[0] - '0') * 10 + (s[1] - '0');
    d.month = (s[2] - '0') * 10 + (s[3] - '0');
    const int yy = (s[4] - '0') * 10 + (s[5] - '0');
    d.year = yy < 80 ? 2000 + yy : 1900 + yy;
    if (d.month < 1 || d.month > 12) return Range(i, kName, "has month outside 1..12");
    if (d.day < 1 || d.day > 31) return Range(i, kName, "has day outside 1..31");
    *out = d;
    return Status::Ok();
  }

  // Latitude/longitude at fields i (d...dmm.mmm), i+1 (N/S), i+2, i+3 (E/W).
  // All four empty -> nullopt; partially empty is an error.
  Status Position(int i, std::optional<LatLon>* out) const {
    out->reset();
    const bool all_empty =
        f_[i].empty() && f_[i + 1].empty() && f_[i + 2].empty() && f_[i + 3].empty();
    if (all_empty) return Status::Ok();
    double lat = 0.0;
    double lon = 0.0;
    if (Status s = Coordinate(i, "latitude", 90, "NS", &lat); !s.ok()) return s;
    if (Status s = Coordinate(i + 2, "longitude", 180, "EW", &lon); !s.ok()) return s;
    *out = LatLon{lat, lon};
    return Status::Ok();
  }

 private:
  static std::string Short(double v) {
    char buf[32];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
    return ec == std::errc() ? std::string(buf, end) : std::string("?");
  }

  // Splits "dddmm.mmmm" textually (degrees = all integer digits but the last
  // two) so the conversion is exact and the minutes can be range-checked.
  Status Coordinate(int i, const char* name, int max_deg, std::string_view hemispheres,
                    double* out) const {
    const std::string_view s = f_[i];
    const std::string_view h = f_[i + 1];
    const char* hemi_name = max_deg == 90 ? "N/S" : "E/W";
    if (s.empty()) return Syntax(i, name, "is empty but its hemisphere is not");
    if (h.empty()) return Syntax(i + 1, hemi_name, "is empty but the coordinate is not");
    if (h.size() != 1 || hemispheres.find(h[0]) == std::string_view::npos) {
      return Syntax(i + 1, hemi_name,
                    std::string("is not ")
                        .append(hemispheres.substr(0, 1))
                        .append(" or ")
                        .append(hemispheres.substr(1, 1)));
    }
    const std::size_t dot = s.find('.');
    const std::size_t int_len = dot == std::string_view::npos ? s.size() : dot;
    if (int_len < 2) return Syntax(i, name, "has fewer than two digits of whole minutes");
    if (int_len > 9) return Syntax(i, name, "has too many integer digits");
    for (std::size_t k = 0; k < s.size(); ++k) {
      if (k == dot) continue;
      if (!IsDigit(s[k])) return Syntax(i, name, "is not d...dmm.mmmm");
    }
    if (dot != std::string_view::npos && dot + 1 == s.size()) {
      return Syntax(i, name, "has no digits after the decimal point");
    }
    int deg = 0;
    for (std::size_t k = 0; k + 2 < int_len; ++k) deg = deg * 10 + (s[k] - '0');
    double minutes = 0.0;
    const std::string_view min_text = s.substr(int_len - 2);
    const auto [end, ec] =
        std::from_chars(min_text.data(), min_text.data() + min_text.size(), minutes);
    if (ec != std::errc() || end != min_text.data() + min_text.size()) {
      return Syntax(i, name, "is not d...dmm.mmmm");
    }
    if (minutes >= 60.0) return Range(i, name, "has minutes >= 60");
    const double v = deg + minutes / 60.0;
    if (v > max_deg) {
      return Range(i, name, max_deg == 90 ? "is beyond 90 degrees" : "is beyond 180 degrees");
    }
    *out = (h[0] == 'S' || h[0] == 'W') ? -v : v;
    return Status::Ok();
  }

  std::string_view type_;
  const Fields& f_;
};

Status TooFewFields(std::string_view type, int have, int need) {
  return InvalidArgument(std::string(type) + " has " + std::to_string(have) +
                         " fields, expected at least " + std::to_string(need) +
                         " (truncated sentence?)");
}

bool IsFixMode(char mode) {
  // A autonomous, D differential, F float RTK, P precise, R RTK. Not: E
  // estimated (dead reckoning), M manual, N not valid, S simulator.
  return mode == 'A' || mode == 'D' || mode == 'F' || mode == 'P' || mode == 'R';
}

constexpr std::string_view kModeChars = "ADEFMNPRS";

#define SEAMNAV_RETURN_IF_ERROR(expr)   \
  do {                                  \
    if (Status _s = (expr); !_s.ok()) { \
      return _s;                        \
    }                                   \
  } while (false)

Status ParseGga(const Fields& f, Sentence* out) {
  const Reader r(Gga::kType, f);
  if (f.data_count() < 14) return TooFewFields(Gga::kType, f.data_count(), 14);
  Gga g;
  SEAMNAV_RETURN_IF_ERROR(r.Time(1, &g.utc_time_of_day_ns));
  SEAMNAV_RETURN_IF_ERROR(r.Position(2, &g.position));
  std::optional<int> quality;
  SEAMNAV_RETURN_IF_ERROR(r.Int(6, "fix quality", 0, 9, &quality));
  g.quality = quality.value_or(0);
  SEAMNAV_RETURN_IF_ERROR(r.Int(7, "satellites used", 0, 999, &g.satellites_used));
  SEAMNAV_RETURN_IF_ERROR(r.Double(8, "HDOP", 0.0, 1e4, &g.hdop));
  SEAMNAV_RETURN_IF_ERROR(r.Double(9, "altitude", -1e5, 1e7, &g.alt_msl_m));
  char unit = '\0';
  SEAMNAV_RETURN_IF_ERROR(r.Char(10, "altitude unit", "M", &unit));
  SEAMNAV_RETURN_IF_ERROR(r.Double(11, "geoid separation", -1e4, 1e4, &g.geoid_separation_m));
  SEAMNAV_RETURN_IF_ERROR(r.Char(12, "geoid separation unit", "M", &unit));
  SEAMNAV_RETURN_IF_ERROR(r.Double(13, "DGPS age", 0.0, 1e9, &g.dgps_age_s));
  // Field 14 (DGPS station ID) is not used.
  out->data = g;
  return Status::Ok();
}

Status ParseRmc(const Fields& f, Sentence* out) {
  const Reader r(Rmc::kType, f);
  if (f.data_count() < 11) return TooFewFields(Rmc::kType, f.data_count(), 11);
  Rmc m;
  SEAMNAV_RETURN_IF_ERROR(r.Time(1, &m.utc_time_of_day_ns));
  char status = '\0';
  SEAMNAV_RETURN_IF_ERROR(r.Char(2, "status", "AV", &status));
  m.status_active = status == 'A';
  SEAMNAV_RETURN_IF_ERROR(r.Position(3, &m.position));
  std::optional<double> knots;
  SEAMNAV_RETURN_IF_ERROR(r.Double(7, "speed", 0.0, 1e5, &knots));
  if (knots) m.speed_mps = *knots * kKnotToMps;
  SEAMNAV_RETURN_IF_ERROR(r.Double(8, "course", 0.0, 360.0, &m.course_deg));
  if (m.course_deg && *m.course_deg == 360.0) m.course_deg = 0.0;
  SEAMNAV_RETURN_IF_ERROR(r.Date(9, &m.date));
  std::optional<double> magvar;
  SEAMNAV_RETURN_IF_ERROR(r.Double(10, "magnetic variation", 0.0, 180.0, &magvar));
  int mode_field = 12;
  if (f.data_count() == 11 && f[11].size() == 1 && f[11] != "E" && f[11] != "W" &&
      kModeChars.find(f[11][0]) != std::string_view::npos) {
    // Some receivers (Motorola) drop the variation's E/W field but keep the
    // NMEA 2.3 mode, which then lands in field 11.
    mode_field = 11;
    magvar.reset();  // its sign is unknown
  } else {
    char magvar_dir = '\0';
    SEAMNAV_RETURN_IF_ERROR(r.Char(11, "magnetic variation E/W", "EW", &magvar_dir));
    if (magvar && (magvar_dir != '\0' || *magvar == 0.0)) {
      m.magnetic_variation_deg = magvar_dir == 'W' ? -*magvar : *magvar;
    }
  }
  if (f.data_count() >= mode_field) {
    SEAMNAV_RETURN_IF_ERROR(r.Char(mode_field, "mode", kModeChars, &m.mode));
  }
  if (f.data_count() >= 13) {
    SEAMNAV_RETURN_IF_ERROR(r.Char(13, "navigational status", "SCUV", &m.nav_status));
  }
  out->data = m;
  return Status::Ok();
}

Status ParseGsa(const Fields& f, Sentence* out) {
  const Reader r(Gsa::kType, f);
  // mode, fix type, N PRN slots (12 in the standard), PDOP, HDOP, VDOP,
  // [system ID]. Some receivers send more slots (24); with exactly 18 fields
  // the last is the NMEA 4.10 system ID.
  const int n = f.data_count();
  if (n < 17) return TooFewFields(Gsa::kType, n, 17);
  const bool has_system_id = n == 18;
  const int num_slots = has_system_id ? 12 : n - 5;
  if (num_slots > kMaxGsaPrns) {
    return InvalidArgument("GSA has " + std::to_string(num_slots) + " PRN slots, more than " +
                           std::to_string(kMaxGsaPrns));
  }
  Gsa g;
  SEAMNAV_RETURN_IF_ERROR(r.Char(1, "selection mode", "AM", &g.selection_mode));
  std::optional<int> fix_type;
  SEAMNAV_RETURN_IF_ERROR(r.Int(2, "fix type", 1, 3, &fix_type));
  g.fix_type = fix_type.value_or(0);
  for (int k = 0; k < num_slots; ++k) {
    std::optional<int> prn;
    SEAMNAV_RETURN_IF_ERROR(r.Int(3 + k, "satellite PRN", 1, 999, &prn));
    if (prn) g.prns[g.num_prns++] = *prn;
  }
  const int dop = 3 + num_slots;
  SEAMNAV_RETURN_IF_ERROR(r.Double(dop, "PDOP", 0.0, 1e4, &g.pdop));
  SEAMNAV_RETURN_IF_ERROR(r.Double(dop + 1, "HDOP", 0.0, 1e4, &g.hdop));
  SEAMNAV_RETURN_IF_ERROR(r.Double(dop + 2, "VDOP", 0.0, 1e4, &g.vdop));
  if (has_system_id) SEAMNAV_RETURN_IF_ERROR(r.HexDigit(dop + 3, "system ID", &g.system_id));
  out->data = g;
  return Status::Ok();
}

Status ParseGsv(const Fields& f, Sentence* out) {
  const Reader r(Gsv::kType, f);
  const int n = f.data_count();
  if (n < 3) return TooFewFields(Gsv::kType, n, 3);
  // 3 header fields, 4 per satellite, then an optional NMEA 4.10 signal ID.
  const int sat_fields = n - 3;
  const bool has_signal_id = sat_fields % 4 == 1;
  if (sat_fields % 4 != 0 && !has_signal_id) {
    return InvalidArgument("GSV has " + std::to_string(sat_fields) +
                           " satellite fields, not 4 per satellite (+1 signal ID)");
  }
  const int num_blocks = sat_fields / 4;
  if (num_blocks > kMaxGsvSatellites) {
    return InvalidArgument("GSV lists " + std::to_string(num_blocks) + " satellites, more than " +
                           std::to_string(kMaxGsvSatellites));
  }
  Gsv g;
  SEAMNAV_RETURN_IF_ERROR(r.RequiredInt(1, "number of sentences", 1, 99, &g.total_sentences));
  SEAMNAV_RETURN_IF_ERROR(r.RequiredInt(2, "sentence number", 1, 99, &g.sentence_number));
  if (g.sentence_number > g.total_sentences) {
    return r.Range(2, "sentence number", "exceeds the number of sentences");
  }
  SEAMNAV_RETURN_IF_ERROR(r.RequiredInt(3, "satellites in view", 0, 999, &g.satellites_in_view));
  for (int k = 0; k < num_blocks; ++k) {
    const int base = 4 + 4 * k;
    std::optional<int> prn;
    SEAMNAV_RETURN_IF_ERROR(r.Int(base, "satellite PRN", 0, 999, &prn));
    GsvSatellite sat;
    SEAMNAV_RETURN_IF_ERROR(r.Double(base + 1, "elevation", -90.0, 90.0, &sat.elevation_deg));
    SEAMNAV_RETURN_IF_ERROR(r.Double(base + 2, "azimuth", 0.0, 360.0, &sat.azimuth_deg));
    SEAMNAV_RETURN_IF_ERROR(r.Double(base + 3, "SNR", 0.0, 99.0, &sat.snr_dbhz));
    if (!prn) {
      if (sat.elevation_deg || sat.azimuth_deg || sat.snr_dbhz) {
        return r.Syntax(base, "satellite PRN", "is empty but the satellite's data is not");
      }
      continue;  // padding slot
    }
    sat.prn = *prn;
    g.satellites[g.num_satellites++] = sat;
  }
  if (has_signal_id) SEAMNAV_RETURN_IF_ERROR(r.HexDigit(n, "signal ID", &g.signal_id));
  out->data = g;
  return Status::Ok();
}

Status ParseVtg(const Fields& f, Sentence* out) {
  const Reader r(Vtg::kType, f);
  if (f.data_count() < 8) return TooFewFields(Vtg::kType, f.data_count(), 8);
  Vtg v;
  char unit = '\0';
  SEAMNAV_RETURN_IF_ERROR(r.Double(1, "course true", 0.0, 360.0, &v.course_true_deg));
  SEAMNAV_RETURN_IF_ERROR(r.Char(2, "course true unit", "T", &unit));
  SEAMNAV_RETURN_IF_ERROR(r.Double(3, "course magnetic", 0.0, 360.0, &v.course_magnetic_deg));
  SEAMNAV_RETURN_IF_ERROR(r.Char(4, "course magnetic unit", "M", &unit));
  if (v.course_true_deg && *v.course_true_deg == 360.0) v.course_true_deg = 0.0;
  if (v.course_magnetic_deg && *v.course_magnetic_deg == 360.0) v.course_magnetic_deg = 0.0;
  std::optional<double> knots;
  std::optional<double> kmh;
  SEAMNAV_RETURN_IF_ERROR(r.Double(5, "speed knots", 0.0, 1e5, &knots));
  SEAMNAV_RETURN_IF_ERROR(r.Char(6, "speed knots unit", "N", &unit));
  SEAMNAV_RETURN_IF_ERROR(r.Double(7, "speed km/h", 0.0, 2e5, &kmh));
  SEAMNAV_RETURN_IF_ERROR(r.Char(8, "speed km/h unit", "K", &unit));
  if (knots) {
    v.speed_mps = *knots * kKnotToMps;
  } else if (kmh) {
    v.speed_mps = *kmh * kKmhToMps;
  }
  if (f.data_count() >= 9) SEAMNAV_RETURN_IF_ERROR(r.Char(9, "mode", kModeChars, &v.mode));
  out->data = v;
  return Status::Ok();
}

Status ParseGns(const Fields& f, Sentence* out) {
  const Reader r(Gns::kType, f);
  if (f.data_count() < 12) return TooFewFields(Gns::kType, f.data_count(), 12);
  Gns g;
  SEAMNAV_RETURN_IF_ERROR(r.Time(1, &g.utc_time_of_day_ns));
  SEAMNAV_RETURN_IF_ERROR(r.Position(2, &g.position));
  const std::string_view mode = f[6];
  if (mode.empty()) return r.Syntax(6, "mode", "is empty");
  if (mode.size() > g.mode_chars.size()) return r.Syntax(6, "mode", "has too many characters");
  for (const char c : mode) {
    if (kModeChars.find(c) == std::string_view::npos) {
      return r.Syntax(6, "mode", "has a character outside ADEFMNPRS");
    }
    g.mode_chars[g.mode_len++] = c;
  }
  SEAMNAV_RETURN_IF_ERROR(r.Int(7, "satellites used", 0, 999, &g.satellites_used));
  SEAMNAV_RETURN_IF_ERROR(r.Double(8, "HDOP", 0.0, 1e4, &g.hdop));
  SEAMNAV_RETURN_IF_ERROR(r.Double(9, "altitude", -1e5, 1e7, &g.alt_msl_m));
  SEAMNAV_RETURN_IF_ERROR(r.Double(10, "geoid separation", -1e4, 1e4, &g.geoid_separation_m));
  SEAMNAV_RETURN_IF_ERROR(r.Double(11, "DGPS age", 0.0, 1e9, &g.dgps_age_s));
  // Field 12 (DGPS station ID) is not used.
  if (f.data_count() >= 13) {
    SEAMNAV_RETURN_IF_ERROR(r.Char(13, "navigational status", "SCUV", &g.nav_status));
  }
  out->data = g;
  return Status::Ok();
}

Status ParseGll(const Fields& f, Sentence* out) {
  const Reader r(Gll::kType, f);
  // NMEA 2.0: lat, N/S, lon, E/W, time, status; 2.3 adds the mode.
  if (f.data_count() < 6) return TooFewFields(Gll::kType, f.data_count(), 6);
  Gll g;
  SEAMNAV_RETURN_IF_ERROR(r.Position(1, &g.position));
  SEAMNAV_RETURN_IF_ERROR(r.Time(5, &g.utc_time_of_day_ns));
  char status = '\0';
  SEAMNAV_RETURN_IF_ERROR(r.Char(6, "status", "AV", &status));
  g.status_active = status == 'A';
  if (f.data_count() >= 7) SEAMNAV_RETURN_IF_ERROR(r.Char(7, "mode", kModeChars, &g.mode));
  out->data = g;
  return Status::Ok();
}

#undef SEAMNAV_RETURN_IF_ERROR

}  // namespace

const char* ConstellationName(Constellation c) {
  switch (c) {
    case Constellation::kUnknown:
      return "unknown";
    case Constellation::kMulti:
      return "multi";
    case Constellation::kGps:
      return "GPS";
    case Constellation::kGlonass:
      return "GLONASS";
    case Constellation::kGalileo:
      return "Galileo";
    case Constellation::kBeidou:
      return "BeiDou";
    case Constellation::kQzss:
      return "QZSS";
    case Constellation::kNavic:
      return "NavIC";
    case Constellation::kSbas:
      return "SBAS";
  }
  return "unknown";
}

Constellation ConstellationFromTalker(std::string_view talker) {
  if (talker.size() != 2) return Constellation::kUnknown;
  const char a = talker[0];
  const char b = talker[1];
  if (a == 'G') {
    switch (b) {
      case 'P':
        return Constellation::kGps;
      case 'L':
        return Constellation::kGlonass;
      case 'A':
        return Constellation::kGalileo;
      case 'B':
        return Constellation::kBeidou;
      case 'Q':
        return Constellation::kQzss;
      case 'I':
        return Constellation::kNavic;
      case 'N':
        return Constellation::kMulti;
      default:
        return Constellation::kUnknown;
    }
  }
  if (a == 'B' && b == 'D') return Constellation::kBeidou;
  if (a == 'Q' && b == 'Z') return Constellation::kQzss;
  if (a == 'I' && b == 'R') return Constellation::kNavic;
  return Constellation::kUnknown;
}

Constellation ConstellationFromSystemId(int system_id) {
  switch (system_id) {
    case 1:
      return Constellation::kGps;
    case 2:
      return Constellation::kGlonass;
    case 3:
      return Constellation::kGalileo;
    case 4:
      return Constellation::kBeidou;
    case 5:
      return Constellation::kQzss;
    case 6:
      return Constellation::kNavic;
    default:
      return Constellation::kUnknown;
  }
}

bool Rmc::valid() const {
  return status_active && position.has_value() && (mode == '\0' || IsFixMode(mode));
}

bool Vtg::valid() const { return speed_mps.has_value() && (mode == '\0' || IsFixMode(mode)); }

bool Gns::valid() const {
  if (!position || satellites_used == 0) return false;
  for (int k = 0; k < mode_len; ++k) {
    if (IsFixMode(mode_chars[k])) return true;
  }
  return false;
}

bool Gll::valid() const {
  return status_active && position.has_value() && (mode == '\0' || IsFixMode(mode));
}

std::string_view Sentence::type() const {
  return std::visit([](const auto& d) { return std::decay_t<decltype(d)>::kType; }, data);
}

uint8_t NmeaChecksum(std::string_view body) {
  uint8_t sum = 0;
  for (const char c : body) sum ^= static_cast<uint8_t>(c);
  return sum;
}

StatusOr<Sentence> ParseSentence(std::string_view line, const ParseOptions& options) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  if (line.empty()) return InvalidArgument("empty sentence");
  if (line.size() > kMaxSentenceLength) {
    return InvalidArgument("sentence is " + std::to_string(line.size()) +
                           " bytes, longer than the limit of " +
                           std::to_string(kMaxSentenceLength));
  }
  if (line[0] != '$') {
    return InvalidArgument("sentence does not start with '$' but with " + Quote(line.substr(0, 1)));
  }

  // One pass: validate the bytes, accumulate the checksum, split the fields.
  Fields f;
  uint8_t sum = 0;
  std::size_t field_start = 1;
  std::size_t end = line.size();  // end of the body ('*' or end of line)
  for (std::size_t k = 1; k < line.size(); ++k) {
    const char c = line[k];
    if (c == '*') {
      end = k;
      break;
    }
    const unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x20 || u > 0x7e || c == '$' || c == '!') {
      return InvalidArgument("byte " + Quote(line.substr(k, 1)) + " at offset " +
                             std::to_string(k) + " is not allowed in a sentence");
    }
    sum ^= u;
    if (c == ',') {
      if (f.n == kMaxFields) {
        return InvalidArgument("sentence has more than " + std::to_string(kMaxFields) + " fields");
      }
      f.v[f.n++] = line.substr(field_start, k - field_start);
      field_start = k + 1;
    }
  }
  if (f.n == kMaxFields) {
    return InvalidArgument("sentence has more than " + std::to_string(kMaxFields) + " fields");
  }
  f.v[f.n++] = line.substr(field_start, end - field_start);

  Sentence out;
  if (end < line.size()) {
    const std::string_view cs = line.substr(end + 1);
    if (cs.size() != 2 || HexValue(cs[0]) < 0 || HexValue(cs[1]) < 0) {
      return InvalidArgument("checksum " + Quote(cs) + " is not two hex digits at the end");
    }
    const int given = HexValue(cs[0]) * 16 + HexValue(cs[1]);
    if (given != sum) {
      constexpr char kHex[] = "0123456789ABCDEF";
      std::string msg = "checksum mismatch: sentence says ";
      msg.append(cs).append(", computed ");
      msg.push_back(kHex[sum >> 4]);
      msg.push_back(kHex[sum & 0xf]);
      return Status(StatusCode::kDataLoss, std::move(msg));
    }
    out.has_checksum = true;
  } else if (options.require_checksum) {
    return Status(StatusCode::kDataLoss, "checksum missing and required");
  }

  const std::string_view address = f.v[0];
  for (const char c : address) {
    if (!IsUpperAlnum(c)) {
      return InvalidArgument("address field " + Quote(address) +
                             " is not upper-case letters and digits");
    }
  }
  if (!address.empty() && address[0] == 'P') {
    return NotFound("proprietary sentence " + Quote(address) + " is not decoded");
  }
  if (address.size() != 5) {
    return InvalidArgument("address field " + Quote(address) +
                           " is not a 2-letter talker and a 3-letter type");
  }
  out.talker = {address[0], address[1]};
  out.constellation = ConstellationFromTalker(address.substr(0, 2));
  const std::string_view type = address.substr(2);
  Status status;
  if (type == "GGA") {
    status = ParseGga(f, &out);
  } else if (type == "RMC") {
    status = ParseRmc(f, &out);
  } else if (type == "GSA") {
    status = ParseGsa(f, &out);
  } else if (type == "GSV") {
    status = ParseGsv(f, &out);
  } else if (type == "VTG") {
    status = ParseVtg(f, &out);
  } else if (type == "GNS") {
    status = ParseGns(f, &out);
  } else if (type == "GLL") {
    status = ParseGll(f, &out);
  } else {
    return NotFound("sentence type " + Quote(type) + " is not decoded");
  }
  if (!status.ok()) return status;
  return out;
}

}  // namespace seamnav::core::nmea
