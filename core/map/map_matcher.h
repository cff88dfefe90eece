// Map matching of a dead-reckoned walk: a particle filter over the walkable
// grid of one level (walkable.h). Each particle is a walker hypothesis with a
// position, a heading correction (added to the dead-reckoned heading) and a
// step-length scale; every step moves each particle by its own step and a
// step that leaves walkable ground (through a wall, into a shop) kills it.
// The survivors are the hypotheses the building allows: a wrong start heading
// dies out at the first corridor turns, and drift stays within the corridor.
//
// The idea is Zee's (Rai et al., MobiCom 2012) and the museum filters of the
// IPIN competitions (Ebner, Fetzer et al.): particles over position, heading
// and stride, walls as the likelihood. Resampling is systematic when the
// effective sample size falls below a share of the particles; the number of
// particles adapts by KLD sampling (Fox 2003): a filter whose particles
// occupy few (position, heading) bins needs few. When every particle dies
// (a map error, a long wrong heading) the filter re-seeds around its last
// estimate and says so; it never freezes.
//
// Deterministic: the random numbers come from a seeded generator of its own,
// so a replay writes the same track every time. Frame: the grid's (a
// building's local ENU metres); headings are radians clockwise from north.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/map/geometry.h"
#include "core/map/walkable.h"

namespace seamnav::core::map {

struct MapMatcherOptions {
  size_t max_particles = 1000;
  size_t min_particles = 200;
  // KLD sampling: with probability kld_z's quantile the sampled distribution
  // is within kld_epsilon (KL divergence) of the true one, over bins of
  // kld_bin_m x kld_bin_m x kld_bin_deg.
  double kld_epsilon = 0.15;
  double kld_z = 2.33;  // upper 1 % quantile of the standard normal
  double kld_bin_m = 1.5;
  double kld_bin_deg = 15.0;
  // Per-step random walk of each particle's heading correction and scale, and
  // the position noise of a step (each axis, 1 sigma).
  double heading_walk_deg = 1.0;
  double scale_walk = 0.01;
  double step_noise_m = 0.08;
  // The step-length scale's spread at a reset and its bounds.
  double scale_sigma = 0.12;
  double scale_min = 0.6;
  double scale_max = 1.5;
  // Weight factor of a particle whose step leaves walkable ground.
  double blocked_weight = 0.0;
  // Resample when N_eff < resample_ratio * N, and every kld_check_steps
  // steps when KLD sampling asks for fewer than kld_shrink_ratio * N (a
  // filter whose particles all live still converges to fewer of them).
  double resample_ratio = 0.5;
  int kld_check_steps = 5;
  double kld_shrink_ratio = 0.8;
  // Re-seed after every particle died: around the last estimate moved by
  // this step, within reseed_radius_m, heading correction spread
  // reseed_heading_sigma_deg around its last mean.
  double reseed_radius_m = 3.0;
  double reseed_heading_sigma_deg = 30.0;
  uint64_t seed = 0x5ea3a7;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(max_particles, min_particles, kld_epsilon, kld_z, kld_bin_m, kld_bin_deg, heading_walk_deg,
       scale_walk, step_noise_m, scale_sigma, scale_min, scale_max, blocked_weight, resample_ratio,
       kld_check_steps, kld_shrink_ratio, reseed_radius_m, reseed_heading_sigma_deg, seed);
  }
};

class MapMatcher {
 public:
  // `grid` must outlive the matcher (the IndoorMap that owns it is shared).
  MapMatcher(const WalkableGrid* grid, const MapMatcherOptions& options = {});

  // Particles around `start` (Gaussian, sigma_m per axis; only walkable
  // positions, unless none is found near), heading corrections
  // N(0, heading_sigma_rad) (>= pi: uniform), scales N(1, scale_sigma).
  void Reset(const Point2& start, double sigma_m, double heading_sigma_rad);
  bool active() const { return !particles_.empty(); }

  // One step of the dead-reckoned walk: its length and absolute heading.
  void Step(double length_m, double heading_rad);

  // The walk goes on on another grid in the same frame (another level of
  // the building, reached by stairs or a lift): every particle keeps its
  // position, heading correction and scale. `grid` must outlive the matcher.
  void SetGrid(const WalkableGrid* grid) { grid_ = grid; }

  // The dead-reckoned heading turned by delta_rad (the walk-level heading
  // offset moved): each particle keeps its own absolute heading.
  void HeadingTurned(double delta_rad);

  // Posterior mean position and its 1-sigma horizontal radius (DRMS).
  Point2 Mean() const { return mean_; }
  double DrmsM() const { return drms_m_; }
  double MeanHeadingCorrectionRad() const { return mean_dh_rad_; }
  double MeanScale() const { return mean_scale_; }
  size_t size() const { return particles_.size(); }
  int64_t reseeds() const { return reseeds_; }
  int64_t resamples() const { return resamples_; }
  int64_t steps() const { return steps_; }
  // The filter's own memory (particles, weights, the resampling buffer),
  // bytes; the grid is shared and not counted.
  // The filter's state, without the grid it runs on (the owner re-resolves
  // it and constructs the matcher on it) and the options (the navigator's
  // snapshot fingerprints them); scratch_ is overwritten before every read.
  template <class Ar>
  void VisitState(Ar& ar) {
    ar.Section("map.MapMatcher");
    ar(rng_, particles_, weights_, mean_, drms_m_, mean_dh_rad_, mean_scale_, reseeds_, resamples_,
       steps_);
    ar.Check(weights_.size() == particles_.size() && particles_.size() <= options_.max_particles,
             "MapMatcher particles");
    if constexpr (Ar::kLoading) {
      // Grid cells are found from positions: finite and within reach only.
      bool sane = std::isfinite(mean_.east_m) && std::isfinite(mean_.north_m);
      for (const Particle& p : particles_) {
        sane = sane && std::abs(p.x) < 1e7f && std::abs(p.y) < 1e7f && std::isfinite(p.dh) &&
               std::isfinite(p.scale);
      }
      for (const double w : weights_) sane = sane && std::isfinite(w) && w >= 0.0;
      ar.Check(sane, "MapMatcher particle values");
    }
  }
  size_t state_bytes() const {
    return sizeof(*this) + (particles_.capacity() + scratch_.capacity()) * sizeof(Particle) +
           weights_.capacity() * sizeof(double);
  }

 private:
  struct Particle {
    float x, y;   // m, grid frame
    float dh;     // heading correction, rad
    float scale;  // step-length scale
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(x, y, dh, scale);
    }
  };
  double Uniform();   // [0, 1)
  double Gaussian();  // N(0, 1), from a table of 4096 quantiles (fast, deterministic)
  // A draw() position that is walkable (20 tries), else `fallback`.
  template <typename Draw>
  Point2 WalkableDraw(const Point2& fallback, Draw&& draw);
  void Estimate();
  void Resample();
  size_t KldCount() const;
  void Reseed(const Point2& centre, double heading_centre_rad);

  const WalkableGrid* grid_;
  MapMatcherOptions options_;
  uint64_t rng_;
  std::vector<Particle> particles_;
  std::vector<double> weights_;
  std::vector<Particle> scratch_;
  Point2 mean_;
  double drms_m_ = 0.0;
  double mean_dh_rad_ = 0.0;
  double mean_scale_ = 1.0;
  int64_t reseeds_ = 0;
  int64_t resamples_ = 0;
  int64_t steps_ = 0;
};

}  // namespace seamnav::core::map
