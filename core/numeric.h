// Small helpers every module needs, in one place: seconds to nanoseconds,
// numbers in messages, printf into a std::string. Header-only, standard
// library only (core/ stays Eigen + std).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace seamnav::core {

// Seconds to nanoseconds, rounded to the nearest (no range check: options
// are validated before they reach here).
inline int64_t SecondsToNs(double s) { return static_cast<int64_t>(std::llround(s * 1e9)); }

// printf into a std::string, whatever its length.
template <typename... Args>
std::string StrFormat(const char* format, Args... args) {
  const int n = std::snprintf(nullptr, 0, format, args...);
  std::string out(n > 0 ? static_cast<size_t>(n) : 0, '\0');
  std::snprintf(out.data(), out.size() + 1, format, args...);
  return out;
}

// A number in an error message: `significant` digits (%g), "NaN", "inf" or
// "-inf" spelt out.
inline std::string FormatNumber(double v, int significant = 6) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return StrFormat("%.*g", significant, v);
}

}  // namespace seamnav::core
