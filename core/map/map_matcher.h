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
#include <optional>
#include <span>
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
  // The scale walks back towards the step model's (1) by 1/scale_reversion_steps
  // of its distance from it per step (0: a pure random walk): an
  // Ornstein-Uhlenbeck walk whose spread, scale_walk * sqrt(steps / 2), is
  // the reset's (scale_sigma). Walls only ever cut off the longer scales of a
  // walk that reaches them (the far end of a corridor ahead), never the
  // shorter ones of a walk that turns back before them; a pure random walk
  // keeps feeding scales to the cut, and the survivors' scale creeps down at
  // every wall walked to, while the walker's own stride did not change.
  double scale_reversion_steps = 300.0;
  // The step-length scale's spread at a reset and its bounds. The step
  // model already follows cadence and learns the walker's scale; steps 30 %
  // shorter than it says are less often a walker's than a hypothesis
  // creeping towards a wall it would otherwise have to cross.
  double scale_sigma = 0.12;
  double scale_min = 0.7;
  double scale_max = 1.5;
  // Weight factor of a particle whose step leaves walkable ground.
  double blocked_weight = 0.0;
  // Resample when N_eff < resample_ratio * N, and every kld_check_steps
  // steps when KLD sampling asks for fewer than kld_shrink_ratio * N (a
  // filter whose particles all live still converges to fewer of them).
  double resample_ratio = 0.5;
  int kld_check_steps = 5;
  double kld_shrink_ratio = 0.8;
  // Re-seed after every particle died: the filter goes back to its estimate
  // lookback_steps steps ago (or to its last reset or level change, if more
  // recent), seeds particles there within reseed_radius_m, and walks the
  // steps since again, on the walls. The heading correction is spread
  // reseed_heading_sigma_deg around its mean of then (the scale around the
  // mean of then near the start, else the dying one's).
  //
  // The start is suspect when the filter dies within wide_reseed_m walked
  // since its reset (the start, whose position is known), and stays so while
  // it keeps dying before it has lived lookback_steps steps, as long as the
  // steps kept still reach back to the reset (within lookback_steps of it).
  // Then the start's heading is what was wrong: a replay that dies on the way
  // is tried again at once with the spread widened to
  // reseed_wide_heading_sigma_deg, then with any heading within twice the
  // radius; a death soon after starts at the next wider spread. (A start
  // heading 90 deg off leaves a corridor within metres, a room about 10 m
  // deep within 20 m at the shortest scale; deeper rooms are not found again.
  // A filter that lived longer was consistent with the building, and a wide
  // heading there would let the walk turn into open ground it never
  // crossed.) Away from the start the heading spread is narrowed so that it
  // moves the end of the steps walked again by no more than the radius. When
  // even that dies on the way, the particles start again around the last
  // estimate moved by this step (never a frozen track).
  double reseed_radius_m = 3.0;
  double reseed_heading_sigma_deg = 30.0;
  double reseed_wide_heading_sigma_deg = 90.0;
  size_t lookback_steps = 40;
  double wide_reseed_m = 20.0;
  // The compass (SetCompass): at every step a particle's weight is
  // multiplied by exp(-d^2 / (2 sigma^2 K)), d the distance of its heading
  // correction from the compass's, sigma the compass's, K =
  // compass_window_steps: over K steps the compass counts once at its sigma
  // (its errors along a walk are not independent; a building bends the field
  // the same way along a corridor). In open ground the walls let any heading
  // through, and a cloud would otherwise turn freely where they cut the
  // others. 0: the compass is not used.
  int compass_window_steps = 20;
  // A level change at the level links (ChangeLevel): a particle further than
  // level_link_reach_m from every link (the barometer's floor change comes
  // during the climb or the ride, or a few steps after it) keeps its weight
  // times exp(-(excess / level_link_sigma_m)^2 / 2). When the cloud as a
  // whole is less likely than a particle 3 sigma beyond the reach (its
  // weights' sum falls below exp(-4.5): the track drifted away from the
  // stairs it took), the particles keep their heading corrections and scales
  // and start again within reseed_radius_m of the centre of the link nearest
  // to the estimate.
  double level_link_reach_m = 3.0;
  double level_link_sigma_m = 2.0;
  uint64_t seed = 0x5ea3a7;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(max_particles, min_particles, kld_epsilon, kld_z, kld_bin_m, kld_bin_deg, heading_walk_deg,
       scale_walk, step_noise_m, scale_reversion_steps, scale_sigma, scale_min, scale_max,
       blocked_weight, resample_ratio, kld_check_steps, kld_shrink_ratio, reseed_radius_m,
       reseed_heading_sigma_deg, reseed_wide_heading_sigma_deg, lookback_steps, wide_reseed_m,
       compass_window_steps, level_link_reach_m, level_link_sigma_m, seed);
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

  // What the walker's absolute heading evidence (the compass) says of the
  // dead-reckoned heading of the coming steps: it would turn it by dh_rad,
  // 1-sigma sigma_rad (> 0); nullopt: no such evidence (see
  // compass_window_steps). The caller sets it before every Step; it is not
  // part of the state.
  struct Compass {
    double dh_rad = 0.0;
    double sigma_rad = 0.0;
  };
  void SetCompass(std::optional<Compass> compass) { compass_ = compass; }
  const std::optional<Compass>& compass() const { return compass_; }

  // The walk goes on on another grid in the same frame (another level of
  // the building, reached by stairs or a lift): every particle keeps its
  // position, heading correction and scale; a re-seed goes back no further
  // than here. `grid` must outlive the matcher.
  void SetGrid(const WalkableGrid* grid) {
    grid_ = grid;
    history_.clear();
    history_head_ = 0;
    history_from_reset_ = false;
  }

  // The walk goes on on another level that it reaches only at `links` (the
  // footprints of the stairs, lifts and escalators where it arrives,
  // IndoorMap::LevelLinks):
  // SetGrid(grid), then the particles far from every link lose weight, or,
  // when none is near one, start again at the link nearest to the estimate
  // (MapMatcherOptions::level_link_reach_m). Without links, SetGrid alone.
  // Returns true when the particles were moved to a link (not counted in
  // reseeds(): no particle died).
  bool ChangeLevel(const WalkableGrid* grid, std::span<const std::span<const Point2>> links);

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
       steps_, history_, history_head_, history_from_reset_, start_suspect_, failures_,
       steps_since_reseed_);
    ar.Check(weights_.size() == particles_.size() && particles_.size() <= options_.max_particles,
             "MapMatcher particles");
    ar.Check(history_.size() <= options_.lookback_steps &&
                 (history_.empty() ? history_head_ == 0 : history_head_ < history_.size()),
             "MapMatcher step history");
    if constexpr (Ar::kLoading) {
      // Grid cells are found from positions: finite and within reach only.
      bool sane = std::isfinite(mean_.east_m) && std::isfinite(mean_.north_m);
      for (const Particle& p : particles_) {
        sane = sane && std::abs(p.x) < 1e7f && std::abs(p.y) < 1e7f && std::isfinite(p.dh) &&
               std::isfinite(p.scale);
      }
      for (const double w : weights_) sane = sane && std::isfinite(w) && w >= 0.0;
      for (const StepRecord& r : history_) {
        sane = sane && std::abs(r.x) < 1e7f && std::abs(r.y) < 1e7f && std::isfinite(r.dh) &&
               std::isfinite(r.scale) && std::isfinite(r.length) && std::isfinite(r.heading);
      }
      ar.Check(sane, "MapMatcher particle values");
    }
  }
  size_t state_bytes() const {
    return sizeof(*this) + (particles_.capacity() + scratch_.capacity()) * sizeof(Particle) +
           weights_.capacity() * sizeof(double) +
           (history_.capacity() + history_scratch_.capacity()) * sizeof(StepRecord);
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
  // One step as it was taken: the estimate before it (position, mean
  // heading correction and scale) and the dead-reckoned step.
  struct StepRecord {
    float x, y, dh, scale;
    float length, heading;
    template <class Ar>
    void VisitState(Ar& ar) {
      ar(x, y, dh, scale, length, heading);
    }
  };
  double Uniform();   // [0, 1)
  double Gaussian();  // N(0, 1), from a table of 4096 quantiles (fast, deterministic)
  // A heading correction: N(centre_rad, sigma_rad), or uniform when
  // sigma_rad >= pi.
  float DrawHeadingCorrection(double centre_rad, double sigma_rad);
  // A draw() position that is walkable (20 tries), else `fallback`.
  template <typename Draw>
  Point2 WalkableDraw(const Point2& fallback, Draw&& draw);
  // A walkable position drawn uniformly within radius_m of centre (as
  // WalkableDraw: else centre itself).
  Point2 WalkableInDisc(const Point2& centre, double radius_m);
  // Moves every particle by one step, the walk's step number `step` (a step
  // walked again keeps its number); false when every one of them died (the
  // weights are then left unnormalised).
  bool Propagate(double length_m, double heading_rad, int64_t step);
  void Estimate();
  // Divides the weights by their sum `total` (> 0) and estimates; false
  // when the effective sample size fell below resample_ratio of the
  // particles (time to resample).
  bool NormaliseAndEstimate(double total);
  void Resample();
  size_t KldCount() const;
  // Particles within radius_m of centre, heading corrections
  // N(heading_centre_rad, heading_sigma_rad) (>= pi: uniform), scales
  // N(scale_centre, scale_sigma).
  void Reseed(const Point2& centre, double radius_m, double heading_centre_rad,
              double heading_sigma_rad, double scale_centre);
  // After every particle died: back to the oldest step of history_, walked
  // again from there (see MapMatcherOptions::lookback_steps).
  void Recover(double length_m, double heading_rad, const Point2& before, double dh_before,
               double scale_before);

  const WalkableGrid* grid_;
  MapMatcherOptions options_;
  uint64_t rng_;
  std::vector<Particle> particles_;
  std::vector<double> weights_;
  std::vector<Particle> scratch_;
  std::vector<StepRecord> history_scratch_;  // Recover()'s, overwritten before every read
  Point2 mean_;
  double drms_m_ = 0.0;
  double mean_dh_rad_ = 0.0;
  double mean_scale_ = 1.0;
  int64_t reseeds_ = 0;
  int64_t resamples_ = 0;
  int64_t steps_ = 0;
  // The last lookback_steps steps since the last reset or level change, a
  // ring whose oldest entry is history_[history_head_]; after a re-seed
  // their estimates are those of the walk again.
  std::vector<StepRecord> history_;
  size_t history_head_ = 0;
  // history_'s oldest step is the first since the reset.
  bool history_from_reset_ = false;
  // Deaths since the filter last lived lookback_steps steps, whether the
  // last of them blamed the start, and the steps it has lived since its last
  // re-seed.
  int64_t failures_ = 0;
  bool start_suspect_ = false;
  std::optional<Compass> compass_;  // set by the caller before each Step
  int64_t steps_since_reseed_ = 0;
};

}  // namespace seamnav::core::map
