// The campus's magnetic disturbance field: what steel and concrete add to the
// Earth's field, as a smooth function of position.
//
//   d(p) = sigma(p) g(p) + sum over sources of the softened dipole field
//
// g is a zero-mean, unit-variance Gaussian random vector field with squared-
// exponential covariance exp(-|dp|^2 / (2 l^2)) per component (l =
// Campus::magnetic_correlation_m), realised by random Fourier features:
// g_c(p) = sqrt(2/M) sum_m cos(k_m . p + phi_m), k_m ~ N(0, I / l^2), phi_m ~
// U(0, 2 pi), M = 64 waves per component. Being a function of position (3-D:
// the floors 4 m apart are almost independent), a walker sees the same
// anomaly every time he passes the same spot, as in real buildings.
//
// sigma(p) = max(Campus::magnetic_open_sigma_uT, max over regions of
// sigma_r * w_r(p)) with w_r = 1 inside the region's outline and exp(-distance
// / decay_m) outside, so the disturbance fades smoothly away from buildings.
// The dipoles are Campus::magnetic_sources (campus.h).
//
// Deterministic in the seed, which belongs to the campus (the same building
// has the same anomalies in every simulation), not to a run.
// Thread safety: immutable after construction.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "client/sim/campus.h"

namespace seamnav::sim {

class MagneticAnomalyField {
 public:
  MagneticAnomalyField() = default;
  MagneticAnomalyField(const Campus& campus, uint64_t seed);

  // Disturbance (uT, ENU) at p (ENU m; up = height above the campus ground).
  Eigen::Vector3d At(const Eigen::Vector3d& p_m) const;
  // sigma(p): the random anomaly's standard deviation per component, uT.
  double SigmaAt(const Vec2& p) const;

 private:
  static constexpr int kWaves = 64;
  struct Wave {
    Eigen::Vector3d k = Eigen::Vector3d::Zero();
    double phase = 0.0;
  };
  std::array<std::vector<Wave>, 3> waves_;
  std::vector<MagneticRegion> regions_;
  std::vector<MagneticSource> sources_;
  double open_sigma_uT_ = 0.0;
};

}  // namespace seamnav::sim
