#include "core/map/map_matcher.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/geo/wgs84.h"

namespace seamnav::core::map {
namespace {

constexpr double kPi = std::numbers::pi;

}  // namespace

MapMatcher::MapMatcher(const WalkableGrid* grid, const MapMatcherOptions& options)
    : grid_(grid), options_(options), rng_(options.seed) {
  options_.max_particles = std::max<size_t>(options_.max_particles, 1);
  options_.min_particles = std::clamp<size_t>(options_.min_particles, 1, options_.max_particles);
}

// splitmix64: small, fast, and the same numbers on every platform.
double MapMatcher::Uniform() {
  uint64_t z = (rng_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

namespace {

// Inverse of the standard normal CDF (Acklam's rational approximation,
// relative error < 1.2e-9).
double NormalQuantile(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - 0.02425) return -NormalQuantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

constexpr int kGaussTableBits = 12;

const std::array<float, 1 << kGaussTableBits>& GaussTable() {
  static const auto table = [] {
    std::array<float, 1 << kGaussTableBits> t{};
    for (size_t i = 0; i < t.size(); ++i) {
      t[i] = static_cast<float>(NormalQuantile((static_cast<double>(i) + 0.5) / t.size()));
    }
    return t;
  }();
  return table;
}

}  // namespace

double MapMatcher::Gaussian() {
  // A random quantile of 4096 equally likely ones: the noise of a particle
  // filter needs the shape, not the far tails (|x| <= 3.5).
  uint64_t z = (rng_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return GaussTable()[z >> (64 - kGaussTableBits)];
}

float MapMatcher::DrawHeadingCorrection(double centre_rad, double sigma_rad) {
  return static_cast<float>(!(sigma_rad < kPi) ? (2 * Uniform() - 1) * kPi
                                               : geo::WrapPi(centre_rad + sigma_rad * Gaussian()));
}

template <typename Draw>
Point2 MapMatcher::WalkableDraw(const Point2& fallback, Draw&& draw) {
  // Rejection: a few tries for a walkable position, then the fallback itself.
  for (int tries = 0; tries < 20; ++tries) {
    const Point2 c = draw();
    if (grid_ == nullptr || grid_->Walkable(c.east_m, c.north_m)) return c;
  }
  return fallback;
}

Point2 MapMatcher::WalkableInDisc(const Point2& centre, double radius_m) {
  return WalkableDraw(centre, [&] {
    const double rho = radius_m * std::sqrt(Uniform());
    const double phi = 2 * kPi * Uniform();
    return Point2{centre.east_m + rho * std::sin(phi), centre.north_m + rho * std::cos(phi)};
  });
}

void MapMatcher::Reset(const Point2& start, double sigma_m, double heading_sigma_rad) {
  const size_t n = options_.max_particles;
  particles_.clear();
  particles_.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    Particle p{};
    const Point2 at = WalkableDraw(start, [&] {
      return Point2{start.east_m + sigma_m * Gaussian(), start.north_m + sigma_m * Gaussian()};
    });
    p.x = static_cast<float>(at.east_m);
    p.y = static_cast<float>(at.north_m);
    p.dh = DrawHeadingCorrection(0.0, heading_sigma_rad);
    p.scale = static_cast<float>(std::clamp(1.0 + options_.scale_sigma * Gaussian(),
                                            options_.scale_min, options_.scale_max));
    particles_.push_back(p);
  }
  weights_.assign(n, 1.0 / static_cast<double>(n));
  history_.clear();
  history_head_ = 0;
  history_from_reset_ = true;
  start_suspect_ = false;
  failures_ = 0;
  steps_since_reseed_ = 0;
  Estimate();
}

void MapMatcher::HeadingTurned(double delta_rad) {
  for (Particle& p : particles_) p.dh = static_cast<float>(geo::WrapPi(p.dh - delta_rad));
  mean_dh_rad_ = geo::WrapPi(mean_dh_rad_ - delta_rad);
  // The steps walked again after a death are in the turned frame too.
  for (StepRecord& r : history_) {
    r.heading = static_cast<float>(geo::WrapPi(r.heading + delta_rad));
    r.dh = static_cast<float>(geo::WrapPi(r.dh - delta_rad));
  }
}

bool MapMatcher::NormaliseAndEstimate(double total) {
  for (double& w : weights_) w /= total;
  double sum_sq = 0.0;
  for (const double w : weights_) sum_sq += w * w;
  const double n_eff = 1.0 / sum_sq;
  Estimate();
  return !(n_eff < options_.resample_ratio * static_cast<double>(particles_.size()));
}

bool MapMatcher::ChangeLevel(const WalkableGrid* grid,
                             std::span<const std::span<const Point2>> links) {
  SetGrid(grid);
  if (links.empty() || particles_.empty()) return false;
  const double reach = options_.level_link_reach_m;
  const double sigma = options_.level_link_sigma_m;
  // The weights sum to 1: `total` becomes the cloud's likelihood of having
  // taken one of the links.
  double total = 0.0;
  for (size_t i = 0; i < particles_.size(); ++i) {
    const Point2 at{particles_[i].x, particles_[i].y};
    double d = std::numeric_limits<double>::infinity();
    for (const auto& link : links) d = std::min(d, PointPolygonDistance(at, link));
    const double excess = std::max(0.0, d - reach) / sigma;
    weights_[i] *= std::exp(-0.5 * excess * excess);
    total += weights_[i];
  }
  if (total >= std::exp(-0.5 * 3.0 * 3.0) && std::isfinite(total)) {
    if (!NormaliseAndEstimate(total)) Resample();
    return false;
  }
  // The walk took a link the track is far from: the nearest one to the
  // estimate is where it is now.
  size_t nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < links.size(); ++k) {
    if (const double d = PointPolygonDistance(mean_, links[k]); d < best) {
      best = d;
      nearest = k;
    }
  }
  const Point2 centre = PolygonCentroid(links[nearest]);
  const double r = options_.reseed_radius_m;
  for (Particle& p : particles_) {
    const Point2 at = WalkableInDisc(centre, r);
    p.x = static_cast<float>(at.east_m);
    p.y = static_cast<float>(at.north_m);
  }
  weights_.assign(particles_.size(), 1.0 / static_cast<double>(particles_.size()));
  Estimate();
  return true;
}

void MapMatcher::Step(double length_m, double heading_rad) {
  if (particles_.empty()) return;
  ++steps_;
  const Point2 before = mean_;
  const double dh_before = mean_dh_rad_;
  const double scale_before = mean_scale_;
  if (options_.lookback_steps > 0) {
    StepRecord r;
    r.x = static_cast<float>(before.east_m);
    r.y = static_cast<float>(before.north_m);
    r.dh = static_cast<float>(dh_before);
    r.scale = static_cast<float>(scale_before);
    r.length = static_cast<float>(length_m);
    r.heading = static_cast<float>(heading_rad);
    if (history_.size() < options_.lookback_steps) {
      history_.reserve(options_.lookback_steps);
      history_.push_back(r);
    } else {
      history_[history_head_] = r;
      history_head_ = (history_head_ + 1) % history_.size();
      history_from_reset_ = false;
    }
  }
  if (Propagate(length_m, heading_rad, steps_)) {
    if (++steps_since_reseed_ >= static_cast<int64_t>(options_.lookback_steps)) {
      failures_ = 0;
      start_suspect_ = false;
    }
    return;
  }
  // Every hypothesis hit a wall.
  ++reseeds_;
  Recover(length_m, heading_rad, before, dh_before, scale_before);
}

void MapMatcher::Recover(double length_m, double heading_rad, const Point2& before,
                         double dh_before, double scale_before) {
  const double r = options_.reseed_radius_m;
  const double sigma = geo::DegToRad(options_.reseed_heading_sigma_deg);
  double walked_m = 0.0;
  for (const StepRecord& s : history_) walked_m += s.length;
  // A start found suspect stays so while the filter keeps dying.
  start_suspect_ = history_from_reset_ && (walked_m <= options_.wide_reseed_m || start_suspect_);
  // Away from the start, the heading turns the steps gone back over about
  // their origin: no more than moves their end by the radius.
  const struct {
    double radius_m, sigma_rad;
  } stages[] = {{r, start_suspect_ ? sigma : std::min(sigma, r / std::max(walked_m, r))},
                {r, geo::DegToRad(options_.reseed_wide_heading_sigma_deg)},
                {2 * r, kPi}};
  const size_t n_stages = start_suspect_ ? std::size(stages) : 1;
  const size_t first = static_cast<size_t>(std::min<int64_t>(failures_, n_stages - 1));
  ++failures_;
  steps_since_reseed_ = 0;
  const size_t n = history_.size();
  // The estimates along the walk again: the history's from then on (its
  // origin stays, so that a doubted start is still the start).
  std::vector<StepRecord>& again = history_scratch_;
  again.resize(n);
  for (size_t stage = first; stage < n_stages && n > 0; ++stage) {
    const StepRecord& origin = history_[history_head_];
    Reseed({origin.x, origin.y}, stages[stage].radius_m, origin.dh, stages[stage].sigma_rad,
           start_suspect_ ? origin.scale : scale_before);
    bool alive = true;
    for (size_t k = 0; k < n && alive; ++k) {
      StepRecord& s = again[k];
      s = history_[(history_head_ + k) % n];
      if (k > 0) {
        s.x = static_cast<float>(mean_.east_m);
        s.y = static_cast<float>(mean_.north_m);
        s.dh = static_cast<float>(mean_dh_rad_);
        s.scale = static_cast<float>(mean_scale_);
      }
      alive = Propagate(s.length, s.heading, steps_ - static_cast<int64_t>(n - 1 - k));
    }
    if (alive) {
      for (size_t k = 1; k < n; ++k) history_[(history_head_ + k) % n] = again[k];
      return;
    }
  }
  // Nothing the map allows since then: start again around where the walk
  // was going, rather than freeze or keep walking through walls.
  const Point2 moved{before.east_m + length_m * std::sin(heading_rad + dh_before),
                     before.north_m + length_m * std::cos(heading_rad + dh_before)};
  Reseed(moved, r, dh_before, sigma, scale_before);
}

bool MapMatcher::Propagate(double length_m, double heading_rad, int64_t step) {
  const double walk = options_.heading_walk_deg * kPi / 180.0;
  const double keep =
      options_.scale_reversion_steps > 0 ? 1.0 - 1.0 / options_.scale_reversion_steps : 1.0;
  double total = 0.0;
  const size_t n = particles_.size();
  // The compass's weight, exp(-compass_k d^2) (0: none).
  double compass_k = 0.0;
  if (compass_ && options_.compass_window_steps > 0 && compass_->sigma_rad > 0) {
    compass_k = 0.5 / (compass_->sigma_rad * compass_->sigma_rad * options_.compass_window_steps);
  }
  for (size_t i = 0; i < n; ++i) {
    Particle& p = particles_[i];
    p.dh = static_cast<float>(geo::WrapPi(p.dh + walk * Gaussian()));
    p.scale = static_cast<float>(
        std::clamp(1.0 + (p.scale - 1.0) * keep + options_.scale_walk * Gaussian(),
                   options_.scale_min, options_.scale_max));
    const double h = heading_rad + p.dh;
    const double l = length_m * p.scale;
    const double nx = p.x + l * std::sin(h) + options_.step_noise_m * Gaussian();
    const double ny = p.y + l * std::cos(h) + options_.step_noise_m * Gaussian();
    if (grid_ != nullptr && !grid_->StepClear(p.x, p.y, nx, ny)) {
      weights_[i] *= options_.blocked_weight;
    }
    if (compass_k > 0) {
      const double d = geo::WrapPi(p.dh - compass_->dh_rad);
      weights_[i] *= std::exp(-compass_k * d * d);
    }
    p.x = static_cast<float>(nx);
    p.y = static_cast<float>(ny);
    total += weights_[i];
  }
  if (!(total > 0.0) || !std::isfinite(total)) return false;
  if (!NormaliseAndEstimate(total)) {
    Resample();
  } else if (options_.kld_check_steps > 0 && step % options_.kld_check_steps == 0 &&
             static_cast<double>(KldCount()) < options_.kld_shrink_ratio * static_cast<double>(n)) {
    Resample();
  }
  return true;
}

void MapMatcher::Reseed(const Point2& centre, double radius_m, double heading_centre_rad,
                        double heading_sigma_rad, double scale_centre) {
  const size_t n = options_.max_particles;
  particles_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    Particle& p = particles_[i];
    const Point2 at = WalkableInDisc(centre, radius_m);
    p.x = static_cast<float>(at.east_m);
    p.y = static_cast<float>(at.north_m);
    p.dh = DrawHeadingCorrection(heading_centre_rad, heading_sigma_rad);
    p.scale = static_cast<float>(std::clamp(scale_centre + options_.scale_sigma * Gaussian(),
                                            options_.scale_min, options_.scale_max));
  }
  weights_.assign(n, 1.0 / static_cast<double>(n));
  Estimate();
}

void MapMatcher::Estimate() {
  double sx = 0, sy = 0, ss = 0, sc = 0, sn = 0;
  for (size_t i = 0; i < particles_.size(); ++i) {
    const double w = weights_[i];
    sx += w * particles_[i].x;
    sy += w * particles_[i].y;
    ss += w * particles_[i].scale;
    sn += w * std::sin(particles_[i].dh);
    sc += w * std::cos(particles_[i].dh);
  }
  double vx = 0, vy = 0;
  for (size_t i = 0; i < particles_.size(); ++i) {
    const double dx = particles_[i].x - sx, dy = particles_[i].y - sy;
    vx += weights_[i] * dx * dx;
    vy += weights_[i] * dy * dy;
  }
  mean_ = {sx, sy};
  drms_m_ = std::sqrt(vx + vy);
  mean_scale_ = ss;
  mean_dh_rad_ = std::atan2(sn, sc);
}

// How many particles the current spread needs (KLD sampling, Fox 2003): k
// occupied bins -> (k-1)/(2 eps) * (1 - 2/(9(k-1)) + sqrt(2/(9(k-1))) z)^3.
size_t MapMatcher::KldCount() const {
  std::vector<int64_t> keys;
  keys.reserve(particles_.size());
  const double bin_h = options_.kld_bin_deg * kPi / 180.0;
  for (const Particle& p : particles_) {
    const int64_t bx = static_cast<int64_t>(std::floor(p.x / options_.kld_bin_m));
    const int64_t by = static_cast<int64_t>(std::floor(p.y / options_.kld_bin_m));
    const int64_t bh = static_cast<int64_t>(std::floor((p.dh + kPi) / bin_h));
    keys.push_back((bx & 0xFFFFF) | ((by & 0xFFFFF) << 20) | ((bh & 0xFFFF) << 40));
  }
  std::sort(keys.begin(), keys.end());
  const size_t k = static_cast<size_t>(std::unique(keys.begin(), keys.end()) - keys.begin());
  if (k <= 1) return options_.min_particles;
  const double km1 = static_cast<double>(k - 1);
  const double a = 2.0 / (9.0 * km1);
  const double c = 1.0 - a + std::sqrt(a) * options_.kld_z;
  const double n = km1 / (2.0 * options_.kld_epsilon) * c * c * c;
  return std::clamp(static_cast<size_t>(std::ceil(n)), options_.min_particles,
                    options_.max_particles);
}

void MapMatcher::Resample() {
  ++resamples_;
  const size_t m = KldCount();
  scratch_.clear();
  scratch_.reserve(m);
  // Systematic resampling: one uniform offset, m equally spaced pointers.
  const double step = 1.0 / static_cast<double>(m);
  double u = Uniform() * step;
  double c = weights_[0];
  size_t i = 0;
  for (size_t j = 0; j < m; ++j) {
    while (u > c && i + 1 < particles_.size()) c += weights_[++i];
    scratch_.push_back(particles_[i]);
    u += step;
  }
  particles_.swap(scratch_);
  weights_.assign(m, step);
  Estimate();
}

}  // namespace seamnav::core::map
