// The per-session navigator: takes time-ordered phone samples of any kind
// and emits navigation updates (position, heading, steps, mode and its
// evidence).
//
// Indoors it dead-reckons (paper section III): steps from the accelerometer
// (eq. 2), heading from the gyroscope with the turn gate (eqs. 3-7), step
// length constant or calibrated with good GNSS (Table II), position by eq. (1).
// Once a second it decides indoor/outdoor from light, magnetometer and GNSS
// (section II, Table I, with hysteresis).
//
// Updates are emitted on every step and on every whole second of sample time
// (the first sample's time + k seconds). Missing sensors degrade the output
// instead of failing it: without a gyroscope there is no heading and hence no
// position, without a start there are no geographic coordinates, and a log
// with only an accelerometer still counts steps.
//
// Deterministic: the same samples in the same order give the same updates.
// Not thread-safe: one instance per session, driven by one thread at a time.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "core/detect/detectors.h"
#include "core/geo/wgs84.h"
#include "core/pdr/dead_reckoning.h"
#include "core/pdr/gyro_heading.h"
#include "core/pdr/step_detector.h"
#include "core/pdr/step_length.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core {

struct NavigatorOptions {
  pdr::StepDetectorOptions steps;
  pdr::GyroHeadingOptions heading;
  pdr::StepLengthOptions step_length;
  detect::DetectorOptions detect;
  // Period of the time-driven updates and of the indoor/outdoor decision.
  int64_t update_period_ns = 1'000'000'000;
  // Accuracy model of dead reckoning (1-sigma horizontal radius): the start's
  // uncertainty plus a share of the distance walked since.
  double start_accuracy_m = 2.0;
  double accuracy_growth_per_m = 0.05;

  Status Validate() const;
};

// Where the walk starts: geographic position, optionally floor and heading
// (clockwise from north).
struct StartPose {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
  std::optional<int> floor;
  std::optional<double> heading_deg;
};

struct NavUpdate {
  enum class Trigger { kStep, kTick };

  int64_t t_ns = 0;
  Trigger trigger = Trigger::kTick;
  // Local tangent-plane position relative to the start (or to where the walk
  // began when there is no geographic start); absent without a heading.
  std::optional<double> east_m;
  std::optional<double> north_m;
  std::optional<double> lat_deg;  // only with a geographic start
  std::optional<double> lon_deg;
  std::optional<int> floor;
  // Clockwise from north in [0, 360). Relative to the initial direction when
  // no start heading is known. Absent without a gyroscope.
  std::optional<double> heading_deg;
  bool heading_absolute = false;
  detect::Mode mode = detect::Mode::kUnknown;
  detect::Decision decision;  // the latest once-a-second decision and its evidence
  int64_t step_count = 0;
  double step_length_m = 0.0;
  double step_length_confidence = 0.0;
  std::optional<double> accuracy_m;  // 1-sigma horizontal radius; only with a start
};

struct NavigatorStats {
  int64_t accel = 0, gyro = 0, mag = 0, light = 0, proximity = 0, pressure = 0, gnss = 0,
          attitude = 0;
  int64_t rejected = 0;  // non-finite or impossible values
};

class Navigator {
 public:
  // Precondition: options.Validate().ok(); use Create() to check.
  explicit Navigator(const NavigatorOptions& options = {});
  static StatusOr<Navigator> Create(const NavigatorOptions& options);

  // Anchors the walk geographically (a door, a known fix). Before the first
  // sample, or at any time to re-anchor at the current position.
  void SetStart(const StartPose& start);

  void Add(const AccelSample& s);
  void Add(const GyroSample& s);
  void Add(const MagSample& s);
  void Add(const LightSample& s);
  void Add(const ProximitySample& s);
  void Add(const PressureSample& s);
  void Add(const AttitudeSample& s);
  void Add(const GnssFix& s);

  // Moves the updates produced since the last call into *out (appended).
  void TakeUpdates(std::vector<NavUpdate>* out);
  // Emits a final update at t_ns (end of a log or a session).
  void Flush(int64_t t_ns);

  const NavigatorStats& stats() const { return stats_; }
  int64_t step_count() const { return steps_.step_count(); }
  const NavigatorOptions& options() const { return options_; }

 private:
  void Advance(int64_t t_ns);  // runs the ticks due before t_ns
  void Emit(int64_t t_ns, NavUpdate::Trigger trigger);
  void OnStep(const pdr::StepEvent& e);
  void UpdateFieldModel(double lat_deg, double lon_deg, double alt_m);

  NavigatorOptions options_;
  pdr::StepDetector steps_;
  pdr::GyroHeading heading_;
  pdr::StepLengthEstimator step_length_;
  pdr::DeadReckoning dr_;
  detect::EnvironmentDetector detector_;
  detect::Decision decision_;

  std::optional<StartPose> start_;
  std::optional<geo::LocalFrame> frame_;       // from the start
  std::optional<geo::LocalFrame> gnss_frame_;  // for step-length calibration without a start
  bool have_gyro_ = false;
  bool started_ = false;
  int64_t next_tick_ns_ = 0;
  int64_t last_t_ns_ = 0;
  double distance_at_start_m_ = 0.0;
  // Reference geomagnetic magnitude for the magnetic vote (WMM at the position).
  bool field_model_set_ = false;
  bool field_model_year_known_ = false;
  bool utc_known_ = false;
  double decimal_year_ = 2025.5;  // until a GNSS fix tells the date
  double field_lat_deg_ = 0.0;
  double field_lon_deg_ = 0.0;
  NavigatorStats stats_;
  std::vector<NavUpdate> pending_;
};

}  // namespace seamnav::core
