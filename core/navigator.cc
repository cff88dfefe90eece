#include "core/navigator.h"

#include <cmath>
#include <string>

#include "core/geo/wmm.h"

namespace seamnav::core {
namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

}  // namespace

Status NavigatorOptions::Validate() const {
  if (Status s = steps.Validate(); !s.ok()) return Status(s.code(), "steps." + s.message());
  if (Status s = heading.Validate(); !s.ok()) return Status(s.code(), "heading." + s.message());
  if (Status s = step_length.Validate(); !s.ok()) {
    return Status(s.code(), "step_length." + s.message());
  }
  if (Status s = detect.Validate(); !s.ok()) return Status(s.code(), "detect." + s.message());
  if (update_period_ns < 10'000'000 || update_period_ns > 60'000'000'000) {
    return InvalidArgument("update_period_ns must be in [1e7, 6e10], got " +
                           std::to_string(update_period_ns));
  }
  if (!(start_accuracy_m >= 0) || !std::isfinite(start_accuracy_m)) {
    return InvalidArgument("start_accuracy_m must be >= 0, got " + std::to_string(start_accuracy_m));
  }
  if (!(accuracy_growth_per_m >= 0 && accuracy_growth_per_m <= 1)) {
    return InvalidArgument("accuracy_growth_per_m must be in [0, 1], got " +
                           std::to_string(accuracy_growth_per_m));
  }
  return Status::Ok();
}

Navigator::Navigator(const NavigatorOptions& options)
    : options_(options),
      steps_(options.steps),
      heading_(options.heading),
      step_length_(options.step_length),
      detector_(options.detect) {}

StatusOr<Navigator> Navigator::Create(const NavigatorOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return Navigator(options);
}

void Navigator::SetStart(const StartPose& start) {
  start_ = start;
  frame_.emplace(geo::Geodetic{start.lat_deg, start.lon_deg, start.alt_m});
  dr_.Reset(0.0, 0.0);
  distance_at_start_m_ = dr_.distance_m();
  if (start.heading_deg) heading_.SetHeading(geo::DegToRad(*start.heading_deg));
  detector_.SetPosition(start.lat_deg, start.lon_deg);
  UpdateFieldModel(start.lat_deg, start.lon_deg, start.alt_m);
}

void Navigator::UpdateFieldModel(double lat_deg, double lon_deg, double alt_m) {
  // The expected geomagnetic magnitude barely changes over a walk: refresh it
  // only when the position moved by more than ~10 km or the date became known.
  const bool moved = !field_model_set_ || std::abs(lat_deg - field_lat_deg_) > 0.1 ||
                     std::abs(lon_deg - field_lon_deg_) > 0.1;
  if (!moved && field_model_year_known_ == utc_known_) return;
  field_model_set_ = true;
  field_model_year_known_ = utc_known_;
  field_lat_deg_ = lat_deg;
  field_lon_deg_ = lon_deg;
  detector_.SetPositionForFieldModel(lat_deg, lon_deg, alt_m, decimal_year_);
}

void Navigator::Advance(int64_t t_ns) {
  if (!started_) {
    started_ = true;
    next_tick_ns_ = t_ns + options_.update_period_ns;
    last_t_ns_ = t_ns;
    return;
  }
  if (t_ns > last_t_ns_) last_t_ns_ = t_ns;
  while (t_ns >= next_tick_ns_) {
    decision_ = detector_.Evaluate(next_tick_ns_);
    Emit(next_tick_ns_, NavUpdate::Trigger::kTick);
    next_tick_ns_ += options_.update_period_ns;
  }
}

void Navigator::OnStep(const pdr::StepEvent& e) {
  step_length_.OnStep(e.t_ns);
  if (have_gyro_) dr_.Step(step_length_.step_length_m(), heading_.heading_rad());
  // Stamped with the time it became known (the extremum lies a filter delay
  // earlier), so updates stay in time order.
  Emit(std::max(e.t_ns, last_t_ns_), NavUpdate::Trigger::kStep);
}

void Navigator::Add(const AccelSample& s) {
  if (!Finite(s.accel_mps2)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.accel;
  Advance(s.t_ns);
  steps_.Add(s, [this](const pdr::StepEvent& e) { OnStep(e); });
}

void Navigator::Add(const GyroSample& s) {
  if (!Finite(s.gyro_radps)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.gyro;
  have_gyro_ = true;
  Advance(s.t_ns);
  heading_.AddGyro(s, steps_.gravity().up_unit());
}

void Navigator::Add(const MagSample& s) {
  if (!Finite(s.mag_uT)) {
    ++stats_.rejected;
    return;
  }
  ++stats_.mag;
  Advance(s.t_ns);
  detector_.AddMag(s);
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
}

void Navigator::Add(const AttitudeSample& s) {
  ++stats_.attitude;
  Advance(s.t_ns);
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
  // Table II: calibrate the step length only on fixes the GNSS detector
  // accepts while the walker is outdoors.
  const bool good = s.valid && decision_.mode == detect::Mode::kOutdoor &&
                    decision_.gnss == detect::Vote::kOutdoor;
  if (!good) {
    step_length_.OnGnssLost();
    return;
  }
  if (!gnss_frame_) gnss_frame_.emplace(geo::Geodetic{s.lat_deg, s.lon_deg, 0.0});
  const geo::Enu p = gnss_frame_->ToEnu({s.lat_deg, s.lon_deg, 0.0});
  step_length_.OnGoodGnss(s.t_ns, p.east_m, p.north_m);
}

void Navigator::Emit(int64_t t_ns, NavUpdate::Trigger trigger) {
  NavUpdate u;
  u.t_ns = t_ns;
  u.trigger = trigger;
  if (have_gyro_) {
    u.east_m = dr_.east_m();
    u.north_m = dr_.north_m();
    u.heading_deg = geo::Wrap360(geo::RadToDeg(heading_.heading_rad()));
    u.heading_absolute = start_ && start_->heading_deg.has_value();
    if (frame_) {
      const geo::Geodetic g = frame_->ToGeodetic({*u.east_m, *u.north_m, 0.0});
      u.lat_deg = g.lat_deg;
      u.lon_deg = g.lon_deg;
    }
  }
  if (start_) {
    u.floor = start_->floor;
    u.accuracy_m = options_.start_accuracy_m +
                   options_.accuracy_growth_per_m * (dr_.distance_m() - distance_at_start_m_);
  }
  u.mode = decision_.mode;
  u.decision = decision_;
  u.step_count = steps_.step_count();
  u.step_length_m = step_length_.step_length_m();
  u.step_length_confidence = step_length_.confidence();
  pending_.push_back(u);
}

void Navigator::TakeUpdates(std::vector<NavUpdate>* out) {
  out->insert(out->end(), pending_.begin(), pending_.end());
  pending_.clear();
}

void Navigator::Flush(int64_t t_ns) {
  Advance(t_ns);
  Emit(std::max(t_ns, last_t_ns_), NavUpdate::Trigger::kTick);
}

}  // namespace seamnav::core
