#include "core/pdr/walk_axis.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <string>

#include "core/geo/wgs84.h"

namespace seamnav::core::pdr {

Status WalkAxisOptions::Validate() const {
  if (window_steps < 1 || window_steps > WalkAxisEstimator::kMaxWindow) {
    return InvalidArgument("window_steps: " + std::to_string(window_steps) + " is outside [1, " +
                           std::to_string(WalkAxisEstimator::kMaxWindow) + "]");
  }
  if (!(min_resultant >= 0.0 && min_resultant <= 1.0)) {
    return InvalidArgument("min_resultant must be in [0, 1]");
  }
  if (!(min_sign_correlation >= 0.0 && min_sign_correlation <= 1.0)) {
    return InvalidArgument("min_sign_correlation must be in [0, 1]");
  }
  if (!(min_lever_share > 0.0 && min_lever_share <= 1.0)) {
    return InvalidArgument("min_lever_share must be in (0, 1]");
  }
  if (!(min_swing_radps >= 0.0 && max_swing_radps >= min_swing_radps)) {
    return InvalidArgument("need 0 <= min_swing_radps <= max_swing_radps");
  }
  if (!(min_swing_fundamental >= 0.0 && min_swing_fundamental <= 1.0)) {
    return InvalidArgument("min_swing_fundamental must be in [0, 1]");
  }
  if (!(max_swing_skew_deg >= 0.0 && max_swing_skew_deg <= 90.0)) {
    return InvalidArgument("max_swing_skew_deg must be in [0, 90]");
  }
  if (!(max_lever_m >= 0.0 && max_lever_m <= 10.0)) {
    return InvalidArgument("max_lever_m must be in [0, 10]");
  }
  if (!(min_stride_s > 0.0 && max_stride_s > min_stride_s && max_stride_s <= 2.5)) {
    return InvalidArgument(
        "need 0 < min_stride_s < max_stride_s <= 2.5 (the sample buffer's span)");
  }
  return Status::Ok();
}

WalkAxisEstimator::WalkAxisEstimator(const WalkAxisOptions& options) : options_(options) {}

void WalkAxisEstimator::Reset() { *this = WalkAxisEstimator(options_); }

void WalkAxisEstimator::Push(int64_t t_ns, double f, double r, double v, const RotationRow& rot) {
  t_ns_[head_] = t_ns;
  f_[head_] = static_cast<float>(f);
  r_[head_] = static_cast<float>(r);
  v_[head_] = static_cast<float>(v);
  rot_[head_] = rot;
  head_ = (head_ + 1) % kBufferSamples;
  size_ = std::min(size_ + 1, kBufferSamples);
}

void WalkAxisEstimator::AddAccel(int64_t t_ns, const Eigen::Vector3d& accel,
                                 const Eigen::Vector3d& up, const Eigen::Vector3d& heading_axis) {
  Eigen::Vector3d fwd = heading_axis - heading_axis.dot(up) * up;
  const double n = fwd.norm();
  if (!(n > 1e-6)) return;
  fwd /= n;
  const Eigen::Vector3d right = fwd.cross(up);
  AddLevel(t_ns, accel.dot(fwd), accel.dot(right), accel.dot(up));
}

void WalkAxisEstimator::AddLevel(int64_t t_ns, double forward_mps2, double right_mps2,
                                 double up_mps2) {
  Bin(t_ns, forward_mps2, right_mps2, up_mps2, nullptr);
}

void WalkAxisEstimator::AddLevel(int64_t t_ns, double forward_mps2, double right_mps2,
                                 double up_mps2, const Rotation& rotation) {
  Bin(t_ns, forward_mps2, right_mps2, up_mps2, &rotation);
}

void WalkAxisEstimator::Bin(int64_t t_ns, double f, double r, double v, const Rotation* rotation) {
  if (bin_n_ > 0 && t_ns - bin_t_ns_ >= kBinNs) {
    RotationRow rot{};
    if (bin_has_rot_) {
      for (int i = 0; i < 9; ++i) {
        const double step = i < 3 ? kRateStep : kAxisStep;
        const double q = std::clamp(bin_rot_[i] / bin_n_ / step, -32767.0, 32767.0);
        // Not a number: 0 (a row whose axes are 0 has no rotation).
        rot[i] = std::isfinite(q) ? static_cast<int16_t>(q >= 0.0 ? q + 0.5 : q - 0.5) : 0;
      }
    }
    Push(bin_t_ns_, bin_f_ / bin_n_, bin_r_ / bin_n_, bin_v_ / bin_n_, rot);
    bin_n_ = 0;
  }
  if (bin_n_ == 0) {
    bin_t_ns_ = t_ns;
    bin_f_ = bin_r_ = bin_v_ = 0.0;
    bin_rot_.fill(0.0);
    bin_has_rot_ = rotation != nullptr;
  }
  bin_f_ += f;
  bin_r_ += r;
  bin_v_ += v;
  if (rotation != nullptr && bin_has_rot_) {
    for (int i = 0; i < 3; ++i) {
      bin_rot_[i] += rotation->rate_radps[i];
      bin_rot_[3 + i] += rotation->forward[i];
      bin_rot_[6 + i] += rotation->up[i];
    }
  } else {
    bin_has_rot_ = false;  // a bin is rotated only when all its samples are
  }
  ++bin_n_;
}

namespace {

// The means and centred second moments of the points (x(j), y(j)), j < count.
struct Moments {
  double mx = 0.0, my = 0.0, cxx = 0.0, cyy = 0.0, cxy = 0.0;
};
template <class X, class Y>
Moments MomentsOf(int count, const X& x, const Y& y) {
  Moments m;
  double sxx = 0.0, syy = 0.0, sxy = 0.0;
  for (int j = 0; j < count; ++j) {
    const double xj = x(j), yj = y(j);
    m.mx += xj;
    m.my += yj;
    sxx += xj * xj;
    syy += yj * yj;
    sxy += xj * yj;
  }
  m.mx /= count;
  m.my /= count;
  m.cxx = sxx - count * m.mx * m.mx;
  m.cyy = syy - count * m.my * m.my;
  m.cxy = sxy - count * m.mx * m.my;
  return m;
}

// The principal axis of a 2-D scatter with centred second moments cxx, cyy,
// cxy: its angle from x towards y, (-pi/2, pi/2].
double PrincipalAxisRad(double cxx, double cyy, double cxy) {
  return 0.5 * std::atan2(2.0 * cxy, cxx - cyy);
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d m;
  m << 0, -w.z(), w.y(),  //
      w.z(), 0, -w.x(),   //
      -w.y(), w.x(), 0;
  return m;
}

}  // namespace

bool WalkAxisEstimator::FitLever(int first, int count, std::array<float, kBufferSamples>& f,
                                 std::array<float, kBufferSamples>& r,
                                 std::array<float, kBufferSamples>& v,
                                 Eigen::Vector3d* lever) const {
  auto at = [&](int j) { return (head_ - first + j + kBufferSamples) % kBufferSamples; };
  auto rate = [&](int j) {
    const RotationRow& q = rot_[at(j)];
    return Eigen::Vector3d(q[0] * kRateStep, q[1] * kRateStep, q[2] * kRateStep);
  };
  auto axes = [&](int j, Eigen::Vector3d* fwd, Eigen::Vector3d* up) {
    const RotationRow& q = rot_[at(j)];
    *fwd = Eigen::Vector3d(q[3] * kAxisStep, q[4] * kAxisStep, q[5] * kAxisStep);
    *up = Eigen::Vector3d(q[6] * kAxisStep, q[7] * kAxisStep, q[8] * kAxisStep);
  };
  // The swing, first (cheap, and most strides stop here): the rate about
  // horizontal axes, less its mean over the stride (a gyro's bias, a turn's
  // slow rate), and the axis it turns about.
  std::array<Eigen::Vector2d, kBufferSamples> wh;  // the rate about forward, right
  for (int j = 0; j < count; ++j) {
    Eigen::Vector3d fwd, up;
    axes(j, &fwd, &up);
    if (!(fwd.squaredNorm() > 0.25 && up.squaredNorm() > 0.25)) return false;  // no rotation
    const Eigen::Vector3d w = rate(j);
    wh[j] = Eigen::Vector2d(w.dot(fwd), w.dot(fwd.cross(up)));
  }
  const Moments swing = MomentsOf(
      count, [&](int j) { return wh[j].x(); }, [&](int j) { return wh[j].y(); });
  const Eigen::Vector2d wh_mean(swing.mx, swing.my);
  const double swing_var = swing.cxx + swing.cyy;
  if (!(swing_var >= options_.min_swing_radps * options_.min_swing_radps * count &&
        swing_var <= options_.max_swing_radps * options_.max_swing_radps * count)) {
    return false;
  }
  const double swing_axis = PrincipalAxisRad(swing.cxx, swing.cyy, swing.cxy);
  // A limb swings as a pendulum, once a stride: most of the swing's rate is
  // at the stride's frequency (the window is one stride, its samples evenly
  // spaced: the phase turns by 2 pi / count a sample).
  const Eigen::Vector2d axis(std::cos(swing_axis), std::sin(swing_axis));
  const double step_rad = 2.0 * geo::kPi / count;
  const double cd = std::cos(step_rad), sd = std::sin(step_rad);
  double sc = 0.0, ss = 0.0, c = 1.0, sn = 0.0;
  for (int j = 0; j < count; ++j) {
    const double w = (wh[j] - wh_mean).dot(axis);
    sc += w * c;
    ss += w * sn;
    const double c_next = c * cd - sn * sd;
    sn = sn * cd + c * sd;
    c = c_next;
  }
  if (!(2.0 * (sc * sc + ss * ss) / count >= options_.min_swing_fundamental * swing_var)) {
    return false;
  }
  // Per sample, N = L (skew(alpha) + skew(omega)^2): the lever term in the
  // level frame is N r (L's rows: forward, right, up in the phone's frame).
  std::array<Eigen::Matrix3d, kBufferSamples> n;
  Eigen::Matrix3d n_mean = Eigen::Matrix3d::Zero();
  for (int j = 0; j < count; ++j) {
    Eigen::Vector3d fwd, up;
    axes(j, &fwd, &up);
    const int jm = std::max(j - 1, 0), jp = std::min(j + 1, count - 1);
    const double dt = static_cast<double>(t_ns_[at(jp)] - t_ns_[at(jm)]) * 1e-9;
    if (!(dt > 0.0)) return false;
    const Eigen::Matrix3d sw = Skew(rate(j));
    const Eigen::Matrix3d m = Skew((rate(jp) - rate(jm)) / dt) + sw * sw;
    Eigen::Matrix3d l;
    l.row(0) = fwd.transpose();
    l.row(1) = fwd.cross(up).transpose();
    l.row(2) = up.transpose();
    n[j] = l * m;
    n_mean += n[j];
  }
  n_mean /= count;
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero();
  for (int j = 0; j < count; ++j) a_mean += Eigen::Vector3d(f[j], r[j], v[j]);
  a_mean /= count;
  // Least squares over the stride's demeaned samples (the pivot's own
  // acceleration is the residual, gravity in the means).
  Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double horizontal = 0.0;
  for (int j = 0; j < count; ++j) {
    const Eigen::Matrix3d nj = n[j] - n_mean;
    const Eigen::Vector3d aj = Eigen::Vector3d(f[j], r[j], v[j]) - a_mean;
    g += nj.transpose() * nj;
    b += nj.transpose() * aj;
    horizontal += aj.x() * aj.x() + aj.y() * aj.y();
  }
  if (!(horizontal > 0.0)) return false;
  Eigen::LDLT<Eigen::Matrix3d> ldlt(g + 1e-9 * g.trace() * Eigen::Matrix3d::Identity());
  if (ldlt.info() != Eigen::Success) return false;
  const Eigen::Vector3d x = ldlt.solve(b);
  if (!x.allFinite() || !(x.norm() <= options_.max_lever_m)) return false;
  double residual = 0.0;
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector3d e = Eigen::Vector3d(f[j], r[j], v[j]) - a_mean - (n[j] - n_mean) * x;
    residual += e.x() * e.x() + e.y() * e.y();
  }
  if (!(horizontal - residual >= options_.min_lever_share * horizontal)) return false;
  // A limb swings about the body's lateral axis: the walking axis left by the
  // correction must be across the swing's axis (within max_swing_skew_deg of
  // square), or this was the phone handled, not a limb carrying it.
  std::array<float, kBufferSamples> cf{}, cr{}, cv{};
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector3d c = n[j] * x;
    cf[j] = static_cast<float>(f[j] - c.x());
    cr[j] = static_cast<float>(r[j] - c.y());
    cv[j] = static_cast<float>(v[j] - c.z());
  }
  const Moments walk = MomentsOf(
      count, [&](int j) { return cf[j]; }, [&](int j) { return cr[j]; });
  const double walk_axis = PrincipalAxisRad(walk.cxx, walk.cyy, walk.cxy);
  if (std::abs(std::cos(walk_axis - swing_axis)) >
      std::sin(geo::DegToRad(options_.max_swing_skew_deg))) {
    return false;
  }
  f = cf;
  r = cr;
  v = cv;
  *lever = x;
  return true;
}

std::optional<WalkAxisObservation> WalkAxisEstimator::OnStep(int64_t t_ns) {
  const int64_t s0 = step_t_ns_[0];
  const int64_t s1 = step_t_ns_[1];
  step_t_ns_[0] = s1;
  step_t_ns_[1] = t_ns;
  if (s0 == 0 || s1 == 0) return std::nullopt;
  const double span_s = (static_cast<double>(t_ns) - static_cast<double>(s0)) * 1e-9;
  if (!(span_s >= options_.min_stride_s && span_s <= options_.max_stride_s)) return std::nullopt;
  // The stride's samples, from the newest back: k samples before head_.
  int first = 0, count = 0;  // the oldest one's k, and how many
  for (int k = 1; k <= size_; ++k) {
    const int64_t t = t_ns_[(head_ - k + kBufferSamples) % kBufferSamples];
    if (t <= s0) break;
    if (t > t_ns) continue;
    first = k;
    ++count;
  }
  if (count < 12) return std::nullopt;
  auto at = [&](int j) { return (head_ - first + j + kBufferSamples) % kBufferSamples; };
  std::array<float, kBufferSamples> fs{}, rs{}, vs{};
  for (int j = 0; j < count; ++j) {
    fs[j] = f_[at(j)];
    rs[j] = r_[at(j)];
    vs[j] = v_[at(j)];
  }
  // The axis from the samples as measured (a limb's swing is along it too),
  // its sign from the pivot's acceleration when a lever arm was taken out.
  const Moments axis = MomentsOf(
      count, [&](int j) { return fs[j]; }, [&](int j) { return rs[j]; });
  const double cff = axis.cxx, crr = axis.cyy, cfr = axis.cxy;
  const double trace = cff + crr;
  if (!(trace > 1e-9)) return std::nullopt;
  double mf = axis.mx, mr = axis.my;
  Eigen::Vector3d lever = Eigen::Vector3d::Zero();
  const bool levered = FitLever(first, count, fs, rs, vs, &lever);
  double phi = PrincipalAxisRad(cff, crr, cfr);
  const double c = std::cos(phi), s = std::sin(phi);
  if (levered) {
    const Moments pivot = MomentsOf(
        count, [&](int j) { return fs[j]; }, [&](int j) { return rs[j]; });
    mf = pivot.mx;
    mr = pivot.my;
  }
  double sad = 0.0, sdd = 0.0, sdv = 0.0;
  for (int j = 1; j + 1 < count; ++j) {
    const int ip = at(j + 1), im = at(j - 1);
    const double dt = static_cast<double>(t_ns_[ip] - t_ns_[im]) * 1e-9;
    if (!(dt > 0.0)) continue;
    const double dv = (vs[j + 1] - vs[j - 1]) / dt;
    const double ad = (fs[j] - mf) * c + (rs[j] - mr) * s;
    sad += ad * ad;
    sdd += dv * dv;
    sdv += ad * dv;
  }
  if (!(sad > 0.0 && sdd > 0.0)) return std::nullopt;
  WalkAxisObservation o;
  o.sign_correlation = sdv / std::sqrt(sad * sdd);
  if (o.sign_correlation < 0.0) {
    phi += phi > 0.0 ? -geo::kPi : geo::kPi;
    o.sign_correlation = -o.sign_correlation;
  }
  o.misalignment_rad = phi;
  o.lever_m = lever;
  o.linearity = std::sqrt((cff - crr) * (cff - crr) + 4.0 * cfr * cfr) / trace;
  if (o.sign_correlation < options_.min_sign_correlation) return o;
  const double w = o.weight();
  obs_sin_[obs_head_] = w * std::sin(phi);
  obs_cos_[obs_head_] = w * std::cos(phi);
  obs_w_[obs_head_] = w;
  obs_head_ = (obs_head_ + 1) % options_.window_steps;
  obs_n_ = std::min(obs_n_ + 1, options_.window_steps);
  return o;
}

double WalkAxisEstimator::resultant() const {
  double ss = 0.0, sc = 0.0, sw = 0.0;
  for (int i = 0; i < obs_n_; ++i) {
    ss += obs_sin_[i];
    sc += obs_cos_[i];
    sw += obs_w_[i];
  }
  return sw > 0.0 ? std::hypot(ss, sc) / sw : 0.0;
}

std::optional<double> WalkAxisEstimator::misalignment_rad() const {
  if (obs_n_ < options_.window_steps || resultant() < options_.min_resultant) return std::nullopt;
  double ss = 0.0, sc = 0.0;
  for (int i = 0; i < obs_n_; ++i) {
    ss += obs_sin_[i];
    sc += obs_cos_[i];
  }
  return std::atan2(ss, sc);
}

}  // namespace seamnav::core::pdr
