#include "core/detect/detectors.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <sstream>
#include <string>
#include <utility>

#include "core/geo/wgs84.h"
#include "core/geo/wmm.h"
#include "core/numeric.h"

namespace seamnav::core::detect {
namespace {

constexpr int kMaxMagCapacity = 1 << 16;
constexpr int kDefaultMagCapacity = 401;
constexpr double kMaxHysteresisS = 600.0;
// Plausible reference magnitudes: the Earth's field is 22-67 uT, so anything
// outside this is a unit mistake (nT, gauss, tesla), not a location.
constexpr double kMinReferenceFieldUt = 10.0;
constexpr double kMaxReferenceFieldUt = 200.0;

// Saturating int64 arithmetic: timestamps come from the outside world and an
// overflow would be undefined behaviour.
int64_t SatSub(int64_t a, int64_t b) {
  int64_t r;
  if (__builtin_sub_overflow(a, b, &r)) {
    return b < 0 ? std::numeric_limits<int64_t>::max() : std::numeric_limits<int64_t>::min();
  }
  return r;
}

int64_t SatAdd(int64_t a, int64_t b) {
  int64_t r;
  if (__builtin_add_overflow(a, b, &r)) {
    return b > 0 ? std::numeric_limits<int64_t>::max() : std::numeric_limits<int64_t>::min();
  }
  return r;
}

// Option spans: 0 for what Validate() refuses, so the detectors never
// overflow whatever they are given.
int64_t SpanNs(double s) {
  if (!std::isfinite(s) || s <= 0.0) return 0;
  return SecondsToNs(std::min(s, 1e9));
}

// ceil(window_s * rate) + 1, guarded against options that failed Validate().
int MagCapacity(const DetectorOptions& o) {
  const double window_s = static_cast<double>(o.window_ns) * 1e-9;
  const double n = std::ceil(window_s * o.mag_max_rate_hz) + 1.0;
  if (!std::isfinite(n) || n < 2.0) return kDefaultMagCapacity;
  return static_cast<int>(std::min(n, static_cast<double>(kMaxMagCapacity)));
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// double -> float without the undefined behaviour of an out-of-range finite
// value (a wild but finite sample saturates instead).
float ToFloat(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  return static_cast<float>(std::clamp(v, -kMax, kMax));
}

Status Bad(const char* field, const std::string& limit, const std::string& got) {
  return InvalidArgument(std::string("DetectorOptions.") + field + " must be " + limit + ", got " +
                         got);
}

}  // namespace

const char* ModeName(Mode mode) {
  switch (mode) {
    case Mode::kUnknown:
      return "unknown";
    case Mode::kIndoor:
      return "indoor";
    case Mode::kOutdoor:
      return "outdoor";
  }
  return "unknown";
}

const char* VoteName(Vote vote) {
  switch (vote) {
    case Vote::kUnusable:
      return "unusable";
    case Vote::kIndoor:
      return "indoor";
    case Vote::kOutdoor:
      return "outdoor";
  }
  return "unusable";
}

const char* FusionName(Fusion fusion) {
  switch (fusion) {
    case Fusion::kComprehensive:
      return "comprehensive";
    case Fusion::kGnssOnly:
      return "gnss_only";
  }
  return "unknown";
}

const char* MagReasonName(MagReason reason) {
  switch (reason) {
    case MagReason::kOk:
      return "ok";
    case MagReason::kFewSamples:
      return "few_samples";
    case MagReason::kVariance:
      return "variance";
    case MagReason::kField:
      return "field";
  }
  return "unknown";
}

const char* LightReasonName(LightReason reason) {
  switch (reason) {
    case LightReason::kOk:
      return "ok";
    case LightReason::kNoReading:
      return "no_reading";
    case LightReason::kStale:
      return "stale";
    case LightReason::kCovered:
      return "covered";
    case LightReason::kTooDark:
      return "too_dark";
    case LightReason::kLowSun:
      return "low_sun";
  }
  return "unknown";
}

const char* GnssReasonName(GnssReason reason) {
  switch (reason) {
    case GnssReason::kOk:
      return "ok";
    case GnssReason::kNeverSeen:
      return "never_seen";
    case GnssReason::kExpired:
      return "expired";
    case GnssReason::kStale:
      return "stale";
    case GnssReason::kNoFix:
      return "no_fix";
    case GnssReason::kHdop:
      return "hdop";
    case GnssReason::kAccuracy:
      return "accuracy";
    case GnssReason::kNoPrecision:
      return "no_precision";
    case GnssReason::kSatellites:
      return "satellites";
    case GnssReason::kJump:
      return "jump";
  }
  return "unknown";
}

Status DetectorOptions::Validate() const {
  constexpr int64_t kMaxWindowNs = 60 * kNsPerSecond;
  if (fusion != Fusion::kComprehensive && fusion != Fusion::kGnssOnly) {
    return Bad("fusion", "Fusion::kComprehensive or Fusion::kGnssOnly",
               std::to_string(static_cast<int>(fusion)));
  }
  if (window_ns <= 0 || window_ns > kMaxWindowNs) {
    return Bad("window_ns", "in (0, 60e9]", std::to_string(window_ns));
  }
  if (!std::isfinite(light_outdoor_lux) || light_outdoor_lux <= 0.0) {
    return Bad("light_outdoor_lux", "finite and > 0", FormatNumber(light_outdoor_lux));
  }
  if (!std::isfinite(proximity_far_cm) || proximity_far_cm < 0.0) {
    return Bad("proximity_far_cm", "finite and >= 0", FormatNumber(proximity_far_cm));
  }
  if (!std::isfinite(light_min_uncovered_lux) || light_min_uncovered_lux < 0.0 ||
      light_min_uncovered_lux >= light_outdoor_lux) {
    return Bad("light_min_uncovered_lux", "finite, >= 0 and < light_outdoor_lux",
               FormatNumber(light_min_uncovered_lux));
  }
  if (light_max_age_ns <= 0) {
    return Bad("light_max_age_ns", "> 0", std::to_string(light_max_age_ns));
  }
  if (!std::isfinite(wifi_strong_dbm) || wifi_strong_dbm < -150.0 || wifi_strong_dbm > 20.0) {
    return Bad("wifi_strong_dbm", "in [-150, 20]", FormatNumber(wifi_strong_dbm));
  }
  if (wifi_indoor_strong_aps < 1) {
    return Bad("wifi_indoor_strong_aps", ">= 1", std::to_string(wifi_indoor_strong_aps));
  }
  if (!std::isfinite(wifi_outdoor_max_dbm) || wifi_outdoor_max_dbm > wifi_strong_dbm) {
    return Bad("wifi_outdoor_max_dbm", "finite and <= wifi_strong_dbm",
               FormatNumber(wifi_outdoor_max_dbm));
  }
  if (wifi_max_age_ns <= 0) {
    return Bad("wifi_max_age_ns", "> 0", std::to_string(wifi_max_age_ns));
  }
  if (!std::isfinite(light_min_sun_elevation_deg) || light_min_sun_elevation_deg < -90.0 ||
      light_min_sun_elevation_deg > 90.0) {
    return Bad("light_min_sun_elevation_deg", "in [-90, 90]",
               FormatNumber(light_min_sun_elevation_deg));
  }
  if (!std::isfinite(mag_variance_outdoor_uT2) || mag_variance_outdoor_uT2 <= 0.0) {
    return Bad("mag_variance_outdoor_uT2", "finite and > 0",
               FormatNumber(mag_variance_outdoor_uT2));
  }
  if (!std::isfinite(mag_max_rate_hz) || mag_max_rate_hz <= 0.0) {
    return Bad("mag_max_rate_hz", "finite and > 0", FormatNumber(mag_max_rate_hz));
  }
  const double capacity = std::ceil(static_cast<double>(window_ns) * 1e-9 * mag_max_rate_hz) + 1.0;
  if (capacity > kMaxMagCapacity) {
    return Bad("mag_max_rate_hz",
               "such that window_ns * rate <= " + std::to_string(kMaxMagCapacity - 1) + " samples",
               FormatNumber(mag_max_rate_hz));
  }
  if (mag_min_samples < 2 || mag_min_samples > capacity) {
    return Bad("mag_min_samples",
               "in [2, " + FormatNumber(capacity) + "] (the window's ring-buffer capacity)",
               std::to_string(mag_min_samples));
  }
  if (!std::isfinite(mag_field_tolerance_fraction) || mag_field_tolerance_fraction <= 0.0 ||
      mag_field_tolerance_fraction > 1.0) {
    return Bad("mag_field_tolerance_fraction", "in (0, 1]",
               FormatNumber(mag_field_tolerance_fraction));
  }
  if (!std::isfinite(gnss_max_hdop) || gnss_max_hdop <= 0.0) {
    return Bad("gnss_max_hdop", "finite and > 0", FormatNumber(gnss_max_hdop));
  }
  if (!std::isfinite(gnss_max_accuracy_m) || gnss_max_accuracy_m <= 0.0) {
    return Bad("gnss_max_accuracy_m", "finite and > 0", FormatNumber(gnss_max_accuracy_m));
  }
  if (gnss_min_satellites < 0 || gnss_min_satellites > 128) {
    return Bad("gnss_min_satellites", "in [0, 128]", std::to_string(gnss_min_satellites));
  }
  if (!std::isfinite(gnss_max_speed_mps) || gnss_max_speed_mps <= 0.0) {
    return Bad("gnss_max_speed_mps", "finite and > 0", FormatNumber(gnss_max_speed_mps));
  }
  if (gnss_fix_timeout_ns <= 0) {
    return Bad("gnss_fix_timeout_ns", "> 0", std::to_string(gnss_fix_timeout_ns));
  }
  if (gnss_availability_timeout_ns != 0 && gnss_availability_timeout_ns < gnss_fix_timeout_ns) {
    return Bad("gnss_availability_timeout_ns", "0 (never) or >= gnss_fix_timeout_ns",
               std::to_string(gnss_availability_timeout_ns));
  }
  if (!std::isfinite(hysteresis_outdoor_s) || hysteresis_outdoor_s < 0.0 ||
      hysteresis_outdoor_s > kMaxHysteresisS) {
    return Bad("hysteresis_outdoor_s", "in [0, 600]", FormatNumber(hysteresis_outdoor_s));
  }
  if (!std::isfinite(hysteresis_indoor_s) || hysteresis_indoor_s < 0.0 ||
      hysteresis_indoor_s > kMaxHysteresisS) {
    return Bad("hysteresis_indoor_s", "in [0, 600]", FormatNumber(hysteresis_indoor_s));
  }
  return Status::Ok();
}

// Every row of Table I is "outdoor iff every usable vote is outdoor": the table
// only enumerates which of G and L are usable, with M always present. Folding
// the usable votes with AND therefore reproduces all eight rows and extends
// them naturally to a missing magnetometer.
namespace {

// Outdoor iff every usable vote is outdoor; kUnknown if none is usable.
Mode AndOfUsable(std::initializer_list<Vote> votes) {
  bool any_usable = false;
  bool all_outdoor = true;
  for (Vote v : votes) {
    if (!IsUsable(v)) continue;
    any_usable = true;
    all_outdoor = all_outdoor && v == Vote::kOutdoor;
  }
  if (!any_usable) return Mode::kUnknown;
  return all_outdoor ? Mode::kOutdoor : Mode::kIndoor;
}

}  // namespace

Mode FuseTableI(Vote g, Vote l, Vote m) { return AndOfUsable({g, l, m}); }

Mode Fuse(Fusion fusion, Vote g, Vote l, Vote m) {
  if (fusion == Fusion::kGnssOnly) {
    if (!IsUsable(g)) return Mode::kUnknown;
    return g == Vote::kOutdoor ? Mode::kOutdoor : Mode::kIndoor;
  }
  return FuseTableI(g, l, m);
}

Mode Fuse(Fusion fusion, Vote g, Vote l, Vote m, Vote w, Vote p) {
  if (fusion != Fusion::kComprehensive || IsUsable(g) || IsUsable(l)) return Fuse(fusion, g, l, m);
  // Rows 7-8, widened: the AND of whichever of M, W and P are usable.
  return AndOfUsable({m, w, p});
}

const char* WifiReasonName(WifiReason reason) {
  switch (reason) {
    case WifiReason::kNoScan:
      return "no_scan";
    case WifiReason::kStale:
      return "stale";
    case WifiReason::kStrong:
      return "strong";
    case WifiReason::kWeak:
      return "weak";
    case WifiReason::kBetween:
      return "between";
    case WifiReason::kHeld:
      return "held";
  }
  return "unknown";
}

WifiCheck CheckWifi(const std::optional<WifiInput>& input, const DetectorOptions& options) {
  if (!input) return {Vote::kUnusable, WifiReason::kNoScan};
  if (input->age_ns > options.wifi_max_age_ns) return {Vote::kUnusable, WifiReason::kStale};
  if (input->strong_access_points >= options.wifi_indoor_strong_aps) {
    return {Vote::kIndoor, WifiReason::kStrong};
  }
  if (!(input->strongest_dbm >= options.wifi_outdoor_max_dbm)) {
    return {Vote::kOutdoor, WifiReason::kWeak};
  }
  return {Vote::kUnusable, WifiReason::kBetween};
}

LightCheck CheckLight(const LightInput& input, const DetectorOptions& options) {
  if (!input.lux.has_value() || !std::isfinite(*input.lux)) {
    return {Vote::kUnusable, LightReason::kNoReading};
  }
  if (input.age_ns > options.light_max_age_ns) return {Vote::kUnusable, LightReason::kStale};
  const double lux = *input.lux;
  if (input.proximity_cm.has_value()) {
    // The paper: "if the output of distance sensor is greater than 0, the light
    // sensor is available". A NaN distance fails the comparison: covered.
    if (!(*input.proximity_cm > options.proximity_far_cm)) {
      return {Vote::kUnusable, LightReason::kCovered};
    }
  } else if (!(lux >= options.light_min_uncovered_lux)) {
    return {Vote::kUnusable, LightReason::kTooDark};
  }
  if (options.light_daylight_rule && input.sun_elevation_deg.has_value() &&
      *input.sun_elevation_deg < options.light_min_sun_elevation_deg) {
    return {Vote::kUnusable, LightReason::kLowSun};
  }
  return {lux > options.light_outdoor_lux ? Vote::kOutdoor : Vote::kIndoor, LightReason::kOk};
}

Vote LightVote(double lux, std::optional<double> proximity_cm, const DetectorOptions& options) {
  LightInput input;
  input.lux = lux;
  input.proximity_cm = proximity_cm;
  return CheckLight(input, options).vote;
}

MagCheck CheckMag(const MagInput& input, const DetectorOptions& options) {
  const int n = input.n;
  const double variance = input.variance_uT2;
  if (n < options.mag_min_samples || n < 2 || !std::isfinite(variance) || variance < 0.0) {
    return {Vote::kUnusable, MagReason::kFewSamples};
  }
  if (!(variance < options.mag_variance_outdoor_uT2)) return {Vote::kIndoor, MagReason::kVariance};
  if (input.reference_field_uT.has_value()) {
    const double deviation = input.mean_field_uT / *input.reference_field_uT - 1.0;
    if (!(std::abs(deviation) <= options.mag_field_tolerance_fraction)) {
      return {Vote::kIndoor, MagReason::kField};
    }
  }
  return {Vote::kOutdoor, MagReason::kOk};
}

Vote MagVote(double variance_uT2, int n, const DetectorOptions& options) {
  MagInput input;
  input.n = n;
  input.variance_uT2 = variance_uT2;
  return CheckMag(input, options).vote;
}

MagWindow::MagWindow(int capacity) : capacity_(std::max(capacity, 2)) {}

void MagWindow::Push(int64_t t_ns, const Eigen::Vector3d& mag_uT) {
  Push(t_ns, mag_uT, mag_uT.norm());
}

void MagWindow::Grow(int slots) {
  const int old_slots = this->slots();
  std::vector<int64_t> t(static_cast<size_t>(slots));
  std::vector<float> xyz(3 * static_cast<size_t>(slots));
  std::vector<float> field(static_cast<size_t>(slots));
  for (int k = 0; k < size_; ++k) {  // oldest first
    int i = head_ - size_ + k;
    if (i < 0) i += old_slots;
    const auto from = static_cast<size_t>(i), to = static_cast<size_t>(k);
    t[to] = t_ns_[from];
    std::copy_n(&xyz_uT_[3 * from], 3, &xyz[3 * to]);
    field[to] = field_uT_[from];
  }
  t_ns_ = std::move(t);
  xyz_uT_ = std::move(xyz);
  field_uT_ = std::move(field);
  head_ = size_;
}

void MagWindow::Push(int64_t t_ns, const Eigen::Vector3d& mag_uT, double field_uT) {
  // Full: the oldest sample goes when no Compute can ask for it any more, or
  // when capacity_ are kept; else the buffers grow.
  if (size_ == slots() && slots() < capacity_ &&
      (size_ == 0 || t_ns_[static_cast<size_t>(head_)] > forget_ns_)) {
    Grow(std::min(capacity_, slots() + std::max(16, slots() / 8)));
  }
  const auto slot = static_cast<size_t>(head_);
  t_ns_[slot] = t_ns;
  float* p = &xyz_uT_[3 * slot];
  p[0] = ToFloat(mag_uT.x());
  p[1] = ToFloat(mag_uT.y());
  p[2] = ToFloat(mag_uT.z());
  field_uT_[slot] = ToFloat(field_uT);
  head_ = head_ + 1 == slots() ? 0 : head_ + 1;
  if (size_ < slots()) ++size_;
}

void MagWindow::Clear() {
  head_ = 0;
  size_ = 0;
  forget_ns_ = std::numeric_limits<int64_t>::min();
}

MagWindow::Stats MagWindow::Compute(int64_t from_ns, int64_t to_ns) const {
  // Samples are time-ordered, so the ones in (from, to] are one contiguous run
  // in ring order: skip the newest ones after `to`, then count back to `from`.
  auto slot = [this](int k) {  // k-th newest sample, k = 0 is the newest
    int i = head_ - 1 - k;
    return i < 0 ? i + slots() : i;
  };
  int k = 0;
  while (k < size_ && t_ns_[static_cast<size_t>(slot(k))] > to_ns) ++k;
  const int newest = k;
  while (k < size_ && t_ns_[static_cast<size_t>(slot(k))] > from_ns) ++k;
  Stats stats;
  stats.n = k - newest;
  if (stats.n < 1) return stats;

  double field_sum = 0.0;
  for (int j = newest; j < k; ++j) field_sum += field_uT_[static_cast<size_t>(slot(j))];
  stats.mean_field_uT = field_sum / stats.n;
  if (stats.n < 2) return stats;

  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int j = newest; j < k; ++j) {
    const float* p = &xyz_uT_[3 * static_cast<size_t>(slot(j))];
    sum += Eigen::Vector3d(p[0], p[1], p[2]);
  }
  const Eigen::Vector3d mean = sum / stats.n;
  double sq = 0.0;
  for (int j = newest; j < k; ++j) {
    const float* p = &xyz_uT_[3 * static_cast<size_t>(slot(j))];
    sq += (Eigen::Vector3d(p[0], p[1], p[2]) - mean).squaredNorm();
  }
  stats.total_variance_uT2 = sq / (stats.n - 1);
  return stats;
}

GnssCheck CheckGnssFix(const GnssFix& fix, const GnssFix* last_accepted,
                       const DetectorOptions& options) {
  // (1) The fix itself.
  if (!fix.valid || !std::isfinite(fix.lat_deg) || !std::isfinite(fix.lon_deg) ||
      std::abs(fix.lat_deg) > 90.0 || std::abs(fix.lon_deg) > 180.0) {
    return {Vote::kIndoor, GnssReason::kNoFix};
  }
  // (2) Precision: HDOP < 3 (strict, as the paper), else the accuracy radius.
  // Negative or NaN values fail the comparisons.
  if (fix.hdop.has_value()) {
    if (!(*fix.hdop >= 0.0 && *fix.hdop < options.gnss_max_hdop)) {
      return {Vote::kIndoor, GnssReason::kHdop};
    }
  } else if (fix.accuracy_m.has_value()) {
    if (!(*fix.accuracy_m >= 0.0 && *fix.accuracy_m <= options.gnss_max_accuracy_m)) {
      return {Vote::kIndoor, GnssReason::kAccuracy};
    }
  } else {
    return {Vote::kIndoor, GnssReason::kNoPrecision};
  }
  // (2) Satellites: used, else visible, else unchecked.
  const std::optional<int> satellites =
      fix.satellites_used.has_value() ? fix.satellites_used : fix.satellites_visible;
  if (satellites.has_value() && *satellites < options.gnss_min_satellites) {
    return {Vote::kIndoor, GnssReason::kSatellites};
  }
  // (3) Walking reach from the last accepted fix. Compared as a product so a
  // repeated fix (same time, same place) passes.
  if (last_accepted != nullptr) {
    const double dt_s = static_cast<double>(SatSub(fix.t_ns, last_accepted->t_ns)) * 1e-9;
    const double d_m = geo::HaversineDistanceM(last_accepted->lat_deg, last_accepted->lon_deg,
                                               fix.lat_deg, fix.lon_deg);
    if (!(d_m <= options.gnss_max_speed_mps * std::max(dt_s, 0.0))) {
      return {Vote::kIndoor, GnssReason::kJump};
    }
  }
  return {Vote::kOutdoor, GnssReason::kOk};
}

ModeHysteresis::ModeHysteresis(double hold_outdoor_s, double hold_indoor_s, int64_t window_ns)
    : hold_outdoor_ns_(SpanNs(hold_outdoor_s)),
      hold_indoor_ns_(SpanNs(hold_indoor_s)),
      window_ns_(std::max<int64_t>(window_ns, 0)) {}

Mode ModeHysteresis::Update(int64_t t_ns, Mode raw) {
  if (raw == Mode::kUnknown) {
    pending_ = Mode::kUnknown;
    return mode_;
  }
  if (mode_ == Mode::kUnknown) {  // the first decision sets the mode directly
    mode_ = raw;
    pending_ = Mode::kUnknown;
    return mode_;
  }
  if (raw == mode_) {
    pending_ = Mode::kUnknown;
    return mode_;
  }
  if (pending_ != raw) {
    pending_ = raw;
    pending_since_ns_ = t_ns;
  }
  // The streak's evidence spans from the start of its first window to t_ns;
  // half a window of slack makes "k windows" mean k evaluations despite jitter.
  const int64_t span_ns = SatAdd(SatSub(t_ns, pending_since_ns_), window_ns_);
  const int64_t hold_ns = raw == Mode::kOutdoor ? hold_outdoor_ns_ : hold_indoor_ns_;
  if (SatAdd(span_ns, window_ns_ / 2) > hold_ns) {
    mode_ = raw;
    pending_ = Mode::kUnknown;
  }
  return mode_;
}

void ModeHysteresis::Set(Mode mode) {
  mode_ = mode;
  pending_ = Mode::kUnknown;
}

EnvironmentDetector::EnvironmentDetector(DetectorOptions options)
    : options_(options),
      mag_window_(MagCapacity(options_)),
      hysteresis_(options_.hysteresis_outdoor_s, options_.hysteresis_indoor_s, options_.window_ns) {
}

StatusOr<EnvironmentDetector> EnvironmentDetector::Create(DetectorOptions options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return EnvironmentDetector(options);
}

void EnvironmentDetector::AddLight(const LightSample& sample) {
  if (!std::isfinite(sample.lux) || sample.lux < 0.0) {
    ++stats_.invalid;
    return;
  }
  if (has_light_ && sample.t_ns < light_t_ns_) {
    ++stats_.out_of_order;
    return;
  }
  has_light_ = true;
  light_t_ns_ = sample.t_ns;
  lux_ = sample.lux;
}

void EnvironmentDetector::AddProximity(const ProximitySample& sample) {
  if (!std::isfinite(sample.distance_cm) || sample.distance_cm < 0.0) {
    ++stats_.invalid;
    return;
  }
  if (has_proximity_ && sample.t_ns < proximity_t_ns_) {
    ++stats_.out_of_order;
    return;
  }
  has_proximity_ = true;
  proximity_t_ns_ = sample.t_ns;
  proximity_cm_ = sample.distance_cm;
}

void EnvironmentDetector::AddMag(const MagSample& sample) {
  if (!Finite(sample.mag_uT)) {
    ++stats_.invalid;
    return;
  }
  if (has_mag_ && sample.t_ns < mag_t_ns_) {
    ++stats_.out_of_order;
    return;
  }
  has_mag_ = true;
  mag_t_ns_ = sample.t_ns;
  // Android's uncalibrated samples: calibrated = raw - bias. A non-finite
  // bias is ignored rather than poisoning the window's mean magnitude.
  const bool has_bias = sample.bias_uT.has_value() && Finite(*sample.bias_uT);
  const double field_uT =
      has_bias ? (sample.mag_uT - *sample.bias_uT).norm() : sample.mag_uT.norm();
  mag_window_.Push(sample.t_ns, sample.mag_uT, field_uT);
}

void EnvironmentDetector::AddGnss(const GnssFix& fix) {
  if (has_gnss_ && fix.t_ns < gnss_t_ns_) {
    ++stats_.out_of_order;
    return;
  }
  has_gnss_ = true;
  gnss_t_ns_ = fix.t_ns;
  gnss_check_ = CheckGnssFix(fix, has_accepted_fix_ ? &accepted_fix_ : nullptr, options_);
  if (gnss_check_.vote == Vote::kOutdoor) {
    has_accepted_fix_ = true;
    accepted_fix_ = fix;
  }
  // Any fix with usable coordinates locates the sun well enough, even one that
  // failed the quality checks.
  if (gnss_check_.reason != GnssReason::kNoFix) {
    has_position_ = true;
    lat_deg_ = fix.lat_deg;
    lon_deg_ = fix.lon_deg;
  }
}

void EnvironmentDetector::SetUtc(int64_t t_ns, double unix_time_s) {
  if (!std::isfinite(unix_time_s)) {
    ++stats_.invalid;
    return;
  }
  has_utc_ = true;
  utc_minus_session_s_ = unix_time_s - static_cast<double>(t_ns) * 1e-9;
}

void EnvironmentDetector::SetPosition(double lat_deg, double lon_deg) {
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg) || std::abs(lat_deg) > 90.0 ||
      std::abs(lon_deg) > 180.0) {
    ++stats_.invalid;
    return;
  }
  has_position_ = true;
  lat_deg_ = lat_deg;
  lon_deg_ = lon_deg;
}

void EnvironmentDetector::SetReferenceFieldMagnitude(double total_uT) {
  if (!std::isfinite(total_uT) || total_uT < kMinReferenceFieldUt ||
      total_uT > kMaxReferenceFieldUt) {
    ++stats_.invalid;
    return;
  }
  reference_field_uT_ = total_uT;
}

void EnvironmentDetector::SetPositionForFieldModel(double lat_deg, double lon_deg, double alt_m,
                                                   double decimal_year) {
  // WorldMagneticModel answers NaN for bad input, which the setter counts.
  SetReferenceFieldMagnitude(
      geo::WorldMagneticModel(lat_deg, lon_deg, alt_m, decimal_year).total_uT);
}

void EnvironmentDetector::ClearReferenceFieldMagnitude() { reference_field_uT_.reset(); }

std::optional<double> EnvironmentDetector::reference_field_uT() const {
  return reference_field_uT_;
}

GnssCheck EnvironmentDetector::GnssAt(int64_t t_ns) const {
  if (!has_gnss_) return {Vote::kUnusable, GnssReason::kNeverSeen};
  const int64_t age_ns = std::max<int64_t>(SatSub(t_ns, gnss_t_ns_), 0);
  if (options_.gnss_availability_timeout_ns > 0 && age_ns > options_.gnss_availability_timeout_ns) {
    return {Vote::kUnusable, GnssReason::kExpired};
  }
  if (age_ns > options_.gnss_fix_timeout_ns) return {Vote::kIndoor, GnssReason::kStale};
  return gnss_check_;
}

void EnvironmentDetector::AddWifi(const WifiScan& scan) {
  if (has_wifi_ && scan.t_ns < wifi_t_ns_) {
    ++stats_.out_of_order;
    return;
  }
  WifiInput w;
  for (const WifiAccessPoint& ap : scan.access_points) {
    if (!std::isfinite(ap.rssi_dbm)) continue;
    ++w.access_points;
    w.strong_access_points += ap.rssi_dbm >= options_.wifi_strong_dbm;
    w.strongest_dbm = std::max(w.strongest_dbm, ap.rssi_dbm);
  }
  has_wifi_ = true;
  wifi_t_ns_ = scan.t_ns;
  wifi_ = w;
  const WifiCheck check = CheckWifi(w, options_);
  if (IsUsable(check.vote)) {
    wifi_decisive_ = check.vote;
    wifi_decisive_t_ns_ = scan.t_ns;
  }
}

void EnvironmentDetector::SetPlace(Vote place, double depth_m) {
  place_ = place == Vote::kOutdoor ? Vote::kUnusable : place;
  place_depth_m_ = depth_m;
}

Decision EnvironmentDetector::Evaluate(int64_t t_ns) {
  if (has_evaluated_ && t_ns < last_decision_.t_ns) {
    ++stats_.out_of_order;
    return last_decision_;
  }
  ++stats_.evaluations;
  Decision d;
  d.t_ns = t_ns;

  const GnssCheck g = GnssAt(t_ns);
  d.gnss = g.vote;
  d.gnss_reason = g.reason;

  if (has_utc_ && has_position_) {
    const double unix_s = utc_minus_session_s_ + static_cast<double>(t_ns) * 1e-9;
    d.sun_elevation_deg = SunElevationDeg(unix_s, lat_deg_, lon_deg_);
  }
  LightInput light;
  if (has_light_) {
    light.lux = lux_;
    light.age_ns = std::max<int64_t>(SatSub(t_ns, light_t_ns_), 0);
    d.lux = lux_;
  }
  if (has_proximity_) light.proximity_cm = proximity_cm_;
  if (std::isfinite(d.sun_elevation_deg)) light.sun_elevation_deg = d.sun_elevation_deg;
  const LightCheck l = CheckLight(light, options_);
  d.light = l.vote;
  d.light_reason = l.reason;

  const MagWindow::Stats m = mag_window_.Compute(SatSub(t_ns, options_.window_ns), t_ns);
  // Evaluations come in time order (see above): no later window starts earlier.
  mag_window_.Forget(SatSub(t_ns, options_.window_ns));
  d.mag_samples = m.n;
  d.mag_variance_uT2 = m.total_variance_uT2;
  d.mag_field_uT = m.mean_field_uT;
  if (reference_field_uT_.has_value()) d.mag_reference_uT = *reference_field_uT_;
  MagInput mag;
  mag.n = m.n;
  mag.variance_uT2 = m.total_variance_uT2;
  mag.mean_field_uT = m.mean_field_uT;
  mag.reference_field_uT = reference_field_uT_;
  const MagCheck mc = CheckMag(mag, options_);
  d.mag = mc.vote;
  d.mag_reason = mc.reason;

  d.gnss_usable = IsUsable(d.gnss);
  d.light_usable = IsUsable(d.light);
  d.mag_usable = IsUsable(d.mag);
  std::optional<WifiInput> wifi;
  if (has_wifi_) {
    wifi = wifi_;
    wifi->age_ns = std::max<int64_t>(SatSub(t_ns, wifi_t_ns_), 0);
    d.wifi_access_points = wifi_.access_points;
    d.wifi_strong_access_points = wifi_.strong_access_points;
  }
  WifiCheck wc = CheckWifi(wifi, options_);
  if (wc.reason == WifiReason::kBetween && IsUsable(wifi_decisive_) &&
      SatSub(t_ns, wifi_decisive_t_ns_) <= options_.wifi_max_age_ns) {
    wc = {wifi_decisive_, WifiReason::kHeld};
  }
  d.wifi = wc.vote;
  d.wifi_reason = wc.reason;
  d.place = place_;
  d.place_depth_m = place_depth_m_;
  d.raw = Fuse(options_.fusion, d.gnss, d.light, d.mag, d.wifi, d.place);
  d.mode = hysteresis_.Update(t_ns, d.raw);

  has_evaluated_ = true;
  last_decision_ = d;
  return d;
}

}  // namespace seamnav::core::detect
