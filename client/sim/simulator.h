// The phone-sensor simulator: a walker carries a smartphone along a Route on
// a Campus; the simulator emits the phone's sensor samples, time-ordered, and
// the ground truth beside them. It is how the paper's experiments (Zeng et
// al. 2018, Tables III and IV) are reproduced: the outdoor_loop route at the
// defaults below (50 Hz IMU and magnetometer, 1 Hz GNSS, phone held flat) is
// Table III's walk; the mixed route is Table IV's.
//
//   Simulator sim(DemoCampus(), MixedRoute(), SimOptions{}, /*seed=*/7);
//   if (!sim.status().ok()) ...;
//   sim.Run([](const Sample& s) { ... }, [](const GroundTruth& g) { ... });
//
// Streams. Samples carry core types (core/samples.h) with t_ns on the device
// clock (starting at SimOptions::start_t_ns) and units in the names; the body
// frame is Android's (x right, y up the screen, z out of the screen; at rest
// flat the accelerometer reads +g on z). Samples and truth records are
// delivered in non-decreasing t_ns; at equal times truth comes first, then
// samples in SampleKind order.
//
// Determinism. Everything is a function of (campus, route, options, seed):
// the same inputs give the same stream on every run and platform (see rng.h:
// std::mt19937_64 and our own uniform/normal transforms, never the standard
// library's distributions). Each sensor draws from its own sub-stream, so
// disabling or re-rating one sensor leaves the others' numbers unchanged, and
// the walk itself (step lengths, timing) depends only on the seed and the
// motion options. The campus's magnetic anomalies use campus_field_seed,
// not the seed: the building is the same building in every run.
//
// Noise models and defaults (these reproduce the paper's tables; change
// them only deliberately). "per sample" = stddev of independent Gaussian
// noise added to each sample, whatever the rate (phone sensors filter to
// their output rate). "turn-on" = drawn once per run from the device stream.
//
//   sensor         model                                          default
//   -------------  ---------------------------------------------  ----------------------------
//   timestamps     t_k = start + round(k / rate) + jitter,         jitter 0 (off); IMU 50 Hz
//                  jitter N(0, timestamp_jitter_s) clipped to
//                  +-0.4 period; values sampled at t_k itself
//   accelerometer  R^T (a_kin + g up) + b + n; a_kin = path         n 0.08 m/s^2 per sample;
//                  accel + gait (vertical 2.0 m/s^2 at the step     b turn-on N(0, 0.05) per axis;
//                  frequency + 2nd harmonic 0.3, lateral 0.5 at     g = normal gravity at the
//                  the stride frequency, forward +-10 % speed)      origin (9.7949 at 32.03 N)
//   gyroscope      omega_body + R^T omega_earth + b(t) + n          n 0.15 deg/s per sample;
//                  (true body rates incl. turns and sway: yaw       b turn-on, each axis +-U(0.5,
//                  1.5, roll 1.5, pitch 1.0 deg), b(t) random       1.0) deg/s; random walk
//                  walk                                             0.01 deg/s/sqrt(s)
//   magnetometer   raw = K R^T (B_wmm + d(p)) + H0 + n;             n 0.4 uT per axis; 50 Hz;
//                  d = campus anomaly field (magnetic_field.h);     H0 turn-on U(-50, 50) uT;
//                  calibrated (Android) = raw - H0_est;             K = I + S, S symmetric,
//                  uncalibrated carries bias_uT = H0_est;           diag U(-0.05, 0.05),
//                  H0_est = H0 + N(0, bias_estimate_error_uT)       off-diag U(-0.02, 0.02);
//                  (eq. 8: H_m = K H_t + H0)                        estimate error 0; WMM2025
//   light          lux = sky * f_day(zone) + artificial(zone),      5 Hz; sky 10000 lux,
//                  sky log-normal GM (15 %, tau 30 s), first-       noise 3 % + 1 lux;
//                  order sensor lag, mult. + additive noise;        lag 0.3 s; open 10000,
//                  in a pocket ~0.5 lux                             near bldg 2500-7000,
//                                                                   passage 280, indoor 250-400
//   proximity      far = 5 cm in the hand, near = 0 in a pocket;    on change (once at start)
//                  Android semantics: emitted on change
//   barometer      p = p0(t) (1 - 2.25577e-5 h_msl)^5.25588 + n;    10 Hz; n 0.03 hPa;
//                  p0 = 1013.25 + drift t + random walk             drift 0.3 hPa/h, rw
//                                                                   0.002 hPa/sqrt(s)
//   GNSS           see gnss.h: sky per zone, C/N0, DOP from         1 Hz; UERE 2 m (open HDOP
//                  geometry, GM errors base (UERE x DOP, tau 30     ~0.7 -> ~1.4 m rms); multipath
//                  s) + multipath (zone sigma and tau, default 15   0.3 open, 1.5 near bldg, 5
//                  s), no fix indoors, reacquisition 3 s after      passage (tau 60 s), 8
//                  >= 5 s out;                                      entrance halls;
//                  GnssFix + NMEA GGA/RMC/GSA/GSV                   latency 0
//
// Thread safety: a Simulator is immutable after construction; Run() is const
// and keeps its state local, so one instance may be run from several threads.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "client/sim/campus.h"
#include "client/sim/gnss.h"
#include "client/sim/magnetic_field.h"
#include "client/sim/route.h"
#include "client/sim/trajectory.h"
#include "core/geo/wgs84.h"
#include "core/geo/wmm.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::sim {

inline constexpr double kDegToRad = core::geo::kPi / 180.0;

struct AccelOptions {
  bool enabled = true;
  double noise_std_mps2 = 0.08;
  double bias_std_mps2 = 0.05;               // turn-on bias, per axis
  std::optional<Eigen::Vector3d> bias_mps2;  // fixed bias instead of a drawn one
  // Gravity magnitude; default the normal gravity (Somigliana) at the origin.
  std::optional<double> gravity_mps2;
};

struct GyroOptions {
  bool enabled = true;
  double noise_std_radps = 0.15 * kDegToRad;
  // Turn-on bias: each axis a random sign times U(bias_min, bias_max).
  double bias_min_radps = 0.5 * kDegToRad;
  double bias_max_radps = 1.0 * kDegToRad;
  std::optional<Eigen::Vector3d> bias_radps;  // fixed turn-on bias instead
  double bias_random_walk_radps_per_sqrt_s = 0.01 * kDegToRad;
  bool earth_rate = true;  // add the Earth's rotation (7.29e-5 rad/s)
};

enum class MagOutput : uint8_t {
  kUncalibrated,  // SampleKind::kMagUncalibrated only
  kCalibrated,    // SampleKind::kMagCalibrated only
  kBoth,          // both, at the same instants (default)
};

struct MagOptions {
  bool enabled = true;
  double rate_hz = 50.0;
  double noise_std_uT = 0.4;
  double hard_iron_max_uT = 50.0;               // H0 per axis ~ U(-max, max)
  std::optional<Eigen::Vector3d> hard_iron_uT;  // fixed H0 instead
  double soft_iron_scale_max = 0.05;            // K diagonal 1 + U(-max, max)
  double soft_iron_cross_max = 0.02;            // K off-diagonal U(-max, max), symmetric
  std::optional<Eigen::Matrix3d> soft_iron;     // fixed K instead
  MagOutput output = MagOutput::kBoth;
  // Uncalibrated samples carry bias_uT = the phone's hard-iron estimate.
  bool report_bias = true;
  double bias_estimate_error_uT = 0.0;  // stddev per axis of that estimate's error
  double disturbance_scale = 1.0;       // multiplies the campus anomalies (0: none)
  // Date for the World Magnetic Model; default the UTC start.
  std::optional<double> decimal_year;
};

struct LightOptions {
  bool enabled = true;
  double rate_hz = 5.0;
  double sky_lux = 10000.0;     // horizontal daylight illuminance in the open
  double sky_variation = 0.15;  // log-normal stddev of slow daylight changes (clouds)
  double sky_variation_tau_s = 30.0;
  double noise_fraction = 0.03;  // multiplicative, per sample
  double noise_floor_lux = 1.0;  // additive, per sample
  double time_constant_s = 0.3;  // first-order lag of the reading
  double pocket_lux = 0.5;       // covered sensor
};

struct ProximityOptions {
  bool enabled = true;
  double far_cm = 5.0;    // uncovered: the sensor's maximum range
  double near_cm = 0.0;   // covered
  double period_s = 0.0;  // > 0: also re-emit the reading this often
};

struct BarometerOptions {
  bool enabled = true;
  double rate_hz = 10.0;
  double noise_std_hPa = 0.03;
  double sea_level_hPa = 1013.25;
  double drift_hPa_per_hour = 0.3;
  double random_walk_hPa_per_sqrt_s = 0.002;
};

struct SimOptions {
  TrajectoryOptions motion;                // carry mode, walker, standstills, calibration dance
  int64_t start_t_ns = 10'000'000'000;     // device clock at the start (10 s after boot)
  double utc_start_unix_s = 1750053600.0;  // 2025-06-16T06:00:00Z = 14:00 in Nanjing
  double imu_rate_hz = 50.0;               // accelerometer and gyroscope (50-400 typical)
  double timestamp_jitter_s = 0.0;         // IMU and magnetometer timestamp jitter, stddev
  double truth_period_s = 1.0;             // GroundTruth ticks (plus one per step)
  AccelOptions accel;
  GyroOptions gyro;
  MagOptions mag;
  LightOptions light;
  ProximityOptions proximity;
  BarometerOptions barometer;
  GnssOptions gnss;
  uint64_t campus_field_seed = 2018;  // the campus's magnetic anomaly realisation

  // INVALID_ARGUMENT naming the first bad field and its range.
  core::Status Validate() const;
};

// An NMEA 0183 sentence as the phone's receiver printed it ("$...*hh", no
// CR/LF).
struct NmeaSentence {
  int64_t t_ns = 0;
  std::string sentence;
};

enum class SampleKind : uint8_t {
  kAccel,
  kGyro,
  kMagUncalibrated,  // raw, uncalibrated = true; bias_uT = the hard-iron estimate if report_bias
  kMagCalibrated,    // raw - hard-iron estimate, uncalibrated = false; bias_uT empty
  kLight,
  kProximity,
  kPressure,
  kGnssFix,
  kNmea,
};
const char* SampleKindName(SampleKind kind);

using SampleData =
    std::variant<core::AccelSample, core::GyroSample, core::MagSample, core::LightSample,
                 core::ProximitySample, core::PressureSample, core::GnssFix, NmeaSentence>;

struct Sample {
  SampleKind kind = SampleKind::kAccel;
  SampleData data;
  int64_t t_ns() const;
};

struct GroundTruth {
  enum class Trigger : uint8_t { kTick, kStep };
  Trigger trigger = Trigger::kTick;
  int64_t t_ns = 0;
  double east_m = 0.0;  // the walker, ENU metres from the campus origin
  double north_m = 0.0;
  double height_m = 0.0;  // walking surface above the campus ground
  int level = 0;          // round(height / floor height)
  double lat_deg = 0.0;   // WGS84 of (east, north, ground + height)
  double lon_deg = 0.0;
  double heading_rad = 0.0;  // walking direction, clockwise from true north, [0, 2 pi)
  // Azimuth of the phone's top edge (+y) projected on the horizontal, clockwise
  // from true north; empty when +y is within 10 deg of vertical (pocket).
  std::optional<double> device_heading_rad;
  Eigen::Quaterniond q_enu_body = Eigen::Quaterniond::Identity();  // phone attitude
  double speed_mps = 0.0;                                          // horizontal
  double distance_m = 0.0;                                         // walked so far
  int64_t step_index = 0;      // completed steps (kStep: this step's 1-based index)
  double step_length_m = 0.0;  // kStep: this step's length; kTick: 0
  EnvironmentClass environment = EnvironmentClass::kOpen;
  bool indoor = false;  // environment == kIndoor
  std::string zone;     // Zone::name
  Activity activity = Activity::kStanding;
};

// The phone's realised errors of one run (drawn at construction).
struct DeviceErrors {
  Eigen::Vector3d accel_bias_mps2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d::Zero();   // at the start
  Eigen::Vector3d hard_iron_uT = Eigen::Vector3d::Zero();      // H0
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();     // K
  Eigen::Vector3d bias_estimate_uT = Eigen::Vector3d::Zero();  // reported in bias_uT
  double gravity_mps2 = 9.80665;
};

struct Recording {
  std::vector<Sample> samples;
  std::vector<GroundTruth> truth;
};

class Simulator {
 public:
  using SampleCallback = std::function<void(const Sample&)>;
  using TruthCallback = std::function<void(const GroundTruth&)>;

  // Never fails: an invalid route or options leave status() not OK and Run()
  // emitting nothing.
  Simulator(const Campus& campus, const Route& route, const SimOptions& options, uint64_t seed);
  static core::StatusOr<Simulator> Create(const Campus& campus, const Route& route,
                                          const SimOptions& options, uint64_t seed);

  const core::Status& status() const { return status_; }

  // Emits the whole run. Either callback may be empty.
  void Run(const SampleCallback& on_sample, const TruthCallback& on_truth) const;
  // Run() into vectors.
  Recording Record() const;

  // The truth at any time (clamped to the run).
  GroundTruth TruthAt(int64_t t_ns) const;
  // Precondition: status().ok().
  const Trajectory& trajectory() const { return *trajectory_; }
  const DeviceErrors& device() const { return device_; }
  // The Earth's field used (WMM2025 at the origin and date).
  const core::geo::MagneticField& earth_field() const { return earth_field_; }
  // ENU earth field, uT.
  Eigen::Vector3d earth_field_enu_uT() const { return earth_enu_uT_; }
  const MagneticAnomalyField& anomaly_field() const { return anomaly_; }
  const Campus& campus() const { return campus_; }
  const SimOptions& options() const { return options_; }
  uint64_t seed() const { return seed_; }
  int64_t start_t_ns() const { return options_.start_t_ns; }
  int64_t end_t_ns() const;
  // UTC (Unix seconds) of a device time.
  double UtcAt(int64_t t_ns) const;

 private:
  core::Status status_;
  Campus campus_;
  SimOptions options_;
  uint64_t seed_ = 0;
  std::optional<Trajectory> trajectory_;
  core::geo::LocalFrame frame_;
  MagneticAnomalyField anomaly_;
  core::geo::MagneticField earth_field_;
  Eigen::Vector3d earth_enu_uT_ = Eigen::Vector3d::Zero();
  DeviceErrors device_;
};

// Normal gravity on the WGS84 ellipsoid (Somigliana), m/s^2.
double NormalGravity(double lat_deg);

}  // namespace seamnav::sim
