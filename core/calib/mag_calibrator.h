// Online magnetometer calibration (Zeng et al. 2018, section IV.A; DESIGN.md
// section 3 "Magnetometer calibration"): collect raw samples, fit the
// ellipsoid of eq. 12 (or the 2-D horizontal ellipse) once enough orientation
// coverage is seen, and keep the result per device.
//
// Frames and units: body frame (Android: x right, y up the screen, z out of
// the screen), fields in uT, time in int64 ns. "up_body" is the unit gravity
// reaction direction in the body frame (an accelerometer at rest reads +g
// along it; pdr::GravityEstimator::up_unit()).
//
// Storage: raw samples are summed into cubic cells of cell_size_uT in
// raw-field space (bounded by max_cells and max_cell_age_s); each cell's mean
// is one point of the fits. A direction grid would need the centre the data
// are collected to find; raw-space cells need none, and a long walk one way
// fills only a few of them.
//
// How a fit is chosen (MagCalibrator::Refit), exactly:
//  1. 3-D ellipsoid (eq. 12) if the store has >= min_cells_3d cells whose
//     principal-variance ratio (centre-free "is it 3-D at all") is >=
//     min_spread_3d. The fit is robust (outlier cells dropped) and
//     direction-balanced (every occupied sphere bin gets equal total weight).
//     It is accepted when, around its centre, >= min_coverage_3d of the
//     sphere_bins bins hold >= min_bin_samples samples, its offset standard
//     error is <= max_offset_sigma_uT, and field, axis ratio and residual are
//     plausible (and field within field_tolerance of reference_field_uT).
//  2. Otherwise the 2-D horizontal variant, if allow_2d, >= min_cells_2d
//     cells and >= min_up_fraction_2d of the samples carry up_body, and the
//     RMS tilt about the mean up is <= max_tilt_spread_deg. Samples are
//     levelled with the mean up (LevellingRotation), a circle is fitted to
//     their horizontal components, and, when its heading coverage is >=
//     min_coverage_2d_ellipse, the 5-parameter ellipse replaces it if
//     plausible. Accepted when >= min_coverage_2d of heading_sectors sectors
//     hold >= min_bin_samples samples, the horizontal offset's standard error
//     is <= max_offset_sigma_uT, the horizontal radius (and the total field
//     radius / cos(dip) against the reference) is plausible, and
//     reference_dip_deg is known.
//  3. Otherwise FailedPrecondition. When both models fell short on coverage
//     or uncertainty: "not enough coverage: 3-D <why>, 2-D <why>", e.g.
//     "not enough coverage: 3-D 21% of directions (need 50%), 2-D 33% of
//     headings (need 50%)"; otherwise "no calibration: 3-D <why>; 2-D <why>".
//
// Why a standard error gate as well as coverage: indoors, the field is
// disturbed over metres, and along a walk each place is walked at one
// heading, so different heading sectors see different disturbances. A fit can
// "cover" the sectors and still have a centre that depends on which place was
// walked which way. The standard error is the larger of a jackknife (refit
// leaving out each of 12 direction groups) and a formal one that counts one
// independent error per direction bin.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "core/samples.h"
#include "core/status.h"

namespace seamnav::core::calib {

enum class MagModel {
  kEllipsoid3d,   // eq. 12: full 3-D hard and soft iron
  kHorizontal2d,  // the paper's 2-D ellipse in the levelled horizontal plane
};
const char* MagModelName(MagModel model);  // "3d" / "2d"

// A calibration result: a value, cheap to copy, persisted per device with
// Export()/Import().
struct MagCalibration {
  MagModel model = MagModel::kEllipsoid3d;
  // H0 of eq. 8 (uT, body frame).
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();
  // 2-D model: the horizontal part (perpendicular to up_body) is observed;
  // it includes the soft iron's coupling of the vertical field into the
  // horizontal plane (constant while the tilt is), as a heading needs. The
  // part along up_body is placed from the reference dip (see
  // MagCalibratorOptions::reference_dip_deg).
  //
  // K of eq. 8 (H_m = K H_t + H0): symmetric positive definite, det 1 (see
  // ellipsoid_fit.h). For the 2-D model K = R^T diag(K2, 1) R with R =
  // LevellingRotation(up_body): the vertical scale is not observed.
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  // The paper's diagonal K (k11, k22, k33) of eq. 14, = sqrt(diag(K K^T)).
  Eigen::Vector3d scale_diag = Eigen::Vector3d::Ones();
  // |H_t| after correction (uT): the fitted mean radius. 2-D model: the
  // horizontal radius over cos(reference dip).
  double field_uT = 0.0;
  // Fraction [0, 1] of sphere bins (3-D) or heading sectors (2-D) that held
  // samples, measured around the fitted centre.
  double coverage = 0.0;
  // RMS of |H_t| - field_uT over the fitted cells (uT). 2-D: of the horizontal
  // component against the horizontal radius.
  double residual_uT = 0.0;
  // Standard error of the offset (uT, root of the trace of its covariance;
  // 2-D: of its horizontal part): the larger of the jackknife over direction
  // groups and the per-bin formal error (see the file comment).
  double offset_sigma_uT = 0.0;
  int64_t sample_count = 0;  // raw samples behind the fit
  // 2-D model: the mean up direction the samples were levelled with (unit,
  // body frame). 3-D model: zero.
  Eigen::Vector3d up_body = Eigen::Vector3d::Zero();

  // Eq. 9: H_t = K^-1 (H_m - H0) (a Cholesky solve with K).
  Eigen::Vector3d Correct(const Eigen::Vector3d& raw_uT) const;
  // Eq. 14: H_t = diag(k11, k22, k33)^-1 (H_m - H0), the paper's approximation.
  Eigen::Vector3d CorrectDiagonal(const Eigen::Vector3d& raw_uT) const;

  // Checks what Import() checks: finite numbers, K symmetric positive
  // definite, field > 0, coverage in [0, 1], residual >= 0, count >= 0, and
  // for the 2-D model a unit up_body. Errors name the field.
  Status Validate() const;

  // Compact one-line text, all numbers with 10 significant digits:
  //   "magcal v1 model=3d offset=x,y,z K=k11,k12,k13,k22,k23,k33
  //    diag=a,b,c field=F coverage=C residual=R sigma=S samples=N up=x,y,z"
  // (one line; the order of the key=value pairs is free on Import).
  std::string Export() const;
  // Parses Export()'s text. Every key is required, unknown keys are errors,
  // and the result is Validate()d; InvalidArgument names the field.
  static StatusOr<MagCalibration> Import(std::string_view text);
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(model, offset_uT, soft_iron, scale_diag, field_uT, coverage, residual_uT, offset_sigma_uT,
       sample_count, up_body);
  }
};

// MagCalibration::Correct for a stream of samples under one calibration: K's
// Cholesky factor is computed once instead of at every sample (the same
// factor and the same solve, so the same results).
class MagCorrector {
 public:
  explicit MagCorrector(const MagCalibration& calibration)
      : offset_uT_(calibration.offset_uT), soft_iron_llt_(calibration.soft_iron) {}
  Eigen::Vector3d Correct(const Eigen::Vector3d& raw_uT) const {
    return soft_iron_llt_.solve(raw_uT - offset_uT_);
  }

 private:
  Eigen::Vector3d offset_uT_;
  Eigen::LLT<Eigen::Matrix3d> soft_iron_llt_;
};

struct MagCalibratorOptions {
  // Bounded sample store: raw samples are accumulated in cubic cells of this
  // edge (uT) in raw-field space; each cell keeps the mean of its samples and
  // is one point of the fit. A long walk in one direction fills only a few
  // cells, so it cannot swamp the fit, and no centre is needed to bucket.
  double cell_size_uT = 2.0;
  size_t max_cells = 3000;        // least recently updated cells are dropped beyond
  double max_cell_age_s = 900.0;  // cells not updated for this long are dropped (0: never)

  // Fit schedule: a fit is attempted when refit_every_samples arrived since
  // the last attempt, the store holds enough cells, and the field reached new
  // places since: at least refit_min_new_cells new cells (a phone carried
  // straight on keeps filling the same few cells, and refitting them repeats
  // the last answer at the cost of some 15 fits), or refit_max_every_samples
  // samples in all (the cell means still move as they fill).
  int64_t refit_every_samples = 250;
  int64_t refit_min_new_cells = 3;
  int64_t refit_max_every_samples = 3000;
  size_t min_cells_3d = 60;
  size_t min_cells_2d = 25;

  // Coverage, measured around each candidate fit's centre with the corrected
  // directions: 3-D over sphere_bins near-equal-area cells (Fibonacci
  // lattice), 2-D over heading_sectors equal sectors of the levelled plane. A
  // bin counts when it holds at least min_bin_samples raw samples.
  int sphere_bins = 48;
  double min_coverage_3d = 0.5;
  int heading_sectors = 12;
  double min_coverage_2d = 0.5;
  int64_t min_bin_samples = 3;

  // The 2-D variant: allowed at all; samples must carry up_body for at least
  // this fraction; the phone's tilt must stay within max_tilt_spread_deg (RMS
  // angle of up_body about its mean): it must turn about the vertical only.
  bool allow_2d = true;
  double min_up_fraction_2d = 0.9;
  double max_tilt_spread_deg = 15.0;
  // Below this heading coverage the 2-D fit is a circle (3 parameters, K2 =
  // I): an ellipse from a short arc is not determined; at or above it, the
  // 5-parameter ellipse.
  double min_coverage_2d_ellipse = 0.75;
  // Expected dip (inclination, down positive, degrees; e.g. from the WMM). The
  // 2-D fit observes only the horizontal plane: the offset along up is placed
  // so that the corrected field has this dip. Without it the 2-D model is
  // refused (the vertical offset would be a guess).
  std::optional<double> reference_dip_deg;

  // Expected total field (uT, e.g. the WMM's F at the device's position).
  // When given, a fit whose field_uT differs from it by more than
  // field_tolerance (fraction) is implausible: sensor gain errors are a few
  // percent and indoor anomalies rarely shift a whole walk's mean by more
  // than 20%, while a fit that latched onto a short arc or a flat ring often
  // returns a far smaller or larger sphere.
  std::optional<double> reference_field_uT;
  double field_tolerance = 0.25;

  // Plausibility of any accepted fit.
  double min_field_uT = 15.0;   // corrected |H| at least this (2-D: min_horizontal_uT)
  double max_field_uT = 100.0;  // and at most this
  // 3-D only: smallest over largest principal variance of the stored cells
  // (centre-free). A phone turning about one axis gives a thin ring (~0.02);
  // a hemisphere gives 0.25, the full sphere 1.
  double min_spread_3d = 0.1;
  double max_axis_ratio = 1.5;  // longest/shortest semi-axis
  double max_residual_uT = 4.0;
  // The offset's standard error (jackknife over 12 direction groups: heading
  // sectors in 2-D, a 12-cell sphere grid in 3-D; or the formal error with
  // one independent error per bin, whichever is larger) must not exceed this:
  // 1 uT of horizontal offset is ~1.7 deg of heading at 33 uT horizontal.
  double max_offset_sigma_uT = 1.0;
  double min_horizontal_uT = 8.0;  // 2-D: the horizontal radius at least this

  // Robustness: cells whose residual exceeds outlier_sigma robust standard
  // deviations (and at least outlier_floor_uT) are dropped and the fit is
  // repeated, up to outlier_rounds times (local disturbances indoors).
  int outlier_rounds = 2;
  double outlier_sigma = 3.0;
  double outlier_floor_uT = 1.0;

  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(cell_size_uT, max_cells, max_cell_age_s, refit_every_samples, refit_min_new_cells,
       refit_max_every_samples, min_cells_3d, min_cells_2d, sphere_bins, min_coverage_3d,
       heading_sectors, min_coverage_2d, min_bin_samples, allow_2d, min_up_fraction_2d,
       max_tilt_spread_deg, min_coverage_2d_ellipse, reference_dip_deg, reference_field_uT,
       field_tolerance, min_field_uT, max_field_uT, min_spread_3d, max_axis_ratio, max_residual_uT,
       max_offset_sigma_uT, min_horizontal_uT, outlier_rounds, outlier_sigma, outlier_floor_uT);
  }
};

// What the latest fit attempt saw, accepted or not.
struct MagFitReport {
  bool attempted = false;
  Status status;                          // Ok when a calibration was accepted
  std::optional<MagModel> model;          // the accepted (or last tried) model
  std::optional<double> coverage_3d;      // of the 3-D candidate, if one was fitted
  std::optional<double> coverage_2d;      // of the 2-D candidate, if one was fitted
  std::optional<double> residual_uT;      // of the accepted (or last tried) candidate
  std::optional<double> spread_3d;        // principal variance ratio of the cells
  std::optional<double> offset_sigma_uT;  // standard error of the candidate's offset
  size_t cells = 0;                       // cells in the store
  int64_t samples = 0;                    // raw samples behind those cells
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(attempted, status, model, coverage_3d, coverage_2d, residual_uT, spread_3d, offset_sigma_uT,
       cells, samples);
  }
};

// Not thread-safe: one instance per device stream.
class MagCalibrator {
 public:
  static StatusOr<MagCalibrator> Create(const MagCalibratorOptions& options);

  // Adds one raw (uncalibrated) sample; up_body (unit gravity-reaction
  // direction at the sample's time) enables the 2-D variant. Sample order does
  // not matter to the fit; t_ns is used only to age cells. Returns true when
  // this sample triggered a fit that was accepted (calibration() changed);
  // InvalidArgument for a non-finite sample.
  StatusOr<bool> Add(const MagSample& sample,
                     const std::optional<Eigen::Vector3d>& up_body = std::nullopt);

  // Attempts a fit now, choosing the model as the file comment says; the
  // newest accepted fit replaces calibration(), a refusal leaves it as it was.
  // last_report() tells what was seen either way.
  StatusOr<MagCalibration> Refit();

  // The latest accepted calibration, if any.
  const std::optional<MagCalibration>& calibration() const { return calibration_; }
  const MagFitReport& last_report() const { return report_; }
  const MagCalibratorOptions& options() const { return options_; }
  // Updates the expected field (e.g. from the WMM once the position is
  // known); InvalidArgument (and no change) for values Validate() rejects.
  Status SetReference(std::optional<double> field_uT, std::optional<double> dip_deg);

  size_t cell_count() const { return cells_.size(); }
  int64_t stored_samples() const;
  // Forgets the stored samples (e.g. the hard iron changed); keeps calibration().
  void ClearSamples();

  // All of it, the options included (SetReference changes them during a
  // walk); the sphere lattices are rebuilt from them. The cells keep their
  // map's iteration order (see StateReader), which decides ties when the
  // oldest cell is dropped.
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("calib.MagCalibrator");
    const int sphere_bins = options_.sphere_bins;
    ar(options_, cells_, newest_t_ns_, any_sample_, since_attempt_, new_cells_since_attempt_,
       calibration_, report_);
    if constexpr (Ar::kLoading) {
      ar.Check(options_.sphere_bins == sphere_bins && options_.Validate().ok(),
               "MagCalibrator options");
    }
  }

 private:
  struct Cell {
    Eigen::Vector3d sum_uT = Eigen::Vector3d::Zero();
    Eigen::Vector3d sum_up = Eigen::Vector3d::Zero();
    int64_t n = 0;
    int64_t n_up = 0;
    int64_t last_t_ns = 0;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(sum_uT, sum_up, n, n_up, last_t_ns);
    }
    Eigen::Vector3d mean_uT() const { return sum_uT / static_cast<double>(n); }
  };

  explicit MagCalibrator(const MagCalibratorOptions& options);
  void DropStaleCells();

  MagCalibratorOptions options_;
  std::vector<Eigen::Vector3d> sphere_bins_;     // Fibonacci lattice directions
  std::vector<Eigen::Vector3d> jackknife_bins_;  // coarse lattice for the 3-D jackknife
  std::unordered_map<int64_t, Cell> cells_;
  int64_t newest_t_ns_ = 0;
  bool any_sample_ = false;
  int64_t since_attempt_ = 0;
  int64_t new_cells_since_attempt_ = 0;
  std::optional<MagCalibration> calibration_;
  MagFitReport report_;
};

}  // namespace seamnav::core::calib
