#include "proto/wire/convert.h"

#include <cmath>
#include <string>

#include "core/geo/wgs84.h"

namespace seamnav::wire {

v1::Mode ToProto(core::detect::Mode mode) {
  switch (mode) {
    case core::detect::Mode::kIndoor:
      return v1::MODE_INDOOR;
    case core::detect::Mode::kOutdoor:
      return v1::MODE_OUTDOOR;
    case core::detect::Mode::kUnknown:
      break;
  }
  return v1::MODE_UNKNOWN;
}

core::detect::Mode FromProto(v1::Mode mode) {
  switch (mode) {
    case v1::MODE_INDOOR:
      return core::detect::Mode::kIndoor;
    case v1::MODE_OUTDOOR:
      return core::detect::Mode::kOutdoor;
    default:
      return core::detect::Mode::kUnknown;
  }
}

v1::Mode VoteToProto(core::detect::Vote vote) {
  switch (vote) {
    case core::detect::Vote::kIndoor:
      return v1::MODE_INDOOR;
    case core::detect::Vote::kOutdoor:
      return v1::MODE_OUTDOOR;
    case core::detect::Vote::kUnusable:
      break;
  }
  return v1::MODE_UNKNOWN;
}

v1::PositionSource ToProto(core::PositionSource source) {
  switch (source) {
    case core::PositionSource::kDeadReckoning:
      return v1::POSITION_SOURCE_DEAD_RECKONING;
    case core::PositionSource::kFused:
      return v1::POSITION_SOURCE_FUSED;
    case core::PositionSource::kNone:
      break;
  }
  return v1::POSITION_SOURCE_NONE;
}

void ToTrackPoint(const core::NavUpdate& u, v1::TrackPoint* p) {
  p->set_t_ns(u.t_ns);
  p->set_at_step(u.trigger == core::NavUpdate::Trigger::kStep);
  if (u.east_m) p->set_east_m(*u.east_m);
  if (u.north_m) p->set_north_m(*u.north_m);
  if (u.lat_deg) p->set_lat_deg(*u.lat_deg);
  if (u.lon_deg) p->set_lon_deg(*u.lon_deg);
  if (u.floor) p->set_floor(*u.floor);
  if (u.height_m) p->set_height_m(*u.height_m);
  if (u.heading_deg) p->set_heading_deg(*u.heading_deg);
  p->set_heading_absolute(u.heading_absolute);
  p->set_source(ToProto(u.source));
  p->set_mode(ToProto(u.mode));
  p->set_step_count(u.step_count);
  p->set_step_length_m(u.step_length_m);
  p->set_step_length_confidence(u.step_length_confidence);
  if (u.accuracy_m) p->set_accuracy_m(*u.accuracy_m);
  p->set_mag_calibration(core::MagCalibrationName(u.mag_calibration));
  p->set_gnss_vote(VoteToProto(u.decision.gnss));
  p->set_light_vote(VoteToProto(u.decision.light));
  p->set_mag_vote(VoteToProto(u.decision.mag));
  if (u.dr_anchor) {
    v1::DrAnchor* a = p->mutable_dr_anchor();
    a->set_id(u.dr_anchor->id);
    a->set_east_m(u.dr_anchor->east_m);
    a->set_north_m(u.dr_anchor->north_m);
    a->set_offset_deg(core::geo::RadToDeg(u.dr_anchor->offset_rad));
  }
}

void SmoothTrack(std::vector<v1::TrackPoint>* points) {
  // The stored points as the navigator's updates (the fields smoothing reads
  // and moves), smoothed by core::SmoothUpdates, and written back.
  std::vector<core::NavUpdate> updates(points->size());
  for (size_t i = 0; i < points->size(); ++i) {
    const v1::TrackPoint& p = (*points)[i];
    core::NavUpdate& u = updates[i];
    u.t_ns = p.t_ns();
    if (p.has_east_m()) u.east_m = p.east_m();
    if (p.has_north_m()) u.north_m = p.north_m();
    if (p.has_lat_deg()) u.lat_deg = p.lat_deg();
    if (p.has_lon_deg()) u.lon_deg = p.lon_deg();
    if (p.has_heading_deg()) u.heading_deg = p.heading_deg();
    u.heading_absolute = p.heading_absolute();
    if (p.has_dr_anchor()) {
      const v1::DrAnchor& a = p.dr_anchor();
      u.dr_anchor = core::NavUpdate::DrAnchor{a.id(), a.east_m(), a.north_m(),
                                              core::geo::DegToRad(a.offset_deg())};
    }
  }
  core::SmoothUpdates(&updates);
  for (size_t i = 0; i < points->size(); ++i) {
    v1::TrackPoint& p = (*points)[i];
    const core::NavUpdate& u = updates[i];
    if (!u.dr_anchor || !u.east_m || !u.north_m) continue;
    p.set_east_m(*u.east_m);
    p.set_north_m(*u.north_m);
    if (u.lat_deg && u.lon_deg) {
      p.set_lat_deg(*u.lat_deg);
      p.set_lon_deg(*u.lon_deg);
    }
    if (u.heading_deg) p.set_heading_deg(*u.heading_deg);
    p.mutable_dr_anchor()->set_offset_deg(core::geo::RadToDeg(u.dr_anchor->offset_rad));
  }
}

void ToEvidence(const core::detect::Decision& d, v1::ModeEvidence* e) {
  e->set_t_ns(d.t_ns);
  e->set_raw_mode(ToProto(d.raw));
  e->set_mode(ToProto(d.mode));
  e->clear_votes();
  auto add = [&](const char* name, core::detect::Vote vote, const char* reason) {
    auto* v = e->add_votes();
    v->set_detector(name);
    v->set_mode(VoteToProto(vote));
    v->set_usable(core::detect::IsUsable(vote));
    v->set_reason(reason);
  };
  add("light", d.light, core::detect::LightReasonName(d.light_reason));
  add("magnetic", d.mag, core::detect::MagReasonName(d.mag_reason));
  add("gnss", d.gnss, core::detect::GnssReasonName(d.gnss_reason));
  if (d.wifi_reason != core::detect::WifiReason::kNoScan) {
    add("wifi", d.wifi, core::detect::WifiReasonName(d.wifi_reason));
    e->set_wifi_access_points(d.wifi_access_points);
    e->set_wifi_strong_access_points(d.wifi_strong_access_points);
  }
  if (std::isfinite(d.place_depth_m)) {
    add("place", d.place, d.place == core::detect::Vote::kIndoor ? "inside" : "near_the_walls");
    e->set_place_depth_m(d.place_depth_m);
  }
  if (std::isfinite(d.lux)) e->set_lux(d.lux);
  if (std::isfinite(d.mag_variance_uT2)) e->set_mag_variance_ut2(d.mag_variance_uT2);
  if (std::isfinite(d.mag_field_uT)) e->set_mag_field_ut(d.mag_field_uT);
  if (std::isfinite(d.mag_reference_uT)) e->set_mag_reference_ut(d.mag_reference_uT);
  if (std::isfinite(d.sun_elevation_deg)) e->set_sun_elevation_deg(d.sun_elevation_deg);
}

core::StatusOr<core::StartPose> FromProto(const v1::StartFix& f, const std::string& field) {
  if (!std::isfinite(f.lat_deg()) || std::abs(f.lat_deg()) > 90) {
    return core::InvalidArgument(field + ".lat_deg must be in [-90, 90], got " +
                                 std::to_string(f.lat_deg()));
  }
  if (!std::isfinite(f.lon_deg()) || std::abs(f.lon_deg()) > 180) {
    return core::InvalidArgument(field + ".lon_deg must be in [-180, 180], got " +
                                 std::to_string(f.lon_deg()));
  }
  core::StartPose s;
  s.lat_deg = f.lat_deg();
  s.lon_deg = f.lon_deg();
  if (f.has_alt_m()) {
    if (!std::isfinite(f.alt_m()) || std::abs(f.alt_m()) > 1e5) {
      return core::InvalidArgument(field + ".alt_m must be in [-100000, 100000] m");
    }
    s.alt_m = f.alt_m();
  }
  if (f.has_floor()) {
    if (std::abs(f.floor()) > 200) {
      return core::InvalidArgument(field + ".floor must be in [-200, 200], got " +
                                   std::to_string(f.floor()));
    }
    s.floor = f.floor();
  }
  if (f.has_heading_deg()) {
    if (!std::isfinite(f.heading_deg()) || std::abs(f.heading_deg()) > 360) {
      return core::InvalidArgument(field + ".heading_deg must be in [-360, 360]");
    }
    s.heading_deg = f.heading_deg();
  }
  if (f.has_accuracy_m()) {
    if (!std::isfinite(f.accuracy_m()) || f.accuracy_m() <= 0 || f.accuracy_m() > 1e4) {
      return core::InvalidArgument(field + ".accuracy_m must be in (0, 10000] m");
    }
    s.accuracy_m = f.accuracy_m();
  }
  s.indoors = f.indoors();
  return s;
}

v1::StartFix ToProto(const core::StartPose& s) {
  v1::StartFix f;
  f.set_lat_deg(s.lat_deg);
  f.set_lon_deg(s.lon_deg);
  f.set_alt_m(s.alt_m);
  if (s.floor) f.set_floor(*s.floor);
  if (s.heading_deg) f.set_heading_deg(*s.heading_deg);
  f.set_accuracy_m(s.accuracy_m);
  f.set_indoors(s.indoors);
  return f;
}

core::Status ApplyOverrides(const v1::NavigatorOverrides& o, core::NavigatorOptions* options) {
  switch (o.fusion()) {
    case v1::NavigatorOverrides::FUSION_PDR:
      options->fusion = core::FusionLevel::kPdr;
      break;
    case v1::NavigatorOverrides::FUSION_PDR_MAGNETIC:
      options->fusion = core::FusionLevel::kPdrMagnetic;
      break;
    case v1::NavigatorOverrides::FUSION_HEADING_KF:
      options->fusion = core::FusionLevel::kHeadingKf;
      break;
    case v1::NavigatorOverrides::FUSION_FULL:
      options->fusion = core::FusionLevel::kFull;
      break;
    case v1::NavigatorOverrides::FUSION_DEFAULT:
      break;
    default:
      return core::InvalidArgument("options.fusion: unknown value " + std::to_string(o.fusion()));
  }
  switch (o.detection()) {
    case v1::NavigatorOverrides::DETECTION_COMPREHENSIVE:
      options->detect.fusion = core::detect::Fusion::kComprehensive;
      break;
    case v1::NavigatorOverrides::DETECTION_GNSS_ONLY:
      options->detect.fusion = core::detect::Fusion::kGnssOnly;
      break;
    case v1::NavigatorOverrides::DETECTION_DEFAULT:
      break;
    default:
      return core::InvalidArgument("options.detection: unknown value " +
                                   std::to_string(o.detection()));
  }
  if (o.has_declination_deg()) {
    if (!std::isfinite(o.declination_deg()) || std::abs(o.declination_deg()) > 180) {
      return core::InvalidArgument("options.declination_deg must be in [-180, 180]");
    }
    options->declination_deg = o.declination_deg();
  }
  if (o.has_step_length_m()) {
    if (!std::isfinite(o.step_length_m()) ||
        o.step_length_m() < options->step_length.min_length_m ||
        o.step_length_m() > options->step_length.max_length_m) {
      return core::InvalidArgument("options.step_length_m must be in [" +
                                   std::to_string(options->step_length.min_length_m) + ", " +
                                   std::to_string(options->step_length.max_length_m) + "] m");
    }
    options->step_length.default_length_m = o.step_length_m();
  }
  if (o.has_floor_height_m()) {
    if (!std::isfinite(o.floor_height_m()) || o.floor_height_m() < 2 || o.floor_height_m() > 20) {
      return core::InvalidArgument("options.floor_height_m must be in [2, 20] m");
    }
    options->floor.floor_height_m = o.floor_height_m();
  }
  if (o.has_gnss_uere_m()) {
    if (!std::isfinite(o.gnss_uere_m()) || o.gnss_uere_m() <= 0 || o.gnss_uere_m() > 100) {
      return core::InvalidArgument("options.gnss_uere_m must be in (0, 100] m");
    }
    options->gnss_uere_m = o.gnss_uere_m();
  }
  if (auto s = options->Validate(); !s.ok()) {
    return core::InvalidArgument("options: " + s.message());
  }
  return core::Status::Ok();
}

}  // namespace seamnav::wire
