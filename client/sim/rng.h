// Deterministic random numbers for the simulator.
//
// The engine is std::mt19937_64, whose output sequence the C++ standard fixes
// exactly. The standard's distributions (std::normal_distribution, ...) are
// NOT fixed: libstdc++, libc++ and MSVC produce different numbers from the
// same engine. So every transform here is our own: uniforms take the top 53
// bits of one engine draw, normals use the Box-Muller transform. A simulation
// is therefore the same on every standard library; bit-for-bit identity
// across platforms additionally needs the same libm (log, sqrt, sin, cos), as
// usual for floating point.
//
// Streams. One seed drives a whole simulation; each consumer (walker, phone
// errors, one per sensor's noise, GNSS, ...) derives its own engine with
// DeriveSeed(seed, stream), so switching one sensor off or changing its rate
// does not change the numbers any other sensor or the walk draws.
//
// Thread safety: a value type; one instance per consumer.
#pragma once

#include <cstdint>
#include <random>

namespace seamnav::sim {

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
uint64_t SplitMix64(uint64_t x);

// A seed for sub-stream `stream` of `seed`; distinct streams give unrelated
// engines.
uint64_t DeriveSeed(uint64_t seed, uint64_t stream);

class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}

  // Raw 64-bit draw.
  uint64_t Next() { return engine_(); }
  // Uniform in [0, 1), 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (mean 0, variance 1), Box-Muller; the second value of
  // each pair is kept for the next call.
  double Normal();
  // Normal with the given standard deviation.
  double Normal(double stddev) { return stddev * Normal(); }
  // Normal clipped to [-limit, limit] standard deviations.
  double ClippedNormal(double limit);
  // True with probability p.
  bool Bernoulli(double p) { return Uniform() < p; }
  // -1 or +1 with equal probability.
  double Sign() { return (Next() >> 63) != 0 ? 1.0 : -1.0; }

 private:
  std::mt19937_64 engine_;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

// First-order Gauss-Markov process of unit stationary variance, advanced by
// arbitrary time steps: x <- phi x + sqrt(1 - phi^2) w, phi = exp(-dt / tau).
// Scale by the wanted standard deviation. Starts from a stationary draw.
class GaussMarkov {
 public:
  GaussMarkov() = default;
  GaussMarkov(double tau_s, Rng& rng) : tau_s_(tau_s), x_(rng.Normal()) {}
  double Step(double dt_s, Rng& rng) { return Step(dt_s, tau_s_, rng); }
  // With another time constant for this step (the process moved into a
  // region where the error wanders faster or slower).
  double Step(double dt_s, double tau_s, Rng& rng);
  double value() const { return x_; }

 private:
  double tau_s_ = 1.0;
  double x_ = 0.0;
};

}  // namespace seamnav::sim
