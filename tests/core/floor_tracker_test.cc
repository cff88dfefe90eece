// Barometric floor tracker on simulated walks with known truth: stairs (with
// landings), lifts, sensor noise, spikes, gaps and weather drift; plus the
// pure pieces (barometric equation, options, sample handling).
#include "core/floor/floor_tracker.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace seamnav::core::floor {
namespace {

constexpr int kNoFloor = std::numeric_limits<int>::min();

// A walk as a piecewise-linear true height, with the true floor where the
// walker is on one (kNoFloor on stairs, landings and in the lift).
class Route {
 public:
  // elevation(floor) of the simulated building, m.
  explicit Route(std::vector<double> storeys_from_minus2)
      : elevation_(std::move(storeys_from_minus2)) {}
  static Route Uniform(double storey_m) {
    std::vector<double> e;
    for (int f = -2; f <= 4; ++f) e.push_back(f * storey_m);
    return Route(e);
  }

  double Elevation(int floor) const { return elevation_.at(floor + 2); }

  Route& Start(int floor) {
    floor_ = floor;
    return *this;
  }
  Route& Stay(double seconds) {
    Add(seconds, Elevation(floor_), Elevation(floor_), floor_);
    return *this;
  }
  // Stairs at a vertical speed, with a pause on the half landing.
  Route& Stairs(int to_floor, double vertical_mps = 0.2, double landing_pause_s = 3.0) {
    const int dir = to_floor > floor_ ? 1 : -1;
    for (int f = floor_; f != to_floor; f += dir) {
      const double z0 = Elevation(f);
      const double z1 = Elevation(f + dir);
      const double mid = 0.5 * (z0 + z1);
      Add(std::abs(mid - z0) / vertical_mps, z0, mid, kNoFloor);
      Add(landing_pause_s, mid, mid, kNoFloor);
      Add(std::abs(z1 - mid) / vertical_mps, mid, z1, kNoFloor);
    }
    floor_ = to_floor;
    return *this;
  }
  Route& Lift(int to_floor, double mps = 1.5) {
    const double z0 = Elevation(floor_);
    const double z1 = Elevation(to_floor);
    Add(3.0, z0, z0, kNoFloor);  // doors
    Add(std::abs(z1 - z0) / mps, z0, z1, kNoFloor);
    Add(3.0, z1, z1, kNoFloor);
    floor_ = to_floor;
    return *this;
  }

  double duration_s() const { return segments_.empty() ? 0.0 : segments_.back().t1; }
  double HeightAt(double t) const {
    for (const auto& s : segments_) {
      if (t <= s.t1) return s.z0 + (s.z1 - s.z0) * (t - s.t0) / std::max(1e-9, s.t1 - s.t0);
    }
    return segments_.back().z1;
  }
  // The true floor, if the walker has been on it for at least `settled_s`.
  int FloorAt(double t, double settled_s) const {
    for (const auto& s : segments_) {
      if (t <= s.t1) return (s.floor != kNoFloor && t - s.t0 >= settled_s) ? s.floor : kNoFloor;
    }
    return kNoFloor;
  }
  int FloorChanges() const {
    int n = 0, last = kNoFloor;
    for (const auto& s : segments_) {
      if (s.floor == kNoFloor) continue;
      if (last != kNoFloor) n += std::abs(s.floor - last);
      last = s.floor;
    }
    return n;
  }

 private:
  struct Segment {
    double t0, t1, z0, z1;
    int floor;
  };
  void Add(double seconds, double z0, double z1, int floor) {
    const double t0 = duration_s();
    // Merge consecutive stays on the same floor.
    if (!segments_.empty() && floor != kNoFloor && segments_.back().floor == floor) {
      segments_.back().t1 = t0 + seconds;
      return;
    }
    segments_.push_back({t0, t0 + seconds, z0, z1, floor});
  }
  std::vector<double> elevation_;
  std::vector<Segment> segments_;
  int floor_ = 0;
};

struct SensorModel {
  double rate_hz = 10.0;
  double noise_hPa = 0.03;          // white, per sample (~0.25 m)
  double wobble_m = 0.15;           // the phone moving in the hand, 0.5 Hz
  double drift_hPa_per_hour = 1.0;  // weather
  double spike_probability = 0.0;   // per sample
  double spike_hPa = 5.0;
  double temperature_c = 24.0;  // true air (the tracker assumes 20)
  double start_hPa = 965.0;
  // Time windows without samples, s.
  std::vector<std::pair<double, double>> gaps;
  uint32_t seed = 7;
};

struct RunResult {
  int64_t scored = 0;
  int64_t correct = 0;
  int64_t floor_changes = 0;
  double final_drift_error_m = 0.0;
  std::vector<std::string> misses;  // first few
  double Rate() const { return scored > 0 ? static_cast<double>(correct) / scored : 0.0; }
};

RunResult Simulate(const Route& route, int start_floor, const FloorTrackerOptions& options,
                   const SensorModel& sensor, double settled_s = 6.0) {
  auto tracker = FloorTracker::Create(options, start_floor);
  EXPECT_TRUE(tracker.ok()) << tracker.status().ToString();
  RunResult r;
  if (!tracker.ok()) return r;
  std::mt19937 rng(sensor.seed);
  std::normal_distribution<double> noise(0.0, sensor.noise_hPa);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double scale_height_m =
      kDryAirGasConstant * (sensor.temperature_c + 273.15) / kStandardGravity;
  const double dt = 1.0 / sensor.rate_hz;
  double true_drift_m = 0.0;
  for (double t = 0.0; t <= route.duration_s(); t += dt) {
    bool in_gap = false;
    for (const auto& [a, b] : sensor.gaps) in_gap |= t >= a && t < b;
    if (in_gap) continue;
    const double z = route.HeightAt(t) + sensor.wobble_m * std::sin(2.0 * 3.14159265 * 0.5 * t);
    const double p0 = sensor.start_hPa - sensor.drift_hPa_per_hour * t / 3600.0;
    double p = p0 * std::exp(-z / scale_height_m) + noise(rng);
    if (sensor.spike_probability > 0.0 && uni(rng) < sensor.spike_probability) {
      p += (uni(rng) < 0.5 ? -1.0 : 1.0) * sensor.spike_hPa;
    }
    tracker->Update({static_cast<int64_t>(std::llround(t * 1e9)) + 1'000'000'000, p});
    // Apparent rise from the weather alone, in the tracker's height frame.
    true_drift_m = PressureHeightM(p0, sensor.start_hPa, options.air_temperature_c);
    const int truth = route.FloorAt(t, settled_s);
    if (truth == kNoFloor) continue;
    ++r.scored;
    const int got = tracker->estimate().floor;
    if (got == truth) {
      ++r.correct;
    } else if (r.misses.size() < 5) {
      r.misses.push_back("t=" + std::to_string(t) + " truth " + std::to_string(truth) + " got " +
                         std::to_string(got) +
                         " h=" + std::to_string(tracker->estimate().height_m));
    }
  }
  r.floor_changes = tracker->estimate().floor_changes;
  r.final_drift_error_m = tracker->estimate().drift_m - true_drift_m;
  return r;
}

std::string Misses(const RunResult& r) {
  std::string s;
  for (const auto& m : r.misses) s += m + "\n";
  return s;
}

TEST(BarometricHeight, MatchesTheStandardAtmosphere) {
  EXPECT_DOUBLE_EQ(PressureHeightM(1000.0, 1000.0, 20.0), 0.0);
  // ~8.3 m per hPa at sea level and 15 C.
  EXPECT_NEAR(PressureHeightM(1012.25, 1013.25, 15.0), 8.33, 0.01);
  // Against the international barometric formula over a 10 m step.
  auto isa_altitude = [](double p) { return 44330.8 * (1.0 - std::pow(p / 1013.25, 0.190263)); };
  const double p1 = 1013.25, p2 = 1012.05;
  EXPECT_NEAR(PressureHeightM(p2, p1, 15.0), isa_altitude(p2) - isa_altitude(p1), 0.02);
  // Lower pressure is higher; warmer air is thicker.
  EXPECT_GT(PressureHeightM(970.0, 971.0, 20.0), 0.0);
  EXPECT_LT(PressureHeightM(972.0, 971.0, 20.0), 0.0);
  EXPECT_GT(PressureHeightM(970.0, 971.0, 30.0), PressureHeightM(970.0, 971.0, 0.0));
}

TEST(FloorTrackerOptions, ValidateNamesTheField) {
  EXPECT_TRUE(FloorTrackerOptions{}.Validate().ok());
  auto message = [](auto mutate) {
    FloorTrackerOptions o;
    mutate(o);
    const Status s = o.Validate();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    return s.message();
  };
  EXPECT_NE(message([](auto& o) { o.floor_height_m = 0.0; }).find("floor_height_m"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.floor_height_m = std::nan(""); }).find("floor_height_m"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.switch_fraction = 1.5; }).find("switch_fraction"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.median_window_s = -1.0; }).find("median_window_s"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.max_pressure_hPa = 100.0; }).find("max_pressure_hPa"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) { o.resume_gap_s = 1.0; }).find("resume_gap_s"), std::string::npos);
  EXPECT_NE(message([](auto& o) {
              o.levels = {{0, 0.0}, {0, 4.0}};
            }).find("levels[1].floor"),
            std::string::npos);
  EXPECT_NE(message([](auto& o) {
              o.levels = {{0, 0.0}, {1, -4.0}};
            }).find("levels[1].elevation_m"),
            std::string::npos);
  FloorTrackerOptions table;
  table.levels = {{0, 0.0}, {1, 4.0}};
  const auto t = FloorTracker::Create(table, 3);
  EXPECT_EQ(t.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(t.status().message().find("start floor 3"), std::string::npos);
}

TEST(FloorTracker, SampleHandling) {
  auto t = FloorTracker::Create({}, 2);
  ASSERT_TRUE(t.ok());
  EXPECT_FALSE(t->estimate().initialised);
  EXPECT_EQ(t->floor(), 2);
  EXPECT_EQ(t->Update({1000, std::nan("")}), PressureOutcome::kRejectedInvalid);
  EXPECT_EQ(t->Update({1000, -3.0}), PressureOutcome::kRejectedInvalid);
  EXPECT_EQ(t->Update({1000, 5000.0}), PressureOutcome::kRejectedInvalid);
  EXPECT_EQ(t->Update({1000, 980.0}), PressureOutcome::kApplied);
  EXPECT_TRUE(t->estimate().initialised);
  EXPECT_EQ(t->Update({1000, 980.0}), PressureOutcome::kRejectedOutOfOrder);
  EXPECT_EQ(t->Update({500, 980.0}), PressureOutcome::kRejectedOutOfOrder);
  EXPECT_EQ(t->Update({2000, 990.0}), PressureOutcome::kGatedOutlier);
  EXPECT_EQ(t->Update({3000, 980.01}), PressureOutcome::kApplied);
  EXPECT_EQ(t->rejected(), 5);
  EXPECT_EQ(t->gated(), 1);
  EXPECT_EQ(t->applied(), 2);
  EXPECT_NEAR(t->estimate().reference_hPa, 980.005, 1e-9);
  EXPECT_EQ(t->floor(), 2);
}

TEST(FloorTracker, StairsAndLiftWithNoiseAndDrift) {
  // Storeys equal to the default floor height; ~25 min with 1 hPa/h drift.
  Route route = Route::Uniform(4.0);
  route.Start(0)
      .Stay(90)
      .Stairs(1)
      .Stay(120)
      .Stairs(3)
      .Stay(150)
      .Lift(-1)
      .Stay(240)
      .Stairs(0)
      .Stay(400)
      .Lift(3)
      .Stay(120)
      .Stairs(2)
      .Stay(150)
      .Stairs(-2)
      .Stay(60);
  SensorModel sensor;
  const RunResult r = Simulate(route, 0, FloorTrackerOptions{}, sensor);
  EXPECT_GE(r.Rate(), 0.995) << Misses(r);
  // One switch per storey passed; no flapping, no corrections.
  EXPECT_EQ(r.floor_changes, route.FloorChanges());
}

TEST(FloorTracker, StrongDriftWhileStandingLong) {
  // 3 hPa/h (a passing front) for 40 min on one floor: ~17 m apparent climb.
  Route route = Route::Uniform(4.0);
  route.Start(1).Stay(2400);
  SensorModel sensor;
  sensor.drift_hPa_per_hour = -3.0;
  sensor.noise_hPa = 0.05;
  const RunResult r = Simulate(route, 1, FloorTrackerOptions{}, sensor);
  EXPECT_EQ(r.floor_changes, 0);
  EXPECT_DOUBLE_EQ(r.Rate(), 1.0) << Misses(r);
  // The drift estimate follows the weather to within the re-anchor band.
  EXPECT_LT(std::abs(r.final_drift_error_m), 0.6);
}

TEST(FloorTracker, NoFlappingOnNoisyFloor) {
  Route route = Route::Uniform(4.0);
  route.Start(0).Stay(1800);
  SensorModel sensor;
  sensor.noise_hPa = 0.08;  // ~0.7 m per sample, a poor barometer
  sensor.wobble_m = 0.5;
  sensor.spike_probability = 0.01;
  const RunResult r = Simulate(route, 0, FloorTrackerOptions{}, sensor);
  EXPECT_EQ(r.floor_changes, 0);
  EXPECT_DOUBLE_EQ(r.Rate(), 1.0) << Misses(r);
}

TEST(FloorTracker, SpikesAndGaps) {
  Route route = Route::Uniform(4.0);
  route.Start(0).Stay(60).Stairs(2).Stay(120).Lift(0).Stay(120);
  SensorModel sensor;
  sensor.spike_probability = 0.02;
  sensor.spike_hPa = 8.0;
  // A 3 s gap on a floor, a 12 s gap on the stairs, a 20 s gap in the lift.
  sensor.gaps = {{30.0, 33.0},
                 {85.0, 97.0},
                 {
                     route.duration_s() - 150.0,
                     route.duration_s() - 130.0,
                 }};
  const RunResult r = Simulate(route, 0, FloorTrackerOptions{}, sensor);
  EXPECT_GE(r.Rate(), 0.99) << Misses(r);
  EXPECT_EQ(r.floor_changes, route.FloorChanges());
}

TEST(FloorTracker, HighRateInputIsBoundedAndWorks) {
  Route route = Route::Uniform(4.0);
  route.Start(0).Stay(30).Stairs(1).Stay(60);
  SensorModel sensor;
  sensor.rate_hz = 200.0;  // 200 samples per median window: the ring keeps 64
  sensor.noise_hPa = 0.05;
  const RunResult r = Simulate(route, 0, FloorTrackerOptions{}, sensor);
  EXPECT_GE(r.Rate(), 0.99) << Misses(r);
  EXPECT_EQ(r.floor_changes, 1);
}

TEST(FloorTracker, UnknownLowerStoreysWithPauses) {
  // Real storeys of 3.0 m and 2.6 m, the tracker told 4.5 m: every storey is
  // entered and measured one at a time, so the floor follows.
  Route route({-5.6, -3.0, 0.0, 3.0, 6.0, 9.0, 12.0});
  route.Start(0)
      .Stay(60)
      .Stairs(-1)
      .Stay(60)
      .Stairs(-2)
      .Stay(60)
      .Stairs(-1)
      .Stay(60)
      .Stairs(0)
      .Stay(60)
      .Stairs(1)
      .Stay(20)
      .Stairs(2)
      .Stay(60)
      .Stairs(1)
      .Stay(20)
      .Stairs(0)
      .Stay(60);
  SensorModel sensor;
  FloorTrackerOptions options;
  options.floor_height_m = 4.5;
  const RunResult r = Simulate(route, 0, options, sensor);
  EXPECT_GE(r.Rate(), 0.99) << Misses(r);
  EXPECT_EQ(r.floor_changes, route.FloorChanges());
}

TEST(FloorTracker, LevelTableCountsLiftRidesOverUnequalStoreys) {
  // Ground floor 6 m high, upper storeys 3.2 m, basements 3.5 m.
  const std::vector<double> elev = {-7.0, -3.5, 0.0, 6.0, 9.0, 12.0, 15.0};
  Route route(elev);
  route.Start(0)
      .Stay(60)
      .Stairs(1)
      .Stay(60)
      .Lift(4)
      .Stay(90)
      .Lift(-2)
      .Stay(90)
      .Stairs(-1)
      .Stay(60)
      .Lift(1)
      .Stay(60)
      .Stairs(2)
      .Stay(60);
  FloorTrackerOptions options;
  for (int f = -2; f <= 4; ++f) options.levels.push_back({f, elev[f + 2]});
  SensorModel sensor;
  const RunResult r = Simulate(route, 0, options, sensor);
  EXPECT_GE(r.Rate(), 0.99) << Misses(r);

  // Without the table (4 m storeys assumed), the 9 m ride from level 1 to 4
  // reads as round(9 / 4) = 2 storeys: the table is what makes lifts exact.
  FloorTrackerOptions uniform;
  const RunResult u = Simulate(route, 0, uniform, sensor);
  EXPECT_LT(u.Rate(), r.Rate());
}

TEST(FloorTracker, TableClampsToKnownLevels) {
  FloorTrackerOptions options;
  options.levels = {{0, 0.0}, {1, 4.0}};
  Route route({-8.0, -4.0, 0.0, 4.0, 8.0, 12.0, 16.0});
  route.Start(1).Stay(30).Lift(3).Stay(60);  // above the mapped top
  SensorModel sensor;
  auto t = FloorTracker::Create(options, 1);
  ASSERT_TRUE(t.ok());
  const RunResult r = Simulate(route, 1, options, sensor, 1e9);  // score nothing
  EXPECT_EQ(r.floor_changes, 0);
}

TEST(FloorTracker, ResumeAfterLongGapKeepsTheFloor) {
  // The app sleeps for 20 minutes on floor 1 while the weather moves 2 hPa
  // (~17 m): after the gap the walker is assumed on the same floor.
  Route route = Route::Uniform(4.0);
  route.Start(0).Stay(60).Stairs(1).Stay(1500).Stairs(2).Stay(120);
  SensorModel sensor;
  sensor.drift_hPa_per_hour = 6.0;
  sensor.gaps = {{200.0, 1400.0}};
  const RunResult r = Simulate(route, 0, FloorTrackerOptions{}, sensor);
  EXPECT_GE(r.Rate(), 0.99) << Misses(r);
  EXPECT_EQ(r.floor_changes, 2);
}

// What the tracker reports as height is the walker's height above the start
// floor, the weather taken out: 25 minutes on the ground floor while the
// pressure falls 3 hPa/h (about 10 m of apparent climb), then one 4 m storey
// up. Noise-free samples at the tracker's own temperature, so the heights
// are exact up to the smoothing.
TEST(FloorTracker, ReportedHeightHasTheWeatherDriftRemoved) {
  auto t = FloorTracker::Create({}, 0);
  ASSERT_TRUE(t.ok());
  const double scale_height_m = kDryAirGasConstant * (20.0 + 273.15) / kStandardGravity;
  const double start_hPa = 1000.0;
  const double drift_hPa_per_s = -3.0 / 3600.0;
  auto pressure = [&](double t_s, double z_m) {
    return (start_hPa + drift_hPa_per_s * t_s) * std::exp(-z_m / scale_height_m);
  };
  const double stay_s = 1500.0, climb_s = 20.0, end_s = 1600.0;
  auto true_height = [&](double t_s) {
    return t_s < stay_s ? 0.0 : std::min(4.0, 4.0 * (t_s - stay_s) / climb_s);
  };
  for (int i = 0; i <= static_cast<int>(end_s * 10); ++i) {
    const double t_s = 0.1 * i;
    ASSERT_EQ(
        t->Update({1'000'000'000 + int64_t{100'000'000} * i, pressure(t_s, true_height(t_s))}),
        PressureOutcome::kApplied);
    if (i == static_cast<int>(stay_s * 10) - 1) {
      // Before the stairs: the raw height has risen with the weather, the
      // reported one has not.
      const FloorEstimate& e = t->estimate();
      const double weather_m = PressureHeightM(pressure(t_s, 0.0), start_hPa, 20.0);
      EXPECT_GT(weather_m, 9.0);
      EXPECT_NEAR(e.raw_height_m, weather_m, 0.1);
      EXPECT_NEAR(e.drift_m, weather_m, 0.6);
      EXPECT_NEAR(e.height_m, 0.0, 0.6);
      EXPECT_EQ(e.floor, 0);
    }
  }
  const FloorEstimate& e = t->estimate();
  EXPECT_EQ(e.floor, 1);
  EXPECT_FALSE(e.in_transition);
  // Within a metre: the weather since the last re-anchoring on the ground
  // floor and during the climb is absorbed into floor 1's anchor, not into
  // drift_m (see FloorEstimate).
  EXPECT_NEAR(e.height_m, 4.0, 1.0);
  EXPECT_NEAR(e.height_m, e.raw_height_m - e.drift_m, 1e-9);
}

TEST(FloorTracker, SetFloorReanchors) {
  auto t = FloorTracker::Create({}, 0);
  ASSERT_TRUE(t.ok());
  int64_t ns = 0;
  for (int i = 0; i < 100; ++i) t->Update({ns += 100'000'000, 1000.0});
  ASSERT_TRUE(t->SetFloor(3).ok());
  EXPECT_EQ(t->floor(), 3);
  for (int i = 0; i < 100; ++i) t->Update({ns += 100'000'000, 1000.0});
  EXPECT_EQ(t->floor(), 3);
  // ~4.3 m up: floor 4.
  for (int i = 0; i < 100; ++i) t->Update({ns += 100'000'000, 999.5});
  EXPECT_EQ(t->floor(), 4);

  FloorTrackerOptions table;
  table.levels = {{0, 0.0}, {1, 4.0}};
  auto tt = FloorTracker::Create(table, 0);
  ASSERT_TRUE(tt.ok());
  EXPECT_EQ(tt->SetFloor(5).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(tt->SetFloor(1).ok());
}

}  // namespace
}  // namespace seamnav::core::floor
