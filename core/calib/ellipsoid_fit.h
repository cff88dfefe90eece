// Magnetometer ellipsoid and ellipse fits (Zeng et al., IEEE Sensors J. 2018,
// section IV.A, eqs. 8-14).
//
// Error model (eq. 8): H_m = K H_t + H0, with H_m the measured and H_t the
// true field in the body frame (uT), H0 the hard-iron offset and K the
// soft-iron matrix (soft iron and sensor gain/non-orthogonality together).
// Correction (eq. 9): H_t = K^-1 (H_m - H0). Because |H_t| is constant
// (eq. 10), the measurements lie on the ellipsoid (eq. 11)
//   (H_m - H0)^T K^-T K^-1 (H_m - H0) = |H_t|^2,
// i.e. the quadric of eq. 12
//   a x^2 + b y^2 + c z^2 + 2d xy + 2e xz + 2f yz + 2p x + 2q y + 2r z + l = 0
// written as (X - X0)^T A (X - X0) = 1 (eq. 13), X0 = H0.
//
// What is recovered, and how it is normalised:
//  * only the symmetric part of K is observable (K Q with Q a rotation fits the
//    same ellipsoid), so K is the symmetric positive-definite matrix
//    K = A^{-1/2} / F, K^-1 = F A^{1/2};
//  * the overall scale is a convention: F = det(A)^{-1/6}, the geometric-mean
//    semi-axis of the measured ellipsoid (uT), so det K = 1 and the corrected
//    field has magnitude F. field_uT reports F: the local field as this
//    sensor sees it (its absolute gain cannot be known from the data alone);
//  * the paper's diagonal K of eq. 14 ("neglecting the small quantities") is
//    k_ii = sqrt((A^-1)_ii) / F = sqrt((K K^T)_ii): the half-extent of the
//    ellipsoid along body axis i over F (equal to K_ii when K is diagonal).
//
// Method: the algebraic least-squares fit of all 10 parameters of eq. 12
// (the smallest generalised eigenvector of the 10x10 scatter matrix of Z
// under a quadratic constraint), on data centred at their mean and scaled to
// unit RMS radius, which keeps the scatter matrix well conditioned. The
// constraint is Kanatani & Rangarajan's "hyper-accurate" one (HyperLS, CSDA
// 2011), which cancels the O(sigma^2) bias every other fit has: ordinary
// algebraic fits, Li & Griffiths' ellipsoid-specific fit and even the
// geometric (maximum-likelihood) fit are biased by ~ sigma^2 along a poorly
// covered axis, amplified by the ill-conditioning of partial coverage
// (measured: 0.15 uT at sigma = 0.5 uT with 60% of the sphere, 0.5-0.6 uT
// with a hemisphere; HyperLS < 0.01 uT). HyperLS does not force an ellipsoid;
// when its quadric is not one, Li & Griffiths' (2004) ellipsoid-specific fit
// (constraint 4J - I^2 = 1) is used, which can only return an ellipsoid.
//
// The 2-D variant (section IV.A's "two-dimensional elliptical calibration",
// Fig. 11) fits the conic a x^2 + b xy + c y^2 + d x + e y + f = 0 (5 free
// parameters) by HyperLS, falling back to Fitzgibbon's ellipse-specific fit
// (Halir & Flusser's stable form), or a circle (3 parameters, Al-Sharadqah &
// Chernov's Hyper fit, falling back to Kasa's) when the soft iron is not to be
// estimated: a 5-parameter ellipse is only determined by most of a turn,
// while a circle is usable from a 90-180 degree arc.
//
// Pure functions, thread-safe. Failures (too few points, degenerate geometry,
// a result that is not an ellipse/ellipsoid) are returned as Status.
#pragma once

#include <span>

#include <Eigen/Core>

#include "core/status.h"

namespace seamnav::core::calib {

enum class FitMethod {
  // Kanatani & Rangarajan's hyper-accurate algebraic fit (no O(sigma^2) bias);
  // falls back to Li-Griffiths when its quadric is not an ellipsoid.
  kHyper,
  // Li & Griffiths' ellipsoid-specific (Fitzgibbon's ellipse-specific) fit.
  kEllipseSpecific,
};

struct FitOptions {
  FitMethod method = FitMethod::kHyper;
  // 2-D only: fit a circle (isotropic K) instead of a general ellipse.
  bool isotropic = false;
  Status Validate() const;
};

// Result of the 3-D fit (eqs. 12-14).
struct EllipsoidFit {
  Eigen::Vector3d center_uT = Eigen::Vector3d::Zero();      // H0 = X0 (eq. 13)
  Eigen::Matrix3d shape = Eigen::Matrix3d::Identity();      // A (eq. 13), 1/uT^2
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // K = A^{-1/2}/F, det 1
  Eigen::Vector3d scale_diag = Eigen::Vector3d::Ones();     // k11, k22, k33 (eq. 14)
  // Eq. 12 coefficients (a, b, c, d, e, f, p, q, r, l) in uT units, scaled so
  // that the quadric equals (X - X0)^T A (X - X0) - 1.
  Eigen::Matrix<double, 10, 1> quadric = Eigen::Matrix<double, 10, 1>::Zero();
  double field_uT = 0.0;         // F = det(A)^{-1/6}
  double residual_rms_uT = 0.0;  // RMS over the points of |K^-1 (X - H0)| - F
  double axis_ratio = 1.0;       // longest / shortest semi-axis
  int points = 0;
};

// Fits eq. 12 to at least 10 points (uT, body frame). The points must span
// three dimensions (a ring from a phone turning only about one axis does not
// determine an ellipsoid; use FitEllipse2d).
// weights: optional relative weights (>= 0, one per point; empty = equal),
// e.g. to balance directions; the residual is then the weighted RMS.
StatusOr<EllipsoidFit> FitEllipsoid(std::span<const Eigen::Vector3d> points_uT,
                                    const FitOptions& options = {},
                                    std::span<const double> weights = {});

// Result of the 2-D fit in a plane (same conventions, 2x2).
struct EllipseFit {
  Eigen::Vector2d center_uT = Eigen::Vector2d::Zero();
  Eigen::Matrix2d shape = Eigen::Matrix2d::Identity();      // A2: (p - c)^T A2 (p - c) = 1
  Eigen::Matrix2d soft_iron = Eigen::Matrix2d::Identity();  // K2 = A2^{-1/2}/F, det 1
  Eigen::Vector2d scale_diag = Eigen::Vector2d::Ones();     // k11, k22
  // Conic (a, b, c, d, e, f) of a x^2 + b xy + c y^2 + d x + e y + f = 0,
  // scaled so that it equals (p - c)^T A2 (p - c) - 1.
  Eigen::Matrix<double, 6, 1> conic = Eigen::Matrix<double, 6, 1>::Zero();
  double field_uT = 0.0;  // F = det(A2)^{-1/4}: the field's magnitude in the plane
  double residual_rms_uT = 0.0;
  double axis_ratio = 1.0;
  int points = 0;
};

// Fits an ellipse (>= 5 points) or, with options.isotropic, a circle (>= 3).
StatusOr<EllipseFit> FitEllipse2d(std::span<const Eigen::Vector2d> points_uT,
                                  const FitOptions& options = {},
                                  std::span<const double> weights = {});

// Rotation R_level (rows: e1, e2, up) taking body vectors into a levelled
// frame whose third axis is up_body (unit, body frame, the gravity reaction
// direction). e1 is body x projected onto the horizontal plane (body y when
// x is within 26 degrees of vertical), e2 = up x e1: for a phone lying flat
// the levelled frame is the body frame.
Eigen::Matrix3d LevellingRotation(const Eigen::Vector3d& up_body);

}  // namespace seamnav::core::calib
