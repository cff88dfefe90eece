// Indoor/outdoor detection on the IPIN 2023 Track 3 training logs
// (Torres-Sospedra et al., doi:10.5281/zenodo.8362205). Every second of
// them is indoors. The comprehensive detector (Table I) must say indoor for
// >= 95% of seconds on each log; the GNSS-only detector's share is reported.
#include <cstdio>

#include <gtest/gtest.h>

#include "client/replay.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

double IndoorShare(const std::filesystem::path& log, core::detect::Fusion fusion, int64_t* steps) {
  client::ReplayOptions o;
  o.input = log;
  o.start_from_first_posi = true;
  o.navigator.detect.fusion = fusion;
  int64_t indoor = 0, total = 0;
  auto s = client::ReplayOffline(o, [&](const core::NavUpdate& u) {
    if (u.trigger != core::NavUpdate::Trigger::kTick) return;
    ++total;
    indoor += u.mode == core::detect::Mode::kIndoor;
  });
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  if (steps && s.ok()) *steps = s->steps;
  return total > 0 ? static_cast<double>(indoor) / total : 0.0;
}

TEST(IpinDetection, ComprehensiveSaysIndoorNinetyFivePercentOfSeconds) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  const std::vector<std::filesystem::path> logs =
      ::seamnav::testing::FilesWithExtension(data_dir, ".txt");
  ASSERT_EQ(logs.size(), 13u);
  std::printf("  %-44s %13s %9s %6s\n", "log", "comprehensive", "GNSS-only", "steps");
  for (const auto& log : logs) {
    int64_t steps = 0;
    const double comp = IndoorShare(log, core::detect::Fusion::kComprehensive, &steps);
    const double gnss = IndoorShare(log, core::detect::Fusion::kGnssOnly, nullptr);
    std::printf("  %-44s %12.1f%% %8.1f%% %6lld\n", log.filename().string().c_str(), 100 * comp,
                100 * gnss, static_cast<long long>(steps));
    EXPECT_GE(comp, 0.95) << log.filename();
  }
}

}  // namespace
}  // namespace seamnav
