#include "client/eval_cli.h"

#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <optional>

#include "client/logs/ipin_log.h"
#include "core/numeric.h"

namespace seamnav::client {
namespace {

using core::detect::Mode;

std::vector<std::string_view> SplitCells(std::string_view line) {
  std::vector<std::string_view> cells;
  while (true) {
    const size_t c = line.find(',');
    cells.push_back(line.substr(0, c));
    if (c == std::string_view::npos) break;
    line.remove_prefix(c + 1);
  }
  return cells;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

bool ParseDouble(std::string_view s, double* v) {
  s = Trim(s);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*v);
}

bool ParseInt(std::string_view s, int64_t* v) {
  double d;
  if (!ParseDouble(s, &d) || d != std::floor(d) || std::abs(d) > 9e15) return false;
  *v = static_cast<int64_t>(d);
  return true;
}

// The columns of a header line, by name.
using Columns = std::map<std::string, size_t, std::less<>>;

Columns HeaderColumns(std::string_view line) {
  Columns cols;
  const auto cells = SplitCells(line);
  for (size_t i = 0; i < cells.size(); ++i) cols.emplace(std::string(Trim(cells[i])), i);
  return cols;
}

// One row's cells looked up by column name; records the first problem.
class Row {
 public:
  Row(const Columns& cols, std::vector<std::string_view> cells, int64_t line)
      : cols_(cols), cells_(std::move(cells)), line_(line) {}

  // The cell, empty when the column is absent or the row short.
  std::string_view Cell(std::string_view name) const {
    const auto it = cols_.find(name);
    if (it == cols_.end() || it->second >= cells_.size()) return {};
    return Trim(cells_[it->second]);
  }
  std::optional<double> Double(std::string_view name, bool required = false) {
    const auto c = Cell(name);
    double v;
    if (c.empty()) {
      if (required) Problem(name, "missing");
      return std::nullopt;
    }
    if (!ParseDouble(c, &v)) return Problem(name, "not a number"), std::nullopt;
    return v;
  }
  std::optional<int64_t> Int(std::string_view name) {
    const auto c = Cell(name);
    int64_t v;
    if (c.empty()) return std::nullopt;
    if (!ParseInt(c, &v)) return Problem(name, "not an integer"), std::nullopt;
    return v;
  }
  const core::Status& status() const { return status_; }

 private:
  void Problem(std::string_view name, const char* what) {
    if (!status_.ok()) return;
    status_ = core::InvalidArgument("line " + std::to_string(line_) + ": " + std::string(name) +
                                    " " + what);
  }
  const Columns& cols_;
  std::vector<std::string_view> cells_;
  int64_t line_;
  core::Status status_;
};

core::Status CheckRange(const std::optional<double>& lat, const std::optional<double>& lon,
                        int64_t line) {
  if ((lat && std::abs(*lat) > 90) || (lon && std::abs(*lon) > 180)) {
    return core::InvalidArgument("line " + std::to_string(line) + ": lat/lon out of range");
  }
  return core::Status::Ok();
}

// ------------------------------------------------------------ formatting

// printf into a string.

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += core::StrFormat("\\u%04x", static_cast<unsigned>(c));
    } else {
      out += c;
    }
  }
  return out;
}

std::string Seconds(int64_t t_ns) {
  return core::StrFormat("%.1f", static_cast<double>(t_ns) * 1e-9);
}

std::string TransitionName(const ModeTransition& t) {
  return t.to_indoor ? "outdoor->indoor" : "indoor->outdoor";
}

// A minimal JSON object writer (keys in insertion order).
class Json {
 public:
  Json& Key(const char* k) {
    out_ += first_ ? "" : ",";
    first_ = false;
    out_ += '"';
    out_ += k;
    out_ += "\":";
    return *this;
  }
  Json& Num(const char* k, double v, const char* fmt = "%.4f") {
    Key(k);
    out_ += std::isfinite(v) ? core::StrFormat(fmt, v) : "null";
    return *this;
  }
  Json& Int(const char* k, int64_t v) {
    Key(k);
    out_ += std::to_string(v);
    return *this;
  }
  Json& Str(const char* k, const std::string& v) {
    Key(k);
    out_ += '"' + v + '"';  // only our own identifiers: nothing to escape
    return *this;
  }
  Json& Raw(const char* k, const std::string& v) {
    Key(k);
    out_ += v;
    return *this;
  }
  Json& Null(const char* k) { return Raw(k, "null"); }
  std::string Done() const { return "{" + out_ + "}"; }

 private:
  std::string out_;
  bool first_ = true;
};

}  // namespace

core::StatusOr<std::vector<EvalTrackPoint>> ReadTrackCsv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return core::NotFound("cannot read " + path.string());
  std::string line;
  if (!std::getline(in, line)) return core::FailedPrecondition(path.string() + " is empty");
  const Columns cols = HeaderColumns(line);
  if (!cols.contains("t_s")) {
    return core::FailedPrecondition(path.string() +
                                    ": the first line is not a track header with t_s");
  }
  std::vector<EvalTrackPoint> track;
  int64_t n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (Trim(line).empty()) continue;
    Row row(cols, SplitCells(line), n);
    EvalTrackPoint p;
    const auto t_s = row.Double("t_s", true);
    p.lat_deg = row.Double("lat_deg");
    p.lon_deg = row.Double("lon_deg");
    if (const auto f = row.Int("floor")) p.floor = static_cast<int>(*f);
    p.step_count = row.Int("step_count");
    p.accuracy_m = row.Double("accuracy_m");
    const auto mode = row.Cell("mode");
    if (mode == "indoor") {
      p.mode = Mode::kIndoor;
    } else if (mode == "outdoor") {
      p.mode = Mode::kOutdoor;
    } else if (mode == "unknown") {
      p.mode = Mode::kUnknown;
    } else if (!mode.empty()) {
      return core::InvalidArgument(path.string() + ": line " + std::to_string(n) +
                                   ": mode must be indoor, outdoor or unknown");
    }
    if (!row.status().ok())
      return core::InvalidArgument(path.string() + ": " + row.status().message());
    if (auto s = CheckRange(p.lat_deg, p.lon_deg, n); !s.ok()) {
      return core::InvalidArgument(path.string() + ": " + s.message());
    }
    if (p.lat_deg.has_value() != p.lon_deg.has_value()) p.lat_deg = p.lon_deg = std::nullopt;
    p.t_ns = core::SecondsToNs(*t_s);
    track.push_back(p);
  }
  return track;
}

core::StatusOr<std::vector<EvalTruthPoint>> ReadIpinTruth(const std::filesystem::path& path) {
  std::vector<EvalTruthPoint> truth;
  auto s = logs::ReadIpinFile(path, [&](const logs::LogRecord& r) {
    if (const auto* t = std::get_if<logs::TruthPoint>(&r)) {
      EvalTruthPoint p;
      p.t_ns = t->t_ns;
      p.lat_deg = t->lat_deg;
      p.lon_deg = t->lon_deg;
      p.floor = t->floor;
      truth.push_back(p);
    }
  });
  if (!s.ok()) return s;
  if (truth.empty()) return core::FailedPrecondition(path.string() + " has no POSI lines");
  return truth;
}

core::StatusOr<std::vector<EvalTruthPoint>> ReadIlcTruth(const std::filesystem::path& path,
                                                         const logs::IlcGeoref& georef) {
  logs::IlcReadOptions read;
  read.skip_malformed = true;
  auto log = logs::ReadIlcLog(path, read);
  if (!log.ok()) return log.status();
  std::vector<EvalTruthPoint> truth;
  for (const logs::IlcWaypoint& w : log->waypoints) {
    const core::geo::Geodetic g = georef.ToGeodetic(w.x_m, w.y_m);
    EvalTruthPoint p;
    p.t_ns = w.t_ns;
    p.lat_deg = g.lat_deg;
    p.lon_deg = g.lon_deg;
    p.indoor = true;
    truth.push_back(p);
  }
  if (truth.empty()) return core::FailedPrecondition(path.string() + " has no TYPE_WAYPOINT lines");
  std::stable_sort(
      truth.begin(), truth.end(),
      [](const EvalTruthPoint& a, const EvalTruthPoint& b) { return a.t_ns < b.t_ns; });
  return truth;
}

core::StatusOr<std::vector<EvalTruthPoint>> ReadTruthCsv(const std::filesystem::path& path,
                                                         bool require_header) {
  std::ifstream in(path);
  if (!in) return core::NotFound("cannot read " + path.string());
  std::string line;
  if (!std::getline(in, line)) return core::FailedPrecondition(path.string() + " is empty");
  Columns cols;
  int64_t n = 1;
  std::vector<std::string> pending;  // a headerless first line is data
  double probe;
  if (ParseDouble(SplitCells(line)[0], &probe)) {
    if (require_header) {
      return core::FailedPrecondition(path.string() + ": expected the truth header (" +
                                      kTruthCsvHeader + ")");
    }
    cols = {{"t_s", 0}, {"lat_deg", 1}, {"lon_deg", 2}, {"floor", 3}};
    pending.push_back(line);
    n = 0;
  } else {
    cols = HeaderColumns(line);
    for (const char* c : {"t_s", "lat_deg", "lon_deg"}) {
      if (!cols.contains(c)) {
        return core::FailedPrecondition(path.string() + ": the header has no " + c + " column");
      }
    }
  }
  std::vector<EvalTruthPoint> truth;
  auto next = [&](std::string* l) {
    if (!pending.empty()) {
      *l = std::move(pending.back());
      pending.pop_back();
      return true;
    }
    return static_cast<bool>(std::getline(in, *l));
  };
  while (next(&line)) {
    ++n;
    if (Trim(line).empty()) continue;
    Row row(cols, SplitCells(line), n);
    EvalTruthPoint p;
    const auto t_s = row.Double("t_s", true);
    const auto lat = row.Double("lat_deg", true);
    const auto lon = row.Double("lon_deg", true);
    if (const auto f = row.Int("floor")) p.floor = static_cast<int>(*f);
    p.step_count = row.Int("step_count");
    p.distance_m = row.Double("distance_m");
    const auto mode = row.Cell("mode");
    if (mode == "indoor" || mode == "outdoor") {
      p.indoor = mode == "indoor";
    } else if (!mode.empty()) {
      return core::InvalidArgument(path.string() + ": line " + std::to_string(n) +
                                   ": mode must be indoor or outdoor");
    }
    p.score_position = row.Cell("trigger") != "step";
    if (!row.status().ok())
      return core::InvalidArgument(path.string() + ": " + row.status().message());
    if (auto s = CheckRange(lat, lon, n); !s.ok()) {
      return core::InvalidArgument(path.string() + ": " + s.message());
    }
    p.t_ns = core::SecondsToNs(*t_s);
    p.lat_deg = *lat;
    p.lon_deg = *lon;
    truth.push_back(p);
  }
  if (truth.empty()) return core::FailedPrecondition(path.string() + " has no truth rows");
  return truth;
}

std::string FormatEvaluationText(const Evaluation& e) {
  std::string out;
  auto line = [&](const char* label, const std::string& text) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%-12s ", label);
    out += buf + text + "\n";
  };
  line("rows", std::to_string(e.track_rows) + " track, " + std::to_string(e.truth_rows) + " truth");
  if (e.position && e.position->points > 0) {
    const auto& p = *e.position;
    line("position", std::to_string(p.points) + " points: mean " +
                         core::StrFormat("%.2f", p.mean_m) + " m, median " +
                         core::StrFormat("%.2f", p.median_m) + " m, p75 " +
                         core::StrFormat("%.2f", p.p75_m) + " m, max " +
                         core::StrFormat("%.2f", p.max_m) + " m");
    line("final", core::StrFormat("%.2f", p.final_m) +
                      " m = " + core::StrFormat("%.2f", p.final_pct_of_distance) + "% of " +
                      core::StrFormat("%.1f", p.distance_m) + " m walked");
    if (p.floor_points > 0) {
      line("floor", core::StrFormat("%.1f", 100.0 * p.floor_hit_rate()) + "% right (" +
                        std::to_string(p.floor_hits) + " of " + std::to_string(p.floor_points) +
                        " points)");
    } else {
      line("floor", "not scored (no floors on one side)");
    }
    if (p.accuracy_points > 0) {
      line("accuracy", core::StrFormat("%.1f", 100.0 * p.within_accuracy_share()) + "% of " +
                           std::to_string(p.accuracy_points) +
                           " points within the reported 1-sigma radius (mean reported " +
                           core::StrFormat("%.1f", p.mean_reported_accuracy_m) + " m)");
    } else {
      line("accuracy", "not scored (no accuracy_m in the track at the scored points)");
    }
  } else {
    line("position", "not scored (no geographic track points inside the truth's span)");
  }
  if (e.mode) {
    const auto& m = *e.mode;
    line("mode", core::StrFormat("%.1f", 100.0 * m.accuracy()) + "% of seconds right (" +
                     std::to_string(m.correct) + " of " + std::to_string(m.seconds) + " s; truth " +
                     std::to_string(m.truth_indoor_seconds) + " s indoor, " +
                     std::to_string(m.truth_outdoor_seconds) + " s outdoor; " +
                     std::to_string(m.indoor_as_outdoor) + " indoor called outdoor, " +
                     std::to_string(m.outdoor_as_indoor) + " outdoor called indoor, " +
                     std::to_string(m.unknown) + " unknown)");
    std::string tr = std::to_string(e.transitions.size());
    for (size_t i = 0; i < e.transitions.size(); ++i) {
      const auto& t = e.transitions[i];
      tr += (i == 0 ? ": " : ", ") + TransitionName(t) + " at " + Seconds(t.t_ns) + " s ";
      tr += t.latency_ns ? core::StrFormat("%+.1f s", static_cast<double>(*t.latency_ns) * 1e-9)
                         : "missed";
    }
    if (e.mean_abs_latency_s)
      tr += "; mean |latency| " + core::StrFormat("%.1f", *e.mean_abs_latency_s) + " s";
    line("transitions", tr);
  } else {
    line("mode", "not scored (no indoor/outdoor in the truth or no modes in the track)");
  }
  if (e.steps) {
    line("steps", "track " + std::to_string(e.steps->track_steps) + ", truth " +
                      std::to_string(e.steps->truth_steps) + ": error " +
                      (e.steps->error() > 0 ? "+" : "") + std::to_string(e.steps->error()) + " (" +
                      core::StrFormat("%+.2f", e.steps->error_pct()) + "%)");
  } else {
    line("steps", "not scored (no step counts in the truth or the track)");
  }
  return out;
}

std::string FormatEvaluationJson(const Evaluation& e) {
  Json j;
  j.Int("track_rows", e.track_rows).Int("truth_rows", e.truth_rows);
  if (e.position && e.position->points > 0) {
    const auto& p = *e.position;
    j.Int("points", p.points)
        .Num("mean_m", p.mean_m)
        .Num("median_m", p.median_m)
        .Num("p75_m", p.p75_m)
        .Num("max_m", p.max_m)
        .Num("final_m", p.final_m)
        .Num("distance_m", p.distance_m)
        .Num("final_pct_of_distance", p.final_pct_of_distance);
    if (p.floor_points > 0) {
      j.Raw("floor", Json()
                         .Int("points", p.floor_points)
                         .Int("hits", p.floor_hits)
                         .Num("hit_rate", p.floor_hit_rate())
                         .Done());
    } else {
      j.Null("floor");
    }
    if (p.accuracy_points > 0) {
      j.Num("within_accuracy_share", p.within_accuracy_share())
          .Int("accuracy_points", p.accuracy_points)
          .Num("mean_reported_accuracy_m", p.mean_reported_accuracy_m);
    } else {
      j.Null("within_accuracy_share").Int("accuracy_points", 0).Null("mean_reported_accuracy_m");
    }
  } else {
    j.Int("points", 0);
    for (const char* k : {"mean_m", "median_m", "p75_m", "max_m", "final_m", "distance_m",
                          "final_pct_of_distance", "floor"}) {
      j.Null(k);
    }
    j.Null("within_accuracy_share").Int("accuracy_points", 0).Null("mean_reported_accuracy_m");
  }
  if (e.mode) {
    const auto& m = *e.mode;
    j.Raw("mode", Json()
                      .Int("seconds", m.seconds)
                      .Int("correct", m.correct)
                      .Num("accuracy", m.accuracy())
                      .Int("truth_indoor_seconds", m.truth_indoor_seconds)
                      .Int("truth_outdoor_seconds", m.truth_outdoor_seconds)
                      .Int("indoor_as_outdoor", m.indoor_as_outdoor)
                      .Int("outdoor_as_indoor", m.outdoor_as_indoor)
                      .Int("unknown", m.unknown)
                      .Done());
    std::string list = "[";
    for (size_t i = 0; i < e.transitions.size(); ++i) {
      const auto& t = e.transitions[i];
      Json tj;
      tj.Num("t_s", static_cast<double>(t.t_ns) * 1e-9, "%.3f")
          .Str("to", t.to_indoor ? "indoor" : "outdoor");
      if (t.latency_ns) {
        tj.Num("latency_s", static_cast<double>(*t.latency_ns) * 1e-9, "%.3f");
      } else {
        tj.Null("latency_s");
      }
      list += (i == 0 ? "" : ",") + tj.Done();
    }
    j.Raw("transitions", list + "]");
    if (e.mean_abs_latency_s) {
      j.Num("mean_abs_latency_s", *e.mean_abs_latency_s, "%.3f");
    } else {
      j.Null("mean_abs_latency_s");
    }
    j.Int("missed_transitions", e.missed_transitions);
  } else {
    j.Null("mode").Null("transitions").Null("mean_abs_latency_s").Null("missed_transitions");
  }
  if (e.steps) {
    j.Raw("steps", Json()
                       .Int("track", e.steps->track_steps)
                       .Int("truth", e.steps->truth_steps)
                       .Int("error", e.steps->error())
                       .Num("error_pct", e.steps->error_pct())
                       .Done());
  } else {
    j.Null("steps");
  }
  return j.Done() + "\n";
}

int RunEval(const EvalCommandOptions& options) {
  const int sources = !options.ipin.empty() + !options.truth.empty() + !options.reference.empty() +
                      !options.ilc.empty();
  if (sources != 1) {
    std::fprintf(stderr,
                 "seamnav eval: give exactly one of --ipin, --ilc, --truth and --reference\n");
    return 2;
  }
  std::optional<logs::IlcGeoref> georef;
  if (!options.ilc.empty()) {
    if (options.ilc_map.empty() || options.ilc_floor_info.empty()) {
      std::fprintf(stderr,
                   "seamnav eval: --ilc needs the floor's --map geojson_map.json and "
                   "--floor-info floor_info.json\n");
      return 2;
    }
    auto g = logs::ReadIlcGeoref(options.ilc_map, options.ilc_floor_info);
    if (!g.ok()) {
      std::fprintf(stderr, "seamnav eval: %s\n", g.status().message().c_str());
      return 1;
    }
    georef = *g;
  }
  const auto& truths = !options.ipin.empty()    ? options.ipin
                       : !options.ilc.empty()   ? options.ilc
                       : !options.truth.empty() ? options.truth
                                                : options.reference;
  if (options.tracks.empty() || truths.size() != options.tracks.size()) {
    std::fprintf(stderr,
                 "seamnav eval: %zu --track files but %zu truth files: give one truth per track, "
                 "in the same order\n",
                 options.tracks.size(), truths.size());
    return 2;
  }
  std::vector<Evaluation> walks;
  for (size_t i = 0; i < options.tracks.size(); ++i) {
    const auto& track_path = options.tracks[i];
    auto track = ReadTrackCsv(track_path);
    if (!track.ok()) {
      std::fprintf(stderr, "seamnav eval: %s\n", track.status().message().c_str());
      return 1;
    }
    auto truth = !options.ipin.empty()    ? ReadIpinTruth(truths[i])
                 : georef                 ? ReadIlcTruth(truths[i], *georef)
                 : !options.truth.empty() ? ReadTruthCsv(truths[i], /*require_header=*/true)
                                          : ReadTruthCsv(truths[i], /*require_header=*/false);
    if (!truth.ok()) {
      std::fprintf(stderr, "seamnav eval: %s\n", truth.status().message().c_str());
      return 1;
    }
    auto e = Evaluate(*track, *truth);
    if (!e.ok()) {
      std::fprintf(stderr, "seamnav eval: %s against %s: %s\n", track_path.c_str(),
                   truths[i].c_str(), e.status().message().c_str());
      return 1;
    }
    walks.push_back(std::move(*e));
  }
  if (walks.size() == 1) {
    const std::string report =
        options.json ? FormatEvaluationJson(walks[0]) : FormatEvaluationText(walks[0]);
    std::fputs(report.c_str(), stdout);
    return 0;
  }
  const Evaluation all = PoolEvaluations(walks);
  std::string out;
  if (options.json) {
    out = "{\"walks\":[";
    for (size_t i = 0; i < walks.size(); ++i) {
      std::string w = FormatEvaluationJson(walks[i]);
      w.pop_back();  // the newline
      out += (i == 0 ? "" : ",") + std::string("{\"track\":\"") +
             JsonEscape(options.tracks[i].string()) + "\"," + w.substr(1);
    }
    std::string a = FormatEvaluationJson(all);
    a.pop_back();
    out += "],\"all\":" + a + "}\n";
  } else {
    out += core::StrFormat("%-40s %6s %8s %8s %8s %8s %7s %7s\n", "track", "points", "mean_m",
                           "median_m", "p75_m", "final_m", "floor", "in_acc");
    for (size_t i = 0; i < walks.size(); ++i) {
      const auto& w = walks[i];
      const std::string name = options.tracks[i].filename().string();
      if (!w.position || w.position->points == 0) {
        out += core::StrFormat("%-40s %6d %8s %8s %8s %8s %7s %7s\n", name.c_str(), 0, "-", "-",
                               "-", "-", "-", "-");
        continue;
      }
      const auto& p = *w.position;
      const std::string floor =
          p.floor_points > 0 ? core::StrFormat("%.0f%%", 100.0 * p.floor_hit_rate()) : "-";
      const std::string in_acc = p.accuracy_points > 0
                                     ? core::StrFormat("%.0f%%", 100.0 * p.within_accuracy_share())
                                     : "-";
      out +=
          core::StrFormat("%-40s %6d %8.2f %8.2f %8.2f %8.2f %7s %7s\n", name.c_str(), p.points,
                          p.mean_m, p.median_m, p.p75_m, p.final_m, floor.c_str(), in_acc.c_str());
    }
    out += "\nall " + std::to_string(walks.size()) + " walks\n" + FormatEvaluationText(all);
  }
  std::fputs(out.c_str(), stdout);
  return 0;
}

}  // namespace seamnav::client
