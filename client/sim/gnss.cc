#include "client/sim/gnss.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Cholesky>

#include "core/geo/wgs84.h"

namespace seamnav::sim {
namespace {

constexpr double kDeg = core::geo::kPi / 180.0;
constexpr double kKnotsPerMps = 3600.0 / 1852.0;

// Azimuth az_deg lies in the sector from -> to (clockwise, wrapping).
bool InSector(double az_deg, const SkySector& s) {
  const double az = core::geo::Wrap360(az_deg);
  const double from = core::geo::Wrap360(s.from_deg);
  const double to = core::geo::Wrap360(s.to_deg);
  return from <= to ? (az >= from && az <= to) : (az >= from || az <= to);
}

bool LineOfSight(const SatelliteSky& sat, const GnssSky& sky) {
  if (sat.elevation_deg < sky.min_elevation_deg || sat.elevation_deg > sky.max_elevation_deg) {
    return false;
  }
  for (const SkySector& s : sky.blocked) {
    if (sat.elevation_deg < s.max_elevation_deg && InSector(sat.azimuth_deg, s)) return false;
  }
  return true;
}

// DOPs of the used satellites; false when the geometry is singular.
bool Dops(const std::vector<SatelliteState>& sats, double* hdop, double* vdop, double* pdop) {
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  int n = 0;
  for (const SatelliteState& s : sats) {
    if (!s.used) continue;
    const double el = s.elevation_deg * kDeg, az = s.azimuth_deg * kDeg;
    const Eigen::Vector4d g(-std::cos(el) * std::sin(az), -std::cos(el) * std::cos(az),
                            -std::sin(el), 1.0);
    normal += g * g.transpose();
    ++n;
  }
  if (n < 4) return false;
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Matrix4d q = ldlt.solve(Eigen::Matrix4d::Identity());
  if (!q.allFinite() || q(0, 0) <= 0.0 || q(1, 1) <= 0.0 || q(2, 2) <= 0.0) return false;
  *hdop = std::sqrt(q(0, 0) + q(1, 1));
  *vdop = std::sqrt(q(2, 2));
  *pdop = std::sqrt(q(0, 0) + q(1, 1) + q(2, 2));
  return std::isfinite(*hdop) && *hdop < 1e3;
}

std::string Fixed(double v, int decimals) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

std::string TwoDigits(int v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%02d", v);
  return buf;
}

std::string ThreeDigits(int v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%03d", v);
  return buf;
}

}  // namespace

std::vector<SatelliteSky> DefaultSatellites() {
  return {{2, 72.0, 40.0},   {5, 55.0, 300.0},  {7, 30.0, 200.0},  {8, 18.0, 95.0},
          {10, 62.0, 160.0}, {13, 40.0, 250.0}, {15, 12.0, 320.0}, {16, 25.0, 20.0},
          {18, 48.0, 110.0}, {20, 8.0, 175.0},  {23, 35.0, 350.0}, {26, 15.0, 230.0},
          {27, 22.0, 140.0}, {29, 80.0, 270.0}};
}

core::Status GnssOptions::Validate() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(rate_hz, 0.1, 20.0)) return core::InvalidArgument("gnss.rate_hz must be in [0.1, 20]");
  if (!in(latency_s, 0.0, 2.0)) return core::InvalidArgument("gnss.latency_s must be in [0, 2]");
  if (talker.size() != 2) return core::InvalidArgument("gnss.talker must be two characters");
  if (satellites.empty() || satellites.size() > 64) {
    return core::InvalidArgument("gnss.satellites must hold 1-64 satellites");
  }
  for (const SatelliteSky& s : satellites) {
    if (s.prn < 1 || s.prn > 999 || !in(s.elevation_deg, -90.0, 90.0) ||
        !in(s.azimuth_deg, 0.0, 360.0)) {
      return core::InvalidArgument(
          "gnss.satellites: PRN 1-999, elevation [-90, 90], azimuth [0, 360]");
    }
  }
  if (!in(uere_m, 0.0, 100.0) || !in(base_tau_s, 0.1, 1e5) || !in(multipath_tau_s, 0.1, 1e5) ||
      !in(velocity_noise_mps, 0.0, 10.0)) {
    return core::InvalidArgument("gnss error model parameters out of range");
  }
  if (!in(track_cn0_dbhz, 0.0, 60.0) || !in(use_cn0_dbhz, track_cn0_dbhz, 60.0) ||
      !in(cn0_noise_db, 0.0, 10.0) || !in(nlos_loss_db, 0.0, 60.0) || !in(nlos_dwell_s, 0.1, 1e4)) {
    return core::InvalidArgument("gnss signal model parameters out of range");
  }
  if (!in(max_hdop_for_fix, 1.0, 1e3) || !in(reacquisition_s, 0.0, 600.0) ||
      !in(outage_for_reacquisition_s, 0.0, 1e4) || !in(geoid_separation_m, -120.0, 120.0)) {
    return core::InvalidArgument("gnss fix model parameters out of range");
  }
  return core::Status::Ok();
}

GnssReceiver::GnssReceiver(const GnssOptions& options, const core::geo::LocalFrame& frame,
                           uint64_t seed)
    : options_(options), frame_(frame), rng_(seed), nlos_(options.satellites.size(), 0) {
  for (auto& p : base_) p = GaussMarkov(options.base_tau_s, rng_);
  for (auto& p : multipath_) p = GaussMarkov(options.multipath_tau_s, rng_);
}

GnssEpoch GnssReceiver::Update(int64_t t_meas_ns, double utc_s, const Eigen::Vector3d& true_enu_m,
                               const Eigen::Vector3d& true_velocity_mps, const GnssSky& sky) {
  GnssEpoch e;
  e.t_ns = t_meas_ns + std::llround(options_.latency_s * 1e9);
  e.utc_s = utc_s;
  const double dt = first_ ? 0.0 : std::max(0.0, utc_s - last_utc_s_);
  if (first_) last_valid_utc_s_ = utc_s;  // the receiver is tracking at the start
  first_ = false;
  last_utc_s_ = utc_s;

  // Satellites.
  const double redraw = 1.0 - std::exp(-dt / options_.nlos_dwell_s);
  for (size_t i = 0; i < options_.satellites.size(); ++i) {
    const SatelliteSky& sat = options_.satellites[i];
    if (dt == 0.0 || rng_.Bernoulli(redraw)) nlos_[i] = rng_.Bernoulli(sky.nlos_probability);
    SatelliteState s;
    s.prn = sat.prn;
    s.elevation_deg = sat.elevation_deg;
    s.azimuth_deg = sat.azimuth_deg;
    s.los = LineOfSight(sat, sky);
    const double noise = rng_.Normal(options_.cn0_noise_db);
    if (sat.elevation_deg <= 0.0 || (!s.los && !nlos_[i])) {
      s.cn0_dbhz = 0.0;
    } else {
      s.cn0_dbhz = 30.0 + 15.0 * std::sin(sat.elevation_deg * kDeg) - sky.cn0_loss_db -
                   (s.los ? 0.0 : sky.nlos_loss_db.value_or(options_.nlos_loss_db)) + noise;
    }
    s.tracked = s.cn0_dbhz >= options_.track_cn0_dbhz;
    s.used = s.tracked && s.cn0_dbhz >= options_.use_cn0_dbhz &&
             sat.elevation_deg >= sky.min_elevation_deg;
    if (s.tracked) ++e.satellites_visible;
    if (s.used) ++e.satellites_used;
    e.satellites.push_back(s);
  }
  double hdop = 99.99, vdop = 99.99, pdop = 99.99;
  const bool geometry = Dops(e.satellites, &hdop, &vdop, &pdop);
  const bool candidate = geometry && e.satellites_used >= 4 && hdop <= options_.max_hdop_for_fix;
  if (candidate) {
    if (!candidate_since_utc_s_) candidate_since_utc_s_ = utc_s;
    const double outage = *candidate_since_utc_s_ - last_valid_utc_s_;
    const double needed =
        outage >= options_.outage_for_reacquisition_s ? options_.reacquisition_s : 0.0;
    e.valid = utc_s - *candidate_since_utc_s_ >= needed - 1e-9;
  } else {
    candidate_since_utc_s_.reset();
    e.valid = false;
  }
  if (e.valid) last_valid_utc_s_ = utc_s;
  if (geometry) {
    e.hdop = hdop;
    e.vdop = vdop;
    e.pdop = pdop;
  }

  // Errors evolve whether or not there is a fix.
  const double mp = sky.multipath_sigma_m;
  const double h_sigma = std::min(30.0, options_.uere_m * std::min(hdop, 20.0) / std::sqrt(2.0));
  const double v_sigma = std::min(45.0, options_.uere_m * std::min(vdop, 20.0));
  for (int c = 0; c < 3; ++c) {
    base_[c].Step(dt, rng_);
    multipath_[c].Step(dt, sky.multipath_tau_s.value_or(options_.multipath_tau_s), rng_);
    const double bs = c < 2 ? h_sigma : v_sigma;
    const double ms = c < 2 ? mp : 1.5 * mp;
    e.error_m[c] = bs * base_[c].value() + ms * multipath_[c].value();
  }
  const double v_noise = options_.velocity_noise_mps * (1.0 + 0.5 * mp);
  e.velocity_mps = true_velocity_mps + Eigen::Vector3d(rng_.Normal(v_noise), rng_.Normal(v_noise),
                                                       rng_.Normal(v_noise));
  const Eigen::Vector3d reported = true_enu_m + e.error_m;
  e.position = frame_.ToGeodetic({reported.x(), reported.y(), reported.z()});

  // Android-style fix.
  core::GnssFix& f = e.fix;
  f.t_ns = e.t_ns;
  f.valid = e.valid;
  f.utc_s = utc_s;
  f.satellites_used = e.satellites_used;
  f.satellites_visible = e.satellites_visible;
  const double speed = e.velocity_mps.head<2>().norm();
  if (e.valid) {
    f.lat_deg = e.position.lat_deg;
    f.lon_deg = e.position.lon_deg;
    f.alt_m = e.position.alt_m;
    f.hdop = e.hdop;
    f.accuracy_m = options_.uere_m * e.hdop;
    f.speed_mps = speed;
    if (speed >= 0.5) f.course_deg = BearingDeg(e.velocity_mps.head<2>());
  }

  // NMEA.
  const std::string& tk = options_.talker;
  const std::string time = NmeaTime(utc_s);
  if (e.valid) {
    const double alt_msl = e.position.alt_m - options_.geoid_separation_m;
    e.nmea.push_back(NmeaWithChecksum(tk + "GGA," + time + "," + NmeaLatitude(e.position.lat_deg) +
                                      "," + NmeaLongitude(e.position.lon_deg) + ",1," +
                                      TwoDigits(e.satellites_used) + "," + Fixed(e.hdop, 2) + "," +
                                      Fixed(alt_msl, 1) + ",M," +
                                      Fixed(options_.geoid_separation_m, 1) + ",M,,"));
    const std::string course = speed >= 0.5 ? Fixed(*f.course_deg, 1) : "";
    e.nmea.push_back(
        NmeaWithChecksum(tk + "RMC," + time + ",A," + NmeaLatitude(e.position.lat_deg) + "," +
                         NmeaLongitude(e.position.lon_deg) + "," + Fixed(speed * kKnotsPerMps, 3) +
                         "," + course + "," + NmeaDate(utc_s) + ",,,A"));
  } else {
    e.nmea.push_back(NmeaWithChecksum(tk + "GGA," + time + ",,,,,0," +
                                      TwoDigits(e.satellites_used) + ",,,,,,,"));
    e.nmea.push_back(NmeaWithChecksum(tk + "RMC," + time + ",V,,,,,,," + NmeaDate(utc_s) + ",,,N"));
  }
  std::string gsa = tk + "GSA,A," + (e.valid ? "3" : "1");
  int slots = 0;
  if (e.valid) {
    for (const SatelliteState& s : e.satellites) {
      if (!s.used || slots == 12) continue;
      gsa += "," + TwoDigits(s.prn);
      ++slots;
    }
  }
  for (; slots < 12; ++slots) gsa += ",";
  if (e.valid) {
    gsa += "," + Fixed(e.pdop, 2) + "," + Fixed(e.hdop, 2) + "," + Fixed(e.vdop, 2);
  } else {
    gsa += ",,,";
  }
  e.nmea.push_back(NmeaWithChecksum(gsa));
  if (options_.emit_gsv) {
    std::vector<const SatelliteState*> in_view;
    for (const SatelliteState& s : e.satellites) {
      if (s.tracked) in_view.push_back(&s);
    }
    const int total = std::max<int>(1, (static_cast<int>(in_view.size()) + 3) / 4);
    for (int k = 0; k < total; ++k) {
      std::string gsv = tk + "GSV," + std::to_string(total) + "," + std::to_string(k + 1) + "," +
                        TwoDigits(static_cast<int>(in_view.size()));
      for (size_t i = 4 * k; i < in_view.size() && i < 4u * (k + 1); ++i) {
        const SatelliteState& s = *in_view[i];
        gsv += "," + TwoDigits(s.prn) + "," +
               TwoDigits(static_cast<int>(std::lround(s.elevation_deg))) + "," +
               ThreeDigits(static_cast<int>(std::lround(s.azimuth_deg)) % 360) + "," +
               TwoDigits(static_cast<int>(std::lround(std::clamp(s.cn0_dbhz, 0.0, 99.0))));
      }
      e.nmea.push_back(NmeaWithChecksum(gsv));
    }
  }
  return e;
}

std::string NmeaWithChecksum(std::string_view body) {
  uint8_t cs = 0;
  for (const char c : body) cs ^= static_cast<uint8_t>(c);
  char hex[4];
  std::snprintf(hex, sizeof(hex), "%02X", cs);
  std::string out;
  out.reserve(body.size() + 4);
  out += '$';
  out += body;
  out += '*';
  out += hex;
  return out;
}

std::string NmeaTime(double utc_s) {
  const int64_t cs = std::llround(utc_s * 100.0);
  int64_t day_cs = cs % (86400LL * 100);
  if (day_cs < 0) day_cs += 86400LL * 100;
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%02d%02d%02d.%02d", static_cast<int>(day_cs / 360000),
                static_cast<int>(day_cs / 6000 % 60), static_cast<int>(day_cs / 100 % 60),
                static_cast<int>(day_cs % 100));
  return buf;
}

std::string NmeaDate(double utc_s) {
  const int64_t days =
      static_cast<int64_t>(std::floor(std::round(utc_s * 100.0) / 100.0 / 86400.0));
  int y, m, d;
  CivilFromDays(days, &y, &m, &d);
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%02d%02d%02d", d, m, y % 100);
  return buf;
}

namespace {
std::string Angle(double deg, int degree_digits, char pos, char neg) {
  const int64_t units = std::llround(std::abs(deg) * 60.0 * 1e5);  // 1e-5 minute
  const int64_t whole = units / (60LL * 100000);
  const int64_t rem = units % (60LL * 100000);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%0*lld%02lld.%05lld,%c", degree_digits,
                static_cast<long long>(whole), static_cast<long long>(rem / 100000),
                static_cast<long long>(rem % 100000), deg < 0.0 ? neg : pos);
  return buf;
}
}  // namespace

std::string NmeaLatitude(double lat_deg) { return Angle(lat_deg, 2, 'N', 'S'); }
std::string NmeaLongitude(double lon_deg) { return Angle(lon_deg, 3, 'E', 'W'); }

void CivilFromDays(int64_t z, int* year, int* month, int* day) {
  // H. Hinnant's days_from_civil inverse.
  z += 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const int64_t y = yoe + era * 400;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  const int64_t d = doy - (153 * mp + 2) / 5 + 1;
  const int64_t m = mp < 10 ? mp + 3 : mp - 9;
  *year = static_cast<int>(y + (m <= 2 ? 1 : 0));
  *month = static_cast<int>(m);
  *day = static_cast<int>(d);
}

double UnixTime(int year, int month, int day, int hour, int minute, double second) {
  const int64_t y = year - (month <= 2 ? 1 : 0);
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t mp = (month + 9) % 12;
  const int64_t doy = (153 * mp + 2) / 5 + day - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  const int64_t days = era * 146097 + doe - 719468;
  return static_cast<double>(days) * 86400.0 + hour * 3600.0 + minute * 60.0 + second;
}

}  // namespace seamnav::sim
