// The per-session navigator: takes time-ordered phone samples of any kind and
// emits navigation updates (position, floor, heading, steps, mode and the
// evidence for the mode). It is the paper's whole method (Zeng et al. 2018)
// plus what a service needs around it.
//
// Once a second it decides indoor/outdoor from light, magnetometer and GNSS
// (section II, Table I, with hysteresis).
//
// Indoors it dead-reckons (section III): steps from the accelerometer
// (eq. 2), the gated gyro heading (eqs. 3-7) continued from the last fused
// heading or a door start, the step length learned outdoors (Table II),
// position by eq. (1).
//
// Outdoors (section IV) the magnetometer is calibrated online (eqs. 8-14),
// its tilt-compensated heading corrected for declination feeds the heading
// Kalman filter (eqs. 15-17) whose control is the gyro, and the EKF over
// [E, N, step length, heading] (eqs. 18-22) is predicted at every step and
// updated with GNSS, the calibrated step length and the filtered heading.
//
// Transitions: outdoor -> indoor continues dead reckoning from the EKF's
// position and heading; indoor -> outdoor re-initialises the EKF around the
// dead-reckoned position with the uncertainty dead reckoning has accumulated,
// so GNSS pulls it over only as far as the evidence supports. When GNSS keeps
// disagreeing beyond the gate (the indoor track drifted), the EKF is re-seeded
// on GNSS.
//
// Step latency (beyond the paper). The step detector reports a step about
// StepDetector::delay_ns() (1.5 s with the 3 s band-pass) after the walker
// took it, while GNSS fixes arrive at once. The EKF therefore runs on the
// steps' own times: a step is predicted at its time with the gated gyro's
// rotation between the steps (GyroHeading::HeadingAt) and the filtered
// heading moved back to that time by the rotation since; a fix waits in a
// short queue until the step after it is known and is applied at its
// fraction of that step, or, when no step follows it within the detector's
// latency (the walker stood), at the last step (OutdoorEkf::Hold). The fused
// output is the state at the last step carried forward to the present along
// the gyro heading at the walker's cadence, for as long as the accelerometer
// still shows walking (compensate_step_latency), so it neither lags the
// walker by the detector's delay nor overshoots where the walker stopped.
// Dead reckoning runs on the steps' times the same way: a step takes the
// heading the walker had when it was taken (the present heading less the gyro's
// rotation since), and the output is carried forward from the last step.
// Handed over from the EKF, dead reckoning starts from the filter's last step
// with its cadence, so the output goes on without a jump.
//
// Heading offset (beyond the paper). Indoors the paper carries the anchor's
// heading (a door, the outdoor filter's, the first magnetic headings) with the
// gated gyro and never revisits it; one wrong degree there turns the whole
// walk about its anchor. Dead reckoning instead keeps an estimate of the
// offset between the gyro's frame and true north since the anchor, with its
// uncertainty (pdr::HeadingOffsetEstimator): the anchor's heading is its prior
// (5 deg for a start heading, the filter's own sigma at a hand-over, one
// step's worth for the first magnetic headings); at every step it takes the
// circular mean of (tilt-compensated magnetic heading - gyro-frame heading)
// over the step's samples, each weighted by the field's plausibility
// (magnitude and dip against the WMM), the step's piece counting less the more
// that difference wandered within the step (a field that does not stay put in
// the navigation frame while the gyro turns is no compass); the phone's own
// fused yaw (AttitudeSample: IPIN AHRS, GnssLogger OrientationDeg) is a second
// piece of evidence with its own trust. When the estimate moves, the gyro
// heading and the whole path since the anchor turn with it, so the live
// position is the best from everything seen so far. Old evidence fades at
// offset_drift_deg_per_step (slow bends the turn gate holds, bias).
// learn_heading_offset = false gives the paper's fixed heading. The offset is
// the same for any carrying position (magnetometer and gyro both see the
// phone).
//
// Carrying position: the walker does not always go where the phone's heading
// axis points (the top edge; the screen's back for an upright phone): held
// sideways, upright in a trouser pocket or in a swinging hand, the walk is
// 75-105 deg off. pdr::WalkAxisEstimator finds the walking direction in the
// level frame of the gyro's attitude from the gait, stride by stride (for a
// phone swinging on a limb, with the limb's lever arm taken out of the
// sign: each sample carries the phone's rotation); once
// walk_axis.window_steps strides agree on an angle between
// carry_min_misalignment_deg and carry_max_misalignment_deg, every absolute
// heading of the phone's axis (the magnetic heading, the phone's yaw) is
// turned by it into the walker's. What else turns is read from the compass
// (the walk's magnetic evidence where no tilt was seen, else the last heading):
// a heading already nearer the walker's than the phone axis' (a start's or
// door's) stays and only the evidence turns; one that went along the phone's
// axis since the start turns with the offset's prior, and the path since the
// anchor with it. When the phone has tilted into another pose since (a
// pocket after the door's photo), the gyro's turn says little about the new
// heading axis: the heading is set from the compass and the path since the
// tilt turns about where it was. A turn about the vertical alone (held
// sideways later) turns the gyro heading by the change. The outdoor filters
// turn where they followed the phone. SetStart learns it anew.
//
// Step length indoors: GNSS-calibrated or learned as in Table II; before any
// calibration it follows the cadence by the walk ratio
// (StepLengthEstimator::step_length_at_cadence_m).
//
// Accuracy (dead reckoning): the 1-sigma radius (DRMS) is the root sum of
// squares of the anchor's sigma, the displacement from the anchor times the
// offset's sigma (across) and the step length's relative sigma (along), and
// accuracy_growth_per_m of the distance walked (drift, false steps).
//
// Map matching: with an indoor map whose building has a floor plan where the
// walk is anchored (SetIndoorMap, then a start or door on the plan), the
// dead-reckoned steps drive a particle filter over the plan's walkable grid
// (map/map_matcher.h): its particles follow the dead-reckoned heading with a
// correction and a step-length scale of their own, and die where a step
// would cross a wall or enter a shop. The indoor position is then the
// filter's mean and its accuracy the filter's spread. Without a map, or where
// the walk is not on a plan, nothing changes.
//
// Updates are emitted on every step and on every whole second of sample time.
// Missing sensors degrade the output instead of failing it: without a
// gyroscope or magnetometer there is no heading and hence no position, without
// a start or GNSS no geographic coordinates, a log with only an accelerometer
// still counts steps.
//
// Deterministic: the same samples in the same order give the same updates.
// Not thread-safe: one instance per session, driven by one thread at a time.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/calib/mag_calibrator.h"
#include "core/calib/mag_heading.h"
#include "core/detect/detectors.h"
#include "core/filter/heading_kf.h"
#include "core/filter/outdoor_ekf.h"
#include "core/floor/floor_tracker.h"
#include "core/geo/wgs84.h"
#include "core/map/indoor_map.h"
#include "core/map/map_matcher.h"
#include "core/pdr/dead_reckoning.h"
#include "core/pdr/gyro_heading.h"
#include "core/pdr/heading_offset.h"
#include "core/pdr/step_detector.h"
#include "core/pdr/step_length.h"
#include "core/pdr/walk_axis.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core {

// How much of the method runs: the rungs of the paper's Table III.
enum class FusionLevel {
  kPdr,          // gyro heading only, no magnetometer or GNSS position
  kPdrMagnetic,  // heading = calibrated magnetic heading (its mean over the last step)
  kHeadingKf,    // heading = gyro + magnetometer Kalman filter (eqs. 15-17)
  kFull,         // + the outdoor EKF with GNSS (eqs. 18-22): the default
};
const char* FusionLevelName(FusionLevel level);

struct NavigatorOptions {
  pdr::StepDetectorOptions steps;
  pdr::GyroHeadingOptions heading;
  pdr::StepLengthOptions step_length;
  detect::DetectorOptions detect;
  calib::MagCalibratorOptions mag_calibration;
  calib::MagHeadingOptions mag_heading;
  filter::HeadingKfOptions heading_kf;
  filter::OutdoorEkfOptions ekf;
  floor::FloorTrackerOptions floor;
  FusionLevel fusion = FusionLevel::kFull;

  // Period of the time-driven updates and of the indoor/outdoor decision.
  int64_t update_period_ns = 1'000'000'000;
  // Magnetic heading noise (1 sigma) as a heading-KF measurement, degrees.
  double mag_heading_sigma_deg = 8.0;
  // Declination, degrees east; unset: from the World Magnetic Model at the
  // session's position.
  std::optional<double> declination_deg;
  // GNSS: user-equivalent range error turning HDOP into a covariance, m.
  double gnss_uere_m = 4.0;
  // GNSS fixes gated in a row after which the EKF is re-seeded on GNSS.
  int gnss_reseed_after_gated = 5;
  // Dead-reckoning accuracy model (1-sigma radius, see "Accuracy"): the
  // start's uncertainty, and the share of the distance walked that neither
  // the heading offset nor the step length explains.
  double start_accuracy_m = 2.0;
  // 0.07: on the IPIN 2023 logs ~2/3 of the ground-truth points then lie
  // within the reported radius, as a DRMS radius should hold.
  double accuracy_growth_per_m = 0.07;
  // The outdoor filter seeded from dead reckoning (indoor -> outdoor) takes
  // the start's uncertainty plus this share of the distance walked since as
  // its position sigma: it sets how far the first fixes may pull it.
  double handover_sigma_growth_per_m = 0.05;
  // Without a start heading, the first magnetic headings (averaged over this
  // many samples) give the initial heading.
  int initial_heading_samples = 50;
  // The walk-level heading offset of dead reckoning (see "Heading offset"
  // in the header comment; false: the paper's, fixed at the anchor).
  bool learn_heading_offset = true;
  // One step's magnetic evidence of the offset, 1 sigma, degrees: the
  // field indoors is bent by tens of degrees over metres (steel, cables), and
  // neighbouring steps see the same bend, so a step counts for little.
  double offset_mag_step_sigma_deg = 40.0;
  // The same for the phone's own fused orientation (AttitudeSample): it
  // rests on the same field, smoothed by the phone's gyro.
  double offset_attitude_step_sigma_deg = 40.0;
  // Against a start heading from outside the field (a door's corridor, the
  // user's), the magnetic evidence of a whole walk counts as no better than
  // this, 1 sigma, degrees: its errors are the building's, bent the same way
  // over long stretches, and do not average away over the walk
  // (pdr::HeadingOffsetEstimator's evidence floor), so it moves a door's
  // heading (5 deg) only part of the way. Other anchors' headings (the first
  // magnetic headings, the outdoor filter's) are of the same field and the
  // evidence is not floored against them.
  double offset_evidence_floor_deg = 25.0;
  // How far the gyro frame may turn per step (held slow bends, bias), 1
  // sigma, degrees: old evidence fades at this rate.
  double offset_drift_deg_per_step = 0.3;
  // Trusted magnetic headings gated in a row (outdoors) after which the
  // heading filter restarts on them.
  int heading_kf_restart_after_gated = 20;
  // Dead reckoning walks a step only once it is part of a bout of this many
  // steps, each within dr_bout_max_interval_ns of the one before (the held
  // steps are then walked at their own times); 1: every step, as the paper.
  int dr_min_bout_steps = 3;
  int64_t dr_bout_max_interval_ns = 1'000'000'000;
  // Gait initiation: a walker starting from standing reaches a steady stride
  // within two or three steps (Breniere & Do 1986; Jian, Winter et al.
  // 1993), and the step model, fed by cadence and the walk's scale, knows
  // only the steady one. The first and second steps of a bout (with
  // dr_min_bout_steps >= 2, which tracks bouts) are walked at these shares of
  // the model's length; 1 and 1: as the model says.
  double dr_first_step_scale = 0.6;
  double dr_second_step_scale = 0.8;
  // Carry the fused output forward over the step detector's latency (see the
  // header comment); false: the output is the EKF's state at the last step.
  bool compensate_step_latency = true;
  // The phone moves like a walker's while |acceleration - gravity| exceeds
  // this now and then (heel strikes: 1.5-3 m/s^2 in the hand, more in a
  // pocket; a phone held still reads ~0.1-0.3), m/s^2. It bounds the
  // carrying forward to the time the walker was last seen moving.
  double motion_accel_threshold_mps2 = 0.7;
  // Map matching where an indoor map with a floor plan is set (SetIndoorMap).
  bool map_matching = true;
  map::MapMatcherOptions matcher;
  // The particles' heading spread at an anchor without a heading of its own
  // (the first magnetic headings, the learned offset), and with one.
  double matcher_heading_sigma_deg = 20.0;
  double matcher_anchor_heading_sigma_deg = 10.0;
  // Added (root sum of squares) to the particles' spread in the reported
  // accuracy: the cloud inside a corridor understates the error of a walk
  // whose steps and map are both imperfect (on the ILC 2020 walks the spread
  // alone held 42 % of the errors instead of a DRMS radius's 63 %).
  double matcher_accuracy_floor_m = 2.0;
  // At a floor change the particles go to the level links that the walk
  // could have taken (IndoorMap::LevelLinks): over the last
  // level_move_window_ns, the seconds in which the barometer's height moved
  // by at least level_move_min_mps are the move; steps at
  // level_move_walked_hz or more during it walked (stairs, escalators), at
  // level_move_rode_hz or less rode (lifts, escalators); in between, or
  // with less than level_move_min_ns of move seen, any link.
  int64_t level_move_window_ns = 30'000'000'000;
  int64_t level_move_min_ns = 2'000'000'000;
  double level_move_min_mps = 0.15;
  double level_move_walked_hz = 0.8;
  double level_move_rode_hz = 0.2;
  // The place vote (detect::Fuse with P): a walker who has been at least
  // place_indoor_depth_m inside a floor plan's footprint, or was anchored
  // (SetStart, a door) inside it, is indoors while inside it (where neither GNSS nor light can say;
  // see Fuse). Needs an indoor map with floor plans (SetIndoorMap), not map matching.
  bool place_vote = true;
  double place_indoor_depth_m = 3.0;
  // Carrying position (see "Carrying position"): the walking direction's
  // angle from the phone's heading axis, estimated from the gait
  // (pdr::WalkAxisEstimator), is applied once the strides agree on one
  // between carry_min_misalignment_deg and carry_max_misalignment_deg off
  // the axis (either side): a phone held sideways, upright in a pocket or in
  // a swinging hand.
  // Others are taken as a phone held pointing ahead: smaller angles are the
  // estimate's own scatter (it reaches 30-45 deg on phones in the hand), and
  // near 180 deg the sign is what is wrong (the hand's swing can turn the
  // gait's phase round). false: the walk goes along the heading axis, as the
  // paper's.
  bool carry_misalignment = true;
  pdr::WalkAxisOptions walk_axis;
  double carry_min_misalignment_deg = 60.0;
  double carry_max_misalignment_deg = 120.0;

  Status Validate() const;
  // Every option, for the fingerprint of a snapshot (Navigator::SaveState).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(steps, heading, step_length, detect, mag_calibration, mag_heading, heading_kf, ekf, floor,
       fusion, update_period_ns, mag_heading_sigma_deg, declination_deg, gnss_uere_m,
       gnss_reseed_after_gated, start_accuracy_m, accuracy_growth_per_m,
       handover_sigma_growth_per_m, initial_heading_samples, learn_heading_offset,
       offset_mag_step_sigma_deg, offset_attitude_step_sigma_deg, offset_evidence_floor_deg,
       offset_drift_deg_per_step, heading_kf_restart_after_gated, dr_min_bout_steps,
       dr_bout_max_interval_ns, dr_first_step_scale, dr_second_step_scale, compensate_step_latency,
       motion_accel_threshold_mps2, map_matching, matcher, matcher_heading_sigma_deg,
       matcher_anchor_heading_sigma_deg, matcher_accuracy_floor_m, level_move_window_ns,
       level_move_min_ns, level_move_min_mps, level_move_walked_hz, level_move_rode_hz, place_vote,
       place_indoor_depth_m, carry_misalignment, walk_axis, carry_min_misalignment_deg,
       carry_max_misalignment_deg);
  }
};

// Where the walk starts: geographic position, optionally floor and heading
// (clockwise from north).
struct StartPose {
  double lat_deg = 0.0;
  double lon_deg = 0.0;
  double alt_m = 0.0;
  std::optional<int> floor;
  std::optional<double> heading_deg;
  double accuracy_m = 2.0;
  // The fix is inside a building (a door, an indoor survey point): the mode
  // is indoor from here until the evidence argues otherwise for as long as
  // the hysteresis asks (DetectorOptions::hysteresis_outdoor_s). Without it
  // the first evaluation decides the mode alone.
  bool indoors = false;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(lat_deg, lon_deg, alt_m, floor, heading_deg, accuracy_m, indoors);
  }
};

enum class PositionSource { kNone, kDeadReckoning, kFused };

// The magnetometer calibration behind the headings: none yet, the phone's
// own (calibrated field), or the server's 2-D ellipse or 3-D ellipsoid fit.
enum class MagCalibrationKind { kNone, kPhone, kHorizontal2d, kEllipsoid3d };
const char* MagCalibrationName(MagCalibrationKind kind);  // "none", "phone", "2d", "3d"

struct NavUpdate {
  enum class Trigger { kStep, kTick };

  int64_t t_ns = 0;
  Trigger trigger = Trigger::kTick;
  // Local tangent-plane position relative to the frame origin: the start, or
  // the first accepted GNSS fix, or where the walk began. Absent without a
  // heading.
  std::optional<double> east_m;
  std::optional<double> north_m;
  std::optional<double> lat_deg;  // only with a geographic frame
  std::optional<double> lon_deg;
  std::optional<int> floor;
  std::optional<double> height_m;  // barometric, relative to the start
  // Clockwise from north in [0, 360). Relative to the initial direction when
  // heading_absolute is false. Absent without a gyroscope or magnetometer.
  std::optional<double> heading_deg;
  bool heading_absolute = false;
  PositionSource source = PositionSource::kNone;
  detect::Mode mode = detect::Mode::kUnknown;
  detect::Decision decision;  // the latest once-a-second decision and its evidence
  int64_t step_count = 0;
  double step_length_m = 0.0;
  double step_length_confidence = 0.0;
  std::optional<double> accuracy_m;  // 1-sigma horizontal radius; only with a frame
  // Which magnetometer calibration the headings use (MagCalibrationName:
  // "none", "phone", "2d", "3d").
  MagCalibrationKind mag_calibration = MagCalibrationKind::kNone;
  // Dead-reckoned updates: the anchor the path turns about, its id (one per
  // anchor) and the heading offset already applied (see "Heading offset").
  // The last update of an anchor holds its best offset: an earlier update
  // turned about the anchor by (that - its own) is the smoothed track.
  struct DrAnchor {
    int64_t id = 0;
    double east_m = 0.0;
    double north_m = 0.0;
    double offset_rad = 0.0;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(id, east_m, north_m, offset_rad);
    }
  };
  std::optional<DrAnchor> dr_anchor;

  template <class Ar>
  void VisitState(Ar& ar) {
    ar(t_ns, trigger, east_m, north_m, lat_deg, lon_deg, floor, height_m, heading_deg,
       heading_absolute, source, mode, decision, step_count, step_length_m, step_length_confidence,
       accuracy_m, mag_calibration, dr_anchor);
  }
};

// The smoothed track's geometry (see NavUpdate::DrAnchor): a dead-reckoned
// position turned clockwise by turn_rad about the anchor; lat/lon, when
// given, moved by the same shift (in a tangent plane at the point: exact to
// well under a millimetre for shifts of tens of metres).
struct TurnedPoint {
  double east_m = 0.0;
  double north_m = 0.0;
  std::optional<double> lat_deg;
  std::optional<double> lon_deg;
};
TurnedPoint TurnAboutAnchor(double anchor_east_m, double anchor_north_m, double turn_rad,
                            double east_m, double north_m, std::optional<double> lat_deg,
                            std::optional<double> lon_deg);

// The smoothed track of a whole walk's updates, in place, a fixed-lag
// smoother of the heading offset: each dead-reckoned stretch is drawn with
// the offset its anchor held lag_ns later (the anchor's last one near its
// end) instead of the one it had then. While that lagged offset does not
// change, updates are turned about their anchor by (lagged - their own
// offset), the whole path since the anchor with them; after it changes, the
// path goes on from the smoothed point it had reached. Position, lat/lon and
// an absolute heading move, the rest stays. A lag longer than the walk turns
// every anchor's path by its last offset. A smoothed track is not smoothed
// again: after a change of the lagged offset its points are no longer their
// anchor's path turned by their offset. 20 s: on the IPIN 2023 logs lags of
// 10-30 s gave 75th percentiles of 4.9-5.3 m against 5.33 m live and 5.73 m
// with the last offset; on the ILC walks dead reckoned without the map,
// 5.0-5.2 m against 5.37/5.49 m live and 5.19/5.14 m with the last offset.
// A negative lag counts as 0.
inline constexpr int64_t kSmoothingLagNs = 20'000'000'000;
void SmoothUpdates(std::vector<NavUpdate>* updates, int64_t lag_ns = kSmoothingLagNs);

struct NavigatorStats {
  int64_t accel = 0, gyro = 0, mag = 0, light = 0, proximity = 0, pressure = 0, gnss = 0,
          attitude = 0, wifi = 0;
  int64_t rejected = 0;  // non-finite or impossible values
  int64_t gnss_applied = 0, gnss_gated = 0, ekf_reseeds = 0, filter_failures = 0;
  int64_t mag_fits = 0;
  int64_t heading_restarts = 0;
  int64_t carry_changes = 0;  // misalignments applied (see "Carrying position")
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(accel, gyro, mag, light, proximity, pressure, gnss, attitude, wifi, rejected, gnss_applied,
       gnss_gated, ekf_reseeds, filter_failures, mag_fits, heading_restarts, carry_changes);
  }
};

class Navigator {
 public:
  // Precondition: options.Validate().ok(); use Create() to check.
  explicit Navigator(const NavigatorOptions& options = {});
  static StatusOr<Navigator> Create(const NavigatorOptions& options);

  // Anchors the walk geographically (a door, a known fix): before the first
  // sample, or at any time to re-anchor at the current position.
  void SetStart(const StartPose& start);
  // A magnetometer calibration learned earlier for this device.
  void SetMagCalibration(const calib::MagCalibration& calibration);
  // A step length learned earlier for this walker (Table II), with its confidence.
  void SetLearnedStepLength(double length_m, double confidence);
  // The buildings' floor plans for map matching (see the header comment);
  // takes effect at the next anchor (SetStart, a door). May be null.
  void SetIndoorMap(std::shared_ptr<const map::IndoorMap> indoor_map);
  // The map matcher, while the walk is on a floor plan (else null).
  const map::MapMatcher* map_matcher() const { return matcher_ ? &*matcher_ : nullptr; }

  void Add(const AccelSample& s);
  void Add(const GyroSample& s);
  void Add(const MagSample& s);
  void Add(const LightSample& s);
  void Add(const ProximitySample& s);
  void Add(const PressureSample& s);
  void Add(const AttitudeSample& s);
  void Add(const GnssFix& s);
  void Add(const WifiScan& s);

  // Moves the updates produced since the last call into *out (appended).
  void TakeUpdates(std::vector<NavUpdate>* out);
  // Emits a final update at t_ns (end of a log or a session).
  void Flush(int64_t t_ns);

  // Snapshots: the navigator's whole state, so a session can be rebuilt
  // elsewhere from it and the samples after it instead of the whole walk.
  // LoadState is for a navigator constructed with the same options and given
  // the same SetMagCalibration / SetLearnedStepLength / SetIndoorMap as the
  // one saved (before any sample); from then on it behaves exactly as the
  // saved one did (the same updates, bit for bit). The shared map data (the
  // indoor map, a floor plan's grid) is not in the snapshot: the plan under
  // the walk is found again by building id and level in this navigator's map.
  // Errors: DATA_LOSS for a truncated or corrupt snapshot; FAILED_PRECONDITION
  // for one of another format version, taken with other options (named by
  // group) or whose floor plan this navigator's map does not hold (the map
  // changed: replay the walk instead). On error the navigator is unchanged.
  // The format is this build's (core/state_archive.h).
  std::string SaveState() const;
  Status LoadState(std::string_view state);

  const NavigatorStats& stats() const { return stats_; }
  int64_t step_count() const { return steps_.step_count(); }
  const NavigatorOptions& options() const { return options_; }
  const std::optional<calib::MagCalibration>& mag_calibration() const;
  double step_length_m() const { return step_length_.step_length_m(); }
  double step_length_confidence() const { return step_length_.confidence(); }

 private:
  void Advance(int64_t t_ns);  // runs the ticks due before t_ns
  void OnTick(int64_t t_ns);
  void Emit(int64_t t_ns, NavUpdate::Trigger trigger);
  void OnStep(const pdr::StepEvent& e);
  void UpdateFieldModel(double lat_deg, double lon_deg, double alt_m);
  void OnModeChange(detect::Mode from, detect::Mode to, int64_t t_ns);
  void SeedEkf(int64_t t_ns, double east_m, double north_m, double sigma_m, double heading_rad,
               double heading_sigma_rad);
  bool UsingEkf() const;
  double CurrentHeadingRad() const;
  // The heading filter's heading with the gyro's rotation since its last
  // prediction (at a step's report) added: the present heading.
  double HeadingKfNowRad() const;
  void SetAllHeadings(double heading_rad, double sigma_rad, int64_t t_ns);
  // Sets the gated gyro heading: a measured heading restarts its block
  // (GyroHeading::SetHeading); a propagated one (carry_turn) lets a turn under
  // way carry on (GyroHeading::ShiftHeadingTo).
  void SetGyroHeading(double heading_rad, bool carry_turn = false);
  void SetFrame(const geo::Geodetic& origin);
  // The EKF at a step's own time (see "Step latency").
  void EkfStep(int64_t step_t_ns);
  // A step of dead reckoning at step_t_ns, of the step model's length times
  // `scale` (the first steps of a bout are shorter: BoutStepScale).
  void DrStep(int64_t step_t_ns, double scale = 1.0);
  // The share of the model's length of the bout's step `index` (0: its first).
  double BoutStepScale(size_t index) const;
  // Walks the held steps of the bout, each at its own time and length.
  void WalkHeldSteps();
  // DrStep for the steps of a walking bout (dr_min_bout_steps);
  // after_pause: the walker had taken no step for dr_bout_max_interval_ns
  // (not: dead reckoning takes over from the outdoor filter mid-walk).
  void DrStepInBout(int64_t step_t_ns, bool after_pause);
  std::array<int64_t, 8> bout_pending_t_ns_{};  // dr_min_bout_steps <= 8
  size_t bout_pending_n_ = 0;
  int bout_len_ = 0;
  int64_t bout_last_t_ns_ = 0;
  bool bout_from_rest_ = false;  // the bout began after a pause: its first steps are short
  // The barometer's height once a second (at the tick, dated back by its
  // smoothing's lag; the raw height: the drift's re-anchorings would be
  // jumps), a ring whose next entry goes at height_log_head_: how a floor
  // change was made (LevelMoveNow, with the step times step_length_ keeps).
  std::array<std::pair<int64_t, double>, 32> height_log_{};
  size_t height_log_n_ = 0, height_log_head_ = 0;
  // A good GNSS fix for the EKF, in the local frame.
  struct PendingFix {
    int64_t t_ns = 0;
    Eigen::Vector2d enu_m = Eigen::Vector2d::Zero();
    Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Zero();
    double sigma_m = 0.0;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(t_ns, enu_m, cov_m2, sigma_m);
    }
  };
  void ApplyFix(const PendingFix& f, std::optional<int64_t> next_step_t_ns);
  // Applies the queued fixes taken at or before t_ns.
  void ReleaseFixes(int64_t t_ns, std::optional<int64_t> next_step_t_ns);
  // Upper bound of the time from a fix to the report of the step after it, ns.
  int64_t StepLatencyNs() const;
  // The gated gyro's rotation from t_ns (within its history) or from the
  // EKF's last step to the present, rad (0 without a gyro).
  double GyroSinceRad(int64_t t_ns) const;
  double GyroSinceEkfStepRad() const;
  // Position p at the step at base_ns carried forward to t_ns (see "Step
  // latency"): interval_ns is the walker's step interval (0: unknown),
  // heading_rad the heading and base_gyro_rad the gated gyro heading there.
  Eigen::Vector2d CarriedForward(int64_t t_ns, int64_t base_ns, int64_t interval_ns,
                                 double step_length_m, double heading_rad, double base_gyro_rad,
                                 Eigen::Vector2d p) const;

  NavigatorOptions options_;
  pdr::StepDetector steps_;
  pdr::GyroHeading heading_;
  pdr::StepLengthEstimator step_length_;
  pdr::DeadReckoning dr_;
  detect::EnvironmentDetector detector_;
  detect::Decision decision_;
  std::optional<calib::MagCalibrator> calibrator_;
  std::optional<calib::MagCalibration> device_calibration_;  // given, or fitted
  std::optional<calib::MagCorrector> device_corrector_;      // of device_calibration_, once used
  bool phone_calibrated_mag_ = false;
  calib::MagneticReference mag_reference_;
  filter::HeadingKf heading_kf_;
  filter::OutdoorEkf ekf_;
  floor::FloorTracker floor_;
  // StepLatencyNs()'s part that depends on the options only (three
  // half-cycles), computed once: Advance() asks for the latency at every
  // sample while fixes wait.
  int64_t three_half_cycles_ns_ = 0;

  std::optional<StartPose> start_;
  std::optional<geo::LocalFrame> frame_;
  bool have_gyro_ = false;
  bool heading_known_ = false;     // some heading (absolute or relative) exists
  bool heading_absolute_ = false;  // relative to north, not to the walk's start
  bool started_ = false;
  int64_t next_tick_ns_ = 0;
  int64_t last_t_ns_ = 0;

  // Magnetic heading between steps: circular sums of trusted (and of merely
  // valid) headings.
  double mag_sin_ = 0.0, mag_cos_ = 0.0;
  int mag_n_ = 0;
  // The trusted headings not yet in the sums: the sums are read only at an
  // outdoor step, so indoors their sines and cosines are never taken. Folded
  // in (in order, so the sums are the same) when read or when full.
  void FoldMagHeadings();
  std::array<double, 64> mag_unfolded_rad_{};
  size_t mag_unfolded_n_ = 0;
  double last_mag_heading_rad_ = 0.0;
  bool have_mag_heading_ = false;
  double init_sin_ = 0.0, init_cos_ = 0.0;
  int init_n_ = 0;

  // Heading offset (see "Heading offset"): the estimate, the part of it
  // already turned into the gyro heading and the path, the point the path
  // turns about (where dead reckoning was last anchored), and the evidence
  // gathered since the last step (circular sums of the offset each sample
  // implies, weighted by the field's quality).
  bool OffsetLearning() const;
  // Dead reckoning's step length at the walker's cadence (StepLengthEstimator).
  double StepLengthNowM() const;
  // Dead reckoning's 1-sigma radius at p (see "Accuracy").
  double DrAccuracyM(const Eigen::Vector2d& p) const;
  void ResetOffset(std::optional<double> sigma_rad, double evidence_floor_rad = 0.0);
  void LearnOffsetAtStep();
  double GyroFrameHeadingNowRad() const;
  pdr::HeadingOffsetEstimator offset_;
  double offset_applied_rad_ = 0.0;

  // Carrying position (see "Carrying position"): the gait's walking axis,
  // the misalignment applied to every absolute heading of the phone's axis
  // (0 until one is established), the phone's up vector when it was last
  // set (or the walk started), and where dead reckoning was when the phone
  // was first seen tilted away from that (the point a carry change turns the
  // path about).
  void UpdateCarryMisalignment();
  // Turns every magnetic heading held (last sample, sums under way) by delta.
  void TurnMagneticHeadings(double delta_rad);
  pdr::WalkAxisEstimator walk_axis_;
  double sin_max_top_edge_;  // of options_.mag_heading.max_top_edge_elevation_deg
  double misalignment_rad_ = 0.0;
  bool misalignment_established_ = false;
  // The magnetic heading averaged over the last step (kPdrMagnetic's), and
  // the sums of the step under way.
  std::optional<double> step_mag_heading_rad_;
  double step_mag_sin_ = 0.0, step_mag_cos_ = 0.0;
  int step_mag_n_ = 0;
  std::optional<Eigen::Vector3d> carry_up_;
  std::optional<Eigen::Vector2d> carry_pivot_enu_;

  // Map matching: the plan under the walk, its grid, and the navigator
  // frame's origin in the building's frame (building = navigator + offset).
  // The floor, once the barometer has one or the start gave it.
  std::optional<int> KnownFloor() const;
  void LocateOnPlan(const Eigen::Vector2d& enu_m);
  void UpdatePlaceVote();
  bool place_entered_ = false;
  bool place_anchored_ = false;  // SetStart since the last place vote
  void MatchStep(const Eigen::Vector2d& before_enu_m, double length_m, double heading_rad);
  // How the walk reached the floor it is on now: the steps during the
  // barometer's recent vertical move (NavigatorOptions::level_move_*).
  map::LevelMove LevelMoveNow() const;
  std::shared_ptr<const map::IndoorMap> indoor_map_;
  std::shared_ptr<const map::WalkableGrid> plan_grid_;
  std::optional<map::MapMatcher> matcher_;
  Eigen::Vector2d plan_offset_m_ = Eigen::Vector2d::Zero();
  int plan_level_ = 0;
  std::string plan_building_id_;  // of plan_grid_: how a snapshot finds it again
  double matcher_heading_sigma_rad_ = 1.0;
  Eigen::Vector2d dr_anchor_enu_ = Eigen::Vector2d::Zero();
  int64_t dr_anchor_id_ = 0;  // NavUpdate::DrAnchor::id
  void SetDrAnchor(const Eigen::Vector2d& enu_m);
  double off_mag_sin_ = 0.0, off_mag_cos_ = 0.0, off_mag_w_ = 0.0;
  int off_mag_n_ = 0;
  double off_att_sin_ = 0.0, off_att_cos_ = 0.0;
  int off_att_n_ = 0;

  // Gated gyro heading at the last step: the filters' control input.
  double last_integrated_rad_ = 0.0;
  bool have_integrated_ = false;

  // Dead-reckoning accuracy: sigma at the last anchor plus growth since.
  double anchor_sigma_m_ = 0.0;
  double distance_at_anchor_m_ = 0.0;
  int gnss_gated_in_row_ = 0;
  std::optional<GnssFix> last_good_fix_;

  // The EKF on the steps' times: the gated gyro heading at its last step,
  // whether it is walking, the fixes waiting for the step after them.
  static constexpr size_t kMaxPendingFixes = 32;  // the latency's worth at 10 Hz
  double ekf_gyro_rad_ = 0.0;
  bool have_ekf_gyro_ = false;
  int64_t ekf_anchor_t_ns_ = 0;  // steps before it are in the seed
  int64_t ekf_last_step_t_ns_ = 0;
  // The last step reported, at its own time.
  int64_t last_step_t_ns_ = 0;
  bool have_step_ = false;
  // The filter's last two steps were a walking step apart: its output is
  // carried forward at the cadence.
  bool ekf_walking_ = false;
  // Average interval of the recent walking steps (0: unknown, after a stop).
  int64_t cadence_ns_ = 0;
  bool ekf_stepped_ = false;
  std::vector<PendingFix> pending_fixes_;
  // Dead reckoning on the steps' times: its last step's time, whether the
  // step before was a walking step earlier, its length, heading and the gated
  // gyro heading there (the carry-forward's base).
  int64_t dr_last_step_t_ns_ = 0;
  bool dr_walking_ = false;
  double dr_step_length_m_ = 0.0;
  double dr_heading_rad_ = 0.0;
  double dr_gyro_rad_ = 0.0;
  bool dr_stepped_ = false;
  int64_t dr_anchor_t_ns_ =
      std::numeric_limits<int64_t>::min();  // steps before it are in the start
  // The last time the accelerometer showed walking.
  int64_t last_motion_t_ns_ = 0;
  bool have_motion_ = false;

  // Reference geomagnetic field for the magnetic vote and heading (WMM).
  bool field_model_set_ = false;
  bool field_model_year_known_ = false;
  bool utc_known_ = false;
  double decimal_year_ = 2025.5;  // until a GNSS fix tells the date
  double field_lat_deg_ = 0.0;
  double field_lon_deg_ = 0.0;

  NavigatorStats stats_;
  std::vector<NavUpdate> pending_;

  // Every member, for SaveState and LoadState (core/state_archive.h).
  template <class Ar>
  void VisitState(Ar& ar);
};

}  // namespace seamnav::core
