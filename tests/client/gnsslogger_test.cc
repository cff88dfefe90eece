// `seamnav replay --format gnsslogger`: the GnssLogger reader on excerpts of
// real logs (tests/fixtures/gnsslogger), header-driven columns, malformed
// lines, OrientationDeg, NMEA, and a simulated walk written as a GnssLogger
// log and replayed through the same path as `seamnav replay` (in process and
// with the command), scored against the simulator's truth beside the same
// walk replayed from its native recording. Nothing here needs ../shared.
#include "client/logs/gnsslogger_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "client/replay.h"
#include "client/sim/campus.h"
#include "client/sim/route.h"
#include "client/sim/simulator.h"
#include "client/simulate.h"
#include "proto/wire/convert.h"
#include "tests/util/files.h"

namespace seamnav {
namespace {

using logs::GnssLoggerKind;
using logs::GnssLoggerReadStats;
using logs::GnssLoggerRecord;
using logs::LogWarning;
using testing::ReadAll;

const std::filesystem::path kFixtures =
    std::filesystem::path(SEAMNAV_SOURCE_DIR) / "tests" / "fixtures" / "gnsslogger";

std::filesystem::path TempRoot() {
  return std::filesystem::temp_directory_path() /
         ("seamnav_gnsslogger_" + std::to_string(::getpid()));
}

std::filesystem::path Temp(const std::string& name) {
  std::filesystem::create_directories(TempRoot());
  return TempRoot() / name;
}

// The written logs and tracks go when the tests end.
class RemoveTemp : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(TempRoot(), ec);
  }
};
const auto* const kRemoveTemp = ::testing::AddGlobalTestEnvironment(new RemoveTemp);

std::filesystem::path WriteText(const std::string& name, const std::string& text) {
  const auto p = Temp(name);
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string l;
  while (std::getline(ss, l)) out.push_back(l);
  return out;
}

std::vector<std::string> SplitCommas(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t c = line.find(',', start);
    out.push_back(line.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) return out;
    start = c + 1;
  }
}

struct Read {
  std::vector<GnssLoggerRecord> records;
  GnssLoggerReadStats stats;
  std::vector<LogWarning> warnings;
  logs::GnssLoggerStreams streams;
};

Read ReadFile(const std::filesystem::path& p, const logs::GnssLoggerReaderOptions& o = {}) {
  Read r;
  auto reader = logs::GnssLoggerReader::Open(p, o);
  EXPECT_TRUE(reader.ok()) << reader.status().ToString();
  if (!reader.ok()) return r;
  GnssLoggerRecord rec;
  while (true) {
    auto more = reader->Next(&rec);
    EXPECT_TRUE(more.ok()) << more.status().ToString();
    if (!more.ok() || !*more) break;
    r.records.push_back(rec);
  }
  r.stats = reader->stats();
  r.warnings = reader->warnings();
  r.streams = reader->streams();
  return r;
}

// A record as text, exactly (for comparing two reads).
std::string Describe(const GnssLoggerRecord& rec) {
  char buf[512];
  auto v3 = [&](const char* kind, int64_t t, const Eigen::Vector3d& v) {
    std::snprintf(buf, sizeof buf, "%s %lld %.17g %.17g %.17g", kind, static_cast<long long>(t),
                  v.x(), v.y(), v.z());
    return std::string(buf);
  };
  return std::visit(
      [&](const auto& r) -> std::string {
        using T = std::decay_t<decltype(r)>;
        if constexpr (std::is_same_v<T, core::AccelSample>) {
          return v3("accel", r.t_ns, r.accel_mps2);
        } else if constexpr (std::is_same_v<T, core::GyroSample>) {
          return v3("gyro", r.t_ns, r.gyro_radps);
        } else if constexpr (std::is_same_v<T, core::MagSample>) {
          std::string s = v3(r.uncalibrated ? "mag_uncal" : "mag", r.t_ns, r.mag_uT);
          if (r.bias_uT) s += " bias " + v3("", 0, *r.bias_uT);
          return s;
        } else if constexpr (std::is_same_v<T, core::AttitudeSample>) {
          std::snprintf(buf, sizeof buf, "attitude %lld %.17g %.17g %.17g",
                        static_cast<long long>(r.t_ns), r.yaw_deg, r.pitch_deg, r.roll_deg);
          return buf;
        } else if constexpr (std::is_same_v<T, core::GnssFix>) {
          std::snprintf(buf, sizeof buf, "fix %lld %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g",
                        static_cast<long long>(r.t_ns), r.valid, r.lat_deg, r.lon_deg,
                        r.alt_m.value_or(-1e9), r.accuracy_m.value_or(-1e9),
                        r.speed_mps.value_or(-1e9), r.course_deg.value_or(-1e9),
                        r.utc_s.value_or(-1e9));
          return buf;
        } else {
          return "nmea " + std::to_string(r.t_ns) + " " + r.sentence;
        }
      },
      rec);
}

std::vector<std::string> Describe(const std::vector<GnssLoggerRecord>& recs) {
  std::vector<std::string> out;
  for (const auto& r : recs) out.push_back(Describe(r));
  return out;
}

// ------------------------------------------------------------ the fixtures

TEST(GnssLoggerLog, ReadsAV3LogWithUncalibratedSensorsAndGpsFixes) {
  const Read r = ReadFile(kFixtures / "pixel7_v3.txt");
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front().message;
  EXPECT_EQ(r.streams.version, "v3.0.6.4");
  EXPECT_TRUE(r.streams.uncalibrated_accel);
  EXPECT_TRUE(r.streams.uncalibrated_gyro);
  EXPECT_TRUE(r.streams.uncalibrated_mag);
  EXPECT_TRUE(r.streams.gps_fixes);
  EXPECT_TRUE(r.streams.sensor_clock);
  // UncalMag, UncalGyro, UncalAccel, OrientationDeg, five GPS fixes, UncalMag.
  ASSERT_EQ(r.records.size(), 10u);

  const auto& mag = std::get<core::MagSample>(r.records[0]);
  EXPECT_EQ(mag.t_ns, 16118834125931);  // elapsedRealtimeNanos, exactly
  EXPECT_TRUE(mag.uncalibrated);
  EXPECT_DOUBLE_EQ(mag.mag_uT.x(), -54.1436);
  EXPECT_DOUBLE_EQ(mag.mag_uT.z(), -147.3638);
  ASSERT_TRUE(mag.bias_uT.has_value());
  EXPECT_DOUBLE_EQ(mag.bias_uT->y(), -76.57953);
  // uT: the calibrated field (raw - bias) is Earth-sized (Stanford: ~48 uT).
  EXPECT_NEAR((mag.mag_uT - *mag.bias_uT).norm(), 48.0, 10.0);

  const auto& gyro = std::get<core::GyroSample>(r.records[1]);
  EXPECT_EQ(gyro.t_ns, 16118836475732);
  EXPECT_DOUBLE_EQ(gyro.gyro_radps.x(), -0.06261369);  // rad/s, as logged (drift not removed)
  const auto& accel = std::get<core::AccelSample>(r.records[2]);
  EXPECT_EQ(accel.t_ns, 16118836475732);
  EXPECT_DOUBLE_EQ(accel.accel_mps2.z(), 9.886545);
  EXPECT_NEAR(accel.accel_mps2.norm(), 9.8, 0.2);  // m/s^2: gravity at rest

  // "OrientationDeg,1699400576750,16118836475732,245.0,0.0,-2.0": yaw, roll, pitch.
  const auto& att = std::get<core::AttitudeSample>(r.records[3]);
  EXPECT_EQ(att.t_ns, 16118836475732);
  EXPECT_DOUBLE_EQ(att.yaw_deg, 245.0);
  EXPECT_DOUBLE_EQ(att.roll_deg, 0.0);
  EXPECT_DOUBLE_EQ(att.pitch_deg, -2.0);

  const auto& fix = std::get<core::GnssFix>(r.records[4]);
  EXPECT_TRUE(fix.valid);
  EXPECT_EQ(fix.t_ns, 16124559129000);
  EXPECT_DOUBLE_EQ(fix.lat_deg, 37.4265079783);
  EXPECT_DOUBLE_EQ(fix.lon_deg, -122.1737079613);
  EXPECT_DOUBLE_EQ(*fix.alt_m, 23.67296474531974);
  EXPECT_DOUBLE_EQ(*fix.accuracy_m, 4.2366138);
  ASSERT_TRUE(fix.speed_mps.has_value());  // SpeedMps "0.0": standing, and said so
  EXPECT_DOUBLE_EQ(*fix.speed_mps, 0.0);
  EXPECT_FALSE(fix.course_deg.has_value());  // empty BearingDegrees
  EXPECT_DOUBLE_EQ(*fix.utc_s, 1699400582.0);
  EXPECT_FALSE(fix.hdop.has_value());
  EXPECT_FALSE(fix.satellites_used.has_value());
  EXPECT_FALSE(std::get<core::GnssFix>(r.records[6]).course_deg.has_value());
  // Walking: speed and bearing each from its own column (SpeedMps 0.8924806,
  // BearingDegrees 201.09357; then 0.9455695 and 213.37006).
  const auto& walking = std::get<core::GnssFix>(r.records[7]);
  ASSERT_TRUE(walking.speed_mps.has_value());
  EXPECT_DOUBLE_EQ(*walking.speed_mps, 0.8924806);
  EXPECT_DOUBLE_EQ(*walking.course_deg, 201.09357);
  const auto& later = std::get<core::GnssFix>(r.records[8]);
  ASSERT_TRUE(later.speed_mps.has_value());
  ASSERT_TRUE(later.course_deg.has_value());
  EXPECT_DOUBLE_EQ(*later.speed_mps, 0.9455695);
  EXPECT_DOUBLE_EQ(*later.course_deg, 213.37006);
  EXPECT_EQ(std::get<core::GnssFix>(r.records[8]).t_ns, 16148559499000);
  EXPECT_EQ(std::get<core::MagSample>(r.records[9]).t_ns, 16151674020836);

  const auto& s = r.stats;
  EXPECT_EQ(s.records, 10);
  EXPECT_EQ(s.headers, 8);  // Fix, the six sensors and OrientationDeg set columns
  EXPECT_EQ(s.malformed_lines, 0);
  EXPECT_EQ(s.blank_lines, 1);
  EXPECT_EQ(s.other_copy_skipped, 3);  // Accel, Gyro, Mag: never both copies
  EXPECT_EQ(s.lines_of(GnssLoggerKind::kFix), 13);
  EXPECT_EQ(s.fixes_other_provider, 8);  // 5 FLP, 3 NLP
  EXPECT_EQ(s.fixes_utc_mapped, 0);
  EXPECT_EQ(s.lines_of(GnssLoggerKind::kRaw), 2);
  EXPECT_EQ(s.lines_of(GnssLoggerKind::kOrientationDeg), 1);
  EXPECT_EQ(s.unused_lines, 2);  // the Raw lines
  EXPECT_EQ(s.lines_of(GnssLoggerKind::kUncalMag), 2);
}

TEST(GnssLoggerLog, ReadsAV2LogWithCalibratedSensorsAndFixesOnTheUtcClock) {
  const Read r = ReadFile(kFixtures / "pixel4_v2.txt");
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front().message;
  EXPECT_EQ(r.streams.version, "v2.0.4.2");
  EXPECT_FALSE(r.streams.uncalibrated_accel);
  EXPECT_FALSE(r.streams.uncalibrated_gyro);
  EXPECT_FALSE(r.streams.uncalibrated_mag);
  ASSERT_EQ(r.records.size(), 11u);  // 9 sensor lines, 2 GPS fixes
  const auto& mag = std::get<core::MagSample>(r.records[2]);
  EXPECT_FALSE(mag.uncalibrated);  // Mag: calibrated by the phone
  EXPECT_FALSE(mag.bias_uT.has_value());
  EXPECT_DOUBLE_EQ(mag.mag_uT.y(), -48.203823);  // header "MagYmicroT"
  EXPECT_DOUBLE_EQ(std::get<core::GyroSample>(r.records[5]).gyro_radps.z(), -6.7132956e-4);
  // The fixes have no elapsedRealtimeNanos: UnixTimeMillis through the clock
  // offset of the latest sensor line (Mag at 1589494274747 ms, 19667842240365 ns).
  const int64_t offset_ns = 1589494274747LL * 1'000'000 - 19667842240365LL;
  const auto& fix = std::get<core::GnssFix>(r.records[9]);
  EXPECT_EQ(fix.t_ns, 1589494247000LL * 1'000'000 - offset_ns);
  EXPECT_DOUBLE_EQ(*fix.utc_s, 1589494247.0);
  EXPECT_DOUBLE_EQ(*fix.accuracy_m, 3.790092);
  EXPECT_DOUBLE_EQ(*fix.alt_m, -32.830566);
  EXPECT_EQ(std::get<core::GnssFix>(r.records[10]).t_ns - fix.t_ns, 1'000'000'000);
  EXPECT_EQ(r.stats.fixes_utc_mapped, 2);
  EXPECT_EQ(r.stats.fixes_other_provider, 2);
  EXPECT_EQ(r.stats.lines_of(GnssLoggerKind::kStatus), 2);
  EXPECT_EQ(r.stats.unused_lines, 3);  // Status, Raw
  EXPECT_EQ(r.stats.other_copy_skipped, 0);
}

// ------------------------------------------------------- columns, variants

// The fixture with every parsed kind's columns (after the kind) reversed, in
// its header and in its lines.
std::string ReverseColumns(const std::string& text) {
  const std::vector<std::string> kinds = {"Fix",  "UncalAccel", "Accel", "UncalGyro",
                                          "Gyro", "UncalMag",   "Mag",   "OrientationDeg"};
  std::map<std::string, size_t> width;
  std::string out;
  for (const std::string& line : SplitLines(text)) {
    const bool header = line.rfind("# ", 0) == 0;
    std::vector<std::string> f = SplitCommas(header ? line.substr(2) : line);
    const bool parsed = std::find(kinds.begin(), kinds.end(), f[0]) != kinds.end();
    if (!parsed) {
      out += line + "\n";
      continue;
    }
    if (header) width[f[0]] = f.size();
    f.resize(std::max(f.size(), width[f[0]]));  // v3 Fix lines omit the last column
    std::reverse(f.begin() + 1, f.end());
    std::string joined = header ? "# " : "";
    for (size_t i = 0; i < f.size(); ++i) joined += (i ? "," : "") + f[i];
    out += joined + "\n";
  }
  return out;
}

TEST(GnssLoggerLog, ColumnsComeFromTheHeader) {
  const std::string text = ReadAll(kFixtures / "pixel7_v3.txt");
  const std::string reversed = ReverseColumns(text);
  ASSERT_NE(reversed, text);
  ASSERT_NE(reversed.find("# UncalMag,BiasZMicroT,BiasYMicroT"), std::string::npos);
  const Read want = ReadFile(kFixtures / "pixel7_v3.txt");
  const Read got = ReadFile(WriteText("reversed.txt", reversed));
  EXPECT_TRUE(got.warnings.empty()) << got.warnings.front().message;
  EXPECT_EQ(Describe(got.records), Describe(want.records));
  ASSERT_EQ(got.records.size(), 10u);
  ASSERT_NE(reversed.find("# OrientationDeg,pitchDeg,rollDeg,yawDeg"), std::string::npos);

  // Without the header the columns are the newest version's.
  std::string no_header;
  for (const auto& l : SplitLines(text)) {
    if (l.empty() || l[0] != '#') no_header += l + "\n";
  }
  const Read bare = ReadFile(WriteText("no_header.txt", no_header));
  EXPECT_EQ(Describe(bare.records), Describe(want.records));
  EXPECT_EQ(bare.stats.headers, 0);
  EXPECT_EQ(bare.streams.version, "");
  // ... which also read v2 lines, shorter as they are.
  std::string v2_bare;
  for (const auto& l : SplitLines(ReadAll(kFixtures / "pixel4_v2.txt"))) {
    if (l.empty() || l[0] != '#') v2_bare += l + "\n";
  }
  EXPECT_EQ(Describe(ReadFile(WriteText("v2_bare.txt", v2_bare)).records),
            Describe(ReadFile(kFixtures / "pixel4_v2.txt").records));

  // CR LF line ends, blank lines and a byte order mark change nothing.
  std::string crlf = "\xEF\xBB\xBF";
  for (const auto& l : SplitLines(text)) crlf += l + "\r\n\r\n";
  const Read dos = ReadFile(WriteText("crlf.txt", crlf));
  EXPECT_EQ(Describe(dos.records), Describe(want.records));
  EXPECT_EQ(dos.streams.version, "v3.0.6.4");
  EXPECT_TRUE(dos.warnings.empty()) << dos.warnings.front().message;

  // Older column names (GnssLogger v1.x Fix lines; no sensors: UTC time base).
  const Read v1 = ReadFile(
      WriteText("v1.txt",
                "# Fix,Provider,Latitude,Longitude,Altitude,Speed,Accuracy,(UTC)TimeInMs\n"
                "Fix,network,49.461,11.111,0.000000,0.000000,20.000000,1500000000500\n"
                "Fix,gps,49.461269,11.111049,346.000000,0.100000,9.000000,1500000001000\n"
                "Fix,gps,49.461269,11.111049,346.000000,0.100000,0.000000,1500000001000\n"));
  ASSERT_EQ(v1.records.size(), 1u);
  const auto& fix = std::get<core::GnssFix>(v1.records[0]);
  EXPECT_EQ(fix.t_ns, 1'500'000'001'000'000'000);
  EXPECT_DOUBLE_EQ(*fix.accuracy_m, 9.0);
  ASSERT_TRUE(fix.speed_mps.has_value());  // "Speed"
  EXPECT_DOUBLE_EQ(*fix.speed_mps, 0.1);
  EXPECT_FALSE(fix.course_deg.has_value());  // no bearing column in v1
  EXPECT_FALSE(v1.streams.sensor_clock);
  EXPECT_EQ(v1.stats.fixes_duplicate, 1);
  EXPECT_EQ(v1.stats.fixes_other_provider, 1);
}

TEST(GnssLoggerLog, AHeaderWithoutTheNeededColumnLeavesTheSensorToItsOtherCopy) {
  std::string text = ReadAll(kFixtures / "pixel7_v3.txt");
  const std::string good = "UncalGyroXRadPerSec,UncalGyroYRadPerSec,UncalGyroZRadPerSec";
  const size_t at = text.find(good);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, good.size(), "UncalGyroXDegPerSec,UncalGyroYDegPerSec,UncalGyroZDegPerSec");
  const Read r = ReadFile(WriteText("deg.txt", text));
  EXPECT_FALSE(r.streams.uncalibrated_gyro);
  EXPECT_TRUE(r.streams.uncalibrated_accel);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].message.find("line 13: UncalGyro header has no UncalGyroXRadPerSec "
                                       "column"),
            std::string::npos)
      << r.warnings[0].message;
  ASSERT_EQ(r.records.size(), 10u);
  const auto& gyro = std::get<core::GyroSample>(r.records[2]);  // the Gyro line instead
  EXPECT_DOUBLE_EQ(gyro.gyro_radps.z(), 0.036651913);
}

// ------------------------------------------------------------- bad lines

TEST(GnssLoggerLog, MalformedLinesAreReportedWithTheirLineAndFieldAndSkipped) {
  auto lines = SplitLines(ReadAll(kFixtures / "pixel7_v3.txt"));
  // 1-based line numbers of the fixture's first UncalGyro and GPS Fix lines.
  const size_t gyro_line = 32, fix_line = 38;
  ASSERT_EQ(lines[gyro_line - 1].rfind("UncalGyro,", 0), 0u);
  ASSERT_EQ(lines[fix_line - 1].rfind("Fix,GPS,", 0), 0u);
  lines[gyro_line - 1] =
      "UncalGyro,1699400576750,16118836475732,-0.06261369,abc,0.036651913,-0.002,-0.003,-0.001";
  lines[fix_line - 1] = "Fix,GPS,37.4265079783";
  lines.insert(lines.begin() + 34, ",,,");  // line 35
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  const auto path = WriteText("bad.txt", text);

  const Read r = ReadFile(path);
  ASSERT_EQ(r.records.size(), 8u);  // the two bad records are skipped, reading goes on
  EXPECT_EQ(r.stats.malformed_lines, 3);
  ASSERT_EQ(r.warnings.size(), 3u);
  EXPECT_EQ(r.warnings[0].line, 32);
  EXPECT_EQ(r.warnings[0].message,
            "line 32: UncalGyro field 4 (UncalGyroYRadPerSec) is not a finite number: 'abc'");
  EXPECT_EQ(r.warnings[1].message, "line 35: no record kind before the first comma");
  EXPECT_EQ(r.warnings[2].message,
            "line 39: Fix field 3 (LongitudeDegrees) is missing: the line has 3 fields");

  // Strict: the first one is the error.
  logs::GnssLoggerReaderOptions strict;
  strict.strict = true;
  auto reader = logs::GnssLoggerReader::Open(path, strict);
  ASSERT_TRUE(reader.ok());
  GnssLoggerRecord rec;
  core::StatusOr<bool> more = true;
  while (more.ok() && *more) more = reader->Next(&rec);
  ASSERT_FALSE(more.ok());
  EXPECT_NE(more.status().message().find("line 32: UncalGyro field 4"), std::string::npos);

  // The replay says the same and goes on.
  client::ReplayOptions o;
  o.format = client::LogFormat::kGnssLogger;
  o.input = path;
  auto s = client::ReplayOffline(o, [](const core::NavUpdate&) {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->records, 8);
  ASSERT_GE(s->warnings.size(), 3u);
  EXPECT_EQ(s->warnings[0], r.warnings[0].message);

  EXPECT_EQ(logs::GnssLoggerReader::Open(Temp("absent.txt")).status().code(),
            core::StatusCode::kNotFound);
}

// -------------------------------------------------------- OrientationDeg

// GnssLogger v3's header line for it (LOGGING_FORMAT.md): yaw, roll, pitch.
constexpr const char* kOrientationHeader =
    "# OrientationDeg,utcTimeMillis,elapsedRealtimeNanos,yawDeg,rollDeg,pitchDeg\n";

TEST(GnssLoggerLog, OrientationDegLinesBecomeAttitudeSamples) {
  // The first line is LOGGING_FORMAT.md's sample.
  const std::string text = std::string("#\n") + kOrientationHeader +
                           "#\n"
                           "OrientationDeg,1663164669209,65972073175160,201.0,-5.0,-52.0\n"
                           "OrientationDeg,1663164669259,65972123180000,359.5,12.25,-88.0\n";
  const Read r = ReadFile(WriteText("orientation.txt", text));
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front().message;
  ASSERT_EQ(r.records.size(), 2u);
  const auto& a = std::get<core::AttitudeSample>(r.records[0]);
  EXPECT_EQ(a.t_ns, 65972073175160);   // elapsedRealtimeNanos, exactly
  EXPECT_DOUBLE_EQ(a.yaw_deg, 201.0);  // Android's azimuth: clockwise from magnetic north
  EXPECT_DOUBLE_EQ(a.pitch_deg, -52.0);
  EXPECT_DOUBLE_EQ(a.roll_deg, -5.0);
  const auto& b = std::get<core::AttitudeSample>(r.records[1]);
  EXPECT_EQ(b.t_ns, 65972123180000);
  EXPECT_DOUBLE_EQ(b.yaw_deg, 359.5);
  EXPECT_DOUBLE_EQ(b.pitch_deg, -88.0);
  EXPECT_DOUBLE_EQ(b.roll_deg, 12.25);
  EXPECT_EQ(r.stats.records, 2);
  EXPECT_EQ(r.stats.headers, 1);
  EXPECT_EQ(r.stats.lines_of(GnssLoggerKind::kOrientationDeg), 2);
  EXPECT_EQ(r.stats.unused_lines, 0);  // read, not skipped
  EXPECT_EQ(r.stats.malformed_lines, 0);
  EXPECT_TRUE(r.streams.sensor_clock);

  // Columns by name: another order and an extra column read the same.
  const Read reordered = ReadFile(
      WriteText("orientation_reordered.txt",
                "# OrientationDeg,utcTimeMillis,elapsedRealtimeNanos,pitchDeg,rollDeg,yawDeg,"
                "CalibrationAccuracy\n"
                "OrientationDeg,1663164669209,65972073175160,-52.0,-5.0,201.0,3\n"));
  ASSERT_EQ(reordered.records.size(), 1u);
  EXPECT_EQ(Describe(reordered.records[0]), Describe(r.records[0]));

  // Like the other sensor lines, they give the UTC offset NMEA times go through
  // (the latest line's: 1663164669259 ms at 65972123180000 ns).
  const Read nmea = ReadFile(WriteText(
      "orientation_nmea.txt",
      text + "NMEA,$GPGGA,175553.00,2207.263271,S,05124.533248,W,1,12,0.8,438.0,M,0.0,M,,*5A,"
             "1663164669309\n"));
  ASSERT_EQ(nmea.records.size(), 3u);
  EXPECT_EQ(std::get<logs::NmeaRecord>(nmea.records[2]).t_ns, 65972123180000 + 50'000'000);

  // Through the replay: the angles in the batches' attitude series.
  client::ReplayOptions o;
  o.format = client::LogFormat::kGnssLogger;
  o.input = Temp("orientation.txt");
  std::vector<float> yaw;
  auto s = client::ReadLogBatches(o, [&](v1::SensorBatch batch) {
    for (float y : batch.attitude_deg().yaw_deg()) yaw.push_back(y);
    return core::Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->records, 2);
  EXPECT_EQ(yaw, (std::vector<float>{201.0f, 359.5f}));
}

TEST(GnssLoggerLog, MalformedOrientationDegLinesNameTheField) {
  const std::string text =
      std::string(kOrientationHeader) +
      "OrientationDeg,1663164669209,65972073175160,201.0,-5.0,-52.0\n"   // line 2
      "OrientationDeg,1663164669259,65972123180000,north,-5.0,-52.0\n"   // line 3
      "OrientationDeg,1663164669309,65972173180000,201.0,-5.0\n"         // line 4
      "OrientationDeg,1663164669359,65972223180000,201.0,-5.0,-252.0\n"  // line 5
      "OrientationDeg,1663164669409,,201.0,-5.0,-52.0\n"                 // line 6
      "OrientationDeg,1663164669459,65972323180000,202.0,-4.0,-51.0\n";  // line 7
  const auto path = WriteText("orientation_bad.txt", text);
  const Read r = ReadFile(path);
  ASSERT_EQ(r.records.size(), 2u);  // the bad lines are skipped, reading goes on
  EXPECT_EQ(std::get<core::AttitudeSample>(r.records[1]).t_ns, 65972323180000);
  EXPECT_EQ(r.stats.malformed_lines, 4);
  EXPECT_EQ(r.stats.lines_of(GnssLoggerKind::kOrientationDeg), 6);
  ASSERT_EQ(r.warnings.size(), 4u);
  EXPECT_EQ(r.warnings[0].line, 3);
  EXPECT_EQ(r.warnings[0].message,
            "line 3: OrientationDeg field 3 (yawDeg) is not a finite number: 'north'");
  EXPECT_EQ(r.warnings[1].message,
            "line 4: OrientationDeg field 5 (pitchDeg) is missing: the line has 5 fields");
  EXPECT_EQ(r.warnings[2].message,
            "line 5: OrientationDeg field 5 (pitchDeg) is outside [-180, 180] degrees");
  EXPECT_EQ(r.warnings[3].message,
            "line 6: OrientationDeg field 2 (elapsedRealtimeNanos) is empty");

  // Strict: the first one is the error.
  logs::GnssLoggerReaderOptions strict;
  strict.strict = true;
  auto reader = logs::GnssLoggerReader::Open(path, strict);
  ASSERT_TRUE(reader.ok());
  GnssLoggerRecord rec;
  core::StatusOr<bool> more = true;
  while (more.ok() && *more) more = reader->Next(&rec);
  ASSERT_FALSE(more.ok());
  EXPECT_EQ(more.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(more.status().message(),
            "line 3: OrientationDeg field 3 (yawDeg) is not a finite number: 'north'");

  // A header without one of the angles makes the kind unusable: one warning,
  // its lines skipped and counted.
  const Read no_pitch =
      ReadFile(WriteText("orientation_no_pitch.txt",
                         "# OrientationDeg,utcTimeMillis,elapsedRealtimeNanos,yawDeg,rollDeg\n"
                         "OrientationDeg,1663164669209,65972073175160,201.0,-5.0\n"
                         "OrientationDeg,1663164669259,65972123180000,202.0,-5.0\n"));
  EXPECT_TRUE(no_pitch.records.empty());
  EXPECT_EQ(no_pitch.stats.unused_lines, 2);
  EXPECT_EQ(no_pitch.stats.malformed_lines, 0);
  ASSERT_EQ(no_pitch.warnings.size(), 1u);
  EXPECT_EQ(no_pitch.warnings[0].message,
            "line 1: OrientationDeg header has no pitchDeg column; its lines are skipped");
}

// ------------------------------------------------------------------ NMEA

constexpr const char* kSensorHeader =
    "# UncalAccel,utcTimeMillis,elapsedRealtimeNanos,UncalAccelXMps2,UncalAccelYMps2,"
    "UncalAccelZMps2,BiasXMps2,BiasYMps2,BiasZMps2\n";

TEST(GnssLoggerLog, NmeaLinesAreUsedOnlyWithoutGpsFixes) {
  const std::string gga =
      "$GPGGA,175553.00,2207.263271,S,05124.533248,W,1,12,0.8,438.0,M,0.0,M,,*5A";
  const std::string text =
      std::string(kSensorHeader) + "NMEA," + gga +
      ",1513187753149\n"
      "UncalAccel,1513187753000,5000000000,0.1,0.2,9.8,0.0,0.0,0.0\n"
      "NMEA,$GPRMC,175554.00,A,2207.263271,S,05124.533248,W,0.0,,131217,,,A*7F,"
      "1513187754149\n"
      "NMEA,GPGGA without a dollar,1513187755149\n"
      "NMEA,$GPGGA,1,2,3*00,soon\n";
  const Read r = ReadFile(WriteText("nmea.txt", text));
  ASSERT_EQ(r.records.size(), 3u);
  // UTC ms through the offset of the sensor line (found before it, too).
  const int64_t offset_ns = 1513187753000LL * 1'000'000 - 5'000'000'000;
  const auto& first = std::get<logs::NmeaRecord>(r.records[0]);
  EXPECT_EQ(first.sentence, gga);
  EXPECT_EQ(first.t_ns, 1513187753149LL * 1'000'000 - offset_ns);
  EXPECT_EQ(std::get<logs::NmeaRecord>(r.records[2]).t_ns, 6'149'000'000);
  ASSERT_EQ(r.warnings.size(), 2u);
  EXPECT_EQ(r.warnings[0].message,
            "line 5: NMEA sentence must start with '$': 'GPGGA without a dollar'");
  EXPECT_NE(r.warnings[1].message.find("line 6: NMEA timestamp"), std::string::npos);

  // Through the replay: sentences in the batches, no GnssFix.
  client::ReplayOptions o;
  o.format = client::LogFormat::kGnssLogger;
  o.input = Temp("nmea.txt");
  int nmea = 0, gnss = 0;
  auto s = client::ReadLogBatches(o, [&](v1::SensorBatch b) {
    nmea += b.nmea_size();
    gnss += b.gnss_size();
    return core::Status::Ok();
  });
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(nmea, 2);
  EXPECT_EQ(gnss, 0);

  // With a GPS Fix in the log the NMEA lines are the same epochs again: skipped.
  const Read both = ReadFile(WriteText(
      "nmea_fix.txt",
      text + "Fix,GPS,-22.1210545,-51.4088875,438.0,0.0,3.0,,1513187756000,,,6000000000,,0,,,\n"));
  ASSERT_EQ(both.records.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<core::GnssFix>(both.records[1]));
  EXPECT_EQ(both.stats.nmea_skipped, 4);
}

// ------------------------------------- a simulated walk as a GnssLogger log

constexpr int64_t kPeriodNs = 1'000'000'000;

struct GnssLoggerWalk {
  std::filesystem::path log;
  client::PreparedWalk native;  // the same walk as the native batches
  int64_t imu_lines = 0;        // UncalAccel + UncalGyro + UncalMag lines written
  int64_t copies = 0;           // Accel/Gyro/Mag lines written beside them
  int64_t fixes = 0;
  int64_t nmea = 0;
};

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// The simulator's phone written as GnssLogger v3 would: a header, every
// sensor twice (Uncal* and the calibrated copy), GPS Fix lines with the
// reported accuracy, NMEA and Status lines. Light, pressure and proximity
// have no GnssLogger kind and are left out.
GnssLoggerWalk WriteWalk(const std::string& route, uint64_t seed, bool with_fixes) {
  GnssLoggerWalk w;
  client::SimulateOptions so;
  so.route = route;
  so.seed = seed;
  auto prepared = client::PrepareWalk(so, /*door_start=*/false);
  EXPECT_TRUE(prepared.ok()) << prepared.status().ToString();
  w.native = std::move(*prepared);

  sim::SimOptions opt;
  opt.imu_rate_hz = so.imu_rate_hz;
  auto sim = sim::Simulator::Create(sim::DemoCampus(), sim::DemoRoute(route).value(), opt, seed);
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  w.log = Temp(route + (with_fixes ? "" : "_nmea") + "_gnss_log.txt");
  std::FILE* f = std::fopen(w.log.c_str(), "w");
  std::fputs(
      "#\n# Header Description:\n#\n# Version: v3.0.6.4 Platform: 14 Manufacturer: sim Model: "
      "seamnav\n#\n"
      "# UncalAccel,utcTimeMillis,elapsedRealtimeNanos,UncalAccelXMps2,UncalAccelYMps2,"
      "UncalAccelZMps2,BiasXMps2,BiasYMps2,BiasZMps2\n#\n"
      "# Accel,utcTimeMillis,elapsedRealtimeNanos,AccelXMps2,AccelYMps2,AccelZMps2\n#\n"
      "# UncalGyro,utcTimeMillis,elapsedRealtimeNanos,UncalGyroXRadPerSec,UncalGyroYRadPerSec,"
      "UncalGyroZRadPerSec,DriftXRadPerSec,DriftYRadPerSec,DriftZRadPerSec\n#\n"
      "# Gyro,utcTimeMillis,elapsedRealtimeNanos,GyroXRadPerSec,GyroYRadPerSec,GyroZRadPerSec\n#\n"
      "# UncalMag,utcTimeMillis,elapsedRealtimeNanos,UncalMagXMicroT,UncalMagYMicroT,"
      "UncalMagZMicroT,BiasXMicroT,BiasYMicroT,BiasZMicroT\n#\n"
      "# Mag,utcTimeMillis,elapsedRealtimeNanos,MagXMicroT,MagYMicroT,MagZMicroT\n#\n"
      "# Fix,Provider,LatitudeDegrees,LongitudeDegrees,AltitudeMeters,SpeedMps,AccuracyMeters,"
      "BearingDegrees,UnixTimeMillis,SpeedAccuracyMps,BearingAccuracyDegrees,"
      "elapsedRealtimeNanos,VerticalAccuracyMeters,MockLocation,NumberOfUsedSignals,"
      "VerticalSpeedAccuracyMps,SolutionType\n#\n",
      f);
  auto utc_ms = [&](int64_t t_ns) {
    return static_cast<long long>(std::llround(sim->UtcAt(t_ns) * 1e3));
  };
  auto vec = [&](const Eigen::Vector3d& v) {
    char b[128];
    std::snprintf(b, sizeof b, "%.9g,%.9g,%.9g", v.x(), v.y(), v.z());
    return std::string(b);
  };
  sim->Run(
      [&](const sim::Sample& s) {
        const long long t = static_cast<long long>(s.t_ns());
        switch (s.kind) {
          case sim::SampleKind::kAccel: {
            const auto& a = std::get<core::AccelSample>(s.data).accel_mps2;
            std::fprintf(f, "UncalAccel,%lld,%lld,%s,0.0,0.0,0.0\n", utc_ms(t), t, vec(a).c_str());
            std::fprintf(f, "Accel,%lld,%lld,%s\n", utc_ms(t), t, vec(a).c_str());
            ++w.imu_lines;
            ++w.copies;
            break;
          }
          case sim::SampleKind::kGyro: {
            const auto& g = std::get<core::GyroSample>(s.data).gyro_radps;
            std::fprintf(f, "UncalGyro,%lld,%lld,%s,0.0,0.0,0.0\n", utc_ms(t), t, vec(g).c_str());
            std::fprintf(f, "Gyro,%lld,%lld,%s\n", utc_ms(t), t, vec(g).c_str());
            ++w.imu_lines;
            ++w.copies;
            break;
          }
          case sim::SampleKind::kMagUncalibrated: {
            const auto& m = std::get<core::MagSample>(s.data);
            std::fprintf(f, "UncalMag,%lld,%lld,%s,%s\n", utc_ms(t), t, vec(m.mag_uT).c_str(),
                         vec(m.bias_uT.value_or(Eigen::Vector3d::Zero())).c_str());
            ++w.imu_lines;
            break;
          }
          case sim::SampleKind::kMagCalibrated: {
            const auto& m = std::get<core::MagSample>(s.data);
            std::fprintf(f, "Mag,%lld,%lld,%s\n", utc_ms(t), t, vec(m.mag_uT).c_str());
            ++w.copies;
            break;
          }
          case sim::SampleKind::kGnssFix: {
            const auto& x = std::get<core::GnssFix>(s.data);
            if (!x.valid || !with_fixes) break;  // no Location without a fix
            const long long fix_ms = std::llround(*x.utc_s * 1e3);
            std::fprintf(f, "Fix,GPS,%.10f,%.10f,%s,%s,%s,%s,%lld,,,%lld,,0,,,\n", x.lat_deg,
                         x.lon_deg, x.alt_m ? Fmt("%.3f", *x.alt_m).c_str() : "",
                         x.speed_mps ? Fmt("%.3f", *x.speed_mps).c_str() : "",
                         Fmt("%.3f", x.accuracy_m.value_or(0.0)).c_str(),
                         x.course_deg ? Fmt("%.3f", *x.course_deg).c_str() : "", fix_ms, t);
            std::fprintf(f, "Status,%lld,1,0,1,5,1575420000,40.0,120.0,45.0,1,1,1,\n", fix_ms);
            ++w.fixes;
            break;
          }
          case sim::SampleKind::kNmea:
            std::fprintf(f, "NMEA,%s,%lld\n", std::get<sim::NmeaSentence>(s.data).sentence.c_str(),
                         utc_ms(t));
            ++w.nmea;
            break;
          default:
            break;
        }
      },
      {});
  std::fclose(f);
  return w;
}

std::vector<client::EvalTrackPoint> Track(const client::ReplayOptions& o,
                                          client::ReplaySummary* summary) {
  std::vector<client::EvalTrackPoint> track;
  auto s = client::ReplayOffline(o, [&](const core::NavUpdate& u) {
    v1::TrackPoint p;
    wire::ToTrackPoint(u, &p);
    track.push_back(client::ToEvalTrack(p));
  });
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  if (s.ok()) *summary = *s;
  return track;
}

struct WalkCase {
  const char* route;
  double max_mean_m;   // gnsslogger track, absolute
  double max_final_m;  // gnsslogger track, absolute
  bool fixes = true;   // false: no Fix lines, the receiver's NMEA instead
  std::string name() const { return std::string(route) + (fixes ? "" : "_nmea"); }
};

void PrintTo(const WalkCase& c, std::ostream* os) { *os << c.name(); }

class GnssLoggerReplay : public ::testing::TestWithParam<WalkCase> {};

TEST_P(GnssLoggerReplay, ASimulatedWalkIsAsAccurateAsItsNativeRecording) {
  const WalkCase& c = GetParam();
  const GnssLoggerWalk w = WriteWalk(c.route, 1, c.fixes);
  const auto truth = client::ToEvalTruth(w.native.truth);

  // The native path: the walk's batches, the start as an anchor in batch 1.
  const auto recording = Temp(c.name() + ".jsonl");
  ASSERT_TRUE(client::WriteRecording(recording, w.native.batches, w.native.truth).ok());
  client::ReplayOptions native;
  native.format = client::LogFormat::kNative;
  native.input = recording;
  client::ReplaySummary native_summary;
  auto native_eval = client::Evaluate(Track(native, &native_summary), truth);
  ASSERT_TRUE(native_eval.ok() && native_eval->position.has_value());

  // The GnssLogger log, started from the same pose (as --start would).
  const v1::StartFix& s0 = w.native.start;
  const std::string start = Fmt("%.9f", s0.lat_deg()) + "," + Fmt("%.9f", s0.lon_deg()) + "," +
                            std::to_string(s0.floor()) + "," + Fmt("%.4f", s0.heading_deg());
  client::ReplayOptions gl;
  gl.format = client::LogFormat::kGnssLogger;
  gl.input = w.log;
  gl.start = client::ParseStart(start).value();
  client::ReplaySummary gl_summary;
  const auto gl_track = Track(gl, &gl_summary);
  auto gl_eval = client::Evaluate(gl_track, truth);
  ASSERT_TRUE(gl_eval.ok() && gl_eval->position.has_value());

  // Everything read, nothing twice: one copy of each sensor, fixes, no NMEA.
  EXPECT_TRUE(gl_summary.warnings.empty()) << gl_summary.warnings.front();
  EXPECT_EQ(gl_summary.records, w.imu_lines + (c.fixes ? w.fixes : w.nmea));
  auto reader = logs::GnssLoggerReader::Open(w.log);
  ASSERT_TRUE(reader.ok());
  GnssLoggerRecord rec;
  while (reader->Next(&rec).value()) {
  }
  EXPECT_EQ(reader->stats().other_copy_skipped, w.copies);
  EXPECT_EQ(reader->stats().lines_of(GnssLoggerKind::kNmea), w.nmea);
  EXPECT_GT(w.nmea, 0);
  EXPECT_EQ(reader->stats().nmea_skipped, c.fixes ? w.nmea : 0);
  EXPECT_EQ(reader->stats().lines_of(GnssLoggerKind::kStatus), w.fixes);

  const auto& n = *native_eval->position;
  const auto& g = *gl_eval->position;
  std::printf(
      "%s: native mean %.2f m final %.2f m (%d points); gnsslogger mean %.2f m final "
      "%.2f m (%d points); steps %lld vs %lld (truth %lld)\n",
      c.name().c_str(), n.mean_m, n.final_m, n.points, g.mean_m, g.final_m, g.points,
      static_cast<long long>(native_eval->steps->track_steps),
      static_cast<long long>(gl_eval->steps->track_steps),
      static_cast<long long>(gl_eval->steps->truth_steps));
  EXPECT_GE(g.points, n.points - 2);
  // Comparable to the native path (which also has light, pressure and the
  // receiver's HDOP), and sane in absolute terms.
  EXPECT_LT(g.mean_m, std::max(1.5 * n.mean_m, n.mean_m + 1.5));
  EXPECT_LT(g.final_m, std::max(1.5 * n.final_m, n.final_m + 2.0));
  EXPECT_LT(g.mean_m, c.max_mean_m);
  EXPECT_LT(g.final_m, c.max_final_m);
  EXPECT_LT(std::abs(gl_eval->steps->error_pct()), 5.0);
  // The track's time base is the log's elapsedRealtimeNanos (the simulator's clock).
  EXPECT_NEAR(static_cast<double>(gl_track.front().t_ns - truth.front().t_ns) * 1e-9, 0.0, 2.0);

  // `seamnav replay --format gnsslogger` writes the same CSV as the replay here.
  const auto csv = Temp(c.name() + ".csv");
  ASSERT_TRUE(client::ReplayOfflineToCsv(gl, csv).ok());
  const auto cli_csv = Temp(c.name() + ".cli.csv");
  const auto cli_err = Temp(c.name() + ".cli.err");
  const std::string cmd = std::string(SEAMNAV_CLI_BIN) +
                          " replay --offline --format gnsslogger --input " + w.log.string() +
                          " --out " + cli_csv.string() + " --start " + start + " 2> " +
                          cli_err.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << ReadAll(cli_err);
  EXPECT_EQ(ReadAll(cli_csv), ReadAll(csv));
  EXPECT_NE(
      ReadAll(cli_err).find("seamnav replay: " + std::to_string(gl_summary.records) + " records"),
      std::string::npos)
      << ReadAll(cli_err);
}

INSTANTIATE_TEST_SUITE_P(Routes, GnssLoggerReplay,
                         // The campus tour, not the mixed route: a GnssLogger log has
                         // no light, so in the covered passage only GNSS and the field
                         // vote, and the reflected fixes pass (the paper's GNSS-only
                         // case). The mixed route ends indoors after the passage, so
                         // its final error tells the detections apart; the tour ends
                         // on GNSS, where both paths must agree.
                         ::testing::Values(WalkCase{"outdoor_loop", 5.0, 5.0},
                                           WalkCase{"campus_tour", 8.0, 8.0},
                                           WalkCase{"outdoor_loop", 5.0, 5.0, false}),
                         [](const auto& info) { return info.param.name(); });

TEST(GnssLoggerReplay, FormatNameAndOptions) {
  EXPECT_EQ(client::ParseLogFormat("gnsslogger").value(), client::LogFormat::kGnssLogger);
  auto bad = client::ParseLogFormat("gnss");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("gnsslogger"), std::string::npos);
  client::ReplayOptions o;
  o.format = client::LogFormat::kGnssLogger;
  o.input = kFixtures / "pixel7_v3.txt";
  o.start_from_first_posi = true;
  EXPECT_EQ(
      client::ReadLogBatches(o, [](v1::SensorBatch) { return core::Status::Ok(); }).status().code(),
      core::StatusCode::kInvalidArgument);
  // A log of fused/network fixes only says why it has no position.
  const auto p = WriteText("flp.txt",
                           "Fix,FLP,37.4265084,-122.1737085,1.79,0.03,4.139,,1699400584473,0.19,,"
                           "16126559152000,1.39,0,,,\n");
  o.input = p;
  o.start_from_first_posi = false;
  auto s = client::ReplayOffline(o, [](const core::NavUpdate&) {});
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  ASSERT_EQ(s->warnings.size(), 1u);
  EXPECT_NE(s->warnings[0].find("no GPS-provider Fix line"), std::string::npos);
}

}  // namespace
}  // namespace seamnav
