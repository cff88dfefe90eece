// Barometric floor tracking on the IPIN 2023 Track 3 training logs
// (Torres-Sospedra et al., doi:10.5281/zenodo.8362205): a museum, floors 0,
// -1 and -2. Each log starts at the floor of its first POSI point; the floor
// is tracked from the PRES lines alone and scored at every POSI point.
//
// The museum's storey height is not given. The tracker runs with 4.5 m, a
// typical museum storey chosen from general building knowledge (museums and
// exhibition halls are 4-5 m floor to floor), not from these files. (In
// Trial51 the basements turn out ~3.4 m and ~2.5 m below each other: a plain
// start + round(height / 4.5 m), printed as "naive", cannot reach -2, which
// is what the tracker's per-storey anchoring is for; see floor_tracker.h.)
// Only Trial51 changes floor; it must score >= 90% of its POSI points. The
// single-floor logs must not leave their floor (>= 90% too).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/logs/ipin_log.h"
#include "core/floor/floor_tracker.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

constexpr double kMuseumStoreyM = 4.5;

struct LogResult {
  int points = 0;
  int hits = 0;
  int naive_hits = 0;
  std::set<int> truth_floors;
  int64_t floor_changes = 0;
  int64_t pressure_samples = 0;
  int64_t gated = 0;
  int64_t rejected = 0;
  double min_height_m = 0.0;
  double max_height_m = 0.0;
  std::string misses;
};

LogResult RunLog(const std::filesystem::path& log) {
  std::vector<core::PressureSample> pressure;
  std::vector<logs::TruthPoint> truth;
  const core::Status s = logs::ReadIpinFile(log, [&](const logs::LogRecord& r) {
    if (const auto* p = std::get_if<core::PressureSample>(&r)) pressure.push_back(*p);
    if (const auto* t = std::get_if<logs::TruthPoint>(&r)) truth.push_back(*t);
  });
  EXPECT_TRUE(s.ok()) << s.ToString();
  LogResult out;
  if (truth.empty() || pressure.empty()) {
    ADD_FAILURE() << log << ": no POSI or PRES lines";
    return out;
  }
  auto by_time = [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; };
  std::stable_sort(pressure.begin(), pressure.end(), by_time);
  std::stable_sort(truth.begin(), truth.end(), by_time);

  core::floor::FloorTrackerOptions options;
  options.floor_height_m = kMuseumStoreyM;
  const int start_floor = truth.front().floor;
  auto tracker = core::floor::FloorTracker::Create(options, start_floor);
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  if (!tracker.ok()) return out;

  size_t next = 0;
  for (const logs::TruthPoint& t : truth) {
    for (; next < pressure.size() && pressure[next].t_ns <= t.t_ns; ++next) {
      tracker->Update(pressure[next]);
      const double h = tracker->estimate().height_m;
      out.min_height_m = std::min(out.min_height_m, h);
      out.max_height_m = std::max(out.max_height_m, h);
    }
    const auto& e = tracker->estimate();
    const int naive = start_floor + static_cast<int>(std::lround(e.raw_height_m / kMuseumStoreyM));
    ++out.points;
    out.hits += e.floor == t.floor;
    if (e.floor != t.floor) {
      char buf[96];
      std::snprintf(buf, sizeof(buf), " [POSI %d at %.1f s: truth %d, tracked %d, %.1f m]",
                    out.points, (t.t_ns - pressure.front().t_ns) * 1e-9, t.floor, e.floor,
                    e.height_m);
      out.misses += buf;
    }
    out.naive_hits += naive == t.floor;
    out.truth_floors.insert(t.floor);
  }
  for (; next < pressure.size(); ++next) tracker->Update(pressure[next]);
  out.floor_changes = tracker->estimate().floor_changes;
  out.pressure_samples = static_cast<int64_t>(pressure.size());
  out.gated = tracker->gated();
  out.rejected = tracker->rejected();
  return out;
}

TEST(IpinFloor, TracksFloorAtPosiPoints) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  ASSERT_EQ(logs.size(), 13u);
  std::printf("  storey %.1f m (museum default)\n", kMuseumStoreyM);
  std::printf("  %-44s %6s %-10s %6s %7s %7s %7s %5s %13s\n", "log", "points", "floors", "hits",
              "rate", "naive", "changes", "gated", "height range");
  int all_points = 0, all_hits = 0;
  for (const auto& log : logs) {
    const LogResult r = RunLog(log);
    std::string floors;
    for (int f : r.truth_floors) floors += (floors.empty() ? "" : ",") + std::to_string(f);
    const double rate = r.points > 0 ? static_cast<double>(r.hits) / r.points : 0.0;
    const double naive = r.points > 0 ? static_cast<double>(r.naive_hits) / r.points : 0.0;
    std::printf("  %-44s %6d %-10s %6d %6.1f%% %6.1f%% %7lld %5lld %5.1f..%5.1f m\n",
                log.filename().string().c_str(), r.points, floors.c_str(), r.hits, 100 * rate,
                100 * naive, static_cast<long long>(r.floor_changes),
                static_cast<long long>(r.gated), r.min_height_m, r.max_height_m);
    if (!r.misses.empty()) std::printf("    missed:%s\n", r.misses.c_str());
    all_points += r.points;
    all_hits += r.hits;
    EXPECT_EQ(r.rejected, 0) << log.filename();
    EXPECT_GE(rate, 0.90) << log.filename();
    if (log.filename().string().find("Trial51") != std::string::npos) {
      EXPECT_EQ(r.truth_floors.size(), 3u);
      EXPECT_GE(rate, 0.90) << "three-floor trial";
    } else {
      EXPECT_EQ(r.floor_changes, 0) << log.filename() << ": single-floor walk";
    }
  }
  std::printf("  all logs: %d / %d POSI points (%.1f%%)\n", all_hits, all_points,
              100.0 * all_hits / std::max(1, all_points));
}

}  // namespace
}  // namespace seamnav
