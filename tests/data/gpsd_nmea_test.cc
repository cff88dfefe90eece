// Decodes gpsd's NMEA regression captures and compares with gpsd's decode.
//
// Each <name>.log has a <name>.log.chk holding gpsd's packetizer output --
// every packet gpsd accepted, echoed verbatim -- interleaved with the JSON
// reports each packet produced. That gives an exact alignment: we cut the
// .log into sentences with SentenceSplitter (comment lines removed), match
// each echoed packet to our sentence sequence, and so know the sentence that
// triggered every report, hence the FixAssembler epoch it belongs to. gpsd
// reports a cycle's TPV when the next cycle begins, so a TPV that carries a
// time is attributed to our epoch with that UTC time (the triggering epoch or
// the one or two before it).
//
// Per epoch we then require:
//   fixes   every TPV with lat/lon -- every fix gpsd decoded -- matches our
//           epoch fix within 1e-6 deg, and our fix is valid. TPVs gpsd marks
//           status 8 (simulator) must match the position decoded from the
//           epoch's GGA, and our fix must be invalid (by design). Where
//           that TPV has altHAE and the receiver gave a geoid separation,
//           our alt_m matches within 1 mm; its track matches our course
//           within 0.01 deg. (gpsd's speed is not compared: gpsd derives it
//           from successive positions when it likes.)
//   hdop    every SKY with hdop matches our HDOP within 0.01; if we have no
//           HDOP this epoch, gpsd's must be the value it carries over from an
//           earlier epoch (gpsd keeps stale DOPs; we do not).
//   sats    for the epoch's last SKY produced by a GSV sentence:
//           - visible: the distinct (gnssid, svid) gpsd lists equal our
//             satellites_visible, whenever every GSV group of the epoch
//             arrived complete (gpsd accumulates incomplete groups across
//             epochs, so those are counted and skipped);
//           - used, per satellite: gpsd flags a listed satellite used iff our
//             GSA PRN lists of the epoch contain it and its SNR is nonzero
//             (gpsd's rule);
//           - used, count: our satellites_used equals gpsd's count, or
//             exceeds it by exactly the used satellites gpsd cannot flag
//             (absent from its sky list, or without SNR).
//           The recorded gpsd misreads NMEA 4.10 GSA system IDs in one log;
//           see GpsdQuirks.
// Sentences gpsd dropped (bad checksums) must not decode for us either, and
// every packet gpsd echoed must be in our sentence stream.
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
using SatId = std::pair<int, int>;  // gpsd's (gnssid, svid)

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

struct ChkEcho {
  std::string packet;
  std::vector<json> reports;
};

// The .chk as echoed packets, each with the reports that followed it.
std::vector<ChkEcho> ReadChk(const fs::path& p) {
  std::vector<ChkEcho> out;
  for (std::string line : SplitLines(ReadFile(p))) {
    while (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line[0] == '{') {
      json j = json::parse(line, nullptr, /*allow_exceptions=*/false);
      if (!j.is_discarded() && !out.empty()) out.back().reports.push_back(std::move(j));
    } else if (line[0] == '$') {
      out.push_back({line, {}});
    }
    // Anything else is a binary packet gpsd echoed (ac12_binary.log).
  }
  return out;
}

// "2019-04-12T00:39:56.000Z" -> ns since midnight.
std::optional<int64_t> TimeOfDayFromIso(const std::string& iso) {
  const std::size_t t = iso.find('T');
  if (t == std::string::npos || iso.size() < t + 10) return std::nullopt;
  const int hh = std::stoi(iso.substr(t + 1, 2));
  const int mm = std::stoi(iso.substr(t + 4, 2));
  const double ss = std::stod(iso.substr(t + 7, iso.size() - t - 8));
  return static_cast<int64_t>(std::llround(((hh * 60 + mm) * 60 + ss) * 1e9));
}

// Our (constellation of the GSA/GSV, NMEA PRN) -> gpsd's (gnssid, svid).
// gpsd gnssid: 0 GPS, 1 SBAS, 2 Galileo, 3 BeiDou, 5 QZSS, 6 GLONASS, 7 NavIC.
SatId GpsdSatId(Constellation c, int prn) {
  switch (c) {
    case Constellation::kGlonass:
      if (prn >= 65 && prn <= 96) return {6, prn - 64};
      if (prn >= 1 && prn <= 32) return {6, prn};
      break;
    case Constellation::kGalileo:
      if (prn >= 1 && prn <= 36) return {2, prn};
      if (prn >= 301 && prn <= 336) return {2, prn - 300};
      break;
    case Constellation::kBeidou:
      if (prn >= 1 && prn <= 63) return {3, prn};
      if (prn >= 201 && prn <= 263) return {3, prn - 200};
      if (prn >= 401 && prn <= 463) return {3, prn - 400};
      break;
    case Constellation::kQzss:
      if (prn >= 1 && prn <= 10) return {5, prn};
      if (prn >= 193 && prn <= 202) return {5, prn - 192};
      break;
    case Constellation::kNavic:
      return {7, prn};
    default:
      break;
  }
  // GPS and GN talkers: the NMEA 4.0 PRN ranges (BeiDou 201+ as SiRF sends it).
  if (prn >= 1 && prn <= 32) return {0, prn};
  if (prn >= 33 && prn <= 64) return {1, prn + 87};
  if (prn >= 65 && prn <= 96) return {6, prn - 64};
  if (prn >= 201 && prn <= 263) return {3, prn - 200};
  if (prn >= 193 && prn <= 200) return {5, prn - 192};
  if (prn >= 301 && prn <= 336) return {2, prn - 300};
  if (prn >= 401 && prn <= 463) return {3, prn - 400};
  return {-1, prn};
}

// Where the recorded gpsd is known to read the data differently, and why.
struct GpsdQuirks {
  // gpsd reads GSA PRNs by the GN ranges and ignores the NMEA 4.10 system ID,
  // so Galileo PRN 7 counts as GPS 7, Galileo 33 as SBAS 120, BeiDou 13 as
  // GPS 13. Its used flags are then checked under that reading, and its used
  // count is not comparable with ours.
  bool gsa_ignores_system_id = false;
};

GpsdQuirks QuirksFor(const std::string& log_name) {
  GpsdQuirks q;
  if (log_name == "ublox-zed-f9p-nmea.log") q.gsa_ignores_system_id = true;
  return q;
}

// What the test itself extracts from the decoded sentences of one epoch.
struct EpochSentences {
  bool any_gsa = false;
  std::set<SatId> gsa_used;       // correct reading
  std::set<SatId> gsa_used_gpsd;  // as the recorded gpsd reads it (see GpsdQuirks)
  // (talker, signal) -> (total sentences, bitmask of sentence numbers seen)
  std::map<std::pair<std::string, int>, std::pair<int, uint64_t>> gsv_groups;
  std::optional<LatLon> gga_position;  // of the first GGA, any quality
  bool geoid_separation = false;       // a GGA/GNS gave one (else gpsd uses its own model)
  bool gsv_complete() const {
    for (const auto& [key, g] : gsv_groups) {
      const uint64_t all = g.first >= 64 ? ~0ull : ((1ull << g.first) - 1) << 1;
      if ((g.second & all) != all) return false;
    }
    return true;
  }
};

struct LogResult {
  std::string name;
  int sentences = 0, decoded = 0, unsupported = 0, rejected = 0, epochs = 0;
  int fixes = 0, fix_bad = 0, simulated = 0, simulated_bad = 0, extra_fixes = 0;
  int hdop = 0, hdop_bad = 0, hdop_stale = 0;
  int alt = 0, alt_bad = 0, course = 0, course_bad = 0;
  int sky = 0, sky_incomplete = 0, visible_bad = 0;
  int sats_flagged = 0, used_flag_bad = 0;
  int used = 0, used_explained = 0, used_bad = 0, used_quirk = 0;
  int tpv_time_matched = 0, tpv_time_unmatched = 0;
  int dropped_but_decoded = 0, echo_missing = 0;
  std::vector<std::string> notes;
};

LogResult RunLog(const fs::path& log_path) {
  LogResult res;
  res.name = log_path.filename().string();
  const GpsdQuirks quirks = QuirksFor(res.name);
  char buf[512];
  auto note = [&res](const std::string& s) {
    if (res.notes.size() < 16) res.notes.push_back(s);
  };

  // ---- our decode ----
  std::vector<std::string> sentences;
  SentenceSplitter splitter;
  const auto collect = [&sentences](std::string_view s) { sentences.emplace_back(s); };
  for (const std::string& line : SplitLines(ReadFile(log_path))) {
    if (!line.empty() && line[0] == '#') continue;
    splitter.Feed(line, collect);
    splitter.Feed("\n", collect);
  }
  splitter.Finish(collect);
  res.sentences = static_cast<int>(sentences.size());

  std::vector<StatusOr<Sentence>> parsed;
  std::vector<std::size_t> epoch_of;
  std::vector<EpochFix> epochs;
  std::vector<EpochSentences> extracted(1);
  FixAssembler assembler;
  for (std::size_t i = 0; i < sentences.size(); ++i) {
    parsed.push_back(ParseSentence(sentences[i]));
    const StatusOr<Sentence>& p = parsed.back();
    if (p.ok()) {
      ++res.decoded;
      if (auto done = assembler.Add(*p, static_cast<int64_t>(i) * 1'000'000)) {
        epochs.push_back(*done);
        extracted.emplace_back();
      }
      EpochSentences& x = extracted.back();
      if (const Gsa* gsa = p->get_if<Gsa>()) {
        x.any_gsa = true;
        const Constellation c =
            gsa->system_id ? ConstellationFromSystemId(*gsa->system_id) : p->constellation;
        const Constellation c_gpsd = quirks.gsa_ignores_system_id ? p->constellation : c;
        for (const int prn : gsa->used_prns()) {
          x.gsa_used.insert(GpsdSatId(c, prn));
          x.gsa_used_gpsd.insert(GpsdSatId(c_gpsd, prn));
        }
      } else if (const Gsv* gsv = p->get_if<Gsv>()) {
        auto& g = x.gsv_groups[{std::string(p->talker_id()), gsv->signal_id.value_or(-1)}];
        if (g.first != gsv->total_sentences) g = {gsv->total_sentences, 0};
        if (gsv->sentence_number < 64) g.second |= 1ull << gsv->sentence_number;
      } else if (const Gga* gga = p->get_if<Gga>()) {
        if (!x.gga_position) x.gga_position = gga->position;
        if (gga->geoid_separation_m) x.geoid_separation = true;
      } else if (const Gns* gns = p->get_if<Gns>()) {
        if (gns->geoid_separation_m) x.geoid_separation = true;
      }
    } else if (p.status().code() == StatusCode::kNotFound) {
      ++res.unsupported;
    } else {
      ++res.rejected;
      note("rejected: " + p.status().ToString() + " <- " + sentences[i].substr(0, 60));
    }
    epoch_of.push_back(epochs.size());
  }
  if (auto done = assembler.Flush()) epochs.push_back(*done);
  extracted.resize(epochs.size());
  res.epochs = static_cast<int>(epochs.size());
  EXPECT_EQ(assembler.stats().decoded, res.decoded);

  // ---- gpsd's reports, aligned to our sentences and epochs ----
  struct Report {
    const json* j;
    std::size_t trigger;  // index into sentences
  };
  std::vector<std::vector<Report>> by_epoch(epochs.size());
  const std::vector<ChkEcho> chk = ReadChk(fs::path(log_path.string() + ".chk"));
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
          ++res.dropped_but_decoded;
          note("gpsd dropped a sentence we decoded: " + sentences[k]);
        }
      }
      next = *found + 1;
      last_matched = found;
    } else if (ParseSentence(echo.packet).ok()) {
      ++res.echo_missing;
      note("gpsd packet not in our sentence stream (gpsd reassembled it): " + echo.packet);
    }
    if (!last_matched) continue;
    for (const json& r : echo.reports) {
      std::size_t e = std::min(epoch_of[*last_matched], epochs.size() - 1);
      if (r.value("class", "") == "TPV" && r.contains("time")) {
        const auto t = TimeOfDayFromIso(r["time"].get<std::string>());
        bool matched = false;
        for (std::size_t back = 0; back <= 2 && back <= e && t; ++back) {
          const auto& ours = epochs[e - back].utc_time_of_day_ns;
          if (ours && std::llabs(*ours - *t) < 1'000'000) {
            e -= back;
            matched = true;
            break;
          }
        }
        ++(matched ? res.tpv_time_matched : res.tpv_time_unmatched);
      }
      by_epoch[e].push_back({&r, *last_matched});
    }
  }

  // ---- comparisons ----
  std::optional<double> last_hdop;  // the most recent HDOP we reported
  for (std::size_t e = 0; e < epochs.size(); ++e) {
    const GnssFix& fix = epochs[e].fix;
    const EpochSentences& x = extracted[e];
    const json* sky = nullptr;  // last SKY produced by a GSV
    bool gpsd_tpv = false;
    bool gpsd_fix = false;
    for (const Report& rep : by_epoch[e]) {
      const json& r = *rep.j;
      const std::string cls = r.value("class", "");
      if (cls == "TPV") {
        gpsd_tpv = true;
        if (!r.contains("lat") || !r.contains("lon")) continue;
        gpsd_fix = true;
        const double lat = r["lat"].get<double>();
        const double lon = r["lon"].get<double>();
        if (r.value("status", 0) == 8) {
          ++res.simulated;
          const auto& g = x.gga_position;
          if (fix.valid || !g || std::abs(g->lat_deg - lat) > 1e-6 ||
              std::abs(g->lon_deg - lon) > 1e-6) {
            ++res.simulated_bad;
            note("simulated fix not matched by the epoch's GGA, or we took it as valid");
          }
          continue;
        }
        ++res.fixes;
        if (!fix.valid || std::abs(fix.lat_deg - lat) > 1e-6 ||
            std::abs(fix.lon_deg - lon) > 1e-6) {
          ++res.fix_bad;
          std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd %.9f %.9f, ours valid=%d %.9f %.9f", e,
                        lat, lon, fix.valid, fix.lat_deg, fix.lon_deg);
          note(buf);
        }
        if (fix.alt_m && x.geoid_separation && r.contains("altHAE")) {
          ++res.alt;
          if (std::abs(*fix.alt_m - r["altHAE"].get<double>()) > 1e-3) {
            ++res.alt_bad;
            std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd altHAE %.3f, ours %.3f", e,
                          r["altHAE"].get<double>(), *fix.alt_m);
            note(buf);
          }
        }
        if (fix.course_deg && r.contains("track")) {
          ++res.course;
          if (std::abs(*fix.course_deg - r["track"].get<double>()) > 0.01) {
            ++res.course_bad;
            std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd track %.3f, ours %.3f", e,
                          r["track"].get<double>(), *fix.course_deg);
            note(buf);
          }
        }
      } else if (cls == "SKY") {
        if (r.contains("hdop")) {
          const double hdop = r["hdop"].get<double>();
          if (!fix.hdop && last_hdop && std::abs(*last_hdop - hdop) <= 0.01 + 1e-9) {
            ++res.hdop_stale;
          } else {
            ++res.hdop;
            if (!fix.hdop || std::abs(*fix.hdop - hdop) > 0.01 + 1e-9) {
              ++res.hdop_bad;
              std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd hdop %.2f, ours %s%.2f", e, hdop,
                            fix.hdop ? "" : "none ", fix.hdop.value_or(0.0));
              note(buf);
            }
          }
        }
        const StatusOr<Sentence>& trig = parsed[rep.trigger];
        if (r.contains("satellites") && trig.ok() && trig->get_if<Gsv>() != nullptr) sky = &r;
      }
    }
    if (fix.valid && gpsd_tpv && !gpsd_fix) {
      ++res.extra_fixes;
      std::snprintf(buf, sizeof(buf), "epoch %zu: our fix %.9f %.9f, gpsd reported none", e,
                    fix.lat_deg, fix.lon_deg);
      note(buf);
    }
    if (fix.hdop) last_hdop = fix.hdop;
    if (sky == nullptr) continue;

    ++res.sky;
    if (!x.gsv_complete()) {
      ++res.sky_incomplete;
      continue;
    }
    std::set<SatId> listed;
    int gpsd_used = 0;
    int unflaggable = static_cast<int>(x.gsa_used.size());  // used, but gpsd cannot flag them
    std::set<SatId> counted;
    const std::set<SatId>& gsa_gpsd = x.gsa_used_gpsd;
    for (const json& s : (*sky)["satellites"]) {
      const SatId id{s.value("gnssid", -1), s.value("svid", -1)};
      listed.insert(id);
      const bool used = s.value("used", false);
      if (used) ++gpsd_used;
      if (!x.any_gsa || !counted.insert(id).second) continue;  // signals of one satellite
      ++res.sats_flagged;
      const bool in_gsa = gsa_gpsd.count(id) > 0;
      const bool has_snr = s.value("ss", 0.0) > 0.0;
      if (x.gsa_used.count(id) > 0 && has_snr) --unflaggable;
      if (used != (in_gsa && has_snr)) {
        ++res.used_flag_bad;
        std::snprintf(buf, sizeof(buf), "epoch %zu: gnssid %d svid %d gpsd used=%d, ours %d", e,
                      id.first, id.second, used, in_gsa && has_snr);
        note(buf);
      }
    }
    const int visible = static_cast<int>(listed.size());
    if (fix.satellites_visible.value_or(-1) != visible) {
      ++res.visible_bad;
      std::snprintf(buf, sizeof(buf), "epoch %zu: gpsd visible %d, ours %d", e, visible,
                    fix.satellites_visible.value_or(-1));
      note(buf);
    }
    if (!x.any_gsa) continue;  // gpsd's flags come from an older GSA
    if (quirks.gsa_ignores_system_id) {
      ++res.used_quirk;
      continue;
    }
    ++res.used;
    const int ours = fix.satellites_used.value_or(-1);
    if (ours == gpsd_used) continue;
    // gpsd counts per signal in its list; compare distinct satellites.
    int gpsd_used_distinct = 0;
    std::set<SatId> seen;
    for (const json& s : (*sky)["satellites"]) {
      const SatId id{s.value("gnssid", -1), s.value("svid", -1)};
      if (s.value("used", false) && seen.insert(id).second) ++gpsd_used_distinct;
    }
    if (ours == gpsd_used_distinct + unflaggable) {
      ++res.used_explained;
    } else {
      ++res.used_bad;
      std::snprintf(buf, sizeof(buf),
                    "epoch %zu: gpsd used %d (%d distinct), ours %d, unflaggable %d", e, gpsd_used,
                    gpsd_used_distinct, ours, unflaggable);
      note(buf);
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
  // No log is excluded: the only non-NMEA content (ac12_binary.log's binary
  // $PASHR,MCA/PBN payloads) produced no gpsd report that we could not match.
  // gpsd packets we cannot see, by design:
  const std::map<std::string, int> expected_missing = {
      // "$GPGSV,...,36,0$PTNTA,...*18\n5,34,...*71": gpsd splices the GSV
      // around the PTNTA that interrupted it; we keep the PTNTA and drop the
      // torn GSV (a '$' always starts a new sentence).
      {"isync.log", 1},
  };
  int total_fixes = 0;
  int total_sky = 0;
  for (const fs::path& log : logs) {
    const LogResult r = RunLog(log);
    total_fixes += r.fixes;
    total_sky += r.sky - r.sky_incomplete;
    std::printf(
        "%-34s %4d sentences (%4d decoded, %3d other types, %2d rejected), %3d epochs\n"
        "    fixes %3d bad %d | simulated %d bad %d | extra %d | alt %3d bad %d | course %3d bad "
        "%d | hdop %3d bad %d (stale in gpsd %d)\n"
        "    sky %3d (incomplete GSV %d) visible bad %d | used flags %4d bad %d | used count %3d "
        "bad %d (explained %d, gpsd quirk %d) | tpv time-aligned %d/%d | dropped %d missing %d\n",
        r.name.c_str(), r.sentences, r.decoded, r.unsupported, r.rejected, r.epochs, r.fixes,
        r.fix_bad, r.simulated, r.simulated_bad, r.extra_fixes, r.alt, r.alt_bad, r.course,
        r.course_bad, r.hdop, r.hdop_bad, r.hdop_stale, r.sky, r.sky_incomplete, r.visible_bad,
        r.sats_flagged, r.used_flag_bad, r.used, r.used_bad, r.used_explained, r.used_quirk,
        r.tpv_time_matched, r.tpv_time_matched + r.tpv_time_unmatched, r.dropped_but_decoded,
        r.echo_missing);
    for (const std::string& n : r.notes) std::printf("      %s\n", n.c_str());

    SCOPED_TRACE(r.name);
    EXPECT_EQ(r.fix_bad, 0);
    EXPECT_EQ(r.simulated_bad, 0);
    EXPECT_EQ(r.extra_fixes, 0);
    EXPECT_EQ(r.alt_bad, 0);
    EXPECT_EQ(r.course_bad, 0);
    EXPECT_EQ(r.hdop_bad, 0);
    EXPECT_EQ(r.visible_bad, 0);
    EXPECT_EQ(r.used_flag_bad, 0);
    EXPECT_EQ(r.used_bad, 0);
    EXPECT_EQ(r.dropped_but_decoded, 0);
    const auto missing = expected_missing.find(r.name);
    EXPECT_EQ(r.echo_missing, missing == expected_missing.end() ? 0 : missing->second);
  }
  std::printf("%zu logs, none excluded: %d gpsd fixes and %d complete sky views compared\n",
              logs.size(), total_fixes, total_sky);
  // Guards against the alignment silently comparing less than it does today.
  EXPECT_GE(total_fixes, 829);
  EXPECT_GE(total_sky, 471);
}

}  // namespace
}  // namespace seamnav::core::nmea
