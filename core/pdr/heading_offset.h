// The walk-level heading offset of dead reckoning (beyond Zeng et al. 2018).
//
// Indoors the paper carries the last fused heading forward with the gated
// gyro (section III) and never revisits it: a start heading that is wrong by
// tens of degrees (a magnetometer read once next to steel, a phone that
// reports no start heading at all) turns the whole walk about its start. The
// gyro's frame is good relative to itself; what is unknown is one angle, the
// offset between that frame and true north. This estimator keeps it, with its
// uncertainty, from every piece of evidence seen since the last absolute
// anchor (a start, a door, the outdoor filter's hand-over):
//
//   evidence z_i = (an absolute heading at step i) - (the gyro-frame heading
//                  there), with a 1-sigma sigma_i
//
// e.g. the tilt-compensated magnetic heading or the phone's own fused
// orientation. The estimate is the weighted circular mean of the evidence
// and the anchor's prior, weights 1/sigma^2:
//
//   offset = atan2(sum w_i sin z_i, sum w_i cos z_i),  information I = sum w_i
//
// A circular mean, not a linear filter: without a prior the first evidence
// may be off by more than 90 degrees and a sum of unit vectors still finds
// the bulk of the evidence. The gyro frame itself drifts slowly (bias left
// by the turn gate, bends slower than the gate follows): Predict() adds
// process noise q (rad^2) by scaling the sums, I <- I / (1 + q I), as a Kalman
// filter's prediction would, so old evidence fades at that rate.
//
// The evidence's errors are not independent: a building bends the field the
// same way along a corridor, so averaging a whole walk of magnetic headings
// does not average the building's bias away. The evidence as a whole is
// therefore one measurement of the offset, its direction the evidence's
// circular mean and its variance 1 / I_e, but never below floor^2
// (evidence_floor_rad, the building's residual bias), combined with the
// prior (an anchor's heading) by inverse variance:
//
//   offset = atan2(I_p sin p + I_e' sin m, I_p cos p + I_e' cos m),
//   I_e' = min(I_e, 1 / floor^2)
//
// Uncertainty: sigma^2 = 1 / (I_p + I_e'), inflated when the evidence scatters
// more than its own sigmas say: the weighted circular variance of the
// evidence about its mean, -2 ln(R) (R the mean resultant length), against
// the average evidence variance N / I_e (N the number of pieces, faded
// likewise).
//
// Thread safety: a value type; not synchronised.
#pragma once

#include <optional>

#include "core/status.h"

namespace seamnav::core::pdr {

class HeadingOffsetEstimator {
 public:
  HeadingOffsetEstimator() = default;

  // Starts anew from a prior offset with 1-sigma sigma_rad (> 0), or (no
  // prior) with nothing known. Non-finite or non-positive values: no prior.
  // evidence_floor_rad: see the header comment (0: none, the evidence
  // averages down without limit; negative or non-finite: 0).
  void Reset(std::optional<double> prior_rad, double sigma_rad, double evidence_floor_rad = 0.0);

  // One piece of evidence: z_rad the offset it implies, sigma_rad > 0 its
  // 1-sigma. Non-finite or non-positive values are ignored (returns false).
  bool Add(double z_rad, double sigma_rad);

  // The evidence so far turned by delta_rad (what it measured is now known
  // to be delta_rad off, e.g. a carrying position's misalignment), and the
  // prior with it when it came from the same source (with_prior).
  void TurnEvidence(double delta_rad, bool with_prior = false);

  // Process noise: the gyro frame may have turned by q_rad2 (variance) since.
  void Predict(double q_rad2);

  // Something is known (a prior or evidence).
  bool known() const { return prior_info_ > 0.0 || info_ > 0.0; }
  // The offset in (-pi, pi]; 0 when nothing is known.
  double offset_rad() const;
  // The evidence's circular mean alone (without the prior), when there is any.
  std::optional<double> evidence_rad() const;
  // 1-sigma uncertainty of offset_rad(); +inf when nothing is known.
  double sigma_rad() const;
  // 1-sigma uncertainty of evidence_rad() alone (never below the floor, and
  // inflated by the evidence's scatter as sigma_rad() is); +inf without any.
  double evidence_sigma_rad() const;
  // Pieces of evidence since Reset (not faded; the prior not counted).
  long evidence_count() const { return count_; }

  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("pdr.HeadingOffsetEstimator");
    ar(floor_rad_, prior_rad_, prior_info_, sum_sin_, sum_cos_, info_, n_, count_);
  }

 private:
  // The evidence's information after the floor (I_e').
  double EvidenceInfo() const;
  // EvidenceInfo() deflated when the evidence scatters more than its sigmas say.
  double ScatteredEvidenceInfo() const;

  double floor_rad_ = 0.0;
  double prior_rad_ = 0.0;
  double prior_info_ = 0.0;  // I_p (faded)
  double sum_sin_ = 0.0;     // sum w sin z (faded)
  double sum_cos_ = 0.0;     // sum w cos z (faded)
  double info_ = 0.0;        // I_e = sum w (faded)
  double n_ = 0.0;           // pieces (faded)
  long count_ = 0;
};

}  // namespace seamnav::core::pdr
