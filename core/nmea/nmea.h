// NMEA 0183 decoding: a stateless sentence parser, a byte-stream splitter and
// a stateful assembler that merges the sentences of one receiver epoch into a
// core::GnssFix.
//
// Decoded sentences: GGA, RMC, GSA, GSV, VTG, GNS and GLL, from any talker
// (GP GPS, GL GLONASS, GA Galileo, GB/BD BeiDou, GQ/QZ QZSS, GI/IR NavIC,
// GN multi-constellation; other talkers decode with Constellation::kUnknown).
// NMEA 2.x to 4.11 layouts are accepted (optional mode indicator, navigational
// status, GSA system ID and GSV signal ID).
//
// Errors are values, never exceptions or aborts. ParseSentence returns:
//   kInvalidArgument  the bytes are not a well-formed sentence, or a field is
//                     not the expected syntax (message names the sentence
//                     type, the 1-based field number, the field and the fault)
//   kOutOfRange       a field is well-formed but outside its domain
//                     (latitude > 90 deg, minutes >= 60, hour 24, ...)
//   kDataLoss         the checksum does not match (or is required but absent)
//   kNotFound         a well-formed sentence with a valid checksum of a type
//                     this module does not decode (ZDA, proprietary $P...)
// Input is never read outside the given view; lines longer than
// kMaxSentenceLength are rejected before any field is looked at.
//
// Units are in the names: *_deg degrees, *_mps metres per second, *_m metres,
// *_ns nanoseconds, hdop dimensionless. Latitude is positive north, longitude
// positive east; courses are clockwise from north in [0, 360), from true north
// unless the name says magnetic.
//
// Thread safety: free functions are reentrant; SentenceSplitter and
// FixAssembler are plain values (one instance per stream, no shared state).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>

#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core::nmea {

// Longest accepted sentence, '$' through the checksum digits, excluding the
// CR/LF terminator. The standard says 82 including CR/LF; real receivers
// exceed it a little (long GSA lists, NMEA 4.11 fields), so allow headroom.
inline constexpr std::size_t kMaxSentenceLength = 128;
// Most comma-separated fields (including the address field) in a sentence.
inline constexpr int kMaxFields = 40;
// Most satellite PRN slots in one GSA (the standard has 12; some receivers 24+).
inline constexpr int kMaxGsaPrns = 32;
// Most satellites in one GSV (the standard has 4).
inline constexpr int kMaxGsvSatellites = 8;

enum class Constellation : uint8_t {
  kUnknown = 0,  // a talker that is not a GNSS (e.g. II), or PRN not attributable
  kMulti,        // GN: several constellations in one sentence
  kGps,
  kGlonass,
  kGalileo,
  kBeidou,
  kQzss,
  kNavic,
  kSbas,
};
inline constexpr int kNumConstellations = 9;

const char* ConstellationName(Constellation c);
// "GP" -> kGps, "GN" -> kMulti, "GB"/"BD" -> kBeidou, ... anything else kUnknown.
Constellation ConstellationFromTalker(std::string_view talker);
// NMEA 4.10/4.11 GSA system ID: 1 GPS, 2 GLONASS, 3 Galileo, 4 BeiDou,
// 5 QZSS, 6 NavIC; anything else kUnknown.
Constellation ConstellationFromSystemId(int system_id);

struct LatLon {
  double lat_deg = 0.0;  // [-90, 90], north positive
  double lon_deg = 0.0;  // [-180, 180], east positive
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(lat_deg, lon_deg);
  }
};

struct UtcDate {
  int year = 0;  // four digits; RMC's two-digit year yy maps to 20yy if yy < 80, else 19yy
  int month = 0;
  int day = 0;
  bool operator==(const UtcDate&) const = default;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(year, month, day);
  }
};

// GGA: time, position and fix data.
struct Gga {
  static constexpr std::string_view kType = "GGA";
  std::optional<int64_t> utc_time_of_day_ns;  // since 00:00:00 UTC
  std::optional<LatLon> position;
  // 0 invalid, 1 GPS, 2 DGPS, 3 PPS, 4 RTK fixed, 5 RTK float, 6 estimated
  // (dead reckoning), 7 manual input, 8 simulation. Empty field -> 0.
  int quality = 0;
  std::optional<int> satellites_used;
  std::optional<double> hdop;
  std::optional<double> alt_msl_m;           // antenna altitude above mean sea level (geoid)
  std::optional<double> geoid_separation_m;  // geoid height above the WGS84 ellipsoid
  std::optional<double> dgps_age_s;
  // A real fix: quality 1..5, a position, and not an explicit satellite count
  // of 0 (receivers that coast or converge report that; gpsd sees no fix too).
  // Estimated, manual and simulated positions are not fixes.
  bool valid() const {
    return quality >= 1 && quality <= 5 && position.has_value() && satellites_used != 0;
  }
};

// RMC: recommended minimum data.
struct Rmc {
  static constexpr std::string_view kType = "RMC";
  std::optional<int64_t> utc_time_of_day_ns;
  bool status_active = false;  // 'A' data valid; 'V' void
  std::optional<LatLon> position;
  std::optional<double> speed_mps;   // over ground
  std::optional<double> course_deg;  // over ground, true
  std::optional<UtcDate> date;
  std::optional<double> magnetic_variation_deg;  // east positive; absent without E/W
  // NMEA 2.3+ mode: A autonomous, D differential, E estimated, F float RTK,
  // M manual, N not valid, P precise, R RTK, S simulator. '\0' when absent.
  char mode = '\0';
  char nav_status = '\0';  // NMEA 4.10+: S safe, C caution, U unsafe, V not valid
  // Status 'A', a position, and a mode (if given) that is a real fix.
  bool valid() const;
};

// GSA: DOP and the satellites used in the solution. Multi-constellation
// receivers send one GSA per constellation (GN talker with a system ID, or the
// constellation's own talker); the DOPs are then usually the combined ones.
struct Gsa {
  static constexpr std::string_view kType = "GSA";
  char selection_mode = '\0';           // 'A' automatic 2D/3D, 'M' manual, '\0' empty
  int fix_type = 0;                     // 1 no fix, 2 2D, 3 3D; 0 empty
  std::array<int, kMaxGsaPrns> prns{};  // the non-empty PRN slots, in order
  int num_prns = 0;
  std::optional<double> pdop;
  std::optional<double> hdop;
  std::optional<double> vdop;
  std::optional<int> system_id;  // NMEA 4.10+, see ConstellationFromSystemId
  std::span<const int> used_prns() const {
    return {prns.data(), static_cast<std::size_t>(num_prns)};
  }
};

struct GsvSatellite {
  int prn = 0;
  std::optional<double> elevation_deg;  // [-90, 90]
  std::optional<double> azimuth_deg;    // [0, 360], true
  std::optional<double> snr_dbhz;       // C/N0, empty when not tracked
};

// GSV: satellites in view, one part of a multi-sentence group.
struct Gsv {
  static constexpr std::string_view kType = "GSV";
  int total_sentences = 0;     // in this group, >= 1
  int sentence_number = 0;     // 1-based, <= total_sentences
  int satellites_in_view = 0;  // for this talker (and signal), all parts together
  std::array<GsvSatellite, kMaxGsvSatellites> satellites{};  // empty slots skipped
  int num_satellites = 0;
  // NMEA 4.10+ signal ID (hex digit; e.g. GPS 1 = L1 C/A, 6 = L2 CL). Each
  // signal gets its own group, so one satellite can appear in several groups.
  std::optional<int> signal_id;
  std::span<const GsvSatellite> listed() const {
    return {satellites.data(), static_cast<std::size_t>(num_satellites)};
  }
};

// VTG: course and speed over ground.
struct Vtg {
  static constexpr std::string_view kType = "VTG";
  std::optional<double> course_true_deg;
  std::optional<double> course_magnetic_deg;
  std::optional<double> speed_mps;  // from the knots field, else the km/h field
  char mode = '\0';                 // as Rmc::mode
  // Speed present and a mode (if given) that is a real fix.
  bool valid() const;
};

// GNS: multi-constellation fix data (NMEA 3.0+).
struct Gns {
  static constexpr std::string_view kType = "GNS";
  std::optional<int64_t> utc_time_of_day_ns;
  std::optional<LatLon> position;
  // One mode character per constellation, in the order GPS, GLONASS, Galileo,
  // BeiDou, QZSS, NavIC (fewer when the receiver has fewer): A autonomous,
  // D differential, E estimated, F float RTK, M manual, N no fix, P precise,
  // R RTK, S simulator.
  std::array<char, 8> mode_chars{};
  int mode_len = 0;
  std::optional<int> satellites_used;
  std::optional<double> hdop;
  std::optional<double> alt_msl_m;
  std::optional<double> geoid_separation_m;
  std::optional<double> dgps_age_s;
  char nav_status = '\0';  // NMEA 4.10+
  std::string_view mode() const { return {mode_chars.data(), static_cast<std::size_t>(mode_len)}; }
  // A position, at least one constellation with mode A, D, F, P or R, and not
  // an explicit satellite count of 0.
  bool valid() const;
};

// GLL: geographic position, latitude/longitude.
struct Gll {
  static constexpr std::string_view kType = "GLL";
  std::optional<LatLon> position;
  std::optional<int64_t> utc_time_of_day_ns;
  bool status_active = false;  // 'A' valid
  char mode = '\0';            // NMEA 2.3+, as Rmc::mode
  bool valid() const;
};

using SentenceData = std::variant<Gga, Rmc, Gsa, Gsv, Vtg, Gns, Gll>;

struct Sentence {
  std::array<char, 2> talker{};                           // e.g. {'G', 'P'}
  Constellation constellation = Constellation::kUnknown;  // from the talker
  bool has_checksum = false;
  SentenceData data;

  std::string_view talker_id() const { return {talker.data(), talker.size()}; }
  // "GGA", "RMC", ...
  std::string_view type() const;
  template <typename T>
  const T* get_if() const {
    return std::get_if<T>(&data);
  }
};

struct ParseOptions {
  // gpsd accepts sentences without a checksum (some loggers strip it), and so
  // do we by default; a checksum that is present is always verified, and a
  // mismatch is always rejected.
  bool require_checksum = false;
};

// Decodes one sentence: "$" + talker + type + fields [+ "*" + two hex digits],
// optionally followed by CR and/or LF. Nothing else may precede or follow.
// Never throws; never reads outside `line`. Well under a microsecond.
StatusOr<Sentence> ParseSentence(std::string_view line, const ParseOptions& options = {});

// XOR of the bytes strictly between '$' and '*' (or the end). Exposed for
// tests and for writing sentences.
uint8_t NmeaChecksum(std::string_view body);

// Cuts a byte stream into candidate sentences: from a '$' up to (excluding)
// the next CR or LF. A '$' inside a candidate restarts it (two sentences run
// together keep the second); a candidate longer than kMaxSentenceLength is
// dropped. Bytes outside candidates (binary protocols, garbage) are skipped.
// Candidates are not validated: pass each to ParseSentence.
class SentenceSplitter {
 public:
  SentenceSplitter() { buffer_.reserve(kMaxSentenceLength + 1); }

  // Calls on_sentence(std::string_view) for every candidate completed by
  // `bytes`. The view is valid only during the call.
  template <typename OnSentence>
  void Feed(std::string_view bytes, OnSentence&& on_sentence);
  // Emits a pending candidate that was never terminated (end of stream).
  template <typename OnSentence>
  void Finish(OnSentence&& on_sentence);

  // Bytes that were not part of an emitted candidate (line ends included).
  int64_t skipped_bytes() const { return skipped_bytes_; }

 private:
  std::string buffer_;
  bool in_sentence_ = false;
  bool overlong_ = false;
  int64_t skipped_bytes_ = 0;
};

// One epoch's merged result.
struct EpochFix {
  // t_ns: the caller's time of arrival of the epoch's first sentence.
  // valid/lat_deg/lon_deg: from the best valid position sentence of the epoch
  // (GGA, then GNS, then RMC, then GLL; the first of each kind wins); when no
  // sentence had a valid fix, valid is false and lat/lon are 0.
  // alt_m: height above the WGS84 ellipsoid, GGA/GNS altitude + geoid
  // separation; when the separation field is empty the receiver's altitude
  // field is used as is (receivers without a geoid model report ellipsoidal
  // height there). Only for a valid fix.
  // hdop: GSA's (the first GSA of the epoch), else GGA's, else GNS's; also
  // reported without a valid fix, as are the satellite counts.
  // satellites_used: the larger of (a) distinct (constellation, PRN) pairs
  // listed by the epoch's GSA sentences and (b) GGA/GNS's count (the GN
  // talker's value, else the sum over per-constellation talkers). Both are
  // lower bounds on real receivers (12-slot GSA, 2-digit GGA capped at 12).
  // satellites_visible: the sum over GSV talkers of that talker's satellites
  // in view: the larger of its "satellites in view" field (the largest among
  // its signal groups, so a satellite tracked on L1 and L5 counts once) and
  // the distinct PRNs it listed (some receivers' field undercounts; a lost
  // GSV part makes the listing undercount). Absent when the epoch had no GSV.
  // speed_mps/course_deg: from a valid RMC, else a valid VTG (each field
  // separately: RMC's course is often empty when stationary).
  // utc_s: Unix time (no leap seconds) from the epoch's UTC time and RMC
  // date, when both are present.
  // accuracy_m: never set (NMEA has no such field; GST is not decoded).
  core::GnssFix fix;
  std::optional<int64_t> utc_time_of_day_ns;  // the epoch's UTC time
  std::optional<UtcDate> utc_date;            // from RMC, when present
  int num_sentences = 0;                      // decoded sentences merged into this epoch
};

// Merges the sentences of one receiver epoch.
//
// Epochs are delimited by UTC time: GGA, RMC, GNS and GLL carry the time of
// their fix; a time-stamped sentence whose time differs from the current
// epoch's starts a new epoch and completes the previous one. Untimed sentences
// (GSA, GSV, VTG) belong to the epoch in progress, i.e. to the most recent
// time-stamped sentence before them -- the order all common receivers use
// (time-stamped sentences first, GSA/GSV after). Untimed sentences at the
// start of a stream belong to an epoch whose time-stamped sentences were
// missed; they form an epoch of their own (no time, no fix), completed by the
// first time-stamped sentence. When a time is missing (receivers without a
// fix leave the field empty), a time-stamped sentence starts a new epoch if
// the epoch already holds one of the same type and talker.
//
// Consequently an epoch is reported when the next one begins, one update
// interval late; call Flush() at end of stream or when the receiver goes
// quiet. Not thread-safe; one instance per receiver stream.
class FixAssembler {
 public:
  struct Stats {
    int64_t decoded = 0;      // lines decoded and merged
    int64_t unsupported = 0;  // well-formed sentences of types not decoded (kNotFound)
    int64_t rejected = 0;     // malformed or checksum failures
    int64_t epochs = 0;       // epochs emitted
    Status last_error;        // the most recent rejection
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(decoded, unsupported, rejected, epochs, last_error);
    }
  };

  explicit FixAssembler(ParseOptions parse_options = {}) : parse_options_(parse_options) {}

  // Adds a decoded sentence that arrived at t_ns. Returns the previous epoch
  // when this sentence begins a new one.
  std::optional<EpochFix> Add(const Sentence& sentence, int64_t t_ns);
  // ParseSentence + Add. Lines that do not decode are counted in stats() and
  // otherwise ignored; they never end an epoch.
  std::optional<EpochFix> AddLine(std::string_view line, int64_t t_ns);
  // Completes and returns the epoch in progress, if it holds any sentence.
  std::optional<EpochFix> Flush();
  // Forgets the epoch in progress (e.g. after a receiver reset).
  void Reset();

  const Stats& stats() const { return stats_; }

  // The epoch in progress and the counts; not the parse options (the
  // owner's configuration).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("nmea.FixAssembler");
    ar(epoch_, stats_);
  }

 private:
  static constexpr int kMaxUsedKeys = 128;
  static constexpr int kMaxListedKeys = 256;
  static constexpr int kMaxTimedKeys = 16;

  struct Epoch {
    bool active = false;
    int64_t first_t_ns = 0;
    std::optional<int64_t> time_ns;
    std::optional<UtcDate> date;
    int num_sentences = 0;
    int position_rank = 0;  // 0 none, 1 GLL, 2 RMC, 3 GNS, 4 GGA
    LatLon position;
    std::optional<double> alt_m;
    std::optional<double> hdop_gsa;
    std::optional<double> hdop_fix;  // from GGA, else GNS
    int hdop_fix_rank = 0;
    // GGA/GNS satellites used, by talker constellation.
    std::array<std::optional<int>, kNumConstellations> used_by_talker{};
    std::array<uint32_t, kMaxUsedKeys> used_keys{};  // (constellation << 16) | PRN
    int num_used_keys = 0;
    bool any_gsa = false;
    std::array<std::optional<int>, kNumConstellations> in_view_by_talker{};
    std::array<uint32_t, kMaxListedKeys> listed_keys{};  // GSV (talker << 16) | PRN
    int num_listed_keys = 0;
    std::optional<double> speed_mps;
    std::optional<double> course_deg;
    int speed_rank = 0;  // 0 none, 1 VTG, 2 RMC
    int course_rank = 0;
    std::array<uint32_t, kMaxTimedKeys> timed_keys{};  // (type index << 16) | talker chars
    int num_timed_keys = 0;

    // The key lists up to their counts: the rest is never read and is zero
    // (an epoch starts as Epoch{} and only appends).
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(active, first_t_ns, time_ns, date, num_sentences, position_rank, position, alt_m, hdop_gsa,
         hdop_fix, hdop_fix_rank, used_by_talker, num_used_keys, any_gsa, in_view_by_talker,
         num_listed_keys, speed_mps, course_deg, speed_rank, course_rank, num_timed_keys);
      if (!ar.Check(num_used_keys >= 0 && num_used_keys <= kMaxUsedKeys && num_listed_keys >= 0 &&
                        num_listed_keys <= kMaxListedKeys && num_timed_keys >= 0 &&
                        num_timed_keys <= kMaxTimedKeys,
                    "FixAssembler key counts")) {
        return;
      }
      VisitPrefix(ar, used_keys, num_used_keys);
      VisitPrefix(ar, listed_keys, num_listed_keys);
      VisitPrefix(ar, timed_keys, num_timed_keys);
    }
    template <class Ar, size_t N>
    static void VisitPrefix(Ar& ar, std::array<uint32_t, N>& keys, int n) {
      for (int i = 0; i < n; ++i) ar(keys[static_cast<size_t>(i)]);
      if constexpr (Ar::kLoading) std::fill(keys.begin() + n, keys.end(), 0u);
    }
  };

  // Whether `sentence` (time-stamped with `time_ns`, or with an empty time)
  // must start a new epoch.
  bool StartsNewEpoch(const Sentence& sentence, const std::optional<int64_t>& time_ns) const;
  void Merge(const Sentence& sentence, int64_t t_ns);
  EpochFix Complete() const;

  ParseOptions parse_options_;
  Epoch epoch_;
  Stats stats_;
};

// ---- implementation of the splitter's templates ----

template <typename OnSentence>
void SentenceSplitter::Feed(std::string_view bytes, OnSentence&& on_sentence) {
  for (const char c : bytes) {
    if (c == '$') {
      if (in_sentence_) skipped_bytes_ += static_cast<int64_t>(buffer_.size());
      buffer_.clear();
      buffer_.push_back(c);
      in_sentence_ = true;
      overlong_ = false;
      continue;
    }
    if (!in_sentence_) {
      ++skipped_bytes_;
      continue;
    }
    if (c == '\r' || c == '\n') {
      if (overlong_) {
        skipped_bytes_ += static_cast<int64_t>(buffer_.size()) + 1;
      } else {
        on_sentence(std::string_view(buffer_));
      }
      buffer_.clear();
      in_sentence_ = false;
      overlong_ = false;
      continue;
    }
    if (overlong_) {
      ++skipped_bytes_;
      continue;
    }
    if (buffer_.size() >= kMaxSentenceLength) {
      overlong_ = true;
      skipped_bytes_ += static_cast<int64_t>(buffer_.size()) + 1;
      buffer_.clear();
      continue;
    }
    buffer_.push_back(c);
  }
}

template <typename OnSentence>
void SentenceSplitter::Finish(OnSentence&& on_sentence) {
  if (in_sentence_ && !overlong_ && !buffer_.empty()) on_sentence(std::string_view(buffer_));
  buffer_.clear();
  in_sentence_ = false;
  overlong_ = false;
}

}  // namespace seamnav::core::nmea
