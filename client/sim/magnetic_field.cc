#include "client/sim/magnetic_field.h"

#include <algorithm>
#include <cmath>

#include "client/sim/rng.h"

namespace seamnav::sim {

MagneticAnomalyField::MagneticAnomalyField(const Campus& campus, uint64_t seed)
    : regions_(campus.magnetic_regions),
      sources_(campus.magnetic_sources),
      open_sigma_uT_(campus.magnetic_open_sigma_uT) {
  Rng rng(DeriveSeed(seed, 0x4D41474EULL));  // "MAGN"
  const double inv_l = 1.0 / std::max(1e-3, campus.magnetic_correlation_m);
  for (auto& component : waves_) {
    component.resize(kWaves);
    for (Wave& w : component) {
      w.k = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()) * inv_l;
      w.phase = rng.Uniform(0.0, 2.0 * core::geo::kPi);
    }
  }
}

double MagneticAnomalyField::SigmaAt(const Vec2& p) const {
  double sigma = open_sigma_uT_;
  for (const MagneticRegion& r : regions_) {
    const double d = PolygonDistanceM(r.outline, p);
    sigma = std::max(sigma, r.sigma_uT * std::exp(-d / std::max(1e-3, r.decay_m)));
  }
  return sigma;
}

Eigen::Vector3d MagneticAnomalyField::At(const Eigen::Vector3d& p_m) const {
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  const double sigma = SigmaAt(p_m.head<2>());
  if (sigma > 0.0) {
    const double norm = std::sqrt(2.0 / kWaves);
    for (int c = 0; c < 3; ++c) {
      double g = 0.0;
      for (const Wave& w : waves_[c]) g += std::cos(w.k.dot(p_m) + w.phase);
      d[c] = sigma * norm * g;
    }
  }
  for (const MagneticSource& s : sources_) {
    const Eigen::Vector3d r = p_m - s.position_m;
    const double a2 = s.core_radius_m * s.core_radius_m;
    const double q = r.squaredNorm() + a2;
    if (q > 400.0 * a2) continue;  // beyond 20 core radii: < 1e-4 of the strength
    const double a3 = a2 * s.core_radius_m;
    const Eigen::Vector3d& m = s.moment_direction;
    d += s.strength_uT * a3 * (3.0 * m.dot(r) * r - m * q) / (q * q * std::sqrt(q));
  }
  return d;
}

}  // namespace seamnav::sim
