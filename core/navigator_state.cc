// Navigator snapshots (SaveState / LoadState): the member list, the format's
// header and the options fingerprint.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>

#include "core/navigator.h"
#include "core/state_archive.h"

namespace seamnav::core {
namespace {

// "SNAV", little-endian.
constexpr uint32_t kStateMagic = 0x56414e53;
// Bump when a member list changes (a visit gains, loses or reorders members).
constexpr uint32_t kStateVersion = 11;

template <class T>
uint64_t HashOf(const T& v) {
  StateWriter w;
  w(v);
  return Fnv1a64(w.bytes());
}

// The options in groups, each a hash of its fields through the archive, so a
// refused snapshot names what differs.
struct OptionsGroup {
  const char* name;
  uint64_t hash;
};
constexpr size_t kOptionsGroups = 11;

std::array<OptionsGroup, kOptionsGroups> Fingerprint(const NavigatorOptions& o) {
  // The navigator's own fields: the groups at their defaults.
  NavigatorOptions own = o;
  own.steps = {};
  own.heading = {};
  own.step_length = {};
  own.detect = {};
  own.mag_calibration = {};
  own.mag_heading = {};
  own.heading_kf = {};
  own.ekf = {};
  own.floor = {};
  own.matcher = {};
  return {{{"steps", HashOf(o.steps)},
           {"heading", HashOf(o.heading)},
           {"step_length", HashOf(o.step_length)},
           {"detect", HashOf(o.detect)},
           {"mag_calibration", HashOf(o.mag_calibration)},
           {"mag_heading", HashOf(o.mag_heading)},
           {"heading_kf", HashOf(o.heading_kf)},
           {"ekf", HashOf(o.ekf)},
           {"floor", HashOf(o.floor)},
           {"matcher", HashOf(o.matcher)},
           {"navigator", HashOf(own)}}};
}

// What identifies a floor plan's grid beyond its building and level: a map
// imported anew with another plan there gives another grid.
struct GridShape {
  double cell_m = 0.0, x0 = 0.0, y0 = 0.0;
  int width = 0, height = 0;
  uint64_t blocked = 0;
  bool operator==(const GridShape&) const = default;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(cell_m, x0, y0, width, height, blocked);
  }
};

GridShape ShapeOf(const map::WalkableGrid& g) {
  return {g.cell_m(), g.origin().east_m, g.origin().north_m,
          g.width(),  g.height(),        static_cast<uint64_t>(g.blocked_cells())};
}

}  // namespace

// Every member that shapes what comes next, in one list for both directions.
// Not in it: options_ (fingerprinted in the header); the shared map data
// (indoor_map_ is the caller's, plan_grid_ is found again by building id and
// level); the LocalFrame's and the MagCorrector's derived matrices (rebuilt
// from the origin and the calibration, by the same code, so to the same bits).
template <class Ar>
void Navigator::VisitState(Ar& ar) {
  ar.Section("Navigator");
  ar(steps_, heading_, step_length_, dr_, detector_, decision_);

  // The calibrator has no default state: made from the options, then loaded.
  bool has_calibrator = calibrator_.has_value();
  ar(has_calibrator);
  if constexpr (Ar::kLoading) {
    if (!has_calibrator) {
      calibrator_.reset();
    } else if (!calibrator_) {
      auto c = calib::MagCalibrator::Create(options_.mag_calibration);
      if (!ar.Check(c.ok(), "MagCalibrator options")) return;
      calibrator_.emplace(std::move(c).value());
    }
  }
  if (calibrator_) ar(*calibrator_);
  ar(device_calibration_);
  bool has_corrector = device_corrector_.has_value();
  ar(has_corrector);
  if constexpr (Ar::kLoading) {
    device_corrector_.reset();
    if (has_corrector && ar.Check(device_calibration_.has_value(), "MagCorrector")) {
      device_corrector_.emplace(*device_calibration_);
    }
  }
  ar(phone_calibrated_mag_, mag_reference_, heading_kf_, ekf_, floor_, three_half_cycles_ns_);

  ar.Section("Navigator.walk");
  ar(start_);
  std::optional<geo::Geodetic> frame_origin;
  if (frame_) frame_origin = frame_->origin();
  ar(frame_origin);
  if constexpr (Ar::kLoading) {
    frame_.reset();
    if (frame_origin) frame_.emplace(*frame_origin);
  }
  ar(have_gyro_, heading_known_, heading_absolute_, started_, next_tick_ns_, last_t_ns_, mag_sin_,
     mag_cos_, mag_n_, mag_unfolded_rad_, mag_unfolded_n_, last_mag_heading_rad_, have_mag_heading_,
     init_sin_, init_cos_, init_n_, bout_pending_t_ns_, bout_pending_n_, bout_len_, bout_last_t_ns_,
     bout_from_rest_, height_log_, height_log_n_, height_log_head_);
  ar.Check(
      mag_unfolded_n_ <= mag_unfolded_rad_.size() && bout_pending_n_ < bout_pending_t_ns_.size(),
      "Navigator heading and bout buffers");
  ar.Check(height_log_n_ <= height_log_.size() && height_log_head_ < height_log_.size(),
           "Navigator level move log");
  ar(offset_, offset_applied_rad_, place_entered_, place_anchored_);
  ar(step_mag_heading_rad_, step_mag_sin_, step_mag_cos_, step_mag_n_, walk_axis_,
     misalignment_rad_, misalignment_established_, carry_up_, carry_pivot_enu_);

  ar.Section("Navigator.plan");
  bool has_map = indoor_map_ != nullptr;
  ar(has_map);
  if constexpr (Ar::kLoading) {
    if (ar.ok() && has_map != (indoor_map_ != nullptr)) {
      ar.Refuse(FailedPrecondition(has_map ? "snapshot: taken with an indoor map, none is set"
                                           : "snapshot: taken without an indoor map, one is set"));
    }
  }
  bool has_matcher = matcher_.has_value();
  ar(has_matcher);
  if (has_matcher) {
    GridShape shape;
    if (plan_grid_) shape = ShapeOf(*plan_grid_);
    ar(plan_building_id_, plan_level_, shape);
    if constexpr (Ar::kLoading) {
      if (!ar.ok()) return;
      const map::Building* b = indoor_map_ ? indoor_map_->FindBuilding(plan_building_id_) : nullptr;
      plan_grid_ = b ? indoor_map_->WalkableOf(*b, plan_level_) : nullptr;
      if (!plan_grid_ || plan_grid_->empty() || !(ShapeOf(*plan_grid_) == shape)) {
        plan_grid_.reset();
        ar.Refuse(FailedPrecondition("snapshot: the floor plan of building \"" + plan_building_id_ +
                                     "\" level " + std::to_string(plan_level_) +
                                     " is not in the indoor map as it was (the map changed)"));
        return;
      }
      matcher_.emplace(plan_grid_.get(), options_.matcher);
    }
    ar(*matcher_);
  } else if constexpr (Ar::kLoading) {
    // A plan without a matcher (an empty grid) shapes nothing: not kept.
    matcher_.reset();
    plan_grid_.reset();
    plan_building_id_.clear();
  }
  ar(plan_offset_m_, plan_level_, matcher_heading_sigma_rad_, dr_anchor_enu_, dr_anchor_id_,
     off_mag_sin_, off_mag_cos_, off_mag_w_, off_mag_n_, off_att_sin_, off_att_cos_, off_att_n_);

  ar.Section("Navigator.fusion");
  ar(last_integrated_rad_, have_integrated_, anchor_sigma_m_, distance_at_anchor_m_,
     gnss_gated_in_row_, last_good_fix_, ekf_gyro_rad_, have_ekf_gyro_, ekf_anchor_t_ns_,
     ekf_last_step_t_ns_, last_step_t_ns_, have_step_, ekf_walking_, cadence_ns_, ekf_stepped_,
     pending_fixes_, dr_last_step_t_ns_, dr_walking_, dr_step_length_m_, dr_heading_rad_,
     dr_gyro_rad_, dr_stepped_, dr_anchor_t_ns_, last_motion_t_ns_, have_motion_, field_model_set_,
     field_model_year_known_, utc_known_, decimal_year_, field_lat_deg_, field_lon_deg_, stats_,
     pending_);
  ar.Check(pending_fixes_.size() <= kMaxPendingFixes, "Navigator pending fixes");
}

std::string Navigator::SaveState() const {
  StateWriter w;
  w(kStateMagic, kStateVersion);
  for (const OptionsGroup& g : Fingerprint(options_)) w(g.hash);
  // One visit for both directions: it only reads the members when saving.
  const_cast<Navigator*>(this)->VisitState(w);
  w(Fnv1a64(w.bytes()));
  return w.Take();
}

Status Navigator::LoadState(std::string_view state) {
  StateReader r(state);
  uint32_t magic = 0, version = 0;
  r(magic, version);
  if (!r.ok()) return r.status();
  if (magic != kStateMagic) {
    return Status(StatusCode::kDataLoss, "snapshot: not a navigator snapshot");
  }
  if (version != kStateVersion) {
    return FailedPrecondition("snapshot: format version " + std::to_string(version) +
                              ", this build reads version " + std::to_string(kStateVersion) +
                              " (the navigator's state has other members in the build that "
                              "wrote it)");
  }
  // A checksum over everything before it: a corrupt snapshot is refused
  // before any of it is loaded (the visits' checks guard what it misses).
  if (state.size() < 3 * sizeof(uint32_t)) {
    return Status(StatusCode::kDataLoss,
                  "snapshot: truncated at byte " + std::to_string(state.size()) + " (no checksum)");
  }
  const std::string_view body = state.substr(0, state.size() - sizeof(uint64_t));
  uint64_t checksum = 0;
  StateReader tail(state.substr(body.size()));
  tail(checksum);
  if (checksum != Fnv1a64(body)) {
    return Status(StatusCode::kDataLoss, "snapshot: checksum mismatch over " +
                                             std::to_string(body.size()) +
                                             " bytes (truncated or corrupt)");
  }
  r = StateReader(body);
  r(magic, version);
  std::string differ;
  for (const OptionsGroup& g : Fingerprint(options_)) {
    uint64_t hash = 0;
    r(hash);
    if (r.ok() && hash != g.hash) differ += (differ.empty() ? "" : ", ") + std::string(g.name);
  }
  if (!r.ok()) return r.status();
  if (!differ.empty()) {
    return FailedPrecondition("snapshot: taken with other navigator options (" + differ + ")");
  }
  // Loaded into a fresh navigator (this one's options and map), so a failure
  // half-way leaves this one as it was.
  Navigator fresh(options_);
  fresh.indoor_map_ = indoor_map_;
  fresh.VisitState(r);
  if (Status s = r.Finish(); !s.ok()) return s;
  *this = std::move(fresh);
  return Status::Ok();
}

}  // namespace seamnav::core
