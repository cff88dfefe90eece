#include "client/sim/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "client/sim/rng.h"

namespace seamnav::sim {
namespace {

// Random sub-streams of a run's seed (stream 1 is the walker, trajectory.cc).
enum : uint64_t {
  kDeviceStream = 2,
  kAccelStream = 3,
  kGyroStream = 4,
  kMagStream = 5,
  kLightStream = 6,
  kBaroStream = 7,
  kGnssStream = 8,
  kAccelJitterStream = 9,
  kGyroJitterStream = 10,
  kMagJitterStream = 11,
};

constexpr int64_t kNever = std::numeric_limits<int64_t>::max();
constexpr double kEarthRateRadps = 7.292115e-5;

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

// Sample times t0 + round(k / rate) + jitter, up to t_end.
class Ticker {
 public:
  Ticker() = default;
  Ticker(int64_t t0, int64_t t_end, double rate_hz, double jitter_s, uint64_t seed)
      : t0_(t0), t_end_(t_end), period_s_(1.0 / rate_hz), jitter_s_(jitter_s), rng_(seed) {
    Compute();
  }
  int64_t next() const { return next_; }
  void Advance() {
    ++k_;
    Compute();
  }

 private:
  void Compute() {
    double offset_s = static_cast<double>(k_) * period_s_;
    if (jitter_s_ > 0.0) {
      const double limit = 0.4 * period_s_;
      offset_s += std::clamp(rng_.Normal(jitter_s_), -limit, limit);
      offset_s = std::max(0.0, offset_s);
    }
    const int64_t t = t0_ + std::llround(offset_s * 1e9);
    next_ = t <= t_end_ ? t : kNever;
  }

  int64_t t0_ = 0;
  int64_t t_end_ = 0;
  double period_s_ = 1.0;
  double jitter_s_ = 0.0;
  Rng rng_{0};
  int64_t k_ = 0;
  int64_t next_ = kNever;
};

Eigen::Vector3d NormalVector(Rng& rng, double sigma) {
  const double x = rng.Normal(sigma);
  const double y = rng.Normal(sigma);
  const double z = rng.Normal(sigma);
  return {x, y, z};
}

}  // namespace

double NormalGravity(double lat_deg) {
  const double s2 = std::pow(std::sin(lat_deg * kDegToRad), 2);
  return 9.7803253359 * (1.0 + 0.00193185265241 * s2) / std::sqrt(1.0 - 0.00669437999013 * s2);
}

const char* SampleKindName(SampleKind kind) {
  switch (kind) {
    case SampleKind::kAccel:
      return "accel";
    case SampleKind::kGyro:
      return "gyro";
    case SampleKind::kMagUncalibrated:
      return "mag_uncalibrated";
    case SampleKind::kMagCalibrated:
      return "mag_calibrated";
    case SampleKind::kLight:
      return "light";
    case SampleKind::kProximity:
      return "proximity";
    case SampleKind::kPressure:
      return "pressure";
    case SampleKind::kGnssFix:
      return "gnss_fix";
    case SampleKind::kNmea:
      return "nmea";
  }
  return "unknown";
}

int64_t Sample::t_ns() const {
  return std::visit([](const auto& s) { return s.t_ns; }, data);
}

core::Status SimOptions::Validate() const {
  using core::InvalidArgument;
  if (core::Status st = motion.Validate(); !st.ok()) return st;
  if (!In(utc_start_unix_s, 0.0, 1e11))
    return InvalidArgument("utc_start_unix_s must be in [0, 1e11]");
  if (!In(imu_rate_hz, 10.0, 1000.0)) return InvalidArgument("imu_rate_hz must be in [10, 1000]");
  if (!In(timestamp_jitter_s, 0.0, 0.01)) {
    return InvalidArgument("timestamp_jitter_s must be in [0, 0.01]");
  }
  if (!In(truth_period_s, 0.01, 60.0))
    return InvalidArgument("truth_period_s must be in [0.01, 60]");
  if (!In(accel.noise_std_mps2, 0.0, 10.0) || !In(accel.bias_std_mps2, 0.0, 10.0)) {
    return InvalidArgument("accel noise/bias must be in [0, 10] m/s^2");
  }
  if (accel.bias_mps2 && !accel.bias_mps2->allFinite())
    return InvalidArgument("accel.bias_mps2 non-finite");
  if (accel.gravity_mps2 && !In(*accel.gravity_mps2, 9.0, 10.5)) {
    return InvalidArgument("accel.gravity_mps2 must be in [9, 10.5]");
  }
  if (!In(gyro.noise_std_radps, 0.0, 1.0) || !In(gyro.bias_min_radps, 0.0, 0.5) ||
      !In(gyro.bias_max_radps, gyro.bias_min_radps, 0.5) ||
      !In(gyro.bias_random_walk_radps_per_sqrt_s, 0.0, 0.1)) {
    return InvalidArgument(
        "gyro noise [0, 1] rad/s, bias 0 <= min <= max <= 0.5 rad/s, walk [0, 0.1]");
  }
  if (gyro.bias_radps && !gyro.bias_radps->allFinite())
    return InvalidArgument("gyro.bias_radps non-finite");
  if (!In(mag.rate_hz, 1.0, 1000.0)) return InvalidArgument("mag.rate_hz must be in [1, 1000]");
  if (!In(mag.noise_std_uT, 0.0, 20.0) || !In(mag.hard_iron_max_uT, 0.0, 1000.0) ||
      !In(mag.soft_iron_scale_max, 0.0, 0.5) || !In(mag.soft_iron_cross_max, 0.0, 0.5) ||
      !In(mag.bias_estimate_error_uT, 0.0, 100.0) || !In(mag.disturbance_scale, 0.0, 10.0)) {
    return InvalidArgument("mag noise/iron/scale parameters out of range");
  }
  if (mag.hard_iron_uT && !mag.hard_iron_uT->allFinite())
    return InvalidArgument("mag.hard_iron_uT non-finite");
  if (mag.soft_iron && (!mag.soft_iron->allFinite() || mag.soft_iron->determinant() < 0.1)) {
    return InvalidArgument("mag.soft_iron must be finite with determinant >= 0.1");
  }
  if (mag.decimal_year && !In(*mag.decimal_year, 1900.0, 2100.0)) {
    return InvalidArgument("mag.decimal_year must be in [1900, 2100]");
  }
  if (!In(light.rate_hz, 0.1, 100.0) || !In(light.sky_lux, 0.0, 200000.0) ||
      !In(light.sky_variation, 0.0, 2.0) || !In(light.sky_variation_tau_s, 0.1, 1e5) ||
      !In(light.noise_fraction, 0.0, 1.0) || !In(light.noise_floor_lux, 0.0, 1000.0) ||
      !In(light.time_constant_s, 0.0, 10.0) || !In(light.pocket_lux, 0.0, 1000.0)) {
    return InvalidArgument("light parameters out of range");
  }
  if (!In(proximity.far_cm, 0.0, 100.0) || !In(proximity.near_cm, 0.0, 100.0) ||
      !In(proximity.period_s, 0.0, 3600.0)) {
    return InvalidArgument("proximity parameters out of range");
  }
  if (!In(barometer.rate_hz, 0.1, 200.0) || !In(barometer.noise_std_hPa, 0.0, 10.0) ||
      !In(barometer.sea_level_hPa, 800.0, 1100.0) ||
      !In(barometer.drift_hPa_per_hour, -50.0, 50.0) ||
      !In(barometer.random_walk_hPa_per_sqrt_s, 0.0, 1.0)) {
    return InvalidArgument("barometer parameters out of range");
  }
  return gnss.Validate();
}

Simulator::Simulator(const Campus& campus, const Route& route, const SimOptions& options,
                     uint64_t seed)
    : campus_(campus),
      options_(options),
      seed_(seed),
      frame_(campus.origin),
      anomaly_(campus, options.campus_field_seed) {
  status_ = options_.Validate();
  if (!status_.ok()) return;
  Route r = route;
  r.floor_height_m = campus_.floor_height_m;
  core::StatusOr<Trajectory> tr = Trajectory::Build(r, options_.motion, seed_, options_.start_t_ns);
  if (!tr.ok()) {
    status_ = tr.status();
    return;
  }
  trajectory_ = std::move(tr).value();

  const double year = options_.mag.decimal_year.value_or(
      core::geo::DecimalYearFromUnixTime(options_.utc_start_unix_s));
  earth_field_ = core::geo::WorldMagneticModel(campus_.origin.lat_deg, campus_.origin.lon_deg,
                                               campus_.origin.alt_m, year);
  earth_enu_uT_ =
      Eigen::Vector3d(earth_field_.east_uT, earth_field_.north_uT, -earth_field_.down_uT);

  // Device errors: every draw is made whether or not it is overridden, so an
  // override never shifts the others.
  Rng rng(DeriveSeed(seed_, kDeviceStream));
  const Eigen::Vector3d accel_bias = NormalVector(rng, options_.accel.bias_std_mps2);
  Eigen::Vector3d gyro_bias;
  for (int i = 0; i < 3; ++i) {
    gyro_bias[i] =
        rng.Sign() * rng.Uniform(options_.gyro.bias_min_radps, options_.gyro.bias_max_radps);
  }
  Eigen::Vector3d hard_iron;
  for (int i = 0; i < 3; ++i) {
    hard_iron[i] = rng.Uniform(-options_.mag.hard_iron_max_uT, options_.mag.hard_iron_max_uT);
  }
  Eigen::Matrix3d soft = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) {
    soft(i, i) += rng.Uniform(-options_.mag.soft_iron_scale_max, options_.mag.soft_iron_scale_max);
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      soft(i, j) = soft(j, i) =
          rng.Uniform(-options_.mag.soft_iron_cross_max, options_.mag.soft_iron_cross_max);
    }
  }
  const Eigen::Vector3d estimate_error = NormalVector(rng, options_.mag.bias_estimate_error_uT);
  device_.accel_bias_mps2 = options_.accel.bias_mps2.value_or(accel_bias);
  device_.gyro_bias_radps = options_.gyro.bias_radps.value_or(gyro_bias);
  device_.hard_iron_uT = options_.mag.hard_iron_uT.value_or(hard_iron);
  device_.soft_iron = options_.mag.soft_iron.value_or(soft);
  device_.bias_estimate_uT = device_.hard_iron_uT + estimate_error;
  device_.gravity_mps2 =
      options_.accel.gravity_mps2.value_or(NormalGravity(campus_.origin.lat_deg));
}

core::StatusOr<Simulator> Simulator::Create(const Campus& campus, const Route& route,
                                            const SimOptions& options, uint64_t seed) {
  Simulator sim(campus, route, options, seed);
  if (!sim.status().ok()) return sim.status();
  return sim;
}

int64_t Simulator::end_t_ns() const {
  return trajectory_ ? trajectory_->end_t_ns() : options_.start_t_ns;
}

double Simulator::UtcAt(int64_t t_ns) const {
  return options_.utc_start_unix_s + static_cast<double>(t_ns - options_.start_t_ns) * 1e-9;
}

GroundTruth Simulator::TruthAt(int64_t t_ns) const {
  GroundTruth g;
  g.t_ns = t_ns;
  if (!trajectory_) return g;
  const Kinematics k = trajectory_->At(t_ns);
  g.east_m = k.position_m.x();
  g.north_m = k.position_m.y();
  g.height_m = k.position_m.z();
  g.level = static_cast<int>(std::lround(g.height_m / campus_.floor_height_m));
  const core::geo::Geodetic geo = frame_.ToGeodetic({g.east_m, g.north_m, g.height_m});
  g.lat_deg = geo.lat_deg;
  g.lon_deg = geo.lon_deg;
  g.heading_rad = k.heading_rad;
  const Eigen::Vector3d top = k.R_enu_body.col(1);
  if (top.head<2>().norm() > std::sin(10.0 * kDegToRad)) {
    double a = std::atan2(top.x(), top.y());
    if (a < 0.0) a += 2.0 * core::geo::kPi;
    g.device_heading_rad = a;
  }
  g.q_enu_body = Eigen::Quaterniond(k.R_enu_body).normalized();
  g.speed_mps = k.velocity_mps.head<2>().norm();
  g.distance_m = k.distance_m;
  g.step_index = k.steps;
  const Zone& zone = campus_.ZoneAt(k.position_m.head<2>());
  g.environment = zone.environment;
  g.indoor = zone.environment == EnvironmentClass::kIndoor;
  g.zone = zone.name;
  g.activity = k.activity;
  return g;
}

Recording Simulator::Record() const {
  Recording rec;
  Run([&rec](const Sample& s) { rec.samples.push_back(s); },
      [&rec](const GroundTruth& g) { rec.truth.push_back(g); });
  return rec;
}

void Simulator::Run(const SampleCallback& on_sample, const TruthCallback& on_truth) const {
  if (!status_.ok() || !trajectory_) return;
  const Trajectory& tr = *trajectory_;
  const SimOptions& o = options_;
  const int64_t t0 = o.start_t_ns;
  const int64_t t_end = tr.end_t_ns();
  const bool pocket = o.motion.carry == Carry::kPocket;
  auto emit = [&on_sample](SampleKind kind, SampleData data) {
    if (on_sample) on_sample(Sample{kind, std::move(data)});
  };

  enum Stream { kTick, kStep, kAccel, kGyro, kMag, kLight, kProx, kBaro, kGnss, kNumStreams };
  std::array<int64_t, kNumStreams> next;
  next.fill(kNever);

  // Truth.
  const int64_t tick_ns = std::llround(o.truth_period_s * 1e9);
  int64_t tick_k = 0;
  next[kTick] = on_truth ? t0 : kNever;
  size_t step_i = 0;
  const std::vector<StepEvent>& steps = tr.steps();
  if (on_truth && !steps.empty()) next[kStep] = steps[0].t_ns;

  // Inertial and magnetic.
  Ticker accel_tick, gyro_tick, mag_tick;
  if (o.accel.enabled) {
    accel_tick = Ticker(t0, t_end, o.imu_rate_hz, o.timestamp_jitter_s,
                        DeriveSeed(seed_, kAccelJitterStream));
    next[kAccel] = accel_tick.next();
  }
  if (o.gyro.enabled) {
    gyro_tick = Ticker(t0, t_end, o.imu_rate_hz, o.timestamp_jitter_s,
                       DeriveSeed(seed_, kGyroJitterStream));
    next[kGyro] = gyro_tick.next();
  }
  if (o.mag.enabled) {
    mag_tick =
        Ticker(t0, t_end, o.mag.rate_hz, o.timestamp_jitter_s, DeriveSeed(seed_, kMagJitterStream));
    next[kMag] = mag_tick.next();
  }
  Rng accel_rng(DeriveSeed(seed_, kAccelStream));
  Rng gyro_rng(DeriveSeed(seed_, kGyroStream));
  Rng mag_rng(DeriveSeed(seed_, kMagStream));
  Eigen::Vector3d gyro_bias = device_.gyro_bias_radps;
  int64_t gyro_last_t = t0;
  const double lat = campus_.origin.lat_deg * kDegToRad;
  const Eigen::Vector3d earth_rate_enu =
      o.gyro.earth_rate
          ? Eigen::Vector3d(0.0, kEarthRateRadps * std::cos(lat), kEarthRateRadps * std::sin(lat))
          : Eigen::Vector3d::Zero();

  // Light, proximity, barometer.
  Ticker light_tick, baro_tick;
  if (o.light.enabled) {
    light_tick = Ticker(t0, t_end, o.light.rate_hz, 0.0, 0);
    next[kLight] = light_tick.next();
  }
  Rng light_rng(DeriveSeed(seed_, kLightStream));
  GaussMarkov sky(o.light.sky_variation_tau_s, light_rng);
  bool light_started = false;
  double light_filtered = 0.0;
  int64_t light_last_t = t0;
  int64_t prox_k = 0;
  const int64_t prox_period_ns = std::llround(o.proximity.period_s * 1e9);
  if (o.proximity.enabled) next[kProx] = t0;
  if (o.barometer.enabled) {
    baro_tick = Ticker(t0, t_end, o.barometer.rate_hz, 0.0, 0);
    next[kBaro] = baro_tick.next();
  }
  Rng baro_rng(DeriveSeed(seed_, kBaroStream));
  double baro_walk = 0.0;
  int64_t baro_last_t = t0;

  // GNSS.
  std::optional<GnssReceiver> receiver;
  double gnss_utc = 0.0;
  int64_t gnss_meas_t = 0;
  const int64_t gnss_latency_ns = std::llround(o.gnss.latency_s * 1e9);
  auto gnss_schedule = [&](double utc) {
    gnss_utc = utc;
    gnss_meas_t = t0 + std::llround((utc - o.utc_start_unix_s) * 1e9);
    next[kGnss] = gnss_meas_t <= t_end ? gnss_meas_t + gnss_latency_ns : kNever;
  };
  if (o.gnss.enabled) {
    receiver.emplace(o.gnss, frame_, DeriveSeed(seed_, kGnssStream));
    gnss_schedule(std::ceil(o.utc_start_unix_s * o.gnss.rate_hz - 1e-9) / o.gnss.rate_hz);
  }

  for (;;) {
    int s = 0;
    for (int i = 1; i < kNumStreams; ++i) {
      if (next[i] < next[s]) s = i;
    }
    const int64_t t = next[s];
    if (t == kNever) break;
    switch (s) {
      case kTick: {
        on_truth(TruthAt(t));
        ++tick_k;
        const int64_t n = t0 + tick_k * tick_ns;
        next[kTick] = n <= t_end ? n : kNever;
        break;
      }
      case kStep: {
        const StepEvent& e = steps[step_i];
        GroundTruth g = TruthAt(t);
        g.trigger = GroundTruth::Trigger::kStep;
        g.step_index = e.index;
        g.step_length_m = e.length_m;
        on_truth(g);
        ++step_i;
        next[kStep] = step_i < steps.size() ? steps[step_i].t_ns : kNever;
        break;
      }
      case kAccel: {
        const Kinematics k = tr.At(t);
        const Eigen::Vector3d f_enu =
            k.accel_mps2 + Eigen::Vector3d(0.0, 0.0, device_.gravity_mps2);
        core::AccelSample a;
        a.t_ns = t;
        a.accel_mps2 = k.R_enu_body.transpose() * f_enu + device_.accel_bias_mps2 +
                       NormalVector(accel_rng, o.accel.noise_std_mps2);
        emit(SampleKind::kAccel, a);
        accel_tick.Advance();
        next[kAccel] = accel_tick.next();
        break;
      }
      case kGyro: {
        const double dt = static_cast<double>(t - gyro_last_t) * 1e-9;
        gyro_last_t = t;
        gyro_bias +=
            NormalVector(gyro_rng, o.gyro.bias_random_walk_radps_per_sqrt_s * std::sqrt(dt));
        const Eigen::Matrix3d R = tr.AttitudeAt(t);
        core::GyroSample g;
        g.t_ns = t;
        g.gyro_radps = tr.BodyRateAt(t) + R.transpose() * earth_rate_enu + gyro_bias +
                       NormalVector(gyro_rng, o.gyro.noise_std_radps);
        emit(SampleKind::kGyro, g);
        gyro_tick.Advance();
        next[kGyro] = gyro_tick.next();
        break;
      }
      case kMag: {
        const Kinematics k = tr.At(t);
        const Eigen::Vector3d p(k.position_m.x(), k.position_m.y(), k.phone_up_m);
        const Eigen::Vector3d b_enu = earth_enu_uT_ + o.mag.disturbance_scale * anomaly_.At(p);
        const Eigen::Vector3d raw = device_.soft_iron * (k.R_enu_body.transpose() * b_enu) +
                                    device_.hard_iron_uT +
                                    NormalVector(mag_rng, o.mag.noise_std_uT);
        if (o.mag.output != MagOutput::kCalibrated) {
          core::MagSample m;
          m.t_ns = t;
          m.mag_uT = raw;
          m.uncalibrated = true;
          if (o.mag.report_bias) m.bias_uT = device_.bias_estimate_uT;
          emit(SampleKind::kMagUncalibrated, m);
        }
        if (o.mag.output != MagOutput::kUncalibrated) {
          core::MagSample m;
          m.t_ns = t;
          m.mag_uT = raw - device_.bias_estimate_uT;
          m.uncalibrated = false;
          emit(SampleKind::kMagCalibrated, m);
        }
        mag_tick.Advance();
        next[kMag] = mag_tick.next();
        break;
      }
      case kLight: {
        const double dt = static_cast<double>(t - light_last_t) * 1e-9;
        light_last_t = t;
        sky.Step(dt, light_rng);
        double target = o.light.pocket_lux;
        if (!pocket) {
          const Kinematics k = tr.At(t);
          const Zone& zone = campus_.ZoneAt(k.position_m.head<2>());
          target = o.light.sky_lux * std::exp(o.light.sky_variation * sky.value()) *
                       zone.daylight_factor +
                   zone.artificial_lux;
        }
        if (!light_started || o.light.time_constant_s <= 0.0) {
          light_filtered = target;
          light_started = true;
        } else {
          light_filtered +=
              (1.0 - std::exp(-dt / o.light.time_constant_s)) * (target - light_filtered);
        }
        core::LightSample l;
        l.t_ns = t;
        const double n1 = light_rng.Normal();
        const double n2 = light_rng.Normal();
        l.lux = std::max(0.0, light_filtered * (1.0 + o.light.noise_fraction * n1) +
                                  o.light.noise_floor_lux * n2);
        emit(SampleKind::kLight, l);
        light_tick.Advance();
        next[kLight] = light_tick.next();
        break;
      }
      case kProx: {
        core::ProximitySample p;
        p.t_ns = t;
        p.distance_cm = pocket ? o.proximity.near_cm : o.proximity.far_cm;
        emit(SampleKind::kProximity, p);
        ++prox_k;
        const int64_t n = prox_period_ns > 0 ? t0 + prox_k * prox_period_ns : kNever;
        next[kProx] = n <= t_end ? n : kNever;
        break;
      }
      case kBaro: {
        const double dt = static_cast<double>(t - baro_last_t) * 1e-9;
        baro_last_t = t;
        baro_walk += baro_rng.Normal(o.barometer.random_walk_hPa_per_sqrt_s * std::sqrt(dt));
        const Kinematics k = tr.At(t);
        const double h_msl = campus_.origin.alt_m - o.gnss.geoid_separation_m + k.phone_up_m;
        const double p0 =
            o.barometer.sea_level_hPa +
            o.barometer.drift_hPa_per_hour * static_cast<double>(t - t0) * 1e-9 / 3600.0 +
            baro_walk;
        core::PressureSample p;
        p.t_ns = t;
        p.pressure_hPa = p0 * std::pow(1.0 - 2.25577e-5 * h_msl, 5.25588) +
                         baro_rng.Normal(o.barometer.noise_std_hPa);
        emit(SampleKind::kPressure, p);
        baro_tick.Advance();
        next[kBaro] = baro_tick.next();
        break;
      }
      case kGnss: {
        const Kinematics k = tr.At(gnss_meas_t);
        const Eigen::Vector3d p(k.position_m.x(), k.position_m.y(), k.phone_up_m);
        const Zone& zone = campus_.ZoneAt(k.position_m.head<2>());
        const GnssEpoch e = receiver->Update(gnss_meas_t, gnss_utc, p, k.velocity_mps, zone.sky);
        if (o.gnss.emit_fix && (e.valid || o.gnss.emit_invalid_fixes)) {
          emit(SampleKind::kGnssFix, e.fix);
        }
        if (o.gnss.emit_nmea) {
          for (const std::string& line : e.nmea)
            emit(SampleKind::kNmea, NmeaSentence{e.t_ns, line});
        }
        gnss_schedule(gnss_utc + 1.0 / o.gnss.rate_hz);
        break;
      }
      default:
        next[s] = kNever;
        break;
    }
  }
}

}  // namespace seamnav::sim
