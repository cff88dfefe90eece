// A session rebuilt from a snapshot (SessionEngine::SaveState / Restore) and
// the batches after it answers exactly as the uninterrupted session did: every
// BatchUpdate byte for byte, on simulated walks indoors (a door start on a
// floor plan, map matched), outdoors, across GNSS hand-overs, over two floors,
// with anchors and doors mid-walk and the magnetometer calibration fitted
// during the walk; cut early, mid-way, in a turn, after a door start, after
// the calibration fit, at the hand-overs and after the end.
#include "session/session_engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "client/sim/campus.h"
#include "client/sim/demo_map.h"
#include "client/sim_batches.h"

namespace seamnav::session {
namespace {

// The demo campus's map, optionally with a floor plan on every level of every
// building (its rooms' and corridors' extent, 3 m around): map matching and
// the place vote then run wherever the walk is anchored inside.
std::shared_ptr<const core::map::IndoorMap> CampusMap(bool floor_plans) {
  core::map::Map m = formats::CampusToMap(sim::DemoCampus());
  if (floor_plans) {
    for (core::map::Building& b : m.buildings) {
      for (const core::map::Level& l : b.levels) {
        double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
        auto take = [&](const core::map::Point2& p) {
          x0 = std::min(x0, p.east_m);
          y0 = std::min(y0, p.north_m);
          x1 = std::max(x1, p.east_m);
          y1 = std::max(y1, p.north_m);
        };
        for (const auto& r : b.rooms) {
          if (r.level == l.index) std::for_each(r.polygon.begin(), r.polygon.end(), take);
        }
        for (const auto& c : b.corridors) {
          if (c.level == l.index) std::for_each(c.polyline.begin(), c.polyline.end(), take);
        }
        if (x0 > x1) continue;
        core::map::FloorPlan fp;
        fp.level = l.index;
        fp.outlines.push_back(
            {{x0 - 3, y0 - 3}, {x1 + 3, y0 - 3}, {x1 + 3, y1 + 3}, {x0 - 3, y1 + 3}});
        b.floor_plans.push_back(fp);
      }
    }
  }
  auto indoor = core::map::IndoorMap::Create(std::move(m));
  EXPECT_TRUE(indoor.ok()) << indoor.status().ToString();
  return std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
}

struct Scenario {
  std::string route;
  uint64_t seed = 1;
  bool door_start = false;  // batch 1 carries door 103's text (else the start as an anchor)
  bool floor_plans = false;
  double calibration_dance_s = 0.0;
  bool mid_anchor = false;  // an anchor (a surveyed fix) a third of the way in
  bool mid_door = false;    // door 103 read again half-way
};

struct Walk {
  SessionParams params;
  std::vector<v1::SensorBatch> batches;
};

Walk MakeWalk(const Scenario& sc) {
  sim::SimOptions o;
  o.motion.calibration_dance_s = sc.calibration_dance_s;
  auto walk = client::SimulateWalk(sc.route, sc.seed, 1'000'000'000, o);
  EXPECT_TRUE(walk.ok()) << walk.status().ToString();
  Walk w;
  w.batches = std::move(walk->batches);
  auto door = [](v1::SensorBatch& b, int64_t t_ns) {
    auto* d = b.add_doors();
    d->set_t_ns(t_ns);
    d->set_text("103");
    d->set_building_id("building-a");
    d->set_floor(0);
  };
  v1::SensorBatch& first = w.batches.front();
  if (sc.door_start) {
    door(first, first.t0_ns());
  } else {
    auto* a = first.add_anchors();
    a->set_t_ns(first.t0_ns());
    *a->mutable_fix() = walk->start;
  }
  const size_t n = w.batches.size();
  if (sc.mid_anchor) {
    v1::SensorBatch& b = w.batches[n / 3];
    auto* a = b.add_anchors();
    a->set_t_ns(b.t0_ns() + 400'000'000);
    *a->mutable_fix() = walk->start;  // a surveyed fix, wrong by the walk so far: a re-anchor
    a->mutable_fix()->clear_heading_deg();
  }
  if (sc.mid_door) door(w.batches[n / 2], w.batches[n / 2].t0_ns() + 300'000'000);
  w.params.map = CampusMap(sc.floor_plans);
  w.params.building_id = "building-a";
  return w;
}

std::unique_ptr<SessionEngine> MustCreate(const SessionParams& p) {
  auto e = SessionEngine::Create(p);
  EXPECT_TRUE(e.ok()) << e.status().ToString();
  return e.ok() ? std::move(*e) : nullptr;
}

std::string ApplyOne(SessionEngine& e, const v1::SensorBatch& b) {
  v1::BatchUpdate u;
  const core::Status s = e.Apply(b, &u);
  return s.ok() ? u.SerializeAsString() : "refused: " + s.ToString();
}

struct Uninterrupted {
  std::vector<std::string> updates;  // per batch
  std::vector<int64_t> mag_fits;     // after each batch
  std::vector<int> mode;             // the latest point's after each batch
  std::vector<double> heading_deg;   // the latest point's after each batch
  std::vector<size_t> matcher;       // particles after each batch
};

Uninterrupted RunAll(const Walk& w) {
  Uninterrupted out;
  auto e = MustCreate(w.params);
  for (const auto& b : w.batches) {
    v1::BatchUpdate u;
    EXPECT_TRUE(e->Apply(b, &u).ok());
    out.updates.push_back(u.SerializeAsString());
    out.mag_fits.push_back(e->navigator().stats().mag_fits);
    out.mode.push_back(u.latest().mode());
    out.heading_deg.push_back(u.latest().has_heading_deg() ? u.latest().heading_deg() : 0.0);
    const auto* mm = e->navigator().map_matcher();
    out.matcher.push_back(mm ? mm->size() : 0);
  }
  return out;
}

// Cut points (batches applied before the snapshot): early, a quarter, half,
// three quarters, the last before the end, after the end; and the batches
// that end a turn, a hand-over (mode change), the first calibration fit and
// the door start.
std::set<size_t> CutPoints(const Uninterrupted& run, const Scenario& sc) {
  const size_t n = run.updates.size();
  std::set<size_t> k = {1, 2, n / 4, n / 2, 3 * n / 4, n - 1, n};
  if (sc.mid_anchor) k.insert(n / 3 + 1);
  if (sc.mid_door) k.insert(n / 2 + 1);
  size_t turn = 0;
  double sharpest = 0.0;
  for (size_t i = 1; i < n; ++i) {
    const double d = std::abs(std::remainder(run.heading_deg[i] - run.heading_deg[i - 1], 360.0));
    if (d > sharpest) sharpest = d, turn = i + 1;
    if (run.mode[i] != run.mode[i - 1]) k.insert(i + 1);
    if (run.mag_fits[i] > 0 && run.mag_fits[i - 1] == 0) k.insert(i + 1);
  }
  if (turn > 0) k.insert(turn);
  k.erase(0);
  return k;
}

struct Coverage {
  bool mag_fit = false, map_matched = false, hand_over = false, after_end = false;
};

void CheckRestoredEqualsUninterrupted(const Scenario& sc, Coverage* cov) {
  SCOPED_TRACE(sc.route + " seed " + std::to_string(sc.seed));
  const Walk w = MakeWalk(sc);
  const Uninterrupted run = RunAll(w);
  const size_t n = w.batches.size();
  ASSERT_GT(n, 20u);
  const std::set<size_t> cuts = CutPoints(run, sc);
  // One pass takes every snapshot; each is restored and run to the end.
  std::map<size_t, std::string> snapshots;
  {
    auto e = MustCreate(w.params);
    for (size_t i = 0; i < n; ++i) {
      ASSERT_EQ(ApplyOne(*e, w.batches[i]), run.updates[i]) << "batch " << i + 1;
      if (cuts.count(i + 1)) snapshots[i + 1] = e->SaveState();
    }
  }
  for (const auto& [k, snap] : snapshots) {
    SCOPED_TRACE("cut after batch " + std::to_string(k) + " of " + std::to_string(n));
    auto restored = SessionEngine::Restore(w.params, snap);
    ASSERT_TRUE(restored.ok()) << restored.status().ToString();
    SessionEngine& r = **restored;
    EXPECT_TRUE(r.SaveState() == snap) << "re-saved right after Restore: other bytes";
    EXPECT_EQ(r.ended(), k == n);
    for (size_t i = k; i < n; ++i) {
      ASSERT_EQ(ApplyOne(r, w.batches[i]), run.updates[i]) << "batch " << i + 1;
    }
    if (k == n) {
      // After the end: refused as the original refuses it.
      v1::BatchUpdate u;
      EXPECT_EQ(r.Apply(w.batches.back(), &u).code(), core::StatusCode::kFailedPrecondition);
      cov->after_end = true;
    }
    if (run.mag_fits[k - 1] > 0) cov->mag_fit = true;
    if (run.matcher[k - 1] > 0 && k < n) cov->map_matched = true;
    if (k >= 2 && run.mode[k - 1] != run.mode[k - 2]) cov->hand_over = true;
  }
}

TEST(SessionSnapshot, RestoredSessionsAnswerExactlyAsTheUninterruptedOne) {
  Coverage cov;
  const std::vector<Scenario> scenarios = {
      {.route = "indoor_corridor",
       .seed = 3,
       .door_start = true,
       .floor_plans = true,
       .mid_door = true},
      {.route = "indoor_corridor", .seed = 4, .door_start = true},
      {.route = "outdoor_loop", .seed = 5, .calibration_dance_s = 15.0},
      {.route = "mixed", .seed = 6, .floor_plans = true, .mid_anchor = true},
      {.route = "two_floor", .seed = 7, .floor_plans = true},
      {.route = "campus_tour", .seed = 8, .calibration_dance_s = 15.0},
  };
  for (const Scenario& sc : scenarios) {
    CheckRestoredEqualsUninterrupted(sc, &cov);
    if (HasFatalFailure()) return;
  }
  // The walks covered what they are for.
  EXPECT_TRUE(cov.mag_fit) << "no cut after a magnetometer calibration fit";
  EXPECT_TRUE(cov.map_matched) << "no cut while map matching";
  EXPECT_TRUE(cov.hand_over) << "no cut at an indoor/outdoor hand-over";
  EXPECT_TRUE(cov.after_end);
}

TEST(SessionSnapshot, OtherParametersOrAnotherMapAreRefusedByName) {
  const Walk w =
      MakeWalk({.route = "indoor_corridor", .seed = 3, .door_start = true, .floor_plans = true});
  auto e = MustCreate(w.params);
  for (size_t i = 0; i < 20; ++i) ApplyOne(*e, w.batches[i]);
  ASSERT_NE(e->navigator().map_matcher(), nullptr);
  const std::string snap = e->SaveState();
  {
    SessionParams p = w.params;
    p.navigator.matcher.max_particles = 500;
    auto r = SessionEngine::Restore(p, snap);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), core::StatusCode::kFailedPrecondition);
    EXPECT_NE(r.status().message().find("other navigator options (matcher)"), std::string::npos)
        << r.status().message();
  }
  {
    SessionParams p = w.params;
    p.limits.max_samples = 1000;
    auto r = SessionEngine::Restore(p, snap);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), core::StatusCode::kFailedPrecondition);
    EXPECT_NE(r.status().message().find("other session parameters"), std::string::npos)
        << r.status().message();
  }
  {
    // The map without its floor plans: the plan under the walk is gone.
    SessionParams p = w.params;
    p.map = CampusMap(false);
    auto r = SessionEngine::Restore(p, snap);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), core::StatusCode::kFailedPrecondition);
    EXPECT_NE(r.status().message().find("floor plan of building \"building-a\" level 0"),
              std::string::npos)
        << r.status().message();
  }
  {
    SessionParams p = w.params;
    p.map = nullptr;
    auto r = SessionEngine::Restore(p, snap);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), core::StatusCode::kFailedPrecondition) << r.status().ToString();
  }
}

TEST(SessionSnapshot, TruncatedOrCorruptSnapshotsAreErrorsNeverCrashes) {
  const Walk w = MakeWalk({.route = "mixed", .seed = 6, .floor_plans = true});
  auto e = MustCreate(w.params);
  for (size_t i = 0; i < w.batches.size() / 2; ++i) ApplyOne(*e, w.batches[i]);
  const std::string snap = e->SaveState();
  // Every prefix (a stride keeps the run short; the navigator's own test
  // takes every one).
  for (size_t len = 0; len < snap.size(); len += 7) {
    auto r = SessionEngine::Restore(w.params, std::string_view(snap).substr(0, len));
    ASSERT_FALSE(r.ok()) << "prefix " << len;
    ASSERT_EQ(r.status().code(), core::StatusCode::kDataLoss) << r.status().ToString();
  }
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    std::string b = snap;
    b[rng() % b.size()] ^= static_cast<char>(1 + rng() % 255);
    auto r = SessionEngine::Restore(w.params, b);
    if (!r.ok()) continue;
    // What loads runs on without crashing (flipped bits of a double).
    for (size_t i = w.batches.size() / 2; i < w.batches.size(); ++i) ApplyOne(**r, w.batches[i]);
  }
}

// Sizes and costs of a typical indoor walk's snapshot, printed (not checked).
TEST(SessionSnapshot, SizeAndCostArePrinted) {
  for (const bool plans : {false, true}) {
    const Walk w =
        MakeWalk({.route = "indoor_corridor", .seed = 3, .door_start = true, .floor_plans = plans});
    auto e = MustCreate(w.params);
    for (size_t i = 0; i < w.batches.size() / 2; ++i) ApplyOne(*e, w.batches[i]);
    using Clock = std::chrono::steady_clock;
    constexpr int kReps = 200;
    std::string snap;
    auto t0 = Clock::now();
    for (int i = 0; i < kReps; ++i) snap = e->SaveState();
    auto t1 = Clock::now();
    for (int i = 0; i < kReps; ++i) ASSERT_TRUE(SessionEngine::Restore(w.params, snap).ok());
    auto t2 = Clock::now();
    const auto us = [](auto d) {
      return std::chrono::duration<double, std::micro>(d).count() / kReps;
    };
    std::printf(
        "indoor walk %s map matching: snapshot %zu bytes, SaveState %.1f us, Restore %.1f us\n",
        plans ? "with" : "without", snap.size(), us(t1 - t0), us(t2 - t1));
  }
}

}  // namespace
}  // namespace seamnav::session
