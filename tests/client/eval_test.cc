#include "client/eval.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "client/eval_cli.h"

namespace seamnav::client {
namespace {

TEST(Eval, PercentilesAndInterpolation) {
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4}, 50), 2.5);
  EXPECT_DOUBLE_EQ(Percentile({1, 2, 3, 4, 5}, 75), 4.0);
  EXPECT_DOUBLE_EQ(Percentile({}, 75), 0.0);
  // A track moving north at 1e-5 deg/s; truth 1e-5 deg east of it.
  std::vector<TrackPoint> track;
  for (int i = 0; i <= 10; ++i) track.push_back({i * 1'000'000'000LL, 49.0 + i * 1e-5, 11.0, 0});
  std::vector<TruthPoint> truth;
  for (int i = 0; i <= 20; i += 2)
    truth.push_back({i * 500'000'000LL, 49.0 + i * 0.5e-5, 11.00001, i < 10 ? 0 : 1});
  truth.push_back({20'000'000'000LL, 49.0, 11.0, 0});  // after the track: not scored
  auto s = ScoreTrack(track, truth);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->points, 11);
  const double east_m = 1e-5 * 111320 * std::cos(49.0 * 3.14159265 / 180);
  EXPECT_NEAR(s->mean_m, east_m, 0.02);
  EXPECT_NEAR(s->p75_m, east_m, 0.02);
  EXPECT_EQ(s->floor_points, 11);
  EXPECT_EQ(s->floor_hits, 5);
  EXPECT_GT(s->distance_m, 10.0);
}

TEST(Eval, EmptyOrUnsortedTrackIsAnError) {
  EXPECT_FALSE(ScoreTrack({}, {{0, 1, 1, 0}}).ok());
  EXPECT_FALSE(ScoreTrack({{5, 1, 1, 0}, {1, 1, 1, 0}}, {}).ok());
}

// The reported accuracy: a track standing at 49 N 11 E with a row every
// 10 s; the truth north of it by `north_m` at t_s.
constexpr double kDegPerM = 1.0 / 111'195.0;  // latitude, on the haversine sphere

TrackPoint StandingRow(double t_s, std::optional<double> accuracy_m) {
  return {static_cast<int64_t>(t_s * 1e9), 49.0, 11.0, 0, accuracy_m};
}

TruthPoint NorthOf(double t_s, double north_m) {
  return {static_cast<int64_t>(t_s * 1e9), 49.0 + north_m * kDegPerM, 11.0, 0};
}

TEST(EvalAccuracy, ErrorBelowTheReportedAccuracyCountsAboveDoesNot) {
  const std::vector<TrackPoint> track = {StandingRow(0, 5.0), StandingRow(10, 5.0)};
  auto s = ScoreTrack(track, {NorthOf(2, 2.0), NorthOf(8, 9.0)});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->points, 2);
  EXPECT_EQ(s->accuracy_points, 2);
  EXPECT_EQ(s->within_accuracy, 1);  // 2 m inside 5 m; 9 m outside
  EXPECT_DOUBLE_EQ(s->within_accuracy_share(), 0.5);
  EXPECT_DOUBLE_EQ(s->mean_reported_accuracy_m, 5.0);
}

TEST(EvalAccuracy, PointsWithoutAnAccuracyAreLeftOut) {
  // The 10 s row has no accuracy: both points next to it are out of the
  // accuracy figures but still scored for position.
  const std::vector<TrackPoint> track = {StandingRow(0, 5.0), StandingRow(10, std::nullopt),
                                         StandingRow(20, 3.0), StandingRow(30, 3.0)};
  auto s = ScoreTrack(track, {NorthOf(5, 1.0), NorthOf(15, 1.0), NorthOf(25, 1.0)});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->points, 3);
  EXPECT_EQ(s->accuracy_points, 1);
  EXPECT_EQ(s->within_accuracy, 1);
  EXPECT_DOUBLE_EQ(s->mean_reported_accuracy_m, 3.0);

  // No accuracy anywhere: nothing to report, position unaffected.
  auto none =
      ScoreTrack({StandingRow(0, std::nullopt), StandingRow(10, std::nullopt)}, {NorthOf(5, 1.0)});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->points, 1);
  EXPECT_EQ(none->accuracy_points, 0);
  EXPECT_DOUBLE_EQ(none->within_accuracy_share(), 0.0);
}

TEST(EvalAccuracy, AccuracyIsInterpolatedBetweenTheRows) {
  // 2 m at 0 s, 12 m at 10 s: 4 m at 2 s and 10 m at 8 s, so both errors
  // are within. The earlier row alone would count neither, the nearer row
  // only the second, the later row both but with a mean of 12 m.
  const std::vector<TrackPoint> track = {StandingRow(0, 2.0), StandingRow(10, 12.0)};
  auto s = ScoreTrack(track, {NorthOf(2, 3.0), NorthOf(8, 9.5)});
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->accuracy_points, 2);
  EXPECT_EQ(s->within_accuracy, 2);  // 3 m within 4 m, 9.5 m within 10 m
  EXPECT_NEAR(s->mean_reported_accuracy_m, 7.0, 1e-9);

  // Just beyond the interpolated radius at 8 s: out.
  auto beyond = ScoreTrack(track, {NorthOf(8, 10.5)});
  ASSERT_TRUE(beyond.ok());
  EXPECT_EQ(beyond->accuracy_points, 1);
  EXPECT_EQ(beyond->within_accuracy, 0);
  EXPECT_NEAR(beyond->mean_reported_accuracy_m, 10.0, 1e-9);
}

TEST(EvalAccuracy, EvaluateCarriesAccuracyAndPoolsOverAllPoints) {
  // Walk one: 3 points, 2 within 4 m. Walk two: 1 point, 0 within 2 m.
  auto walk = [](std::optional<double> accuracy_m, std::vector<double> north_m) {
    std::vector<EvalTrackPoint> track(2);
    for (int i = 0; i < 2; ++i) {
      track[i].t_ns = i * 10'000'000'000LL;
      track[i].lat_deg = 49.0;
      track[i].lon_deg = 11.0;
      track[i].accuracy_m = accuracy_m;
    }
    std::vector<EvalTruthPoint> truth;
    for (size_t k = 0; k < north_m.size(); ++k) {
      EvalTruthPoint p;
      p.t_ns = static_cast<int64_t>(k + 1) * 2'000'000'000LL;
      p.lat_deg = 49.0 + north_m[k] * kDegPerM;
      p.lon_deg = 11.0;
      truth.push_back(p);
    }
    return Evaluate(track, truth);
  };
  auto a = walk(4.0, {1.0, 3.0, 6.0});
  auto b = walk(2.0, {3.0});
  auto c = walk(std::nullopt, {0.5});  // no accuracy: only its position counts
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->position->accuracy_points, 3);
  EXPECT_EQ(a->position->within_accuracy, 2);
  const Evaluation all = PoolEvaluations({*a, *b, *c});
  ASSERT_TRUE(all.position.has_value());
  EXPECT_EQ(all.position->points, 5);
  EXPECT_EQ(all.position->accuracy_points, 4);
  EXPECT_EQ(all.position->within_accuracy, 2);
  EXPECT_DOUBLE_EQ(all.position->within_accuracy_share(), 0.5);
  EXPECT_NEAR(all.position->mean_reported_accuracy_m, (3 * 4.0 + 2.0) / 4, 1e-9);

  const std::string text = FormatEvaluationText(all);
  EXPECT_NE(text.find("accuracy     50.0% of 4 points within the reported 1-sigma radius "
                      "(mean reported 3.5 m)\n"),
            std::string::npos)
      << text;
  const std::string json = FormatEvaluationJson(all);
  EXPECT_NE(json.find("\"within_accuracy_share\":0.5000,\"accuracy_points\":4,"
                      "\"mean_reported_accuracy_m\":3.5000"),
            std::string::npos)
      << json;
  EXPECT_NE(FormatEvaluationText(*c).find("accuracy     not scored"), std::string::npos);
  EXPECT_NE(FormatEvaluationJson(*c).find("\"within_accuracy_share\":null,\"accuracy_points\":0,"
                                          "\"mean_reported_accuracy_m\":null"),
            std::string::npos);
}

TEST(EvalAccuracy, TrackCsvAccuracyColumnIsRead) {
  const auto path = std::filesystem::temp_directory_path() / "seamnav_eval_accuracy_test.csv";
  {
    std::ofstream out(path);
    out << "t_s,east_m,north_m,lat_deg,lon_deg,floor,heading_deg,mode,g_vote,l_vote,m_vote,"
           "step_count,step_length_m,accuracy_m\n"
        << "1.000,0.000,0.000,49.0,11.0,0,0.00,indoor,1,0,0,0,0.700,8.43\n"
        << "2.000,0.000,0.000,49.0,11.0,0,0.00,indoor,1,0,0,1,0.700,\n";
  }
  auto track = ReadTrackCsv(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  ASSERT_EQ(track->size(), 2u);
  ASSERT_TRUE((*track)[0].accuracy_m.has_value());
  EXPECT_DOUBLE_EQ(*(*track)[0].accuracy_m, 8.43);
  EXPECT_FALSE((*track)[1].accuracy_m.has_value());
}

// Truth outdoor 0-9 s, indoor 10-19 s, outdoor 20-39 s, one row a second.
std::vector<EvalTruthPoint> InOutTruth() {
  std::vector<EvalTruthPoint> truth;
  for (int t = 0; t < 40; ++t) {
    EvalTruthPoint p;
    p.t_ns = t * 1'000'000'000LL;
    p.lat_deg = 49.0 + t * 1e-5;
    p.lon_deg = 11.0;
    p.indoor = t >= 10 && t < 20;
    p.step_count = 2 * t;
    p.distance_m = 1.1 * t;
    truth.push_back(p);
  }
  return truth;
}

TEST(Evaluate, EarlyLateAndMissedTransitions) {
  // The track goes indoor 1 s early (at 9 s), never back outdoor.
  std::vector<EvalTrackPoint> track;
  for (int t = 0; t < 40; ++t) {
    EvalTrackPoint p;
    p.t_ns = t * 1'000'000'000LL;
    p.mode = t >= 9 ? core::detect::Mode::kIndoor : core::detect::Mode::kOutdoor;
    track.push_back(p);
  }
  auto e = Evaluate(track, InOutTruth());
  ASSERT_TRUE(e.ok()) << e.status().ToString();
  EXPECT_FALSE(e->position.has_value());  // no geographic track points
  ASSERT_EQ(e->transitions.size(), 2u);
  ASSERT_TRUE(e->transitions[0].latency_ns.has_value());
  EXPECT_EQ(*e->transitions[0].latency_ns, -1'000'000'000);
  EXPECT_FALSE(e->transitions[1].latency_ns.has_value());
  EXPECT_EQ(e->missed_transitions, 1);
  EXPECT_DOUBLE_EQ(*e->mean_abs_latency_s, 1.0);
  EXPECT_EQ(e->mode->seconds, 40);
  EXPECT_EQ(e->mode->correct, 9 + 10);  // 0-8 s outdoor and 10-19 s indoor; 9 s and 20-39 s wrong
  EXPECT_EQ(e->mode->outdoor_as_indoor, 21);
  EXPECT_FALSE(e->steps.has_value());  // the track has no step counts
}

TEST(Evaluate, UnknownModeCountsAsWrongAndTruthInterpolates) {
  std::vector<EvalTrackPoint> track(3);
  for (int i = 0; i < 3; ++i) {
    track[i].t_ns = i * 10'000'000'000LL;
    track[i].mode = core::detect::Mode::kUnknown;
    track[i].step_count = 19 * i;
  }
  auto e = Evaluate(track, InOutTruth());
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->mode->correct, 0);
  EXPECT_EQ(e->mode->unknown, e->mode->seconds);
  ASSERT_TRUE(e->steps.has_value());
  EXPECT_EQ(e->steps->truth_steps, 40);
  EXPECT_EQ(e->steps->track_steps, 38);
  const auto mid = TruthAt(InOutTruth(), 2'500'000'000LL);
  EXPECT_NEAR(mid.lat_deg, 49.0 + 2.5e-5, 1e-12);
  EXPECT_NEAR(*mid.distance_m, 2.75, 1e-12);
  EXPECT_EQ(TruthAt(InOutTruth(), -5).t_ns, 0);  // clamped
  EXPECT_FALSE(Evaluate({}, InOutTruth()).ok());
  EXPECT_FALSE(Evaluate(track, {}).ok());
}

}  // namespace
}  // namespace seamnav::client
