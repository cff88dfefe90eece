#include "core/navigator.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>

#include "core/geo/wmm.h"

namespace seamnav::core {
namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

double CircularMean(double sum_sin, double sum_cos) {
  return pdr::WrapTwoPi(std::atan2(sum_sin, sum_cos));
}

Status Prefixed(const Status& s, const char* prefix) {
  return s.ok() ? s : Status(s.code(), std::string(prefix) + s.message());
}

}  // namespace

TurnedPoint TurnAboutAnchor(double anchor_east_m, double anchor_north_m, double turn_rad,
                            double east_m, double north_m, std::optional<double> lat_deg,
                            std::optional<double> lon_deg) {
  const double c = std::cos(turn_rad), s = std::sin(turn_rad);
  const double de = east_m - anchor_east_m, dn = north_m - anchor_north_m;
  TurnedPoint out;
  out.east_m = anchor_east_m + c * de + s * dn;
  out.north_m = anchor_north_m - s * de + c * dn;
  if (lat_deg && lon_deg) {
    const geo::LocalFrame here({*lat_deg, *lon_deg, 0.0});
    const geo::Geodetic g = here.ToGeodetic({out.east_m - east_m, out.north_m - north_m, 0.0});
    out.lat_deg = g.lat_deg;
    out.lon_deg = g.lon_deg;
  }
  return out;
}

void SmoothUpdates(std::vector<NavUpdate>* updates, int64_t lag_ns) {
  lag_ns = std::max<int64_t>(lag_ns, 0);
  // Each anchor's dead-reckoned updates, in order.
  std::unordered_map<int64_t, std::vector<size_t>> by_anchor;
  for (size_t i = 0; i < updates->size(); ++i) {
    const NavUpdate& u = (*updates)[i];
    if (u.dr_anchor && u.east_m && u.north_m) by_anchor[u.dr_anchor->id].push_back(i);
  }
  std::vector<double> lagged;
  for (const auto& [id, index] : by_anchor) {
    // The offset held lag_ns after each update (the anchor's last one near
    // the end).
    lagged.resize(index.size());
    size_t ahead = 0;
    for (size_t k = 0; k < index.size(); ++k) {
      const int64_t t = (*updates)[index[k]].t_ns;
      const int64_t until = t > INT64_MAX - lag_ns ? INT64_MAX : t + lag_ns;
      ahead = std::max(ahead, k);
      while (ahead + 1 < index.size() && (*updates)[index[ahead + 1]].t_ns <= until) ++ahead;
      lagged[k] = (*updates)[index[ahead]].dr_anchor->offset_rad;
    }
    // Until the lagged offset first changes, each update is turned about the
    // anchor by (lagged - its own offset), as the whole path since the anchor
    // would be. After a change, the path goes on from where the smoothed one
    // had got to: its steps in the gyro's frame (each update turned back by
    // its own offset) turned by the lagged offset, the stretch since the
    // last change as a whole, about where the stretch began.
    bool first_stretch = true;
    double base_e = 0, base_n = 0;    // where the stretch began, smoothed
    double base_ge = 0, base_gn = 0;  // and in the gyro's frame
    double prev_e = 0, prev_n = 0, prev_ge = 0, prev_gn = 0;
    for (size_t k = 0; k < index.size(); ++k) {
      NavUpdate& u = (*updates)[index[k]];
      const NavUpdate::DrAnchor& a = *u.dr_anchor;
      const TurnedPoint g = TurnAboutAnchor(a.east_m, a.north_m, -a.offset_rad, *u.east_m,
                                            *u.north_m, std::nullopt, std::nullopt);
      const double turn = geo::WrapPi(lagged[k] - a.offset_rad);
      if (k > 0 && lagged[k] != lagged[k - 1]) {
        first_stretch = false;
        base_e = prev_e;
        base_n = prev_n;
        base_ge = prev_ge;
        base_gn = prev_gn;
      }
      double east = *u.east_m, north = *u.north_m;
      if (first_stretch) {
        if (turn != 0.0) {
          const TurnedPoint t = TurnAboutAnchor(a.east_m, a.north_m, turn, *u.east_m, *u.north_m,
                                                std::nullopt, std::nullopt);
          east = t.east_m;
          north = t.north_m;
        }
      } else {
        const TurnedPoint t = TurnAboutAnchor(base_ge, base_gn, lagged[k], g.east_m, g.north_m,
                                              std::nullopt, std::nullopt);
        east = base_e + (t.east_m - base_ge);
        north = base_n + (t.north_m - base_gn);
      }
      prev_e = east;
      prev_n = north;
      prev_ge = g.east_m;
      prev_gn = g.north_m;
      if (east == *u.east_m && north == *u.north_m && turn == 0.0) continue;
      if (u.lat_deg && u.lon_deg) {
        const geo::LocalFrame here({*u.lat_deg, *u.lon_deg, 0.0});
        const geo::Geodetic moved = here.ToGeodetic({east - *u.east_m, north - *u.north_m, 0.0});
        u.lat_deg = moved.lat_deg;
        u.lon_deg = moved.lon_deg;
      }
      u.east_m = east;
      u.north_m = north;
      if (u.heading_deg && u.heading_absolute) {
        u.heading_deg = geo::Wrap360(*u.heading_deg + geo::RadToDeg(turn));
      }
      u.dr_anchor->offset_rad = lagged[k];
    }
  }
}

const char* MagCalibrationName(MagCalibrationKind kind) {
  switch (kind) {
    case MagCalibrationKind::kNone:
      return "none";
    case MagCalibrationKind::kPhone:
      return "phone";
    case MagCalibrationKind::kHorizontal2d:
      return "2d";
    case MagCalibrationKind::kEllipsoid3d:
      return "3d";
  }
  return "none";
}

const char* FusionLevelName(FusionLevel level) {
  switch (level) {
    case FusionLevel::kPdr:
      return "pdr";
    case FusionLevel::kPdrMagnetic:
      return "pdr+magnetometer";
    case FusionLevel::kHeadingKf:
      return "heading-kf";
    case FusionLevel::kFull:
      return "gnss+magnetometer+pdr";
  }
  return "unknown";
}

Status NavigatorOptions::Validate() const {
  if (Status s = Prefixed(steps.Validate(), "steps."); !s.ok()) return s;
  if (Status s = Prefixed(heading.Validate(), "heading."); !s.ok()) return s;
  if (Status s = Prefixed(step_length.Validate(), "step_length."); !s.ok()) return s;
  if (Status s = Prefixed(detect.Validate(), "detect."); !s.ok()) return s;
  if (Status s = Prefixed(mag_calibration.Validate(), "mag_calibration."); !s.ok()) return s;
  if (Status s = Prefixed(mag_heading.Validate(), "mag_heading."); !s.ok()) return s;
  if (Status s = Prefixed(heading_kf.Validate(), "heading_kf."); !s.ok()) return s;
  if (Status s = Prefixed(ekf.Validate(), "ekf."); !s.ok()) return s;
  if (Status s = Prefixed(floor.Validate(), "floor."); !s.ok()) return s;
  if (Status s = Prefixed(walk_axis.Validate(), "walk_axis."); !s.ok()) return s;
  auto bad = [](const char* field, const char* limit, double v) {
    return InvalidArgument(std::string(field) + " must be " + limit + ", got " + std::to_string(v));
  };
  const map::MapMatcherOptions& mm = matcher;
  if (mm.max_particles < 1 || mm.max_particles > 100'000) {
    return bad("matcher.max_particles", "in [1, 100000]", static_cast<double>(mm.max_particles));
  }
  if (mm.min_particles < 1 || mm.min_particles > mm.max_particles) {
    return bad("matcher.min_particles", "in [1, max_particles]",
               static_cast<double>(mm.min_particles));
  }
  if (!(mm.kld_epsilon > 0 && mm.kld_epsilon <= 1)) {
    return bad("matcher.kld_epsilon", "in (0, 1]", mm.kld_epsilon);
  }
  if (!(mm.kld_bin_m > 0.01 && mm.kld_bin_m <= 100)) {
    return bad("matcher.kld_bin_m", "in (0.01, 100]", mm.kld_bin_m);
  }
  if (!(mm.kld_bin_deg > 0.1 && mm.kld_bin_deg <= 360)) {
    return bad("matcher.kld_bin_deg", "in (0.1, 360]", mm.kld_bin_deg);
  }
  for (auto [field, v] :
       {std::pair{"matcher.heading_walk_deg", mm.heading_walk_deg},
        std::pair{"matcher.scale_walk", mm.scale_walk},
        std::pair{"matcher.step_noise_m", mm.step_noise_m},
        std::pair{"matcher.scale_sigma", mm.scale_sigma},
        std::pair{"matcher.reseed_radius_m", mm.reseed_radius_m},
        std::pair{"matcher.reseed_heading_sigma_deg", mm.reseed_heading_sigma_deg},
        std::pair{"matcher.reseed_wide_heading_sigma_deg", mm.reseed_wide_heading_sigma_deg},
        std::pair{"matcher.wide_reseed_m", mm.wide_reseed_m},
        std::pair{"matcher.level_link_reach_m", mm.level_link_reach_m},
        std::pair{"matcher_heading_sigma_deg", matcher_heading_sigma_deg},
        std::pair{"matcher_anchor_heading_sigma_deg", matcher_anchor_heading_sigma_deg},
        std::pair{"matcher_accuracy_floor_m", matcher_accuracy_floor_m},
        std::pair{"level_move_min_mps", level_move_min_mps},
        std::pair{"level_move_walked_hz", level_move_walked_hz},
        std::pair{"level_move_rode_hz", level_move_rode_hz},
        std::pair{"place_indoor_depth_m", place_indoor_depth_m}}) {
    if (!(v >= 0 && v <= 1e4)) return bad(field, "in [0, 1e4]", v);
  }
  if (!(mm.level_link_sigma_m >= 0.01 && mm.level_link_sigma_m <= 1e4)) {
    return bad("matcher.level_link_sigma_m", "in [0.01, 1e4]", mm.level_link_sigma_m);
  }
  if (!(mm.scale_reversion_steps == 0 ||
        (mm.scale_reversion_steps >= 1 && mm.scale_reversion_steps <= 1e6))) {
    return bad("matcher.scale_reversion_steps", "0 or in [1, 1e6]", mm.scale_reversion_steps);
  }
  if (mm.compass_window_steps < 0 || mm.compass_window_steps > 1'000'000) {
    return bad("matcher.compass_window_steps", "in [0, 1000000]",
               static_cast<double>(mm.compass_window_steps));
  }
  if (mm.lookback_steps > 1000) {
    return bad("matcher.lookback_steps", "in [0, 1000]", static_cast<double>(mm.lookback_steps));
  }
  if (!(mm.scale_min > 0 && mm.scale_min <= 1 && mm.scale_max >= 1 && mm.scale_max <= 10)) {
    return bad("matcher.scale_min", "in (0, 1] with scale_max in [1, 10]", mm.scale_min);
  }
  if (!(mm.blocked_weight >= 0 && mm.blocked_weight <= 1)) {
    return bad("matcher.blocked_weight", "in [0, 1]", mm.blocked_weight);
  }
  if (!(mm.resample_ratio >= 0 && mm.resample_ratio <= 1)) {
    return bad("matcher.resample_ratio", "in [0, 1]", mm.resample_ratio);
  }
  if (!(carry_min_misalignment_deg >= 0 && carry_min_misalignment_deg <= 180)) {
    return bad("carry_min_misalignment_deg", "in [0, 180]", carry_min_misalignment_deg);
  }
  if (!(carry_max_misalignment_deg >= carry_min_misalignment_deg &&
        carry_max_misalignment_deg <= 180)) {
    return bad("carry_max_misalignment_deg", "in [carry_min_misalignment_deg, 180]",
               carry_max_misalignment_deg);
  }
  if (update_period_ns < 10'000'000 || update_period_ns > 60'000'000'000) {
    return bad("update_period_ns", "in [1e7, 6e10]", static_cast<double>(update_period_ns));
  }
  if (!(level_move_window_ns >= 0 && level_move_window_ns <= 3'600'000'000'000)) {
    return bad("level_move_window_ns", "in [0, 3.6e12]", static_cast<double>(level_move_window_ns));
  }
  if (!(level_move_min_ns >= 0 && level_move_min_ns <= level_move_window_ns)) {
    return bad("level_move_min_ns", "in [0, level_move_window_ns]",
               static_cast<double>(level_move_min_ns));
  }
  if (!(mag_heading_sigma_deg > 0 && mag_heading_sigma_deg <= 90)) {
    return bad("mag_heading_sigma_deg", "in (0, 90]", mag_heading_sigma_deg);
  }
  if (declination_deg && !(std::abs(*declination_deg) <= 180)) {
    return bad("declination_deg", "in [-180, 180]", *declination_deg);
  }
  if (!(gnss_uere_m > 0 && gnss_uere_m <= 100))
    return bad("gnss_uere_m", "in (0, 100]", gnss_uere_m);
  if (gnss_reseed_after_gated < 1 || gnss_reseed_after_gated > 1000) {
    return bad("gnss_reseed_after_gated", "in [1, 1000]", gnss_reseed_after_gated);
  }
  if (!(start_accuracy_m >= 0 && start_accuracy_m < 1e4)) {
    return bad("start_accuracy_m", "in [0, 1e4)", start_accuracy_m);
  }
  if (!(accuracy_growth_per_m >= 0 && accuracy_growth_per_m <= 1)) {
    return bad("accuracy_growth_per_m", "in [0, 1]", accuracy_growth_per_m);
  }
  if (!(handover_sigma_growth_per_m >= 0 && handover_sigma_growth_per_m <= 1)) {
    return bad("handover_sigma_growth_per_m", "in [0, 1]", handover_sigma_growth_per_m);
  }
  if (!(motion_accel_threshold_mps2 > 0 && motion_accel_threshold_mps2 < 50)) {
    return bad("motion_accel_threshold_mps2", "in (0, 50)", motion_accel_threshold_mps2);
  }
  if (heading_kf_restart_after_gated < 1) {
    return bad("heading_kf_restart_after_gated", ">= 1", heading_kf_restart_after_gated);
  }
  if (initial_heading_samples < 1 || initial_heading_samples > 10000) {
    return bad("initial_heading_samples", "in [1, 10000]", initial_heading_samples);
  }
  if (!(offset_mag_step_sigma_deg > 0 && offset_mag_step_sigma_deg <= 180)) {
    return bad("offset_mag_step_sigma_deg", "in (0, 180]", offset_mag_step_sigma_deg);
  }
  if (!(offset_attitude_step_sigma_deg > 0 && offset_attitude_step_sigma_deg <= 180)) {
    return bad("offset_attitude_step_sigma_deg", "in (0, 180]", offset_attitude_step_sigma_deg);
  }
  if (dr_min_bout_steps < 1 || dr_min_bout_steps > 8) {
    return bad("dr_min_bout_steps", "in [1, 8]", dr_min_bout_steps);
  }
  if (!(dr_first_step_scale >= 0.3 && dr_first_step_scale <= 1.0)) {
    return bad("dr_first_step_scale", "in [0.3, 1]", dr_first_step_scale);
  }
  if (!(dr_second_step_scale >= 0.3 && dr_second_step_scale <= 1.0)) {
    return bad("dr_second_step_scale", "in [0.3, 1]", dr_second_step_scale);
  }
  if (dr_bout_max_interval_ns < 100'000'000 || dr_bout_max_interval_ns > 5'000'000'000) {
    return bad("dr_bout_max_interval_ns", "in [1e8, 5e9]",
               static_cast<double>(dr_bout_max_interval_ns));
  }
  if (!(offset_evidence_floor_deg >= 0 && offset_evidence_floor_deg <= 90)) {
    return bad("offset_evidence_floor_deg", "in [0, 90]", offset_evidence_floor_deg);
  }
  if (!(offset_drift_deg_per_step >= 0 && offset_drift_deg_per_step <= 10)) {
    return bad("offset_drift_deg_per_step", "in [0, 10]", offset_drift_deg_per_step);
  }
  return Status::Ok();
}

Navigator::Navigator(const NavigatorOptions& options)
    : options_(options),
      steps_(options_.steps),
      heading_(options_.heading),
      step_length_(options_.step_length),
      detector_(options_.detect),
      heading_kf_(options_.heading_kf),
      ekf_(options_.ekf),
      floor_(*floor::FloorTracker::Create(options_.floor, 0)),
      three_half_cycles_ns_(
          3 * static_cast<int64_t>(std::llround(options_.steps.max_half_cycle_s * 1e9))),
      walk_axis_(options_.walk_axis),
      sin_max_top_edge_(std::sin(geo::DegToRad(options_.mag_heading.max_top_edge_elevation_deg))) {
  if (options_.declination_deg) {
    mag_reference_ = calib::MagneticReference::FixedDeclination(*options_.declination_deg);
  }
}

StatusOr<Navigator> Navigator::Create(const NavigatorOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return Navigator(options);
}

const std::optional<calib::MagCalibration>& Navigator::mag_calibration() const {
  return device_calibration_;
}

void Navigator::SetFrame(const geo::Geodetic& origin) { frame_.emplace(origin); }

void Navigator::SetStart(const StartPose& start) {
  start_ = start;
  SetFrame({start.lat_deg, start.lon_deg, start.alt_m});
  // Fixes taken before the start are superseded by it.
  pending_fixes_.clear();
  dr_.Reset(0.0, 0.0);
  SetDrAnchor(Eigen::Vector2d::Zero());
  dr_stepped_ = false;
  // The walker is at the start now: steps taken before it (still inside the
  // step detector) are not dead-reckoned from it.
  dr_anchor_t_ns_ = last_t_ns_;
  anchor_sigma_m_ = start.accuracy_m;
  distance_at_anchor_m_ = dr_.distance_m();
  // The walk's carrying position is learned anew: at its start the phone is
  // taken as held ahead (as when a door is photographed).
  walk_axis_.Reset();
  if (misalignment_rad_ != 0.0) TurnMagneticHeadings(-misalignment_rad_);
  misalignment_rad_ = 0.0;
  step_mag_sin_ = step_mag_cos_ = 0.0;
  step_mag_n_ = 0;
  step_mag_heading_rad_.reset();
  misalignment_established_ = false;
  carry_pivot_enu_.reset();
  carry_up_.reset();
  if (steps_.gravity().ready()) carry_up_ = steps_.gravity().up_unit();
  if (start.floor) (void)floor_.SetFloor(*start.floor);
  if (start.heading_deg) {
    SetAllHeadings(geo::DegToRad(*start.heading_deg), geo::DegToRad(5.0), last_t_ns_);
    heading_absolute_ = true;
    // A heading from outside the field (a door's corridor, the user): the
    // building's magnetic bias moves it only within the evidence floor.
    ResetOffset(geo::DegToRad(5.0), geo::DegToRad(options_.offset_evidence_floor_deg));
  }
  if (ekf_.initialised()) {
    // With the start's heading when it has one: the filter's own may be
    // anything from before the walk began.
    // The walker is at the start now: steps taken before (still inside the
    // step detector) do not move the filter.
    SeedEkf(last_t_ns_, 0.0, 0.0, start.accuracy_m,
            start.heading_deg ? geo::DegToRad(*start.heading_deg) : CurrentHeadingRad(),
            geo::DegToRad(start.heading_deg ? 5.0 : 10.0));
  }
  detector_.SetPosition(start.lat_deg, start.lon_deg);
  UpdateFieldModel(start.lat_deg, start.lon_deg, start.alt_m);
  matcher_heading_sigma_rad_ =
      geo::DegToRad(start.heading_deg ? options_.matcher_anchor_heading_sigma_deg
                                      : options_.matcher_heading_sigma_deg);
  LocateOnPlan(Eigen::Vector2d::Zero());
  place_anchored_ = true;
  if (start.indoors) detector_.SetMode(detect::Mode::kIndoor);
}

void Navigator::SetIndoorMap(std::shared_ptr<const map::IndoorMap> indoor_map) {
  indoor_map_ = std::move(indoor_map);
}

std::optional<int> Navigator::KnownFloor() const {
  if (floor_.estimate().initialised || (start_ && start_->floor)) return floor_.floor();
  return std::nullopt;
}

void Navigator::LocateOnPlan(const Eigen::Vector2d& enu_m) {
  matcher_.reset();
  plan_grid_.reset();
  plan_building_id_.clear();
  if (!indoor_map_ || !options_.map_matching || !frame_) return;
  const geo::Geodetic here = frame_->ToGeodetic({enu_m.x(), enu_m.y(), 0.0});
  const auto placed = indoor_map_->LocateOnPlan(here, KnownFloor());
  if (!placed) return;
  plan_grid_ = indoor_map_->WalkableOf(*placed->building, placed->level);
  if (!plan_grid_ || plan_grid_->empty()) return;
  plan_building_id_ = placed->building->id;
  plan_level_ = placed->level;
  plan_offset_m_ = Eigen::Vector2d(placed->position.east_m, placed->position.north_m) - enu_m;
  matcher_.emplace(plan_grid_.get(), options_.matcher);
  // Seeded at the first step from here, with the heading known by then.
}

void Navigator::MatchStep(const Eigen::Vector2d& before_enu_m, double length_m,
                          double heading_rad) {
  if (!matcher_) return;
  // A floor change (the barometer's) onto a level of the building with a
  // plan of its own: the particles go on on that level's plan (the building
  // frame is the same on every level), near the stairs, lifts and escalators
  // of the two levels if the map has any.
  if (const std::optional<int> floor = KnownFloor(); floor && *floor != plan_level_) {
    if (const map::Building* b = indoor_map_->FindBuilding(plan_building_id_)) {
      if (auto grid = indoor_map_->WalkableOf(*b, *floor); grid && !grid->empty()) {
        const auto links = indoor_map_->LevelLinks(*b, plan_level_, *floor, LevelMoveNow());
        plan_grid_ = std::move(grid);
        plan_level_ = *floor;
        matcher_->ChangeLevel(plan_grid_.get(), links);
      }
    }
  }
  if (!matcher_->active()) {
    const Eigen::Vector2d b = before_enu_m + plan_offset_m_;
    const double sigma = std::max(0.3, DrAccuracyM(before_enu_m));
    matcher_->Reset({b.x(), b.y()}, sigma, matcher_heading_sigma_rad_);
  }
  // The compass's evidence beside the walk's own offset: how far it would
  // turn the heading the matcher is given, never trusted beyond the
  // building's residual bias (offset_evidence_floor_deg) however much of it
  // was averaged.
  std::optional<map::MapMatcher::Compass> compass;
  if (const std::optional<double> evidence = offset_.evidence_rad()) {
    const double sigma =
        std::max(offset_.evidence_sigma_rad(), geo::DegToRad(options_.offset_evidence_floor_deg));
    if (std::isfinite(sigma)) {
      compass = map::MapMatcher::Compass{geo::WrapPi(*evidence - offset_applied_rad_), sigma};
    }
  }
  matcher_->SetCompass(compass);
  matcher_->Step(length_m, heading_rad);
}

map::LevelMove Navigator::LevelMoveNow() const {
  // Only what both logs have seen: steps are known a detector's latency late.
  const int64_t until = last_t_ns_ - StepLatencyNs();
  const int64_t from = until - options_.level_move_window_ns;
  const size_t hn = height_log_.size();
  int64_t moving_ns = 0;
  int64_t steps = 0;
  for (size_t k = 1; k < height_log_n_; ++k) {
    // Consecutive entries, oldest first.
    const auto& [t0, h0] = height_log_[(height_log_head_ + hn - height_log_n_ + k - 1) % hn];
    const auto& [t1, h1] = height_log_[(height_log_head_ + hn - height_log_n_ + k) % hn];
    if (t1 <= t0 || t0 < from || t1 > until) continue;
    const double dt_s = static_cast<double>(t1 - t0) * 1e-9;
    if (std::abs(h1 - h0) < options_.level_move_min_mps * dt_s) continue;
    moving_ns += t1 - t0;
    steps += step_length_.StepsUpTo(t1) - step_length_.StepsUpTo(t0);
  }
  if (moving_ns < options_.level_move_min_ns) return map::LevelMove::kAny;
  const double hz = static_cast<double>(steps) / (static_cast<double>(moving_ns) * 1e-9);
  if (hz >= options_.level_move_walked_hz) return map::LevelMove::kWalked;
  if (hz <= options_.level_move_rode_hz) return map::LevelMove::kRode;
  return map::LevelMove::kAny;
}

void Navigator::SetMagCalibration(const calib::MagCalibration& calibration) {
  if (calibration.Validate().ok()) {
    device_calibration_ = calibration;
    device_corrector_.reset();
  }
}

void Navigator::SetLearnedStepLength(double length_m, double confidence) {
  step_length_.SetLearned(length_m, confidence);
}

void Navigator::UpdateFieldModel(double lat_deg, double lon_deg, double alt_m) {
  // The expected field barely changes over a walk: refresh it only when the
  // position moved by more than ~10 km or the date became known.
  const bool moved = !field_model_set_ || std::abs(lat_deg - field_lat_deg_) > 0.1 ||
                     std::abs(lon_deg - field_lon_deg_) > 0.1;
  if (!moved && field_model_year_known_ == utc_known_) return;
  field_model_set_ = true;
  field_model_year_known_ = utc_known_;
  field_lat_deg_ = lat_deg;
  field_lon_deg_ = lon_deg;
  detector_.SetPositionForFieldModel(lat_deg, lon_deg, alt_m, decimal_year_);
  calib::MagneticReference wmm =
      calib::MagneticReference::FromWmm(lat_deg, lon_deg, alt_m, decimal_year_);
  if (options_.declination_deg) wmm.declination_deg = *options_.declination_deg;
  mag_reference_ = wmm;
  if (calibrator_) (void)calibrator_->SetReference(wmm.field_uT, wmm.dip_deg);
}

void Navigator::Advance(int64_t t_ns) {
  if (!started_) {
    started_ = true;
    next_tick_ns_ = t_ns + options_.update_period_ns;
    last_t_ns_ = t_ns;
    return;
  }
  if (t_ns > last_t_ns_) last_t_ns_ = t_ns;
  // Fixes no step followed within the detector's latency: the walker stood.
  if (!pending_fixes_.empty()) ReleaseFixes(last_t_ns_ - StepLatencyNs(), std::nullopt);
  while (t_ns >= next_tick_ns_) {
    OnTick(next_tick_ns_);
    next_tick_ns_ += options_.update_period_ns;
  }
}

int64_t Navigator::StepLatencyNs() const {
  // The filter's group delay, the extremum's confirmation (within a
  // half-cycle) and the step after the fix (within two half-cycles).
  return steps_.delay_ns() + three_half_cycles_ns_;
}

double Navigator::GyroSinceRad(int64_t t_ns) const {
  return have_gyro_ ? geo::WrapPi(heading_.heading_rad() - heading_.HeadingAt(t_ns)) : 0.0;
}

double Navigator::GyroSinceEkfStepRad() const {
  // From the reference kept at the step: the walker may have stood longer
  // than the gyro's history since.
  return have_ekf_gyro_ ? geo::WrapPi(heading_.heading_rad() - ekf_gyro_rad_) : 0.0;
}

void Navigator::UpdatePlaceVote() {
  if (!indoor_map_ || !options_.place_vote || !frame_) {
    detector_.SetPlace(detect::Vote::kUnusable, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  Eigen::Vector2d p(dr_.east_m(), dr_.north_m());
  if (UsingEkf()) {
    p = Eigen::Vector2d(ekf_.east_m(), ekf_.north_m());
  } else if (matcher_ && matcher_->active()) {
    p = Eigen::Vector2d(matcher_->Mean().east_m, matcher_->Mean().north_m) - plan_offset_m_;
  }
  const auto placed =
      indoor_map_->LocateOnPlan(frame_->ToGeodetic({p.x(), p.y(), 0.0}), KnownFloor());
  const auto grid = placed ? indoor_map_->WalkableOf(*placed->building, placed->level) : nullptr;
  if (!grid) {
    place_entered_ = false;
    detector_.SetPlace(detect::Vote::kUnusable, std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const double depth = grid->FootprintDepthM(placed->position.east_m, placed->position.north_m);
  // Entered once deep inside; near the walls (entrances) it says indoor only
  // for a walker who came from inside or was anchored there.
  // An anchor on the plan (a door, a surveyed start) puts the walker inside.
  if (depth >= options_.place_indoor_depth_m || (place_anchored_ && depth > 0.0)) {
    place_entered_ = true;
  }
  place_anchored_ = false;
  detector_.SetPlace(place_entered_ ? detect::Vote::kIndoor : detect::Vote::kUnusable, depth);
}

void Navigator::OnTick(int64_t t_ns) {
  if (const floor::FloorEstimate& fe = floor_.estimate(); fe.initialised) {
    // The median's half window and the low-pass: when the height was so.
    const int64_t lag_ns = static_cast<int64_t>(
        std::llround((options_.floor.median_window_s / 2 + options_.floor.lowpass_tau_s) * 1e9));
    height_log_[height_log_head_] = {t_ns - lag_ns, fe.raw_height_m};
    height_log_head_ = (height_log_head_ + 1) % height_log_.size();
    height_log_n_ = std::min(height_log_n_ + 1, height_log_.size());
  }
  const detect::Mode before = decision_.mode;
  UpdatePlaceVote();
  decision_ = detector_.Evaluate(t_ns);
  if (decision_.mode != before) OnModeChange(before, decision_.mode, t_ns);
  Emit(t_ns, NavUpdate::Trigger::kTick);
}

bool Navigator::UsingEkf() const {
  return options_.fusion == FusionLevel::kFull && ekf_.initialised() &&
         decision_.mode == detect::Mode::kOutdoor;
}

double Navigator::CurrentHeadingRad() const {
  if (UsingEkf()) return ekf_.heading_rad();
  const bool outdoor = decision_.mode == detect::Mode::kOutdoor;
  switch (options_.fusion) {
    case FusionLevel::kPdr:
      break;
    case FusionLevel::kPdrMagnetic:
      // The mean over the last step: a single sample is taken at the same
      // phase of every step, where the gait's own accelerations tilt the
      // gravity estimate the same way, and its error would not average.
      if (step_mag_heading_rad_) return *step_mag_heading_rad_;
      if (have_mag_heading_) return last_mag_heading_rad_;
      break;
    case FusionLevel::kHeadingKf:
    case FusionLevel::kFull:
      // Indoors the magnetometer is disturbed: the gated gyro heading carries
      // on from the last filtered heading (paper section III).
      if ((outdoor || !have_gyro_) && heading_kf_.initialised()) return HeadingKfNowRad();
      break;
  }
  if (!have_gyro_ && have_mag_heading_) return last_mag_heading_rad_;
  return heading_.heading_rad();
}

double Navigator::HeadingKfNowRad() const {
  // The filter is predicted at the steps' reports: the gyro has turned since.
  const double since = have_gyro_ && have_integrated_
                           ? geo::WrapPi(heading_.heading_rad() - last_integrated_rad_)
                           : 0.0;
  return heading_kf_.heading_rad() + since;
}

void Navigator::SetGyroHeading(double heading_rad, bool carry_turn) {
  // Keep the turn accumulated since the last step in the filters' control
  // input across the jump.
  const double pending =
      have_integrated_ ? geo::WrapPi(heading_.heading_rad() - last_integrated_rad_) : 0.0;
  const double before = heading_.heading_rad();
  if (carry_turn) {
    heading_.ShiftHeadingTo(heading_rad);
  } else {
    heading_.SetHeading(heading_rad);
  }
  if (have_integrated_) last_integrated_rad_ = heading_.heading_rad() - pending;
  // The history moves with the heading: so does the EKF's reference in it.
  if (have_ekf_gyro_) ekf_gyro_rad_ += geo::WrapPi(heading_.heading_rad() - before);
  if (dr_stepped_) dr_gyro_rad_ += geo::WrapPi(heading_.heading_rad() - before);
}

void Navigator::SetAllHeadings(double heading_rad, double sigma_rad, int64_t t_ns) {
  SetGyroHeading(heading_rad);
  if (options_.fusion >= FusionLevel::kHeadingKf) {
    (void)heading_kf_.Initialise(t_ns, heading_rad, sigma_rad * sigma_rad);
  }
  heading_known_ = true;
}

double Navigator::DrAccuracyM(const Eigen::Vector2d& p) const {
  // The anchor's own uncertainty; the displacement since it turned by the
  // offset's uncertainty (across) and stretched by the step length's (along);
  // what neither explains (heading drift within the walk, missed or false
  // steps) grows with the distance walked.
  const double d = (p - dr_anchor_enu_).norm();
  const double walked = std::max(0.0, dr_.distance_m() - distance_at_anchor_m_);
  // The offset's own sigma, but never below what a walk's magnetic evidence
  // can give: its errors are the building's, correlated over the whole walk.
  const double theta = offset_.known() ? std::clamp(offset_.sigma_rad(), geo::DegToRad(5.0), 1.0)
                       : heading_absolute_ ? geo::DegToRad(10.0)
                                           : 1.0;
  const double across = d * theta;
  const double along = d * step_length_.relative_sigma();
  const double rest = options_.accuracy_growth_per_m * walked;
  return std::sqrt(anchor_sigma_m_ * anchor_sigma_m_ + across * across + along * along +
                   rest * rest);
}

double Navigator::StepLengthNowM() const {
  // Outdoors GNSS is about to calibrate the step (Table II) and the paper's
  // constant stands in until then; indoors nothing may ever calibrate it and
  // the cadence is the best evidence there is.
  if (decision_.mode == detect::Mode::kOutdoor) return step_length_.step_length_m();
  return step_length_.step_length_at_cadence_m(
      cadence_ns_ > 0 ? 1e9 / static_cast<double>(cadence_ns_) : 0.0);
}

bool Navigator::OffsetLearning() const {
  // Only where dead reckoning runs on the gated gyro (CurrentHeadingRad).
  return options_.learn_heading_offset && options_.fusion >= FusionLevel::kHeadingKf &&
         have_gyro_ && !UsingEkf() &&
         !(decision_.mode == detect::Mode::kOutdoor && heading_kf_.initialised());
}

double Navigator::GyroFrameHeadingNowRad() const {
  // The gated heading with the running block's rotation (which the magnetic
  // heading already shows), less the offset already applied to it.
  return heading_.heading_rad() + heading_.pending_rotation_rad() - offset_applied_rad_;
}

void Navigator::SetDrAnchor(const Eigen::Vector2d& enu_m) {
  dr_anchor_enu_ = enu_m;
  ++dr_anchor_id_;
}

void Navigator::ResetOffset(std::optional<double> sigma_rad, double evidence_floor_rad) {
  // The gyro heading is the anchor's: the frame's offset is 0 (known to
  // sigma_rad), and the path turns about the anchor from now on.
  offset_.Reset(sigma_rad ? std::optional<double>(0.0) : std::nullopt, sigma_rad.value_or(0.0),
                evidence_floor_rad);
  offset_applied_rad_ = 0.0;
  ++dr_anchor_id_;
  off_mag_sin_ = off_mag_cos_ = off_mag_w_ = 0.0;
  off_mag_n_ = 0;
  off_att_sin_ = off_att_cos_ = 0.0;
  off_att_n_ = 0;
}

void Navigator::LearnOffsetAtStep() {
  const bool learning = heading_absolute_ && OffsetLearning();
  if (learning && (off_mag_n_ > 0 || off_att_n_ > 0)) {
    const double drift = geo::DegToRad(options_.offset_drift_deg_per_step);
    offset_.Predict(drift * drift);
    if (off_mag_n_ > 0 && off_mag_w_ > 1e-3 * off_mag_n_) {
      // Quality: the samples' mean weight, and how steady the implied offset
      // stayed over the step (a field that turns with the phone, against the
      // gyro, is no compass: quasi-static field detection).
      const double r = std::clamp(std::hypot(off_mag_sin_, off_mag_cos_) / off_mag_w_, 1e-9, 1.0);
      const double q = off_mag_w_ / off_mag_n_;
      const double base = geo::DegToRad(options_.offset_mag_step_sigma_deg);
      const double sigma = std::sqrt(base * base / q - 2.0 * std::log(r));
      offset_.Add(std::atan2(off_mag_sin_, off_mag_cos_), sigma);
    }
    if (off_att_n_ > 0) {
      const double r = std::clamp(std::hypot(off_att_sin_, off_att_cos_) / off_att_n_, 1e-9, 1.0);
      const double base = geo::DegToRad(options_.offset_attitude_step_sigma_deg);
      offset_.Add(std::atan2(off_att_sin_, off_att_cos_),
                  std::sqrt(base * base - 2.0 * std::log(r)));
    }
    const double delta = geo::WrapPi(offset_.offset_rad() - offset_applied_rad_);
    if (delta != 0.0) {
      // The whole path since the anchor turns with the estimate.
      dr_.RotateAbout(dr_anchor_enu_.x(), dr_anchor_enu_.y(), delta);
      dr_heading_rad_ += delta;
      SetGyroHeading(heading_.heading_rad() + delta, /*carry_turn=*/true);
      offset_applied_rad_ += delta;
      if (matcher_ && matcher_->active()) matcher_->HeadingTurned(delta);
    }
  }
  off_mag_sin_ = off_mag_cos_ = off_mag_w_ = 0.0;
  off_mag_n_ = 0;
  off_att_sin_ = off_att_cos_ = 0.0;
  off_att_n_ = 0;
}

void Navigator::TurnMagneticHeadings(double delta_rad) {
  // What the phone's axis said since the last step is turned into the
  // walker's heading like what comes from now on.
  auto turn = [delta_rad](double* sin_sum, double* cos_sum) {
    const double c = std::cos(delta_rad), s = std::sin(delta_rad);
    const double x = *cos_sum * c - *sin_sum * s, y = *sin_sum * c + *cos_sum * s;
    *cos_sum = x;
    *sin_sum = y;
  };
  FoldMagHeadings();
  mag_unfolded_n_ = 0;
  turn(&mag_sin_, &mag_cos_);
  turn(&off_mag_sin_, &off_mag_cos_);
  turn(&off_att_sin_, &off_att_cos_);
  turn(&init_sin_, &init_cos_);
  turn(&step_mag_sin_, &step_mag_cos_);
  if (step_mag_heading_rad_) {
    step_mag_heading_rad_ = pdr::WrapTwoPi(*step_mag_heading_rad_ + delta_rad);
  }
  if (have_mag_heading_) last_mag_heading_rad_ = pdr::WrapTwoPi(last_mag_heading_rad_ + delta_rad);
}

void Navigator::UpdateCarryMisalignment() {
  // Where the phone was last seen tilting into another pose (the dead-reckoned
  // position at the first step after it): a change of carrying position.
  const Eigen::Vector3d& up = steps_.gravity().up_unit();
  // A tilt undone (a glance at the screen) is forgotten; outdoors the filter,
  // not dead reckoning, has the position.
  if (carry_up_) {
    const bool tilted = carry_up_->dot(up) < std::cos(geo::kPi / 4);
    if (!tilted || UsingEkf()) {
      carry_pivot_enu_.reset();
    } else if (!carry_pivot_enu_) {
      carry_pivot_enu_ = Eigen::Vector2d(dr_.east_m(), dr_.north_m());
    }
  }
  if (!carry_up_ && steps_.gravity().ready()) carry_up_ = up;
  const std::optional<double> m = walk_axis_.misalignment_rad();
  if (!m || !have_gyro_ || options_.fusion < FusionLevel::kHeadingKf) return;
  // Small angles are a phone held ahead, and so are angles near 180 deg: the
  // axis is sure, its sign less so (the hand's own swing can turn the phase
  // round; on some ILC 2020 walks the strides agree on a phone held
  // backwards). The applied angle changes only by a clear amount (the
  // strides' scatter is 5-20 deg).
  const double angle = std::abs(*m);
  const double target = angle >= geo::DegToRad(options_.carry_min_misalignment_deg) &&
                                angle <= geo::DegToRad(options_.carry_max_misalignment_deg)
                            ? *m
                            : 0.0;
  const double delta = geo::WrapPi(target - misalignment_rad_);
  if (std::abs(delta) < geo::DegToRad(30.0)) return;
  misalignment_rad_ = target;
  ++stats_.carry_changes;
  TurnMagneticHeadings(delta);
  const bool first = !misalignment_established_;
  misalignment_established_ = true;
  const std::optional<Eigen::Vector2d> pivot = carry_pivot_enu_;
  carry_pivot_enu_.reset();
  carry_up_ = up;
  // Which headings followed the phone's axis so far, and so turn now, is
  // read from the compass: a heading nearer the compass' walking direction
  // than its phone axis' is the walker's already (a start's heading, a
  // filter that held it). Where no tilt into another pose was seen (since
  // the start or the last carry change), the compass is the walk's magnetic
  // evidence since the anchor (the walk-level offset's, in the terms of the
  // misalignment applied so far), not the last heading, which a disturbed
  // field can put 50 deg off (a simulated swinging hand at the demo campus'
  // door 103). Outdoors that evidence is the last indoor stretch's (the
  // offset learns indoors only).
  double walker = last_mag_heading_rad_;
  if (!pivot) {
    if (const std::optional<double> e = offset_.evidence_rad()) {
      walker = pdr::WrapTwoPi(*e + GyroFrameHeadingNowRad() + delta);
    }
  }
  auto phones = [&](double heading_rad) {
    return !have_mag_heading_ || std::abs(geo::WrapPi(heading_rad + delta - walker)) <
                                     std::abs(geo::WrapPi(heading_rad - walker));
  };
  if (decision_.mode == detect::Mode::kOutdoor) {
    // Outdoors the filters' headings follow the magnetic heading.
    if (ekf_.initialised() && phones(ekf_.state()(filter::kHeading))) {
      filter::OutdoorState x = ekf_.state();
      x(filter::kHeading) = pdr::WrapTwoPi(x(filter::kHeading) + delta);
      if (!ekf_.Initialise(ekf_.t_ns(), x, ekf_.covariance()).ok()) ++stats_.filter_failures;
    }
  }
  // The heading filter follows the magnetic heading outdoors and the gyro
  // indoors (the one that seeds the outdoor filter at the next hand-over).
  auto turn_kf = [this](double by_rad) {
    if (!heading_kf_.initialised() || by_rad == 0.0) return;
    (void)heading_kf_.Initialise(heading_kf_.t_ns(),
                                 pdr::WrapTwoPi(heading_kf_.heading_rad() + by_rad),
                                 heading_kf_.variance_rad2());
  };
  if (heading_kf_.initialised() && phones(heading_kf_.heading_rad()) &&
      (decision_.mode == detect::Mode::kOutdoor || (first && !pivot))) {
    turn_kf(delta);
  }
  const double gyro_now = heading_.heading_rad() + heading_.pending_rotation_rad();
  if (first && !pivot) {
    if (!phones(gyro_now)) {
      // Dead reckoning walks the walker's way: only the evidence turns.
      offset_.TurnEvidence(delta);
      return;
    }
    // Carried so since the start (the phone has not tilted much): the whole
    // walk since the anchor went along the phone's axis; it turns with the
    // offset's prior and evidence.
    offset_.TurnEvidence(delta, /*with_prior=*/true);
    return;
  }
  // The phone moved to another carrying position (a pocket after the door's
  // photo, a later change). Turned about the vertical only (held sideways),
  // the gyro followed the phone: the walk is delta off. Tilted into another
  // pose, the heading axis itself changed and the gyro's turn says little:
  // the compass gives the walker's heading (this step's samples, else the
  // last one). Either way the path since the change turns with it.
  double correction = delta;
  if (pivot && have_mag_heading_) {
    const double compass =
        off_mag_n_ > 0 ? std::atan2(off_mag_sin_, off_mag_cos_) + GyroFrameHeadingNowRad() : walker;
    correction = geo::WrapPi(compass - gyro_now);
  }
  if (decision_.mode != detect::Mode::kOutdoor) turn_kf(correction);
  const Eigen::Vector2d about = pivot.value_or(Eigen::Vector2d(dr_.east_m(), dr_.north_m()));
  dr_.RotateAbout(about.x(), about.y(), correction);
  dr_heading_rad_ += correction;
  SetGyroHeading(heading_.heading_rad() + correction, /*carry_turn=*/true);
  if (matcher_ && matcher_->active()) matcher_->HeadingTurned(correction);
}

void Navigator::SeedEkf(int64_t t_ns, double east_m, double north_m, double sigma_m,
                        double heading_rad, double heading_sigma_rad) {
  const double sl = step_length_.step_length_m();
  const double sl_sigma = std::max(0.02, sl * step_length_.relative_sigma());
  const Status s = ekf_.Initialise(t_ns, east_m, north_m, sl, heading_rad,
                                   filter::OutdoorEkf::DiagonalCovariance(
                                       std::max(sigma_m, 0.5), std::max(sigma_m, 0.5), sl_sigma,
                                       std::max(heading_sigma_rad, geo::DegToRad(2.0))));
  if (!s.ok()) ++stats_.filter_failures;
  gnss_gated_in_row_ = 0;
  // Steps taken before t_ns are in the seed's position already.
  ekf_anchor_t_ns_ = t_ns;
  ekf_last_step_t_ns_ = t_ns;
  ekf_stepped_ = false;
  ekf_walking_ = false;
  have_ekf_gyro_ = have_gyro_;
  if (have_gyro_) ekf_gyro_rad_ = heading_.HeadingAt(t_ns);
}

void Navigator::OnModeChange(detect::Mode from, detect::Mode to, int64_t t_ns) {
  const bool was_outdoor = from == detect::Mode::kOutdoor;
  const bool is_outdoor = to == detect::Mode::kOutdoor;
  if (was_outdoor && !is_outdoor) {
    // Dead reckoning continues from the fused state.
    if (ekf_.initialised()) {
      // From the state at the EKF's last step, which dead reckoning continues
      // from; the fixes still waiting for their step are outdoor evidence no
      // longer believed.
      pending_fixes_.clear();
      dr_.Reset(ekf_.east_m(), ekf_.north_m());
      SetDrAnchor(Eigen::Vector2d(ekf_.east_m(), ekf_.north_m()));
      // With the filter's last step as dead reckoning's: the output carried
      // forward from there goes on as it was.
      dr_stepped_ =
          ekf_stepped_ && ekf_.t_ns() == ekf_last_step_t_ns_ && (!have_gyro_ || have_ekf_gyro_);
      dr_last_step_t_ns_ = ekf_last_step_t_ns_;
      dr_walking_ = ekf_walking_;
      dr_step_length_m_ = ekf_.step_length_m();
      dr_heading_rad_ = ekf_.heading_rad();
      dr_gyro_rad_ = ekf_gyro_rad_;
      anchor_sigma_m_ = ekf_.position_sigma_m();
      distance_at_anchor_m_ = 0.0;
      SetGyroHeading(ekf_.heading_rad() + GyroSinceEkfStepRad(), /*carry_turn=*/true);
      // The filter's heading and its uncertainty are the offset's prior.
      ResetOffset(std::sqrt(std::max(ekf_.covariance()(filter::kHeading, filter::kHeading), 1e-6)));
      matcher_heading_sigma_rad_ = geo::DegToRad(options_.matcher_anchor_heading_sigma_deg);
      LocateOnPlan(Eigen::Vector2d(ekf_.east_m(), ekf_.north_m()));
      ekf_.Clear();
    } else if (heading_kf_.initialised()) {
      SetGyroHeading(HeadingKfNowRad(), /*carry_turn=*/true);
      SetDrAnchor(Eigen::Vector2d(dr_.east_m(), dr_.north_m()));
      ResetOffset(heading_kf_.sigma_rad());
    }
  } else if (!was_outdoor && is_outdoor) {
    // The outdoor filter takes every step (it has GNSS to keep it honest):
    // the steps of a bout still held are walked before it starts from here.
    WalkHeldSteps();
    bout_len_ = 0;
    if (options_.fusion == FusionLevel::kFull && frame_ && heading_known_) {
      const double sigma = anchor_sigma_m_ + options_.handover_sigma_growth_per_m *
                                                 (dr_.distance_m() - distance_at_anchor_m_);
      // Where the dead-reckoned position is: at the last reported step, or
      // (the walker stood) the earliest time a step may still be reported.
      const int64_t at_ns =
          have_step_ ? std::clamp(last_step_t_ns_, t_ns - StepLatencyNs(), t_ns) : t_ns;
      Eigen::Vector2d p(dr_.east_m(), dr_.north_m());
      if (matcher_ && matcher_->active()) {
        p = Eigen::Vector2d(matcher_->Mean().east_m, matcher_->Mean().north_m) - plan_offset_m_;
      }
      SeedEkf(at_ns, p.x(), p.y(), sigma, CurrentHeadingRad() - GyroSinceRad(at_ns),
              geo::DegToRad(15.0));
    }
  }
}

void Navigator::OnStep(const pdr::StepEvent& e) {
  const int64_t t = std::max(e.t_ns, last_t_ns_);
  step_length_.OnStep(e.t_ns);
  // The walker kept walking since the last step (no stop in between).
  const int64_t interval = e.t_ns - last_step_t_ns_;
  const bool continuing = have_step_ && interval <= options_.ekf.max_step_interval_ns;
  const bool after_pause = !have_step_ || interval > options_.dr_bout_max_interval_ns;
  if (have_step_) {
    // The cadence the output is carried forward at: single intervals jitter
    // by a good fraction of a step (the detector times the extremum of a
    // noisy swing), so a short average of the walking ones.
    if (interval > 0 && continuing) {
      const int64_t min_ns = std::llround(2.0 * options_.steps.min_half_cycle_s * 1e9);
      const double x = static_cast<double>(std::max(interval, min_ns));
      cadence_ns_ = cadence_ns_ > 0 ? std::llround(0.7 * static_cast<double>(cadence_ns_) + 0.3 * x)
                                    : static_cast<int64_t>(x);
    } else {
      cadence_ns_ = 0;  // the walker had stopped
    }
  }
  // The magnetic heading over this step (kPdrMagnetic): not over a stop
  // before it, where the walker may have turned on the spot.
  if (step_mag_n_ > 0 && continuing) {
    step_mag_heading_rad_ = CircularMean(step_mag_sin_, step_mag_cos_);
  } else {
    step_mag_heading_rad_.reset();
  }
  step_mag_sin_ = step_mag_cos_ = 0.0;
  step_mag_n_ = 0;
  have_step_ = true;
  last_step_t_ns_ = e.t_ns;
  if (options_.carry_misalignment) {
    (void)walk_axis_.OnStep(e.t_ns);
    UpdateCarryMisalignment();
  }
  // The gyro's heading change since the previous step, through the eq. (7)
  // gate so that gyro bias does not drift the filters while walking straight:
  // their control input (eq. 16).
  double dpsi = 0.0;
  if (have_gyro_) {
    const double now = heading_.heading_rad();
    if (have_integrated_) dpsi = geo::WrapPi(now - last_integrated_rad_);
    last_integrated_rad_ = now;
    have_integrated_ = true;
  }
  if (options_.fusion >= FusionLevel::kHeadingKf && heading_kf_.initialised()) {
    if (!heading_kf_.Predict(t, dpsi).ok()) ++stats_.filter_failures;
    if (mag_n_ > 0 && decision_.mode == detect::Mode::kOutdoor) {
      FoldMagHeadings();
      filter::ScalarMeasurement m;
      m.t_ns = t;
      m.value = CircularMean(mag_sin_, mag_cos_);
      const double sigma = geo::DegToRad(options_.mag_heading_sigma_deg);
      m.variance = sigma * sigma;
      (void)heading_kf_.Update(m);
      // A filter started from a wrong heading would take minutes to accept
      // the magnetometer through its gate: after a run of gated but trusted
      // readings outdoors, restart it on them.
      if (heading_kf_.consecutive_gated() >= options_.heading_kf_restart_after_gated) {
        (void)heading_kf_.Initialise(t, m.value, m.variance);
        SetGyroHeading(m.value);
        ++stats_.heading_restarts;
      }
    }
  }
  mag_sin_ = mag_cos_ = 0.0;
  mag_n_ = 0;
  mag_unfolded_n_ = 0;
  LearnOffsetAtStep();

  if (UsingEkf()) {
    EkfStep(e.t_ns);
  } else if (heading_known_) {
    DrStepInBout(e.t_ns, after_pause);
  }
  Emit(t, NavUpdate::Trigger::kStep);
}

void Navigator::FoldMagHeadings() {
  for (size_t i = 0; i < mag_unfolded_n_; ++i) {
    mag_sin_ += std::sin(mag_unfolded_rad_[i]);
    mag_cos_ += std::cos(mag_unfolded_rad_[i]);
  }
  mag_unfolded_n_ = 0;
}

void Navigator::DrStepInBout(int64_t step_t_ns, bool after_pause) {
  const int min_steps = options_.dr_min_bout_steps;
  if (min_steps <= 1) {
    DrStep(step_t_ns);
    return;
  }
  // A step far from the one before starts a new bout; the steps of a bout
  // that never reached min_steps (a visitor shifting on the spot, the phone
  // handled at an exhibit) are not walked.
  const bool continues = bout_len_ > 0 && step_t_ns > bout_last_t_ns_ &&
                         step_t_ns - bout_last_t_ns_ <= options_.dr_bout_max_interval_ns;
  if (!continues) {
    bout_len_ = 0;
    bout_pending_n_ = 0;
    bout_from_rest_ = after_pause;
  }
  bout_last_t_ns_ = step_t_ns;
  ++bout_len_;
  if (bout_len_ < min_steps) {
    bout_pending_t_ns_[bout_pending_n_++] = step_t_ns;
    return;
  }
  // The bout is walking: its held steps first, at their own times.
  WalkHeldSteps();
  DrStep(step_t_ns, BoutStepScale(static_cast<size_t>(bout_len_ - 1)));
}

double Navigator::BoutStepScale(size_t index) const {
  if (!bout_from_rest_) return 1.0;
  switch (index) {
    case 0:
      return options_.dr_first_step_scale;
    case 1:
      return options_.dr_second_step_scale;
    default:
      return 1.0;
  }
}

void Navigator::WalkHeldSteps() {
  for (size_t i = 0; i < bout_pending_n_; ++i) DrStep(bout_pending_t_ns_[i], BoutStepScale(i));
  bout_pending_n_ = 0;
}

void Navigator::DrStep(int64_t step_t_ns, double scale) {
  if (options_.compensate_step_latency && step_t_ns < dr_anchor_t_ns_) return;
  // The heading the walker had at the step: a heading carried by the gyro
  // (gated, or the heading filter's, whose control input it is) less the
  // rotation since; the magnetic heading alone has no history.
  const bool from_gyro =
      have_gyro_ && !(options_.fusion == FusionLevel::kPdrMagnetic && have_mag_heading_);
  const bool timed = options_.compensate_step_latency && from_gyro;
  const double heading_rad = CurrentHeadingRad() - (timed ? GyroSinceRad(step_t_ns) : 0.0);
  const double length_m = StepLengthNowM() * scale;
  const Eigen::Vector2d before(dr_.east_m(), dr_.north_m());
  dr_.Step(length_m, heading_rad);
  MatchStep(before, length_m, heading_rad);
  if (dr_stepped_) {
    const int64_t interval = step_t_ns - dr_last_step_t_ns_;
    dr_walking_ = interval > 0 && interval <= options_.ekf.max_step_interval_ns;
  }
  dr_stepped_ = timed;
  dr_last_step_t_ns_ = step_t_ns;
  dr_step_length_m_ = length_m;
  dr_heading_rad_ = heading_rad;
  if (timed) dr_gyro_rad_ = heading_.HeadingAt(step_t_ns);
}

void Navigator::EkfStep(int64_t step_t_ns) {
  // Before the seed: its position holds the step already.
  if (step_t_ns < ekf_anchor_t_ns_) return;
  const int64_t t = std::max(step_t_ns, ekf_.t_ns());
  // The fixes taken before the step first, at their fraction of it.
  ReleaseFixes(t, t);
  double u = 0.0;
  if (have_gyro_) {
    const double then = heading_.HeadingAt(t);
    if (have_ekf_gyro_) u = geo::WrapPi(then - ekf_gyro_rad_);
    ekf_gyro_rad_ = then;
    have_ekf_gyro_ = true;
  }
  if (ekf_stepped_) {
    const int64_t interval = t - ekf_last_step_t_ns_;
    // Longer than a slow step: the walker had stopped, the cadence is unknown.
    ekf_walking_ = interval > 0 && interval <= options_.ekf.max_step_interval_ns;
  }
  if (!ekf_.Predict(t, u).ok()) ++stats_.filter_failures;
  ekf_stepped_ = true;
  ekf_last_step_t_ns_ = t;
  if (heading_kf_.initialised()) {
    // The heading filter runs on the steps' reports: its heading is the
    // present one, the step's is that less the gyro's rotation since.
    filter::ScalarMeasurement m = heading_kf_.AsMeasurement();
    m.t_ns = t;
    m.value = pdr::WrapTwoPi(m.value - GyroSinceRad(t));
    (void)ekf_.UpdateHeading(m);
  }
  if (step_length_.calibrated()) {
    filter::ScalarMeasurement m;
    m.t_ns = t;
    m.value = step_length_.step_length_m();
    const double sigma = std::max(0.005, m.value * step_length_.relative_sigma());
    m.variance = sigma * sigma;
    (void)ekf_.UpdateStepLength(m);
  }
}

void Navigator::ReleaseFixes(int64_t t_ns, std::optional<int64_t> next_step_t_ns) {
  size_t n = 0;
  while (n < pending_fixes_.size() && pending_fixes_[n].t_ns <= t_ns) ++n;
  if (n == 0) return;
  // Copied out first: applying one may re-seed the filter, which keeps the rest.
  const std::vector<PendingFix> due(pending_fixes_.begin(),
                                    pending_fixes_.begin() + static_cast<long>(n));
  pending_fixes_.erase(pending_fixes_.begin(), pending_fixes_.begin() + static_cast<long>(n));
  for (const PendingFix& f : due) ApplyFix(f, next_step_t_ns);
}

void Navigator::ApplyFix(const PendingFix& f, std::optional<int64_t> next_step_t_ns) {
  if (!UsingEkf()) return;
  filter::PositionMeasurement m;
  m.t_ns = f.t_ns;
  m.value_m = f.enu_m;
  m.covariance_m2 = f.cov_m2;
  // Where the walker was relative to the filter's last step: the fraction of
  // the step that followed it, or (no step followed in time) standing there.
  double fraction = 0.0;
  if (next_step_t_ns && ekf_stepped_ && ekf_.t_ns() == ekf_last_step_t_ns_ &&
      f.t_ns >= ekf_last_step_t_ns_ && *next_step_t_ns > ekf_last_step_t_ns_ &&
      *next_step_t_ns - ekf_last_step_t_ns_ <= options_.ekf.max_update_time_offset_ns) {
    fraction = std::clamp(static_cast<double>(f.t_ns - ekf_last_step_t_ns_) /
                              static_cast<double>(*next_step_t_ns - ekf_last_step_t_ns_),
                          0.0, 1.0);
  } else if (f.t_ns > ekf_.t_ns()) {
    (void)ekf_.Hold(f.t_ns);
  }
  const filter::UpdateResult r = ekf_.UpdateGnss(m, fraction);
  if (r.applied()) {
    ++stats_.gnss_applied;
    gnss_gated_in_row_ = 0;
  } else if (r.gated()) {
    ++stats_.gnss_gated;
    if (++gnss_gated_in_row_ >= options_.gnss_reseed_after_gated) {
      // GNSS has disagreed beyond the gate for a while: the dead-reckoned
      // track drifted, so the evidence supports the jump.
      ++stats_.ekf_reseeds;
      const int64_t at_ns = std::max(f.t_ns, ekf_.t_ns());
      const double heading_rad =
          ekf_.heading_rad() +
          (have_ekf_gyro_ ? geo::WrapPi(heading_.HeadingAt(at_ns) - ekf_gyro_rad_) : 0.0);
      SeedEkf(at_ns, f.enu_m.x(), f.enu_m.y(), f.sigma_m, heading_rad,
              std::sqrt(std::max(ekf_.covariance()(filter::kHeading, filter::kHeading), 1e-6)));
    }
  } else if (r.numerical_failure()) {
    ++stats_.filter_failures;
  }
}

Eigen::Vector2d Navigator::CarriedForward(int64_t t_ns, int64_t base_ns, int64_t interval_ns,
                                          double step_length_m, double heading_rad,
                                          double base_gyro_rad, Eigen::Vector2d p) const {
  if (!options_.compensate_step_latency || interval_ns <= 0 || !have_motion_ || t_ns <= base_ns) {
    return p;
  }
  // No step reported for longer than the detector's latency and a step: the
  // walker stopped at the last one.
  const int64_t latency_ns = StepLatencyNs();
  if (t_ns - base_ns > latency_ns + interval_ns) return p;
  // Walking up to the last time the phone moved like a walker's (within a
  // fraction of a step: the acceleration passes through quiet phases).
  const int64_t quiet_ns = std::min<int64_t>(interval_ns, 400'000'000);
  const int64_t until_ns = t_ns - last_motion_t_ns_ <= quiet_ns ? t_ns : last_motion_t_ns_;
  const int64_t walk_ns = std::min(until_ns - base_ns, latency_ns);
  if (walk_ns <= 0) return p;
  const double speed_mps = step_length_m / (static_cast<double>(interval_ns) * 1e-9);
  // Along the gyro heading, in pieces of at most 0.1 s.
  const int pieces = static_cast<int>(std::min<int64_t>(30, walk_ns / 100'000'000 + 1));
  const double piece_s = static_cast<double>(walk_ns) * 1e-9 / pieces;
  // Walking straight, every piece has the same heading: its sine and cosine
  // are computed once (same bits, so -0 and +0 are not taken for each other).
  bool have_h = false;
  uint64_t last_h_bits = 0;
  double sin_h = 0.0, cos_h = 0.0;
  for (int i = 0; i < pieces; ++i) {
    const int64_t mid_ns =
        base_ns + static_cast<int64_t>((i + 0.5) * static_cast<double>(walk_ns) / pieces);
    const double h =
        heading_rad + (have_gyro_ ? geo::WrapPi(heading_.HeadingAt(mid_ns) - base_gyro_rad) : 0.0);
    if (!have_h || std::bit_cast<uint64_t>(h) != last_h_bits) {
      sin_h = std::sin(h);
      cos_h = std::cos(h);
      last_h_bits = std::bit_cast<uint64_t>(h);
      have_h = true;
    }
    p.x() += speed_mps * piece_s * sin_h;
    p.y() += speed_mps * piece_s * cos_h;
  }
  return p;
}

void Navigator::Add(const AccelSample& s) {
  if (!Finite(s.accel_mps2)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.accel;
  Advance(s.t_ns);
  steps_.Add(s, [this](const pdr::StepEvent& e) { OnStep(e); });
  // Only while walking (a step in the last 3 s, a stride's longest span plus
  // the detector's latency): a stride's samples all come after its first step.
  if (options_.carry_misalignment && have_step_ && s.t_ns - last_step_t_ns_ < 3'000'000'000 &&
      steps_.gravity().ready() && heading_.attitude_initialized()) {
    // In the navigation frame (north, east, down) of the gyro's attitude:
    // the phone's own rotation within the stride does not leak gravity into
    // the horizontal. The heading axis as calib::HeadingAxis picks it: the
    // top edge (body x), or for an upright phone up x (Android x = body y).
    const Eigen::Matrix3d c_n_b = heading_.attitude().C_n_b();  // rows: the body axes in n
    const Eigen::Vector3d a_b = pdr::AndroidToBody(s.accel_mps2);
    const Eigen::Vector3d a_n = c_n_b.row(0).transpose() * a_b.x() +
                                c_n_b.row(1).transpose() * a_b.y() +
                                c_n_b.row(2).transpose() * a_b.z();
    double fn, fe;
    if (std::abs(steps_.gravity().up_unit().y()) > sin_max_top_edge_) {
      // up = -z_n: (up x y_b) = (y_b.e, -y_b.n, 0) in north, east.
      fn = c_n_b(1, 1);
      fe = -c_n_b(1, 0);
    } else {
      fn = c_n_b(0, 0);
      fe = c_n_b(0, 1);
    }
    const double h = std::sqrt(fn * fn + fe * fe);
    if (h > 1e-6) {
      fn /= h;
      fe /= h;
      // Right of forward seen from above: (-fe, fn) in north, east. The
      // rotation for the lever arm of a swinging phone, in the body frame.
      const pdr::WalkAxisEstimator::Rotation rotation{
          heading_.last_rate_b_radps(), fn * c_n_b.col(0) + fe * c_n_b.col(1), -c_n_b.col(2)};
      walk_axis_.AddLevel(s.t_ns, a_n.x() * fn + a_n.y() * fe, -a_n.x() * fe + a_n.y() * fn,
                          -a_n.z(), rotation);
    }
  }
  if (steps_.gravity().ready() && (s.accel_mps2 - steps_.gravity().gravity_mps2()).norm() >
                                      options_.motion_accel_threshold_mps2) {
    have_motion_ = true;
    last_motion_t_ns_ = std::max(last_motion_t_ns_, s.t_ns);
  }
}

void Navigator::Add(const GyroSample& s) {
  if (!Finite(s.gyro_radps)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.gyro;
  Advance(s.t_ns);
  if (!have_gyro_) {
    have_gyro_ = true;
    heading_known_ = true;  // relative to the walk's start until an absolute reference comes
  }
  heading_.AddGyro(s, steps_.gravity().up_unit());
}

void Navigator::Add(const MagSample& s) {
  if (!Finite(s.mag_uT) || (s.bias_uT && !s.bias_uT->allFinite())) {
    ++stats_.rejected;
    return;
  }
  ++stats_.mag;
  Advance(s.t_ns);
  const bool gravity_ready = steps_.gravity().ready();
  const Eigen::Vector3d up = steps_.gravity().up_unit();
  // A calibrated field: the phone's, the device calibration's, or the phone's
  // own hard-iron estimate until our fit has enough coverage.
  std::optional<Eigen::Vector3d> field;
  if (!s.uncalibrated) {
    field = s.mag_uT;
    phone_calibrated_mag_ = true;
  } else {
    if (!calibrator_) {
      calib::MagCalibratorOptions o = options_.mag_calibration;
      if (mag_reference_.dip_deg && !o.reference_dip_deg)
        o.reference_dip_deg = mag_reference_.dip_deg;
      if (mag_reference_.field_uT && !o.reference_field_uT)
        o.reference_field_uT = mag_reference_.field_uT;
      auto c = calib::MagCalibrator::Create(o);
      if (c.ok()) calibrator_.emplace(std::move(c).value());
    }
    if (calibrator_) {
      auto fitted =
          calibrator_->Add(s, gravity_ready ? std::optional<Eigen::Vector3d>(up) : std::nullopt);
      if (fitted.ok() && *fitted && calibrator_->calibration()) {
        device_calibration_ = calibrator_->calibration();
        device_corrector_.reset();
        ++stats_.mag_fits;
      }
    }
    if (device_calibration_) {
      if (!device_corrector_) device_corrector_.emplace(*device_calibration_);
      field = device_corrector_->Correct(s.mag_uT);
    } else if (s.bias_uT) {
      field = s.mag_uT - *s.bias_uT;
    }
  }
  MagSample calibrated = s;
  calibrated.bias_uT.reset();
  calibrated.uncalibrated = false;
  if (field) {
    // The paper's variance is of the field's components over one second; in
    // the phone's frame it also measures the phone's own rotation (every turn
    // would look like an indoor disturbance). Expressed in the navigation
    // frame through the gyro attitude it measures the field alone.
    calibrated.mag_uT =
        heading_.attitude_initialized()
            ? Eigen::Vector3d(heading_.attitude().C_b_n() * pdr::AndroidToBody(*field))
            : *field;
    detector_.AddMag(calibrated);
  } else {
    // Raw field: its variance still votes, its magnitude means nothing.
    detector_.ClearReferenceFieldMagnitude();
    field_model_set_ = false;
    detector_.AddMag(calibrated);
    return;
  }
  if (!gravity_ready || options_.fusion == FusionLevel::kPdr) return;
  calib::MagHeading h = calib::ComputeMagHeading(up, *field, mag_reference_, options_.mag_heading);
  if (!h.valid) return;
  // The walker's heading (see "Carrying position").
  if (misalignment_rad_ != 0.0) h.heading_rad = pdr::WrapTwoPi(h.heading_rad + misalignment_rad_);
  last_mag_heading_rad_ = h.heading_rad;
  have_mag_heading_ = true;
  if (options_.fusion == FusionLevel::kPdrMagnetic) {
    // Averaged over the step (see CurrentHeadingRad).
    step_mag_sin_ += std::sin(h.heading_rad);
    step_mag_cos_ += std::cos(h.heading_rad);
    ++step_mag_n_;
  }
  if (heading_absolute_ && OffsetLearning()) {
    // The offset this sample implies, weighted by how plausible the field is:
    // its magnitude and dip against the model's.
    double q = 1.0;
    if (mag_reference_.field_uT && *mag_reference_.field_uT > 0) {
      const double e = (h.magnitude_uT - *mag_reference_.field_uT) /
                       (options_.mag_heading.magnitude_tolerance * *mag_reference_.field_uT);
      q *= std::exp(-0.5 * e * e);
    }
    if (mag_reference_.dip_deg) {
      const double e =
          (h.dip_deg - *mag_reference_.dip_deg) / options_.mag_heading.dip_tolerance_deg;
      q *= std::exp(-0.5 * e * e);
    }
    const double z = h.heading_rad - GyroFrameHeadingNowRad();
    off_mag_sin_ += q * std::sin(z);
    off_mag_cos_ += q * std::cos(z);
    off_mag_w_ += q;
    ++off_mag_n_;
  }
  if (h.trusted()) {
    if (mag_unfolded_n_ == mag_unfolded_rad_.size()) FoldMagHeadings();
    mag_unfolded_rad_[mag_unfolded_n_++] = h.heading_rad;
    ++mag_n_;
  }
  if (!heading_absolute_) {
    // No start heading: the first magnetic headings give an absolute one.
    init_sin_ += std::sin(h.heading_rad);
    init_cos_ += std::cos(h.heading_rad);
    if (++init_n_ >= options_.initial_heading_samples) {
      SetAllHeadings(CircularMean(init_sin_, init_cos_), geo::DegToRad(h.trusted() ? 10.0 : 25.0),
                     s.t_ns);
      heading_absolute_ = true;
      // Not an anchor's heading but the first piece of magnetic evidence,
      // as good as one step's: the walk's steps refine it.
      ResetOffset(std::nullopt);
      offset_.Add(0.0, geo::DegToRad(options_.offset_mag_step_sigma_deg));
    }
  }
}

void Navigator::Add(const LightSample& s) {
  if (!std::isfinite(s.lux) || s.lux < 0) {
    ++stats_.rejected;
    return;
  }
  ++stats_.light;
  Advance(s.t_ns);
  detector_.AddLight(s);
}

void Navigator::Add(const ProximitySample& s) {
  if (!std::isfinite(s.distance_cm) || s.distance_cm < 0) {
    ++stats_.rejected;
    return;
  }
  ++stats_.proximity;
  Advance(s.t_ns);
  detector_.AddProximity(s);
}

void Navigator::Add(const PressureSample& s) {
  if (!std::isfinite(s.pressure_hPa) || s.pressure_hPa <= 0) {
    ++stats_.rejected;
    return;
  }
  ++stats_.pressure;
  Advance(s.t_ns);
  floor_.Update(s);
}

void Navigator::Add(const WifiScan& s) {
  ++stats_.wifi;
  Advance(s.t_ns);
  detector_.AddWifi(s);
}

void Navigator::Add(const AttitudeSample& s) {
  if (!std::isfinite(s.yaw_deg) || !std::isfinite(s.pitch_deg) || !std::isfinite(s.roll_deg)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.attitude;
  Advance(s.t_ns);
  // The phone's yaw is its top edge's heading from magnetic north; with the
  // phone upright (as steep as the magnetic heading's own limit) or on its
  // side that axis has no stable horizontal direction.
  const double max_deg = options_.mag_heading.max_top_edge_elevation_deg;
  if (!have_gyro_ || !heading_absolute_ || !OffsetLearning() || std::abs(s.pitch_deg) > max_deg ||
      std::abs(s.roll_deg) > max_deg) {
    return;
  }
  const double z = geo::DegToRad(s.yaw_deg + mag_reference_.declination_deg) + misalignment_rad_ -
                   GyroFrameHeadingNowRad();
  off_att_sin_ += std::sin(z);
  off_att_cos_ += std::cos(z);
  ++off_att_n_;
}

void Navigator::Add(const GnssFix& s) {
  ++stats_.gnss;
  Advance(s.t_ns);
  if (s.utc_s) {
    detector_.SetUtc(s.t_ns, *s.utc_s);
    utc_known_ = true;
    decimal_year_ = geo::DecimalYearFromUnixTime(*s.utc_s);
  }
  if (s.valid && !start_) detector_.SetPosition(s.lat_deg, s.lon_deg);
  if (s.valid) {
    if (start_) {
      UpdateFieldModel(start_->lat_deg, start_->lon_deg, start_->alt_m);
    } else {
      UpdateFieldModel(s.lat_deg, s.lon_deg, s.alt_m.value_or(0.0));
    }
  }
  detector_.AddGnss(s);
  const detect::GnssCheck check =
      detect::CheckGnssFix(s, last_good_fix_ ? &*last_good_fix_ : nullptr, options_.detect);
  const bool good = s.valid && check.vote == detect::Vote::kOutdoor;
  const bool outdoor = decision_.mode == detect::Mode::kOutdoor;
  if (!good) {
    step_length_.OnGnssLost();
    return;
  }
  last_good_fix_ = s;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  if (s.hdop && *s.hdop > 0) {
    cov = filter::GnssCovarianceFromHdop(*s.hdop, options_.gnss_uere_m);
  } else if (s.accuracy_m && *s.accuracy_m > 0) {
    cov = filter::GnssCovarianceFromAndroidAccuracy(*s.accuracy_m);
  }
  const double fix_sigma_m = std::sqrt(std::max(cov.trace(), 1.0));
  if (!frame_) {
    // No start: the first good fix is the frame's origin, and the walk so far
    // is re-anchored there.
    SetFrame({s.lat_deg, s.lon_deg, 0.0});
    dr_.Reset(0.0, 0.0);
    SetDrAnchor(Eigen::Vector2d::Zero());
    anchor_sigma_m_ = fix_sigma_m;
    distance_at_anchor_m_ = 0.0;
  }
  const geo::Enu p = frame_->ToEnu({s.lat_deg, s.lon_deg, frame_->origin().alt_m});
  if (outdoor) {
    step_length_.OnGoodGnss(s.t_ns, p.east_m, p.north_m);
  } else {
    step_length_.OnGnssLost();
  }
  if (options_.fusion != FusionLevel::kFull || !outdoor || !heading_known_ || cov.trace() <= 0)
    return;
  if (!ekf_.initialised()) {
    SeedEkf(s.t_ns, p.east_m, p.north_m, fix_sigma_m, CurrentHeadingRad() - GyroSinceRad(s.t_ns),
            geo::DegToRad(20.0));
    return;
  }
  // Queued until the steps taken before it are known (see "Step latency").
  if (pending_fixes_.size() >= kMaxPendingFixes) {
    const PendingFix oldest = pending_fixes_.front();
    pending_fixes_.erase(pending_fixes_.begin());
    ApplyFix(oldest, std::nullopt);
  }
  PendingFix f;
  f.t_ns = std::max(s.t_ns, ekf_.t_ns());
  f.enu_m = Eigen::Vector2d(p.east_m, p.north_m);
  f.cov_m2 = cov;
  f.sigma_m = fix_sigma_m;
  pending_fixes_.push_back(f);
}

void Navigator::Emit(int64_t t_ns, NavUpdate::Trigger trigger) {
  NavUpdate u;
  u.t_ns = t_ns;
  u.trigger = trigger;
  if (UsingEkf()) {
    Eigen::Vector2d p(ekf_.east_m(), ekf_.north_m());
    // Only from a step: after Hold the walker stood.
    if (ekf_stepped_ && (!have_gyro_ || have_ekf_gyro_) && ekf_.t_ns() == ekf_last_step_t_ns_) {
      p = CarriedForward(t_ns, ekf_.t_ns(), ekf_walking_ ? cadence_ns_ : 0, ekf_.step_length_m(),
                         ekf_.heading_rad(), ekf_gyro_rad_, p);
    }
    u.east_m = p.x();
    u.north_m = p.y();
    u.heading_deg = geo::Wrap360(geo::RadToDeg(ekf_.heading_rad() + GyroSinceEkfStepRad()));
    u.accuracy_m = ekf_.position_sigma_m();
    u.source = PositionSource::kFused;
  } else if (heading_known_) {
    Eigen::Vector2d p(dr_.east_m(), dr_.north_m());
    if (dr_stepped_) {
      p = CarriedForward(t_ns, dr_last_step_t_ns_, dr_walking_ ? cadence_ns_ : 0, dr_step_length_m_,
                         dr_heading_rad_, dr_gyro_rad_, p);
    }
    if (matcher_ && matcher_->active()) {
      // The plan's posterior, carried forward as dead reckoning is.
      const map::Point2 m = matcher_->Mean();
      // The walk since the last step, turned by the particles' mean heading
      // correction and scaled by their mean step scale, as its steps will be.
      const Eigen::Vector2d c = p - Eigen::Vector2d(dr_.east_m(), dr_.north_m());
      const double dh = matcher_->MeanHeadingCorrectionRad(), k = matcher_->MeanScale();
      const double cd = std::cos(dh), sd = std::sin(dh);
      const Eigen::Vector2d carried(k * (c.x() * cd + c.y() * sd), k * (c.y() * cd - c.x() * sd));
      p = Eigen::Vector2d(m.east_m, m.north_m) - plan_offset_m_ + carried;
    }
    u.east_m = p.x();
    u.north_m = p.y();
    u.heading_deg = geo::Wrap360(geo::RadToDeg(CurrentHeadingRad()));
    u.source = PositionSource::kDeadReckoning;
    if (matcher_ && matcher_->active()) {
      u.accuracy_m = std::hypot(matcher_->DrmsM(), options_.matcher_accuracy_floor_m);
    } else if (frame_) {
      u.accuracy_m = DrAccuracyM(p);
    }
    if (options_.learn_heading_offset && have_gyro_ && heading_absolute_ &&
        !(matcher_ && matcher_->active())) {
      u.dr_anchor = NavUpdate::DrAnchor{dr_anchor_id_, dr_anchor_enu_.x(), dr_anchor_enu_.y(),
                                        offset_applied_rad_};
    }
  }
  u.heading_absolute = heading_absolute_;
  if (frame_ && u.east_m) {
    const geo::Geodetic g = frame_->ToGeodetic({*u.east_m, *u.north_m, 0.0});
    u.lat_deg = g.lat_deg;
    u.lon_deg = g.lon_deg;
  }
  u.floor = KnownFloor();
  const floor::FloorEstimate& fe = floor_.estimate();
  if (fe.initialised) u.height_m = fe.height_m;
  u.mode = decision_.mode;
  u.decision = decision_;
  u.step_count = steps_.step_count();
  u.step_length_m = UsingEkf() ? ekf_.step_length_m() : StepLengthNowM();
  u.step_length_confidence = step_length_.confidence();
  if (phone_calibrated_mag_) {
    u.mag_calibration = MagCalibrationKind::kPhone;
  } else if (device_calibration_) {
    u.mag_calibration = device_calibration_->model == calib::MagModel::kEllipsoid3d
                            ? MagCalibrationKind::kEllipsoid3d
                            : MagCalibrationKind::kHorizontal2d;
  }
  pending_.push_back(u);
}

void Navigator::TakeUpdates(std::vector<NavUpdate>* out) {
  out->insert(out->end(), pending_.begin(), pending_.end());
  // Freed, not kept between batches: a session's memory is what it needs to
  // navigate (the updates of one batch are a kilobyte or two).
  std::vector<NavUpdate>().swap(pending_);
}

void Navigator::Flush(int64_t t_ns) {
  Advance(t_ns);
  // The end: no step can follow the queued fixes any more.
  ReleaseFixes(std::numeric_limits<int64_t>::max(), std::nullopt);
  Emit(std::max(t_ns, last_t_ns_), NavUpdate::Trigger::kTick);
}

}  // namespace seamnav::core
