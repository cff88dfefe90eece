#include "client/sim/trajectory.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "client/sim/rng.h"
#include "core/geo/wgs84.h"

namespace seamnav::sim {
namespace {

constexpr double kPi = core::geo::kPi;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kDeg = kPi / 180.0;
// Random stream of the walker's realisation (step lengths, durations, amplitudes).
constexpr uint64_t kWalkerStream = 1;
constexpr double kRateStepS = 1e-4;  // half-width of the attitude's central difference

double Wrap2Pi(double a) {
  a = std::fmod(a, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  return a;
}

double SmoothStep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

Eigen::Matrix3d RotX(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// Phone upright in a pocket: body x = walker forward, y = up, z = right
// (columns are the body axes in the walker frame x right, y forward, z up).
Eigen::Matrix3d PocketBase() {
  Eigen::Matrix3d m;
  m << 0, 0, 1,  //
      1, 0, 0,   //
      0, 1, 0;
  return m;
}

Eigen::Vector2d ArcPoint(const Eigen::Vector2d& p0, double psi0, double kappa, double sigma) {
  if (std::abs(kappa) < 1e-12) return p0 + sigma * Eigen::Vector2d(std::sin(psi0), std::cos(psi0));
  const double psi = psi0 + kappa * sigma;
  return p0 +
         Eigen::Vector2d(std::cos(psi0) - std::cos(psi), std::sin(psi) - std::sin(psi0)) / kappa;
}

// Distance profile within a step, u in [0, 1]: the speed oscillates by m
// around ds / T, and two cubic Hermite terms (zero at both ends) make the
// speed at the ends v0 and v1 (in distance per unit u), so the speed is
// continuous from step to step and zero at the start and end of a run.
void StepProfile(double ds, double m, double v0, double v1, double u, double* f, double* fd,
                 double* fdd) {
  const double base_end = ds * (1.0 + m);  // the oscillating profile's end speed
  const double c0 = v0 - base_end, c1 = v1 - base_end;
  const double u2 = u * u, u3 = u2 * u;
  *f = ds * (u + m * std::sin(kTwoPi * u) / kTwoPi) + c0 * (u3 - 2.0 * u2 + u) + c1 * (u3 - u2);
  *fd = ds * (1.0 + m * std::cos(kTwoPi * u)) + c0 * (3.0 * u2 - 4.0 * u + 1.0) +
        c1 * (3.0 * u2 - 2.0 * u);
  *fdd = -ds * kTwoPi * m * std::sin(kTwoPi * u) + c0 * (6.0 * u - 4.0) + c1 * (6.0 * u - 2.0);
}

}  // namespace

const char* ActivityName(Activity activity) {
  switch (activity) {
    case Activity::kStanding:
      return "standing";
    case Activity::kCalibrationDance:
      return "calibration_dance";
    case Activity::kWalking:
      return "walking";
    case Activity::kStairs:
      return "stairs";
    case Activity::kPivot:
      return "pivot";
    case Activity::kLift:
      return "lift";
  }
  return "unknown";
}

core::Status TrajectoryOptions::Validate() const {
  if (core::Status st = walker.Validate(); !st.ok()) return st;
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(initial_standstill_s, 0.0, 3600.0) || !in(final_standstill_s, 0.0, 3600.0)) {
    return core::InvalidArgument("initial/final_standstill_s must be in [0, 3600]");
  }
  if (!in(calibration_dance_s, 0.0, 600.0)) {
    return core::InvalidArgument("calibration_dance_s must be in [0, 600]");
  }
  if (calibration_dance_s > 0.0 && carry != Carry::kHandFlat) {
    return core::InvalidArgument("the calibration dance needs the phone in the hand (kHandFlat)");
  }
  if (!in(pocket_from_s, 0.0, 1e6) || (pocket_from_s > 0.0 && carry != Carry::kHandFlat)) {
    return core::InvalidArgument("pocket_from_s must be in [0, 1e6], with the phone in the hand");
  }
  return core::Status::Ok();
}

core::StatusOr<Trajectory> Trajectory::Build(const Route& route, const TrajectoryOptions& options,
                                             uint64_t seed, int64_t start_t_ns) {
  if (core::Status st = route.Validate(); !st.ok()) return st;
  if (core::Status st = options.Validate(); !st.ok()) return st;
  Trajectory tr;
  tr.route_ = route;
  tr.options_ = options;
  tr.start_t_ns_ = start_t_ns;
  const std::vector<Waypoint>& wps = route.waypoints;
  const WalkerProfile& wk = options.walker;
  const int n = static_cast<int>(wps.size());

  struct Leg {
    Eigen::Vector2d a, b, dir;
    double len = 0.0, ha = 0.0, hb = 0.0, psi = 0.0;
    Motion motion = Motion::kWalk;
  };
  std::vector<Leg> legs(n - 1);
  for (int i = 0; i + 1 < n; ++i) {
    Leg& L = legs[i];
    L.a = Eigen::Vector2d(wps[i].east_m, wps[i].north_m);
    L.b = Eigen::Vector2d(wps[i + 1].east_m, wps[i + 1].north_m);
    L.motion = wps[i].to_next;
    const Eigen::Vector2d d = L.b - L.a;
    L.len = L.motion == Motion::kLift ? 0.0 : d.norm();
    L.dir = L.len > 0.0 ? Eigen::Vector2d(d / L.len) : Eigen::Vector2d::Zero();
    L.psi = L.len > 0.0 ? std::atan2(d.x(), d.y()) : 0.0;
    L.ha = route.HeightOf(wps[i]);
    L.hb = route.HeightOf(wps[i + 1]);
  }

  // Rounded corners.
  std::vector<double> tangent(n, 0.0), radius(n, 0.0), turn(n, 0.0);
  std::vector<char> fillet(n, 0);
  for (int j = 1; j + 1 < n; ++j) {
    const Leg& in = legs[j - 1];
    const Leg& out = legs[j];
    if (in.len <= 0.0 || out.len <= 0.0 || wps[j].pause_s > 0.0) continue;
    const double d = core::geo::WrapPi(out.psi - in.psi);
    if (std::abs(d) < 1e-9 || std::abs(d) > 150.0 * kDeg) continue;
    double r = wps[j].turn_radius_m.value_or(route.turn_radius_m);
    double t = r * std::tan(0.5 * std::abs(d));
    const double limit = 0.5 * std::min(in.len, out.len);
    if (t > limit) {
      t = limit;
      r = t / std::tan(0.5 * std::abs(d));
    }
    if (r < 1e-3) continue;  // a sharp corner: pivot
    fillet[j] = 1;
    tangent[j] = t;
    radius[j] = r;
    turn[j] = d;
  }

  // The route as pieces of path and stops, in order.
  struct Item {
    bool is_stop = false;
    Piece piece;
    Phase stop;  // kind, duration in t1, psi, dpsi, h0, h1
  };
  std::vector<Item> items;
  double s = 0.0;
  double psi = 0.0;
  for (const Leg& L : legs) {
    if (L.len > 0.0) {
      psi = L.psi;
      break;
    }
  }
  const double psi_start = psi;
  const double h_start = route.HeightOf(wps[0]);
  double h = h_start;
  auto add_piece = [&](const Eigen::Vector2d& p0, double psi0, double kappa, double len, double h0,
                       double h1, Motion motion) {
    if (len < 1e-9) return;
    Item it;
    it.piece = Piece{p0, psi0, kappa, s, len, h0, h1, motion};
    items.push_back(it);
    s += len;
  };
  auto add_stop = [&](PhaseKind kind, double duration, double dpsi, double h0, double h1) {
    Item it;
    it.is_stop = true;
    it.stop.kind = kind;
    it.stop.t1 = duration;
    it.stop.psi = psi;
    it.stop.dpsi = dpsi;
    it.stop.h0 = h0;
    it.stop.h1 = h1;
    items.push_back(it);
  };
  for (int j = 0; j < n; ++j) {
    if (wps[j].pause_s > 0.0) add_stop(PhaseKind::kStand, wps[j].pause_s, 0.0, h, h);
    if (j == n - 1) break;
    if (!fillet[j]) {
      for (int k = j; k + 1 < n; ++k) {
        if (legs[k].len <= 0.0) continue;
        const double d = core::geo::WrapPi(legs[k].psi - psi);
        if (std::abs(d) > 1e-9) {
          add_stop(PhaseKind::kPivot, 0.5 + std::abs(d) / (wk.pivot_rate_dps * kDeg), d, h, h);
          psi = legs[k].psi;
        }
        break;
      }
    }
    const Leg& L = legs[j];
    if (L.motion == Motion::kLift) {
      const double dh = std::abs(L.hb - L.ha);
      const double v = wk.lift_speed_mps, acc = wk.lift_accel_mps2;
      const double ride =
          dh >= v * v / acc ? 2.0 * v / acc + (dh - v * v / acc) / v : 2.0 * std::sqrt(dh / acc);
      add_stop(PhaseKind::kLift, 2.0 * wk.lift_door_wait_s + ride, 0.0, L.ha, L.hb);
      h = L.hb;
      continue;
    }
    const double a = tangent[j];
    const double b = L.len - tangent[j + 1];
    auto height_at = [&L](double x) { return L.ha + (L.hb - L.ha) * x / L.len; };
    add_piece(L.a + L.dir * a, L.psi, 0.0, b - a, height_at(a), height_at(b), L.motion);
    psi = L.psi;
    h = L.hb;
    if (j + 1 < n - 1 && fillet[j + 1]) {
      const Leg& O = legs[j + 1];
      const double kappa = (turn[j + 1] > 0.0 ? 1.0 : -1.0) / radius[j + 1];
      const double half = 0.5 * radius[j + 1] * std::abs(turn[j + 1]);
      const Eigen::Vector2d p0 = L.a + L.dir * b;
      add_piece(p0, L.psi, kappa, half, height_at(b), L.hb, L.motion);
      const Eigen::Vector2d pm = ArcPoint(p0, L.psi, kappa, half);
      const double h_out = O.ha + (O.hb - O.ha) * tangent[j + 1] / O.len;
      add_piece(pm, L.psi + kappa * half, kappa, half, O.ha, h_out, O.motion);
      psi = O.psi;
    }
  }
  tr.length_m_ = s;

  // Timeline.
  Rng rng(DeriveSeed(seed, kWalkerStream));
  double t = 0.0;
  int64_t steps_done = 0;
  double s_now = 0.0;
  auto add_phase = [&](Phase ph, double duration) {
    ph.t0 = t;
    ph.t1 = t + duration;
    ph.steps_before = steps_done;
    t = ph.t1;
    tr.phases_.push_back(ph);
  };
  {
    Phase stand;
    stand.kind = PhaseKind::kStand;
    stand.psi = psi_start;
    stand.h0 = stand.h1 = h_start;
    add_phase(stand, options.initial_standstill_s);
    if (options.calibration_dance_s > 0.0) {
      Phase dance = stand;
      dance.kind = PhaseKind::kDance;
      add_phase(dance, options.calibration_dance_s);
      add_phase(stand, 1.0);
    }
  }
  std::vector<Piece> run;
  auto step_length = [&wk](Motion m) {
    return m == Motion::kStairs ? wk.stairs_step_length_m : wk.step_length_m;
  };
  auto step_frequency = [&wk](Motion m) {
    return m == Motion::kStairs ? wk.stairs_step_frequency_hz : wk.step_frequency_hz;
  };
  auto flush_run = [&]() {
    if (run.empty()) return;
    // Steps are spread evenly in "step units" tau = integral ds / L(s).
    std::vector<double> tau0(run.size());
    double total_tau = 0.0;
    for (size_t i = 0; i < run.size(); ++i) {
      tau0[i] = total_tau;
      total_tau += run[i].len / step_length(run[i].motion);
    }
    auto s_of_tau = [&](double tau) {
      for (size_t i = 0; i < run.size(); ++i) {
        const double span = run[i].len / step_length(run[i].motion);
        if (tau <= tau0[i] + span || i + 1 == run.size()) {
          return run[i].s0 + std::min(run[i].len, (tau - tau0[i]) * step_length(run[i].motion));
        }
      }
      return run.back().s0 + run.back().len;
    };
    auto motion_at = [&](double s_m) {
      for (const Piece& p : run) {
        if (s_m < p.s0 + p.len) return p.motion;
      }
      return run.back().motion;
    };
    int count = 1;
    std::vector<double> w;
    std::vector<int> shape;
    if (total_tau < 1.3) {
      w = {1.0};
      shape = {3};
    } else {
      count = std::max(2, static_cast<int>(std::lround(total_tau + 0.7)));
      w.assign(count, 1.0);
      shape.assign(count, 0);
      w.front() = wk.first_step_factor;
      w.back() = wk.last_step_factor;
      shape.front() = 1;
      shape.back() = 2;
    }
    double sum = 0.0;
    for (double& x : w) {
      x *= 1.0 + wk.step_length_jitter * rng.ClippedNormal(3.0);
      sum += x;
    }
    Phase walk;
    walk.kind = PhaseKind::kWalk;
    walk.s = run.front().s0;
    walk.step_begin = static_cast<int>(tr.steps_.size());
    const double t_begin = t;
    double tau = 0.0;
    double ts = t;
    for (int k = 0; k < count; ++k) {
      Step st;
      st.s0 = s_of_tau(tau);
      tau += w[k] * total_tau / sum;
      st.s1 = k + 1 == count ? run.back().s0 + run.back().len : s_of_tau(tau);
      st.motion = motion_at(st.s0 + 1e-6);
      st.shape = shape[k];
      double period =
          (1.0 + wk.step_period_jitter * rng.ClippedNormal(3.0)) / step_frequency(st.motion);
      if (st.shape != 0) period *= 1.15;
      st.amp =
          (1.0 + wk.step_amplitude_jitter * rng.ClippedNormal(3.0)) * (st.shape != 0 ? 0.6 : 1.0);
      st.t0 = ts;
      st.t1 = ts + period;
      ts = st.t1;
      tr.steps_.push_back(st);
    }
    walk.step_end = static_cast<int>(tr.steps_.size());
    // Speeds at the step boundaries (heel strikes, where the speed peaks):
    // (1 + m) times the mean of the two steps' average speeds; zero at the
    // ends of the run.
    for (int k = walk.step_begin; k + 1 < walk.step_end; ++k) {
      Step& a = tr.steps_[k];
      Step& b = tr.steps_[k + 1];
      const double v = (1.0 + wk.speed_modulation) * 0.5 *
                       ((a.s1 - a.s0) / (a.t1 - a.t0) + (b.s1 - b.s0) / (b.t1 - b.t0));
      a.v1_mps = v;
      b.v0_mps = v;
    }
    t = t_begin;
    add_phase(walk, ts - t_begin);
    steps_done += count;
    s_now = run.back().s0 + run.back().len;
    run.clear();
  };
  double last_psi = psi_start;
  double last_h = h_start;
  for (const Item& it : items) {
    if (!it.is_stop) {
      tr.pieces_.push_back(it.piece);
      run.push_back(it.piece);
      last_psi = it.piece.psi0 + it.piece.kappa * it.piece.len;
      last_h = it.piece.h1;
      continue;
    }
    flush_run();
    Phase ph = it.stop;
    ph.s = s_now;
    add_phase(ph, it.stop.t1);
    last_psi = ph.kind == PhaseKind::kPivot ? ph.psi + ph.dpsi : ph.psi;
    last_h = ph.kind == PhaseKind::kLift ? ph.h1 : ph.h0;
  }
  flush_run();
  {
    Phase stand;
    stand.kind = PhaseKind::kStand;
    stand.s = s_now;
    stand.psi = last_psi;
    stand.h0 = stand.h1 = last_h;
    add_phase(stand, options.final_standstill_s);
  }
  tr.duration_s_ = t;

  int64_t index = 0;
  for (const Step& st : tr.steps_) {
    StepEvent e;
    e.start_t_ns = start_t_ns + std::llround(st.t0 * 1e9);
    e.t_ns = start_t_ns + std::llround(st.t1 * 1e9);
    e.index = ++index;
    e.length_m = st.s1 - st.s0;
    e.motion = st.motion;
    tr.step_events_.push_back(e);
  }
  return tr;
}

int64_t Trajectory::end_t_ns() const { return start_t_ns_ + std::llround(duration_s_ * 1e9); }

Trajectory::PathPoint Trajectory::PathAt(double s) const {
  PathPoint pp;
  if (pieces_.empty()) {
    pp.p = Eigen::Vector2d(route_.waypoints.front().east_m, route_.waypoints.front().north_m);
    pp.psi = 0.0;
    pp.kappa = 0.0;
    pp.h = route_.HeightOf(route_.waypoints.front());
    pp.dh_ds = 0.0;
    return pp;
  }
  auto it = std::upper_bound(pieces_.begin(), pieces_.end(), s,
                             [](double v, const Piece& p) { return v < p.s0; });
  const Piece& p = it == pieces_.begin() ? pieces_.front() : *(it - 1);
  const double sigma = std::clamp(s - p.s0, 0.0, p.len);
  pp.p = ArcPoint(p.p0, p.psi0, p.kappa, sigma);
  pp.psi = p.psi0 + p.kappa * sigma;
  pp.kappa = p.kappa;
  pp.dh_ds = (p.h1 - p.h0) / p.len;
  pp.h = p.h0 + pp.dh_ds * sigma;
  return pp;
}

int Trajectory::PhaseIndex(double t) const {
  auto it = std::upper_bound(phases_.begin(), phases_.end(), t,
                             [](double v, const Phase& ph) { return v < ph.t0; });
  return it == phases_.begin() ? 0 : static_cast<int>(it - phases_.begin()) - 1;
}

double Trajectory::LiftHeight(const Phase& ph, double t, double* v, double* a) const {
  const WalkerProfile& wk = options_.walker;
  const double dir = ph.h1 >= ph.h0 ? 1.0 : -1.0;
  const double dist = std::abs(ph.h1 - ph.h0);
  const double amax = wk.lift_accel_mps2;
  double ta, tc, vpk;
  if (dist >= wk.lift_speed_mps * wk.lift_speed_mps / amax) {
    vpk = wk.lift_speed_mps;
    ta = vpk / amax;
    tc = (dist - vpk * ta) / vpk;
  } else {
    ta = std::sqrt(dist / amax);
    tc = 0.0;
    vpk = amax * ta;
  }
  const double tau = t - ph.t0 - wk.lift_door_wait_s;
  double x = 0.0, vel = 0.0, acc = 0.0;
  if (tau <= 0.0) {
    x = 0.0;
  } else if (tau < ta) {
    x = 0.5 * amax * tau * tau;
    vel = amax * tau;
    acc = amax;
  } else if (tau < ta + tc) {
    x = 0.5 * amax * ta * ta + vpk * (tau - ta);
    vel = vpk;
  } else if (tau < 2.0 * ta + tc) {
    const double r = tau - ta - tc;
    x = 0.5 * amax * ta * ta + vpk * tc + vpk * r - 0.5 * amax * r * r;
    vel = vpk - amax * r;
    acc = -amax;
  } else {
    x = dist;
  }
  if (v != nullptr) *v = dir * vel;
  if (a != nullptr) *a = dir * acc;
  return ph.h0 + dir * x;
}

Trajectory::Pose Trajectory::PoseAt(double t) const {
  const WalkerProfile& wk = options_.walker;
  const bool pocket = options_.carry == Carry::kPocket ||
                      (options_.pocket_from_s > 0.0 && t >= options_.pocket_from_s);
  const bool swinging = options_.carry == Carry::kSwinging;
  const Eigen::Matrix3d pocket_hold = PocketBase() * RotY(wk.pocket_yaw_deg * kDeg);
  auto flat = [&wk](double yaw, double pitch, double roll) {
    return Eigen::Matrix3d(RotZ(-(wk.hold_yaw_deg * kDeg + yaw)) *
                           RotX(wk.hold_pitch_deg * kDeg + pitch) *
                           RotY(wk.hold_roll_deg * kDeg + roll));
  };
  Pose pose;
  const Phase& ph = phases_[PhaseIndex(t)];
  switch (ph.kind) {
    case PhaseKind::kStand:
    case PhaseKind::kLift:
      pose.psi = ph.psi;
      pose.R_walker_body = pocket ? pocket_hold : swinging ? PocketBase() : flat(0.0, 0.0, 0.0);
      return pose;
    case PhaseKind::kPivot: {
      const double u = (t - ph.t0) / (ph.t1 - ph.t0);
      pose.psi = ph.psi + ph.dpsi * SmoothStep(u);
      pose.R_walker_body = pocket ? pocket_hold : swinging ? PocketBase() : flat(0.0, 0.0, 0.0);
      return pose;
    }
    case PhaseKind::kDance: {
      const double dur = ph.t1 - ph.t0;
      const double tau = std::clamp(t - ph.t0, 0.0, dur);
      const double w = SmoothStep(tau / 1.5) * SmoothStep((dur - tau) / 1.5);
      pose.psi = ph.psi;
      pose.R_walker_body =
          flat(2.0 * kTwoPi * SmoothStep(tau / dur), w * 70.0 * kDeg * std::sin(kTwoPi * tau / 4.3),
               w * 110.0 * kDeg * std::sin(kTwoPi * tau / 3.1));
      return pose;
    }
    case PhaseKind::kWalk:
      break;
  }
  auto it = std::upper_bound(steps_.begin() + ph.step_begin, steps_.begin() + ph.step_end, t,
                             [](double v, const Step& st) { return v < st.t0; });
  const int k = std::max(ph.step_begin, static_cast<int>(it - steps_.begin()) - 1);
  const Step& st = steps_[k];
  const double u = std::clamp((t - st.t0) / (st.t1 - st.t0), 0.0, 1.0);
  const double period = st.t1 - st.t0;
  double f, fd, fdd;
  StepProfile(st.s1 - st.s0, wk.speed_modulation, st.v0_mps * period, st.v1_mps * period, u, &f,
              &fd, &fdd);
  pose.psi = PathAt(st.s0 + f).psi;
  const double stride = std::sin(kPi * (k + u));
  if (pocket) {
    pose.R_walker_body = RotX(st.amp * wk.thigh_swing_deg * kDeg * stride) * pocket_hold;
  } else if (swinging) {
    // Against the leg of the same side.
    pose.R_walker_body = RotX(-st.amp * wk.arm_swing_deg * kDeg * stride) * PocketBase();
  } else {
    pose.R_walker_body = flat(st.amp * wk.sway_yaw_deg * kDeg * stride,
                              st.amp * wk.sway_pitch_deg * kDeg * std::sin(kTwoPi * u),
                              st.amp * wk.sway_roll_deg * kDeg * stride);
  }
  return pose;
}

Eigen::Matrix3d Trajectory::AttitudeAt(int64_t t_ns, double offset_s) const {
  const double t =
      std::clamp(static_cast<double>(t_ns - start_t_ns_) * 1e-9 + offset_s, 0.0, duration_s_);
  const Pose pose = PoseAt(t);
  return RotZ(-pose.psi) * pose.R_walker_body;
}

Eigen::Vector3d Trajectory::BodyRateAt(int64_t t_ns) const {
  const Eigen::Matrix3d r0 = AttitudeAt(t_ns, -kRateStepS);
  const Eigen::Matrix3d r1 = AttitudeAt(t_ns, kRateStepS);
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(r0.transpose() * r1).normalized());
  return aa.axis() * aa.angle() / (2.0 * kRateStepS);
}

Kinematics Trajectory::At(int64_t t_ns) const {
  const WalkerProfile& wk = options_.walker;
  Kinematics k;
  k.t_ns = t_ns;
  const double t = std::clamp(static_cast<double>(t_ns - start_t_ns_) * 1e-9, 0.0, duration_s_);
  const bool pocket = options_.carry == Carry::kPocket ||
                      (options_.pocket_from_s > 0.0 && t >= options_.pocket_from_s);
  const bool swinging = options_.carry == Carry::kSwinging;
  const Phase& ph = phases_[PhaseIndex(t)];
  const Pose pose = PoseAt(t);
  k.R_enu_body = RotZ(-pose.psi) * pose.R_walker_body;
  k.heading_rad = Wrap2Pi(pose.psi);
  k.steps = ph.steps_before;
  const double phone_height =
      pocket || swinging ? wk.phone_height_pocket_m : wk.phone_height_hand_m;
  if (ph.kind != PhaseKind::kWalk) {
    const PathPoint pp = PathAt(ph.s);
    double h = ph.h0;
    if (ph.kind == PhaseKind::kLift) {
      double v, a;
      h = LiftHeight(ph, t, &v, &a);
      k.velocity_mps.z() = v;
      k.accel_mps2.z() = a;
    }
    k.position_m = Eigen::Vector3d(pp.p.x(), pp.p.y(), h);
    k.distance_m = ph.s;
    k.phone_up_m = h + phone_height;
    switch (ph.kind) {
      case PhaseKind::kDance:
        k.activity = Activity::kCalibrationDance;
        break;
      case PhaseKind::kPivot:
        k.activity = Activity::kPivot;
        break;
      case PhaseKind::kLift:
        k.activity = Activity::kLift;
        break;
      default:
        k.activity = Activity::kStanding;
        break;
    }
    return k;
  }
  auto it = std::upper_bound(steps_.begin() + ph.step_begin, steps_.begin() + ph.step_end, t,
                             [](double v, const Step& st) { return v < st.t0; });
  const int idx = std::max(ph.step_begin, static_cast<int>(it - steps_.begin()) - 1);
  const Step& st = steps_[idx];
  const double period = st.t1 - st.t0;
  const double u = std::clamp((t - st.t0) / period, 0.0, 1.0);
  double f, fd, fdd;
  StepProfile(st.s1 - st.s0, wk.speed_modulation, st.v0_mps * period, st.v1_mps * period, u, &f,
              &fd, &fdd);
  const double s = st.s0 + f;
  const double sd = fd / period;
  const double sdd = fdd / (period * period);
  const PathPoint pp = PathAt(s);
  const Eigen::Vector3d fwd(std::sin(pp.psi), std::cos(pp.psi), 0.0);
  const Eigen::Vector3d right(std::cos(pp.psi), -std::sin(pp.psi), 0.0);
  k.position_m = Eigen::Vector3d(pp.p.x(), pp.p.y(), pp.h);
  k.velocity_mps = sd * fwd + Eigen::Vector3d(0.0, 0.0, sd * pp.dh_ds);
  k.accel_mps2 = sdd * fwd + sd * sd * pp.kappa * right + Eigen::Vector3d(0.0, 0.0, sdd * pp.dh_ds);
  // Gait: vertical bounce at the step frequency, lateral sway at the stride's.
  const double stride_phase = kPi * (idx + u);
  const double vertical =
      st.amp * wk.vertical_amplitude_mps2 *
      (std::cos(kTwoPi * u) +
       wk.second_harmonic_ratio * std::cos(2.0 * kTwoPi * u + wk.second_harmonic_phase_rad));
  k.accel_mps2 += Eigen::Vector3d(0.0, 0.0, vertical) +
                  st.amp * wk.lateral_amplitude_mps2 * std::sin(stride_phase) * right;
  if (pocket || swinging) {
    // The phone on the swinging thigh (or arm): offset r (0, sin a, -cos a)
    // in the walker frame below the hip (or shoulder); its second derivative.
    const double amp = st.amp * kDeg * (pocket ? wk.thigh_swing_deg : -wk.arm_swing_deg);
    const double w = kPi / period;
    const double alpha = amp * std::sin(stride_phase);
    const double alpha_d = amp * w * std::cos(stride_phase);
    const double alpha_dd = -amp * w * w * std::sin(stride_phase);
    const double r = pocket ? wk.hip_to_pocket_m : wk.shoulder_to_hand_m;
    const double fwd_acc = r * (alpha_dd * std::cos(alpha) - alpha_d * alpha_d * std::sin(alpha));
    const double up_acc = r * (alpha_dd * std::sin(alpha) + alpha_d * alpha_d * std::cos(alpha));
    k.accel_mps2 += fwd_acc * fwd + Eigen::Vector3d(0.0, 0.0, up_acc);
  }
  k.distance_m = s;
  k.phone_up_m = pp.h + phone_height;
  k.steps = ph.steps_before + (idx - ph.step_begin);
  k.activity = st.motion == Motion::kStairs ? Activity::kStairs : Activity::kWalking;
  return k;
}

}  // namespace seamnav::sim
