#include <algorithm>
#include <type_traits>

#include "core/nmea/nmea.h"

namespace seamnav::core::nmea {
namespace {

// Indices into SentenceData.
constexpr std::size_t kGgaIndex = 0;
constexpr std::size_t kRmcIndex = 1;
constexpr std::size_t kGnsIndex = 5;
constexpr std::size_t kGllIndex = 6;
static_assert(std::is_same_v<std::variant_alternative_t<kGgaIndex, SentenceData>, Gga>);
static_assert(std::is_same_v<std::variant_alternative_t<kRmcIndex, SentenceData>, Rmc>);
static_assert(std::is_same_v<std::variant_alternative_t<kGnsIndex, SentenceData>, Gns>);
static_assert(std::is_same_v<std::variant_alternative_t<kGllIndex, SentenceData>, Gll>);

bool IsTimeStamped(const Sentence& s) {
  const std::size_t i = s.data.index();
  return i == kGgaIndex || i == kRmcIndex || i == kGnsIndex || i == kGllIndex;
}

std::optional<int64_t> TimeOf(const Sentence& s) {
  if (const auto* g = s.get_if<Gga>()) return g->utc_time_of_day_ns;
  if (const auto* r = s.get_if<Rmc>()) return r->utc_time_of_day_ns;
  if (const auto* n = s.get_if<Gns>()) return n->utc_time_of_day_ns;
  if (const auto* l = s.get_if<Gll>()) return l->utc_time_of_day_ns;
  return std::nullopt;
}

uint32_t TimedKey(const Sentence& s) {
  return static_cast<uint32_t>(s.data.index()) << 16 |
         static_cast<uint32_t>(static_cast<unsigned char>(s.talker[0])) << 8 |
         static_cast<uint32_t>(static_cast<unsigned char>(s.talker[1]));
}

std::size_t Index(Constellation c) { return static_cast<std::size_t>(c); }

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
int64_t DaysFromCivil(int y, int m, int d) {
  y -= m <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

}  // namespace

bool FixAssembler::StartsNewEpoch(const Sentence& sentence,
                                  const std::optional<int64_t>& time_ns) const {
  if (!epoch_.active) return false;
  // An epoch of untimed sentences only (start of stream) ends here.
  if (epoch_.num_timed_keys == 0) return true;
  if (time_ns && epoch_.time_ns) return *epoch_.time_ns != *time_ns;
  // A time is missing on one side: a repeated sentence type and talker means
  // the receiver moved on.
  const uint32_t key = TimedKey(sentence);
  const auto* begin = epoch_.timed_keys.begin();
  return std::find(begin, begin + epoch_.num_timed_keys, key) != begin + epoch_.num_timed_keys;
}

void FixAssembler::Merge(const Sentence& sentence, int64_t t_ns) {
  Epoch& e = epoch_;
  if (!e.active) {
    e.active = true;
    e.first_t_ns = t_ns;
  }
  ++e.num_sentences;
  if (IsTimeStamped(sentence)) {
    const uint32_t key = TimedKey(sentence);
    const auto* begin = e.timed_keys.begin();
    if (std::find(begin, begin + e.num_timed_keys, key) == begin + e.num_timed_keys &&
        e.num_timed_keys < kMaxTimedKeys) {
      e.timed_keys[e.num_timed_keys++] = key;
    }
    if (!e.time_ns) e.time_ns = TimeOf(sentence);
  }
  const std::size_t talker = Index(sentence.constellation);

  // Position from GGA (rank 4), GNS (3), RMC (2), GLL (1); altitude and the
  // fallback HDOP from GGA (2) or GNS (1).
  auto take_position = [&e](int rank, const LatLon& p, const std::optional<double>& alt_msl_m,
                            const std::optional<double>& sep_m) {
    if (rank <= e.position_rank) return;
    e.position_rank = rank;
    e.position = p;
    e.alt_m.reset();
    if (alt_msl_m) e.alt_m = *alt_msl_m + sep_m.value_or(0.0);
  };
  auto take_hdop = [&e](int rank, const std::optional<double>& hdop) {
    if (!hdop || rank <= e.hdop_fix_rank) return;
    e.hdop_fix_rank = rank;
    e.hdop_fix = hdop;
  };
  auto take_used = [&e, talker](const std::optional<int>& used) {
    if (used && !e.used_by_talker[talker]) e.used_by_talker[talker] = used;
  };
  // Speed and course separately: an RMC with empty fields leaves VTG's.
  auto take_velocity = [&e](int rank, const std::optional<double>& speed_mps,
                            const std::optional<double>& course_deg) {
    if (speed_mps && rank > e.speed_rank) {
      e.speed_rank = rank;
      e.speed_mps = speed_mps;
    }
    if (course_deg && rank > e.course_rank) {
      e.course_rank = rank;
      e.course_deg = course_deg;
    }
  };

  if (const auto* g = sentence.get_if<Gga>()) {
    if (g->valid()) take_position(4, *g->position, g->alt_msl_m, g->geoid_separation_m);
    take_hdop(2, g->hdop);
    take_used(g->satellites_used);
  } else if (const auto* n = sentence.get_if<Gns>()) {
    if (n->valid()) take_position(3, *n->position, n->alt_msl_m, n->geoid_separation_m);
    take_hdop(1, n->hdop);
    take_used(n->satellites_used);
  } else if (const auto* r = sentence.get_if<Rmc>()) {
    if (r->valid()) {
      take_position(2, *r->position, std::nullopt, std::nullopt);
      take_velocity(2, r->speed_mps, r->course_deg);
    }
    if (r->date && !e.date) e.date = r->date;
  } else if (const auto* l = sentence.get_if<Gll>()) {
    if (l->valid()) take_position(1, *l->position, std::nullopt, std::nullopt);
  } else if (const auto* v = sentence.get_if<Vtg>()) {
    if (v->valid()) take_velocity(1, v->speed_mps, v->course_true_deg);
  } else if (const auto* a = sentence.get_if<Gsa>()) {
    e.any_gsa = true;
    if (!e.hdop_gsa) e.hdop_gsa = a->hdop;
    // Without a system ID, a GN talker's PRNs are told apart by their NMEA
    // ranges (GPS 1-32, SBAS 33-64, GLONASS 65-96, ...), so (talker, PRN) is
    // still a unique key.
    const Constellation c =
        a->system_id ? ConstellationFromSystemId(*a->system_id) : sentence.constellation;
    for (const int prn : a->used_prns()) {
      const uint32_t key = static_cast<uint32_t>(Index(c)) << 16 | static_cast<uint32_t>(prn);
      const auto* begin = e.used_keys.begin();
      if (std::find(begin, begin + e.num_used_keys, key) == begin + e.num_used_keys &&
          e.num_used_keys < kMaxUsedKeys) {
        e.used_keys[e.num_used_keys++] = key;
      }
    }
  } else if (const auto* s = sentence.get_if<Gsv>()) {
    auto& in_view = e.in_view_by_talker[talker];
    in_view = std::max(in_view.value_or(0), s->satellites_in_view);
    for (const GsvSatellite& sat : s->listed()) {
      const uint32_t key = static_cast<uint32_t>(talker) << 16 | static_cast<uint32_t>(sat.prn);
      const auto* begin = e.listed_keys.begin();
      if (std::find(begin, begin + e.num_listed_keys, key) == begin + e.num_listed_keys &&
          e.num_listed_keys < kMaxListedKeys) {
        e.listed_keys[e.num_listed_keys++] = key;
      }
    }
  }
}

EpochFix FixAssembler::Complete() const {
  const Epoch& e = epoch_;
  EpochFix out;
  out.utc_time_of_day_ns = e.time_ns;
  out.utc_date = e.date;
  out.num_sentences = e.num_sentences;
  core::GnssFix& fix = out.fix;
  fix.t_ns = e.first_t_ns;
  fix.valid = e.position_rank > 0;
  if (fix.valid) {
    fix.lat_deg = e.position.lat_deg;
    fix.lon_deg = e.position.lon_deg;
    fix.alt_m = e.alt_m;
    fix.speed_mps = e.speed_mps;
    fix.course_deg = e.course_deg;
  }
  fix.hdop = e.hdop_gsa ? e.hdop_gsa : e.hdop_fix;
  if (e.time_ns && e.date) {
    const int64_t days = DaysFromCivil(e.date->year, e.date->month, e.date->day);
    fix.utc_s = static_cast<double>(days * 86400) + static_cast<double>(*e.time_ns) * 1e-9;
  }

  // GGA/GNS: a whole-receiver count (GN or a non-GNSS talker) wins over the
  // sum of per-constellation counts (e.g. GPGGA + GLGGA from one receiver).
  std::optional<int> fix_used = e.used_by_talker[Index(Constellation::kMulti)];
  if (!fix_used) fix_used = e.used_by_talker[Index(Constellation::kUnknown)];
  if (!fix_used) {
    for (const auto& u : e.used_by_talker) {
      if (u) fix_used = fix_used.value_or(0) + *u;
    }
  }
  if (e.any_gsa) {
    fix.satellites_used = std::max(fix_used.value_or(0), e.num_used_keys);
  } else {
    fix.satellites_used = fix_used;
  }

  for (std::size_t c = 0; c < e.in_view_by_talker.size(); ++c) {
    if (!e.in_view_by_talker[c]) continue;
    const int listed = static_cast<int>(
        std::count_if(e.listed_keys.begin(), e.listed_keys.begin() + e.num_listed_keys,
                      [c](uint32_t key) { return (key >> 16) == c; }));
    fix.satellites_visible =
        fix.satellites_visible.value_or(0) + std::max(*e.in_view_by_talker[c], listed);
  }
  return out;
}

std::optional<EpochFix> FixAssembler::Add(const Sentence& sentence, int64_t t_ns) {
  std::optional<EpochFix> done;
  if (IsTimeStamped(sentence) && StartsNewEpoch(sentence, TimeOf(sentence))) {
    done = Complete();
    epoch_ = Epoch{};
    ++stats_.epochs;
  }
  Merge(sentence, t_ns);
  ++stats_.decoded;
  return done;
}

std::optional<EpochFix> FixAssembler::AddLine(std::string_view line, int64_t t_ns) {
  StatusOr<Sentence> s = ParseSentence(line, parse_options_);
  if (!s.ok()) {
    if (s.status().code() == StatusCode::kNotFound) {
      ++stats_.unsupported;
    } else {
      ++stats_.rejected;
      stats_.last_error = s.status();
    }
    return std::nullopt;
  }
  return Add(*s, t_ns);
}

std::optional<EpochFix> FixAssembler::Flush() {
  if (!epoch_.active) return std::nullopt;
  EpochFix done = Complete();
  epoch_ = Epoch{};
  ++stats_.epochs;
  return done;
}

void FixAssembler::Reset() { epoch_ = Epoch{}; }

}  // namespace seamnav::core::nmea
