#include "core/pdr/gyro_heading.h"

#include <algorithm>
#include <cmath>

#include "core/numeric.h"

namespace seamnav::core::pdr {
namespace {

bool Finite(double v) { return std::isfinite(v); }

bool SameSign(double a, double b) { return (a > 0.0 && b > 0.0) || (a < 0.0 && b < 0.0); }

// Spacing of the history samples (block boundaries are always kept).
constexpr int64_t kHistorySpacingNs = 10'000'000;

// (head + i) % cap for head, i < cap, without a division: the rings are
// indexed on every sample and in every step of HeadingAt()'s binary search.
size_t RingIndex(size_t head, size_t i, size_t cap) {
  const size_t j = head + i;
  return j >= cap ? j - cap : j;
}

}  // namespace

Status GyroHeadingOptions::Validate() const {
  if (!Finite(turn_threshold_radps) || turn_threshold_radps <= 0.0) {
    return InvalidArgument("GyroHeadingOptions: turn_threshold_radps must be > 0");
  }
  if (!Finite(block_duration_s) || block_duration_s < 0.1 || block_duration_s > 10.0) {
    return InvalidArgument("GyroHeadingOptions: block_duration_s must be in [0.1, 10]");
  }
  if (!Finite(edge_threshold_radps) || edge_threshold_radps < 0.0 ||
      edge_threshold_radps >= turn_threshold_radps) {
    return InvalidArgument(
        "GyroHeadingOptions: edge_threshold_radps must be in [0, turn_threshold_radps)");
  }
  if (!Finite(max_sample_gap_s) || max_sample_gap_s <= 0.0 || max_sample_gap_s > block_duration_s) {
    return InvalidArgument("GyroHeadingOptions: max_sample_gap_s must be in (0, block_duration_s]");
  }
  if (!Finite(min_partial_block_fraction) || min_partial_block_fraction < 0.0 ||
      min_partial_block_fraction > 1.0) {
    return InvalidArgument("GyroHeadingOptions: min_partial_block_fraction must be in [0, 1]");
  }
  if (!Finite(tilt_correction_gain_per_s) || tilt_correction_gain_per_s < 0.0 ||
      tilt_correction_gain_per_s > 20.0) {
    return InvalidArgument("GyroHeadingOptions: tilt_correction_gain_per_s must be in [0, 20]");
  }
  if (!Finite(history_s) || history_s < 0.0 || history_s > 60.0) {
    return InvalidArgument("GyroHeadingOptions: history_s must be in [0, 60]");
  }
  if (mode != VerticalRateMode::kPaperZAxis && mode != VerticalRateMode::kGravityProjected) {
    return InvalidArgument("GyroHeadingOptions: unknown mode");
  }
  return Status::Ok();
}

GyroHeading::GyroHeading(const GyroHeadingOptions& options)
    : options_(options),
      block_ns_(SecondsToNs(options.block_duration_s)),
      max_gap_ns_(SecondsToNs(options.max_sample_gap_s)),
      min_partial_ns_(SecondsToNs(options.min_partial_block_fraction * options.block_duration_s)),
      history_ns_(SecondsToNs(options.history_s)) {
  if (options.history_s > 0.0) {
    const double blocks = std::ceil(options.history_s / options.block_duration_s);
    const size_t samples =
        static_cast<size_t>(std::ceil(options.history_s * 1e9 / kHistorySpacingNs) + blocks) + 4;
    hist_cap_ = samples;
    applied_.resize(static_cast<size_t>(2 * blocks) + 4);
  }
}

StatusOr<GyroHeading> GyroHeading::Create(const GyroHeadingOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return GyroHeading(options);
}

void GyroHeading::SetHeading(double heading_rad) {
  if (!Finite(heading_rad)) {
    ++invalid_count_;
    return;
  }
  heading_rad_ = WrapTwoPi(heading_rad);
  integrated_heading_rad_ = heading_rad_;
  turning_ = false;
  prev_valid_ = false;
  StartBlock();
  if (has_last_) {
    block_begin_t_ns_ = last_t_ns_;
    PushSample(last_t_ns_, /*boundary=*/true);
  }
  if (attitude_initialized_) attitude_.SetHeading(heading_rad_);
}

void GyroHeading::ShiftHeadingTo(double heading_rad) {
  if (!Finite(heading_rad)) {
    ++invalid_count_;
    return;
  }
  heading_rad_ = WrapTwoPi(heading_rad);
  integrated_heading_rad_ = heading_rad_;
  if (attitude_initialized_) attitude_.SetHeading(heading_rad_);
}

void GyroHeading::StartBlock() {
  block_ccw_rad_ = 0.0;
  block_covered_ns_ = 0;
}

void GyroHeading::AddGyro(const GyroSample& s, const Eigen::Vector3d& up_unit_body) {
  if (!s.gyro_radps.allFinite()) {
    ++invalid_count_;
    return;
  }
  const double up_norm2 = up_unit_body.squaredNorm();
  const bool up_ok = Finite(up_norm2) && up_norm2 >= 0.25;
  const double up_norm = up_ok ? std::sqrt(up_norm2) : 0.0;  // once for both uses below
  double vertical_radps = 0.0;                               // counter-clockwise about up
  if (options_.mode == VerticalRateMode::kGravityProjected) {
    if (!up_ok) {
      ++invalid_count_;
      return;
    }
    vertical_radps = s.gyro_radps.dot(up_unit_body) / up_norm;
  } else {
    vertical_radps = s.gyro_radps.z();  // Android z: out of the screen = up when flat
  }
  const Eigen::Vector3d omega_b = AndroidToBody(s.gyro_radps);

  if (!attitude_initialized_) {
    if (up_ok) {
      attitude_ = Attitude::FromGravity(up_unit_body, heading_rad_).value();
    } else {
      attitude_ = Attitude::FromEuler(heading_rad_, 0.0, 0.0);
    }
    attitude_initialized_ = true;
  }

  if (has_last_ && s.t_ns <= last_t_ns_) {
    ++out_of_order_count_;
    return;
  }
  ++sample_count_;
  const bool first = !has_last_;
  const int64_t prev_t_ns = last_t_ns_;
  const int64_t dt_ns = s.t_ns - last_t_ns_;
  const Eigen::Vector3d last_omega_b = last_omega_b_radps_;
  const double last_vertical = last_vertical_radps_;
  has_last_ = true;
  last_t_ns_ = s.t_ns;
  last_vertical_radps_ = vertical_radps;
  last_omega_b_radps_ = omega_b;
  if (first) {
    block_begin_t_ns_ = s.t_ns;
    PushSample(s.t_ns, /*boundary=*/true);
    return;
  }
  if (dt_ns > max_gap_ns_) {
    ++gap_count_;
    CloseBlock(/*partial=*/true, prev_t_ns);
    // Nothing is integrated across the gap: the next block starts here.
    block_begin_t_ns_ = s.t_ns;
    PushSample(s.t_ns, /*boundary=*/true);
    return;
  }

  const double dt_s = static_cast<double>(dt_ns) * 1e-9;
  const double d_ccw_rad = 0.5 * (vertical_radps + last_vertical) * dt_s;  // midpoint rule
  block_ccw_rad_ += d_ccw_rad;
  block_covered_ns_ += dt_ns;
  integrated_heading_rad_ -= d_ccw_rad;  // counter-clockwise decreases a clockwise heading
  total_ccw_rad_ += d_ccw_rad;

  Eigen::Vector3d omega_mid = 0.5 * (omega_b + last_omega_b);
  if (options_.tilt_correction_gain_per_s > 0.0 && up_ok) {
    // Rotates the predicted up towards the measured one; the correction is
    // perpendicular to up, so it leaves the heading alone.
    const Eigen::Vector3d up_meas_b = AndroidToBody(up_unit_body) / up_norm;
    omega_mid += options_.tilt_correction_gain_per_s * up_meas_b.cross(attitude_.up_body());
  }
  attitude_.Propagate(omega_mid, dt_s);

  const bool closes = block_covered_ns_ >= block_ns_;
  PushSample(s.t_ns, /*boundary=*/closes);
  if (closes) {
    CloseBlock(/*partial=*/false, s.t_ns);
    block_begin_t_ns_ = s.t_ns;
  }
}

void GyroHeading::GrowHistory(size_t slots) {
  const size_t cap = hist_t_ns_.size();
  std::vector<int64_t> t(slots);
  std::vector<double> ccw(slots);
  for (size_t i = 0; i < hist_size_; ++i) {  // oldest first
    t[i] = hist_t_ns_[RingIndex(hist_head_, i, cap)];
    ccw[i] = hist_ccw_rad_[RingIndex(hist_head_, i, cap)];
  }
  hist_t_ns_ = std::move(t);
  hist_ccw_rad_ = std::move(ccw);
  hist_head_ = 0;
}

void GyroHeading::PushSample(int64_t t_ns, bool boundary) {
  if (hist_cap_ == 0) return;
  if (hist_size_ > 0) {
    const size_t cap = hist_t_ns_.size();
    const size_t newest = RingIndex(hist_head_, hist_size_ - 1, cap);
    if (t_ns <= hist_t_ns_[newest]) {
      hist_ccw_rad_[newest] = total_ccw_rad_;  // same instant (a boundary after the sample)
      return;
    }
    if (!boundary && t_ns - hist_t_ns_[newest] < kHistorySpacingNs) return;
  }
  if (hist_size_ == hist_t_ns_.size() && hist_size_ < hist_cap_) {
    GrowHistory(std::min(hist_cap_, hist_size_ + std::max<size_t>(32, hist_size_ / 8)));
  }
  const size_t cap = hist_t_ns_.size();
  if (hist_size_ == cap) {
    hist_head_ = RingIndex(hist_head_, 1, cap);
    --hist_size_;
  }
  const size_t at = RingIndex(hist_head_, hist_size_, cap);
  hist_t_ns_[at] = t_ns;
  hist_ccw_rad_[at] = total_ccw_rad_;
  ++hist_size_;
  // Older than the history: dropped (the ring may hold more).
  while (hist_size_ > 2 && hist_t_ns_[RingIndex(hist_head_, 1, cap)] < t_ns - history_ns_) {
    hist_head_ = RingIndex(hist_head_, 1, cap);
    --hist_size_;
  }
}

void GyroHeading::PushApplied(int64_t begin_t_ns, int64_t end_t_ns, double ccw_rad) {
  const size_t cap = applied_.size();
  if (cap == 0) return;
  if (applied_size_ == cap) {
    applied_head_ = RingIndex(applied_head_, 1, cap);
    --applied_size_;
  }
  applied_[RingIndex(applied_head_, applied_size_, cap)] = {begin_t_ns, end_t_ns, ccw_rad};
  ++applied_size_;
}

double GyroHeading::CcwAt(int64_t t_ns) const {
  const size_t cap = hist_t_ns_.size();
  auto t_at = [&](size_t i) { return hist_t_ns_[RingIndex(hist_head_, i, cap)]; };
  auto ccw_at = [&](size_t i) { return hist_ccw_rad_[RingIndex(hist_head_, i, cap)]; };
  if (t_ns <= t_at(0)) return ccw_at(0);
  if (t_ns >= t_at(hist_size_ - 1)) return ccw_at(hist_size_ - 1);
  // The last sample at or before t_ns (times strictly increase, so it is
  // unique). The samples are nearly evenly spaced: start where t_ns falls
  // proportionally and walk the few samples to it, instead of a binary search
  // of unpredictable branches (HeadingAt runs for every piece of a carried-
  // forward output).
  const size_t last = hist_size_ - 1;
  const double span = static_cast<double>(t_at(last) - t_at(0));
  size_t lo =
      static_cast<size_t>(static_cast<double>(t_ns - t_at(0)) / span * static_cast<double>(last));
  lo = std::min(lo, last - 1);
  while (lo > 0 && t_at(lo) > t_ns) --lo;
  while (lo + 1 < last && t_at(lo + 1) <= t_ns) ++lo;
  const size_t hi = lo + 1;
  const double f = static_cast<double>(t_ns - t_at(lo)) / static_cast<double>(t_at(hi) - t_at(lo));
  return ccw_at(lo) + f * (ccw_at(hi) - ccw_at(lo));
}

double GyroHeading::HeadingAt(int64_t t_ns) const {
  if (hist_size_ == 0 || t_ns >= last_t_ns_) return heading_rad();
  t_ns = std::max(t_ns, hist_t_ns_[hist_head_]);
  // Back from the current heading: every rotation applied after t_ns is undone
  // (heading = -ccw, so the heading before a rotation is the one after + ccw).
  double heading_rad = heading_rad_;
  const size_t cap = applied_.size();
  for (size_t i = 0; i < applied_size_; ++i) {
    const AppliedBlock& b = applied_[RingIndex(applied_head_, i, cap)];
    if (b.end_t_ns <= t_ns) continue;
    heading_rad += t_ns <= b.begin_t_ns ? b.ccw_rad : CcwAt(b.end_t_ns) - CcwAt(t_ns);
  }
  return WrapTwoPi(heading_rad);
}

void GyroHeading::CloseBlock(bool partial, int64_t end_t_ns) {
  const int64_t covered_ns = block_covered_ns_;
  const double ccw_rad = block_ccw_rad_;
  const int64_t begin_t_ns = block_begin_t_ns_;
  StartBlock();
  if (covered_ns <= 0 || (partial && covered_ns < min_partial_ns_)) {
    prev_valid_ = false;
    turning_ = false;
    return;
  }
  const double mean_radps = ccw_rad / (static_cast<double>(covered_ns) * 1e-9);
  const bool turn = std::abs(mean_radps) > options_.turn_threshold_radps;  // eq. (7)
  bool applied = false;
  if (turn) {
    heading_rad_ -= ccw_rad;
    applied = true;
    ++turn_block_count_;
    // Lead-in of the turn, held by the previous block.
    if (options_.edge_recovery && prev_valid_ && !prev_turn_ && !prev_applied_ &&
        SameSign(prev_ccw_rad_, ccw_rad) &&
        std::abs(prev_mean_radps_) > options_.edge_threshold_radps) {
      heading_rad_ -= prev_ccw_rad_;
      PushApplied(prev_begin_t_ns_, prev_end_t_ns_, prev_ccw_rad_);
    }
  } else {
    ++held_block_count_;
    // Lead-out of the previous turn.
    if (options_.edge_recovery && prev_valid_ && prev_turn_ && SameSign(prev_ccw_rad_, ccw_rad) &&
        std::abs(mean_radps) > options_.edge_threshold_radps) {
      heading_rad_ -= ccw_rad;
      applied = true;
    }
  }
  if (applied) PushApplied(begin_t_ns, end_t_ns, ccw_rad);
  heading_rad_ = WrapTwoPi(heading_rad_);
  integrated_heading_rad_ = WrapTwoPi(integrated_heading_rad_);
  turning_ = turn;
  // After a gap the next block is not adjacent to this one.
  prev_valid_ = !partial;
  prev_turn_ = turn;
  prev_applied_ = applied;
  prev_ccw_rad_ = ccw_rad;
  prev_mean_radps_ = mean_radps;
  prev_begin_t_ns_ = begin_t_ns;
  prev_end_t_ns_ = end_t_ns;
}

}  // namespace seamnav::core::pdr
