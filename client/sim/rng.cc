#include "client/sim/rng.h"
#include "core/geo/wgs84.h"

#include <cmath>

namespace seamnav::sim {

uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
  return SplitMix64(SplitMix64(seed) ^ SplitMix64(stream * 0xD1B54A32D192ED03ULL + 1));
}

double Rng::Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  // u1 in (0, 1] so the logarithm is finite.
  const double u1 = 1.0 - Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * core::geo::kPi * u2;
  spare_ = r * std::sin(a);
  have_spare_ = true;
  return r * std::cos(a);
}

double Rng::ClippedNormal(double limit) {
  const double x = Normal();
  return x > limit ? limit : (x < -limit ? -limit : x);
}

double GaussMarkov::Step(double dt_s, double tau_s, Rng& rng) {
  if (dt_s <= 0.0) return x_;
  const double phi = std::exp(-dt_s / tau_s);
  x_ = phi * x_ + std::sqrt(1.0 - phi * phi) * rng.Normal();
  return x_;
}

}  // namespace seamnav::sim
