// Walking heading from the gyroscope with the turn gate of Zeng et al. 2018,
// section III.B.2, equation (7):
//
//   psi_now = psi_before + mean(w_z) * T   if |mean(w_z)| > thr
//   psi_now = psi_before                   otherwise
//
// The vertical angular rate is averaged over consecutive blocks of
// block_duration_s (the paper: one second). A block whose |mean| exceeds
// turn_threshold_radps is a turn and its rotation (mean * block duration, i.e.
// the integral of the rate over the block) is applied; otherwise the heading is
// held, which removes gyro bias and body-sway drift while walking straight.
//
// Reading of the printed equation (documented deviations):
//  - The gate is on |mean|: as printed (mean > thr) only one turning direction
//    would ever be integrated.
//  - "T is the sampling period" cannot be meant literally with a once-a-second
//    mean; mean * T is the block's rotation, so T is the block's duration
//    (integrated here sample by sample, exact under jitter).
//  - Sign: in the paper's body frame (z into the screen, see attitude.h) a
//    positive z rate turns the phone clockwise seen from above, so (7) adds it
//    to a clockwise heading. Android's z axis points OUT of the screen: for the
//    Android gyro the sign flips. We state it frame-free: a rotation
//    counter-clockwise about "up" (positive by the right-hand rule about the up
//    vector) DEcreases the heading; heading = -integral(w . up).
//  - Beyond the paper (edge_recovery, default on): a turn rarely starts and
//    ends on block boundaries, and the held lead-in/lead-out fractions would be
//    lost (up to thr * block = 8.6 deg per edge with the default thr). A held
//    block adjacent to a turn block, turning the same way, with |mean| above
//    edge_threshold_radps, is applied too. Set edge_recovery = false for the
//    paper's gate exactly.
//  - Inherent to (7): an applied block carries everything in it, so a turn
//    also picks up the gyro bias over its 2-4 applied blocks and the body-sway
//    angle between the first and last applied block edges (bounded by the
//    sway's peak-to-peak, zero-mean over turns). Simulated 90 deg turns at
//    1 rad/s, all block phases: worst error 1.3 deg (bias 0.005 rad/s), 4 deg
//    with +-2 deg sway, 9 deg with +-4 deg sway; 5.7 deg without edge recovery.
//  - Heading updates at block ends: it lags a turn by up to one block.
//
// History (beyond the paper): HeadingAt(t_ns) gives the gated heading as it
// was at an earlier instant, re-timed: an applied block's rotation is spread
// over the block as the gyro measured it instead of appearing at the block's
// end. A step reported late by the step detector (StepDetector::delay_ns())
// can so be given the heading the walker had when it was taken. It is
// reconstructed backwards from the current heading (HeadingAt(t) =
// heading_rad() plus the applied rotation after t), so SetHeading() moves the
// whole history with it. Kept for history_s seconds (samples stored at least
// 10 ms apart, plus every block boundary); a block judged later (edge
// recovery of a lead-in) enters the history when it is applied.
//
// Modes: kPaperZAxis uses the phone's z rate (the paper's hand-held, flat
// phone); kGravityProjected (default) projects the gyro vector on the current
// up direction supplied by the caller (GravityEstimator::up_unit()), so a phone
// in a pocket, at the ear or swinging in the hand measures the rotation about
// the vertical as well.
//
// Attitude: a full quaternion (attitude.h, eqs. 3-6) is propagated at every
// sample for reporting pitch/roll, with a small gravity tilt correction
// (complementary filter, tilt_correction_gain_per_s; it acts on pitch/roll
// only, never on heading). The PDR heading is the gated one, heading_rad().
//
// Time is int64 ns, dt computed in integers. A sample not after the previous
// accepted one is ignored and counted. A gap longer than max_sample_gap_s is
// not integrated (the rate across it is unknown): it is counted and closes the
// current block early. Rates 50-400 Hz with jitter work: everything is
// integrated with each sample's own dt (midpoint rule). Per-sample cost is a
// few tens of ns: no allocation, no std::function, no virtual call.
//
// Thread safety: not thread-safe; one instance per session.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/pdr/attitude.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core::pdr {

enum class VerticalRateMode {
  kPaperZAxis,        // Android gyro z (phone flat, screen up), as in the paper
  kGravityProjected,  // gyro . up_unit_body (any phone placement)
};

struct GyroHeadingOptions {
  // Eq. (7) thr, rad/s. The paper gives no value. Walking straight, the body
  // sway is an oscillation of a few degrees at the stride frequency, so its
  // one-second mean stays below ~0.05 rad/s (twice the sway amplitude at
  // worst: ~0.1 rad/s), and a phone gyro bias is 0.005-0.02 rad/s. A 90 deg
  // corridor turn takes 1-3 s, a mean of 0.5-1.5 rad/s. 0.15 rad/s (8.6 deg/s)
  // sits ~3x above the straight-walk floor and ~3x below the slowest turn;
  // gradual bends slower than that are not followed (held).
  double turn_threshold_radps = 0.15;
  // Averaging block of eq. (7), s (the paper: one second).
  double block_duration_s = 1.0;
  VerticalRateMode mode = VerticalRateMode::kGravityProjected;
  // Beyond the paper: apply held blocks adjacent to a turn (see above).
  bool edge_recovery = true;
  // |mean| a held neighbour of a turn needs to be applied, rad/s: above the
  // straight-walk floor of bias + sway residual, well below a turn's edge.
  double edge_threshold_radps = 0.03;
  // Longest inter-sample interval integrated, s. Longer: a gap (not integrated).
  double max_sample_gap_s = 0.25;
  // A block cut short by a gap is evaluated when it covers at least this
  // fraction of block_duration_s, else dropped.
  double min_partial_block_fraction = 0.5;
  // Gravity tilt correction of the reporting attitude, 1/s (0 = pure gyro).
  double tilt_correction_gain_per_s = 0.5;
  // How far back HeadingAt() reconstructs the heading, s (0: no history).
  // The navigator needs the step detector's latency plus a block: 4 s.
  double history_s = 4.0;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(turn_threshold_radps, block_duration_s, mode, edge_recovery, edge_threshold_radps,
       max_sample_gap_s, min_partial_block_fraction, tilt_correction_gain_per_s, history_s);
  }
};

class GyroHeading {
 public:
  // Precondition: options.Validate().ok() (use Create() to check).
  explicit GyroHeading(const GyroHeadingOptions& options = {});
  static StatusOr<GyroHeading> Create(const GyroHeadingOptions& options);

  // Sets both the gated and the ungated heading (radians clockwise from north,
  // any value; wrapped), e.g. from a door fix or the fused outdoor state, and
  // the attitude's heading (assuming the phone's top edge points along the
  // walking direction, as the paper holds it). The running block is
  // restarted. A non-finite value is ignored and counted in invalid_count().
  void SetHeading(double heading_rad);
  // The same for a heading propagated from the gated one (a filter's state
  // plus the applied rotation since): the block in progress and the turn
  // state carry on, so a turn under way when the heading is handed over (at a
  // doorway, say) is still applied in full when its block ends.
  void ShiftHeadingTo(double heading_rad);

  // One gyro sample: gyro_radps in Android body axes, rad/s. up_unit_body:
  // the up direction (gravity reaction) in the same axes, e.g.
  // GravityEstimator::up_unit(); need not be exactly unit. In kPaperZAxis mode
  // it only feeds the attitude's tilt correction. Samples with non-finite
  // values (or, in kGravityProjected mode, an up vector of norm < 0.5) are
  // ignored and counted.
  void AddGyro(const GyroSample& s, const Eigen::Vector3d& up_unit_body);

  // Gated heading of eq. (7): radians clockwise from north in [0, 2*pi).
  // Changes only at block ends.
  double heading_rad() const { return WrapTwoPi(heading_rad_); }
  // The gated heading at an earlier time t_ns (see "History" above), radians
  // clockwise from north in [0, 2*pi). At or after the last sample (or
  // within the running, not yet judged block): heading_rad(). Before the
  // kept history: the heading at its oldest sample.
  double HeadingAt(int64_t t_ns) const;
  // True when the last completed block was a turn.
  bool turning() const { return turning_; }
  // Diagnostics: the ungated integral of the vertical rate (same convention),
  // i.e. what the heading would be without eq. (7).
  double integrated_heading_rad() const { return WrapTwoPi(integrated_heading_rad_); }
  // Rotation integrated in the running (not yet judged) block, heading
  // convention (clockwise positive), radians.
  double pending_rotation_rad() const { return -block_ccw_rad_; }
  // The propagated quaternion attitude (pitch/roll reporting).
  const Attitude& attitude() const { return attitude_; }
  bool attitude_initialized() const { return attitude_initialized_; }
  // The last sample's angular rate in the body frame (AndroidToBody), rad/s.
  const Eigen::Vector3d& last_rate_b_radps() const { return last_omega_b_radps_; }

  int64_t sample_count() const { return sample_count_; }
  int64_t out_of_order_count() const { return out_of_order_count_; }
  int64_t gap_count() const { return gap_count_; }
  int64_t invalid_count() const { return invalid_count_; }
  int64_t turn_block_count() const { return turn_block_count_; }
  int64_t held_block_count() const { return held_block_count_; }
  // The history's samples: room for now, and the most it grows to.
  size_t history_slots() const { return hist_t_ns_.size(); }
  size_t history_capacity() const { return hist_cap_; }

  const GyroHeadingOptions& options() const { return options_; }

  // Everything but the options (the navigator's snapshot fingerprints them).
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.GyroHeading");
    const size_t applied_cap = applied_.size();
    ar(block_ns_, max_gap_ns_, min_partial_ns_, heading_rad_, integrated_heading_rad_, turning_,
       block_ccw_rad_, block_covered_ns_, block_begin_t_ns_, prev_valid_, prev_turn_, prev_applied_,
       prev_ccw_rad_, prev_mean_radps_, prev_begin_t_ns_, prev_end_t_ns_, total_ccw_rad_,
       hist_t_ns_, hist_ccw_rad_, hist_head_, hist_size_, applied_, applied_head_, applied_size_,
       history_ns_, has_last_, last_t_ns_, last_vertical_radps_, last_omega_b_radps_, attitude_,
       attitude_initialized_, sample_count_, out_of_order_count_, gap_count_, invalid_count_,
       turn_block_count_, held_block_count_);
    if constexpr (Ar::kLoading) {
      // The rings' capacities come from the options at construction.
      const size_t slots = hist_t_ns_.size();
      ar.Check(
          slots <= hist_cap_ && hist_ccw_rad_.size() == slots && applied_.size() == applied_cap &&
              hist_size_ <= slots && (hist_head_ < slots || (slots == 0 && hist_head_ == 0)) &&
              applied_size_ <= applied_cap && (applied_head_ < applied_cap || applied_cap == 0),
          "GyroHeading history rings");
    }
  }

 private:
  // Judges the running block (ending at end_t_ns) by eq. (7) and starts a
  // new one. partial: cut short by a gap.
  void CloseBlock(bool partial, int64_t end_t_ns);
  void StartBlock();
  // History: stores (t_ns, total ccw rotation) and applied blocks.
  void PushSample(int64_t t_ns, bool boundary);
  // Moves the sample ring into `slots` (> hist_size_) entries.
  void GrowHistory(size_t slots);
  void PushApplied(int64_t begin_t_ns, int64_t end_t_ns, double ccw_rad);
  // Total counter-clockwise rotation integrated up to t_ns (interpolated).
  double CcwAt(int64_t t_ns) const;

  GyroHeadingOptions options_;
  int64_t block_ns_ = 0;
  int64_t max_gap_ns_ = 0;
  int64_t min_partial_ns_ = 0;

  double heading_rad_ = 0.0;             // gated, clockwise, unwrapped
  double integrated_heading_rad_ = 0.0;  // ungated, clockwise, unwrapped
  bool turning_ = false;

  // Running block: counter-clockwise rotation about up, radians, and time.
  double block_ccw_rad_ = 0.0;
  int64_t block_covered_ns_ = 0;
  int64_t block_begin_t_ns_ = 0;  // the sample the running block starts at
  // The previous judged block, for edge recovery.
  bool prev_valid_ = false;
  bool prev_turn_ = false;
  bool prev_applied_ = false;
  double prev_ccw_rad_ = 0.0;
  double prev_mean_radps_ = 0.0;
  int64_t prev_begin_t_ns_ = 0;
  int64_t prev_end_t_ns_ = 0;

  // History for HeadingAt(): rings of samples (time, total ccw rotation, never
  // wrapped or reset), grown as it fills up to hist_cap_, and of applied
  // blocks, sized at construction.
  struct AppliedBlock {
    int64_t begin_t_ns = 0;
    int64_t end_t_ns = 0;
    double ccw_rad = 0.0;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(begin_t_ns, end_t_ns, ccw_rad);
    }
  };
  double total_ccw_rad_ = 0.0;
  // The sample ring grows as it fills, up to hist_cap_ (history_s at the
  // finest spacing kept): a 50 Hz gyro fills about half of it.
  size_t hist_cap_ = 0;
  std::vector<int64_t> hist_t_ns_;
  std::vector<double> hist_ccw_rad_;
  size_t hist_head_ = 0;  // index of the oldest sample
  size_t hist_size_ = 0;
  std::vector<AppliedBlock> applied_;
  size_t applied_head_ = 0;
  size_t applied_size_ = 0;
  int64_t history_ns_ = 0;

  // Previous accepted sample.
  bool has_last_ = false;
  int64_t last_t_ns_ = 0;
  double last_vertical_radps_ = 0.0;
  Eigen::Vector3d last_omega_b_radps_ = Eigen::Vector3d::Zero();

  Attitude attitude_;
  bool attitude_initialized_ = false;

  int64_t sample_count_ = 0;
  int64_t out_of_order_count_ = 0;
  int64_t gap_count_ = 0;
  int64_t invalid_count_ = 0;
  int64_t turn_block_count_ = 0;
  int64_t held_block_count_ = 0;
};

}  // namespace seamnav::core::pdr
