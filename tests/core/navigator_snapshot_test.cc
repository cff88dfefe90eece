// Navigator::SaveState / LoadState on a simulated walk fed sample by sample:
// a navigator loaded from a snapshot taken anywhere goes on exactly as the
// original (every NavUpdate bit for bit); every prefix of a real snapshot and
// random byte flips are errors (or load and run), never crashes; another
// format version or other options are refused by name, and a failed load
// leaves the navigator as it was.
#include "core/navigator.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>
#include <variant>
#include <vector>

#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "client/sim/simulator.h"
#include "core/state_archive.h"

namespace seamnav::core {
namespace {

using Sample = std::variant<AccelSample, GyroSample, MagSample, LightSample, ProximitySample,
                            PressureSample, AttitudeSample, GnssFix, WifiScan>;

struct Recorded {
  std::vector<Sample> samples;
  StartPose start;
};

// The mixed route (outdoors, GNSS, into a building and out) as core samples.
Recorded MixedWalk() {
  Recorded r;
  auto route = sim::DemoRoute("mixed");
  EXPECT_TRUE(route.ok());
  auto simulator = sim::Simulator::Create(sim::DemoCampus(), *route, sim::SimOptions{}, 21);
  EXPECT_TRUE(simulator.ok()) << simulator.status().ToString();
  simulator->Run(
      [&](const sim::Sample& s) {
        std::visit(
            [&](const auto& v) {
              using T = std::decay_t<decltype(v)>;
              if constexpr (std::is_constructible_v<Sample, T>) r.samples.emplace_back(v);
            },
            s.data);
      },
      [](const sim::GroundTruth&) {});
  const sim::GroundTruth g0 = simulator->TruthAt(simulator->start_t_ns());
  r.start.lat_deg = g0.lat_deg;
  r.start.lon_deg = g0.lon_deg;
  r.start.heading_deg = g0.heading_rad * 180.0 / geo::kPi;
  return r;
}

std::string Bytes(const std::vector<NavUpdate>& updates) {
  StateWriter w;
  w(updates);
  return w.Take();
}

void Feed(Navigator& nav, const std::vector<Sample>& samples, size_t from, size_t to) {
  for (size_t i = from; i < to; ++i) std::visit([&](const auto& v) { nav.Add(v); }, samples[i]);
}

Navigator Fresh(const NavigatorOptions& o, const StartPose& start) {
  Navigator nav(o);
  nav.SetLearnedStepLength(0.74, 0.6);
  nav.SetStart(start);
  return nav;
}

TEST(NavigatorSnapshot, ALoadedNavigatorGoesOnExactlyAsTheOriginal) {
  const Recorded walk = MixedWalk();
  const size_t n = walk.samples.size();
  ASSERT_GT(n, 10000u);
  NavigatorOptions o;
  Navigator original = Fresh(o, walk.start);
  Feed(original, walk.samples, 0, n);
  original.Flush(std::visit([](const auto& v) { return v.t_ns; }, walk.samples.back()));
  std::vector<NavUpdate> all;
  original.TakeUpdates(&all);
  ASSERT_GT(all.size(), 100u);

  for (const size_t cut : {size_t{1}, size_t{500}, n / 7, n / 3, n / 2, 2 * n / 3, n - 3}) {
    SCOPED_TRACE("cut at sample " + std::to_string(cut));
    Navigator a = Fresh(o, walk.start);
    Feed(a, walk.samples, 0, cut);
    std::vector<NavUpdate> before;
    a.TakeUpdates(&before);
    // Pending updates travel too: one more sample before the snapshot.
    Feed(a, walk.samples, cut, cut + 1);
    const std::string snap = a.SaveState();
    Navigator b = Fresh(o, walk.start);
    ASSERT_TRUE(b.LoadState(snap).ok()) << b.LoadState(snap).ToString();
    EXPECT_TRUE(b.SaveState() == snap);
    Feed(b, walk.samples, cut + 1, n);
    b.Flush(std::visit([](const auto& v) { return v.t_ns; }, walk.samples.back()));
    std::vector<NavUpdate> after;
    b.TakeUpdates(&after);
    before.insert(before.end(), after.begin(), after.end());
    ASSERT_EQ(before.size(), all.size());
    EXPECT_TRUE(Bytes(before) == Bytes(all));
    EXPECT_EQ(b.stats().mag_fits, original.stats().mag_fits);
  }
}

TEST(NavigatorSnapshot, EveryPrefixAndRandomFlipsAreErrorsNeverCrashes) {
  const Recorded walk = MixedWalk();
  NavigatorOptions o;
  Navigator a = Fresh(o, walk.start);
  Feed(a, walk.samples, 0, walk.samples.size() / 2);
  const std::string snap = a.SaveState();
  for (size_t len = 0; len < snap.size(); ++len) {
    Navigator b(o);
    const Status s = b.LoadState(std::string_view(snap).substr(0, len));
    ASSERT_EQ(s.code(), StatusCode::kDataLoss) << "prefix " << len << ": " << s.ToString();
  }
  // Flips: the checksum refuses them all.
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = snap;
    bytes[rng() % bytes.size()] ^= static_cast<char>(1 + rng() % 255);
    Navigator b(o);
    ASSERT_EQ(b.LoadState(bytes).code(), StatusCode::kDataLoss);
  }
  // Flips behind a checksum made anew (what the checksum cannot see): the
  // visits' own checks refuse what would break an invariant, and what loads
  // runs on without a crash (a flipped double is any double).
  int refused = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    std::string bytes = snap.substr(0, snap.size() - 8);
    const int flips = 1 + static_cast<int>(rng() % 3);
    for (int i = 0; i < flips; ++i) {
      bytes[8 + rng() % (bytes.size() - 8)] ^= static_cast<char>(1 + rng() % 255);
    }
    StateWriter w;
    w(Fnv1a64(bytes));
    bytes += w.Take();
    Navigator b(o);
    if (!b.LoadState(bytes).ok()) {
      ++refused;
      continue;
    }
    Feed(b, walk.samples, walk.samples.size() / 2, walk.samples.size() / 2 + 3000);
  }
  EXPECT_GT(refused, 50);
}

TEST(NavigatorSnapshot, AnotherVersionOrOtherOptionsAreRefusedAndTheNavigatorIsUnchanged) {
  const Recorded walk = MixedWalk();
  NavigatorOptions o;
  Navigator a = Fresh(o, walk.start);
  Feed(a, walk.samples, 0, 20000);
  const std::string snap = a.SaveState();

  NavigatorOptions other = o;
  other.ekf.position_sigma_per_step_m *= 2;
  other.place_indoor_depth_m = 4.0;
  Navigator b(other);
  const Status s = b.LoadState(snap);
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s.message().find("other navigator options (ekf, navigator)"), std::string::npos)
      << s.message();

  std::string bumped = snap;
  bumped[4] = static_cast<char>(bumped[4] + 1);  // the format version, after the magic
  Navigator c(o);
  const Status v = c.LoadState(bumped);
  EXPECT_EQ(v.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(v.message().find("format version 12, this build reads version 11 (the navigator's "
                             "state has other members"),
            std::string::npos)
      << v.message();

  // A failed load leaves the navigator as it was.
  Navigator d = Fresh(o, walk.start);
  Feed(d, walk.samples, 0, 1000);
  const std::string before = d.SaveState();
  EXPECT_FALSE(d.LoadState(std::string_view(snap).substr(0, snap.size() - 1)).ok());
  EXPECT_TRUE(d.SaveState() == before);
}

}  // namespace
}  // namespace seamnav::core
