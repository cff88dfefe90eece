#include "client/track_csv.h"

#include <cinttypes>

namespace seamnav::client {
namespace {

void Append(std::string* out, const char* fmt, double v) {
  char buf[64];
  const int n = std::snprintf(buf, sizeof buf, fmt, v);
  if (n > 0) out->append(buf, static_cast<size_t>(n));
}

void AppendOpt(std::string* out, const char* fmt, const std::optional<double>& v) {
  if (v) Append(out, fmt, *v);
}

void AppendVote(std::string* out, core::detect::Vote v) {
  switch (v) {
    case core::detect::Vote::kOutdoor: out->push_back('1'); break;
    case core::detect::Vote::kIndoor: out->push_back('0'); break;
    case core::detect::Vote::kUnusable: break;
  }
}

}  // namespace

std::string FormatTrackRow(const core::NavUpdate& u) {
  std::string row;
  row.reserve(160);
  Append(&row, "%.3f", static_cast<double>(u.t_ns) * 1e-9);
  row.push_back(',');
  AppendOpt(&row, "%.3f", u.east_m);
  row.push_back(',');
  AppendOpt(&row, "%.3f", u.north_m);
  row.push_back(',');
  AppendOpt(&row, "%.8f", u.lat_deg);
  row.push_back(',');
  AppendOpt(&row, "%.8f", u.lon_deg);
  row.push_back(',');
  if (u.floor) row += std::to_string(*u.floor);
  row.push_back(',');
  AppendOpt(&row, "%.2f", u.heading_deg);
  row.push_back(',');
  row += core::detect::ModeName(u.mode);
  row.push_back(',');
  AppendVote(&row, u.decision.gnss);
  row.push_back(',');
  AppendVote(&row, u.decision.light);
  row.push_back(',');
  AppendVote(&row, u.decision.mag);
  row.push_back(',');
  row += std::to_string(u.step_count);
  row.push_back(',');
  Append(&row, "%.3f", u.step_length_m);
  row.push_back(',');
  AppendOpt(&row, "%.2f", u.accuracy_m);
  return row;
}

}  // namespace seamnav::client
