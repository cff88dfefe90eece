// Core <-> API types: navigation updates as TrackPoints, the decision as
// ModeEvidence, start fixes, and per-session option overrides.
#pragma once

#include <vector>

#include "core/navigator.h"
#include "core/status.h"
#include "seamnav/v1/common.pb.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::wire {

v1::Mode ToProto(core::detect::Mode mode);
core::detect::Mode FromProto(v1::Mode mode);
// Votes: outdoor/indoor, MODE_UNKNOWN for an unusable detector.
v1::Mode VoteToProto(core::detect::Vote vote);
v1::PositionSource ToProto(core::PositionSource source);

void ToTrackPoint(const core::NavUpdate& u, v1::TrackPoint* out);
// The smoothed track (Tracks `smoothed`): core::SmoothUpdates on the points
// (their t_ns and v1::DrAnchor), each dead-reckoned stretch drawn with the
// offset its anchor held core::kSmoothingLagNs (20 s) later; position,
// lat/lon and an absolute heading move, the rest stays. Needs the whole of
// each anchor's stretch: smooth before cutting a time window.
void SmoothTrack(std::vector<v1::TrackPoint>* points);
void ToEvidence(const core::detect::Decision& d, v1::ModeEvidence* out);

// INVALID_ARGUMENT naming the field when out of range (lat/lon, floor,
// heading, accuracy).
core::StatusOr<core::StartPose> FromProto(const v1::StartFix& fix,
                                          const std::string& field = "start");
v1::StartFix ToProto(const core::StartPose& start);

// Applies the overrides to *options (then validated), or INVALID_ARGUMENT
// naming the field.
core::Status ApplyOverrides(const v1::NavigatorOverrides& overrides,
                            core::NavigatorOptions* options);

}  // namespace seamnav::wire
