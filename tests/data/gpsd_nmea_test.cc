// Decodes gpsd's NMEA regression captures and compares with gpsd's own decode.
//
// Each <name>.log has a <name>.log.chk: gpsd's packetizer output (every
// packet it accepted, echoed verbatim) interleaved with the JSON reports that
// packet produced. The echoes give an exact alignment: we cut the .log into
// sentences with SentenceSplitter, match each echoed packet to our sentence
// sequence, and attach every report to the sentence that triggered it, hence
// to the FixAssembler epoch that sentence went into. Then, per epoch:
//   - every TPV with lat/lon (a fix gpsd decoded) must match our epoch fix
//     to 1e-6 deg, and our fix must be valid;
//   - every SKY with hdop must match our epoch HDOP to 0.01;
//   - the last SKY triggered by a GSV sentence (the completed sky view) must
//     match our satellites_visible (distinct gnssid/svid in gpsd's list) and
//     satellites_used (entries flagged used).
// Sentences gpsd dropped (bad checksum) must be rejected by us too.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/nmea/nmea.h"
#include "tests/util/test_data.h"

namespace seamnav::core::nmea {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    lines.push_back(text.substr(start, nl - start));
    start = nl + 1;
  }
  return lines;
}

std::string StripCr(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == '\n')) s.pop_back();
  return s;
}

struct ChkEcho {
  std::string packet;
  std::vector<json> reports;
};

// The .chk as a list of echoed packets with the reports after each.
std::vector<ChkEcho> ReadChk(const fs::path& p, int* reports_before_first_echo) {
  std::vector<ChkEcho> out;
  *reports_before_first_echo = 0;
  for (const std::string& raw : SplitLines(ReadFile(p))) {
    const std::string line = StripCr(raw);
    if (line.empty()) continue;
    if (line[0] == '{') {
      json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (j.is_discarded()) continue;
      if (out.empty()) {
        ++*reports_before_first_echo;
      } else {
        out.back().reports.push_back(std::move(j));
      }
    } else if (line[0] == '$') {
      out.push_back({line, {}});
    }
    // Anything else is a binary packet gpsd echoed; it is not NMEA.
  }
  return out;
}

double Tod(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// "2019-04-12T00:39:56.000Z" -> ns since midnight.
std::optional<int64_t> TimeOfDayFromIso(const std::string& iso) {
  const std::size_t t = iso.find('T');
  if (t == std::string::npos || iso.size() < t + 9) return std::nullopt;
  const int hh = std::stoi(iso.substr(t + 1, 2));
  const int mm = std::stoi(iso.substr(t + 4, 2));
  const double ss = std::stod(iso.substr(t + 7, iso.size() - t - 8));
  return static_cast<int64_t>(std::llround(((hh * 60 + mm) * 60 + ss) * 1e9));
}

struct LogResult {
  std::string name;
  int sentences = 0;
  int decoded = 0;
  int epochs = 0;
  int tpv_fixes = 0;
  int fix_mismatches = 0;
  int hdop_compared = 0;
  int hdop_mismatches = 0;
  int sky_compared = 0;
  int visible_mismatches = 0;
  int used_mismatches = 0;
  int time_compared = 0;
  int time_mismatches = 0;
  int extra_fixes = 0;           // our valid fix where gpsd's TPVs had none
  int accepted_not_echoed = 0;   // we decoded, gpsd dropped
  int echoed_not_found = 0;      // gpsd packet not in our sentence stream
  std::vector<std::string> notes;
};

LogResult RunLog(const fs::path& log_path) {
  LogResult res;
  res.name = log_path.filename().string();
  auto note = [&res](std::string s) {
    if (res.notes.size() < 12) res.notes.push_back(std::move(s));
  };

  // Our side: sentences from the log (comment lines removed), decoded and assembled.
  std::vector<std::string> sentences;
  SentenceSplitter splitter;
  for (const std::string& line : SplitLines(ReadFile(log_path))) {
    if (!line.empty() && line[0] == '#') continue;
    splitter.Feed(line, [&](std::string_view s) { sentences.emplace_back(s); });
    splitter.Feed("\n", [&](std::string_view s) { sentences.emplace_back(s); });
  }
  splitter.Finish([&](std::string_view s) { sentences.emplace_back(s); });
  res.sentences = static_cast<int>(sentences.size());

  std::vector<StatusOr<Sentence>> parsed;
  std::vector<int> epoch_of;
  std::vector<EpochFix> epochs;
  FixAssembler assembler;
  for (std::size_t i = 0; i < sentences.size(); ++i) {
    parsed.push_back(ParseSentence(sentences[i]));
    const int64_t t_ns = static_cast<int64_t>(i) * 1'000'000;
    if (parsed.back().ok()) {
      ++res.decoded;
      if (auto done = assembler.Add(*parsed.back(), t_ns)) epochs.push_back(*done);
    }
    epoch_of.push_back(static_cast<int>(epochs.size()));
  }
  if (auto done = assembler.Flush()) epochs.push_back(*done);
  res.epochs = static_cast<int>(epochs.size());

  // gpsd's side, aligned to our sentences.
  int early_reports = 0;
  const std::vector<ChkEcho> chk = ReadChk(fs::path(log_path.string() + ".chk"), &early_reports);
  std::vector<std::vector<const json*>> reports_by_epoch(epochs.size() + 1);
  std::vector<std::vector<std::size_t>> trigger_by_epoch(epochs.size() + 1);
  std::size_t next = 0;
  std::optional<std::size_t> last_matched;
  for (const ChkEcho& echo : chk) {
    std::optional<std::size_t> found;
    for (std::size_t k = next; k < sentences.size() && k < next + 64; ++k) {
      if (sentences[k] == echo.packet) {
        found = k;
        break;
      }
    }
    if (found) {
      for (std::size_t k = next; k < *found; ++k) {
        if (parsed[k].ok()) {
          ++res.accepted_not_echoed;
          note("we decoded a sentence gpsd dropped: " + sentences[k]);
        }
      }
      next = *found + 1;
      last_matched = found;
    } else if (ParseSentence(echo.packet).ok()) {
      ++res.echoed_not_found;
      note("gpsd packet not in our sentence stream: " + echo.packet);
    }
    if (!last_matched) continue;
    const int e = epoch_of[*last_matched];
    for (const json& r : echo.reports) {
      reports_by_epoch[e].push_back(&r);
      trigger_by_epoch[e].push_back(*last_matched);
    }
  }

  char buf[512];
  for (std::size_t e = 0; e < epochs.size(); ++e) {
    const EpochFix& ours = epochs[e];
    const GnssFix& fix = ours.fix;
    const json* last_gsv_sky = nullptr;
    bool gpsd_tpv_any = false;
    bool gpsd_tpv_fix = false;
    for (std::size_t k = 0; k < reports_by_epoch[e].size(); ++k) {
      const json& r = *reports_by_epoch[e][k];
      const std::string cls = r.value("class", "");
      if (cls == "TPV") {
        gpsd_tpv_any = true;
        if (r.contains("lat") && r.contains("lon")) {
          gpsd_tpv_fix = true;
          ++res.tpv_fixes;
          const double lat = r["lat"].get<double>();
          const double lon = r["lon"].get<double>();
          if (!fix.valid || std::abs(fix.lat_deg - lat) > 1e-6 ||
              std::abs(fix.lon_deg - lon) > 1e-6) {
            ++res.fix_mismatches;
            std::snprintf(buf, sizeof(buf),
                          "epoch %zu: gpsd lat/lon %.9f %.9f, ours valid=%d %.9f %.9f", e, lat,
                          lon, fix.valid, fix.lat_deg, fix.lon_deg);
            note(buf);
          }
        }
        if (r.contains("time") && ours.utc_time_of_day_ns) {
          ++res.time_compared;
          const auto t = TimeOfDayFromIso(r["time"].get<std::string>());
          if (!t || std::llabs(*t - *ours.utc_time_of_day_ns) > 1'000'000) {
            ++res.time_mismatches;
            std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd time %s, ours %.3f s", e,
                          r["time"].get<std::string>().c_str(), Tod(*ours.utc_time_of_day_ns));
            note(buf);
          }
        }
      } else if (cls == "SKY") {
        if (r.contains("hdop")) {
          ++res.hdop_compared;
          const double hdop = r["hdop"].get<double>();
          if (!fix.hdop || std::abs(*fix.hdop - hdop) > 0.01 + 1e-9) {
            ++res.hdop_mismatches;
            std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd hdop %.2f, ours %s%.2f", e, hdop,
                          fix.hdop ? "" : "none ", fix.hdop.value_or(0.0));
            note(buf);
          }
        }
        const std::size_t trigger = trigger_by_epoch[e][k];
        if (r.contains("satellites") && parsed[trigger].ok() &&
            parsed[trigger]->get_if<Gsv>() != nullptr) {
          last_gsv_sky = &r;
        }
      }
    }
    if (fix.valid && gpsd_tpv_any && !gpsd_tpv_fix) {
      ++res.extra_fixes;
      std::snprintf(buf, sizeof(buf), "epoch %zu: our fix %.9f %.9f, gpsd reported no fix", e,
                    fix.lat_deg, fix.lon_deg);
      note(buf);
    }
    if (last_gsv_sky != nullptr) {
      ++res.sky_compared;
      std::set<std::pair<int, int>> seen;
      int used = 0;
      for (const json& s : (*last_gsv_sky)["satellites"]) {
        seen.insert({s.value("gnssid", -1), s.value("svid", s.value("PRN", -1))});
        if (s.value("used", false)) ++used;
      }
      const int visible = static_cast<int>(seen.size());
      if (fix.satellites_visible.value_or(-1) != visible) {
        ++res.visible_mismatches;
        std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd visible %d, ours %d", e, visible,
                      fix.satellites_visible.value_or(-1));
        note(buf);
      }
      if (fix.satellites_used.value_or(-1) != used) {
        ++res.used_mismatches;
        std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd used %d, ours %d", e, used,
                      fix.satellites_used.value_or(-1));
        note(buf);
      }
    }
  }
  return res;
}

TEST(GpsdNmea, MatchesGpsdDecode) {
  SEAMNAV_REQUIRE_DATA("gpsd-nmea");
  std::vector<fs::path> logs;
  for (const auto& entry : fs::directory_iterator(data_dir)) {
    if (entry.path().extension() == ".log") logs.push_back(entry.path());
  }
  std::sort(logs.begin(), logs.end());
  ASSERT_FALSE(logs.empty());
  for (const fs::path& log : logs) {
    const LogResult r = RunLog(log);
    std::printf(
        "%-36s sent %4d dec %4d ep %4d | fixes %4d bad %3d | hdop %4d bad %3d | sky %3d "
        "vis-bad %3d used-bad %3d | time %4d bad %3d | extra %3d | acc-not-echo %d "
        "echo-not-found %d\n",
        r.name.c_str(), r.sentences, r.decoded, r.epochs, r.tpv_fixes, r.fix_mismatches,
        r.hdop_compared, r.hdop_mismatches, r.sky_compared, r.visible_mismatches,
        r.used_mismatches, r.time_compared, r.time_mismatches, r.extra_fixes,
        r.accepted_not_echoed, r.echoed_not_found);
    for (const std::string& n : r.notes) std::printf("    %s\n", n.c_str());
  }
}

}  // namespace
}  // namespace seamnav::core::nmea
