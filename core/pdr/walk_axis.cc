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
  if (!(min_stride_s > 0.0 && max_stride_s > min_stride_s && max_stride_s <= 2.5)) {
    return InvalidArgument(
        "need 0 < min_stride_s < max_stride_s <= 2.5 (the sample buffer's span)");
  }
  return Status::Ok();
}

WalkAxisEstimator::WalkAxisEstimator(const WalkAxisOptions& options) : options_(options) {}

void WalkAxisEstimator::Reset() { *this = WalkAxisEstimator(options_); }

void WalkAxisEstimator::Push(int64_t t_ns, double f, double r, double v) {
  t_ns_[head_] = t_ns;
  f_[head_] = static_cast<float>(f);
  r_[head_] = static_cast<float>(r);
  v_[head_] = static_cast<float>(v);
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
  if (bin_n_ > 0 && t_ns - bin_t_ns_ >= kBinNs) {
    Push(bin_t_ns_, bin_f_ / bin_n_, bin_r_ / bin_n_, bin_v_ / bin_n_);
    bin_n_ = 0;
  }
  if (bin_n_ == 0) {
    bin_t_ns_ = t_ns;
    bin_f_ = bin_r_ = bin_v_ = 0.0;
  }
  bin_f_ += forward_mps2;
  bin_r_ += right_mps2;
  bin_v_ += up_mps2;
  ++bin_n_;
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
  double mf = 0.0, mr = 0.0, sff = 0.0, srr = 0.0, sfr = 0.0;
  for (int j = 0; j < count; ++j) {
    const double f = f_[at(j)], r = r_[at(j)];
    mf += f;
    mr += r;
    sff += f * f;
    srr += r * r;
    sfr += f * r;
  }
  mf /= count;
  mr /= count;
  const double cff = sff - count * mf * mf, crr = srr - count * mr * mr,
               cfr = sfr - count * mf * mr;
  const double trace = cff + crr;
  if (!(trace > 1e-9)) return std::nullopt;
  double phi = 0.5 * std::atan2(2.0 * cfr, cff - crr);
  const double c = std::cos(phi), s = std::sin(phi);
  double sad = 0.0, sdd = 0.0, sdv = 0.0;
  for (int j = 1; j + 1 < count; ++j) {
    const int i = at(j), ip = at(j + 1), im = at(j - 1);
    const double dt = static_cast<double>(t_ns_[ip] - t_ns_[im]) * 1e-9;
    if (!(dt > 0.0)) continue;
    const double dv = (v_[ip] - v_[im]) / dt;
    const double ad = (f_[i] - mf) * c + (r_[i] - mr) * s;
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
