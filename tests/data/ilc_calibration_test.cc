// Magnetometer calibration on real walks: the 25 path files of site 1, floor
// F1, of the Microsoft Indoor Location Competition 2.0 sample data (MIT
// licence; an OPPO PBCM10, AK09911 magnetometer, held flat in front of a
// walking surveyor in a Hangzhou mall).
//
// Each walk's UNCALIBRATED magnetometer goes through a fresh MagCalibrator
// (gravity from the accelerometer, 1 s low-pass; WMM field and dip at the
// site as the reference). Where the calibrator accepts a fit, its hard iron
// is compared with Android's own (TYPE_MAGNETIC_FIELD_UNCALIBRATED's bias)
// in the horizontal plane: both projected perpendicular to the walk's mean
// gravity direction, the plane the 2-D fit observes. Comparing plain x/y
// components would not do: the phone is tilted 3-8 degrees and Android's z
// bias is about -300 uT, so x/y mix in up to 300 sin(8 deg) ~ 40 uT of z.
//
// Android's bias is averaged over the samples our fit used (all of the walk:
// 30-50 s never reach the store's bounds); the table also gives how much it
// varied within the walk. In these files it is constant within every walk
// and changes only between recording sessions.
//
// A walk whose offset is further than 3 uT from Android's is investigated
// with a check that uses neither estimate's fit: where the walker passed the
// same place (within 1 m, from the surveyed waypoints) facing another way
// (> 90 deg apart), the calibrated horizontal field magnitude must agree,
// since the local field is the same. The RMS disagreement over such pairs is
// computed for our offset and for Android's; a failure counts as explained
// only if Android's disagreement is more than twice ours.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "client/logs/ilc_log.h"
#include "core/calib/ellipsoid_fit.h"
#include "core/calib/mag_calibrator.h"
#include "core/geo/wmm.h"
#include "core/pdr/gravity.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

constexpr double kPi = 3.14159265358979323846;

// --- The reader on text: no data needed.

TEST(IlcLog, ParsesKnownLinesAndSkipsOthers) {
  const std::string text =
      "#\tstartTime:1574559495255\n"
      "#\tSiteID:5dd3d7732a57a34356595932\tSiteName:x\tFloorId:y\tFloorName:F1\n"
      "#\tBrand:OPPO\tModel:PBCM10\tAndroidName:8.1.0\tAPILevel:27\t\n"
      "1574559495263\tTYPE_WAYPOINT\t81.317215\t93.31349\n"
      "1574559495323\tTYPE_SENSOR_MAGNETIC_FIELD_ACCURACY_CHANGED\t3\n"
      "1574559495401\tTYPE_ACCELEROMETER\t-0.85562134\t1.8243561\t9.826508\t2\n"
      "1574559495401\tTYPE_MAGNETIC_FIELD\t29.78363\t6.427002\t-30.062866\t3\n"
      "1574559495401\tTYPE_GYROSCOPE\t-0.3919525\t-0.07966614\t0.09211731\t3\n"
      "1574559495401\tTYPE_ROTATION_VECTOR\t0.062149726\t0.0793645\t0.57060283\t3\n"
      "1574559495401\tTYPE_MAGNETIC_FIELD_UNCALIBRATED\t-18.037415\t-74.92523\t-322.41974\t"
      "-47.821045\t-81.352234\t-292.35687\t3\n"
      "1574559495401\tTYPE_GYROSCOPE_UNCALIBRATED\t-0.35\t0.0017\t0.057\t-0.0015\t-6.2561035E-4\t"
      "-1.37E-4\t3\n"
      "1574559495433\tTYPE_WIFI\tintime_free\t0e:74:9c:a7:b2:e4\t-43\t5805\t1574659532305\n"
      "1574559495500\tTYPE_GYROSCOPE\t1e-3\t-2.5E-2\t+0.5\t3\r\n"
      "#\tendTime:1574559526762\n";
  auto log = logs::ParseIlcLog(text);
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  EXPECT_EQ(log->header.start_ms, 1574559495255);
  EXPECT_EQ(log->header.end_ms, 1574559526762);
  EXPECT_EQ(log->header.brand, "OPPO");
  EXPECT_EQ(log->header.model, "PBCM10");
  EXPECT_EQ(log->header.floor_name, "F1");
  EXPECT_EQ(log->header.site_id, "5dd3d7732a57a34356595932");
  ASSERT_EQ(log->accel.size(), 1u);
  EXPECT_EQ(log->accel[0].t_ns, 1574559495401'000'000);
  EXPECT_DOUBLE_EQ(log->accel[0].accel_mps2.z(), 9.826508);
  ASSERT_EQ(log->gyro.size(), 2u);
  EXPECT_DOUBLE_EQ(log->gyro[1].gyro_radps.y(), -0.025);
  EXPECT_DOUBLE_EQ(log->gyro[1].gyro_radps.z(), 0.5);
  ASSERT_EQ(log->mag.size(), 1u);
  EXPECT_FALSE(log->mag[0].bias_uT.has_value());
  ASSERT_EQ(log->mag_uncalibrated.size(), 1u);
  const core::MagSample& m = log->mag_uncalibrated[0];
  EXPECT_DOUBLE_EQ(m.mag_uT.z(), -322.41974);
  ASSERT_TRUE(m.bias_uT.has_value());
  EXPECT_DOUBLE_EQ(m.bias_uT->x(), -47.821045);
  ASSERT_EQ(log->rotation_vector.size(), 1u);
  ASSERT_EQ(log->waypoints.size(), 1u);
  EXPECT_EQ(log->waypoints[0].t_ns, 1574559495263'000'000);
  EXPECT_DOUBLE_EQ(log->waypoints[0].y_m, 93.31349);
  EXPECT_EQ(log->stats.comments, 4);
  // TYPE_WIFI: ssid, bssid, rssi, frequency, last seen; the SSID is not kept.
  ASSERT_EQ(log->wifi.size(), 1u);
  EXPECT_EQ(log->wifi[0].t_ns, 1574559495433'000'000);
  EXPECT_EQ(log->wifi[0].bssid, "0e:74:9c:a7:b2:e4");
  EXPECT_DOUBLE_EQ(log->wifi[0].rssi_dbm, -43.0);
  EXPECT_EQ(log->wifi[0].frequency_mhz, 5805);
  EXPECT_EQ(log->wifi[0].last_seen_ns, 1574659532305'000'000);
  EXPECT_EQ(log->stats.unknown_lines, 2);  // accuracy change, uncalibrated gyro
  EXPECT_EQ(log->stats.records, 8);
}

TEST(IlcLog, MalformedLinesNameTheirLineNumber) {
  const std::string text =
      "1574559495401\tTYPE_ACCELEROMETER\t1\t2\t3\t2\n"
      "1574559495421\tTYPE_MAGNETIC_FIELD_UNCALIBRATED\t1\t2\t3\t4\t5\n"
      "1574559495441\tTYPE_GYROSCOPE\t1\tx\t3\t3\n"
      "15745x\tTYPE_ACCELEROMETER\t1\t2\t3\t2\n"
      "1574559495461\tTYPE_ACCELEROMETER\t1\t2\t3\t2\n";
  auto strict = logs::ParseIlcLog(text);
  ASSERT_FALSE(strict.ok());
  EXPECT_EQ(strict.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(strict.status().message().find("line 2"), std::string::npos)
      << strict.status().message();
  EXPECT_NE(strict.status().message().find("needs 6 values"), std::string::npos);
  logs::IlcReadOptions lenient;
  lenient.skip_malformed = true;
  auto log = logs::ParseIlcLog(text, lenient);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->accel.size(), 2u);
  EXPECT_EQ(log->stats.malformed_lines, 3);
  ASSERT_EQ(log->warnings.size(), 3u);
  EXPECT_NE(log->warnings[1].find("line 3"), std::string::npos) << log->warnings[1];
  EXPECT_NE(log->warnings[1].find("'x'"), std::string::npos) << log->warnings[1];
  EXPECT_NE(log->warnings[2].find("line 4"), std::string::npos) << log->warnings[2];
  EXPECT_EQ(logs::ReadIlcLog("/nonexistent/ilc.txt").status().code(), core::StatusCode::kNotFound);
}

// Wi-Fi times are Unix milliseconds in the same range as every other record's
// (found by fuzz/ilc_log: 15574559495000 ms overflowed the nanoseconds).
TEST(IlcLog, WifiTimesOutsideTheUnixRangeAreMalformed) {
  for (const char* line :
       {"15574559495000\tTYPE_WIFI\tssid\t1e:74:9c:a7:b2:e4\t-61\t5805\t1574559495000\n",
        "1574559495500\tTYPE_WIFI\tssid\t1e:74:9c:a7:b2:e4\t-61\t5805\t-9223372036854\n",
        "-1\tTYPE_WIFI\tssid\t1e:74:9c:a7:b2:e4\t-61\t5805\t1574559495000\n"}) {
    auto log = logs::ParseIlcLog(line);
    ASSERT_FALSE(log.ok()) << line;
    EXPECT_NE(log.status().message().find("TYPE_WIFI: time or last_seen"), std::string::npos)
        << log.status().message();
  }
  auto ok = logs::ParseIlcLog(
      "9000000000000\tTYPE_WIFI\tssid\t1e:74:9c:a7:b2:e4\t-61\t5805\t9000000000000\n");
  ASSERT_TRUE(ok.ok()) << ok.status().message();
  ASSERT_EQ(ok->wifi.size(), 1u);
  EXPECT_EQ(ok->wifi[0].t_ns, 9'000'000'000'000'000'000);
}

// --- The recordings.

// RMS disagreement of the calibrated horizontal magnitude at revisited places
// (see the file comment); nullopt when the walk has fewer than 5 such pairs.
struct Retrace {
  double rms_uT = 0.0;
  int pairs = 0;
};

std::optional<Retrace> RetraceDisagreement(const logs::IlcLog& log, const Eigen::Matrix3d& r_level,
                                           const Eigen::Vector3d& offset_uT) {
  const auto& wp = log.waypoints;
  const auto& mag = log.mag_uncalibrated;
  if (wp.size() < 2) return std::nullopt;
  struct Block {
    double t_s, x_m, y_m;
    Eigen::Vector2d h_uT;
  };
  std::vector<Block> blocks;
  constexpr size_t kBlock = 25;  // 0.5 s at 50 Hz
  for (size_t i = 0; i + kBlock <= mag.size(); i += kBlock) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t j = i; j < i + kBlock; ++j) sum += r_level * (mag[j].mag_uT - offset_uT);
    const int64_t t = mag[i + kBlock / 2].t_ns;
    if (t < wp.front().t_ns || t > wp.back().t_ns) continue;
    size_t k = 0;
    while (k + 2 < wp.size() && wp[k + 1].t_ns < t) ++k;
    const double f = static_cast<double>(t - wp[k].t_ns) /
                     static_cast<double>(std::max<int64_t>(1, wp[k + 1].t_ns - wp[k].t_ns));
    blocks.push_back({t * 1e-9, wp[k].x_m + f * (wp[k + 1].x_m - wp[k].x_m),
                      wp[k].y_m + f * (wp[k + 1].y_m - wp[k].y_m),
                      sum.head<2>() / static_cast<double>(kBlock)});
  }
  double ss = 0.0;
  int n = 0;
  for (size_t i = 0; i < blocks.size(); ++i) {
    for (size_t j = i + 1; j < blocks.size(); ++j) {
      const Block &a = blocks[i], &b = blocks[j];
      if (b.t_s - a.t_s < 3.0 || std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) > 1.0) continue;
      const double turn = std::abs(std::remainder(
          std::atan2(a.h_uT.y(), a.h_uT.x()) - std::atan2(b.h_uT.y(), b.h_uT.x()), 2 * kPi));
      if (turn < kPi / 2) continue;
      const double d = a.h_uT.norm() - b.h_uT.norm();
      ss += d * d;
      ++n;
    }
  }
  if (n < 5) return std::nullopt;
  return Retrace{std::sqrt(ss / n), n};
}

struct WalkResult {
  std::string name;
  int64_t samples = 0;
  core::StatusOr<core::calib::MagCalibration> fit = core::Status();
  core::calib::MagFitReport report;
  double first_accept_s = -1.0;  // online: time of the first accepted fit
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d android_uT = Eigen::Vector3d::Zero();  // mean over the walk
  double android_change_uT = 0.0;  // max deviation of Android's bias from that mean
  double diff_uT = 0.0;            // horizontal |ours - Android|
  Eigen::Vector2d ours_h = Eigen::Vector2d::Zero(), android_h = Eigen::Vector2d::Zero();
  std::optional<Retrace> retrace_ours, retrace_android;
};

std::string Pair(const Eigen::Vector2d& v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.1f,%.1f", v.x(), v.y());
  return buf;
}

std::string One(const std::optional<Retrace>& r) {
  if (!r) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", r->rms_uT);
  return buf;
}

TEST(IlcCalibration, HardIronAgreesWithAndroidWhereCoverageIsEnough) {
  SEAMNAV_REQUIRE_DATA("ilc2020");
  const auto walk_dir = data_dir / "site1" / "F1" / "path_data_files";
  ASSERT_TRUE(std::filesystem::is_directory(walk_dir)) << walk_dir;
  const std::vector<std::filesystem::path> files = testing::FilesWithExtension(walk_dir, ".txt");
  ASSERT_EQ(files.size(), 25u);

  // Hangzhou Xixi Intime City (site 1), November 2019. WMM2025 is clamped to
  // 2025.0 for that date (~0.1 deg and ~0.1 uT per year of secular change);
  // the reference only gates plausibility and places the 2-D vertical offset.
  const core::geo::MagneticField wmm = core::geo::WorldMagneticModel(30.28, 120.08, 10.0, 2019.9);
  core::calib::MagCalibratorOptions options;
  options.reference_field_uT = wmm.total_uT;
  options.reference_dip_deg = wmm.inclination_deg;

  std::vector<WalkResult> results;
  for (const auto& path : files) {
    auto log = logs::ReadIlcLog(path);
    ASSERT_TRUE(log.ok()) << log.status().ToString();
    ASSERT_FALSE(log->mag_uncalibrated.empty()) << path;
    WalkResult w;
    w.name = path.stem().string();
    w.samples = static_cast<int64_t>(log->mag_uncalibrated.size());
    auto cal = core::calib::MagCalibrator::Create(options);
    ASSERT_TRUE(cal.ok());
    core::pdr::GravityEstimator gravity(1.0);
    size_t next_accel = 0;
    Eigen::Vector3d up_sum = Eigen::Vector3d::Zero();
    const int64_t t0 = log->mag_uncalibrated.front().t_ns;
    for (const core::MagSample& m : log->mag_uncalibrated) {
      while (next_accel < log->accel.size() && log->accel[next_accel].t_ns <= m.t_ns) {
        gravity.Add(log->accel[next_accel++]);
      }
      std::optional<Eigen::Vector3d> up;
      if (gravity.ready()) {
        up = gravity.up_unit();
        up_sum += *up;
      }
      auto added = cal->Add(m, up);
      ASSERT_TRUE(added.ok()) << added.status().ToString();
      if (*added && w.first_accept_s < 0) w.first_accept_s = (m.t_ns - t0) * 1e-9;
      w.android_uT += *m.bias_uT / static_cast<double>(w.samples);
    }
    for (const core::MagSample& m : log->mag_uncalibrated) {
      w.android_change_uT = std::max(w.android_change_uT, (*m.bias_uT - w.android_uT).norm());
    }
    w.fit = cal->Refit();  // all of the walk
    w.report = cal->last_report();
    w.up = w.fit.ok() && w.fit->model == core::calib::MagModel::kHorizontal2d ? w.fit->up_body
                                                                              : up_sum.normalized();
    const Eigen::Matrix3d r_level = core::calib::LevellingRotation(w.up);
    w.android_h = (r_level * w.android_uT).head<2>();
    w.retrace_android = RetraceDisagreement(*log, r_level, w.android_uT);
    if (w.fit.ok()) {
      w.ours_h = (r_level * w.fit->offset_uT).head<2>();
      w.diff_uT = (w.ours_h - w.android_h).norm();
      w.retrace_ours = RetraceDisagreement(*log, r_level, w.fit->offset_uT);
    }
    results.push_back(std::move(w));
  }

  double max_change = 0.0;
  for (const auto& w : results) max_change = std::max(max_change, w.android_change_uT);
  std::printf(
      "\nILC 2.0 site1/F1, OPPO PBCM10: hard iron in the levelled plane (uT), ours vs Android\n"
      "(Android's bias: mean over the walk; largest change within any walk %.3g uT)\n"
      "%-26s %5s %5s %5s %5s %5s %5s %-15s %-15s %5s %-11s\n",
      max_change, "walk", "n", "model", "cov", "resid", "sigma", "first", "ours (e1,e2)", "android",
      "diff", "retrace o/a");
  int accepted = 0, within = 0, explained = 0, unexplained = 0;
  std::vector<std::string> refused;
  for (const auto& w : results) {
    const auto& r = w.report;
    const double cov =
        w.fit.ok() ? w.fit->coverage : r.coverage_2d.value_or(r.coverage_3d.value_or(0.0));
    const std::string retrace = One(w.retrace_ours) + "/" + One(w.retrace_android);
    if (!w.fit.ok()) {
      std::printf("%-26s %5lld %5s %5.2f %5.2f %5.2f %5s %-15s %-15s %5s %-11s\n", w.name.c_str(),
                  static_cast<long long>(w.samples), "-", cov, r.residual_uT.value_or(0.0),
                  r.offset_sigma_uT.value_or(0.0), "-", "refused", Pair(w.android_h).c_str(), "-",
                  retrace.c_str());
      refused.push_back(w.name + ": " + w.fit.status().message());
      continue;
    }
    ++accepted;
    const bool ok = w.diff_uT <= 3.0;
    const bool why = !ok && w.retrace_ours && w.retrace_android &&
                     w.retrace_android->rms_uT > 2.0 * w.retrace_ours->rms_uT;
    within += ok;
    explained += why;
    unexplained += !ok && !why;
    std::printf("%-26s %5lld %5s %5.2f %5.2f %5.2f %5.1f %-15s %-15s %5.2f %-11s %s\n",
                w.name.c_str(), static_cast<long long>(w.samples),
                core::calib::MagModelName(w.fit->model), w.fit->coverage, w.fit->residual_uT,
                w.fit->offset_sigma_uT, w.first_accept_s, Pair(w.ours_h).c_str(),
                Pair(w.android_h).c_str(), w.diff_uT, retrace.c_str(),
                ok    ? "ok"
                : why ? "FAIL: Android's bias inconsistent at revisited places"
                      : "FAIL: unexplained");
    EXPECT_TRUE(ok || why) << w.name << ": " << w.diff_uT << " uT from Android's bias";
  }
  std::printf("accepted %d of %zu walks: %d within 3 uT of Android, %d explained, %d unexplained\n",
              accepted, results.size(), within, explained, unexplained);
  std::printf("walks without enough coverage (%zu):\n", refused.size());
  for (const auto& s : refused) std::printf("  %s\n", s.c_str());
  // Not vacuous: some walks are accepted and agree, some are refused.
  EXPECT_GE(within, 1);
  EXPECT_GE(refused.size(), 1u);
}

}  // namespace
}  // namespace seamnav
