// The walking direction in the phone's frame: the carrying position's
// misalignment (beyond Zeng et al. 2018, who hold the phone flat and walk
// along its top edge).
//
// A phone in a trouser pocket stands upright with its screen sideways, one in
// a hand held sideways points across the walk: the heading the navigator
// tracks (the heading of the phone's heading axis: its top edge, or for an
// upright phone the direction its screen's back faces; calib::HeadingAxis)
// is then not where the walker goes. The misalignment is the angle from that
// heading axis to the walking direction, clockwise seen from above.
//
// Estimate, per stride (the samples of the last two steps): the
// accelerometer's horizontal part, in the level frame of the heading axis
// (F its horizontal direction, R = F x up to its right), swings back and
// forth along the walk at the step frequency while the sway across it
// follows the stride's (Kourogi & Kurata 2003; the principal-component
// walking direction of Deng et al., Sensors 2015). The principal axis of the
// stride's horizontal acceleration is the walking axis up to 180 degrees.
// The sign comes from the gait itself: the body's centre of mass is lowest
// and fastest at double support, where the vertical acceleration peaks, and
// highest and slowest at mid-stance, so the forward acceleration is the
// vertical one's derivative in phase (it leads by a quarter step): forward
// is the direction d of the axis with sum a_d(t) * d/dt a_up(t) > 0. Its
// quality is the axis' linearity, (l1 - l2) / (l1 + l2) of the covariance's
// eigenvalues, times the normalised correlation |rho| that decided the
// sign.
//
// The strides' observations are pooled over the last window_steps strides
// as a weighted circular mean; the estimate is given only when the pool is
// full and its mean resultant length reaches min_resultant (the strides
// agree). A phone swinging in the hand is dominated by the arm's pendulum,
// not the body's gait: its strides disagree on the sign and no estimate is
// given.
//
// Thread safety: a value type; not synchronised.
#pragma once

#include <array>
#include <cstdint>
#include <optional>

#include <Eigen/Core>

#include "core/status.h"

namespace seamnav::core::pdr {

struct WalkAxisOptions {
  int window_steps = 8;         // strides pooled
  double min_resultant = 0.85;  // the pooled strides' agreement to report
  // A stride whose forward and vertical accelerations are less related than
  // this (|rho|) is no walking stride (the phone handled, not carried): not
  // pooled. Walking strides measure 0.35-0.6 with the phone in the hand.
  double min_sign_correlation = 0.25;
  double max_stride_s = 2.5;  // longer gaps between two steps are not a stride
  double min_stride_s = 0.5;
  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(window_steps, min_resultant, min_sign_correlation, max_stride_s, min_stride_s);
  }
};

struct WalkAxisObservation {
  double misalignment_rad = 0.0;  // heading axis -> walking direction, clockwise, (-pi, pi]
  double linearity = 0.0;         // [0, 1]
  double sign_correlation = 0.0;  // [-1, 1] before the sign was chosen (>= 0 after)
  double weight() const { return linearity * sign_correlation; }
};

class WalkAxisEstimator {
 public:
  static constexpr int kMaxWindow = 32;
  // Samples are averaged to at most 100 Hz: 2.56 s at 100 Hz or more.
  static constexpr int kBufferSamples = 256;
  static constexpr int64_t kBinNs = 10'000'000;

  explicit WalkAxisEstimator(const WalkAxisOptions& options = {});

  // One accelerometer sample (m/s^2, phone frame), with the current unit up
  // vector and unit heading axis (phone frame) and the gravity magnitude.
  void AddAccel(int64_t t_ns, const Eigen::Vector3d& accel, const Eigen::Vector3d& up,
                const Eigen::Vector3d& heading_axis);
  // The same with the sample already in the level frame: its components
  // along the heading axis' horizontal direction, to its right and up.
  void AddLevel(int64_t t_ns, double forward_mps2, double right_mps2, double up_mps2);
  // A step completed at t_ns (input time base, not before the samples it
  // ends). Returns the stride's observation when the last two steps make one
  // (pooled only when its sign correlation reaches min_sign_correlation).
  std::optional<WalkAxisObservation> OnStep(int64_t t_ns);

  // The pooled misalignment when the strides agree (see the header comment).
  std::optional<double> misalignment_rad() const;
  // The pool's mean resultant length (0 when empty).
  double resultant() const;
  void Reset();

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.WalkAxisEstimator");
    ar(options_, bin_t_ns_, bin_f_, bin_r_, bin_v_, bin_n_, t_ns_, f_, r_, v_, head_, size_,
       step_t_ns_, obs_sin_, obs_cos_, obs_w_, obs_head_, obs_n_);
    ar.Check(head_ >= 0 && head_ < kBufferSamples && size_ >= 0 && size_ <= kBufferSamples &&
                 bin_n_ >= 0 && options_.window_steps >= 1 && options_.window_steps <= kMaxWindow &&
                 obs_head_ >= 0 && obs_head_ < options_.window_steps && obs_n_ >= 0 &&
                 obs_n_ <= options_.window_steps && step_t_ns_[0] <= step_t_ns_[1],
             "pdr.WalkAxisEstimator buffers");
  }

 private:
  void Push(int64_t t_ns, double f, double r, double v);

  WalkAxisOptions options_;
  // The bin being averaged.
  int64_t bin_t_ns_ = 0;
  double bin_f_ = 0.0, bin_r_ = 0.0, bin_v_ = 0.0;
  int bin_n_ = 0;
  // Ring buffer of level-frame components: forward, right, up.
  std::array<int64_t, kBufferSamples> t_ns_{};
  std::array<float, kBufferSamples> f_{}, r_{}, v_{};
  int head_ = 0;  // next slot
  int size_ = 0;
  std::array<int64_t, 2> step_t_ns_{};  // the last two steps, [0] older; 0 = none
  // The last window_steps observations as weighted unit vectors.
  std::array<double, kMaxWindow> obs_sin_{}, obs_cos_{}, obs_w_{};
  int obs_head_ = 0;
  int obs_n_ = 0;
};

}  // namespace seamnav::core::pdr
