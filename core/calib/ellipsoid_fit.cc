#include "core/calib/ellipsoid_fit.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace seamnav::core::calib {
namespace {

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;
template <int N>
using Mat = Eigen::Matrix<double, N, N>;

// The points in normalised coordinates y = (x - mean) / scale (weighted
// centroid, weighted RMS radius), with weights summing to 1.
template <int N>
struct Normalised {
  std::vector<Vec<N>> y;
  std::vector<double> w;
  Vec<N> mean = Vec<N>::Zero();
  double scale = 1.0;
  double w2_sum = 0.0;  // sum of w^2 (1/n for equal weights)
};

template <int N>
StatusOr<Normalised<N>> Normalise(std::span<const Vec<N>> points, std::span<const double> weights,
                                  size_t min_points, const char* what) {
  if (points.size() < min_points) {
    return InvalidArgument(std::string(what) + " fit needs at least " + std::to_string(min_points) +
                           " points, got " + std::to_string(points.size()));
  }
  if (!weights.empty() && weights.size() != points.size()) {
    return InvalidArgument(std::string(what) + " fit: " + std::to_string(weights.size()) +
                           " weights for " + std::to_string(points.size()) + " points");
  }
  Normalised<N> out;
  out.w.resize(points.size(), 1.0);
  double w_sum = 0.0;
  size_t positive = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite())
      return InvalidArgument(std::string(what) + " fit: a point is not finite");
    if (!weights.empty()) {
      if (!std::isfinite(weights[i]) || weights[i] < 0.0) {
        return InvalidArgument(std::string(what) + " fit: a weight is negative or not finite");
      }
      out.w[i] = weights[i];
    }
    w_sum += out.w[i];
    positive += out.w[i] > 0.0;
  }
  if (positive < min_points || !(w_sum > 0.0)) {
    return InvalidArgument(std::string(what) + " fit needs at least " + std::to_string(min_points) +
                           " points of positive weight");
  }
  for (size_t i = 0; i < points.size(); ++i) {
    out.w[i] /= w_sum;
    out.mean += out.w[i] * points[i];
    out.w2_sum += out.w[i] * out.w[i];
  }
  double ss = 0.0;
  Mat<N> cov = Mat<N>::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec<N> d = points[i] - out.mean;
    ss += out.w[i] * d.squaredNorm();
    cov.noalias() += out.w[i] * d * d.transpose();
  }
  out.scale = std::sqrt(ss);
  if (!(out.scale > 1e-9)) {
    return InvalidArgument(std::string(what) + " fit: the points do not spread (all equal)");
  }
  // Points in a lower-dimensional subspace (a plane in 3-D, a line in 2-D)
  // determine no ellipsoid (ellipse) however they are fitted.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es{Eigen::MatrixXd(cov)};
  if (!(es.eigenvalues()(0) > 1e-10 * es.eigenvalues()(N - 1))) {
    return InvalidArgument(std::string(what) + (N == 3 ? " fit: the points are coplanar"
                                                       : " fit: the points are collinear"));
  }
  out.y.reserve(points.size());
  for (const auto& p : points) out.y.push_back((p - out.mean) / out.scale);
  return out;
}

// The decompositions run on dynamic-size matrices: one instantiation of each
// solver instead of one per fixed size, which keeps this file's compile time
// and object size small at a negligible run-time cost (fits are rare).

// Symmetric square root of a symmetric positive-definite matrix; false if not PD.
template <int N>
bool SqrtSpd(const Mat<N>& a, Mat<N>* root) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es{Eigen::MatrixXd(a)};
  if (es.info() != Eigen::Success || !(es.eigenvalues().minCoeff() > 0.0) ||
      !es.eigenvalues().allFinite()) {
    return false;
  }
  *root =
      es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  return true;
}

// Centre and M = A^{1/2} of the quadric x^T Q x + 2 l.x + d = 0; false unless
// it is an ellipsoid (ellipse).
template <int N>
bool CentreAndRoot(const Mat<N>& q, const Vec<N>& l, double d, Vec<N>* c, Mat<N>* m) {
  Eigen::FullPivLU<Eigen::MatrixXd> lu{Eigen::MatrixXd(q)};
  if (!lu.isInvertible()) return false;
  *c = -lu.solve(l);
  const double rho = c->dot(q * *c) - d;
  return std::abs(rho) > 0.0 && SqrtSpd<N>(Mat<N>(q / rho), m) && c->allFinite();
}

// Kanatani & Rangarajan's hyper-accurate least squares (HyperLS, CSDA 2011)
// for theta . z(y) = 0: minimise theta^T M theta subject to theta^T N theta =
// 1, with N chosen so that the O(sigma^2) bias of the solution vanishes. z(y),
// its Jacobian J(y) (V0[z] = J J^T for isotropic unit noise) and e, the
// expectation of the second-order term of z's noise expansion, define it.
// Weighted form: the 1/n averages become w-weighted sums (sum w = 1) and the
// 1/n^2 terms w^2-weighted ones.
template <int D, int N, typename DataFn>
bool HyperFit(const Normalised<N>& p, const Vec<D>& e, DataFn data, Vec<D>* theta) {
  const size_t n = p.y.size();
  std::vector<Vec<D>> zs(n);
  std::vector<Mat<D>> vs(n);
  Mat<D> m = Mat<D>::Zero();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix<double, D, N> j;
    data(p.y[i], &zs[i], &j);
    vs[i] = j * j.transpose();
    m.noalias() += p.w[i] * zs[i] * zs[i].transpose();
  }
  // M^- of rank D - 1: drop the smallest eigenvalue (the fitted direction).
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> me{Eigen::MatrixXd(m)};
  if (me.info() != Eigen::Success) return false;
  const Vec<D> ev = me.eigenvalues();
  if (!(ev(1) > 1e-10 * ev(D - 1))) return false;  // rank < D - 1: degenerate data
  Mat<D> m_pinv = Mat<D>::Zero();
  for (int k = 1; k < D; ++k) {
    m_pinv.noalias() += me.eigenvectors().col(k) * me.eigenvectors().col(k).transpose() / ev(k);
  }
  Mat<D> nn = Mat<D>::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Mat<D> ze = zs[i] * e.transpose();
    nn.noalias() += p.w[i] * (vs[i] + ze + ze.transpose());
    const Mat<D> vmz = vs[i] * m_pinv * zs[i] * zs[i].transpose();
    nn.noalias() -= p.w[i] * p.w[i] *
                    ((m_pinv * vs[i]).trace() * zs[i] * zs[i].transpose() +
                     zs[i].dot(m_pinv * zs[i]) * vs[i] + vmz + vmz.transpose());
  }
  // N theta = mu M theta; the solution has the largest |mu| (mu = 1/lambda).
  // M is positive definite unless the data fit exactly: regularise for that.
  const Mat<D> m_reg = m + 1e-15 * m.trace() * Mat<D>::Identity();
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ge{Eigen::MatrixXd(nn),
                                                               Eigen::MatrixXd(m_reg)};
  if (ge.info() != Eigen::Success) return false;
  int best = 0;
  for (int k = 1; k < D; ++k) {
    if (std::abs(ge.eigenvalues()(k)) > std::abs(ge.eigenvalues()(best))) best = k;
  }
  *theta = ge.eigenvectors().col(best).normalized();
  return theta->allFinite();
}

// The eigenvector of a small general matrix for its largest real eigenvalue
// among those satisfying accept(v); false if none.
template <int K, typename Accept>
bool PickEigenvector(const Mat<K>& m, Accept accept, Vec<K>* out) {
  Eigen::EigenSolver<Eigen::MatrixXd> es{Eigen::MatrixXd(m)};
  if (es.info() != Eigen::Success) return false;
  double best = -std::numeric_limits<double>::infinity();
  bool found = false;
  for (int i = 0; i < K; ++i) {
    const std::complex<double> lambda = es.eigenvalues()(i);
    if (!std::isfinite(lambda.real()) ||
        std::abs(lambda.imag()) > 1e-9 * (1.0 + std::abs(lambda.real()))) {
      continue;
    }
    const Vec<K> v = es.eigenvectors().col(i).real();
    if (!v.allFinite() || !accept(v)) continue;
    if (lambda.real() > best) {
      best = lambda.real();
      *out = v;
      found = true;
    }
  }
  return found;
}

// Eq. 12's data vector [x2 y2 z2 2xy 2xz 2yz 2x 2y 2z 1] and its Jacobian.
void QuadricData(const Vec<3>& p, Vec<10>* z, Eigen::Matrix<double, 10, 3>* j) {
  const double x = p.x(), y = p.y(), w = p.z();
  *z << x * x, y * y, w * w, 2 * x * y, 2 * x * w, 2 * y * w, 2 * x, 2 * y, 2 * w, 1.0;
  *j << 2 * x, 0, 0,  //
      0, 2 * y, 0,    //
      0, 0, 2 * w,    //
      2 * y, 2 * x, 0, 2 * w, 0, 2 * x, 0, 2 * w, 2 * y, 2, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0;
}

// The conic's data vector [x2 2xy y2 2x 2y 1] (Kanatani's form) and Jacobian.
void ConicData(const Vec<2>& p, Vec<6>* z, Eigen::Matrix<double, 6, 2>* j) {
  const double x = p.x(), y = p.y();
  *z << x * x, 2 * x * y, y * y, 2 * x, 2 * y, 1.0;
  *j << 2 * x, 0, 2 * y, 2 * x, 0, 2 * y, 2, 0, 0, 2, 0, 0;
}

// Li & Griffiths' ellipsoid-specific fit (constraint 4J - I^2 = 1).
bool EllipsoidSpecific(const Normalised<3>& p, Vec<3>* c, Mat<3>* m) {
  Mat<10> s = Mat<10>::Zero();  // scatter of [x2 y2 z2 2yz 2xz 2xy | 2x 2y 2z 1]
  for (size_t i = 0; i < p.y.size(); ++i) {
    const Vec<3>& q = p.y[i];
    Vec<10> row;
    row << q.x() * q.x(), q.y() * q.y(), q.z() * q.z(), 2 * q.y() * q.z(), 2 * q.x() * q.z(),
        2 * q.x() * q.y(), 2 * q.x(), 2 * q.y(), 2 * q.z(), 1.0;
    s.noalias() += p.w[i] * row * row.transpose();
  }
  const Mat<6> s11 = s.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 4> s12 = s.topRightCorner<6, 4>();
  Eigen::LDLT<Mat<4>> s22(s.bottomRightCorner<4, 4>());
  if (s22.info() != Eigen::Success || !(s22.rcond() > 1e-12)) return false;
  const Eigen::Matrix<double, 4, 6> t = -s22.solve(s12.transpose());
  const Mat<6> reduced = s11 + s12 * t;
  Mat<6> c1 = Mat<6>::Zero(), c1_inv = Mat<6>::Zero();
  c1.topLeftCorner<3, 3>() << -1, 1, 1, 1, -1, 1, 1, 1, -1;
  c1.bottomRightCorner<3, 3>() = -4.0 * Mat<3>::Identity();
  c1_inv.topLeftCorner<3, 3>() << 0, 0.5, 0.5, 0.5, 0, 0.5, 0.5, 0.5, 0;
  c1_inv.bottomRightCorner<3, 3>() = -0.25 * Mat<3>::Identity();
  Vec<6> v1;
  if (!PickEigenvector<6>(
          c1_inv * reduced, [&](const Vec<6>& v) { return v.dot(c1 * v) > 0.0; }, &v1)) {
    return false;
  }
  const Vec<4> v2 = t * v1;
  Mat<3> q3;
  q3 << v1(0), v1(5), v1(4), v1(5), v1(1), v1(3), v1(4), v1(3), v1(2);
  return CentreAndRoot<3>(q3, v2.head<3>(), v2(3), c, m);
}

// Fitzgibbon's ellipse-specific fit in Halir & Flusser's form (4ac - b^2 = 1).
bool EllipseSpecific(const Normalised<2>& p, Vec<2>* c, Mat<2>* m) {
  Mat<3> s1 = Mat<3>::Zero(), s2 = Mat<3>::Zero(), s3 = Mat<3>::Zero();
  for (size_t i = 0; i < p.y.size(); ++i) {
    const Vec<2>& q = p.y[i];
    const Vec<3> d1(q.x() * q.x(), q.x() * q.y(), q.y() * q.y());
    const Vec<3> d2(q.x(), q.y(), 1.0);
    s1.noalias() += p.w[i] * d1 * d1.transpose();
    s2.noalias() += p.w[i] * d1 * d2.transpose();
    s3.noalias() += p.w[i] * d2 * d2.transpose();
  }
  Eigen::LDLT<Mat<3>> s3_ldlt(s3);
  if (s3_ldlt.info() != Eigen::Success || !(s3_ldlt.rcond() > 1e-12)) return false;
  const Mat<3> t = -s3_ldlt.solve(s2.transpose());
  const Mat<3> red = s1 + s2 * t;
  Mat<3> mc;  // C1^-1 red with C1 = [[0 0 2] [0 -1 0] [2 0 0]]
  mc.row(0) = red.row(2) / 2.0;
  mc.row(1) = -red.row(1);
  mc.row(2) = red.row(0) / 2.0;
  Vec<3> a1;
  if (!PickEigenvector<3>(
          mc, [](const Vec<3>& v) { return 4.0 * v(0) * v(2) - v(1) * v(1) > 0.0; }, &a1)) {
    return false;
  }
  const Vec<3> a2 = t * a1;
  Mat<2> q2;
  q2 << a1(0), a1(1) / 2.0, a1(1) / 2.0, a1(2);
  return CentreAndRoot<2>(q2, Vec<2>(a2(0) / 2.0, a2(1) / 2.0), a2(2), c, m);
}

// The circle A (x2 + y2) + B x + C y + D = 0. Hyper: Al-Sharadqah & Chernov's
// Hyper fit (M theta = eta N theta with their bias-cancelling N, smallest
// positive eta); otherwise, or if it fails, Kasa's linear fit.
bool Circle(const Normalised<2>& p, bool hyper, Vec<2>* c, Mat<2>* m) {
  Mat<4> mm = Mat<4>::Zero();
  Vec<3> mean_zxy = Vec<3>::Zero();
  for (size_t i = 0; i < p.y.size(); ++i) {
    const Vec<2>& q = p.y[i];
    const Vec<4> v(q.squaredNorm(), q.x(), q.y(), 1.0);
    mm.noalias() += p.w[i] * v * v.transpose();
    mean_zxy += p.w[i] * Vec<3>(q.squaredNorm(), q.x(), q.y());
  }
  Vec<4> th;
  bool have = false;
  if (hyper) {
    Mat<4> nh;
    nh << 8 * mean_zxy(0), 4 * mean_zxy(1), 4 * mean_zxy(2), 2,  //
        4 * mean_zxy(1), 1, 0, 0,                                //
        4 * mean_zxy(2), 0, 1, 0,                                //
        2, 0, 0, 0;
    const Mat<4> m_reg = mm + 1e-15 * mm.trace() * Mat<4>::Identity();
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> ge{Eigen::MatrixXd(nh),
                                                                 Eigen::MatrixXd(m_reg)};
    if (ge.info() == Eigen::Success) {
      int best = -1;  // the largest positive mu = 1/eta
      for (int k = 0; k < 4; ++k) {
        if (ge.eigenvalues()(k) > 0.0 &&
            (best < 0 || ge.eigenvalues()(k) > ge.eigenvalues()(best))) {
          best = k;
        }
      }
      if (best >= 0) {
        th = ge.eigenvectors().col(best);
        have = th.allFinite() && std::abs(th(0)) > 1e-12 * th.norm();
      }
    }
  }
  if (!have) {
    // Kasa: x2 + y2 = 2 cx x + 2 cy y + k.
    Mat<3> ata = Mat<3>::Zero();
    Vec<3> atb = Vec<3>::Zero();
    for (size_t i = 0; i < p.y.size(); ++i) {
      const Vec<2>& q = p.y[i];
      const Vec<3> row(2 * q.x(), 2 * q.y(), 1.0);
      ata.noalias() += p.w[i] * row * row.transpose();
      atb += p.w[i] * row * q.squaredNorm();
    }
    Eigen::LDLT<Mat<3>> ldlt(ata);
    if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return false;
    const Vec<3> k = ldlt.solve(atb);
    th << 1.0, -2 * k(0), -2 * k(1), -k(2);
  }
  *c = Vec<2>(-th(1) / (2 * th(0)), -th(2) / (2 * th(0)));
  const double r2 = c->squaredNorm() - th(3) / th(0);
  if (!(r2 > 0.0) || !c->allFinite()) return false;
  *m = Mat<2>::Identity() / std::sqrt(r2);
  return true;
}

// Semi-axis geometry, K and F of an N-D ellipsoid (x - c)^T M^2 (x - c) = 1.
template <int N>
struct Geometry {
  Mat<N> shape;
  Mat<N> soft_iron;
  Vec<N> scale_diag;
  double field_uT;
  double axis_ratio;
};

template <int N>
Geometry<N> GeometryOf(const Mat<N>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es{Eigen::MatrixXd(m)};
  const Vec<N> mu = es.eigenvalues();
  const Mat<N>& v = es.eigenvectors();
  Geometry<N> g;
  // F = det(A)^{-1/(2N)} = det(M)^{-1/N}, as a mean of logs for range safety.
  g.field_uT = std::exp(-mu.array().log().mean());
  g.shape = v * mu.array().square().matrix().asDiagonal() * v.transpose();
  g.soft_iron = v * (1.0 / (g.field_uT * mu.array())).matrix().asDiagonal() * v.transpose();
  g.scale_diag = (g.soft_iron * g.soft_iron.transpose()).diagonal().cwiseSqrt();
  g.axis_ratio = mu.maxCoeff() / mu.minCoeff();
  return g;
}

// F * sqrt(sum w (|M (x - c)| - 1)^2): the weighted RMS of |H_t| - F in uT.
template <int N>
double ResidualRms(std::span<const Vec<N>> pts, const std::vector<double>& w, const Vec<N>& c,
                   const Mat<N>& m, double field) {
  double ss = 0.0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const double r = (m * (pts[i] - c)).norm() - 1.0;
    ss += w[i] * r * r;
  }
  return field * std::sqrt(ss);
}

}  // namespace

Status FitOptions::Validate() const {
  if (method != FitMethod::kHyper && method != FitMethod::kEllipseSpecific) {
    return InvalidArgument("FitOptions.method is not a FitMethod");
  }
  return Status::Ok();
}

StatusOr<EllipsoidFit> FitEllipsoid(std::span<const Eigen::Vector3d> points_uT,
                                    const FitOptions& options, std::span<const double> weights) {
  if (Status s = options.Validate(); !s.ok()) return s;
  auto p = Normalise<3>(points_uT, weights, 10, "ellipsoid");
  if (!p.ok()) return p.status();
  Vec<3> c;
  Mat<3> m;
  bool have = false;
  if (options.method == FitMethod::kHyper) {
    Vec<10> e = Vec<10>::Zero();
    e.head<3>().setOnes();
    Vec<10> th;
    if (HyperFit<10, 3>(*p, e, QuadricData, &th)) {
      Mat<3> q3;
      q3 << th(0), th(3), th(4), th(3), th(1), th(5), th(4), th(5), th(2);
      have = CentreAndRoot<3>(q3, th.segment<3>(6), th(9), &c, &m);
    }
  }
  if (!have && !EllipsoidSpecific(*p, &c, &m)) {
    return Status(StatusCode::kNumerical, "ellipsoid fit: no ellipsoid solution");
  }
  // Back to uT: |M'(y - c')| = |(M'/s)(x - (mean + s c'))|.
  c = p->mean + p->scale * c;
  m /= p->scale;
  const Geometry<3> g = GeometryOf<3>(m);
  EllipsoidFit fit;
  fit.center_uT = c;
  fit.shape = g.shape;
  fit.soft_iron = g.soft_iron;
  fit.scale_diag = g.scale_diag;
  fit.field_uT = g.field_uT;
  fit.axis_ratio = g.axis_ratio;
  fit.residual_rms_uT = ResidualRms<3>(points_uT, p->w, c, m, g.field_uT);
  const Vec<3> ac = g.shape * c;
  fit.quadric << g.shape(0, 0), g.shape(1, 1), g.shape(2, 2), g.shape(0, 1), g.shape(0, 2),
      g.shape(1, 2), -ac(0), -ac(1), -ac(2), c.dot(ac) - 1.0;
  fit.points = static_cast<int>(points_uT.size());
  if (!fit.center_uT.allFinite() || !std::isfinite(fit.field_uT) || !fit.soft_iron.allFinite()) {
    return Status(StatusCode::kNumerical, "ellipsoid fit: not finite");
  }
  return fit;
}

StatusOr<EllipseFit> FitEllipse2d(std::span<const Eigen::Vector2d> points_uT,
                                  const FitOptions& options, std::span<const double> weights) {
  if (Status s = options.Validate(); !s.ok()) return s;
  auto p = Normalise<2>(points_uT, weights, options.isotropic ? 3 : 5,
                        options.isotropic ? "circle" : "ellipse");
  if (!p.ok()) return p.status();
  Vec<2> c;
  Mat<2> m;
  if (options.isotropic) {
    if (!Circle(*p, options.method == FitMethod::kHyper, &c, &m)) {
      return Status(StatusCode::kNumerical, "circle fit: no circle solution");
    }
  } else {
    bool have = false;
    if (options.method == FitMethod::kHyper) {
      Vec<6> e = Vec<6>::Zero();
      e(0) = e(2) = 1.0;
      Vec<6> th;
      if (HyperFit<6, 2>(*p, e, ConicData, &th)) {
        Mat<2> q2;
        q2 << th(0), th(1), th(1), th(2);
        have = CentreAndRoot<2>(q2, th.segment<2>(3), th(5), &c, &m);
      }
    }
    if (!have && !EllipseSpecific(*p, &c, &m)) {
      return Status(StatusCode::kNumerical, "ellipse fit: no ellipse solution");
    }
  }
  c = p->mean + p->scale * c;
  m /= p->scale;
  const Geometry<2> g = GeometryOf<2>(m);
  EllipseFit fit;
  fit.center_uT = c;
  fit.shape = g.shape;
  fit.soft_iron = g.soft_iron;
  fit.scale_diag = g.scale_diag;
  fit.field_uT = g.field_uT;
  fit.axis_ratio = g.axis_ratio;
  fit.residual_rms_uT = ResidualRms<2>(points_uT, p->w, c, m, g.field_uT);
  const Vec<2> ac = g.shape * c;
  fit.conic << g.shape(0, 0), 2.0 * g.shape(0, 1), g.shape(1, 1), -2.0 * ac(0), -2.0 * ac(1),
      c.dot(ac) - 1.0;
  fit.points = static_cast<int>(points_uT.size());
  if (!fit.center_uT.allFinite() || !std::isfinite(fit.field_uT) || !fit.soft_iron.allFinite()) {
    return Status(StatusCode::kNumerical, "ellipse fit: not finite");
  }
  return fit;
}

Eigen::Matrix3d LevellingRotation(const Eigen::Vector3d& up_body) {
  const Eigen::Vector3d u = up_body.normalized();
  const Eigen::Vector3d axis =
      std::abs(u.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = (axis - axis.dot(u) * u).normalized();
  const Eigen::Vector3d e2 = u.cross(e1);
  Eigen::Matrix3d r;
  r.row(0) = e1.transpose();
  r.row(1) = e2.transpose();
  r.row(2) = u.transpose();
  return r;
}

}  // namespace seamnav::core::calib
