#include "client/logs/ipin_log.h"
#include "client/logs/line_reader.h"

#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

namespace seamnav::logs {
namespace {

std::filesystem::path WriteTemp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("seamnav_" + name + "_" + std::to_string(::getpid()));
  std::ofstream(p) << text;
  return p;
}

TEST(IpinLog, ParsesEveryKnownLineType) {
  const auto p =
      WriteTemp("all",
                "% comment\n"
                "ACCE;0.0542;65093.5471;-1.01514;8.26000;6.21535;3\n"
                "ACCE;0.0580;65093.5672;0.22505;8.30788;8.50420;3\n"
                "GYRO;0.0536;65093.5461;-0.78496;-0.53878;0.09835;3\n"
                "MAGN;0.0527;65093.5402;-2.10000;-34.14000;-45.42000;0\n"
                "PRES;0.1198;65093.6620;976.2273;3\n"
                "LIGH;0.1220;65093.6677;349.0;3\n"
                "PROX;0.1300;65093.7000;8.0;3\n"
                "AHRS;0.0547;65093.5471;49.975651;11.576796;-16.530445;0.429;0.030;-0.087;3\n"
                "GNSS;0.9633;1686729678.0000;49.461269;11.111049;346.000;79.500;9.0;0.1;22;19\n"
                "GNSS;0.9732;1686729678.0000;49.461269;11.111049;346.000;79.500;9.0;0.1;22;19\n"
                "WIFI;1.0;2.0;ssid;00:11;2412;-70\n"
                "POSI;61.4235;1;49.461316433032;11.110964442580;0;100\n");
  std::vector<LogRecord> recs;
  IpinReadStats stats;
  ASSERT_TRUE(ReadIpinFile(
                  p, [&](const LogRecord& r) { recs.push_back(r); }, &stats)
                  .ok());
  ASSERT_EQ(recs.size(), 11u);
  const auto& a0 = std::get<core::AccelSample>(recs[0]);
  const auto& a1 = std::get<core::AccelSample>(recs[1]);
  EXPECT_EQ(a0.t_ns, 54'200'000);
  // Spacing from the sensor's own clock: 20.1 ms, not the app's 3.8 ms.
  EXPECT_EQ(a1.t_ns - a0.t_ns, 20'100'000);
  EXPECT_DOUBLE_EQ(a0.accel_mps2.y(), 8.26);
  EXPECT_DOUBLE_EQ(std::get<core::MagSample>(recs[3]).mag_uT.z(), -45.42);
  EXPECT_DOUBLE_EQ(std::get<core::PressureSample>(recs[4]).pressure_hPa, 976.2273);
  EXPECT_DOUBLE_EQ(std::get<core::LightSample>(recs[5]).lux, 349.0);
  EXPECT_DOUBLE_EQ(std::get<core::ProximitySample>(recs[6]).distance_cm, 8.0);
  EXPECT_DOUBLE_EQ(std::get<core::AttitudeSample>(recs[7]).yaw_deg, 16.530445);
  // GNSS;App;UTC;Lat;Lon;Alt;Bearing;Accuracy;Speed;SatInView;SatInUse: every
  // field decoded, each from its own column (the values are all distinct).
  const auto& fix = std::get<core::GnssFix>(recs[8]);
  EXPECT_TRUE(fix.valid);
  EXPECT_EQ(fix.t_ns, 963'300'000);
  EXPECT_DOUBLE_EQ(fix.lat_deg, 49.461269);
  EXPECT_DOUBLE_EQ(fix.lon_deg, 11.111049);
  ASSERT_TRUE(fix.alt_m.has_value());
  EXPECT_DOUBLE_EQ(*fix.alt_m, 346.0);
  ASSERT_TRUE(fix.course_deg.has_value());
  EXPECT_DOUBLE_EQ(*fix.course_deg, 79.5);
  ASSERT_TRUE(fix.accuracy_m.has_value());
  EXPECT_DOUBLE_EQ(*fix.accuracy_m, 9.0);
  ASSERT_TRUE(fix.speed_mps.has_value());
  EXPECT_DOUBLE_EQ(*fix.speed_mps, 0.1);
  ASSERT_TRUE(fix.satellites_visible.has_value());
  EXPECT_EQ(*fix.satellites_visible, 22);
  ASSERT_TRUE(fix.satellites_used.has_value());
  EXPECT_EQ(*fix.satellites_used, 19);
  ASSERT_TRUE(fix.utc_s.has_value());
  EXPECT_DOUBLE_EQ(*fix.utc_s, 1686729678.0);
  EXPECT_FALSE(fix.hdop.has_value());
  // POSI;Timestamp;Counter;Lat;Lon;Floor;Building (the counter is not kept).
  // WIFI;App;Sensor;SSID;BSSID;Frequency;RSS: the SSID is not read.
  const auto& wifi = std::get<WifiReading>(recs[9]);
  EXPECT_EQ(wifi.t_ns, 1'000'000'000);
  EXPECT_EQ(wifi.bssid, "00:11");
  EXPECT_EQ(wifi.frequency_mhz, 2412);
  EXPECT_DOUBLE_EQ(wifi.rssi_dbm, -70.0);
  const auto& truth = std::get<TruthPoint>(recs[10]);
  EXPECT_EQ(truth.t_ns, 61'423'500'000);
  EXPECT_DOUBLE_EQ(truth.lat_deg, 49.461316433032);
  EXPECT_DOUBLE_EQ(truth.lon_deg, 11.110964442580);
  EXPECT_EQ(truth.floor, 0);
  EXPECT_EQ(truth.building, 100);
  EXPECT_EQ(stats.gnss_duplicates, 1);
  EXPECT_EQ(stats.unknown_lines, 0);
  EXPECT_EQ(stats.comments, 1);
  std::filesystem::remove(p);
}

TEST(IpinLog, PosiAndGnssFieldsComeFromTheirOwnColumns) {
  // Every numeric column distinct, so a field read from its neighbour's
  // column shows; floor and building non-zero; a POSI without a building.
  auto reader = IpinReader::Open("/dev/null");
  ASSERT_TRUE(reader.ok());
  LogRecord rec;
  auto ok = reader->ParseLine("POSI;12.5;7;40.312345;-3.712345;-2;4", &rec);
  ASSERT_TRUE(ok.ok() && *ok);
  const auto& t = std::get<TruthPoint>(rec);
  EXPECT_EQ(t.t_ns, 12'500'000'000);
  EXPECT_DOUBLE_EQ(t.lat_deg, 40.312345);
  EXPECT_DOUBLE_EQ(t.lon_deg, -3.712345);
  EXPECT_EQ(t.floor, -2);
  EXPECT_EQ(t.building, 4);
  ok = reader->ParseLine("POSI;13.25;8;40.3;-3.7;3", &rec);
  ASSERT_TRUE(ok.ok() && *ok);
  EXPECT_EQ(std::get<TruthPoint>(rec).t_ns, 13'250'000'000);
  EXPECT_EQ(std::get<TruthPoint>(rec).floor, 3);
  EXPECT_EQ(std::get<TruthPoint>(rec).building, 0);

  // Found by fuzz/ipin_log: a POSI floor or building, or a GNSS satellite
  // count, beyond int's range was converted anyway (undefined behaviour); now
  // a malformed line.
  for (const char* line :
       {"POSI;61.4235;1;49.46;11;110964442580;0", "POSI;61.4235;1;49.46;11.11;0;1e10",
        "POSI;61.4235;1;49.46;11.11;-1001;0",
        "GNSS;0.97;1686729678.0;49.46;11.11;346.0;79.5;9.0;0.1;22319442580;0",
        "GNSS;0.97;1686729679.0;49.46;11.11;346.0;79.5;9.0;0.1;22;-1"}) {
    EXPECT_EQ(reader->ParseLine(line, &rec).status().code(), core::StatusCode::kInvalidArgument)
        << line;
  }
  ok = reader->ParseLine("GNSS;2.75;1686729700.5;-33.5;151.25;12.5;271.5;4.5;1.25;30;11", &rec);
  ASSERT_TRUE(ok.ok() && *ok);
  const auto& fix = std::get<core::GnssFix>(rec);
  EXPECT_TRUE(fix.valid);
  EXPECT_EQ(fix.t_ns, 2'750'000'000);
  EXPECT_DOUBLE_EQ(fix.lat_deg, -33.5);
  EXPECT_DOUBLE_EQ(fix.lon_deg, 151.25);
  EXPECT_EQ(fix.alt_m, 12.5);
  EXPECT_EQ(fix.course_deg, 271.5);
  EXPECT_EQ(fix.accuracy_m, 4.5);
  EXPECT_EQ(fix.speed_mps, 1.25);
  EXPECT_EQ(fix.satellites_visible, 30);
  EXPECT_EQ(fix.satellites_used, 11);
  EXPECT_EQ(fix.utc_s, 1686729700.5);
  EXPECT_FALSE(fix.hdop.has_value());
}

TEST(IpinLog, MalformedLinesNameTheLineAndField) {
  const auto p = WriteTemp("bad",
                           "ACCE;0.1;1.0;1;2;3;3\n"
                           "ACCE;0.2;1.02;1;nan;3;3\n"
                           "GYRO;0.3;1.0;1\n"
                           "ACCE;0.3;1.04;1;2;3;3\n");
  // Lenient: skipped, counted, reported with line numbers; the rest is read.
  std::vector<LogRecord> recs;
  IpinReadStats stats;
  std::vector<LogWarning> warnings;
  ASSERT_TRUE(ReadIpinFile(
                  p, [&](const LogRecord& r) { recs.push_back(r); }, &stats, &warnings)
                  .ok());
  EXPECT_EQ(recs.size(), 2u);
  EXPECT_EQ(stats.malformed_lines, 2);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_EQ(warnings[0].line, 2);
  EXPECT_NE(warnings[0].message.find("line 2"), std::string::npos);
  EXPECT_NE(warnings[0].message.find("Y"), std::string::npos);
  EXPECT_NE(warnings[1].message.find("line 3"), std::string::npos);
  EXPECT_NE(warnings[1].message.find("needs 6 fields"), std::string::npos);
  // Strict: the first one is the error.
  IpinReaderOptions strict;
  strict.strict = true;
  const core::Status s = ReadIpinFile(
      p, [](const LogRecord&) {}, nullptr, nullptr, strict);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("line 2"), std::string::npos);
  std::filesystem::remove(p);
}

TEST(IpinLog, OlderFixFromAnotherProviderIsDropped) {
  const auto p = WriteTemp("fix",
                           "GNSS;16.9;1686729694.0;49.46;11.11;346;0;10;0.1;23;21\n"
                           "GNSS;17.2;1686729675.443;49.46;11.11;346;0;12;0.1;23;21\n"
                           "GNSS;17.9;1686729695.0;49.46;11.11;346;0;10;0.1;23;21\n");
  int fixes = 0;
  ASSERT_TRUE(ReadIpinFile(p, [&](const LogRecord&) { ++fixes; }).ok());
  EXPECT_EQ(fixes, 2);
  std::filesystem::remove(p);
}

TEST(IpinLog, NumbersParseExactlyAsStrtod) {
  auto reader = IpinReader::Open("/dev/null");
  ASSERT_TRUE(reader.ok());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-2000.0, 2000.0);
  for (int i = 0; i < 20000; ++i) {
    char x[40], y[40], z[40];
    std::snprintf(x, sizeof x, "%.5f", u(rng));
    std::snprintf(y, sizeof y, "%.1f", u(rng) * 1e3);
    std::snprintf(z, sizeof z, "%.3e", u(rng));  // exponent form: the slow path
    const std::string line =
        std::string("MAGN;1.5;") + std::to_string(100 + i) + ";" + x + ";" + y + ";" + z + ";3";
    LogRecord rec;
    auto ok = reader->ParseLine(line, &rec);
    ASSERT_TRUE(ok.ok() && *ok) << line;
    const auto& m = std::get<core::MagSample>(rec);
    ASSERT_EQ(m.mag_uT.x(), std::strtod(x, nullptr)) << x;
    ASSERT_EQ(m.mag_uT.y(), std::strtod(y, nullptr)) << y;
    ASSERT_EQ(m.mag_uT.z(), std::strtod(z, nullptr)) << z;
  }
  LogRecord rec;
  EXPECT_FALSE(reader->ParseLine("ACCE;1;2;1.2.3;0;0;3", &rec).ok());
  EXPECT_FALSE(reader->ParseLine("ACCE;1;2;-;0;0;3", &rec).ok());
  EXPECT_FALSE(reader->ParseLine("ACCE;1;2;inf;0;0;3", &rec).ok());
  EXPECT_TRUE(reader->ParseLine("ACCE;1;2;+1.5;-.5;7.;3", &rec).ok());
}

TEST(IpinLog, MissingFileIsNotFound) {
  auto r = IpinReader::Open("/nonexistent/log.txt");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), core::StatusCode::kNotFound);
}

// Every line comes back whole wherever the reader's chunks (4 KiB growing to
// 1 MiB) split it: short and empty lines, lines longer than a chunk, a BOM
// only stripped once, a last line without its newline.
TEST(LineReader, LinesAcrossChunkBoundariesComeBackWhole) {
  std::mt19937 rng(7);
  std::vector<std::string> lines;
  std::string text = "\xEF\xBB\xBF";
  size_t total = 0;
  while (total < (5u << 20)) {
    const int kind = static_cast<int>(rng() % 100);
    const size_t len = kind == 0 ? (1u << 20) + rng() % (2u << 20) : kind < 10 ? 0 : rng() % 300;
    std::string line(len, 'x');
    for (auto& c : line) c = static_cast<char>('a' + rng() % 26);
    total += line.size() + 1;
    text += line + "\n";
    lines.push_back(std::move(line));
  }
  lines.push_back("\xEF\xBB\xBFlast");  // not at the start: kept
  text += lines.back();
  const auto p = WriteTemp("chunks", text);
  auto reader = LineReader::Open(p, /*strip_bom=*/true);
  ASSERT_NE(reader, nullptr);
  std::string_view line;
  size_t n = 0;
  while (reader->Next(&line)) {
    ASSERT_LT(n, lines.size());
    ASSERT_EQ(line, lines[n]) << "line " << n;
    ++n;
  }
  EXPECT_EQ(n, lines.size());
  EXPECT_FALSE(reader->error());
  std::remove(p.c_str());
}

}  // namespace
}  // namespace seamnav::logs
