// A smartphone GNSS receiver in the campus: which satellites it sees, how
// good its geometry is, how wrong its fixes are, and the NMEA it prints.
//
// Sky. A fixed constellation (GnssOptions::satellites; default 14 GPS
// satellites, static over a walk: they move ~0.5 deg a minute) is tested
// against the GnssSky of the zone the phone is in (campus.h): line-of-sight
// (LOS) if unmasked, else tracked by reflection (NLOS) with the zone's
// nlos_probability; each satellite's NLOS state is a two-state Markov chain
// re-drawn on average every nlos_dwell_s.
// Signal: C/N0 = 30 + 15 sin(elevation) dB-Hz - zone loss (- the zone's or the
// default nlos_loss_db if NLOS) + N(0, cn0_noise_db). Tracked (in view, GSV)
// if >= track_cn0_dbhz, used in the fix (GSA) if >= use_cn0_dbhz.
// Geometry: HDOP/VDOP/PDOP from the used satellites' line-of-sight vectors
// (G = [-u_e -u_n -u_u 1], Q = (G^T G)^-1, HDOP = sqrt(Q_ee + Q_nn)).
// Fix: valid with >= 4 used satellites and HDOP <= max_hdop_for_fix; after an
// outage of >= outage_for_reacquisition_s the first fix comes only after
// reacquisition_s of usable signal (no fix indoors, fixes return a few
// seconds after stepping out).
// Error (ENU, m) = base + multipath, two first-order Gauss-Markov processes
// per axis (unit-variance state, scaled every epoch):
//   base:      sigma_h = uere_m * HDOP / sqrt(2) per horizontal axis,
//              sigma_v = uere_m * VDOP, time constant base_tau_s;
//   multipath: sigma = zone.multipath_sigma_m per horizontal axis (1.5x
//              vertical), time constant the zone's multipath_tau_s or
//              GnssOptions::multipath_tau_s.
// Velocity: truth + white N(0, velocity_noise_mps * (1 + multipath_sigma/2))
// per axis; course only above 0.5 m/s. Reported accuracy_m = uere_m * HDOP
// (what the receiver believes; it does not know its multipath).
//
// NMEA 0183 (talker GP by default): per epoch GGA, RMC, GSA and (optional)
// GSV, with checksums, no CR/LF. No-fix epochs still print them (GGA quality
// 0, RMC status V, GSA fix type 1), as phones do. Latitude/longitude have 5
// decimals of minutes (~2 cm); GGA altitude is above mean sea level with the
// geoid separation geoid_separation_m in its own field.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "client/sim/campus.h"
#include "client/sim/rng.h"
#include "core/geo/wgs84.h"
#include "core/samples.h"
#include "core/status.h"

namespace seamnav::sim {

struct SatelliteSky {
  int prn = 0;
  double elevation_deg = 0.0;
  double azimuth_deg = 0.0;  // clockwise from true north
};

// 14 GPS satellites spread over the sky (elevations 8-80 deg): an open-sky
// HDOP of ~0.7 with all of them.
std::vector<SatelliteSky> DefaultSatellites();

struct GnssOptions {
  bool enabled = true;
  bool emit_fix = true;             // core::GnssFix samples (Android Location style)
  bool emit_nmea = true;            // NMEA sentences
  bool emit_gsv = true;             // GSV among the NMEA (satellites in view)
  bool emit_invalid_fixes = false;  // GnssFix with valid = false on no-fix epochs
  double rate_hz = 1.0;             // epochs at whole multiples of 1/rate UTC seconds
  double latency_s = 0.0;           // device time of the samples after the epoch
  std::string talker = "GP";
  std::vector<SatelliteSky> satellites = DefaultSatellites();
  double uere_m =
      2.0;  // user equivalent range error (1 sigma): a current dual-frequency phone in open sky
  double base_tau_s = 30.0;
  double multipath_tau_s = 15.0;
  double velocity_noise_mps = 0.15;
  double track_cn0_dbhz = 20.0;
  double use_cn0_dbhz = 25.0;
  double cn0_noise_db = 1.5;
  double nlos_loss_db = 10.0;
  double nlos_dwell_s = 5.0;
  double max_hdop_for_fix = 50.0;
  double reacquisition_s = 3.0;
  double outage_for_reacquisition_s = 5.0;
  double geoid_separation_m = 3.0;  // geoid above the ellipsoid near Nanjing (approx.)

  core::Status Validate() const;
};

struct SatelliteState {
  int prn = 0;
  double elevation_deg = 0.0;
  double azimuth_deg = 0.0;
  double cn0_dbhz = 0.0;
  bool los = false;
  bool tracked = false;
  bool used = false;
};

// One receiver epoch.
struct GnssEpoch {
  int64_t t_ns = 0;    // device time of the epoch's samples (measurement + latency)
  double utc_s = 0.0;  // the epoch's UTC time (Unix seconds)
  bool valid = false;
  int satellites_used = 0;
  int satellites_visible = 0;  // tracked
  double hdop = 99.99;
  double vdop = 99.99;
  double pdop = 99.99;
  Eigen::Vector3d error_m = Eigen::Vector3d::Zero();       // reported minus true, ENU
  core::geo::Geodetic position;                            // reported (valid fixes)
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();  // reported, ENU
  std::vector<SatelliteState> satellites;
  core::GnssFix fix;              // the Android-style sample
  std::vector<std::string> nmea;  // GGA, RMC, GSA[, GSV...]
};

class GnssReceiver {
 public:
  // `frame` converts the campus's ENU metres to WGS84. Options must be valid.
  GnssReceiver(const GnssOptions& options, const core::geo::LocalFrame& frame, uint64_t seed);

  // The epoch at utc_s, measured at device time t_meas_ns, for the phone at
  // true_enu_m (up = height above the campus origin) moving at
  // true_velocity_mps, under `sky`. Epochs must come in time order.
  GnssEpoch Update(int64_t t_meas_ns, double utc_s, const Eigen::Vector3d& true_enu_m,
                   const Eigen::Vector3d& true_velocity_mps, const GnssSky& sky);

 private:
  GnssOptions options_;
  core::geo::LocalFrame frame_;
  Rng rng_;
  std::array<GaussMarkov, 3> base_;
  std::array<GaussMarkov, 3> multipath_;
  std::vector<char> nlos_;  // per satellite: tracked by reflection when hidden
  bool first_ = true;
  double last_utc_s_ = 0.0;
  double last_valid_utc_s_ = 0.0;
  std::optional<double> candidate_since_utc_s_;
};

// ---- NMEA 0183 writing ------------------------------------------------------

// "$" + body + "*" + two upper-case hex digits of the XOR checksum.
std::string NmeaWithChecksum(std::string_view body);
// UTC "hhmmss.ss" and "ddmmyy" of a Unix time.
std::string NmeaTime(double utc_s);
std::string NmeaDate(double utc_s);
// "ddmm.mmmmm,N" / "dddmm.mmmmm,E".
std::string NmeaLatitude(double lat_deg);
std::string NmeaLongitude(double lon_deg);

// Civil date of a day count since 1970-01-01 (proleptic Gregorian).
void CivilFromDays(int64_t days, int* year, int* month, int* day);
// Unix seconds of a UTC calendar time.
double UnixTime(int year, int month, int day, int hour, int minute, double second);

}  // namespace seamnav::sim
