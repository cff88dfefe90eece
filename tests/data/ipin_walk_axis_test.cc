// The walking direction from the gait (pdr::WalkAxisEstimator) on the IPIN
// 2023 Track 3 training logs (Torres-Sospedra et al., doi:10.5281/zenodo.8362205),
// whose visitors hold the phone ahead, reading it: from the first POSI point
// on, nearly every walking stride must point along the phone's top edge and
// almost none backwards. This is the sign rule (the forward acceleration
// leads the vertical one by a quarter step) checked on real phones.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>

#include "client/logs/ipin_log.h"
#include "core/calib/mag_heading.h"
#include "core/geo/wgs84.h"
#include "core/pdr/step_detector.h"
#include "core/pdr/walk_axis.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

TEST(IpinWalkAxis, WalkingStridesPointAlongThePhoneHeldAhead) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  ASSERT_EQ(logs.size(), 13u);
  const core::pdr::WalkAxisOptions options;
  for (const auto& log : logs) {
    std::vector<core::AccelSample> accel;
    int64_t first_posi_ns = -1;
    ASSERT_TRUE(logs::ReadIpinFile(log, [&](const logs::LogRecord& r) {
                  if (const auto* a = std::get_if<core::AccelSample>(&r)) accel.push_back(*a);
                  if (const auto* t = std::get_if<logs::TruthPoint>(&r)) {
                    if (first_posi_ns < 0) first_posi_ns = t->t_ns;
                  }
                }).ok());
    core::pdr::StepDetector steps;
    core::pdr::WalkAxisEstimator axis(options);
    int strides = 0, ahead = 0, backwards = 0;
    for (const auto& s : accel) {
      steps.Add(s, [&](const core::pdr::StepEvent& e) {
        const auto o = axis.OnStep(e.t_ns);
        if (!o || e.t_ns < first_posi_ns || o->sign_correlation < options.min_sign_correlation) {
          return;
        }
        ++strides;
        const double deg = std::abs(core::geo::RadToDeg(o->misalignment_rad));
        ahead += deg < 45.0;
        backwards += deg > 135.0;
      });
      const Eigen::Vector3d& up = steps.gravity().up_unit();
      axis.AddAccel(s.t_ns, s.accel_mps2, up, core::calib::HeadingAxis(up, {}));
    }
    std::printf("  %-46s %4d walking strides: %5.1f%% ahead, %4.1f%% backwards\n",
                log.filename().string().c_str(), strides, 100.0 * ahead / std::max(strides, 1),
                100.0 * backwards / std::max(strides, 1));
    EXPECT_GE(strides, 60) << log;
    EXPECT_GE(ahead, 0.8 * strides) << log;
    EXPECT_LE(backwards, 0.03 * strides) << log;
  }
}

}  // namespace
}  // namespace seamnav
