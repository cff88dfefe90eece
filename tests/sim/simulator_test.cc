#include "client/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "core/geo/wgs84.h"
#include "core/pdr/step_detector.h"

namespace seamnav::sim {
namespace {

using core::AccelSample;
using core::GnssFix;
using core::GyroSample;
using core::LightSample;
using core::MagSample;
using core::PressureSample;
using core::ProximitySample;

template <typename T>
std::vector<T> Of(const Recording& rec, SampleKind kind) {
  std::vector<T> out;
  for (const Sample& s : rec.samples) {
    if (s.kind == kind) out.push_back(std::get<T>(s.data));
  }
  return out;
}

Recording RecordRoute(const Route& route, const SimOptions& options = {}, uint64_t seed = 1) {
  const Simulator sim(DemoCampus(), route, options, seed);
  EXPECT_TRUE(sim.status().ok()) << sim.status().ToString();
  return sim.Record();
}

bool SameSample(const Sample& a, const Sample& b) {
  if (a.kind != b.kind || a.t_ns() != b.t_ns()) return false;
  return std::visit(
      [&b](const auto& x) {
        using T = std::decay_t<decltype(x)>;
        const T& y = std::get<T>(b.data);
        if constexpr (std::is_same_v<T, AccelSample>) return x.accel_mps2 == y.accel_mps2;
        if constexpr (std::is_same_v<T, GyroSample>) return x.gyro_radps == y.gyro_radps;
        if constexpr (std::is_same_v<T, MagSample>)
          return x.mag_uT == y.mag_uT && x.bias_uT == y.bias_uT && x.uncalibrated == y.uncalibrated;
        if constexpr (std::is_same_v<T, LightSample>) return x.lux == y.lux;
        if constexpr (std::is_same_v<T, ProximitySample>) return x.distance_cm == y.distance_cm;
        if constexpr (std::is_same_v<T, PressureSample>) return x.pressure_hPa == y.pressure_hPa;
        if constexpr (std::is_same_v<T, GnssFix>) {
          return x.valid == y.valid && x.lat_deg == y.lat_deg && x.lon_deg == y.lon_deg &&
                 x.hdop == y.hdop;
        }
        if constexpr (std::is_same_v<T, NmeaSentence>) return x.sentence == y.sentence;
        return false;
      },
      a.data);
}

// ------------------------------------------------------------ reproducibility

TEST(SimSimulator, SameSeedSameStreamDifferentSeedDiffers) {
  SimOptions o;
  o.timestamp_jitter_s = 0.0005;
  const Recording a = RecordRoute(MixedRoute(), o, 7);
  const Recording b = RecordRoute(MixedRoute(), o, 7);
  const Recording c = RecordRoute(MixedRoute(), o, 8);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_TRUE(SameSample(a.samples[i], b.samples[i])) << i;
  }
  ASSERT_EQ(a.truth.size(), b.truth.size());
  for (size_t i = 0; i < a.truth.size(); ++i) {
    EXPECT_EQ(a.truth[i].t_ns, b.truth[i].t_ns);
    EXPECT_EQ(a.truth[i].east_m, b.truth[i].east_m);
  }
  int differ = 0;
  const size_t n = std::min(a.samples.size(), c.samples.size());
  for (size_t i = 0; i < n; ++i) differ += !SameSample(a.samples[i], c.samples[i]);
  EXPECT_GT(differ, static_cast<int>(n / 2));
  // Running the same simulator twice gives the same stream too.
  const Simulator sim(DemoCampus(), IndoorCorridorRoute(), o, 3);
  const Recording r1 = sim.Record(), r2 = sim.Record();
  ASSERT_EQ(r1.samples.size(), r2.samples.size());
  for (size_t i = 0; i < r1.samples.size(); ++i)
    ASSERT_TRUE(SameSample(r1.samples[i], r2.samples[i]));
}

TEST(SimSimulator, SensorStreamsAreIndependent) {
  SimOptions all;
  SimOptions no_gyro_light = all;
  no_gyro_light.gyro.enabled = false;
  no_gyro_light.light.enabled = false;
  no_gyro_light.imu_rate_hz = 100.0;  // re-rating the IMU leaves the magnetometer alone
  const Recording a = RecordRoute(IndoorCorridorRoute(), all, 5);
  const Recording b = RecordRoute(IndoorCorridorRoute(), no_gyro_light, 5);
  EXPECT_TRUE(Of<GyroSample>(b, SampleKind::kGyro).empty());
  EXPECT_TRUE(Of<LightSample>(b, SampleKind::kLight).empty());
  const auto ma = Of<MagSample>(a, SampleKind::kMagUncalibrated);
  const auto mb = Of<MagSample>(b, SampleKind::kMagUncalibrated);
  ASSERT_EQ(ma.size(), mb.size());
  for (size_t i = 0; i < ma.size(); ++i) ASSERT_EQ(ma[i].mag_uT, mb[i].mag_uT);
  const auto pa = Of<PressureSample>(a, SampleKind::kPressure);
  const auto pb = Of<PressureSample>(b, SampleKind::kPressure);
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) ASSERT_EQ(pa[i].pressure_hPa, pb[i].pressure_hPa);
}

// ------------------------------------------------------------ rates and order

TEST(SimSimulator, RatesAndOrdering) {
  for (const double rate : {50.0, 100.0, 400.0}) {
    SimOptions o;
    o.imu_rate_hz = rate;
    o.timestamp_jitter_s = rate == 400.0 ? 0.0003 : 0.0;
    const Simulator sim(DemoCampus(), IndoorCorridorRoute(), o, 2);
    ASSERT_TRUE(sim.status().ok());
    const Recording rec = sim.Record();
    const double duration_s = static_cast<double>(sim.end_t_ns() - sim.start_t_ns()) * 1e-9;
    std::map<SampleKind, int> count;
    int64_t last = sim.start_t_ns();
    for (const Sample& s : rec.samples) {
      ++count[s.kind];
      ASSERT_GE(s.t_ns(), last);
      ASSERT_LE(s.t_ns(), sim.end_t_ns());
      last = s.t_ns();
    }
    EXPECT_NEAR(count[SampleKind::kAccel], duration_s * rate, 2.0) << rate;
    EXPECT_NEAR(count[SampleKind::kGyro], duration_s * rate, 2.0) << rate;
    EXPECT_NEAR(count[SampleKind::kMagUncalibrated], duration_s * 50.0, 2.0);
    EXPECT_EQ(count[SampleKind::kMagCalibrated], count[SampleKind::kMagUncalibrated]);
    EXPECT_NEAR(count[SampleKind::kLight], duration_s * 5.0, 2.0);
    EXPECT_NEAR(count[SampleKind::kPressure], duration_s * 10.0, 2.0);
    EXPECT_EQ(count[SampleKind::kProximity], 1);
    // Mean IMU period and jitter.
    const auto acc = Of<AccelSample>(rec, SampleKind::kAccel);
    const double mean_period = static_cast<double>(acc.back().t_ns - acc.front().t_ns) /
                               static_cast<double>(acc.size() - 1) * 1e-9;
    EXPECT_NEAR(mean_period, 1.0 / rate, 1e-6);
    double max_dev = 0.0;
    for (size_t i = 1; i < acc.size(); ++i) {
      ASSERT_GT(acc[i].t_ns, acc[i - 1].t_ns);
      max_dev = std::max(
          max_dev,
          std::abs(static_cast<double>(acc[i].t_ns - acc[i - 1].t_ns) * 1e-9 - 1.0 / rate));
    }
    if (o.timestamp_jitter_s > 0.0) {
      EXPECT_GT(max_dev, 1e-4);
    } else {
      EXPECT_LT(max_dev, 1e-8);
    }
    // Truth: a tick every second plus every step.
    int ticks = 0, steps = 0;
    int64_t last_truth = 0;
    for (const GroundTruth& g : rec.truth) {
      ASSERT_GE(g.t_ns, last_truth);
      last_truth = g.t_ns;
      if (g.trigger == GroundTruth::Trigger::kTick) {
        EXPECT_EQ((g.t_ns - sim.start_t_ns()) % 1'000'000'000, 0);
        ++ticks;
      } else {
        EXPECT_EQ(g.step_index, ++steps);
        EXPECT_GT(g.step_length_m, 0.2);
      }
    }
    EXPECT_EQ(ticks, static_cast<int>(std::floor(duration_s)) + 1);
    EXPECT_EQ(steps, static_cast<int>(sim.trajectory().steps().size()));
  }
}

TEST(SimSimulator, TruthAndSamplesInterleaveInTime) {
  std::vector<int64_t> times;
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), SimOptions{}, 1);
  sim.Run([&](const Sample& s) { times.push_back(s.t_ns()); },
          [&](const GroundTruth& g) { times.push_back(g.t_ns); });
  EXPECT_TRUE(std::is_sorted(times.begin(), times.end()));
  EXPECT_EQ(times.front(), SimOptions{}.start_t_ns);
}

// ------------------------------------------------------------ noise statistics

struct Moments {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d stddev = Eigen::Vector3d::Zero();
};

template <typename T, typename F>
Moments MomentsOf(const std::vector<T>& v, F value, int64_t from_ns, int64_t to_ns) {
  std::vector<Eigen::Vector3d> x;
  for (const T& s : v) {
    if (s.t_ns >= from_ns && s.t_ns < to_ns) x.push_back(value(s));
  }
  Moments m;
  for (const auto& e : x) m.mean += e;
  m.mean /= static_cast<double>(x.size());
  for (const auto& e : x) m.stddev += (e - m.mean).cwiseAbs2();
  m.stddev = (m.stddev / static_cast<double>(x.size() - 1)).cwiseSqrt();
  return m;
}

TEST(SimSimulator, StandstillNoiseMatchesTheOptions) {
  SimOptions o;
  o.motion.initial_standstill_s = 120.0;
  o.imu_rate_hz = 100.0;
  o.gyro.bias_random_walk_radps_per_sqrt_s = 0.0;
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), o, 9);
  const Recording rec = sim.Record();
  const int64_t t0 = sim.start_t_ns(), t1 = t0 + 118'000'000'000;
  const Eigen::Matrix3d R = sim.trajectory().AttitudeAt(t0);
  const DeviceErrors& dev = sim.device();

  const Moments acc = MomentsOf(
      Of<AccelSample>(rec, SampleKind::kAccel), [](const AccelSample& s) { return s.accel_mps2; },
      t0, t1);
  const Eigen::Vector3d g_body = R.transpose() * Eigen::Vector3d(0.0, 0.0, dev.gravity_mps2);
  EXPECT_NEAR(g_body.z(), dev.gravity_mps2 * std::cos(3.0 * kDegToRad), 1e-9);  // 3 deg hold pitch
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(acc.mean[i], g_body[i] + dev.accel_bias_mps2[i], 0.003);
    EXPECT_NEAR(acc.stddev[i], o.accel.noise_std_mps2, 0.003);
  }
  EXPECT_NEAR(dev.gravity_mps2, 9.7949, 5e-4);

  const Moments gyro = MomentsOf(
      Of<GyroSample>(rec, SampleKind::kGyro), [](const GyroSample& s) { return s.gyro_radps; }, t0,
      t1);
  const double lat = 32.0263 * kDegToRad;
  const Eigen::Vector3d earth = R.transpose() * Eigen::Vector3d(0.0, 7.292115e-5 * std::cos(lat),
                                                                7.292115e-5 * std::sin(lat));
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(std::abs(dev.gyro_bias_radps[i]), 0.5 * kDegToRad);
    EXPECT_LE(std::abs(dev.gyro_bias_radps[i]), 1.0 * kDegToRad);
    EXPECT_NEAR(gyro.mean[i], dev.gyro_bias_radps[i] + earth[i], 1e-4);
    EXPECT_NEAR(gyro.stddev[i], o.gyro.noise_std_radps, 1.5e-4);
  }

  const Moments mag = MomentsOf(
      Of<MagSample>(rec, SampleKind::kMagUncalibrated), [](const MagSample& s) { return s.mag_uT; },
      t0, t1);
  const Eigen::Vector3d expected =
      dev.soft_iron *
          (R.transpose() * (sim.earth_field_enu_uT() +
                            sim.anomaly_field().At(Eigen::Vector3d(-90.0, -40.0, 1.1)))) +
      dev.hard_iron_uT;
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mag.mean[i], expected[i], 0.03);
    EXPECT_NEAR(mag.stddev[i], o.mag.noise_std_uT, 0.02);
  }
  const Moments baro = MomentsOf(
      Of<PressureSample>(rec, SampleKind::kPressure),
      [](const PressureSample& s) { return Eigen::Vector3d(s.pressure_hPa, 0.0, 0.0); }, t0, t1);
  EXPECT_NEAR(baro.stddev[0], o.barometer.noise_std_hPa, 0.004);
  // 1013.25 hPa at sea level, 8.1 m above it: ~1012.27 hPa.
  EXPECT_NEAR(baro.mean[0], 1013.25 * std::pow(1.0 - 2.25577e-5 * 8.1, 5.25588), 0.05);
}

TEST(SimSimulator, GyroBiasRandomWalks) {
  SimOptions o;
  o.motion.initial_standstill_s = 600.0;
  o.gyro.noise_std_radps = 0.0;
  o.gyro.earth_rate = false;
  o.gyro.bias_random_walk_radps_per_sqrt_s = 0.01 * kDegToRad;
  double sum2 = 0.0;
  const int runs = 20;
  for (int seed = 0; seed < runs; ++seed) {
    o.accel.enabled = o.mag.enabled = o.light.enabled = o.barometer.enabled = o.gnss.enabled =
        false;
    const Simulator sim(DemoCampus(), OutdoorLoopRoute(), o, seed);
    const auto g = Of<GyroSample>(sim.Record(), SampleKind::kGyro);
    // After 599 s at rest: the bias moved by ~0.01 deg/s * sqrt(599 s) per axis.
    const GyroSample* at = nullptr;
    for (const GyroSample& s : g) {
      if (s.t_ns - sim.start_t_ns() >= 599'000'000'000) {
        at = &s;
        break;
      }
    }
    ASSERT_NE(at, nullptr);
    sum2 += (at->gyro_radps - sim.device().gyro_bias_radps).squaredNorm() / 3.0;
  }
  const double expected = 0.01 * kDegToRad * std::sqrt(599.0);
  EXPECT_NEAR(std::sqrt(sum2 / runs), expected, 0.3 * expected);
}

// ------------------------------------------------------------ motion signals

TEST(SimSimulator, AccelerometerIntegratesToTheTrueVelocity) {
  SimOptions o;
  o.imu_rate_hz = 200.0;
  o.accel.noise_std_mps2 = 0.0;
  o.accel.bias_mps2 = Eigen::Vector3d::Zero();
  o.motion.walker.lateral_amplitude_mps2 = 0.0;  // the sway is not in the truth position
  const Simulator sim(DemoCampus(), IndoorCorridorRoute(), o, 4);
  const auto acc = Of<AccelSample>(sim.Record(), SampleKind::kAccel);
  const Trajectory& tr = sim.trajectory();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  double max_err = 0.0;
  for (size_t i = 1; i < acc.size(); ++i) {
    const double dt = static_cast<double>(acc[i].t_ns - acc[i - 1].t_ns) * 1e-9;
    auto a_enu = [&](const AccelSample& s) {
      return Eigen::Vector3d(tr.AttitudeAt(s.t_ns) * s.accel_mps2 -
                             Eigen::Vector3d(0.0, 0.0, sim.device().gravity_mps2));
    };
    v += 0.5 * dt * (a_enu(acc[i - 1]) + a_enu(acc[i]));
    const Eigen::Vector3d truth = tr.At(acc[i].t_ns).velocity_mps;
    max_err = std::max(max_err, (v - truth).head<2>().norm());
  }
  // The vertical gait bounce integrates to +-2 cm/s of vertical speed only;
  // horizontally the integration follows the truth except for discretisation.
  EXPECT_LT(max_err, 0.05);
}

TEST(SimSimulator, GyroIntegratesToTheTrueAttitude) {
  SimOptions o;
  o.imu_rate_hz = 200.0;
  o.gyro.bias_radps = Eigen::Vector3d::Zero();
  o.gyro.bias_random_walk_radps_per_sqrt_s = 0.0;
  o.gyro.noise_std_radps = 0.0;
  o.gyro.earth_rate = false;
  o.motion.calibration_dance_s = 15.0;
  const Simulator sim(DemoCampus(), TwoFloorRoute(), o, 6);
  const auto gyro = Of<GyroSample>(sim.Record(), SampleKind::kGyro);
  const Trajectory& tr = sim.trajectory();
  Eigen::Quaterniond q(tr.AttitudeAt(gyro.front().t_ns));
  double max_err = 0.0;
  for (size_t i = 1; i < gyro.size(); ++i) {
    const double dt = static_cast<double>(gyro[i].t_ns - gyro[i - 1].t_ns) * 1e-9;
    const Eigen::Vector3d w = 0.5 * (gyro[i - 1].gyro_radps + gyro[i].gyro_radps);
    if (w.norm() > 0.0)
      q = q * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm() * dt, w.normalized()));
    q.normalize();
    max_err = std::max(max_err, q.angularDistance(Eigen::Quaterniond(tr.AttitudeAt(gyro[i].t_ns))));
  }
  EXPECT_LT(max_err, 1.0 * kDegToRad);
}

TEST(SimSimulator, GaitAmplitudeAndStepDetection) {
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), SimOptions{}, 10);
  const Recording rec = sim.Record();
  const auto acc = Of<AccelSample>(rec, SampleKind::kAccel);
  // Mid-walk, the phone's z (vertical when flat) swings by ~2 x 2 m/s^2.
  const int64_t mid = sim.start_t_ns() + 60'000'000'000;
  double lo = 1e9, hi = -1e9;
  for (const AccelSample& s : acc) {
    if (s.t_ns >= mid && s.t_ns < mid + 5'000'000'000) {
      lo = std::min(lo, s.accel_mps2.z());
      hi = std::max(hi, s.accel_mps2.z());
    }
  }
  EXPECT_GT(hi - lo, 3.0);
  EXPECT_LT(hi - lo, 8.0);
  // The project's step detector (eq. 2) counts them.
  for (const auto axis :
       {core::pdr::VerticalAxis::kPhoneZ, core::pdr::VerticalAxis::kGravityProjected}) {
    core::pdr::StepDetectorOptions so;
    so.axis = axis;
    core::pdr::StepDetector det(so);
    int64_t n = 0;
    for (const AccelSample& s : acc) det.Add(s, [&n](const core::pdr::StepEvent&) { ++n; });
    const double truth = static_cast<double>(sim.trajectory().steps().size());
    EXPECT_NEAR(static_cast<double>(n), truth, 0.02 * truth);
  }
}

// ------------------------------------------------------------ magnetometer

TEST(SimSimulator, MagnetometerCalibrationRecoversTheWmmField) {
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), SimOptions{}, 11);
  const Recording rec = sim.Record();
  const auto raw = Of<MagSample>(rec, SampleKind::kMagUncalibrated);
  const auto cal = Of<MagSample>(rec, SampleKind::kMagCalibrated);
  ASSERT_EQ(raw.size(), cal.size());
  const DeviceErrors& dev = sim.device();
  const double F = sim.earth_field().total_uT;
  EXPECT_NEAR(F, 50.2, 1.0);  // WMM2025 near Nanjing
  const Eigen::Matrix3d K_inv = dev.soft_iron.inverse();
  double worst_true_cal = 0.0, worst_android = 0.0, worst_raw_dev = 0.0;
  for (size_t i = 0; i < raw.size(); ++i) {
    ASSERT_EQ(raw[i].t_ns, cal[i].t_ns);
    ASSERT_TRUE(raw[i].bias_uT.has_value());
    EXPECT_FALSE(cal[i].bias_uT.has_value());
    EXPECT_TRUE(raw[i].uncalibrated);
    EXPECT_FALSE(cal[i].uncalibrated);
    // Android's identity: uncalibrated = calibrated + bias.
    EXPECT_LT((raw[i].mag_uT - *raw[i].bias_uT - cal[i].mag_uT).norm(), 1e-9);
    // Eq. (9): H_t = K^-1 (H_m - H0).
    worst_true_cal = std::max(
        worst_true_cal, std::abs((K_inv * (raw[i].mag_uT - dev.hard_iron_uT)).norm() / F - 1.0));
    worst_android = std::max(worst_android, std::abs(cal[i].mag_uT.norm() / F - 1.0));
    worst_raw_dev = std::max(worst_raw_dev, std::abs(raw[i].mag_uT.norm() / F - 1.0));
  }
  EXPECT_LT(worst_true_cal, 0.05);  // noise 0.4 uT x 4 sigma + the open-field anomaly
  EXPECT_LT(worst_android, 0.12);   // hard iron removed, soft iron (<= 5 %) left
  EXPECT_GT(worst_raw_dev, 0.2);    // the hard iron of tens of uT is there to calibrate
  const Eigen::Vector3d h0 = dev.hard_iron_uT;
  EXPECT_GT(h0.cwiseAbs().maxCoeff(), 5.0);
  EXPECT_LE(h0.cwiseAbs().maxCoeff(), 50.0);
}

TEST(SimSimulator, CalibrationDanceCoversTheSphere) {
  SimOptions o;
  o.motion.calibration_dance_s = 15.0;
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), o, 12);
  const auto raw = Of<MagSample>(sim.Record(), SampleKind::kMagUncalibrated);
  const int64_t from = sim.start_t_ns() + 3'000'000'000, to = from + 15'000'000'000;
  const DeviceErrors& dev = sim.device();
  const Eigen::Matrix3d K_inv = dev.soft_iron.inverse();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  std::array<int, 8> octants{};
  int n = 0;
  for (const MagSample& m : raw) {
    if (m.t_ns < from || m.t_ns >= to) continue;
    const Eigen::Vector3d u = (K_inv * (m.mag_uT - dev.hard_iron_uT)).normalized();
    scatter += u * u.transpose();
    ++octants[(u.x() > 0) + 2 * (u.y() > 0) + 4 * (u.z() > 0)];
    ++n;
  }
  ASSERT_GT(n, 700);
  scatter /= n;
  // Directions spread over all three axes (uniform on the sphere: 1/3 each).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.12);
  for (int c : octants) EXPECT_GT(c, n / 50);
}

TEST(SimSimulator, MagneticVarianceSeparatesIndoorFromOutdoor) {
  // The paper's II-B: total variance per second < 3 outdoors, > 5 indoors
  // (threshold 4 uT^2). Straight walking only (turns rotate the field).
  const Simulator sim(DemoCampus(), CampusTourRoute(), SimOptions{}, 13);
  const Recording rec = sim.Record();
  const auto cal = Of<MagSample>(rec, SampleKind::kMagCalibrated);
  std::map<EnvironmentClass, std::vector<double>> by_env;
  for (int64_t w = sim.start_t_ns(); w + 1'000'000'000 <= sim.end_t_ns(); w += 1'000'000'000) {
    const GroundTruth a = sim.TruthAt(w), b = sim.TruthAt(w + 1'000'000'000);
    if (a.activity != Activity::kWalking || b.activity != Activity::kWalking) continue;
    if (a.environment != b.environment) continue;
    if (std::abs(core::geo::WrapPi(b.heading_rad - a.heading_rad)) > 5.0 * kDegToRad) continue;
    std::vector<Eigen::Vector3d> x;
    for (const MagSample& m : cal) {
      if (m.t_ns >= w && m.t_ns < w + 1'000'000'000) x.push_back(m.mag_uT);
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& e : x) mean += e;
    mean /= static_cast<double>(x.size());
    double tv = 0.0;
    for (const auto& e : x) tv += (e - mean).squaredNorm();
    by_env[a.environment].push_back(tv / static_cast<double>(x.size() - 1));
  }
  auto share_below = [](const std::vector<double>& v, double thr) {
    return static_cast<double>(
               std::count_if(v.begin(), v.end(), [thr](double x) { return x < thr; })) /
           static_cast<double>(v.size());
  };
  ASSERT_GT(by_env[EnvironmentClass::kOpen].size(), 100u);
  ASSERT_GT(by_env[EnvironmentClass::kIndoor].size(), 40u);
  EXPECT_GT(share_below(by_env[EnvironmentClass::kOpen], 3.0), 0.9);
  EXPECT_GT(share_below(by_env[EnvironmentClass::kOpen], 4.0), 0.98);
  EXPECT_GT(share_below(by_env[EnvironmentClass::kNearBuilding], 4.0), 0.9);
  EXPECT_LT(share_below(by_env[EnvironmentClass::kIndoor], 4.0), 0.2);
}

TEST(SimSimulator, AnomaliesAreStrongerIndoorsAndRepeatable) {
  const Campus c = DemoCampus();
  const MagneticAnomalyField f(c, 2018);
  EXPECT_DOUBLE_EQ(f.SigmaAt(Vec2(30.0, 12.0)), 10.0);
  EXPECT_DOUBLE_EQ(f.SigmaAt(Vec2(-90.0, 0.0)), c.magnetic_open_sigma_uT);
  EXPECT_NEAR(f.SigmaAt(Vec2(30.0, -3.0)), 10.0 * std::exp(-1.0), 1e-9);
  double indoor2 = 0.0, open2 = 0.0;
  for (int i = 0; i < 200; ++i) {
    indoor2 += f.At(Eigen::Vector3d(10.0 + 0.35 * i, 12.0, 1.1)).squaredNorm();
    open2 += f.At(Eigen::Vector3d(-140.0 + 0.5 * i, 0.0, 1.1)).squaredNorm();
  }
  EXPECT_GT(std::sqrt(indoor2 / 200.0), 8.0);  // 3 components of ~10 uT, plus columns
  EXPECT_LT(std::sqrt(open2 / 200.0), 1.0);
  EXPECT_EQ(f.At(Eigen::Vector3d(20.0, 12.0, 1.1)),
            MagneticAnomalyField(c, 2018).At({20.0, 12.0, 1.1}));
  // Correlated over metres: 10 cm apart nearly equal, far apart not.
  const Eigen::Vector3d p(30.0, 12.0, 1.1);
  EXPECT_LT((f.At(p) - f.At(p + Eigen::Vector3d(0.1, 0.0, 0.0))).norm(), 2.0);
}

// ------------------------------------------------------------ GNSS, light, baro

TEST(SimSimulator, GnssAbsentIndoorsDegradedInThePassage) {
  SimOptions o;
  o.gnss.emit_invalid_fixes = true;
  const Simulator sim(DemoCampus(), CampusTourRoute(), o, 14);
  const Recording rec = sim.Record();
  const core::geo::LocalFrame frame(DemoCampus().origin);
  std::map<std::string, int> epochs, valid;
  std::map<std::string, std::vector<double>> err, hdop;
  for (const GnssFix& f : Of<GnssFix>(rec, SampleKind::kGnssFix)) {
    const GroundTruth g = sim.TruthAt(f.t_ns);
    ASSERT_TRUE(f.utc_s.has_value());
    EXPECT_NEAR(*f.utc_s, sim.UtcAt(f.t_ns), 1e-6);
    EXPECT_DOUBLE_EQ(*f.utc_s, std::round(*f.utc_s));  // whole UTC seconds
    const std::string key = g.zone == "Building A" || g.zone == "Wing B"
                                ? "deep_indoor"
                                : EnvironmentClassName(g.environment);
    ++epochs[key];
    if (!f.valid) continue;
    ++valid[key];
    const core::geo::Enu e = frame.ToEnu({f.lat_deg, f.lon_deg, *f.alt_m});
    err[key].push_back(std::hypot(e.east_m - g.east_m, e.north_m - g.north_m));
    hdop[key].push_back(*f.hdop);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  EXPECT_GT(epochs["deep_indoor"], 50);
  EXPECT_EQ(valid["deep_indoor"], 0);
  EXPECT_LE(valid["indoor"], epochs["indoor"] / 2);  // entrance halls: occasional poor fixes
  EXPECT_EQ(valid["open"], epochs["open"]);
  EXPECT_GT(valid["semi_open"], epochs["semi_open"] / 2);
  EXPECT_LT(median(hdop["open"]), 1.0);
  EXPECT_GT(median(hdop["semi_open"]), 1.2 * median(hdop["open"]));
  EXPECT_LT(median(err["open"]), 3.0);
  EXPECT_GT(median(err["semi_open"]), 2.0 * median(err["open"]));
  // Fixes come back within seconds outdoors after the building.
  EXPECT_GT(valid["near_building"], epochs["near_building"] * 8 / 10);
}

TEST(SimSimulator, NmeaStreamMatchesTheFixes) {
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), SimOptions{}, 15);
  const Recording rec = sim.Record();
  const auto fixes = Of<GnssFix>(rec, SampleKind::kGnssFix);
  const auto nmea = Of<NmeaSentence>(rec, SampleKind::kNmea);
  int gga = 0;
  for (const NmeaSentence& s : nmea) {
    ASSERT_EQ(s.sentence.front(), '$');
    ASSERT_EQ(s.sentence[s.sentence.size() - 3], '*');
    gga += s.sentence.compare(3, 3, "GGA") == 0;
  }
  EXPECT_EQ(gga, static_cast<int>(fixes.size()));
  EXPECT_NEAR(static_cast<double>(fixes.size()), sim.trajectory().duration_s(), 1.5);
}

TEST(SimSimulator, LightAndProximityByEnvironment) {
  const Simulator sim(DemoCampus(), CampusTourRoute(), SimOptions{}, 16);
  const Recording rec = sim.Record();
  std::map<EnvironmentClass, std::vector<double>> lux;
  for (const LightSample& l : Of<LightSample>(rec, SampleKind::kLight)) {
    lux[sim.TruthAt(l.t_ns).environment].push_back(l.lux);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  EXPECT_GT(median(lux[EnvironmentClass::kOpen]), 2000.0);
  EXPECT_LT(median(lux[EnvironmentClass::kOpen]), 20000.0);
  EXPECT_GT(median(lux[EnvironmentClass::kNearBuilding]), 1000.0);
  // Under the passage's roof: below the paper's 500 lux outdoor threshold.
  EXPECT_GT(median(lux[EnvironmentClass::kSemiOpen]), 150.0);
  EXPECT_LT(median(lux[EnvironmentClass::kSemiOpen]), 500.0);
  EXPECT_GT(median(lux[EnvironmentClass::kIndoor]), 100.0);
  EXPECT_LT(median(lux[EnvironmentClass::kIndoor]), 400.0);
  const auto prox = Of<ProximitySample>(rec, SampleKind::kProximity);
  ASSERT_EQ(prox.size(), 1u);
  EXPECT_DOUBLE_EQ(prox[0].distance_cm, 5.0);

  SimOptions pocket;
  pocket.motion.carry = Carry::kPocket;
  pocket.proximity.period_s = 10.0;
  const Simulator psim(DemoCampus(), CampusTourRoute(), pocket, 16);
  const Recording prec = psim.Record();
  for (const LightSample& l : Of<LightSample>(prec, SampleKind::kLight)) EXPECT_LT(l.lux, 5.0);
  const auto pprox = Of<ProximitySample>(prec, SampleKind::kProximity);
  EXPECT_GT(pprox.size(), 30u);
  for (const ProximitySample& p : pprox) EXPECT_DOUBLE_EQ(p.distance_cm, 0.0);
  // Pocket: the phone stands upright, gravity on +y.
  const auto acc = Of<AccelSample>(prec, SampleKind::kAccel);
  EXPECT_GT(acc.front().accel_mps2.y(), 9.0);
}

TEST(SimSimulator, BarometerSeesTheFloors) {
  SimOptions o;
  o.barometer.drift_hPa_per_hour = 0.0;
  o.barometer.random_walk_hPa_per_sqrt_s = 0.0;
  const Simulator sim(DemoCampus(), TwoFloorRoute(), o, 17);
  const Recording rec = sim.Record();
  std::map<int, std::vector<double>> by_level;
  for (const PressureSample& p : Of<PressureSample>(rec, SampleKind::kPressure)) {
    const GroundTruth g = sim.TruthAt(p.t_ns);
    if (g.activity == Activity::kWalking && std::abs(g.height_m - 4.0 * g.level) < 1e-9) {
      by_level[g.level].push_back(p.pressure_hPa);
    }
  }
  ASSERT_EQ(by_level.size(), 2u);
  auto mean = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  // ~0.12 hPa per metre near sea level: 4 m = ~0.47 hPa.
  EXPECT_NEAR(mean(by_level[0]) - mean(by_level[1]), 0.47, 0.03);
}

TEST(SimSimulator, TruthRecords) {
  const Simulator sim(DemoCampus(), TwoFloorRoute(), SimOptions{}, 18);
  const Recording rec = sim.Record();
  bool first_floor = false;
  for (const GroundTruth& g : rec.truth) {
    EXPECT_EQ(g.indoor, g.environment == EnvironmentClass::kIndoor);
    EXPECT_TRUE(g.indoor);
    first_floor |= g.level == 1;
    EXPECT_NEAR(g.q_enu_body.norm(), 1.0, 1e-12);
    ASSERT_TRUE(g.device_heading_rad.has_value());
    EXPECT_LT(std::abs(core::geo::WrapPi(*g.device_heading_rad - g.heading_rad)), 3.0 * kDegToRad);
  }
  EXPECT_TRUE(first_floor);
  const GroundTruth start = sim.TruthAt(sim.start_t_ns());
  EXPECT_EQ(start.zone, "Building A");
  EXPECT_NEAR(start.east_m, 68.625, 1e-9);                     // in front of door 116
  EXPECT_NEAR(start.heading_rad, 1.5 * core::geo::kPi, 1e-9);  // west: door on the right
  const core::geo::Geodetic geo =
      core::geo::LocalFrame(DemoCampus().origin).ToGeodetic({start.east_m, start.north_m, 0.0});
  EXPECT_NEAR(start.lat_deg, geo.lat_deg, 1e-12);
}

TEST(SimSimulator, InvalidOptionsEmitNothing) {
  SimOptions o;
  o.imu_rate_hz = 5.0;
  const Simulator sim(DemoCampus(), OutdoorLoopRoute(), o, 1);
  EXPECT_FALSE(sim.status().ok());
  int n = 0;
  sim.Run([&n](const Sample&) { ++n; }, [&n](const GroundTruth&) { ++n; });
  EXPECT_EQ(n, 0);
  EXPECT_FALSE(Simulator::Create(DemoCampus(), OutdoorLoopRoute(), o, 1).ok());
  Route bad = OutdoorLoopRoute();
  bad.waypoints.resize(1);
  EXPECT_FALSE(Simulator::Create(DemoCampus(), bad, SimOptions{}, 1).ok());
  SimOptions m;
  m.mag.soft_iron = Eigen::Matrix3d::Zero();
  EXPECT_FALSE(m.Validate().ok());
  EXPECT_TRUE(Simulator::Create(DemoCampus(), OutdoorLoopRoute(), SimOptions{}, 1).ok());
}

}  // namespace
}  // namespace seamnav::sim
