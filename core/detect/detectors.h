// Indoor/outdoor detection after Zeng et al., IEEE Sensors J. 2018, section II:
// three per-second detectors (light II-A, magnetic II-B, GNSS II-C) fused by the
// "AND" decision table (Table I, II-D), plus what the paper leaves open:
// usability rules for phones without a proximity sensor, a daylight rule for
// the light sensor, a field-magnitude check against the World Magnetic Model
// in the magnetic vote, GNSS staleness, hysteresis on the reported mode, and
// the paper's GNSS-only baseline (Table IV) as an alternative fusion.
//
// Votes follow the paper's notation G(), L(), M(): 1 = outdoor, 0 = indoor, and
// here -1 = the detector has no usable evidence this second.
//
// Time is int64 nanoseconds on the session's monotonic clock (see
// core/samples.h). Nothing here allocates once the magnetometer window has
// grown to the phone's rate (MagWindow, the first seconds); nothing here is
// thread-safe: one EnvironmentDetector per session, used from one thread at a
// time. The pure functions are thread-safe.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core::detect {

inline constexpr int64_t kNsPerSecond = 1'000'000'000;

// The walker's environment as reported to the navigator.
enum class Mode { kUnknown, kIndoor, kOutdoor };
// "unknown", "indoor" or "outdoor".
const char* ModeName(Mode mode);

// One detector's verdict for one evaluation. The integer values are the
// paper's Table I notation (1 outdoor, 0 indoor); -1 means "not usable".
enum class Vote : int8_t { kUnusable = -1, kIndoor = 0, kOutdoor = 1 };
// "unusable", "indoor" or "outdoor".
const char* VoteName(Vote vote);
inline bool IsUsable(Vote vote) { return vote != Vote::kUnusable; }

// How the three votes become the raw decision of one evaluation.
enum class Fusion : uint8_t {
  // The paper's method: Table I, the AND of the usable G, L and M votes.
  kComprehensive,
  // The paper's baseline ("GPS identification", Table IV and Fig. 21): the G
  // vote alone. An unusable G gives a raw kUnknown, so the reported mode stays
  // as it was (kUnknown before the first GNSS message).
  kGnssOnly,
};
// "comprehensive" or "gnss_only".
const char* FusionName(Fusion fusion);

// Every threshold of section II as a named option; defaults are the paper's
// values where the paper gives one, otherwise the documented choice here.
struct DetectorOptions {
  // --- Fusion ----------------------------------------------------------------
  // kComprehensive (Table I, default) or kGnssOnly (the Table IV baseline).
  // Every Decision carries all three votes whichever is chosen, so both can
  // be compared on one run (see Fuse()).
  Fusion fusion = Fusion::kComprehensive;

  // --- Evaluation ---------------------------------------------------------
  // Length of the magnetic variance window ("total variance per second",
  // II-B) and the nominal spacing of Evaluate() calls. Range (0, 60 s].
  int64_t window_ns = kNsPerSecond;

  // --- Light, section II-A -------------------------------------------------
  // L = outdoor iff lux > light_outdoor_lux (paper: 500 lux; indoor <= 300,
  // outdoor daylight >= 2000).
  double light_outdoor_lux = 500.0;
  // With a proximity sensor, light is usable only while the latest proximity
  // reading is > proximity_far_cm (the paper's "distance sensor > 0"; phones
  // report 0 when covered and their maximum range, e.g. 5 or 8 cm, when not).
  double proximity_far_cm = 0.0;
  // Beyond the paper: a phone that has reported no proximity sample in this
  // session (many have none, or report only on change) cannot tell "covered"
  // from "dark". Its light is usable only when lux >= light_min_uncovered_lux:
  // a covered sensor (pocket, bag) reads ~0 lux, while any lit room reads tens
  // of lux. Must be < light_outdoor_lux.
  double light_min_uncovered_lux = 5.0;
  // A light reading older than this is unusable (sensor off or stuck). Android
  // reports light on change, but real lux is noisy and arrives at several Hz
  // (the IPIN 2023 phones: ~6 Hz), so 5 s of silence means no information.
  int64_t light_max_age_ns = 5 * kNsPerSecond;
  // Beyond the paper: light is unusable while the sun is low, because outdoor
  // illuminance then falls below light_outdoor_lux and L would veto outdoor
  // (Table I is an AND). Applied only when both a UTC time (SetUtc) and a
  // position (a valid GNSS fix or SetPosition) are known; otherwise the rule is
  // silently skipped.
  bool light_daylight_rule = true;
  // Sun elevation (geometric, degrees) below which light is unusable. Default
  // +5 deg rather than civil twilight (-6 deg): horizontal illuminance under
  // an overcast sky is roughly 300 + 21000 sin(h) lux (Krochmann), i.e. it is
  // only safely above 500 lux once the sun is a few degrees up; between -6 and
  // ~+3 deg an outdoor phone would read < 500 lux and wrongly vote indoor. Set
  // -6 for the civil-twilight definition of night. Range [-90, 90].
  double light_min_sun_elevation_deg = 5.0;

  // --- Magnetic, section II-B ----------------------------------------------
  // M = outdoor iff the total variance over the last window < this (paper: 4;
  // outdoor ~< 3, indoor ~> 5). Total variance = sum of the three per-axis
  // sample variances (divisor n - 1) of the samples in (t - window_ns, t].
  double mag_variance_outdoor_uT2 = 4.0;
  // M is usable only with at least this many samples in the window (>= 2).
  int mag_min_samples = 5;
  // Sizes the ring buffer: ceil(window_s * mag_max_rate_hz) + 1 samples. At
  // higher rates only the newest that many samples of the window are used.
  double mag_max_rate_hz = 400.0;
  // Beyond the paper: the field-magnitude criterion. Steel and concrete
  // distort the geomagnetic field's magnitude as well as its direction (the
  // IPIN 2023 museum logs read |B| of 24-36 uT where the Earth's field is
  // ~48.6 uT, i.e. 26-51 % low), while outdoors away from structures a
  // calibrated phone reads the model within a few percent (WMM error ~0.3 %,
  // typical crustal anomalies and calibration residuals a few percent). When
  // a reference magnitude is known (EnvironmentDetector::
  // SetReferenceFieldMagnitude or SetPositionForFieldModel), M = outdoor also
  // requires |mean |B| over the window / reference - 1| <= this fraction. The
  // default 0.25 sits between the two populations; widen it for a poorly
  // calibrated magnetometer. Range (0, 1].
  double mag_field_tolerance_fraction = 0.25;

  // --- Wi-Fi (beyond the paper) ---------------------------------------------
  // W = indoor when the latest scan sees at least wifi_indoor_strong_aps
  // access points at wifi_strong_dbm or stronger; W = outdoor when its
  // strongest is below wifi_outdoor_max_dbm (or it saw none); else unusable.
  // From the shared recordings: on the ILC 2020 mall walks (indoors, 793
  // scans) 99 % of scans see >= 2-3 APs at >= -70 dBm (median 49-78); in the
  // IPIN 2023 museum (834 scans) the median is 2 and the strongest AP is
  // above -79 dBm in 99 % of scans, so the outdoor rule never fires indoors
  // there. Outdoors a street of shops can show strong APs too: W counts only
  // where neither GNSS nor light is usable (see Fuse).
  double wifi_strong_dbm = -70.0;
  int wifi_indoor_strong_aps = 3;
  double wifi_outdoor_max_dbm = -85.0;
  // A scan older than this is unusable (Android throttles scans to a few a
  // minute in the background; the ILC phone scanned every 2 s). A decisive
  // scan (strong or weak) also keeps its vote this long through the scans in
  // between that follow it: indoors the strong access points come and go as
  // the walker passes quieter stretches (on the ILC walks 1 % of scans, in
  // runs of up to 3, i.e. 6 s, see between their strong ones), and a scan in
  // between is no evidence that the walker left. A decisive scan replaces the
  // held vote at once, so weak Wi-Fi still says outdoor without delay.
  int64_t wifi_max_age_ns = 10 * kNsPerSecond;

  // --- GNSS, section II-C ----------------------------------------------------
  // Criterion (2): HDOP < gnss_max_hdop (strict, paper: 3).
  double gnss_max_hdop = 3.0;
  // Used only when a fix has no HDOP (Android Location gives a 68% horizontal
  // accuracy radius instead): accuracy_m <= gnss_max_accuracy_m. Default 10 m
  // = HDOP 3 times a ~3.3 m smartphone user-equivalent range error, i.e. the
  // same geometry limit expressed as a radius. A fix with neither HDOP nor
  // accuracy cannot be checked and votes indoor.
  double gnss_max_accuracy_m = 10.0;
  // Criterion (2): satellites used >= gnss_min_satellites (paper: 4). When a
  // fix reports only satellites visible, that count is checked instead (the
  // paper's own section IV states the rule with visible satellites); when it
  // reports neither, the count is not checked (Android Location fixes often
  // carry no count, and criteria (1) and the precision bound still apply).
  int gnss_min_satellites = 4;
  // Criterion (3): the distance from the last accepted fix must be
  // <= gnss_max_speed_mps * elapsed time (paper: 3 m in 1 s for walking;
  // raise for runners). Great-circle distance (geo::HaversineDistanceM).
  double gnss_max_speed_mps = 3.0;
  // A GNSS message older than this is no current valid fix: G votes indoor.
  int64_t gnss_fix_timeout_ns = 2 * kNsPerSecond;
  // GNSS availability (Table I's first column): GNSS is "available" once the
  // session has seen any GNSS message, valid fix or no-fix report, because
  // that shows the receiver is on; from then on silence or a poor fix is
  // evidence of being indoors (G = 0). Before the first message G is unusable
  // and Table I's no-satellite rows apply. If > 0, availability expires after
  // this much GNSS silence (e.g. an app that switches GNSS off to save power);
  // 0 = never expires (default). Must be 0 or >= gnss_fix_timeout_ns.
  int64_t gnss_availability_timeout_ns = 0;

  // --- Hysteresis, beyond the paper ------------------------------------------
  // The reported mode switches only after the raw decision has held over
  // consecutive evaluations whose windows span at least this long (half a
  // window of slack absorbs evaluation jitter). At 1 Hz evaluation, a hold of
  // k seconds means k consecutive evaluations; 0 or one window = no delay.
  // The first decision sets the mode directly. Range [0, 600].
  //
  // Asymmetric by default, because the two errors cost differently. A wrong
  // outdoor mode indoors lets GNSS fixes with multipath errors of up to ~10 m
  // (section VI) drag the PDR track: that is the paper's Table IV, where the
  // GNSS-only baseline ends 6.96 m off and the comprehensive detector 3.16 m.
  // A wrong indoor mode outdoors only leaves PDR unaided for a few seconds
  // (it drifts ~1 % of the distance walked, centimetres per second). So:
  // indoor -> outdoor waits for 3 agreeing seconds, which stops single-second
  // outdoor flips in semi-open areas (doorways, arcades, skylit atria) and
  // costs little, since a receiver leaving a building needs seconds to
  // recover anyway; outdoor -> indoor switches at once (1 s = one window),
  // because the first seconds inside the door are where GNSS is worst, and a
  // spurious indoor second outdoors costs only PDR-only seconds.
  double hysteresis_outdoor_s = 3.0;  // indoor -> outdoor
  double hysteresis_indoor_s = 1.0;   // outdoor -> indoor

  // OK, or INVALID_ARGUMENT naming the first bad field and its limit.
  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(fusion, window_ns, light_outdoor_lux, proximity_far_cm, light_min_uncovered_lux,
       light_max_age_ns, light_daylight_rule, light_min_sun_elevation_deg, mag_variance_outdoor_uT2,
       mag_min_samples, mag_max_rate_hz, mag_field_tolerance_fraction, wifi_strong_dbm,
       wifi_indoor_strong_aps, wifi_outdoor_max_dbm, wifi_max_age_ns, gnss_max_hdop,
       gnss_max_accuracy_m, gnss_min_satellites, gnss_max_speed_mps, gnss_fix_timeout_ns,
       gnss_availability_timeout_ns, hysteresis_outdoor_s, hysteresis_indoor_s);
  }
};

// ----------------------------------------------------------------------------
// Table I.

// The paper's Table I ("AND" logic, II-D): the outdoor mode only when every
// usable detector says outdoor.
//   satellite and light available: outdoor iff G(1), L(1), M(1)   (rows 1-2)
//   satellite only:                outdoor iff G(1), M(1)         (rows 3-4)
//   light only:                    outdoor iff L(1), M(1)         (rows 5-6)
//   neither:                       outdoor iff M(1)               (rows 7-8)
// Beyond the table (magnetometer unusable, e.g. a phone without one or too
// few samples): the same AND over whatever of G and L is usable; kUnknown when
// no vote is usable at all.
Mode FuseTableI(Vote g, Vote l, Vote m);

// The raw decision under a fusion strategy: FuseTableI(g, l, m) for
// kComprehensive; for kGnssOnly the G vote alone (kUnknown if unusable).
Mode Fuse(Fusion fusion, Vote g, Vote l, Vote m);

// Table I with the Wi-Fi vote W and the place vote P (the building's
// footprint from an imported floor plan: indoor inside it, unusable
// elsewhere; it never says outdoor). Where G or L is usable (rows 1-6) W and
// P are ignored: the paper's decision stands. Where neither is (rows 7-8, a
// phone with GNSS off and no light sensor), the paper leaves M alone to
// decide, and a quiet field in a mall calls it outdoor; here the AND runs
// over the usable ones of M, W and P instead: outdoor only if every one of
// them says outdoor. kGnssOnly ignores W and P.
Mode Fuse(Fusion fusion, Vote g, Vote l, Vote m, Vote w, Vote p);

// ----------------------------------------------------------------------------
// Light, section II-A.

enum class LightReason : uint8_t {
  kOk,         // usable; the vote is the threshold test
  kNoReading,  // no light sample yet
  kStale,      // latest reading older than light_max_age_ns
  kCovered,    // proximity reads near (<= proximity_far_cm)
  kTooDark,    // no proximity sensor and lux < light_min_uncovered_lux
  kLowSun,     // daylight rule: sun below light_min_sun_elevation_deg
};
const char* LightReasonName(LightReason reason);

struct LightCheck {
  Vote vote = Vote::kUnusable;
  LightReason reason = LightReason::kNoReading;
};

struct LightInput {
  std::optional<double> lux;  // latest reading; nullopt: none yet
  int64_t age_ns = 0;         // evaluation time minus reading time
  // Latest proximity reading, cm; nullopt: the phone has shown no proximity
  // sensor in this session.
  std::optional<double> proximity_cm;
  // Sun elevation at the evaluation time and place, degrees; nullopt: unknown
  // (the daylight rule is then not applied).
  std::optional<double> sun_elevation_deg;
};

// The light detector with its usability rules, in this order: reading
// present, fresh, uncovered (proximity far, or bright enough without a
// proximity sensor), sun high enough; then L = outdoor iff lux > threshold.
LightCheck CheckLight(const LightInput& input, const DetectorOptions& options);

// Shorthand for a fresh reading with the daylight rule not applying.
Vote LightVote(double lux, std::optional<double> proximity_cm, const DetectorOptions& options = {});

// Geometric elevation of the sun's centre above the horizon, degrees, at a
// UTC instant (seconds since 1970-01-01T00:00:00Z, no leap seconds) seen
// from a WGS84 latitude/longitude (east positive). NOAA's solar calculator
// equations (Meeus, Astronomical Algorithms, low-precision solar position);
// error well under 0.1 deg for 1900-2100. No atmospheric refraction.
double SunElevationDeg(double unix_time_s, double lat_deg, double lon_deg);

// ----------------------------------------------------------------------------
// Magnetic, section II-B.

enum class WifiReason : uint8_t {
  kNoScan,   // unusable: no scan this session
  kStale,    // unusable: latest scan older than wifi_max_age_ns
  kStrong,   // indoor: >= wifi_indoor_strong_aps at >= wifi_strong_dbm
  kWeak,     // outdoor: the strongest below wifi_outdoor_max_dbm (or none)
  kBetween,  // unusable: neither, and no decisive scan within wifi_max_age_ns
  kHeld,     // the vote of the latest decisive scan: the scans since were in between
};
const char* WifiReasonName(WifiReason reason);

struct WifiInput {
  int access_points = 0;
  int strong_access_points = 0;  // at >= wifi_strong_dbm
  double strongest_dbm = -std::numeric_limits<double>::infinity();
  int64_t age_ns = 0;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(access_points, strong_access_points, strongest_dbm, age_ns);
  }
};
struct WifiCheck {
  Vote vote = Vote::kUnusable;
  WifiReason reason = WifiReason::kNoScan;
};
WifiCheck CheckWifi(const std::optional<WifiInput>& input, const DetectorOptions& options);

enum class MagReason : uint8_t {
  kOk,          // outdoor: variance below threshold, magnitude matches (or no reference)
  kFewSamples,  // unusable: < mag_min_samples samples in the window, or a bad variance
  kVariance,    // indoor: total variance >= mag_variance_outdoor_uT2 (II-B)
  kField,       // indoor: variance passes, but mean |B| is off the reference (beyond the paper)
};
const char* MagReasonName(MagReason reason);

struct MagCheck {
  Vote vote = Vote::kUnusable;
  MagReason reason = MagReason::kFewSamples;
};

struct MagInput {
  int n = 0;  // samples in the window
  double variance_uT2 = std::numeric_limits<double>::quiet_NaN();
  double mean_field_uT = std::numeric_limits<double>::quiet_NaN();  // mean |B| over the window
  // Expected magnitude here, uT; nullopt: unknown, the field criterion is skipped.
  std::optional<double> reference_field_uT;
};

// M for one window, criteria in this order: usable only with at least
// mag_min_samples samples and a finite, non-negative variance; indoor unless
// variance_uT2 < mag_variance_outdoor_uT2 (II-B); with a reference, indoor
// unless |mean_field_uT / reference - 1| <= mag_field_tolerance_fraction (a
// NaN mean fails). The reason names the first criterion that decided.
MagCheck CheckMag(const MagInput& input, const DetectorOptions& options);

// The paper's M alone (no field reference): CheckMag(...).vote.
Vote MagVote(double variance_uT2, int n, const DetectorOptions& options = {});

// Ring buffer of magnetometer samples for the windowed total variance and
// mean magnitude. Push is O(1) (amortised: the buffers grow, at most to the
// capacity, only while every sample they hold may still be asked for, see
// Forget); Compute is O(samples in range) with a two-pass (mean, then squared
// deviations) sum in double, which stays exact to rounding even for a 50 uT
// field varying by 0.01 uT. Values are stored as float (resolution ~4e-6 uT
// at 60 uT, far below sensor noise).
class MagWindow {
 public:
  struct Stats {
    int n = 0;
    // Sum of per-axis sample variances (divisor n - 1), uT^2; NaN if n < 2.
    double total_variance_uT2 = std::numeric_limits<double>::quiet_NaN();
    // Mean of the per-sample magnitudes, uT; NaN if n == 0.
    double mean_field_uT = std::numeric_limits<double>::quiet_NaN();
  };

  // capacity: the most samples kept, >= 2 (smaller values are raised to 2).
  explicit MagWindow(int capacity);

  // Precondition: t_ns not earlier than the previous Push (the detector
  // enforces it). When capacity samples are kept, the oldest is overwritten.
  // The variance uses mag_uT; the mean magnitude uses field_uT (default
  // |mag_uT|), so a caller can give the hard-iron-corrected magnitude of an
  // uncalibrated sample while the variance stays free of bias re-estimation
  // steps.
  void Push(int64_t t_ns, const Eigen::Vector3d& mag_uT);
  void Push(int64_t t_ns, const Eigen::Vector3d& mag_uT, double field_uT);
  // Over the stored samples with from_ns < t <= to_ns.
  Stats Compute(int64_t from_ns, int64_t to_ns) const;
  // The caller's promise that no later Compute has a from_ns before
  // through_ns: samples at or before it are overwritten before the buffers
  // grow. Compute answers as if the buffers held capacity() samples from the
  // start, in the slots it needs: through the navigator, the simulated
  // phone's 50 Hz magnetometer (calibrated and raw at the same instants)
  // grew it to 204 of the 401 (BM_SessionEngineMemory).
  void Forget(int64_t through_ns) { forget_ns_ = std::max(forget_ns_, through_ns); }

  int capacity() const { return capacity_; }
  int size() const { return size_; }
  // Samples the buffers have room for now (<= capacity()); they grow by an
  // eighth (at least 16) when full of samples still promised.
  int slots() const { return static_cast<int>(t_ns_.size()); }
  void Clear();

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("detect.MagWindow");
    const int capacity = capacity_;
    ar(capacity_, head_, size_, forget_ns_, t_ns_, xyz_uT_, field_uT_);
    // The capacity comes from the options at construction.
    const size_t n = t_ns_.size();
    ar.Check(capacity_ == capacity && n <= static_cast<size_t>(capacity_) &&
                 xyz_uT_.size() == 3 * n && field_uT_.size() == n && head_ >= 0 &&
                 (n == 0 ? head_ == 0 : head_ < static_cast<int>(n)) && size_ >= 0 &&
                 size_ <= static_cast<int>(n),
             "MagWindow ring");
  }

 private:
  // Moves the samples kept into buffers of `slots` (> size_) samples.
  void Grow(int slots);

  int capacity_;
  int head_ = 0;  // next slot to write; when full, the oldest sample
  int size_ = 0;
  int64_t forget_ns_ = std::numeric_limits<int64_t>::min();
  std::vector<int64_t> t_ns_;
  std::vector<float> xyz_uT_;    // 3 per sample
  std::vector<float> field_uT_;  // 1 per sample
};

// ----------------------------------------------------------------------------
// GNSS, section II-C.

enum class GnssReason : uint8_t {
  kOk,           // criteria (1)-(3) met: G = outdoor
  kNeverSeen,    // no GNSS message this session: G unusable
  kExpired,      // silent longer than gnss_availability_timeout_ns: unusable
  kStale,        // latest message older than gnss_fix_timeout_ns: indoor
  kNoFix,        // (1) fix not valid, or coordinates not finite / out of range
  kHdop,         // (2) HDOP not < gnss_max_hdop
  kAccuracy,     // (2) no HDOP and accuracy_m > gnss_max_accuracy_m
  kNoPrecision,  // (2) neither HDOP nor accuracy given
  kSatellites,   // (2) satellites used (or visible) < gnss_min_satellites
  kJump,         // (3) jump from the last accepted fix beyond walking reach
};
const char* GnssReasonName(GnssReason reason);

struct GnssCheck {
  Vote vote = Vote::kUnusable;
  GnssReason reason = GnssReason::kNeverSeen;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(vote, reason);
  }
};

// Criteria (1)-(3) for one fix; never returns kUnusable. last_accepted is the
// latest earlier fix that passed this check (nullptr: none, criterion (3) is
// then met). HDOP is used when present, the accuracy radius only without it.
GnssCheck CheckGnssFix(const GnssFix& fix, const GnssFix* last_accepted,
                       const DetectorOptions& options);

// ----------------------------------------------------------------------------
// Hysteresis, beyond the paper.

// Debounces the raw decision (see DetectorOptions::hysteresis_*). A
// raw kUnknown keeps the current mode and breaks any pending streak.
class ModeHysteresis {
 public:
  ModeHysteresis(double hold_outdoor_s, double hold_indoor_s, int64_t window_ns);

  // Feed the raw decision of the evaluation at t_ns (non-decreasing); returns
  // the reported mode.
  Mode Update(int64_t t_ns, Mode raw);
  Mode mode() const { return mode_; }
  // The mode is known from outside (an indoor fix): it holds from now until
  // a differing raw decision has lasted its hold.
  void Set(Mode mode);

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("detect.ModeHysteresis");
    ar(hold_outdoor_ns_, hold_indoor_ns_, window_ns_, mode_, pending_, pending_since_ns_);
  }

 private:
  int64_t hold_outdoor_ns_;
  int64_t hold_indoor_ns_;
  int64_t window_ns_;
  Mode mode_ = Mode::kUnknown;
  Mode pending_ = Mode::kUnknown;  // raw decision differing from mode_
  int64_t pending_since_ns_ = 0;   // first evaluation of the pending streak
};

// ----------------------------------------------------------------------------
// The streaming detector.

// The result of one evaluation: the three votes, the evidence behind them,
// the raw decision (Table I, or G alone under Fusion::kGnssOnly) and the
// debounced mode.
struct Decision {
  int64_t t_ns = 0;
  Vote gnss = Vote::kUnusable;
  Vote light = Vote::kUnusable;
  Vote mag = Vote::kUnusable;
  // The same as IsUsable(vote), spelled out for readers of the evidence.
  bool gnss_usable = false;
  bool light_usable = false;
  bool mag_usable = false;
  GnssReason gnss_reason = GnssReason::kNeverSeen;
  LightReason light_reason = LightReason::kNoReading;
  MagReason mag_reason = MagReason::kFewSamples;
  double mag_variance_uT2 = std::numeric_limits<double>::quiet_NaN();  // NaN if < 2 samples
  int mag_samples = 0;                                                 // in the window
  double mag_field_uT = std::numeric_limits<double>::quiet_NaN();      // mean |B|; NaN if no sample
  double mag_reference_uT = std::numeric_limits<double>::quiet_NaN();  // NaN if unknown
  double lux = std::numeric_limits<double>::quiet_NaN();  // latest reading; NaN if none
  double sun_elevation_deg = std::numeric_limits<double>::quiet_NaN();  // NaN if unknown
  // The Wi-Fi vote and the latest scan's figures (0 / -inf without a scan).
  Vote wifi = Vote::kUnusable;
  WifiReason wifi_reason = WifiReason::kNoScan;
  int wifi_access_points = 0;
  int wifi_strong_access_points = 0;
  // The place vote (SetPlace): indoor deep inside a floor plan's footprint.
  Vote place = Vote::kUnusable;
  double place_depth_m = std::numeric_limits<double>::quiet_NaN();  // NaN: not on a plan
  Mode raw = Mode::kUnknown;   // Fuse(options.fusion, ...) this second
  Mode mode = Mode::kUnknown;  // after hysteresis
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(t_ns, gnss, light, mag, gnss_usable, light_usable, mag_usable, gnss_reason, light_reason,
       mag_reason, mag_variance_uT2, mag_samples, mag_field_uT, mag_reference_uT, lux,
       sun_elevation_deg, wifi, wifi_reason, wifi_access_points, wifi_strong_access_points, place,
       place_depth_m, raw, mode);
  }
};

struct DetectorStats {
  int64_t out_of_order = 0;  // samples (per stream) or evaluations going back in time
  int64_t invalid = 0;       // samples with non-finite or negative values
  int64_t evaluations = 0;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(out_of_order, invalid, evaluations);
  }
};

// Streaming indoor/outdoor detector for one session. Samples of each stream
// arrive in time order (equal times are fine); a sample earlier than the
// previous one of its stream is dropped and counted, as is a non-finite one.
// Memory is bounded: the latest light, proximity and GNSS message, and a
// magnetometer ring buffer of at most the capacity the options give, grown
// to the samples a window needs (MagWindow::Forget). AddMag is O(1), and
// allocation-free once the buffer has grown. Call Evaluate once per window_ns, after adding the
// samples up to t_ns; the latest light/proximity/GNSS values count even if stamped after t_ns (age
// 0), while the magnetic window is exactly (t_ns - window_ns, t_ns].
class EnvironmentDetector {
 public:
  // Precondition: options.Validate().ok(). Invalid options do not crash, but
  // the decisions are then unspecified; use Create() to check.
  explicit EnvironmentDetector(DetectorOptions options = {});
  static StatusOr<EnvironmentDetector> Create(DetectorOptions options);

  void AddLight(const LightSample& sample);
  void AddProximity(const ProximitySample& sample);
  // The variance uses mag_uT as is (calibrated or not): a constant hard-iron
  // offset does not change it, and bias_uT is left out because Android's
  // re-estimates would add steps to it. The magnitude for the field criterion
  // is |mag_uT - bias_uT| when the (uncalibrated) sample carries a bias, else
  // |mag_uT|: the field criterion needs calibrated data, so leave the
  // reference unset for a phone that gives raw samples without a bias.
  void AddMag(const MagSample& sample);
  // A fix with valid == false is a no-fix report: it makes GNSS available
  // and votes indoor.
  void AddGnss(const GnssFix& fix);
  // A Wi-Fi scan: only its counts are kept (no identifiers).
  void AddWifi(const WifiScan& scan);

  // Optional, for the daylight rule: the session clock reads t_ns at UTC
  // unix_time_s. The latest call wins.
  void SetUtc(int64_t t_ns, double unix_time_s);
  // Optional position for the daylight rule before (or without) a valid GNSS
  // fix; a later valid fix replaces it.
  void SetPosition(double lat_deg, double lon_deg);

  // Optional, for the field criterion of M (DetectorOptions::
  // mag_field_tolerance_fraction): the geomagnetic field magnitude expected
  // here, uT, e.g. geo::WorldMagneticModel's total_uT at the session position
  // or a magnitude calibrated outdoors. Until one is set the criterion is
  // skipped. A value outside [10, 200] uT (the Earth's field is 22-67 uT; a
  // value outside is a unit mistake: nT, gauss) or non-finite is dropped and
  // counted invalid; the latest valid call wins.
  void SetReferenceFieldMagnitude(double total_uT);
  // Convenience: the reference from geo::WorldMagneticModel(lat_deg, lon_deg,
  // alt_m above the ellipsoid, decimal_year), whose date clamping applies (see
  // geo::DecimalYearFromUnixTime). Only the reference: the daylight rule's
  // position is SetPosition's. Invalid input (non-finite, |lat_deg| > 90) is
  // dropped and counted.
  void SetPositionForFieldModel(double lat_deg, double lon_deg, double alt_m, double decimal_year);
  // Back to no reference: the field criterion is skipped again.
  void ClearReferenceFieldMagnitude();
  // The current reference, uT; nullopt if none.
  std::optional<double> reference_field_uT() const;

  // The place vote for the next evaluations (Fuse with P): the caller's, who
  // knows where the walker is on which floor plan; depth_m is reported.
  void SetPlace(Vote place, double depth_m);

  // The reported mode is known from outside (a fix inside a building): it is
  // `mode` from the next evaluation on, until the evidence has argued for
  // another mode for that mode's hysteresis hold.
  void SetMode(Mode mode) { hysteresis_.Set(mode); }

  // Evaluates all detectors at t_ns. An evaluation earlier than the previous
  // one is counted as out of order and returns the previous Decision.
  Decision Evaluate(int64_t t_ns);

  Mode mode() const { return hysteresis_.mode(); }
  const DetectorOptions& options() const { return options_; }
  const DetectorStats& stats() const { return stats_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("detect.EnvironmentDetector");
    ar(stats_, has_light_, light_t_ns_, lux_, has_proximity_, proximity_t_ns_, proximity_cm_,
       mag_window_, has_mag_, mag_t_ns_, reference_field_uT_, has_gnss_, gnss_t_ns_, gnss_check_,
       has_accepted_fix_, accepted_fix_, has_utc_, utc_minus_session_s_, has_position_, lat_deg_,
       lon_deg_, has_wifi_, wifi_t_ns_, wifi_, wifi_decisive_, wifi_decisive_t_ns_, place_,
       place_depth_m_, hysteresis_, has_evaluated_, last_decision_);
  }

 private:
  GnssCheck GnssAt(int64_t t_ns) const;

  DetectorOptions options_;
  DetectorStats stats_;

  // Light and proximity: latest values only.
  bool has_light_ = false;
  int64_t light_t_ns_ = 0;
  double lux_ = 0.0;
  bool has_proximity_ = false;
  int64_t proximity_t_ns_ = 0;
  double proximity_cm_ = 0.0;

  // Magnetometer and the field criterion's reference.
  MagWindow mag_window_;
  bool has_mag_ = false;
  int64_t mag_t_ns_ = 0;
  std::optional<double> reference_field_uT_;

  // GNSS: the latest message, its verdict, and the last accepted fix.
  bool has_gnss_ = false;
  int64_t gnss_t_ns_ = 0;
  GnssCheck gnss_check_;
  bool has_accepted_fix_ = false;
  GnssFix accepted_fix_;

  // Daylight rule.
  bool has_utc_ = false;
  double utc_minus_session_s_ = 0.0;  // unix_time_s - t_ns * 1e-9
  bool has_position_ = false;
  double lat_deg_ = 0.0;
  double lon_deg_ = 0.0;

  bool has_wifi_ = false;
  int64_t wifi_t_ns_ = 0;
  WifiInput wifi_;
  // The latest decisive scan's vote (kUnusable before the first) and time.
  Vote wifi_decisive_ = Vote::kUnusable;
  int64_t wifi_decisive_t_ns_ = 0;
  Vote place_ = Vote::kUnusable;
  double place_depth_m_ = std::numeric_limits<double>::quiet_NaN();

  ModeHysteresis hysteresis_;
  bool has_evaluated_ = false;
  Decision last_decision_;
};

}  // namespace seamnav::core::detect
