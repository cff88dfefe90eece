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
// A phone on a swinging limb (in a swinging hand, or a trouser pocket on the
// thigh) turns about a pivot (the shoulder, the hip): its accelerometer adds
// to the pivot's acceleration the limb's alpha x r + omega x (omega x r),
// r the pivot -> phone vector, fixed in the phone's frame while it is held
// (the rigid-body relation of a lever arm). Fore-aft at the
// stride frequency, that pendulum term dominates a swinging hand's
// acceleration and hides the gait's sign. So when the samples carry the
// phone's rotation (its rate from the gyroscope, the level axes in its
// frame), each stride fits r by least squares (the angular acceleration from
// the rates' differences) and, when the fitted term explains at least
// min_lever_share of the stride's horizontal acceleration (the limb, not the
// body, moves the phone) with |r| at most max_lever_m, takes the pivot's
// acceleration, the samples minus the term, for the axis' sign (the axis
// itself comes from the samples as measured: the swing is along the walk
// too). Only a phone swinging like a limb is fitted (the swing options
// below): one held ahead, or turned over in the hand, is unchanged.
//
// The strides' observations are pooled over the last window_steps strides
// as a weighted circular mean; the estimate is given only when the pool is
// full and its mean resultant length reaches min_resultant (the strides
// agree). Without the lever arm taken out, a phone swinging in the hand
// (given only the level components) is dominated by the arm's pendulum, not
// the body's gait: its strides disagree on the sign and no estimate is given.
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
  // The lever arm (see the header comment): fitted only where the phone
  // swings like a limb. Its rate about horizontal axes (less the stride's
  // mean), RMS over the stride, is within these: a limb swinging 20 deg at
  // the stride frequency turns at about 1.4 rad/s RMS, 55 deg at 3.8 rad/s,
  // a phone held ahead sways at a tenth of that (a phone turned over in the
  // hand, as IPIN 2023 visitors do between exhibits, at 4-7 rad/s).
  double min_swing_radps = 0.6;
  double max_swing_radps = 4.0;
  // At least this share of that rate's variance is at the stride frequency
  // (a pendulum, once a stride; a phone handled: 0.05-0.7 on the IPIN logs).
  double min_swing_fundamental = 0.75;
  double min_lever_share = 0.5;
  double max_lever_m = 1.5;
  // ... and the walking axis it leaves within this of square to the axis
  // the phone swings about (a limb swings about the body's lateral axis).
  double max_swing_skew_deg = 30.0;
  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(window_steps, min_resultant, min_sign_correlation, max_stride_s, min_stride_s,
       min_swing_radps, max_swing_radps, min_swing_fundamental, min_lever_share, max_lever_m,
       max_swing_skew_deg);
  }
};

struct WalkAxisObservation {
  double misalignment_rad = 0.0;  // heading axis -> walking direction, clockwise, (-pi, pi]
  double linearity = 0.0;         // [0, 1]
  double sign_correlation = 0.0;  // [-1, 1] before the sign was chosen (>= 0 after)
  // The pivot -> phone lever arm taken out (phone frame, m); zero when none.
  Eigen::Vector3d lever_m = Eigen::Vector3d::Zero();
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
  // The phone's rotation at a sample, for the lever arm: its angular rate
  // (rad/s) and the level frame's forward and up unit axes, all in the
  // phone's frame (any right-handed one, the same for every sample).
  struct Rotation {
    Eigen::Vector3d rate_radps, forward, up;
  };
  void AddLevel(int64_t t_ns, double forward_mps2, double right_mps2, double up_mps2,
                const Rotation& rotation);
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
    ar(options_, bin_t_ns_, bin_f_, bin_r_, bin_v_, bin_n_, bin_rot_, bin_has_rot_, t_ns_, f_, r_,
       v_, rot_, head_, size_, step_t_ns_, obs_sin_, obs_cos_, obs_w_, obs_head_, obs_n_);
    ar.Check(head_ >= 0 && head_ < kBufferSamples && size_ >= 0 && size_ <= kBufferSamples &&
                 bin_n_ >= 0 && options_.window_steps >= 1 && options_.window_steps <= kMaxWindow &&
                 obs_head_ >= 0 && obs_head_ < options_.window_steps && obs_n_ >= 0 &&
                 obs_n_ <= options_.window_steps && step_t_ns_[0] <= step_t_ns_[1],
             "pdr.WalkAxisEstimator buffers");
  }

 private:
  // A sample's rotation: rate (3, steps of kRateStep rad/s), forward (3) and
  // up (3, steps of kAxisStep); all zero when none. 16 bits a value keeps a
  // session's buffers small (4.6 KB).
  using RotationRow = std::array<int16_t, 9>;
  static constexpr double kRateStep = 1.0 / 1024;  // +-32 rad/s
  static constexpr double kAxisStep = 1.0 / 16384;
  void Push(int64_t t_ns, double f, double r, double v, const RotationRow& rot);
  void Bin(int64_t t_ns, double f, double r, double v, const Rotation* rotation);
  // The stride's lever arm (phone frame) when it explains the stride (see
  // the header comment), and the samples' corrections in the level frame.
  bool FitLever(int first, int count, std::array<float, kBufferSamples>& f,
                std::array<float, kBufferSamples>& r, std::array<float, kBufferSamples>& v,
                Eigen::Vector3d* lever) const;

  WalkAxisOptions options_;
  // The bin being averaged.
  int64_t bin_t_ns_ = 0;
  double bin_f_ = 0.0, bin_r_ = 0.0, bin_v_ = 0.0;
  int bin_n_ = 0;
  std::array<double, 9> bin_rot_{};
  bool bin_has_rot_ = false;
  // Ring buffer of level-frame components: forward, right, up.
  std::array<int64_t, kBufferSamples> t_ns_{};
  std::array<float, kBufferSamples> f_{}, r_{}, v_{};
  std::array<RotationRow, kBufferSamples> rot_{};
  int head_ = 0;  // next slot
  int size_ = 0;
  std::array<int64_t, 2> step_t_ns_{};  // the last two steps, [0] older; 0 = none
  // The last window_steps observations as weighted unit vectors.
  std::array<double, kMaxWindow> obs_sin_{}, obs_cos_{}, obs_w_{};
  int obs_head_ = 0;
  int obs_n_ = 0;
};

}  // namespace seamnav::core::pdr
