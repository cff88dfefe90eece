#include "core/nmea/nmea.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace seamnav::core::nmea {
namespace {

constexpr double kKnot = 1852.0 / 3600.0;

// "$" + body + "*" + checksum.
std::string Nmea(std::string_view body) {
  char cs[4];
  std::snprintf(cs, sizeof(cs), "%02X", NmeaChecksum(body));
  return "$" + std::string(body) + "*" + cs;
}

template <typename T>
T ParseAs(std::string_view line) {
  const StatusOr<Sentence> s = ParseSentence(line);
  EXPECT_TRUE(s.ok()) << line << " -> " << s.status().ToString();
  if (!s.ok()) return T{};
  const T* t = s->get_if<T>();
  EXPECT_NE(t, nullptr) << line << " decoded as " << s->type();
  return t != nullptr ? *t : T{};
}

// The message of a failed parse ("" if it did not fail).
std::string ErrorOf(std::string_view line, ParseOptions options = {}) {
  const StatusOr<Sentence> s = ParseSentence(line, options);
  return s.ok() ? std::string() : s.status().ToString();
}

StatusCode CodeOf(std::string_view line, ParseOptions options = {}) {
  const StatusOr<Sentence> s = ParseSentence(line, options);
  return s.ok() ? StatusCode::kOk : s.status().code();
}

constexpr int64_t Tod(int h, int m, double s) {
  return (static_cast<int64_t>(h) * 3600 + m * 60) * 1'000'000'000 +
         static_cast<int64_t>(s * 1e9 + 0.5);
}

// ---------------------------------------------------------------- checksum

TEST(NmeaChecksum, GoodBadMissing) {
  const std::string good = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
  EXPECT_EQ(CodeOf(good), StatusCode::kOk);
  EXPECT_TRUE(ParseSentence(good)->has_checksum);

  std::string bad = good;
  bad[bad.size() - 1] = '8';
  EXPECT_EQ(CodeOf(bad), StatusCode::kDataLoss);
  EXPECT_NE(ErrorOf(bad).find("checksum mismatch: sentence says 48, computed 47"),
            std::string::npos)
      << ErrorOf(bad);

  // A flipped payload byte with the original checksum is caught too.
  std::string flipped = good;
  flipped[20] = '9';
  EXPECT_EQ(CodeOf(flipped), StatusCode::kDataLoss);

  const std::string missing = good.substr(0, good.size() - 3);
  EXPECT_EQ(CodeOf(missing), StatusCode::kOk);  // gpsd-compatible default
  EXPECT_FALSE(ParseSentence(missing)->has_checksum);
  ParseOptions strict;
  strict.require_checksum = true;
  EXPECT_EQ(CodeOf(missing, strict), StatusCode::kDataLoss);
  EXPECT_EQ(CodeOf(good, strict), StatusCode::kOk);
}

TEST(NmeaChecksum, LowerCaseHexAndLineEndings) {
  const std::string s = "$GPGSV,3,1,12,17,72,207,32,28,59,095,31,06,35,347,25,01,29,132,23*7B";
  EXPECT_EQ(CodeOf(s.substr(0, s.size() - 1) + "b"), StatusCode::kOk);
  EXPECT_EQ(CodeOf(s + "\r\n"), StatusCode::kOk);
  EXPECT_EQ(CodeOf(s + "\n"), StatusCode::kOk);
  EXPECT_EQ(CodeOf(s + "\r"), StatusCode::kOk);
}

TEST(NmeaChecksum, MalformedChecksumField) {
  const std::string body = "GPVTG,054.7,T,034.4,M,005.5,N,010.2,K";
  const std::string s = Nmea(body);
  for (const std::string& bad : {"$" + body + "*", "$" + body + "*4", "$" + body + "*4G", s + "0",
                                 s + " ", "$" + body + "**48"}) {
    EXPECT_EQ(CodeOf(bad), StatusCode::kInvalidArgument) << bad;
  }
}

TEST(NmeaChecksum, MatchesKnownSentences) {
  // From real receivers (gpsd's regression logs).
  EXPECT_EQ(CodeOf("$GNRMC,003956.00,A,4552.65403,S,17030.00668,E,0.025,,120419,,,A,V*07"),
            StatusCode::kOk);
  EXPECT_EQ(CodeOf("$GPGSV,3,3,12,11,12,132,04,08,38,008,,02,35,348,,03,14,091,*73"),
            StatusCode::kOk);
  EXPECT_EQ(CodeOf("$GNGNS,053232.438,3114.8789,N,12135.2442,E,ANNA,07,1.2,153.8,8.3,,0000*5F"),
            StatusCode::kOk);
}

// ---------------------------------------------------------------- GGA

TEST(NmeaGga, FullSentence) {
  const Gga g =
      ParseAs<Gga>("$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D");
  ASSERT_TRUE(g.utc_time_of_day_ns);
  EXPECT_EQ(*g.utc_time_of_day_ns, Tod(3, 7, 19.0));
  ASSERT_TRUE(g.position);
  EXPECT_NEAR(g.position->lat_deg, -(37 + 47.0873 / 60), 1e-12);
  EXPECT_NEAR(g.position->lon_deg, 175 + 18.8938 / 60, 1e-12);
  EXPECT_EQ(g.quality, 1);
  EXPECT_EQ(g.satellites_used, 8);
  EXPECT_EQ(g.hdop, 1.1);
  EXPECT_EQ(g.alt_msl_m, 59.9);
  EXPECT_EQ(g.geoid_separation_m, 23.7);
  EXPECT_FALSE(g.dgps_age_s);
  EXPECT_TRUE(g.valid());
}

TEST(NmeaGga, EmptyFieldsAreNoFix) {
  const Gga g = ParseAs<Gga>("$GPGGA,,,,,,0,,,,M,,M,,*66");
  EXPECT_FALSE(g.utc_time_of_day_ns);
  EXPECT_FALSE(g.position);
  EXPECT_EQ(g.quality, 0);
  EXPECT_FALSE(g.satellites_used);
  EXPECT_FALSE(g.hdop);
  EXPECT_FALSE(g.alt_msl_m);
  EXPECT_FALSE(g.valid());
  // Entirely empty, even the quality.
  EXPECT_FALSE(ParseAs<Gga>(Nmea("GPGGA,,,,,,,,,,,,,,")).valid());
}

TEST(NmeaGga, NullAndNonGnssQualities) {
  const std::string pos = "123519,4807.038,N,01131.000,E,";
  EXPECT_FALSE(ParseAs<Gga>(Nmea("GPGGA," + pos + "0,08,0.9,545.4,M,46.9,M,,")).valid());
  for (const int q : {1, 2, 3, 4, 5}) {
    EXPECT_TRUE(
        ParseAs<Gga>(Nmea("GPGGA," + pos + std::to_string(q) + ",08,0.9,545.4,M,46.9,M,,")).valid())
        << q;
  }
  for (const int q : {6, 7, 8}) {  // estimated, manual, simulator
    const Gga g =
        ParseAs<Gga>(Nmea("GPGGA," + pos + std::to_string(q) + ",08,0.9,545.4,M,46.9,M,,"));
    EXPECT_TRUE(g.position) << q;
    EXPECT_FALSE(g.valid()) << q;
  }
  // Quality 1 with an explicit zero satellite count is not a fix (gpsd agrees).
  EXPECT_FALSE(ParseAs<Gga>(Nmea("GPGGA," + pos + "1,00,3.3,545.4,M,46.9,M,,")).valid());
  EXPECT_TRUE(ParseAs<Gga>(Nmea("GPGGA," + pos + "1,,,545.4,M,46.9,M,,")).valid());
}

TEST(NmeaGga, FieldErrorsNameTheField) {
  const std::string e1 =
      ErrorOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,x8,0.9,545.4,M,46.9,M,,"));
  EXPECT_NE(e1.find("GGA field 7 (satellites used): 'x8' is not an unsigned integer"),
            std::string::npos)
      << e1;
  const std::string e2 =
      ErrorOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,-0.9,545.4,M,,M,,"));
  EXPECT_NE(e2.find("GGA field 8 (HDOP)"), std::string::npos) << e2;
  EXPECT_EQ(CodeOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,-0.9,545.4,M,,M,,")),
            StatusCode::kOutOfRange);
  const std::string e3 = ErrorOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,F,,M,,"));
  EXPECT_NE(e3.find("GGA field 10 (altitude unit): 'F' is not one of M"), std::string::npos) << e3;
  const std::string e4 = ErrorOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,nan,M,,M,,"));
  EXPECT_NE(e4.find("GGA field 9 (altitude): 'nan' is not a number"), std::string::npos) << e4;
  EXPECT_EQ(CodeOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,inf,M,,M,,")),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,1e3,M,,M,,")),
            StatusCode::kInvalidArgument);
}

TEST(NmeaGga, SignedNumbers) {
  const Gga g =
      ParseAs<Gga>(Nmea("GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,-30.40,M,-13.9,M,,"));
  EXPECT_EQ(g.alt_msl_m, -30.40);
  EXPECT_EQ(g.geoid_separation_m, -13.9);
  EXPECT_EQ(ParseAs<Gga>(Nmea("GPGGA,193221.00,2037.72792,N,08704.08478,W,1,04,1.7,+072.35,M,,M,,"))
                .alt_msl_m,
            72.35);
}

// ---------------------------------------------------------------- time and date

TEST(NmeaTime, FormatsAndRanges) {
  auto time_of = [](std::string_view t) {
    return ParseAs<Gga>(Nmea("GPGGA," + std::string(t) + ",,,,,0,,,,,,,,")).utc_time_of_day_ns;
  };
  EXPECT_EQ(time_of("000000"), 0);
  EXPECT_EQ(time_of("123519"), Tod(12, 35, 19));
  EXPECT_EQ(time_of("235959.999"), Tod(23, 59, 59.999));
  EXPECT_EQ(time_of("010203.5"), Tod(1, 2, 3.5));
  EXPECT_EQ(time_of("010203.123456789"), Tod(1, 2, 3) + 123456789);
  EXPECT_EQ(time_of("235960"), Tod(23, 59, 60));  // leap second
  for (const char* bad : {"1235", "12351", "12a519", "123519.x", "1235190", "-23519"}) {
    EXPECT_EQ(CodeOf(Nmea("GPGGA," + std::string(bad) + ",,,,,0,,,,,,,,")),
              StatusCode::kInvalidArgument)
        << bad;
  }
  for (const char* bad : {"240000", "126000", "120061"}) {
    EXPECT_EQ(CodeOf(Nmea("GPGGA," + std::string(bad) + ",,,,,0,,,,,,,,")), StatusCode::kOutOfRange)
        << bad;
  }
  EXPECT_NE(ErrorOf(Nmea("GPGGA,240000,,,,,0,,,,,,,,")).find("GGA field 1 (UTC time)"),
            std::string::npos);
}

TEST(NmeaTime, RmcDate) {
  const Rmc r =
      ParseAs<Rmc>("$GPRMC,030719.000,A,3747.0873,S,17518.8938,E,0.69,181.39,311214,,,A*7D");
  ASSERT_TRUE(r.date);
  EXPECT_EQ(*r.date, (UtcDate{2014, 12, 31}));
  const std::string base = "GPRMC,000000,V,,,,,,,";
  EXPECT_EQ(ParseAs<Rmc>(Nmea(base + "010180,,")).date->year, 1980);
  EXPECT_EQ(ParseAs<Rmc>(Nmea(base + "010179,,")).date->year, 2079);
  EXPECT_EQ(CodeOf(Nmea(base + "011380,,")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea(base + "320180,,")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea(base + "0101800,,")), StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------- lat/lon

LatLon PositionOf(std::string_view lat, std::string_view ns, std::string_view lon,
                  std::string_view ew) {
  const std::string body = "GPGLL," + std::string(lat) + "," + std::string(ns) + "," +
                           std::string(lon) + "," + std::string(ew) + ",123519,A";
  return ParseAs<Gll>(Nmea(body)).position.value_or(LatLon{-999, -999});
}

TEST(NmeaLatLon, MinutesConversionEdges) {
  EXPECT_EQ(PositionOf("4800.0000", "N", "01100.0000", "E").lat_deg, 48.0);
  EXPECT_EQ(PositionOf("4800.0000", "N", "01100.0000", "E").lon_deg, 11.0);
  EXPECT_NEAR(PositionOf("4859.9999", "N", "01159.9999", "E").lat_deg, 48 + 59.9999 / 60, 1e-12);
  EXPECT_NEAR(PositionOf("4859.9999", "N", "01159.9999", "E").lon_deg, 11 + 59.9999 / 60, 1e-12);
  EXPECT_LT(PositionOf("4859.9999", "N", "01159.9999", "E").lat_deg, 49.0);
  EXPECT_EQ(PositionOf("0000.0000", "N", "00000.0000", "E").lat_deg, 0.0);
  EXPECT_EQ(PositionOf("0000.0000", "S", "00000.0000", "W").lon_deg, 0.0);
  EXPECT_EQ(PositionOf("9000.0000", "N", "18000.0000", "E").lat_deg, 90.0);
  EXPECT_EQ(PositionOf("9000.0000", "S", "18000.0000", "W").lon_deg, -180.0);
  EXPECT_NEAR(PositionOf("4807", "N", "01131", "E").lat_deg, 48 + 7 / 60.0, 1e-12);  // no fraction
  EXPECT_NEAR(PositionOf("3747.0873123", "S", "17518.8938456", "E").lon_deg, 175 + 18.8938456 / 60,
              1e-12);
  // Short degree fields (some receivers drop leading zeros).
  EXPECT_NEAR(PositionOf("507.5", "N", "27.25", "E").lat_deg, 5 + 7.5 / 60, 1e-12);
  EXPECT_NEAR(PositionOf("507.5", "N", "27.25", "E").lon_deg, 27.25 / 60, 1e-12);
}

TEST(NmeaLatLon, HemisphereSigns) {
  const LatLon ne = PositionOf("3747.0873", "N", "17518.8938", "E");
  const LatLon sw = PositionOf("3747.0873", "S", "17518.8938", "W");
  EXPECT_GT(ne.lat_deg, 0);
  EXPECT_GT(ne.lon_deg, 0);
  EXPECT_EQ(sw.lat_deg, -ne.lat_deg);
  EXPECT_EQ(sw.lon_deg, -ne.lon_deg);
  const LatLon nw = PositionOf("3747.0873", "N", "17518.8938", "W");
  EXPECT_GT(nw.lat_deg, 0);
  EXPECT_LT(nw.lon_deg, 0);
}

TEST(NmeaLatLon, Rejections) {
  auto code = [](std::string_view lat, std::string_view ns, std::string_view lon,
                 std::string_view ew) {
    return CodeOf(Nmea("GPGLL," + std::string(lat) + "," + std::string(ns) + "," +
                       std::string(lon) + "," + std::string(ew) + ",123519,A"));
  };
  EXPECT_EQ(code("4860.0000", "N", "01131.000", "E"), StatusCode::kOutOfRange);  // 60 minutes
  EXPECT_EQ(code("4807.038", "N", "01160.000", "E"), StatusCode::kOutOfRange);
  EXPECT_EQ(code("9000.0001", "N", "01131.000", "E"), StatusCode::kOutOfRange);
  EXPECT_EQ(code("4807.038", "N", "18000.0001", "E"), StatusCode::kOutOfRange);
  EXPECT_EQ(code("36000.0000", "N", "72000.0000", "E"), StatusCode::kOutOfRange);
  EXPECT_EQ(code("4807.038", "X", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.038", "E", "01131.000", "N"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.038", "n", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.038", "", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.038", "N", "", ""), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("-4807.038", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("48O7.038", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.03.8", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("4807.", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code("7", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  EXPECT_EQ(code(".5", "N", "01131.000", "E"), StatusCode::kInvalidArgument);
  const std::string msg = ErrorOf(Nmea("GPGLL,4860.0000,N,01131.000,E,123519,A"));
  EXPECT_NE(msg.find("GLL field 1 (latitude): '4860.0000' has minutes >= 60"), std::string::npos)
      << msg;
  const std::string msg2 = ErrorOf(Nmea("GPGLL,4807.038,N,01131.000,Q,123519,A"));
  EXPECT_NE(msg2.find("GLL field 4 (E/W): 'Q' is not E or W"), std::string::npos) << msg2;
}

// ---------------------------------------------------------------- RMC

TEST(NmeaRmc, FullSentence) {
  const Rmc r =
      ParseAs<Rmc>("$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A");
  EXPECT_EQ(r.utc_time_of_day_ns, Tod(12, 35, 19));
  EXPECT_TRUE(r.status_active);
  EXPECT_NEAR(r.position->lat_deg, 48 + 7.038 / 60, 1e-12);
  EXPECT_NEAR(*r.speed_mps, 22.4 * kKnot, 1e-12);
  EXPECT_EQ(r.course_deg, 84.4);
  EXPECT_EQ(*r.date, (UtcDate{1994, 3, 23}));
  EXPECT_EQ(r.magnetic_variation_deg, -3.1);
  EXPECT_EQ(r.mode, '\0');
  EXPECT_TRUE(r.valid());
}

TEST(NmeaRmc, NullFixAndModes) {
  const Rmc v = ParseAs<Rmc>("$GPRMC,125106,V,3854.5087,N,07726.4523,W,0.0,0.0,241011,10.5,W,S*28");
  EXPECT_FALSE(v.status_active);
  EXPECT_TRUE(v.position);
  EXPECT_EQ(v.mode, 'S');
  EXPECT_FALSE(v.valid());
  const Rmc empty = ParseAs<Rmc>("$GNRMC,053229.438,V,,,,,,,020315,,,N*56");
  EXPECT_FALSE(empty.position);
  EXPECT_FALSE(empty.speed_mps);
  EXPECT_FALSE(empty.valid());
  // Status A but mode N (not valid) or E (dead reckoning): not a fix.
  EXPECT_FALSE(ParseAs<Rmc>(Nmea("GPRMC,123519,A,4807.038,N,01131.000,E,0.1,,230394,,,N")).valid());
  EXPECT_FALSE(ParseAs<Rmc>(Nmea("GPRMC,123519,A,4807.038,N,01131.000,E,0.1,,230394,,,E")).valid());
  EXPECT_TRUE(ParseAs<Rmc>(Nmea("GPRMC,123519,A,4807.038,N,01131.000,E,0.1,,230394,,,D")).valid());
  EXPECT_EQ(CodeOf(Nmea("GPRMC,123519,X,4807.038,N,01131.000,E,0.1,,230394,,,D")),
            StatusCode::kInvalidArgument);
}

TEST(NmeaRmc, Nmea41NavStatusAndMotorolaLayout) {
  const Rmc r = ParseAs<Rmc>(
      "$GPRMC,223251.00,A,3757.92653,N,12231.94543,W,0.068,338.51,210416,0.00,E,A,V*5B");
  EXPECT_EQ(r.mode, 'A');
  EXPECT_EQ(r.nav_status, 'V');
  EXPECT_EQ(r.magnetic_variation_deg, 0.0);
  // Variation without E/W, then the mode in field 11.
  const Rmc m =
      ParseAs<Rmc>(Nmea("GPRMC,212614.879,A,4839.9488,N,00214.8863,E,0.56,344.41,181207,0,A"));
  EXPECT_EQ(m.mode, 'A');
  EXPECT_FALSE(m.magnetic_variation_deg);
  EXPECT_TRUE(m.valid());
}

TEST(NmeaRmc, CourseOf360IsNorth) {
  EXPECT_EQ(
      ParseAs<Rmc>(Nmea("GPRMC,123519,A,4807.038,N,01131.000,E,1.0,360.0,230394,,")).course_deg,
      0.0);
  EXPECT_EQ(CodeOf(Nmea("GPRMC,123519,A,4807.038,N,01131.000,E,1.0,360.1,230394,,")),
            StatusCode::kOutOfRange);
}

// ---------------------------------------------------------------- GSA

TEST(NmeaGsa, Standard) {
  const Gsa g = ParseAs<Gsa>("$GPGSA,A,3,17,28,06,01,30,20,26,13,,,,,1.8,1.1,1.5*33");
  EXPECT_EQ(g.selection_mode, 'A');
  EXPECT_EQ(g.fix_type, 3);
  EXPECT_EQ(std::vector<int>(g.used_prns().begin(), g.used_prns().end()),
            (std::vector<int>{17, 28, 6, 1, 30, 20, 26, 13}));
  EXPECT_EQ(g.pdop, 1.8);
  EXPECT_EQ(g.hdop, 1.1);
  EXPECT_EQ(g.vdop, 1.5);
  EXPECT_FALSE(g.system_id);
}

TEST(NmeaGsa, Nmea410SystemIdAndLongLists) {
  const Gsa g = ParseAs<Gsa>("$GNGSA,A,3,13,12,22,19,08,21,,,,,,,1.05,0.64,0.83,4*0B");
  EXPECT_EQ(g.system_id, 4);
  EXPECT_EQ(ConstellationFromSystemId(*g.system_id), Constellation::kBeidou);
  EXPECT_EQ(g.num_prns, 6);
  EXPECT_EQ(g.hdop, 0.64);
  // 24 PRN slots (ch-4701).
  const Gsa l = ParseAs<Gsa>("$GPGSA,A,3,23,13,07,25,,,,,,,,,,,,,,,,,,,,,09.2,07.2,05.7*0D");
  EXPECT_EQ(l.num_prns, 4);
  EXPECT_EQ(l.hdop, 7.2);
  EXPECT_FALSE(l.system_id);
}

TEST(NmeaGsa, NoFixAndErrors) {
  const Gsa g = ParseAs<Gsa>("$GNGSA,A,1,,,,,,,,,,,,,,,*00");
  EXPECT_EQ(g.fix_type, 1);
  EXPECT_EQ(g.num_prns, 0);
  EXPECT_FALSE(g.hdop);
  // mode, fix type, `slots` PRN slots holding `prns`, DOPs, optional tail.
  auto gsa = [](std::string_view head, std::string_view prns, int slots, std::string_view tail) {
    std::string b = "GPGSA," + std::string(head) + "," + std::string(prns);
    const int used =
        prns.empty() ? 0 : static_cast<int>(std::count(prns.begin(), prns.end(), ',')) + 1;
    for (int k = used; k < slots; ++k) b += ",";
    if (used == 0) b.pop_back();  // the first slot's comma is the head's
    return Nmea(b + "," + std::string(tail));
  };
  EXPECT_EQ(ParseAs<Gsa>(gsa("A,3", "17,28", 12, "1.8,1.1,1.5")).num_prns, 2);
  EXPECT_EQ(CodeOf(gsa("A,4", "17,28", 12, "1.8,1.1,1.5")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(gsa("X,3", "17,28", 12, "1.8,1.1,1.5")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(gsa("A,3", "17,2x", 12, "1.8,1.1,1.5")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(gsa("A,3", "13,12", 12, "1.0,0.6,0.8,G")), StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseAs<Gsa>(gsa("A,3", "13,12", 12, "1.0,0.6,0.8,4")).system_id, 4);
  const std::string e = ErrorOf(gsa("A,3", "17,28", 10, "1.8,1.1,1.5"));
  EXPECT_NE(e.find("GSA has 15 fields, expected at least 17"), std::string::npos) << e;
  EXPECT_EQ(CodeOf(gsa("A,3", "17,28", kMaxGsaPrns + 1, "1.8,1.1,1.5")),
            StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------- GSV

TEST(NmeaGsv, Standard) {
  const Gsv g =
      ParseAs<Gsv>("$GPGSV,3,1,12,17,72,207,32,28,59,095,31,06,35,347,25,01,29,132,23*7B");
  EXPECT_EQ(g.total_sentences, 3);
  EXPECT_EQ(g.sentence_number, 1);
  EXPECT_EQ(g.satellites_in_view, 12);
  ASSERT_EQ(g.num_satellites, 4);
  EXPECT_EQ(g.satellites[0].prn, 17);
  EXPECT_EQ(g.satellites[0].elevation_deg, 72);
  EXPECT_EQ(g.satellites[0].azimuth_deg, 207);
  EXPECT_EQ(g.satellites[0].snr_dbhz, 32);
  EXPECT_FALSE(g.signal_id);
}

TEST(NmeaGsv, EmptySnrPaddingAndNoSatellites) {
  const Gsv g = ParseAs<Gsv>("$GPGSV,3,3,11,20,09,138,36,13,04,183,51,32,03,113,44,,,,*44");
  EXPECT_EQ(g.num_satellites, 3);  // the empty slot is padding
  const Gsv e = ParseAs<Gsv>("$GPGSV,3,3,12,11,12,132,04,08,38,008,,02,35,348,,03,14,091,*73");
  EXPECT_EQ(e.num_satellites, 4);
  EXPECT_FALSE(e.satellites[1].snr_dbhz);
  const Gsv none = ParseAs<Gsv>("$GPGSV,1,1,00*79");
  EXPECT_EQ(none.satellites_in_view, 0);
  EXPECT_EQ(none.num_satellites, 0);
  const Gsv blank = ParseAs<Gsv>("$GPGSV,3,1,00,,,,,,,,,,,,,,,,*7B");
  EXPECT_EQ(blank.num_satellites, 0);
}

TEST(NmeaGsv, Nmea410SignalId) {
  const Gsv g = ParseAs<Gsv>("$GAGSV,3,3,09,33,62,034,08,7*41");
  EXPECT_EQ(g.signal_id, 7);
  EXPECT_EQ(g.num_satellites, 1);
  EXPECT_EQ(g.satellites[0].prn, 33);
  const Gsv b = ParseAs<Gsv>("$GBGSV,3,3,10,21,41,301,,22,82,135,,*4F");  // empty signal ID
  EXPECT_FALSE(b.signal_id);
  EXPECT_EQ(b.num_satellites, 2);
}

TEST(NmeaGsv, Errors) {
  EXPECT_EQ(CodeOf(Nmea("GPGSV,3,4,12,17,72,207,32")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea("GPGSV,0,1,12,17,72,207,32")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea("GPGSV,,1,12,17,72,207,32")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea("GPGSV,3,1,12,17,72,207")), StatusCode::kInvalidArgument);  // 3 of 4
  EXPECT_EQ(CodeOf(Nmea("GPGSV,3,1,12,17,91,207,32")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea("GPGSV,3,1,12,17,72,361,32")), StatusCode::kOutOfRange);
  EXPECT_EQ(CodeOf(Nmea("GPGSV,3,1,12,,72,207,32")), StatusCode::kInvalidArgument);
  const std::string e = ErrorOf("$GPGSV,3,3,11,24,51,098,,110,50,31,60,230,46*48");
  EXPECT_NE(e.find("10 satellite fields, not 4 per satellite"), std::string::npos) << e;
  const std::string e2 =
      ErrorOf(Nmea("GPGSV,2,1,08,17,72,207,32,28,59,095,31,06,35,347,25,01,29,132,23,02,1,2,3,04,"
                   "05,06,07,08,09,10,11,12,13,14,15,16,17,18,19"));
  EXPECT_NE(e2.find("GSV lists 9 satellites, more than 8"), std::string::npos) << e2;
}

// ---------------------------------------------------------------- VTG

TEST(NmeaVtg, Layouts) {
  const Vtg v = ParseAs<Vtg>("$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48");
  EXPECT_EQ(v.course_true_deg, 54.7);
  EXPECT_EQ(v.course_magnetic_deg, 34.4);
  EXPECT_NEAR(*v.speed_mps, 5.5 * kKnot, 1e-12);
  EXPECT_EQ(v.mode, '\0');
  EXPECT_TRUE(v.valid());
  const Vtg m = ParseAs<Vtg>("$GNVTG,,T,,M,0.025,N,0.045,K,A*3B");
  EXPECT_FALSE(m.course_true_deg);
  EXPECT_NEAR(*m.speed_mps, 0.025 * kKnot, 1e-12);
  EXPECT_EQ(m.mode, 'A');
  const Vtg kmh = ParseAs<Vtg>(Nmea("GPVTG,10.0,T,,M,,N,36.0,K,D"));
  EXPECT_NEAR(*kmh.speed_mps, 10.0, 1e-12);
  const Vtg none = ParseAs<Vtg>("$GPVTG,,T,,M,,N,,K,N*2C");
  EXPECT_FALSE(none.speed_mps);
  EXPECT_FALSE(none.valid());
  EXPECT_FALSE(ParseAs<Vtg>(Nmea("GPVTG,10.0,T,,M,1.0,N,1.9,K,N")).valid());
  EXPECT_EQ(CodeOf(Nmea("GPVTG,054.7,X,034.4,M,005.5,N,010.2,K")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea("GPVTG,054.7,T,034.4,M,-005.5,N,010.2,K")), StatusCode::kOutOfRange);
}

// ---------------------------------------------------------------- GNS

TEST(NmeaGns, ModeStrings) {
  const Gns g =
      ParseAs<Gns>("$GNGNS,053232.438,3114.8789,N,12135.2442,E,ANNA,07,1.2,153.8,8.3,,0000*5F");
  EXPECT_EQ(g.mode(), "ANNA");
  EXPECT_EQ(g.satellites_used, 7);
  EXPECT_EQ(g.hdop, 1.2);
  EXPECT_EQ(g.alt_msl_m, 153.8);
  EXPECT_EQ(g.geoid_separation_m, 8.3);
  EXPECT_TRUE(g.valid());
  const std::string pos = "GNGNS,112257.00,3844.24011,N,00908.43828,W,";
  for (const char* mode : {"A", "D", "AA", "NA", "NNNNNR", "FN", "PN"}) {
    EXPECT_TRUE(ParseAs<Gns>(Nmea(pos + mode + ",12,0.8,100.0,50.0,,")).valid()) << mode;
  }
  for (const char* mode : {"N", "NN", "NNNN", "E", "EN", "M", "S"}) {
    EXPECT_FALSE(ParseAs<Gns>(Nmea(pos + mode + ",12,0.8,100.0,50.0,,")).valid()) << mode;
  }
  EXPECT_EQ(CodeOf(Nmea(pos + "AX,12,0.8,100.0,50.0,,")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea(pos + "a,12,0.8,100.0,50.0,,")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea(pos + "AAAAAAAAA,12,0.8,100.0,50.0,,")), StatusCode::kInvalidArgument);
  EXPECT_NE(ErrorOf(Nmea(pos + ",12,0.8,100.0,50.0,,")).find("GNS field 6 (mode): '' is empty"),
            std::string::npos);
}

TEST(NmeaGns, NoFixAndNavStatus) {
  const Gns n = ParseAs<Gns>("$GNGNS,053229.438,,,,,NNNN,00,,,0.0,,0000*63");
  EXPECT_FALSE(n.position);
  EXPECT_FALSE(n.valid());
  const Gns s =
      ParseAs<Gns>(Nmea("GNGNS,112257.00,3844.24011,N,00908.43828,W,AANN,14,0.80,60.0,50.0,,,S"));
  EXPECT_EQ(s.nav_status, 'S');
  EXPECT_TRUE(s.valid());
  // Valid mode but an explicit count of 0 satellites.
  EXPECT_FALSE(
      ParseAs<Gns>(Nmea("GNGNS,112257.00,3844.24011,N,00908.43828,W,AN,00,0.80,60.0,50.0,,"))
          .valid());
}

// ---------------------------------------------------------------- GLL

TEST(NmeaGll, Layouts) {
  const Gll g = ParseAs<Gll>("$GNGLL,4552.65403,S,17030.00668,E,003956.00,A,A*6C");
  EXPECT_NEAR(g.position->lat_deg, -(45 + 52.65403 / 60), 1e-12);
  EXPECT_EQ(g.utc_time_of_day_ns, Tod(0, 39, 56));
  EXPECT_TRUE(g.status_active);
  EXPECT_EQ(g.mode, 'A');
  EXPECT_TRUE(g.valid());
  const Gll old = ParseAs<Gll>("$GPGLL,3348.452,N,11821.142,W,142214,A*3B");  // NMEA 2.0
  EXPECT_EQ(old.mode, '\0');
  EXPECT_TRUE(old.valid());
  const Gll v = ParseAs<Gll>("$GPGLL,,,,,030851.00,V,N*45");
  EXPECT_FALSE(v.position);
  EXPECT_FALSE(v.valid());
  EXPECT_FALSE(ParseAs<Gll>("$GPGLL,3854.5087,N,07726.4523,W,125106,V,S*55").valid());
}

// ---------------------------------------------------------------- talkers

TEST(NmeaTalker, EveryConstellation) {
  struct Case {
    const char* talker;
    Constellation c;
  };
  const Case cases[] = {
      {"GP", Constellation::kGps},     {"GL", Constellation::kGlonass},
      {"GA", Constellation::kGalileo}, {"GB", Constellation::kBeidou},
      {"BD", Constellation::kBeidou},  {"GQ", Constellation::kQzss},
      {"QZ", Constellation::kQzss},    {"GI", Constellation::kNavic},
      {"IR", Constellation::kNavic},   {"GN", Constellation::kMulti},
      {"II", Constellation::kUnknown}, {"EC", Constellation::kUnknown},
  };
  for (const Case& c : cases) {
    const std::string t = c.talker;
    for (const std::string& body :
         {t + "GGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
          t + "RMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W",
          t + "GSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1", t + "GSV,1,1,01,04,45,120,40",
          t + "VTG,054.7,T,034.4,M,005.5,N,010.2,K",
          t + "GNS,123519,4807.038,N,01131.000,E,AA,08,0.9,545.4,46.9,,",
          t + "GLL,4807.038,N,01131.000,E,123519,A"}) {
      const StatusOr<Sentence> s = ParseSentence(Nmea(body));
      ASSERT_TRUE(s.ok()) << body << ": " << s.status().ToString();
      EXPECT_EQ(s->talker_id(), t);
      EXPECT_EQ(s->constellation, c.c) << body;
      EXPECT_EQ(s->type(), body.substr(2, 3));
    }
    EXPECT_EQ(ConstellationFromTalker(t), c.c);
  }
  EXPECT_STREQ(ConstellationName(Constellation::kBeidou), "BeiDou");
}

TEST(NmeaTalker, UnsupportedAndProprietary) {
  EXPECT_EQ(CodeOf("$GPZDA,183531.00,23,12,2007,00,00*6C"), StatusCode::kNotFound);
  EXPECT_EQ(CodeOf("$PGRME,1.7,M,2.4,M,3.0,M*2D"), StatusCode::kNotFound);
  EXPECT_EQ(CodeOf("$PMTK001,604,1*30"), StatusCode::kNotFound);
  // Unsupported but corrupted is a checksum failure, not "unsupported".
  EXPECT_EQ(CodeOf("$GPZDA,183531.00,23,12,2007,00,00*6D"), StatusCode::kDataLoss);
  EXPECT_EQ(CodeOf("$LOG108,1,100,100,0,0,5,0,4,462*61"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea("gpGGA,,,,,,0,,,,,,,,")), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(Nmea("GPGG,,,,,,0,,,,,,,,")), StatusCode::kInvalidArgument);
}

// ---------------------------------------------------------------- framing

TEST(NmeaFraming, TruncatedSentences) {
  const std::string full = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47";
  // Cut anywhere: never a crash, and a GGA short of fields is refused. The
  // only prefix that decodes is the whole sentence without its checksum.
  for (std::size_t n = 0; n < full.size(); ++n) {
    const StatusOr<Sentence> s = ParseSentence(full.substr(0, n));
    EXPECT_EQ(s.ok(), n == full.size() - 3) << full.substr(0, n);
  }
  EXPECT_NE(ErrorOf("$GPGGA,123519,4807.038,N").find("GGA has 3 fields, expected at least 14"),
            std::string::npos);
  EXPECT_NE(ErrorOf("$GPRMC,123519,A").find("RMC has 2 fields, expected at least 11"),
            std::string::npos);
  EXPECT_EQ(CodeOf("$GPGSV"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPVTG,1"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GNGNS,1"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGLL,1"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGSA,A"), StatusCode::kInvalidArgument);
}

TEST(NmeaFraming, OverlongInput) {
  std::string longest = "$GPTXT,01,01,02," + std::string(200, 'x');
  longest.resize(kMaxSentenceLength);
  EXPECT_EQ(CodeOf(longest), StatusCode::kNotFound);  // at the limit: parsed (TXT unsupported)
  const std::string over = longest + "x";
  EXPECT_EQ(CodeOf(over), StatusCode::kInvalidArgument);
  EXPECT_NE(ErrorOf(over).find("longer than the limit of 128"), std::string::npos);
  EXPECT_EQ(CodeOf(std::string(1 << 20, '$')), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGSA" + std::string(kMaxFields, ',')), StatusCode::kInvalidArgument);
}

TEST(NmeaFraming, GarbageBytes) {
  EXPECT_EQ(CodeOf(""), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("\r\n"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$*00"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("GPGGA,123519*47"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(" $GPGSV,1,1,00*79"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGSV,1,1,00*79 "), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf(std::string("$GPGSV,1,1\0,00*79", 17)), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGSV,1,1,0$GPGSV,1,1,00*79"), StatusCode::kInvalidArgument);
  EXPECT_EQ(CodeOf("$GPGSV,1,1,\xff\xfe*79"), StatusCode::kInvalidArgument);
  const std::string e = ErrorOf("$PASHR,MCA,\x1b\x80*00");
  EXPECT_NE(e.find("byte '\\x1B' at offset 11 is not allowed"), std::string::npos) << e;
}

TEST(NmeaFraming, FuzzDoesNotCrash) {
  const std::vector<std::string> seeds = {
      "$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D",
      "$GNRMC,003956.00,A,4552.65403,S,17030.00668,E,0.025,,120419,,,A,V*07",
      "$GNGSA,A,3,13,12,22,19,08,21,,,,,,,1.05,0.64,0.83,4*0B",
      "$GPGSV,3,1,12,17,72,207,32,28,59,095,31,06,35,347,25,01,29,132,23*7B",
      "$GNVTG,,T,,M,0.025,N,0.045,K,A*3B",
      "$GNGNS,053232.438,3114.8789,N,12135.2442,E,ANNA,07,1.2,153.8,8.3,,0000*5F",
      "$GNGLL,4552.65403,S,17030.00673,E,003957.00,A,A*67",
  };
  std::mt19937 rng(12345);
  FixAssembler assembler;
  SentenceSplitter splitter;
  int ok = 0;
  int64_t t_ns = 0;
  auto check = [&](const std::string& line) {
    const StatusOr<Sentence> s = ParseSentence(line);
    if (s.ok()) ++ok;
    if (!s.ok()) {
      EXPECT_FALSE(s.status().message().empty());
    }
    assembler.AddLine(line, t_ns += 1000);
    splitter.Feed(line, [&](std::string_view c) { (void)ParseSentence(c); });
  };
  for (const std::string& seed : seeds) {
    ASSERT_TRUE(ParseSentence(seed).ok()) << seed;
    for (std::size_t n = 0; n <= seed.size(); ++n) check(seed.substr(0, n));  // truncations
    for (int k = 0; k < 3000; ++k) {
      std::string m = seed;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng() % m.size();
        switch (rng() % 4) {
          case 0:
            m[at] = static_cast<char>(rng() % 256);
            break;  // any byte
          case 1:
            m[at] = ",.*$-0123456789NSEWAV"[rng() % 21];
            break;
          case 2:
            m.erase(at, 1 + rng() % 8);
            break;
          default:
            m.insert(at, 1 + rng() % 3, ",9."[rng() % 3]);
            break;
        }
        if (m.empty()) m = "$";
      }
      check(m);
      // The same mutation without checksum: the field decoders see it all.
      const std::size_t star = m.find('*');
      if (star != std::string::npos) check(m.substr(0, star));
    }
  }
  for (int k = 0; k < 20000; ++k) {  // random bytes, often starting like a sentence
    std::string r(rng() % 140, '\0');
    for (char& c : r) c = static_cast<char>(rng() % 256);
    if (k % 2 == 0) r = "$GP" + std::string(1, "GRVN"[rng() % 4]) + r;
    check(r);
  }
  (void)assembler.Flush();
  EXPECT_GT(ok, 0);  // some mutations survive (e.g. digit changes without checksum)
  EXPECT_GT(assembler.stats().rejected, 0);
}

// ---------------------------------------------------------------- splitter

TEST(SentenceSplitter, CutsStreams) {
  std::vector<std::string> out;
  SentenceSplitter sp;
  auto on = [&out](std::string_view s) { out.emplace_back(s); };
  sp.Feed("junk\x01\x02$GPGSV,1,1,00*79\r\n$GPG", on);
  sp.Feed("SV,1,1,00*79\n\n\r$GPGGA,030130$GPGLL,2638.1728,N,08011.3893,W,030131.000,A,A*41\r\n",
          on);
  sp.Feed("r$GPRMC,175804,V,5125.8697,N,00524.2288,E,0.0000,0.000,200610,,*30\r", on);
  sp.Feed("$GPTXT,unterminated", on);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0], "$GPGSV,1,1,00*79");
  EXPECT_EQ(out[1], "$GPGSV,1,1,00*79");
  EXPECT_EQ(out[2], "$GPGLL,2638.1728,N,08011.3893,W,030131.000,A,A*41");
  EXPECT_EQ(out[3], "$GPRMC,175804,V,5125.8697,N,00524.2288,E,0.0000,0.000,200610,,*30");
  sp.Finish(on);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[4], "$GPTXT,unterminated");
  EXPECT_GT(sp.skipped_bytes(), 0);
  for (const std::string& s : out) EXPECT_LE(s.size(), kMaxSentenceLength);
}

TEST(SentenceSplitter, DropsOverlongCandidates) {
  std::vector<std::string> out;
  SentenceSplitter sp;
  auto on = [&out](std::string_view s) { out.emplace_back(s); };
  sp.Feed("$GPTXT," + std::string(500, 'a') + "\n$GPGSV,1,1,00*79\n", on);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], "$GPGSV,1,1,00*79");
  sp.Feed("$GPTXT," + std::string(500, 'a'), on);
  sp.Finish(on);
  EXPECT_EQ(out.size(), 1u);
}

// ---------------------------------------------------------------- FixAssembler

// Feeds lines at 10 ms spacing; returns every epoch emitted, Flush included.
std::vector<EpochFix> Assemble(const std::vector<std::string>& lines,
                               FixAssembler* assembler = nullptr) {
  FixAssembler local;
  FixAssembler& a = assembler != nullptr ? *assembler : local;
  std::vector<EpochFix> out;
  int64_t t_ns = 1'000'000'000;
  for (const std::string& l : lines) {
    if (auto e = a.AddLine(l, t_ns)) out.push_back(*e);
    t_ns += 10'000'000;
  }
  if (auto e = a.Flush()) out.push_back(*e);
  return out;
}

TEST(FixAssembler, EpochsDelimitedByUtcTime) {
  const std::vector<EpochFix> epochs = Assemble({
      "$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D",
      "$GPGSA,A,3,17,28,06,01,30,20,26,13,,,,,1.8,1.1,1.5*33",
      "$GPRMC,030719.000,A,3747.0873,S,17518.8938,E,0.69,181.39,311214,,,A*7D",
      "$GPGGA,030720.000,3747.0875,S,17518.8938,E,1,08,1.1,59.8,M,23.7,M,,0000*70",
      "$GPGSA,A,3,17,28,06,01,30,20,26,13,,,,,1.8,1.1,1.5*33",
      "$GPRMC,030720.000,A,3747.0875,S,17518.8938,E,1.15,181.39,311214,,,A*7B",
  });
  ASSERT_EQ(epochs.size(), 2u);
  const EpochFix& e = epochs[0];
  EXPECT_EQ(e.num_sentences, 3);
  EXPECT_EQ(e.utc_time_of_day_ns, Tod(3, 7, 19));
  EXPECT_EQ(*e.utc_date, (UtcDate{2014, 12, 31}));
  const GnssFix& f = e.fix;
  EXPECT_EQ(f.t_ns, 1'000'000'000);  // arrival of the epoch's first sentence
  EXPECT_TRUE(f.valid);
  EXPECT_NEAR(f.lat_deg, -37.784788333, 1e-9);
  EXPECT_NEAR(f.lon_deg, 175.314896667, 1e-9);
  EXPECT_NEAR(*f.alt_m, 59.9 + 23.7, 1e-9);  // above the ellipsoid
  EXPECT_EQ(f.hdop, 1.1);
  EXPECT_EQ(f.satellites_used, 8);
  EXPECT_FALSE(f.satellites_visible);  // no GSV this epoch
  EXPECT_NEAR(*f.speed_mps, 0.69 * kKnot, 1e-12);
  EXPECT_EQ(f.course_deg, 181.39);
  EXPECT_FALSE(f.accuracy_m);
  // 2014-12-31T03:07:19Z
  ASSERT_TRUE(f.utc_s);
  EXPECT_NEAR(*f.utc_s, 1419995239.0, 1e-6);
  EXPECT_EQ(epochs[1].fix.t_ns, 1'030'000'000);
  EXPECT_NEAR(epochs[1].fix.lat_deg, -(37 + 47.0875 / 60), 1e-12);
}

TEST(FixAssembler, MultiConstellationSatelliteCounts) {
  // u-blox ZED-F9P: GGA caps at 12, one GSA per system (NMEA 4.10 system
  // IDs), GSV per constellation and signal.
  const std::vector<EpochFix> epochs = Assemble({
      "$GNRMC,003956.00,A,4552.65403,S,17030.00668,E,0.025,,120419,,,A,V*07",
      "$GNVTG,,T,,M,0.025,N,0.045,K,A*3B",
      "$GNGGA,003956.00,4552.65403,S,17030.00668,E,1,12,0.64,14.2,M,1.8,M,,*56",
      "$GNGSA,A,3,13,16,21,15,10,29,27,20,,,,,1.05,0.64,0.83,1*03",
      "$GNGSA,A,3,82,66,81,,,,,,,,,,1.05,0.64,0.83,2*0C",
      "$GNGSA,A,3,07,12,33,,,,,,,,,,1.05,0.64,0.83,3*0A",
      "$GNGSA,A,3,13,12,22,19,08,21,,,,,,,1.05,0.64,0.83,4*0B",
      "$GPGSV,3,1,12,05,06,110,19,10,24,284,34,13,37,124,29,15,63,083,11,1*60",
      "$GPGSV,3,2,12,16,11,248,10,20,52,273,34,21,79,231,30,24,07,045,,1*64",
      "$GPGSV,3,3,12,26,04,276,,27,15,218,31,29,24,004,13,30,00,159,,1*69",
      "$GPGSV,3,1,12,05,06,110,,10,24,284,,13,37,124,,15,63,083,,6*63",
      "$GPGSV,3,2,12,16,11,248,,20,52,273,,21,79,231,,24,07,045,,6*66",
      "$GPGSV,3,3,12,26,04,276,,27,15,218,29,29,24,004,,30,00,159,,6*65",
      "$GLGSV,3,1,10,65,53,144,,66,58,305,32,67,06,313,,72,09,137,,1*7A",
      "$GLGSV,3,2,10,73,06,174,,74,05,132,,81,64,223,35,82,13,214,33,1*7F",
      "$GLGSV,3,3,10,87,14,030,17,88,62,024,,1*74",
      "$GAGSV,3,1,09,02,00,179,,04,09,322,,07,11,134,11,11,09,227,,7*74",
      "$GAGSV,3,2,09,12,61,237,31,18,50,265,32,19,63,342,,26,11,044,,7*7B",
      "$GAGSV,3,3,09,33,62,034,08,7*41",
      "$GBGSV,3,1,10,01,29,321,,03,12,292,,04,37,345,,08,49,229,27,1*7D",
      "$GBGSV,3,2,10,10,00,282,,12,66,330,23,13,23,233,17,19,28,123,16,1*7F",
      "$GBGSV,3,3,10,21,41,301,35,22,82,135,17,1*7E",
      "$GNGLL,4552.65403,S,17030.00668,E,003956.00,A,A*6C",
      "$GNGST,003956.00,235111,,,,2.3,3.5,4.0*46",
      "$GNZDA,003956.00,12,04,2019,00,00*7C",
  });
  ASSERT_EQ(epochs.size(), 1u);
  const GnssFix& f = epochs[0].fix;
  EXPECT_EQ(f.satellites_used, 20);     // 8 GPS + 3 GLONASS + 3 Galileo + 6 BeiDou, > GGA's 12
  EXPECT_EQ(f.satellites_visible, 41);  // 12 + 10 + 9 + 10; L2 signals not double counted
  EXPECT_EQ(f.hdop, 0.64);
  EXPECT_NEAR(f.lat_deg, -(45 + 52.65403 / 60), 1e-12);  // GGA's
  EXPECT_NEAR(*f.alt_m, 16.0, 1e-9);
  EXPECT_NEAR(*f.speed_mps, 0.025 * kKnot, 1e-12);
  EXPECT_FALSE(f.course_deg);              // empty in RMC
  EXPECT_EQ(epochs[0].num_sentences, 23);  // GST and ZDA are not decoded
}

TEST(FixAssembler, PerConstellationGgaAndGsaWithoutSystemId) {
  // SiRFstar V: GPGGA and GLGGA each count their own satellites; GNGSA
  // without system ID, GLONASS PRNs in 65-96.
  const std::vector<EpochFix> epochs = Assemble({
      "$GPGGA,020938.000,4404.1351,N,12118.8557,W,1,10,0.7,1123.8,M,-19.6,M,,0000*54",
      "$GLGGA,020938.000,4404.1351,N,12118.8557,W,1,05,0.7,1123.8,M,-19.6,M,,0000*4C",
      "$GNGSA,A,3,15,17,30,28,01,19,18,11,06,24,,,1.1,0.7,0.9*29",
      "$GNGSA,A,3,73,82,71,72,80,,,,,,,,1.1,0.7,0.9*27",
      "$GNRMC,020938.000,A,4404.1351,N,12118.8557,W,0.00,359.11,050219,,,A*64",
  });
  ASSERT_EQ(epochs.size(), 1u);
  EXPECT_EQ(epochs[0].fix.satellites_used, 15);
  EXPECT_EQ(epochs[0].fix.hdop, 0.7);
  EXPECT_NEAR(*epochs[0].fix.alt_m, 1123.8 - 19.6, 1e-9);
}

TEST(FixAssembler, HdopAndPositionPrecedence) {
  // GSA's HDOP wins over GGA's; GGA's position over RMC's and GLL's.
  const std::vector<EpochFix> epochs = Assemble({
      Nmea("GPGLL,4807.0000,N,01131.0000,E,123519,A,A"),
      Nmea("GPRMC,123519,A,4807.0100,N,01131.0100,E,1.0,90.0,230394,,,A"),
      Nmea("GPGGA,123519,4807.0200,N,01131.0200,E,1,08,0.9,545.4,M,,M,,"),
      Nmea("GPGSA,A,3,01,02,03,04,05,06,07,,,,,,1.5,0.85,1.2"),
      Nmea("GPVTG,45.0,T,,M,2.0,N,3.7,K,A"),
  });
  ASSERT_EQ(epochs.size(), 1u);
  const GnssFix& f = epochs[0].fix;
  EXPECT_NEAR(f.lat_deg, 48 + 7.02 / 60, 1e-12);
  EXPECT_EQ(f.hdop, 0.85);
  EXPECT_EQ(f.satellites_used, 8);                // GGA's 8 > GSA's 7
  EXPECT_EQ(f.alt_m, 545.4);                      // no geoid separation: the altitude field as is
  EXPECT_NEAR(*f.speed_mps, 1.0 * kKnot, 1e-12);  // RMC over VTG
  EXPECT_EQ(f.course_deg, 90.0);
  // Without GSA, GGA's HDOP; without GGA, RMC's position and VTG's speed.
  const std::vector<EpochFix> e2 = Assemble({
      Nmea("GPRMC,123519,A,4807.0100,N,01131.0100,E,,,230394,,,A"),
      Nmea("GPVTG,45.0,T,,M,2.0,N,3.7,K,A"),
      Nmea("GPGGA,123519,,,,,0,03,4.5,,M,,M,,"),
  });
  ASSERT_EQ(e2.size(), 1u);
  EXPECT_TRUE(e2[0].fix.valid);
  EXPECT_NEAR(e2[0].fix.lat_deg, 48 + 7.01 / 60, 1e-12);
  EXPECT_EQ(e2[0].fix.hdop, 4.5);
  EXPECT_NEAR(*e2[0].fix.speed_mps, 2.0 * kKnot, 1e-12);
  EXPECT_EQ(e2[0].fix.course_deg, 45.0);
  EXPECT_FALSE(e2[0].fix.alt_m);
}

TEST(FixAssembler, UtcSecondsAcrossTheEndOfFebruary) {
  // RMC's date and time as Unix seconds: the civil calendar's leap day and
  // the days of January and February counted in the year before March.
  const struct {
    const char* time;
    const char* date;
    double unix_s;
  } cases[] = {
      {"120000", "290224", 1709208000.0},  // 2024-02-29 12:00
      {"000000", "010324", 1709251200.0},  // 2024-03-01, a day later than without the leap day
      {"000000", "280223", 1677542400.0},  // 2023-02-28
      {"000000", "010100", 946684800.0},   // 2000-01-01
  };
  for (const auto& c : cases) {
    const std::vector<EpochFix> e = Assemble({Nmea(
        std::string("GPRMC,") + c.time + ",A,4807.0100,N,01131.0100,E,,," + c.date + ",,,A")});
    ASSERT_EQ(e.size(), 1u) << c.date;
    ASSERT_TRUE(e[0].fix.utc_s) << c.date;
    EXPECT_DOUBLE_EQ(*e[0].fix.utc_s, c.unix_s) << c.date;
  }
}

TEST(FixAssembler, AWholeReceiverCountOfAnUnknownTalkerWinsOverTheSum) {
  // A talker that names no constellation (here IN, an integrated
  // navigation system) counts the receiver's satellites as a whole, like GN:
  // its 12 is the count, not 12 plus GPGGA's 8.
  const std::vector<EpochFix> epochs = Assemble({
      Nmea("GPGGA,123519,4807.0200,N,01131.0200,E,1,08,0.9,545.4,M,,M,,"),
      Nmea("INGGA,123519,4807.0200,N,01131.0200,E,1,12,0.9,545.4,M,,M,,"),
  });
  ASSERT_EQ(epochs.size(), 1u);
  EXPECT_EQ(epochs[0].fix.satellites_used, 12);
}

TEST(FixAssembler, NullFix) {
  const std::vector<EpochFix> epochs = Assemble({
      "$GPRMC,030851.00,V,,,,,,,100806,,,N*7D",
      "$GPVTG,,,,,,,,,N*30",
      "$GPGGA,030851.00,,,,,0,03,9.93,,,,,,*59",
      "$GPGSA,A,1,28,04,02,,,,,,,,,,9.98,9.93,1.00*06",
      "$GPGLL,,,,,030851.00,V,N*45",
      "$GPRMC,030852.00,V,,,,,,,100806,,,N*7E",
  });
  ASSERT_EQ(epochs.size(), 2u);
  const GnssFix& f = epochs[0].fix;
  EXPECT_FALSE(f.valid);
  EXPECT_EQ(f.lat_deg, 0.0);
  EXPECT_FALSE(f.alt_m);
  EXPECT_FALSE(f.speed_mps);
  EXPECT_EQ(f.hdop, 9.93);  // still reported
  EXPECT_EQ(f.satellites_used, 3);
  // GGA quality 0 next to an RMC that claims a fix: the RMC's position stands.
  const std::vector<EpochFix> e2 = Assemble({
      Nmea("GPGGA,123519,4807.038,N,01131.000,E,0,08,0.9,545.4,M,46.9,M,,"),
      Nmea("GPRMC,123519,V,4807.038,N,01131.000,E,0.0,0.0,230394,,,N"),
  });
  ASSERT_EQ(e2.size(), 1u);
  EXPECT_FALSE(e2[0].fix.valid);
}

TEST(FixAssembler, LeadingUntimedSentencesFormTheirOwnEpoch) {
  const std::vector<EpochFix> epochs = Assemble({
      "$GPGSV,3,3,10,28,13,265,15,31,08,100,*7E",
      "$GPRMC,102127.000,A,5129.0623,N,00632.2911,E,0.33,30.68,210211,,,A*51",
      "$GPGGA,102128.000,5129.0623,N,00632.2910,E,1,4,1.31,29.7,M,47.4,M,,*6D",
  });
  ASSERT_EQ(epochs.size(), 3u);
  EXPECT_FALSE(epochs[0].fix.valid);
  EXPECT_FALSE(epochs[0].utc_time_of_day_ns);
  EXPECT_EQ(epochs[0].fix.satellites_visible, 10);
  EXPECT_TRUE(epochs[1].fix.valid);
  EXPECT_FALSE(epochs[1].fix.satellites_visible);
  EXPECT_EQ(epochs[2].fix.satellites_used, 4);
}

TEST(FixAssembler, EmptyTimesSplitOnRepeat) {
  const std::vector<EpochFix> epochs = Assemble({
      "$GPGGA,,,,,,0,,,,M,,M,,*66",
      "$GPVTG,,T,,M,,N,,K,N*2C",
      "$GPGGA,,,,,,0,,,,M,,M,,*66",
      "$GPVTG,,T,,M,,N,,K,N*2C",
      "$GPGGA,,,,,,0,,,,M,,M,,*66",
  });
  EXPECT_EQ(epochs.size(), 3u);
  for (const EpochFix& e : epochs) EXPECT_FALSE(e.fix.valid);
  // The first time after empty ones: a repeated GGA still starts a new epoch.
  const std::vector<EpochFix> e2 = Assemble({
      "$GPGGA,,,,,,0,,,,M,,M,,*66",
      "$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D",
      "$GPRMC,030719.000,A,3747.0873,S,17518.8938,E,0.69,181.39,311214,,,A*7D",
  });
  ASSERT_EQ(e2.size(), 2u);
  EXPECT_FALSE(e2[0].fix.valid);
  EXPECT_TRUE(e2[1].fix.valid);
  EXPECT_EQ(e2[1].num_sentences, 2);
}

TEST(FixAssembler, LostGsvPartAndUndercountingHeader) {
  // Part 2 of 3 lost: the header's 12 stands.
  const std::vector<EpochFix> lost = Assemble({
      "$GPGGA,030721.000,3747.0876,S,17518.8934,E,1,08,1.1,60.1,M,23.7,M,,0000*7D",
      "$GPGSV,3,1,12,17,72,207,32,28,59,095,31,06,35,347,25,01,29,132,23*7B",
      "$GPGSV,3,3,12,11,12,132,04,08,38,008,,02,35,348,,03,14,091,*73",
  });
  ASSERT_EQ(lost.size(), 1u);
  EXPECT_EQ(lost[0].fix.satellites_visible, 12);
  // The header says 10 but 12 are listed (eXplorist 210): 12.
  const std::vector<EpochFix> under = Assemble({
      "$GPGGA,200619.30,5313.2228,N,00634.4228,E,1,05,2.6,00000,M,,,,*2C",
      "$GPGSV,3,1,10,09,78,288,39,17,38,071,,05,34,230,45,26,33,163,39*77",
      "$GPGSV,3,2,10,29,26,162,,18,24,255,42,22,24,298,44,28,10,056,*75",
      "$GPGSV,3,3,10,14,09,319,,11,03,016,,136,27,157,,124,28,162,*71",
  });
  ASSERT_EQ(under.size(), 1u);
  EXPECT_EQ(under[0].fix.satellites_visible, 12);
}

TEST(FixAssembler, CountsWhatItCannotDecode) {
  FixAssembler a;
  const std::vector<EpochFix> epochs = Assemble(
      {
          "$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D",
          "$GPGGA,030720.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D",  // bad
          "$GPZDA,183531.00,23,12,2007,00,00*6C",
          "garbage",
          "$GPGGA,030721.000,3747.0876,S,17518.8934,E,1,08,1.1,60.1,M,23.7,M,,0000*7D",
      },
      &a);
  EXPECT_EQ(epochs.size(), 2u);  // rejected lines never end an epoch
  EXPECT_EQ(a.stats().decoded, 2);
  EXPECT_EQ(a.stats().unsupported, 1);
  EXPECT_EQ(a.stats().rejected, 2);
  EXPECT_EQ(a.stats().epochs, 2);
  EXPECT_EQ(a.stats().last_error.code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(a.Flush());
}

TEST(FixAssembler, ResetForgetsTheEpoch) {
  FixAssembler a;
  EXPECT_FALSE(
      a.AddLine("$GPGGA,030719.000,3747.0873,S,17518.8938,E,1,08,1.1,59.9,M,23.7,M,,0000*7D", 5));
  a.Reset();
  EXPECT_FALSE(a.Flush());
  EXPECT_FALSE(a.AddLine("$GPGSA,A,3,17,28,06,01,30,20,26,13,,,,,1.8,1.1,1.5*33", 7));
  const std::optional<EpochFix> e = a.Flush();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->fix.t_ns, 7);
  EXPECT_FALSE(e->fix.valid);
  EXPECT_EQ(e->fix.satellites_used, 8);
}

}  // namespace
}  // namespace seamnav::core::nmea
