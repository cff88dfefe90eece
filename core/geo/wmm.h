// The World Magnetic Model WMM2025: the geomagnetic main field as a degree-12
// spherical-harmonic expansion with linear secular variation, epoch 2025.0,
// valid 2025.0-2030.0.
//
// The model (coefficients and algorithm) is produced by the US National
// Oceanic and Atmospheric Administration's National Centers for Environmental
// Information (NOAA NCEI) and the British Geological Survey (BGS), and is in
// the public domain. Reference: "The US/UK World Magnetic Model for
// 2025-2030: Technical Report", NOAA NCEI and BGS. The coefficients are
// embedded verbatim from the official WMM.COF (WMM-2025, 11/13/2024); the
// report's algorithm is implemented here:
//   1. geodetic WGS84 (lat, lon, height above the ellipsoid) -> geocentric
//      spherical (r, phi', lambda);
//   2. time-adjusted Gauss coefficients g(t) = g + (t - 2025.0) gdot;
//   3. Schmidt semi-normalised associated Legendre functions of sin(phi');
//   4. the field X', Y', Z' in geocentric spherical coordinates;
//   5. rotation by phi' - phi into the geodetic (ellipsoidal) frame;
//   6. H, F, declination D and inclination I.
//
// Accuracy is the model's own: the report's global error budget is of order
// 0.4 deg in declination and 150 nT in F (1 sigma), dominated by the crustal
// and external fields the model omits; the implementation reproduces NOAA's
// published test values to their printed rounding. Valid heights: -1 km to
// 850 km above the ellipsoid.
//
// Pure functions, no allocation, thread-safe. About a microsecond per call.
#pragma once

namespace seamnav::core::geo {

// Validity interval of the embedded model, decimal years (UTC).
inline constexpr double kWmmEpochYear = 2025.0;
inline constexpr double kWmmValidUntilYear = 2030.0;
// Geomagnetic reference radius of the expansion, metres (WMM: 6371.2 km).
inline constexpr double kWmmReferenceRadiusM = 6371200.0;

// The main-field elements at one place and time, in the local geodetic frame
// (north, east, down: the frame a compass and a level phone see).
struct MagneticField {
  double north_uT = 0.0;         // X
  double east_uT = 0.0;          // Y
  double down_uT = 0.0;          // Z (positive down: northern hemisphere > 0)
  double horizontal_uT = 0.0;    // H = hypot(X, Y)
  double total_uT = 0.0;         // F = hypot(H, Z), the total intensity
  double declination_deg = 0.0;  // D = atan2(Y, X): true north to magnetic north, east positive
  double inclination_deg = 0.0;  // I = atan2(Z, H): dip below the horizontal, down positive
  // True when decimal_year was outside [kWmmEpochYear, kWmmValidUntilYear]:
  // the field is then that of the nearest bound (see WorldMagneticModel).
  bool date_clamped = false;
};

// The WMM2025 field at geodetic WGS84 latitude lat_deg (north positive,
// [-90, 90]), longitude lon_deg (east positive, any finite value) and alt_m
// metres above the ellipsoid (not above mean sea level; the geoid differs by
// up to ~100 m, i.e. < 0.05 uT), at decimal_year (e.g. 2025.5 = 2 July 2025).
//
// Dates outside the validity interval are clamped to it and flagged
// (MagneticField::date_clamped) rather than extrapolated: linear secular
// variation drifts by ~0.1 uT and ~0.1 deg per year, so the nearest valid
// date is a bounded error for a mis-set clock, while a decades-long
// extrapolation is not. Non-finite inputs or |lat_deg| > 90 give NaN
// elements. At the geographic poles X, Y and D are the limits approaching the
// pole along the meridian lon_deg (D is ill-defined there by nature).
MagneticField WorldMagneticModel(double lat_deg, double lon_deg, double alt_m, double decimal_year);

// Decimal year of a UTC instant given as seconds since 1970-01-01T00:00:00Z
// without leap seconds (Unix time): the year plus the elapsed fraction of that
// calendar year (365 or 366 days), e.g. 2025-01-01T00:00Z -> 2025.0 and
// 2024-07-02T00:00Z -> 2024.5. NaN for a non-finite input or one beyond
// +-1e13 s (~317,000 years).
double DecimalYearFromUnixTime(double unix_s);

}  // namespace seamnav::core::geo
