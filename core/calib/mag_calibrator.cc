#include "core/calib/mag_calibrator.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <span>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/calib/ellipsoid_fit.h"
#include "core/numeric.h"

namespace seamnav::core::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string Percent(double fraction) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.0f%%", 100.0 * fraction);
  return buf;
}

std::string Num(double v) { return FormatNumber(v, 3); }

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

// Indices of the residuals within max(sigma * 1.4826 MAD, floor) of the median.
std::vector<bool> Inliers(const std::vector<double>& r, double sigma, double floor_uT) {
  const double med = Median(r);
  std::vector<double> dev(r.size());
  for (size_t i = 0; i < r.size(); ++i) dev[i] = std::abs(r[i] - med);
  const double thr = std::max(sigma * 1.4826 * Median(dev), floor_uT);
  std::vector<bool> keep(r.size());
  for (size_t i = 0; i < r.size(); ++i) keep[i] = dev[i] <= thr;
  return keep;
}

template <typename T>
std::vector<T> Select(const std::vector<T>& v, const std::vector<bool>& keep) {
  std::vector<T> out;
  for (size_t i = 0; i < v.size(); ++i) {
    if (keep[i]) out.push_back(v[i]);
  }
  return out;
}

// K^-1 (x - c) for a symmetric positive-definite K.
template <int N>
Eigen::Matrix<double, N, 1> Apply(const Eigen::Matrix<double, N, N>& k,
                                  const Eigen::Matrix<double, N, 1>& c,
                                  const Eigen::Matrix<double, N, 1>& x) {
  return Eigen::LLT<Eigen::Matrix<double, N, N>>(k).solve(x - c);
}

// Apply() for many points under one K: the factor computed once (the same
// factor and solve, so the same results).
template <int N>
class Applier {
 public:
  Applier(const Eigen::Matrix<double, N, N>& k, const Eigen::Matrix<double, N, 1>& c)
      : llt_(k), c_(c) {}
  Eigen::Matrix<double, N, 1> operator()(const Eigen::Matrix<double, N, 1>& x) const {
    return llt_.solve(x - c_);
  }

 private:
  Eigen::LLT<Eigen::Matrix<double, N, N>> llt_;
  Eigen::Matrix<double, N, 1> c_;
};

template <int N>
using FitOf = std::conditional_t<N == 3, EllipsoidFit, EllipseFit>;

// A fit with the cells it kept and where their corrected directions fall.
template <int N>
struct Candidate {
  FitOf<N> fit;
  std::vector<Eigen::Matrix<double, N, 1>> points;  // inlier cell means
  std::vector<int64_t> counts;                      // their sample counts
  double coverage = 0.0;                            // bins with >= min_bin_samples
  double formal_sigma_uT = 0.0;                     // bin-level formal standard error of the centre
  double offset_sigma_uT = 0.0;  // max(jackknife, formal) standard error of the centre
};

size_t SphereBin(const Eigen::Vector3d& d, const std::vector<Eigen::Vector3d>& bins) {
  size_t best = 0;
  double best_dot = -2.0;
  for (size_t b = 0; b < bins.size(); ++b) {
    const double dot = d.dot(bins[b]);
    if (dot > best_dot) {
      best_dot = dot;
      best = b;
    }
  }
  return best;
}

size_t HeadingSector(const Eigen::Vector2d& d, int sectors) {
  const double a = std::atan2(d.y(), d.x()) + kPi;  // [0, 2 pi]
  return static_cast<size_t>(
      std::clamp(static_cast<int>(a / (2.0 * kPi) * sectors), 0, sectors - 1));
}

// Fits the cells (equal weights), then outlier_rounds times: drops the
// cells whose residual is an outlier, gives every direction bin (around
// the current fit) the same total weight, shared by its cells in proportion
// to their sample counts, and refits. Equal weight per direction keeps a long
// walk one way from dominating; within a bin, sample counts favour the steady
// field of places walked slowly over the many sparse cells a passing
// disturbance smears out.
template <int N, typename FitFn, typename BinFn, typename GroupFn>
StatusOr<Candidate<N>> RobustFit(std::vector<Eigen::Matrix<double, N, 1>> pts,
                                 std::vector<int64_t> counts, size_t num_bins, FitFn fit_fn,
                                 BinFn bin_fn, size_t num_groups, GroupFn group_fn,
                                 const MagCalibratorOptions& o) {
  const size_t min_points = N == 3 ? 10 : 6;
  std::vector<double> weights;  // empty: equal
  auto fit = fit_fn(pts, weights);
  if (!fit.ok()) return fit.status();
  auto corrector = [](const FitOf<N>& f) { return Applier<N>(f.soft_iron, f.center_uT); };
  for (int round = 0; round < o.outlier_rounds; ++round) {
    const Applier<N> corrected = corrector(*fit);
    std::vector<double> r(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) r[i] = corrected(pts[i]).norm() - fit->field_uT;
    const std::vector<bool> keep = Inliers(r, o.outlier_sigma, o.outlier_floor_uT);
    if (static_cast<size_t>(std::count(keep.begin(), keep.end(), true)) >= min_points) {
      pts = Select(pts, keep);
      counts = Select(counts, keep);
    }
    std::vector<size_t> bin(pts.size());
    std::vector<double> bin_total(num_bins, 0.0);
    for (size_t i = 0; i < pts.size(); ++i) {
      bin[i] = bin_fn(corrected(pts[i]));
      bin_total[bin[i]] += static_cast<double>(counts[i]);
    }
    weights.assign(pts.size(), 0.0);
    for (size_t i = 0; i < pts.size(); ++i) {
      weights[i] = static_cast<double>(counts[i]) / bin_total[bin[i]];
    }
    auto refit = fit_fn(pts, weights);
    if (!refit.ok()) break;  // keep the previous fit
    fit = std::move(refit);
  }
  Candidate<N> c{*fit, std::move(pts), std::move(counts), 0.0, 0.0, 0.0};
  const Applier<N> corrected = corrector(c.fit);
  std::vector<int64_t> hits(num_bins, 0);
  std::vector<size_t> group(c.points.size());
  for (size_t i = 0; i < c.points.size(); ++i) {
    const auto d = corrected(c.points[i]);
    hits[bin_fn(d)] += c.counts[i];
    group[i] = group_fn(d);
  }
  const auto covered =
      std::count_if(hits.begin(), hits.end(), [&](int64_t h) { return h >= o.min_bin_samples; });
  c.coverage = static_cast<double>(covered) / static_cast<double>(num_bins);

  // Formal standard error with one independent error per direction bin: a
  // disturbance is spatially correlated over metres, and along a walk the
  // place is tied to the heading, so the independent unit is the bin, not
  // the sample. Sphere (circle) model |x - c| = R linearised at each bin's
  // mean direction u_b: J_b = [-u_b^T, -1]; Cov = residual^2 (sum J_b^T J_b)^-1.
  {
    using VecB = Eigen::Matrix<double, N + 1, 1>;
    using MatB = Eigen::Matrix<double, N + 1, N + 1>;
    std::vector<Eigen::Matrix<double, N, 1>> dir_sum(num_bins, Eigen::Matrix<double, N, 1>::Zero());
    for (size_t i = 0; i < c.points.size(); ++i) {
      const auto d = corrected(c.points[i]);
      dir_sum[bin_fn(d)] += static_cast<double>(c.counts[i]) * d.normalized();
    }
    MatB info = MatB::Zero();
    for (const auto& sum : dir_sum) {
      if (!(sum.norm() > 0.0)) continue;
      VecB j;
      j.template head<N>() = -sum.normalized();
      j(N) = -1.0;
      info.noalias() += j * j.transpose();
    }
    Eigen::LDLT<MatB> ldlt(info);
    double formal = std::numeric_limits<double>::infinity();
    if (ldlt.info() == Eigen::Success && ldlt.rcond() > 1e-9) {
      const MatB cov = ldlt.solve(MatB::Identity());
      formal = c.fit.residual_rms_uT *
               std::sqrt(std::max(0.0, cov.template topLeftCorner<N, N>().trace()));
    }
    c.formal_sigma_uT = formal;
  }

  // Jackknife over direction groups: refit without each group in turn; the
  // spread of the centres is the offset's standard error. It grows with the
  // disagreement between directions (local disturbances, which along a walk
  // are tied to headings) times the geometry's sensitivity to each (large for
  // short arcs), which no residual or bin count captures alone.
  std::vector<Eigen::Matrix<double, N, 1>> centres;
  for (size_t g = 0; g < num_groups; ++g) {
    std::vector<double> w =
        weights.size() == c.points.size() ? weights : std::vector<double>(c.points.size(), 1.0);
    bool removed = false;
    for (size_t i = 0; i < c.points.size(); ++i) {
      if (group[i] == g) {
        removed = removed || w[i] > 0.0;
        w[i] = 0.0;
      }
    }
    if (!removed) continue;
    auto jf = fit_fn(c.points, w);
    if (!jf.ok()) {
      c.offset_sigma_uT = std::numeric_limits<double>::infinity();
      return c;
    }
    centres.push_back(jf->center_uT);
  }
  if (centres.size() < 2) {
    c.offset_sigma_uT = std::numeric_limits<double>::infinity();
    return c;
  }
  Eigen::Matrix<double, N, 1> mean = Eigen::Matrix<double, N, 1>::Zero();
  for (const auto& x : centres) mean += x;
  mean /= static_cast<double>(centres.size());
  double ss = 0.0;
  for (const auto& x : centres) ss += (x - mean).squaredNorm();
  const double k = static_cast<double>(centres.size());
  c.offset_sigma_uT = std::max(std::sqrt((k - 1.0) / k * ss), c.formal_sigma_uT);
  return c;
}

// Plausibility of a fitted radius/shape/residual; empty when fine. total_uT
// is the fit's total field (2-D: horizontal / cos(dip), when the dip is known).
std::string Implausible(double field_uT, double lo_uT, double hi_uT, std::optional<double> total_uT,
                        double axis_ratio, double residual_uT, const MagCalibratorOptions& o) {
  if (!(field_uT >= lo_uT && field_uT <= hi_uT)) {
    return "field " + Num(field_uT) + " uT outside [" + Num(lo_uT) + ", " + Num(hi_uT) + "] uT";
  }
  if (o.reference_field_uT && total_uT &&
      !(std::abs(*total_uT - *o.reference_field_uT) <= o.field_tolerance * *o.reference_field_uT)) {
    return "field " + Num(*total_uT) + " uT differs from the reference " +
           Num(*o.reference_field_uT) + " uT by more than " + Percent(o.field_tolerance);
  }
  if (!(axis_ratio <= o.max_axis_ratio)) {
    return "axis ratio " + Num(axis_ratio) + " > " + Num(o.max_axis_ratio);
  }
  if (!(residual_uT <= o.max_residual_uT)) {
    return "residual " + Num(residual_uT) + " uT > " + Num(o.max_residual_uT) + " uT";
  }
  return "";
}

// Smallest over largest principal variance of the points (centre-free).
double Spread(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov.noalias() += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const double hi = es.eigenvalues()(2);
  return hi > 0.0 ? std::max(0.0, es.eigenvalues()(0)) / hi : 0.0;
}

bool ParseNumbers(std::string_view s, double* out, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    const size_t comma = i + 1 < n ? s.find(',') : s.size();
    if (comma == std::string_view::npos) return false;
    std::string_view tok = s.substr(0, comma);
    if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
    if (tok.empty()) return false;
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), out[i]);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(out[i])) {
      return false;
    }
    s = comma < s.size() ? s.substr(comma + 1) : std::string_view();
  }
  return true;
}

std::string Join(const double* v, size_t n) {
  std::string out;
  char buf[40];
  for (size_t i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof(buf), "%.10g", v[i]);
    if (i > 0) out += ',';
    out += buf;
  }
  return out;
}

// Fibonacci lattice: n near-equally spaced directions (near-equal-area cells).
std::vector<Eigen::Vector3d> FibonacciSphere(int n) {
  std::vector<Eigen::Vector3d> out;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    out.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return out;
}

// Direction groups of the 3-D jackknife (the 2-D one uses the heading sectors).
constexpr int kJackknifeGroups = 12;

}  // namespace

const char* MagModelName(MagModel model) { return model == MagModel::kEllipsoid3d ? "3d" : "2d"; }

// ---------------------------------------------------------------------------
// MagCalibration

Eigen::Vector3d MagCalibration::Correct(const Eigen::Vector3d& raw_uT) const {
  return Apply<3>(soft_iron, offset_uT, raw_uT);
}

Eigen::Vector3d MagCalibration::CorrectDiagonal(const Eigen::Vector3d& raw_uT) const {
  return (raw_uT - offset_uT).cwiseQuotient(scale_diag);
}

Status MagCalibration::Validate() const {
  const std::string p = "MagCalibration.";
  if (!offset_uT.allFinite()) return InvalidArgument(p + "offset is not finite");
  if (!soft_iron.allFinite()) return InvalidArgument(p + "K (soft_iron) is not finite");
  if ((soft_iron - soft_iron.transpose()).cwiseAbs().maxCoeff() >
      1e-9 * (1.0 + soft_iron.cwiseAbs().maxCoeff())) {
    return InvalidArgument(p + "K (soft_iron) is not symmetric");
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(soft_iron);
  if (es.info() != Eigen::Success || !(es.eigenvalues().minCoeff() > 0.0)) {
    return InvalidArgument(p + "K (soft_iron) is not positive definite");
  }
  if (!scale_diag.allFinite() || !(scale_diag.minCoeff() > 0.0)) {
    return InvalidArgument(p + "diag (scale_diag) must be finite and > 0");
  }
  if (!std::isfinite(field_uT) || !(field_uT > 0.0)) {
    return InvalidArgument(p + "field must be finite and > 0 uT");
  }
  if (!(coverage >= 0.0 && coverage <= 1.0)) {
    return InvalidArgument(p + "coverage must be in [0, 1]");
  }
  if (!std::isfinite(residual_uT) || residual_uT < 0.0) {
    return InvalidArgument(p + "residual must be finite and >= 0 uT");
  }
  if (!std::isfinite(offset_sigma_uT) || offset_sigma_uT < 0.0) {
    return InvalidArgument(p + "sigma (offset_sigma_uT) must be finite and >= 0 uT");
  }
  if (sample_count < 0) return InvalidArgument(p + "samples must be >= 0");
  if (!up_body.allFinite()) return InvalidArgument(p + "up is not finite");
  if (model == MagModel::kHorizontal2d && std::abs(up_body.norm() - 1.0) > 1e-6) {
    return InvalidArgument(p + "up must be a unit vector for the 2d model");
  }
  return Status::Ok();
}

std::string MagCalibration::Export() const {
  const double k[6] = {soft_iron(0, 0), soft_iron(0, 1), soft_iron(0, 2),
                       soft_iron(1, 1), soft_iron(1, 2), soft_iron(2, 2)};
  std::string s = "magcal v1 model=";
  s += MagModelName(model);
  s += " offset=" + Join(offset_uT.data(), 3);
  s += " K=" + Join(k, 6);
  s += " diag=" + Join(scale_diag.data(), 3);
  s += " field=" + Join(&field_uT, 1);
  s += " coverage=" + Join(&coverage, 1);
  s += " residual=" + Join(&residual_uT, 1);
  s += " sigma=" + Join(&offset_sigma_uT, 1);
  s += " samples=" + std::to_string(sample_count);
  s += " up=" + Join(up_body.data(), 3);
  return s;
}

StatusOr<MagCalibration> MagCalibration::Import(std::string_view text) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    const size_t start = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i > start) tokens.push_back(text.substr(start, i - start));
  }
  if (tokens.size() < 2 || tokens[0] != "magcal" || tokens[1] != "v1") {
    return InvalidArgument("MagCalibration import: expected header 'magcal v1'");
  }
  std::map<std::string_view, std::string_view> kv;
  for (size_t t = 2; t < tokens.size(); ++t) {
    const size_t eq = tokens[t].find('=');
    if (eq == std::string_view::npos || eq == 0) {
      return InvalidArgument("MagCalibration import: '" + std::string(tokens[t]) +
                             "' is not key=value");
    }
    const std::string_view key = tokens[t].substr(0, eq);
    if (!kv.emplace(key, tokens[t].substr(eq + 1)).second) {
      return InvalidArgument("MagCalibration import: field '" + std::string(key) + "' repeated");
    }
  }
  static constexpr std::string_view kKeys[] = {"model",    "offset",   "K",     "diag",    "field",
                                               "coverage", "residual", "sigma", "samples", "up"};
  for (const auto& [key, value] : kv) {
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys)) {
      return InvalidArgument("MagCalibration import: unknown field '" + std::string(key) + "'");
    }
  }
  for (std::string_view key : kKeys) {
    if (!kv.contains(key)) {
      return InvalidArgument("MagCalibration import: field '" + std::string(key) + "' missing");
    }
  }
  MagCalibration c;
  const std::string_view model = kv["model"];
  if (model == "3d") {
    c.model = MagModel::kEllipsoid3d;
  } else if (model == "2d") {
    c.model = MagModel::kHorizontal2d;
  } else {
    return InvalidArgument("MagCalibration import: field 'model' must be 3d or 2d, got '" +
                           std::string(model) + "'");
  }
  auto numbers = [&](std::string_view key, double* out, size_t n) -> Status {
    if (!ParseNumbers(kv[key], out, n)) {
      return InvalidArgument("MagCalibration import: field '" + std::string(key) + "' expects " +
                             std::to_string(n) + " finite comma-separated number" +
                             (n > 1 ? "s" : "") + ", got '" + std::string(kv[key]) + "'");
    }
    return Status::Ok();
  };
  double k[6];
  if (Status s = numbers("offset", c.offset_uT.data(), 3); !s.ok()) return s;
  if (Status s = numbers("K", k, 6); !s.ok()) return s;
  if (Status s = numbers("diag", c.scale_diag.data(), 3); !s.ok()) return s;
  if (Status s = numbers("field", &c.field_uT, 1); !s.ok()) return s;
  if (Status s = numbers("coverage", &c.coverage, 1); !s.ok()) return s;
  if (Status s = numbers("residual", &c.residual_uT, 1); !s.ok()) return s;
  if (Status s = numbers("sigma", &c.offset_sigma_uT, 1); !s.ok()) return s;
  if (Status s = numbers("up", c.up_body.data(), 3); !s.ok()) return s;
  c.soft_iron << k[0], k[1], k[2], k[1], k[3], k[4], k[2], k[4], k[5];
  const std::string_view samples = kv["samples"];
  const auto r = std::from_chars(samples.data(), samples.data() + samples.size(), c.sample_count);
  if (r.ec != std::errc() || r.ptr != samples.data() + samples.size()) {
    return InvalidArgument("MagCalibration import: field 'samples' expects an integer, got '" +
                           std::string(samples) + "'");
  }
  if (Status s = c.Validate(); !s.ok()) {
    return InvalidArgument("MagCalibration import: " + s.message());
  }
  return c;
}

// ---------------------------------------------------------------------------
// Options

Status MagCalibratorOptions::Validate() const {
  const std::string p = "MagCalibratorOptions.";
  auto positive = [&](double v, const char* name) -> Status {
    if (!std::isfinite(v) || !(v > 0.0)) return InvalidArgument(p + name + " must be > 0");
    return Status::Ok();
  };
  auto fraction = [&](double v, const char* name) -> Status {
    if (!(v >= 0.0 && v <= 1.0)) return InvalidArgument(p + name + " must be in [0, 1]");
    return Status::Ok();
  };
  for (Status s :
       {positive(cell_size_uT, "cell_size_uT"), positive(min_field_uT, "min_field_uT"),
        positive(field_tolerance, "field_tolerance"), fraction(min_spread_3d, "min_spread_3d"),
        positive(max_field_uT, "max_field_uT"), positive(max_axis_ratio, "max_axis_ratio"),
        positive(max_residual_uT, "max_residual_uT"),
        positive(max_offset_sigma_uT, "max_offset_sigma_uT"),
        positive(min_horizontal_uT, "min_horizontal_uT"),
        positive(max_tilt_spread_deg, "max_tilt_spread_deg"),
        positive(outlier_sigma, "outlier_sigma"), fraction(min_coverage_3d, "min_coverage_3d"),
        fraction(min_coverage_2d, "min_coverage_2d"),
        fraction(min_coverage_2d_ellipse, "min_coverage_2d_ellipse"),
        fraction(min_up_fraction_2d, "min_up_fraction_2d")}) {
    if (!s.ok()) return s;
  }
  if (max_cells < 16) return InvalidArgument(p + "max_cells must be >= 16");
  if (!(max_cell_age_s >= 0.0)) return InvalidArgument(p + "max_cell_age_s must be >= 0");
  if (refit_every_samples < 1) return InvalidArgument(p + "refit_every_samples must be >= 1");
  if (refit_min_new_cells < 0) return InvalidArgument(p + "refit_min_new_cells must be >= 0");
  if (refit_max_every_samples < refit_every_samples) {
    return InvalidArgument(p + "refit_max_every_samples must be >= refit_every_samples");
  }
  if (min_cells_3d < 10) return InvalidArgument(p + "min_cells_3d must be >= 10");
  if (min_cells_2d < 6) return InvalidArgument(p + "min_cells_2d must be >= 6");
  if (sphere_bins < 6 || sphere_bins > 10000) {
    return InvalidArgument(p + "sphere_bins must be in [6, 10000]");
  }
  if (heading_sectors < 4 || heading_sectors > 3600) {
    return InvalidArgument(p + "heading_sectors must be in [4, 3600]");
  }
  if (min_bin_samples < 1) return InvalidArgument(p + "min_bin_samples must be >= 1");
  if (min_field_uT >= max_field_uT) {
    return InvalidArgument(p + "min_field_uT must be < max_field_uT");
  }
  if (max_axis_ratio < 1.0) return InvalidArgument(p + "max_axis_ratio must be >= 1");
  if (outlier_rounds < 0) return InvalidArgument(p + "outlier_rounds must be >= 0");
  if (!(outlier_floor_uT >= 0.0)) return InvalidArgument(p + "outlier_floor_uT must be >= 0");
  if (reference_field_uT && !(*reference_field_uT > 0.0 && std::isfinite(*reference_field_uT))) {
    return InvalidArgument(p + "reference_field_uT must be > 0");
  }
  if (reference_dip_deg && !(std::abs(*reference_dip_deg) < 89.0)) {
    return InvalidArgument(p + "reference_dip_deg must be in (-89, 89)");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------
// MagCalibrator

MagCalibrator::MagCalibrator(const MagCalibratorOptions& options)
    : options_(options),
      sphere_bins_(FibonacciSphere(options.sphere_bins)),
      jackknife_bins_(FibonacciSphere(kJackknifeGroups)) {}

StatusOr<MagCalibrator> MagCalibrator::Create(const MagCalibratorOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  return MagCalibrator(options);
}

Status MagCalibrator::SetReference(std::optional<double> field_uT, std::optional<double> dip_deg) {
  MagCalibratorOptions o = options_;
  o.reference_field_uT = field_uT;
  o.reference_dip_deg = dip_deg;
  if (Status s = o.Validate(); !s.ok()) return s;
  options_ = o;
  return Status::Ok();
}

int64_t MagCalibrator::stored_samples() const {
  int64_t n = 0;
  for (const auto& [key, cell] : cells_) n += cell.n;
  return n;
}

void MagCalibrator::ClearSamples() {
  cells_.clear();
  since_attempt_ = 0;
  new_cells_since_attempt_ = 0;
}

void MagCalibrator::DropStaleCells() {
  if (options_.max_cell_age_s <= 0.0) return;
  const auto max_age_ns = static_cast<int64_t>(options_.max_cell_age_s * 1e9);
  std::erase_if(cells_,
                [&](const auto& kv) { return newest_t_ns_ - kv.second.last_t_ns > max_age_ns; });
}

StatusOr<bool> MagCalibrator::Add(const MagSample& sample,
                                  const std::optional<Eigen::Vector3d>& up_body) {
  if (!sample.mag_uT.allFinite()) return InvalidArgument("MagCalibrator: mag_uT is not finite");
  const Eigen::Vector3d q = (sample.mag_uT / options_.cell_size_uT).array().floor();
  if (!(q.cwiseAbs().maxCoeff() < double{1 << 20})) {
    return InvalidArgument("MagCalibrator: mag_uT out of range");
  }
  std::optional<Eigen::Vector3d> up;
  if (up_body) {
    const double n = up_body->norm();
    if (!up_body->allFinite() || !(n > 1e-6)) {
      return InvalidArgument("MagCalibrator: up_body is not a finite non-zero vector");
    }
    up = *up_body / n;
  }
  const auto idx = [](double v) { return static_cast<int64_t>(v) + (int64_t{1} << 20); };
  const int64_t key = (idx(q.x()) << 42) | (idx(q.y()) << 21) | idx(q.z());
  if (!any_sample_ || sample.t_ns > newest_t_ns_) newest_t_ns_ = sample.t_ns;
  any_sample_ = true;
  auto [it, inserted] = cells_.try_emplace(key);
  Cell& cell = it->second;
  cell.sum_uT += sample.mag_uT;
  ++cell.n;
  if (up) {
    cell.sum_up += *up;
    ++cell.n_up;
  }
  cell.last_t_ns = std::max(cell.last_t_ns, sample.t_ns);
  if (inserted && cells_.size() > options_.max_cells) {
    auto oldest = cells_.begin();
    for (auto c = cells_.begin(); c != cells_.end(); ++c) {
      if (c->first != key &&
          (oldest->first == key || c->second.last_t_ns < oldest->second.last_t_ns)) {
        oldest = c;
      }
    }
    cells_.erase(oldest);
  }
  ++since_attempt_;
  if (inserted) ++new_cells_since_attempt_;
  if (since_attempt_ < options_.refit_every_samples ||
      cells_.size() < std::min(options_.min_cells_3d, options_.min_cells_2d) ||
      (new_cells_since_attempt_ < options_.refit_min_new_cells &&
       since_attempt_ < options_.refit_max_every_samples)) {
    return false;
  }
  since_attempt_ = 0;
  new_cells_since_attempt_ = 0;
  return Refit().ok();
}

StatusOr<MagCalibration> MagCalibrator::Refit() {
  const MagCalibratorOptions& o = options_;
  DropStaleCells();
  report_ = MagFitReport{};
  report_.attempted = true;
  report_.cells = cells_.size();

  std::vector<Eigen::Vector3d> pts;
  std::vector<int64_t> counts;
  std::vector<Eigen::Vector3d> pts_up;  // cells with up samples
  std::vector<int64_t> counts_up;
  Eigen::Vector3d sum_up = Eigen::Vector3d::Zero();
  int64_t n_total = 0, n_up = 0;
  // Deterministic order (the map's order depends on insertion history).
  std::vector<std::pair<int64_t, const Cell*>> ordered;
  ordered.reserve(cells_.size());
  for (const auto& [key, cell] : cells_) ordered.emplace_back(key, &cell);
  std::sort(ordered.begin(), ordered.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [key, cell] : ordered) {
    pts.push_back(cell->mean_uT());
    counts.push_back(cell->n);
    n_total += cell->n;
    if (cell->n_up > 0) {
      pts_up.push_back(cell->mean_uT());
      counts_up.push_back(cell->n);
      sum_up += cell->sum_up;
      n_up += cell->n_up;
    }
  }
  report_.samples = n_total;

  auto refuse = [&](const std::string& msg) -> Status {
    report_.status = FailedPrecondition(msg);
    return report_.status;
  };

  // --- 3-D ellipsoid (eq. 12).
  std::string why_3d, why_2d;
  bool coverage_3d_short = false, coverage_2d_short = false;
  const double spread = pts.size() >= 3 ? Spread(pts) : 0.0;
  report_.spread_3d = spread;
  if (pts.size() < o.min_cells_3d) {
    why_3d = "3-D " + std::to_string(pts.size()) + " cells (need " +
             std::to_string(o.min_cells_3d) + ")";
    coverage_3d_short = true;
  } else if (spread < o.min_spread_3d) {
    why_3d = "3-D samples nearly planar (spread " + Num(spread) + ", need " + Num(o.min_spread_3d) +
             ": the phone turned about one axis only)";
    coverage_3d_short = true;
  } else {
    auto cand = RobustFit<3>(
        pts, counts, sphere_bins_.size(),
        [](const std::vector<Eigen::Vector3d>& p, const std::vector<double>& w) {
          return FitEllipsoid(p, {}, w);
        },
        [&](const Eigen::Vector3d& d) { return SphereBin(d.normalized(), sphere_bins_); },
        jackknife_bins_.size(),
        [&](const Eigen::Vector3d& d) { return SphereBin(d.normalized(), jackknife_bins_); }, o);
    report_.model = MagModel::kEllipsoid3d;
    if (!cand.ok()) {
      why_3d = "3-D fit failed: " + cand.status().message();
      coverage_3d_short = true;  // a degenerate (flat) point set is a coverage problem
    } else {
      const double cov = cand->coverage;
      report_.coverage_3d = cov;
      report_.residual_uT = cand->fit.residual_rms_uT;
      const std::string bad =
          Implausible(cand->fit.field_uT, o.min_field_uT, o.max_field_uT, cand->fit.field_uT,
                      cand->fit.axis_ratio, cand->fit.residual_rms_uT, o);
      report_.offset_sigma_uT = cand->offset_sigma_uT;
      if (cov < o.min_coverage_3d) {
        why_3d = "3-D " + Percent(cov) + " of directions (need " + Percent(o.min_coverage_3d) + ")";
        coverage_3d_short = true;
      } else if (!(cand->offset_sigma_uT <= o.max_offset_sigma_uT)) {
        why_3d = "3-D offset uncertain: sigma " + Num(cand->offset_sigma_uT) + " uT > " +
                 Num(o.max_offset_sigma_uT) + " uT";
        coverage_3d_short = true;
      } else if (!bad.empty()) {
        why_3d = "3-D fit implausible: " + bad;
      } else {
        MagCalibration c;
        c.model = MagModel::kEllipsoid3d;
        c.offset_uT = cand->fit.center_uT;
        c.soft_iron = cand->fit.soft_iron;
        c.scale_diag = cand->fit.scale_diag;
        c.field_uT = cand->fit.field_uT;
        c.coverage = cov;
        c.residual_uT = cand->fit.residual_rms_uT;
        c.offset_sigma_uT = cand->offset_sigma_uT;
        for (int64_t n : cand->counts) c.sample_count += n;
        calibration_ = c;
        return c;
      }
    }
  }

  // --- 2-D horizontal ellipse.
  if (!o.allow_2d) {
    why_2d = "2-D disabled";
  } else if (pts_up.size() < o.min_cells_2d) {
    why_2d = "2-D " + std::to_string(pts_up.size()) + " cells with gravity (need " +
             std::to_string(o.min_cells_2d) + ")";
    coverage_2d_short = true;
  } else if (static_cast<double>(n_up) < o.min_up_fraction_2d * static_cast<double>(n_total)) {
    why_2d = "2-D only " + Percent(static_cast<double>(n_up) / static_cast<double>(n_total)) +
             " of samples carry gravity (need " + Percent(o.min_up_fraction_2d) + ")";
  } else {
    // Mean resultant length of the unit up vectors: RMS tilt ~ sqrt(2 (1 - R)).
    const double resultant = sum_up.norm() / static_cast<double>(n_up);
    const double spread_deg = std::sqrt(2.0 * std::max(0.0, 1.0 - resultant)) * 180.0 / kPi;
    const Eigen::Vector3d up = sum_up.normalized();
    if (spread_deg > o.max_tilt_spread_deg) {
      why_2d = "2-D tilt spread " + Num(spread_deg) + " deg > " + Num(o.max_tilt_spread_deg) +
               " deg (the phone does not turn about the vertical only)";
    } else {
      const Eigen::Matrix3d r_level = LevellingRotation(up);
      auto total_of = [&](double horizontal_uT) -> std::optional<double> {
        if (!o.reference_dip_deg) return std::nullopt;
        return horizontal_uT / std::cos(*o.reference_dip_deg * kPi / 180.0);
      };
      std::vector<Eigen::Vector2d> p2;
      p2.reserve(pts_up.size());
      for (const auto& x : pts_up) p2.push_back((r_level * x).head<2>());
      auto fit2d = [&](bool isotropic) {
        FitOptions fo;
        fo.isotropic = isotropic;
        return RobustFit<2>(
            p2, counts_up, static_cast<size_t>(o.heading_sectors),
            [fo](const std::vector<Eigen::Vector2d>& p, const std::vector<double>& w) {
              return FitEllipse2d(p, fo, w);
            },
            [&](const Eigen::Vector2d& d) { return HeadingSector(d, o.heading_sectors); },
            static_cast<size_t>(o.heading_sectors),
            [&](const Eigen::Vector2d& d) { return HeadingSector(d, o.heading_sectors); }, o);
      };
      auto cand = fit2d(/*isotropic=*/true);
      double cov = 0.0;
      if (cand.ok()) {
        cov = cand->coverage;
        if (cov >= o.min_coverage_2d_ellipse) {
          auto ell = fit2d(/*isotropic=*/false);
          if (ell.ok() && ell->coverage >= o.min_coverage_2d_ellipse &&
              Implausible(ell->fit.field_uT, o.min_horizontal_uT, o.max_field_uT,
                          total_of(ell->fit.field_uT), ell->fit.axis_ratio,
                          ell->fit.residual_rms_uT, o)
                  .empty()) {
            cand = std::move(ell);
            cov = cand->coverage;
          }
        }
      }
      report_.model = MagModel::kHorizontal2d;
      if (!cand.ok()) {
        why_2d = "2-D fit failed: " + cand.status().message();
        coverage_2d_short = true;
      } else {
        report_.coverage_2d = cov;
        report_.residual_uT = cand->fit.residual_rms_uT;
        const std::string bad = Implausible(cand->fit.field_uT, o.min_horizontal_uT, o.max_field_uT,
                                            total_of(cand->fit.field_uT), cand->fit.axis_ratio,
                                            cand->fit.residual_rms_uT, o);
        report_.offset_sigma_uT = cand->offset_sigma_uT;
        if (cov < o.min_coverage_2d) {
          why_2d = "2-D " + Percent(cov) + " of headings (need " + Percent(o.min_coverage_2d) + ")";
          coverage_2d_short = true;
        } else if (!(cand->offset_sigma_uT <= o.max_offset_sigma_uT)) {
          why_2d = "2-D offset uncertain: sigma " + Num(cand->offset_sigma_uT) + " uT > " +
                   Num(o.max_offset_sigma_uT) + " uT";
          coverage_2d_short = true;
        } else if (!bad.empty()) {
          why_2d = "2-D fit implausible: " + bad;
        } else if (!o.reference_dip_deg) {
          why_2d = "2-D fit needs reference_dip_deg to place the vertical offset";
        } else {
          const double horizontal = cand->fit.field_uT;
          const double tan_dip = std::tan(*o.reference_dip_deg * kPi / 180.0);
          // Mean up-component of the raw field = up.H0 + (field's up component),
          // and the field's up component is -horizontal * tan(dip).
          double mean_up = 0.0;
          int64_t n_fit = 0;
          for (size_t i = 0; i < pts_up.size(); ++i) {
            mean_up += up.dot(pts_up[i]) * static_cast<double>(counts_up[i]);
            n_fit += counts_up[i];
          }
          mean_up /= static_cast<double>(n_fit);
          Eigen::Matrix3d k_level = Eigen::Matrix3d::Identity();
          k_level.topLeftCorner<2, 2>() = cand->fit.soft_iron;
          MagCalibration c;
          c.model = MagModel::kHorizontal2d;
          c.offset_uT = r_level.transpose() * Eigen::Vector3d(cand->fit.center_uT.x(),
                                                              cand->fit.center_uT.y(),
                                                              mean_up + horizontal * tan_dip);
          c.soft_iron = r_level.transpose() * k_level * r_level;
          c.soft_iron = 0.5 * (c.soft_iron + c.soft_iron.transpose()).eval();
          c.scale_diag = (c.soft_iron * c.soft_iron.transpose()).diagonal().cwiseSqrt();
          c.field_uT = horizontal * std::sqrt(1.0 + tan_dip * tan_dip);
          c.coverage = cov;
          c.residual_uT = cand->fit.residual_rms_uT;
          c.offset_sigma_uT = cand->offset_sigma_uT;
          for (int64_t n : cand->counts) c.sample_count += n;
          c.up_body = up;
          calibration_ = c;
          return c;
        }
      }
    }
  }
  if (coverage_3d_short && (coverage_2d_short || !o.allow_2d)) {
    return refuse("not enough coverage: " + why_3d + (why_2d.empty() ? "" : ", " + why_2d));
  }
  return refuse("no calibration: " + why_3d + "; " + why_2d);
}

}  // namespace seamnav::core::calib
