#include "core/signal/fir.h"

#include <cmath>
#include <complex>
#include <string>

namespace seamnav::core::signal {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Sinc(double x) { return x == 0.0 ? 1.0 : std::sin(kPi * x) / (kPi * x); }

std::vector<double> LowPassUnchecked(double fs, double fc, int taps, Window window) {
  std::vector<double> h(taps);
  const double m = (taps - 1) / 2.0;
  const double wc = fc / fs;  // normalised cutoff, cycles/sample
  double sum = 0.0;
  for (int n = 0; n < taps; ++n) {
    h[n] = 2.0 * wc * Sinc(2.0 * wc * (n - m)) * WindowValue(window, n, taps);
    sum += h[n];
  }
  for (double& v : h) v /= sum;
  return h;
}

}  // namespace

double WindowValue(Window window, int n, int length) {
  if (length <= 1) return 1.0;
  const double x = 2.0 * kPi * n / (length - 1);
  switch (window) {
    case Window::kRectangular: return 1.0;
    case Window::kHamming: return 0.54 - 0.46 * std::cos(x);
    case Window::kBlackman: return 0.42 - 0.5 * std::cos(x) + 0.08 * std::cos(2.0 * x);
  }
  return 1.0;
}

Status BandPassDesign::Validate() const {
  if (!(sample_rate_hz > 0.0) || !std::isfinite(sample_rate_hz)) {
    return InvalidArgument("sample_rate_hz must be > 0, got " + std::to_string(sample_rate_hz));
  }
  if (!(low_hz > 0.0)) return InvalidArgument("low_hz must be > 0, got " + std::to_string(low_hz));
  if (!(high_hz > low_hz)) {
    return InvalidArgument("high_hz must be > low_hz (" + std::to_string(low_hz) + "), got " +
                           std::to_string(high_hz));
  }
  if (!(high_hz < sample_rate_hz / 2.0)) {
    return InvalidArgument("high_hz must be below Nyquist (" + std::to_string(sample_rate_hz / 2) +
                           " Hz), got " + std::to_string(high_hz));
  }
  if (taps < 3 || taps % 2 == 0 || taps > 4097) {
    return InvalidArgument("taps must be odd and in [3, 4097], got " + std::to_string(taps));
  }
  return Status::Ok();
}

StatusOr<std::vector<double>> DesignLowPass(double sample_rate_hz, double cutoff_hz, int taps,
                                            Window window) {
  if (!(sample_rate_hz > 0.0) || !(cutoff_hz > 0.0) || !(cutoff_hz < sample_rate_hz / 2.0)) {
    return InvalidArgument("cutoff_hz must be in (0, sample_rate_hz/2)");
  }
  if (taps < 1 || taps % 2 == 0 || taps > 4097) {
    return InvalidArgument("taps must be odd and in [1, 4097], got " + std::to_string(taps));
  }
  return LowPassUnchecked(sample_rate_hz, cutoff_hz, taps, window);
}

StatusOr<std::vector<double>> DesignBandPass(const BandPassDesign& d) {
  if (Status s = d.Validate(); !s.ok()) return s;
  std::vector<double> hi = LowPassUnchecked(d.sample_rate_hz, d.high_hz, d.taps, d.window);
  const std::vector<double> lo = LowPassUnchecked(d.sample_rate_hz, d.low_hz, d.taps, d.window);
  for (size_t i = 0; i < hi.size(); ++i) hi[i] -= lo[i];
  // Unit gain at the geometric centre of the band.
  const double centre = std::sqrt(d.low_hz * d.high_hz);
  const double g = MagnitudeResponse(hi, centre, d.sample_rate_hz);
  if (g > 1e-9) {
    for (double& v : hi) v /= g;
  }
  return hi;
}

double MagnitudeResponse(const std::vector<double>& taps, double freq_hz, double sample_rate_hz) {
  std::complex<double> acc = 0.0;
  const double w = 2.0 * kPi * freq_hz / sample_rate_hz;
  for (size_t n = 0; n < taps.size(); ++n) acc += taps[n] * std::polar(1.0, -w * static_cast<double>(n));
  return std::abs(acc);
}

StreamingFir::StreamingFir(std::vector<double> taps)
    : forward_(std::move(taps)), sums_(forward_.size(), 0.0) {}

namespace {

// sums[k] += w[k] * x: one multiply and one add per element, each rounded
// once (-ffp-contract=off), the same in every lane width, so the AVX2 clone
// (chosen at load time where the CPU has it) gives the baseline's bits.
__attribute__((target_clones("avx2", "default"))) void AddScaled(
    double* __restrict sums, const double* __restrict w, size_t count, double x) {
  for (size_t k = 0; k < count; ++k) sums[k] += w[k] * x;
}

}  // namespace

double StreamingFir::Process(double x) {
  const size_t n = forward_.size();
  if (n == 0) return x;
  // The output of sample seen_ + j is at (pos_ + j) % n: two contiguous runs.
  // Its term here is the (n - 1 - j)-th of its window, after the ones of the
  // samples before, so every sum takes its terms oldest first.
  const size_t first = n - pos_;
  double* sums = sums_.data();
  const double* w = forward_.data();
  AddScaled(sums + pos_, w, first, x);
  AddScaled(sums, w + first, pos_, x);
  // This sample's output is complete; its slot starts the output of sample
  // seen_ + n, which the next sample opens.
  const double y = sums[pos_];
  sums[pos_] = 0.0;
  pos_ = pos_ + 1 == n ? 0 : pos_ + 1;
  ++seen_;
  return y;
}

void StreamingFir::Reset() {
  std::fill(sums_.begin(), sums_.end(), 0.0);
  pos_ = 0;
  seen_ = 0;
}

}  // namespace seamnav::core::signal
