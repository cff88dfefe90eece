#include "client/sim/gnss.h"

#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/sim/campus.h"
#include "core/geo/wgs84.h"
#include "core/nmea/nmea.h"

namespace seamnav::sim {
namespace {

const core::geo::Geodetic kOrigin{32.0263, 118.7847, 10.0};

TEST(SimNmea, ChecksumAgreesWithTheDecoder) {
  const std::string body = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
  const std::string s = NmeaWithChecksum(body);
  EXPECT_EQ(s, "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47");
  char hex[3];
  std::snprintf(hex, sizeof(hex), "%02X", core::nmea::NmeaChecksum(body));
  EXPECT_EQ(s.substr(s.size() - 2), hex);
}

TEST(SimNmea, TimeDateAndAngles) {
  const double t = UnixTime(2025, 6, 16, 6, 0, 1.25);
  EXPECT_DOUBLE_EQ(t, 1750053601.25);
  EXPECT_EQ(NmeaTime(t), "060001.25");
  EXPECT_EQ(NmeaDate(t), "160625");
  EXPECT_EQ(NmeaDate(UnixTime(2024, 2, 29, 23, 59, 59.0)), "290224");
  EXPECT_EQ(NmeaTime(UnixTime(2024, 2, 29, 23, 59, 59.999)), "000000.00");  // rounds up
  int y, m, d;
  CivilFromDays(0, &y, &m, &d);
  EXPECT_EQ(y * 10000 + m * 100 + d, 19700101);
  for (int64_t days = -1000; days < 30000; days += 37) {
    CivilFromDays(days, &y, &m, &d);
    EXPECT_DOUBLE_EQ(UnixTime(y, m, d, 0, 0, 0.0), static_cast<double>(days) * 86400.0);
  }
  EXPECT_EQ(NmeaLatitude(32.0263), "3201.57800,N");
  EXPECT_EQ(NmeaLongitude(118.7847), "11847.08200,E");
  EXPECT_EQ(NmeaLatitude(-0.5), "0030.00000,S");
  EXPECT_EQ(NmeaLongitude(-7.999999999), "00800.00000,W");  // no "60.00000" minutes
}

GnssSky OpenSky() { return DemoCampus().outside.sky; }

TEST(SimGnssReceiver, OpenSkyFixesAreGoodAndDecodeAsEmitted) {
  const core::geo::LocalFrame frame(kOrigin);
  GnssReceiver rx(GnssOptions{}, frame, 1);
  core::nmea::FixAssembler assembler(core::nmea::ParseOptions{.require_checksum = true});
  std::vector<GnssEpoch> epochs;
  std::vector<core::nmea::EpochFix> decoded;
  const double utc0 = UnixTime(2025, 6, 16, 6, 0, 0.0);
  for (int k = 0; k < 120; ++k) {
    const Eigen::Vector3d p(1.3 * k, 0.0, 1.1);
    const GnssEpoch e = rx.Update(int64_t{k} * 1'000'000'000, utc0 + k, p,
                                  Eigen::Vector3d(1.3, 0.0, 0.0), OpenSky());
    for (const std::string& line : e.nmea) {
      const core::StatusOr<core::nmea::Sentence> s =
          core::nmea::ParseSentence(line, {.require_checksum = true});
      ASSERT_TRUE(s.ok()) << line << ": " << s.status().ToString();
      if (auto f = assembler.AddLine(line, e.t_ns)) decoded.push_back(*f);
    }
    epochs.push_back(e);
  }
  if (auto f = assembler.Flush()) decoded.push_back(*f);
  ASSERT_EQ(decoded.size(), epochs.size());
  EXPECT_EQ(assembler.stats().rejected, 0);
  double sum2 = 0.0;
  for (size_t i = 0; i < epochs.size(); ++i) {
    const GnssEpoch& e = epochs[i];
    const core::GnssFix& f = decoded[i].fix;
    ASSERT_TRUE(e.valid);
    ASSERT_TRUE(f.valid);
    EXPECT_EQ(e.fix.t_ns, e.t_ns);
    EXPECT_NEAR(f.lat_deg, e.fix.lat_deg, 1e-6);
    EXPECT_NEAR(f.lon_deg, e.fix.lon_deg, 1e-6);
    EXPECT_NEAR(*f.alt_m, *e.fix.alt_m, 0.06);
    EXPECT_NEAR(*f.hdop, *e.fix.hdop, 0.006);
    EXPECT_EQ(*f.satellites_used, *e.fix.satellites_used);
    EXPECT_EQ(*f.satellites_visible, *e.fix.satellites_visible);
    EXPECT_NEAR(*f.utc_s, *e.fix.utc_s, 0.006);
    EXPECT_NEAR(*f.speed_mps, *e.fix.speed_mps, 0.003);
    // The paper's Fig. 1 outdoors: > 10 satellites, HDOP < 1.
    EXPECT_GT(*e.fix.satellites_used, 10);
    EXPECT_LT(*e.fix.hdop, 1.0);
    EXPECT_NEAR(*e.fix.accuracy_m, GnssOptions{}.uere_m * *e.fix.hdop, 1e-12);
    sum2 += e.error_m.head<2>().squaredNorm();
  }
  const double rms = std::sqrt(sum2 / epochs.size());
  EXPECT_GT(rms, 0.5);
  EXPECT_LT(rms, 5.0);
}

TEST(SimGnssReceiver, NoSkyNoFixButSentencesStillDecode) {
  const core::geo::LocalFrame frame(kOrigin);
  GnssReceiver rx(GnssOptions{}, frame, 2);
  const GnssSky indoor = DemoCampus().ZoneAt(Vec2(30.0, 12.0)).sky;
  core::nmea::FixAssembler assembler;
  for (int k = 0; k < 30; ++k) {
    const GnssEpoch e = rx.Update(int64_t{k} * 1'000'000'000, 1.75e9 + k, Eigen::Vector3d::Zero(),
                                  Eigen::Vector3d::Zero(), indoor);
    EXPECT_FALSE(e.valid);
    EXPECT_FALSE(e.fix.valid);
    EXPECT_EQ(e.satellites_used, 0);
    for (const std::string& line : e.nmea) {
      ASSERT_TRUE(core::nmea::ParseSentence(line, {.require_checksum = true}).ok()) << line;
      if (auto f = assembler.AddLine(line, e.t_ns)) {
        EXPECT_FALSE(f->fix.valid);
      }
    }
  }
}

TEST(SimGnssReceiver, ReacquisitionAfterAnOutage) {
  const core::geo::LocalFrame frame(kOrigin);
  GnssReceiver rx(GnssOptions{}, frame, 3);
  const GnssSky indoor = DemoCampus().ZoneAt(Vec2(30.0, 12.0)).sky;
  std::vector<bool> valid;
  for (int k = 0; k < 40; ++k) {
    const GnssSky& sky = (k >= 10 && k < 25) ? indoor : OpenSky();
    valid.push_back(rx.Update(int64_t{k} * 1'000'000'000, 1.75e9 + k, Eigen::Vector3d::Zero(),
                              Eigen::Vector3d::Zero(), sky)
                        .valid);
  }
  for (int k = 0; k < 10; ++k) EXPECT_TRUE(valid[k]) << k;
  for (int k = 10; k < 25; ++k) EXPECT_FALSE(valid[k]) << k;
  // Back outside at k = 25: the first fix after reacquisition_s = 3 s.
  EXPECT_FALSE(valid[25]);
  EXPECT_FALSE(valid[27]);
  EXPECT_TRUE(valid[28]);
  for (int k = 28; k < 40; ++k) EXPECT_TRUE(valid[k]) << k;
}

TEST(SimGnssReceiver, SemiOpenPassageIsDegradedButPresent) {
  const core::geo::LocalFrame frame(kOrigin);
  GnssReceiver open_rx(GnssOptions{}, frame, 4), passage_rx(GnssOptions{}, frame, 4);
  const GnssSky passage = DemoCampus().ZoneAt(Vec2(48.0, 40.0)).sky;
  int open_fixes = 0, passage_fixes = 0;
  double open_hdop = 0.0, passage_hdop = 0.0, open_e2 = 0.0, passage_e2 = 0.0;
  int open_used = 0, passage_used = 0;
  const int n = 600;
  for (int k = 0; k < n; ++k) {
    const int64_t t = int64_t{k} * 1'000'000'000;
    const GnssEpoch o =
        open_rx.Update(t, 1.75e9 + k, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), OpenSky());
    const GnssEpoch p =
        passage_rx.Update(t, 1.75e9 + k, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), passage);
    if (o.valid) {
      ++open_fixes;
      open_hdop += o.hdop;
      open_e2 += o.error_m.head<2>().squaredNorm();
      open_used += o.satellites_used;
    }
    if (p.valid) {
      ++passage_fixes;
      passage_hdop += p.hdop;
      passage_e2 += p.error_m.head<2>().squaredNorm();
      passage_used += p.satellites_used;
    }
  }
  EXPECT_EQ(open_fixes, n);
  // Reflections off the walls keep a fix nearly always, with a geometry a
  // little worse that still passes the GNSS vote's HDOP test (< 3), and with
  // errors the HDOP does not show: the paper's semi-open area (section VI).
  EXPECT_GT(passage_fixes, 9 * n / 10);
  EXPECT_GT(passage_hdop / passage_fixes, 1.3 * open_hdop / open_fixes);
  EXPECT_LT(passage_hdop / passage_fixes, 3.0);
  EXPECT_LT(passage_used / passage_fixes, open_used / open_fixes - 4);
  EXPECT_GT(std::sqrt(passage_e2 / passage_fixes), 2.5 * std::sqrt(open_e2 / open_fixes));
}

TEST(SimGnssOptions, Validation) {
  GnssOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.talker = "G";
  EXPECT_FALSE(o.Validate().ok());
  o = GnssOptions{};
  o.use_cn0_dbhz = 10.0;  // below the tracking threshold
  EXPECT_FALSE(o.Validate().ok());
  o = GnssOptions{};
  o.satellites.clear();
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace seamnav::sim
