// Tilt-compensated magnetic heading (Zeng et al. 2018, section IV.B.1: the
// measurement of the heading Kalman filter is the calibrated magnetic heading
// corrected for declination).
//
// Frames: body = Android sensor frame (x right, y up the screen, z out of the
// screen). up_body is the gravity reaction direction in the body frame (an
// accelerometer at rest reads +g along it; pdr::GravityEstimator::up_unit()).
// field_uT is the CALIBRATED field in the body frame (MagCalibration::Correct).
//
// Geometry: with U = up, the horizontal east and north directions in the
// body frame are E = normalize(H x U) and N = U x E (H the field). The
// heading of a body axis a is atan2(a.E, a.N): clockwise from magnetic north
// about the vertical. Reported is the heading of the phone's top edge (+y);
// when the top edge is steeper than max_top_edge_elevation_deg (phone held
// upright), its horizontal projection is too short to be stable and the
// heading of U x x (the horizontal direction perpendicular to the screen's x
// axis; it equals the top edge's heading whenever x is horizontal, e.g. for
// any pitch without roll, and for an upright phone it is where the screen's
// back faces) is used instead; used_upright_axis says so.
//
// True heading = magnetic heading + declination (declination east positive,
// WMM convention D = atan2(east, north)), wrapped to [0, 2 pi).
//
// Quality: indoors, steel and currents distort the field. magnitude_ok is
// false when | |H| - expected | > magnitude_tolerance * expected, and dip_ok
// when |dip - expected dip| > dip_tolerance_deg (dip = inclination below the
// horizontal, down positive). A check whose expectation is not given passes.
// valid says only that the geometry allows a heading (finite inputs, a
// horizontal field of at least min_horizontal_uT, a defined heading axis).
#pragma once

#include <optional>

#include <Eigen/Core>

#include "core/status.h"

namespace seamnav::core::calib {

// What the local field should be.
struct MagneticReference {
  double declination_deg = 0.0;    // D: true north -> magnetic north, east positive
  std::optional<double> field_uT;  // expected |H| (WMM F, or MagCalibration::field_uT)
  std::optional<double> dip_deg;   // expected inclination I, down positive (WMM)

  // A fixed declination and nothing else.
  static MagneticReference FixedDeclination(double declination_deg);
  // The World Magnetic Model (WMM2025) at a geodetic position and decimal year
  // (see geo/wmm.h for validity): declination, total intensity and dip.
  static MagneticReference FromWmm(double lat_deg, double lon_deg, double alt_m,
                                   double decimal_year);
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(declination_deg, field_uT, dip_deg);
  }
};

struct MagHeadingOptions {
  double magnitude_tolerance = 0.15;  // fraction of the expected magnitude
  double dip_tolerance_deg = 8.0;
  double min_horizontal_uT = 1.0;
  double max_top_edge_elevation_deg = 70.0;
  Status Validate() const;
  template <class Ar>
  void VisitState(Ar& ar) {
    ar(magnitude_tolerance, dip_tolerance_deg, min_horizontal_uT, max_top_edge_elevation_deg);
  }
};

// The phone axis whose heading ComputeMagHeading reports, in the phone's
// frame, for the unit up vector up: the top edge (+y), or U x x when the top
// edge is steeper than options.max_top_edge_elevation_deg (*upright = true).
Eigen::Vector3d HeadingAxis(const Eigen::Vector3d& up, const MagHeadingOptions& options,
                            bool* upright = nullptr);

struct MagHeading {
  double heading_rad = 0.0;  // true heading of the top edge, clockwise from true north, [0, 2 pi)
  double magnetic_heading_rad = 0.0;  // the same from magnetic north
  bool valid = false;
  bool magnitude_ok = false;
  bool dip_ok = false;
  bool used_upright_axis = false;
  double magnitude_uT = 0.0;  // |H|
  double dip_deg = 0.0;       // measured inclination, down positive
  // A heading worth feeding to a filter: valid and both quality checks pass.
  bool trusted() const { return valid && magnitude_ok && dip_ok; }
};

// Heading from one calibrated field sample and the gravity direction.
// Options are assumed validated (MagHeadingOptions::Validate()).
MagHeading ComputeMagHeading(const Eigen::Vector3d& up_body, const Eigen::Vector3d& field_uT,
                             const MagneticReference& reference,
                             const MagHeadingOptions& options = {});

}  // namespace seamnav::core::calib
