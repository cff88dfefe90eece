// NMEA 0183 (core/nmea/nmea.h): the input as one sentence (ParseSentence),
// then as a byte stream through SentenceSplitter into FixAssembler, each
// candidate arriving 0.1 s after the last.
#include <cmath>
#include <string_view>

#include "core/nmea/nmea.h"
#include "fuzz_check.h"

namespace nmea = seamnav::core::nmea;

namespace {

bool InRange(const nmea::LatLon& p) {
  return std::fabs(p.lat_deg) <= 90.0 && std::fabs(p.lon_deg) <= 180.0;
}

void CheckSentence(std::string_view line, const nmea::Sentence& s) {
  FUZZ_CHECK(line.size() >= 6 && line.front() == '$');
  // kMaxSentenceLength excludes the CR LF terminator.
  FUZZ_CHECK(line.size() <= nmea::kMaxSentenceLength + 2);
  FUZZ_CHECK(s.type().size() == 3);
  if (const auto* gga = s.get_if<nmea::Gga>()) {
    FUZZ_CHECK(!gga->position || InRange(*gga->position));
    FUZZ_CHECK(!gga->utc_time_of_day_ns ||
               (*gga->utc_time_of_day_ns >= 0 && *gga->utc_time_of_day_ns < 86'401'000'000'000));
  } else if (const auto* rmc = s.get_if<nmea::Rmc>()) {
    FUZZ_CHECK(!rmc->position || InRange(*rmc->position));
    FUZZ_CHECK(!rmc->course_deg || std::isfinite(*rmc->course_deg));
  } else if (const auto* gsa = s.get_if<nmea::Gsa>()) {
    FUZZ_CHECK(gsa->num_prns >= 0 && gsa->num_prns <= nmea::kMaxGsaPrns);
  } else if (const auto* gsv = s.get_if<nmea::Gsv>()) {
    FUZZ_CHECK(gsv->num_satellites >= 0 && gsv->num_satellites <= nmea::kMaxGsvSatellites);
    FUZZ_CHECK(gsv->total_sentences >= 1 && gsv->sentence_number >= 1 &&
               gsv->sentence_number <= gsv->total_sentences);
    for (const auto& sat : gsv->listed()) {
      FUZZ_CHECK(!sat.elevation_deg || std::fabs(*sat.elevation_deg) <= 90.0);
      FUZZ_CHECK(!sat.azimuth_deg || (*sat.azimuth_deg >= 0.0 && *sat.azimuth_deg <= 360.0));
    }
  } else if (const auto* gns = s.get_if<nmea::Gns>()) {
    FUZZ_CHECK(!gns->position || InRange(*gns->position));
  } else if (const auto* gll = s.get_if<nmea::Gll>()) {
    FUZZ_CHECK(!gll->position || InRange(*gll->position));
  }
}

void CheckEpoch(const nmea::EpochFix& e) {
  FUZZ_CHECK(e.num_sentences >= 1);
  const auto& f = e.fix;
  FUZZ_CHECK(!f.valid || (std::fabs(f.lat_deg) <= 90.0 && std::fabs(f.lon_deg) <= 180.0));
  FUZZ_CHECK(f.valid || (f.lat_deg == 0.0 && f.lon_deg == 0.0));
  FUZZ_CHECK(!f.alt_m || std::isfinite(*f.alt_m));
  FUZZ_CHECK(!f.hdop || std::isfinite(*f.hdop));
  FUZZ_CHECK(!f.satellites_used || *f.satellites_used >= 0);
  FUZZ_CHECK(!f.satellites_visible || *f.satellites_visible >= 0);
  FUZZ_CHECK(!f.speed_mps || std::isfinite(*f.speed_mps));
  FUZZ_CHECK(!f.course_deg || std::isfinite(*f.course_deg));
  FUZZ_CHECK(!f.utc_s || std::isfinite(*f.utc_s));
  FUZZ_CHECK(!f.accuracy_m);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  for (const bool require_checksum : {false, true}) {
    auto s = nmea::ParseSentence(bytes, {.require_checksum = require_checksum});
    if (s.ok()) {
      CheckSentence(bytes, *s);
      FUZZ_CHECK(!require_checksum || s->has_checksum);
    }
  }

  nmea::SentenceSplitter splitter;
  nmea::FixAssembler assembler;
  int64_t t_ns = 0, candidates = 0, candidate_bytes = 0, epochs = 0;
  auto on_sentence = [&](std::string_view line) {
    FUZZ_CHECK(!line.empty() && line.front() == '$');
    FUZZ_CHECK(line.size() <= nmea::kMaxSentenceLength);
    ++candidates;
    candidate_bytes += static_cast<int64_t>(line.size());
    if (auto s = nmea::ParseSentence(line); s.ok()) CheckSentence(line, *s);
    t_ns += 100'000'000;
    if (auto e = assembler.AddLine(line, t_ns)) {
      CheckEpoch(*e);
      ++epochs;
    }
  };
  // Fed in two pieces: a sentence split across reads must come out whole.
  const size_t half = size / 2;
  splitter.Feed(bytes.substr(0, half), on_sentence);
  splitter.Feed(bytes.substr(half), on_sentence);
  splitter.Finish(on_sentence);
  FUZZ_CHECK(candidate_bytes + splitter.skipped_bytes() <= static_cast<int64_t>(size));
  if (auto e = assembler.Flush()) {
    CheckEpoch(*e);
    ++epochs;
  }
  const auto& stats = assembler.stats();
  FUZZ_CHECK(stats.decoded + stats.unsupported + stats.rejected == candidates);
  FUZZ_CHECK(stats.epochs == epochs);
  return 0;
}
