// The track CSV of `seamnav replay`: one row per navigator update. The header
// is part of the command's contract and stays stable:
//   t_s,east_m,north_m,lat_deg,lon_deg,floor,heading_deg,mode,g_vote,l_vote,
//   m_vote,step_count,step_length_m,accuracy_m
// Empty cells mean "not known" (no heading, no geographic start, sensor unusable).
#pragma once

#include <cstdio>
#include <string>

#include "core/navigator.h"

namespace seamnav::client {

inline constexpr const char* kTrackCsvHeader =
    "t_s,east_m,north_m,lat_deg,lon_deg,floor,heading_deg,mode,g_vote,l_vote,m_vote,step_count,"
    "step_length_m,accuracy_m";

// Formats one update as a CSV row (no trailing newline). t_offset_s is added
// to the update time to return to the log's own time base.
std::string FormatTrackRow(const core::NavUpdate& u);

}  // namespace seamnav::client
