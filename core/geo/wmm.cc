#include "core/geo/wmm.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "core/geo/wgs84.h"

namespace seamnav::core::geo {
namespace {

constexpr int kMaxDegree = 12;
// Legendre/coefficient slots for n = 0..kMaxDegree, m = 0..n: index n(n+1)/2 + m.
constexpr int kSlots = (kMaxDegree + 1) * (kMaxDegree + 2) / 2;

constexpr int Slot(int n, int m) { return n * (n + 1) / 2 + m; }

struct GaussCoefficient {
  int n;
  int m;
  double g_nT;
  double h_nT;
  double g_dot_nT_per_yr;
  double h_dot_nT_per_yr;
};

// WMM.COF, WMM-2025, epoch 2025.0, released 11/13/2024 (NOAA NCEI / BGS,
// public domain), row for row: n, m, g, h (nT), g-dot, h-dot (nT/yr).
constexpr GaussCoefficient kWmm2025[] = {
    {1, 0, -29351.8, 0.0, 12.0, 0.0},    {1, 1, -1410.8, 4545.4, 9.7, -21.5},
    {2, 0, -2556.6, 0.0, -11.6, 0.0},    {2, 1, 2951.1, -3133.6, -5.2, -27.7},
    {2, 2, 1649.3, -815.1, -8.0, -12.1}, {3, 0, 1361.0, 0.0, -1.3, 0.0},
    {3, 1, -2404.1, -56.6, -4.2, 4.0},   {3, 2, 1243.8, 237.5, 0.4, -0.3},
    {3, 3, 453.6, -549.5, -15.6, -4.1},  {4, 0, 895.0, 0.0, -1.6, 0.0},
    {4, 1, 799.5, 278.6, -2.4, -1.1},    {4, 2, 55.7, -133.9, -6.0, 4.1},
    {4, 3, -281.1, 212.0, 5.6, 1.6},     {4, 4, 12.1, -375.6, -7.0, -4.4},
    {5, 0, -233.2, 0.0, 0.6, 0.0},       {5, 1, 368.9, 45.4, 1.4, -0.5},
    {5, 2, 187.2, 220.2, 0.0, 2.2},      {5, 3, -138.7, -122.9, 0.6, 0.4},
    {5, 4, -142.0, 43.0, 2.2, 1.7},      {5, 5, 20.9, 106.1, 0.9, 1.9},
    {6, 0, 64.4, 0.0, -0.2, 0.0},        {6, 1, 63.8, -18.4, -0.4, 0.3},
    {6, 2, 76.9, 16.8, 0.9, -1.6},       {6, 3, -115.7, 48.8, 1.2, -0.4},
    {6, 4, -40.9, -59.8, -0.9, 0.9},     {6, 5, 14.9, 10.9, 0.3, 0.7},
    {6, 6, -60.7, 72.7, 0.9, 0.9},       {7, 0, 79.5, 0.0, -0.0, 0.0},
    {7, 1, -77.0, -48.9, -0.1, 0.6},     {7, 2, -8.8, -14.4, -0.1, 0.5},
    {7, 3, 59.3, -1.0, 0.5, -0.8},       {7, 4, 15.8, 23.4, -0.1, 0.0},
    {7, 5, 2.5, -7.4, -0.8, -1.0},       {7, 6, -11.1, -25.1, -0.8, 0.6},
    {7, 7, 14.2, -2.3, 0.8, -0.2},       {8, 0, 23.2, 0.0, -0.1, 0.0},
    {8, 1, 10.8, 7.1, 0.2, -0.2},        {8, 2, -17.5, -12.6, 0.0, 0.5},
    {8, 3, 2.0, 11.4, 0.5, -0.4},        {8, 4, -21.7, -9.7, -0.1, 0.4},
    {8, 5, 16.9, 12.7, 0.3, -0.5},       {8, 6, 15.0, 0.7, 0.2, -0.6},
    {8, 7, -16.8, -5.2, -0.0, 0.3},      {8, 8, 0.9, 3.9, 0.2, 0.2},
    {9, 0, 4.6, 0.0, -0.0, 0.0},         {9, 1, 7.8, -24.8, -0.1, -0.3},
    {9, 2, 3.0, 12.2, 0.1, 0.3},         {9, 3, -0.2, 8.3, 0.3, -0.3},
    {9, 4, -2.5, -3.3, -0.3, 0.3},       {9, 5, -13.1, -5.2, 0.0, 0.2},
    {9, 6, 2.4, 7.2, 0.3, -0.1},         {9, 7, 8.6, -0.6, -0.1, -0.2},
    {9, 8, -8.7, 0.8, 0.1, 0.4},         {9, 9, -12.9, 10.0, -0.1, 0.1},
    {10, 0, -1.3, 0.0, 0.1, 0.0},        {10, 1, -6.4, 3.3, 0.0, 0.0},
    {10, 2, 0.2, 0.0, 0.1, -0.0},        {10, 3, 2.0, 2.4, 0.1, -0.2},
    {10, 4, -1.0, 5.3, -0.0, 0.1},       {10, 5, -0.6, -9.1, -0.3, -0.1},
    {10, 6, -0.9, 0.4, 0.0, 0.1},        {10, 7, 1.5, -4.2, -0.1, 0.0},
    {10, 8, 0.9, -3.8, -0.1, -0.1},      {10, 9, -2.7, 0.9, -0.0, 0.2},
    {10, 10, -3.9, -9.1, -0.0, -0.0},    {11, 0, 2.9, 0.0, 0.0, 0.0},
    {11, 1, -1.5, 0.0, -0.0, -0.0},      {11, 2, -2.5, 2.9, 0.0, 0.1},
    {11, 3, 2.4, -0.6, 0.0, -0.0},       {11, 4, -0.6, 0.2, 0.0, 0.1},
    {11, 5, -0.1, 0.5, -0.1, -0.0},      {11, 6, -0.6, -0.3, 0.0, -0.0},
    {11, 7, -0.1, -1.2, -0.0, 0.1},      {11, 8, 1.1, -1.7, -0.1, -0.0},
    {11, 9, -1.0, -2.9, -0.1, 0.0},      {11, 10, -0.2, -1.8, -0.1, 0.0},
    {11, 11, 2.6, -2.3, -0.1, 0.0},      {12, 0, -2.0, 0.0, 0.0, 0.0},
    {12, 1, -0.2, -1.3, 0.0, -0.0},      {12, 2, 0.3, 0.7, -0.0, 0.0},
    {12, 3, 1.2, 1.0, -0.0, -0.1},       {12, 4, -1.3, -1.4, -0.0, 0.1},
    {12, 5, 0.6, -0.0, -0.0, -0.0},      {12, 6, 0.6, 0.6, 0.1, -0.0},
    {12, 7, 0.5, -0.1, -0.0, -0.0},      {12, 8, -0.1, 0.8, 0.0, 0.0},
    {12, 9, -0.4, 0.1, 0.0, -0.0},       {12, 10, -0.2, -1.0, -0.1, -0.0},
    {12, 11, -1.3, 0.1, -0.0, 0.0},      {12, 12, -0.7, 0.2, -0.1, -0.1},
};

// The table must hold every (n, m) once, in the order of Slot().
constexpr bool TableIsComplete() {
  int k = 0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    for (int m = 0; m <= n; ++m, ++k) {
      if (kWmm2025[k].n != n || kWmm2025[k].m != m) return false;
    }
  }
  return k == static_cast<int>(std::size(kWmm2025));
}
static_assert(TableIsComplete(), "WMM2025 coefficient table is incomplete or out of order");

// std::sqrt is not constexpr in C++20; Newton's iteration is exact to an ulp.
constexpr double ConstexprSqrt(double x) {
  if (!(x > 0.0)) return 0.0;
  double r = x > 1.0 ? x : 1.0;
  for (int i = 0; i < 200; ++i) {
    const double next = 0.5 * (r + x / r);
    if (next >= r) break;  // monotone from above: stop when it no longer falls
    r = next;
  }
  return r;
}

// The recursion below yields Gauss-normalised functions P^{n,m}; the Schmidt
// semi-normalised ones the coefficients refer to are S(n, m) P^{n,m}, with
// S(n, 0) = S(n-1, 0) (2n - 1) / n and
// S(n, m) = S(n, m-1) sqrt((n - m + 1) (m == 1 ? 2 : 1) / (n + m)).
struct Tables {
  std::array<double, kSlots> schmidt{};
  std::array<double, kSlots> k{};  // ((n-1)^2 - m^2) / ((2n-1)(2n-3)), n >= 2
};

constexpr Tables MakeTables() {
  Tables t;
  t.schmidt[0] = 1.0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    t.schmidt[Slot(n, 0)] = t.schmidt[Slot(n - 1, 0)] * (2.0 * n - 1.0) / n;
    for (int m = 1; m <= n; ++m) {
      const double f = (n - m + 1.0) * (m == 1 ? 2.0 : 1.0) / (n + m);
      t.schmidt[Slot(n, m)] = t.schmidt[Slot(n, m - 1)] * ConstexprSqrt(f);
    }
  }
  for (int n = 2; n <= kMaxDegree; ++n) {
    for (int m = 0; m < n; ++m) {
      t.k[Slot(n, m)] = static_cast<double>((n - 1) * (n - 1) - m * m) /
                        static_cast<double>((2 * n - 1) * (2 * n - 3));
    }
  }
  return t;
}

constexpr Tables kTables = MakeTables();

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kNtPerUt = 1000.0;
constexpr double kSecondsPerDay = 86400.0;

MagneticField NaNField() {
  MagneticField f;
  f.north_uT = f.east_uT = f.down_uT = f.horizontal_uT = f.total_uT = kNaN;
  f.declination_deg = f.inclination_deg = kNaN;
  return f;
}

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's
// days_from_civil).
int64_t DaysFromCivil(int64_t y, int month, int day) {
  y -= month <= 2 ? 1 : 0;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t mp = (month + 9) % 12;
  const int64_t doy = (153 * mp + 2) / 5 + day - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

// The calendar year containing day z (days since 1970-01-01).
int64_t YearFromDays(int64_t z) {
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  const int64_t month = mp < 10 ? mp + 3 : mp - 9;
  return yoe + era * 400 + (month <= 2 ? 1 : 0);
}

}  // namespace

MagneticField WorldMagneticModel(double lat_deg, double lon_deg, double alt_m,
                                 double decimal_year) {
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg) || !std::isfinite(alt_m) ||
      !std::isfinite(decimal_year) || std::abs(lat_deg) > 90.0) {
    return NaNField();
  }
  MagneticField out;
  const double year = std::clamp(decimal_year, kWmmEpochYear, kWmmValidUntilYear);
  out.date_clamped = year != decimal_year;
  const double dt_yr = year - kWmmEpochYear;

  // Geodetic -> geocentric spherical. Sines and cosines of the geocentric
  // latitude come straight from the meridian-plane coordinates, and those of
  // phi' - phi from the difference formulas, so no inverse trig is needed.
  const double lat = DegToRad(lat_deg);
  const double sin_lat = std::sin(lat);
  const double cos_lat = std::cos(lat);
  const double rc_m = kWgs84A / std::sqrt(1.0 - kWgs84E2 * sin_lat * sin_lat);
  const double p_m = (rc_m + alt_m) * cos_lat;
  const double z_m = (rc_m * (1.0 - kWgs84E2) + alt_m) * sin_lat;
  const double r_m = std::hypot(p_m, z_m);
  const double t = z_m / r_m;  // sin(phi')
  // cos(phi') >= 0; it is never exactly 0 for a double latitude (cos of the
  // double nearest pi/2 is 6e-17), but guard the division in Y' anyway.
  const double u = std::max(p_m / r_m, std::numeric_limits<double>::min());

  // Gauss-normalised P^{n,m}(t) and dP^{n,m}/dtheta (theta = colatitude), in
  // the recursion of the WMM report's reference software.
  std::array<double, kSlots> p{};
  std::array<double, kSlots> dp{};
  p[0] = 1.0;
  dp[0] = 0.0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    for (int m = 0; m <= n; ++m) {
      const int i = Slot(n, m);
      if (m == n) {
        const int j = Slot(n - 1, m - 1);
        p[i] = u * p[j];
        dp[i] = u * dp[j] + t * p[j];
      } else if (n == 1) {  // (1, 0)
        p[i] = t * p[0];
        dp[i] = t * dp[0] - u * p[0];
      } else {
        const int j = Slot(n - 1, m);
        const double k = kTables.k[i];
        const double p2 = m <= n - 2 ? p[Slot(n - 2, m)] : 0.0;
        const double dp2 = m <= n - 2 ? dp[Slot(n - 2, m)] : 0.0;
        p[i] = t * p[j] - k * p2;
        dp[i] = t * dp[j] - u * p[j] - k * dp2;
      }
    }
  }

  // cos(m lambda), sin(m lambda) by the angle-addition recurrence.
  const double lon = DegToRad(lon_deg);
  std::array<double, kMaxDegree + 1> cos_ml{};
  std::array<double, kMaxDegree + 1> sin_ml{};
  cos_ml[0] = 1.0;
  sin_ml[0] = 0.0;
  cos_ml[1] = std::cos(lon);
  sin_ml[1] = std::sin(lon);
  for (int m = 2; m <= kMaxDegree; ++m) {
    cos_ml[m] = cos_ml[m - 1] * cos_ml[1] - sin_ml[m - 1] * sin_ml[1];
    sin_ml[m] = sin_ml[m - 1] * cos_ml[1] + cos_ml[m - 1] * sin_ml[1];
  }

  // X' = -sum (a/r)^(n+2) sum (g cos + h sin) dP/dphi' (= +... dP/dtheta),
  // Y' = 1/cos(phi') sum (a/r)^(n+2) sum m (g sin - h cos) P,
  // Z' = -sum (n+1) (a/r)^(n+2) sum (g cos + h sin) P, in nT.
  const double ratio = kWmmReferenceRadiusM / r_m;
  double ratio_pow = ratio * ratio;
  double x_nT = 0.0;
  double y_nT = 0.0;
  double z_nT = 0.0;
  int row = 0;
  for (int n = 1; n <= kMaxDegree; ++n) {
    ratio_pow *= ratio;  // (a/r)^(n+2)
    double xn = 0.0;
    double yn = 0.0;
    double zn = 0.0;
    for (int m = 0; m <= n; ++m, ++row) {
      const GaussCoefficient& c = kWmm2025[row];
      const int i = Slot(n, m);
      const double s = kTables.schmidt[i];
      const double g = (c.g_nT + dt_yr * c.g_dot_nT_per_yr) * s;
      const double h = (c.h_nT + dt_yr * c.h_dot_nT_per_yr) * s;
      const double gc_hs = g * cos_ml[m] + h * sin_ml[m];
      xn += gc_hs * dp[i];
      yn += m * (g * sin_ml[m] - h * cos_ml[m]) * p[i];
      zn += gc_hs * p[i];
    }
    x_nT += ratio_pow * xn;
    y_nT += ratio_pow * yn;
    z_nT -= (n + 1) * ratio_pow * zn;
  }
  y_nT /= u;

  // Rotate by psi = phi' - phi from the geocentric to the geodetic frame.
  const double sin_psi = t * cos_lat - u * sin_lat;
  const double cos_psi = u * cos_lat + t * sin_lat;
  const double north_nT = x_nT * cos_psi - z_nT * sin_psi;
  const double down_nT = x_nT * sin_psi + z_nT * cos_psi;

  out.north_uT = north_nT / kNtPerUt;
  out.east_uT = y_nT / kNtPerUt;
  out.down_uT = down_nT / kNtPerUt;
  out.horizontal_uT = std::hypot(out.north_uT, out.east_uT);
  out.total_uT = std::hypot(out.horizontal_uT, out.down_uT);
  out.declination_deg = RadToDeg(std::atan2(out.east_uT, out.north_uT));
  out.inclination_deg = RadToDeg(std::atan2(out.down_uT, out.horizontal_uT));
  return out;
}

double DecimalYearFromUnixTime(double unix_s) {
  constexpr double kMaxAbsUnixS = 1e13;
  if (!std::isfinite(unix_s) || std::abs(unix_s) > kMaxAbsUnixS) return kNaN;
  const auto day = static_cast<int64_t>(std::floor(unix_s / kSecondsPerDay));
  const int64_t year = YearFromDays(day);
  const double start_s = static_cast<double>(DaysFromCivil(year, 1, 1)) * kSecondsPerDay;
  const double end_s = static_cast<double>(DaysFromCivil(year + 1, 1, 1)) * kSecondsPerDay;
  return static_cast<double>(year) + (unix_s - start_s) / (end_s - start_s);
}

}  // namespace seamnav::core::geo
