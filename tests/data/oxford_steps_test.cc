// Step counts on the Oxford step-counter walks (Salvi et al., CC BY 4.0)
// against the foot-pressure-pad truth: each 0->1 transition of a foot column
// of stepcounter.csv is one step.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/pdr/step_detector.h"
#include "tests/util/test_data.h"

namespace seamnav {
namespace {

std::vector<core::AccelSample> ReadAccel(const std::filesystem::path& p) {
  std::vector<core::AccelSample> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    long long t = 0;
    int acc = 0;
    double x = 0, y = 0, z = 0;
    if (std::sscanf(line.c_str(), "%lld,%d,%lf,%lf,%lf", &t, &acc, &x, &y, &z) == 5) {
      out.push_back({static_cast<int64_t>(t), {x, y, z}});
    }
  }
  return out;
}

int CountPadSteps(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::string line;
  int prev1 = -1, prev2 = -1, steps = 0;
  while (std::getline(in, line)) {
    long long t = 0;
    int f1 = 0, f2 = 0;
    if (std::sscanf(line.c_str(), "%lld,%d,%d", &t, &f1, &f2) != 3) continue;
    if (prev1 == 0 && f1 == 1) ++steps;
    if (prev2 == 0 && f2 == 1) ++steps;
    prev1 = f1;
    prev2 = f2;
  }
  return steps;
}

struct WalkResult {
  std::string name;
  int truth = 0;
  int64_t counted = 0;
  double error() const { return std::abs(static_cast<double>(counted) - truth) / truth; }
};

std::vector<WalkResult> RunAll(const std::filesystem::path& root,
                               const core::pdr::StepDetectorOptions& options) {
  std::vector<WalkResult> results;
  std::vector<std::filesystem::path> dirs;
  for (const auto& e : std::filesystem::directory_iterator(root)) {
    if (e.is_directory() && std::filesystem::exists(e.path() / "accelerometer.csv")) {
      dirs.push_back(e.path());
    }
  }
  std::sort(dirs.begin(), dirs.end());
  for (const auto& d : dirs) {
    core::pdr::StepDetector det(options);
    for (const auto& s : ReadAccel(d / "accelerometer.csv")) det.Add(s, [](const auto&) {});
    results.push_back(
        {d.filename().string(), CountPadSteps(d / "stepcounter.csv"), det.step_count()});
  }
  return results;
}

TEST(OxfordSteps, GravityProjectedWithinThreePercentMean) {
  SEAMNAV_REQUIRE_DATA("oxford-steps");
  const auto results = RunAll(data_dir, {});
  ASSERT_EQ(results.size(), 14u);
  double sum = 0, worst = 0;
  for (const auto& r : results) {
    std::printf("  %-36s truth %4d counted %4lld error %5.2f%%\n", r.name.c_str(), r.truth,
                static_cast<long long>(r.counted), 100 * r.error());
    sum += r.error();
    worst = std::max(worst, r.error());
    EXPECT_LE(r.error(), 0.08) << r.name;
  }
  const double mean = sum / results.size();
  std::printf("  mean absolute error %.2f%%, worst %.2f%%\n", 100 * mean, 100 * worst);
  EXPECT_LE(mean, 0.03);
}

TEST(OxfordSteps, PaperZAxisModeReported) {
  SEAMNAV_REQUIRE_DATA("oxford-steps");
  core::pdr::StepDetectorOptions o;
  o.axis = core::pdr::VerticalAxis::kPhoneZ;
  const auto results = RunAll(data_dir, o);
  ASSERT_EQ(results.size(), 14u);
  double sum = 0, worst = 0;
  for (const auto& r : results) {
    std::printf("  %-36s truth %4d counted %4lld error %5.2f%%\n", r.name.c_str(), r.truth,
                static_cast<long long>(r.counted), 100 * r.error());
    sum += r.error();
    worst = std::max(worst, r.error());
  }
  const double mean = sum / results.size();
  // The default (gravity-projected) mode on the same walks.
  const auto projected = RunAll(data_dir, {});
  ASSERT_EQ(projected.size(), results.size());
  double projected_sum = 0;
  for (const auto& r : projected) projected_sum += r.error();
  const double projected_mean = projected_sum / projected.size();
  // The paper's mode assumes a flat phone; off-hand it does worse, but it must
  // not regress beyond what it measures. Measured: mean 2.62%, worst 14.44%
  // (Samsung_Carmelo_Hard_FrontPocket_1); the default mode's mean 1.56%.
  std::printf(
      "  phone-Z mode mean absolute error %.2f%%, worst %.2f%% (bounds 3.50%%, 18.00%%); "
      "default mode mean %.2f%%\n",
      100 * mean, 100 * worst, 100 * projected_mean);
  EXPECT_LE(mean, 0.035);           // measured 2.62% + 0.88 points
  EXPECT_LE(worst, 0.18);           // measured 14.44% + 3.5 points
  EXPECT_LT(projected_mean, mean);  // the default mode beats the paper's
}

}  // namespace
}  // namespace seamnav
