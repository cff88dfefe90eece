// `seamnav plot`: a synthetic walk (a door start indoors, out through an
// entrance, outdoors) with its truth over a small two-level map, drawn as SVG
// and PNG into a temporary directory; the PNG is decoded with cairo.
#include "client/plot.h"

#include <cairo.h>
#include <stdlib.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "client/eval_cli.h"
#include "client/plot_cli.h"
#include "core/geo/wgs84.h"

namespace seamnav::client {
namespace {

namespace fs = std::filesystem;
using core::detect::Mode;

constexpr int64_t kSecond = 1'000'000'000;
const core::geo::Geodetic kOrigin{49.0, 11.0, 300.0};

// A hall: two rooms south of a corridor along y = 7.5 (x 0..30), room 1's
// door on the corridor, an entrance at its east end; one room upstairs.
core::map::Map SmallMap() {
  core::map::Map map;
  core::map::Building b;
  b.id = "hall";
  b.name = "Hall";
  b.origin = kOrigin;
  b.levels = {{0, "Ground", 0.0, 4.0}, {1, "Upper", 4.0, 4.0}};
  b.rooms.push_back({"r1", "1", 0, {{0, 0}, {14, 0}, {14, 6}, {0, 6}}});
  b.rooms.push_back({"r2", "2", 0, {{14, 0}, {30, 0}, {30, 6}, {14, 6}}});
  b.rooms.push_back({"r3", "3", 0, {{0, 9}, {30, 9}, {30, 15}, {0, 15}}});
  b.rooms.push_back({"r11", "11", 1, {{0, 0}, {30, 0}, {30, 6}, {0, 6}}});
  b.doors.push_back({"d1", "1", 0, {5, 6}, 90.0, core::map::DoorSide::kRight});
  b.doors.push_back({"d3", "3", 0, {20, 9}, 90.0, core::map::DoorSide::kLeft});
  b.doors.push_back({"de", "Entrance", 0, {30, 7.5}, 0.0, core::map::DoorSide::kRight});
  b.corridors.push_back({"c", 0, {{0, 7.5}, {30, 7.5}}});
  map.buildings.push_back(std::move(b));
  return map;
}

// The true path at second t: from door 1 east along the corridor at 1 m/s
// (indoors until x = 30), then on outdoors and north.
core::map::Point2 TruePath(int t) {
  if (t <= 2) return {5, 6.0 + 0.75 * t};  // out of the door into the corridor
  const double x = 5 + (t - 2);
  if (x <= 45) return {x, 7.5};
  return {45, 7.5 + (x - 45)};
}

struct Walk {
  std::vector<EvalTrackPoint> track;
  std::vector<EvalTruthPoint> truth;
};

// 70 s; the track starts exactly at door 1, drifts 0.05 m/s south of the
// truth and switches to outdoor 3 s after the walker leaves the building
// (x = 30 at t = 27).
Walk SyntheticWalk() {
  const core::geo::LocalFrame frame(kOrigin);
  Walk w;
  for (int t = 0; t <= 70; ++t) {
    const auto p = TruePath(t);
    const auto g = frame.ToGeodetic({p.east_m, p.north_m, 0.0});
    EvalTruthPoint truth;
    truth.t_ns = t * kSecond;
    truth.lat_deg = g.lat_deg;
    truth.lon_deg = g.lon_deg;
    truth.floor = 0;
    truth.indoor = t < 27;
    w.truth.push_back(truth);
    const auto e = frame.ToGeodetic({p.east_m, p.north_m - 0.05 * t, 0.0});
    EvalTrackPoint track;
    track.t_ns = t * kSecond;
    track.lat_deg = e.lat_deg;
    track.lon_deg = e.lon_deg;
    track.floor = 0;
    track.mode = t < 30 ? Mode::kIndoor : Mode::kOutdoor;
    track.step_count = 2 * t;
    w.track.push_back(track);
  }
  return w;
}

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "seamnav_plot_XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  PlotInput Input() {
    PlotInput in;
    in.title = "synthetic";
    const Walk w = SyntheticWalk();
    in.track = w.track;
    in.truth = w.truth;
    in.map = &map_;
    return in;
  }
  static std::string Slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static size_t Count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
  }

  fs::path dir_;
  core::map::Map map_ = SmallMap();
};

TEST_F(PlotTest, SvgHasTheTrackInTheModeColours) {
  PlotOptions o;
  o.out = dir_ / "walk.svg";
  auto s = RenderPlot(Input(), o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->floor, 0);
  EXPECT_EQ(s->width_px, 1200);
  EXPECT_GT(s->height_px, 400);
  EXPECT_EQ(s->rooms_drawn, 3);  // the ground floor's rooms, numbered
  ASSERT_EQ(s->starts.size(), 1u);
  EXPECT_EQ(s->starts[0].label, "door 1");
  EXPECT_NEAR(s->starts[0].east_m, 5.0, 1e-6);
  EXPECT_NEAR(s->starts[0].north_m, 6.0, 1e-6);
  ASSERT_EQ(s->mode_switches.size(), 1u);
  EXPECT_EQ(s->mode_switches[0].label, "outdoor");
  EXPECT_EQ(s->mode_switches[0].t_ns, 30 * kSecond);
  EXPECT_NEAR(s->duration_s, 70.0, 1e-9);
  EXPECT_GT(s->distance_m, 60.0);
  ASSERT_TRUE(s->evaluation && s->evaluation->position);
  EXPECT_EQ(s->evaluation->position->points, 71);
  EXPECT_NEAR(s->evaluation->position->final_m, 3.5, 0.05);  // 70 s x 0.05 m/s

  const std::string svg = Slurp(o.out);
  ASSERT_FALSE(svg.empty());
  EXPECT_TRUE(svg.rfind("<?xml", 0) == 0 || svg.rfind("<svg", 0) == 0) << svg.substr(0, 80);
  EXPECT_EQ(Count(svg, "<svg"), 1u);
  EXPECT_EQ(Count(svg, "</svg>"), 1u);
  EXPECT_EQ(Count(svg, "<g"), Count(svg, "</g>"));
  EXPECT_EQ(Count(svg, "<"), Count(svg, ">"));
  EXPECT_NE(svg.find("width=\"1200"), std::string::npos);
  // cairo writes colours as percentages: #cc6600 and #0066cc.
  EXPECT_NE(svg.find("stroke:rgb(80%,40%,0%)"), std::string::npos) << "no indoor stroke";
  EXPECT_NE(svg.find("stroke:rgb(0%,40%,80%)"), std::string::npos) << "no outdoor stroke";
  EXPECT_NE(svg.find("stroke:rgb(40%,40%,40%)"), std::string::npos) << "no truth stroke";
  EXPECT_EQ(svg.find("stroke-opacity:0.45"), std::string::npos) << "nothing on another level";
}

TEST_F(PlotTest, StairsAndLiftsAreFilledAsLinks) {
  PlotOptions o;
  o.out = dir_ / "rooms.svg";
  ASSERT_TRUE(RenderPlot(Input(), o).ok());
  const std::string kLinkFill = "fill:rgb(85%,90%,97%)";
  EXPECT_EQ(Slurp(o.out).find(kLinkFill), std::string::npos);
  map_.buildings[0].rooms[0].use = core::map::RoomUse::kStairs;
  o.out = dir_ / "stairs.svg";
  ASSERT_TRUE(RenderPlot(Input(), o).ok());
  EXPECT_EQ(Count(Slurp(o.out), kLinkFill), 1u);
}

// The pixel (x, y) of a decoded image as 0xRRGGBB.
uint32_t Pixel(cairo_surface_t* image, int x, int y) {
  const unsigned char* data = cairo_image_surface_get_data(image);
  const int stride = cairo_image_surface_get_stride(image);
  uint32_t v;
  std::copy_n(data + y * stride + 4 * x, 4, reinterpret_cast<unsigned char*>(&v));
  return v & 0xFFFFFFu;
}

TEST_F(PlotTest, PngHasTheWidthAndTheModeColours) {
  PlotOptions o;
  o.out = dir_ / "walk.PNG";
  o.width_px = 900;
  auto s = RenderPlot(Input(), o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const std::string png = Slurp(o.out);
  ASSERT_GE(png.size(), 24u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));

  cairo_surface_t* image = cairo_image_surface_create_from_png(o.out.c_str());
  ASSERT_EQ(cairo_surface_status(image), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(image), 900);
  EXPECT_EQ(cairo_image_surface_get_height(image), s->height_px);
  cairo_surface_flush(image);
  auto rgb = [](PlotRgb c) { return uint32_t{c.r} << 16 | uint32_t{c.g} << 8 | c.b; };
  int indoor = 0, outdoor = 0;
  for (int y = 0; y < cairo_image_surface_get_height(image); ++y) {
    for (int x = 0; x < cairo_image_surface_get_width(image); ++x) {
      const uint32_t v = Pixel(image, x, y);
      indoor += v == rgb(kPlotIndoorRgb);
      outdoor += v == rgb(kPlotOutdoorRgb);
    }
  }
  cairo_surface_destroy(image);
  EXPECT_GT(indoor, 100);
  EXPECT_GT(outdoor, 100);
}

TEST_F(PlotTest, OtherLevelAndNoMap) {
  PlotInput in = Input();
  PlotOptions o;
  o.out = dir_ / "upper.svg";
  o.floor = 1;
  auto s = RenderPlot(in, o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->floor, 1);
  EXPECT_EQ(s->rooms_drawn, 1);
  // Seen from upstairs the ground-floor track is faded and dashed.
  const std::string svg = Slurp(o.out);
  const size_t faded = svg.find("stroke:rgb(80%,40%,0%);stroke-opacity:0.45");
  ASSERT_NE(faded, std::string::npos);
  EXPECT_NE(svg.substr(faded, 200).find("stroke-dasharray"), std::string::npos);

  in.map = nullptr;
  in.truth.clear();
  o.out = dir_ / "bare.png";
  o.floor.reset();
  s = RenderPlot(in, o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->rooms_drawn, 0);
  ASSERT_EQ(s->starts.size(), 1u);
  EXPECT_EQ(s->starts[0].label, "start");  // no map: no door to recognise
  EXPECT_FALSE(s->evaluation.has_value());
  EXPECT_TRUE(fs::file_size(o.out) > 1000);
}

// A level's floor plan is drawn under the rooms: its outline white, its
// obstacles grey; another level's plan is not.
TEST_F(PlotTest, TheLevelsFloorPlanIsDrawn) {
  core::map::Map map = SmallMap();
  core::map::FloorPlan plan;
  plan.level = 0;
  plan.outlines = {{{-5, -5}, {60, -5}, {60, 40}, {-5, 40}}};
  plan.obstacles = {{{35, 0}, {40, 0}, {40, 5}, {35, 5}}, {{50, 20}, {55, 20}, {55, 25}, {50, 25}}};
  map.buildings[0].floor_plans.push_back(plan);
  PlotInput in = Input();
  in.map = &map;
  PlotOptions o;
  o.out = dir_ / "plan.svg";
  auto s = RenderPlot(in, o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->plan_outlines_drawn, 1);
  EXPECT_EQ(s->plan_obstacles_drawn, 2);
  const std::string svg = Slurp(o.out);
  EXPECT_NE(svg.find("fill:rgb(86%,86%,84%)"), std::string::npos);  // the obstacles
  // Without the plan nothing of it.
  PlotInput bare = Input();
  PlotOptions ob;
  ob.out = dir_ / "noplan.svg";
  auto without = RenderPlot(bare, ob);
  ASSERT_TRUE(without.ok());
  EXPECT_EQ(without->plan_outlines_drawn, 0);
  o.floor = 1;
  o.out = dir_ / "plan_upper.svg";
  s = RenderPlot(in, o);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->plan_outlines_drawn, 0);
  EXPECT_EQ(s->plan_obstacles_drawn, 0);
}

TEST_F(PlotTest, ErrorsNameTheProblem) {
  PlotOptions o;
  o.out = dir_ / "walk.pdf";
  auto s = RenderPlot(Input(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find(".svg or .png"), std::string::npos);
  EXPECT_NE(s.status().message().find("walk.pdf"), std::string::npos);
  EXPECT_FALSE(fs::exists(o.out));

  o.out = dir_ / "empty.svg";
  PlotInput empty;
  s = RenderPlot(empty, o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_NE(s.status().message().find("track is empty"), std::string::npos);

  PlotInput unpositioned = Input();
  for (auto& p : unpositioned.track) p.lat_deg = p.lon_deg = std::nullopt;
  s = RenderPlot(unpositioned, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("no track row has a position"), std::string::npos);

  o.out = dir_ / "walk.svg";
  o.building_id = "annex";
  s = RenderPlot(Input(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("'annex' is not in the map (it has: hall)"),
            std::string::npos);

  o.building_id.reset();
  o.width_px = 100;
  s = RenderPlot(Input(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("--width"), std::string::npos);

  o.width_px = 800;
  o.out = dir_ / "no" / "such" / "dir" / "walk.png";
  s = RenderPlot(Input(), o);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), core::StatusCode::kDataLoss);
  EXPECT_NE(s.status().message().find("cannot write " + o.out.string()), std::string::npos);
}

// --truth takes every truth input of `seamnav eval`.
TEST_F(PlotTest, TruthFilesAreRecognised) {
  auto write = [&](const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  };
  auto sim = ReadAnyTruth(
      write("sim.truth.csv", std::string(kTruthCsvHeader) +
                                 "\n1.000000000,49.0,11.0,0,indoor,0,0.000,tick,0,0,0,90,indoor,"
                                 "hall,walking\n2.000000000,49.00001,11.0,0,outdoor,2,1.100,tick,"
                                 "0,1.1,0,0,open,open,walking\n"));
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  ASSERT_EQ(sim->size(), 2u);
  EXPECT_EQ((*sim)[1].indoor, false);

  auto reference = ReadAnyTruth(write("ref.csv", "1.5,49.0,11.0,0\n2.5,49.0001,11.0,1\n"));
  ASSERT_TRUE(reference.ok()) << reference.status().ToString();
  ASSERT_EQ(reference->size(), 2u);
  EXPECT_EQ((*reference)[1].floor, 1);

  auto ipin = ReadAnyTruth(
      write("log.txt", "% comment\nPOSI;61.4235;1;49.461316433032;11.110964442580;0;100\n"));
  ASSERT_TRUE(ipin.ok()) << ipin.status().ToString();
  ASSERT_EQ(ipin->size(), 1u);
  EXPECT_NEAR((*ipin)[0].lat_deg, 49.461316433032, 1e-12);
}

// The command end to end on files: a track CSV and a truth CSV.
TEST_F(PlotTest, CommandDrawsFromFiles) {
  const Walk w = SyntheticWalk();
  {
    std::ofstream track(dir_ / "track.csv");
    track << "t_s,lat_deg,lon_deg,floor,mode,step_count\n";
    for (const auto& p : w.track) {
      track << std::setprecision(12) << p.t_ns * 1e-9 << ',' << *p.lat_deg << ',' << *p.lon_deg
            << ",0," << core::detect::ModeName(*p.mode) << ',' << *p.step_count << '\n';
    }
    std::ofstream truth(dir_ / "truth.csv");
    truth << "t_s,lat_deg,lon_deg,floor,mode\n";
    for (const auto& p : w.truth) {
      truth << std::setprecision(12) << p.t_ns * 1e-9 << ',' << p.lat_deg << ',' << p.lon_deg
            << ",0," << (*p.indoor ? "indoor" : "outdoor") << '\n';
    }
  }
  PlotCommandOptions o;
  o.track = dir_ / "track.csv";
  o.truth = dir_ / "truth.csv";
  o.plot.out = dir_ / "cmd.svg";
  EXPECT_EQ(RunPlot(o, {}), 0);
  EXPECT_GT(fs::file_size(o.plot.out), 1000u);

  o.map = dir_ / "map.geojson";
  const MapLoader unavailable =
      [](const std::string& path,
         bool) -> core::StatusOr<std::shared_ptr<const core::map::IndoorMap>> {
    return core::FailedPrecondition("--map " + path + ": no GeoJSON map reader");
  };
  EXPECT_EQ(RunPlot(o, unavailable), 1);
  o.map.clear();
  o.plot.out = dir_ / "cmd.jpg";
  EXPECT_EQ(RunPlot(o, {}), 2);
  o.plot.out = dir_ / "cmd.svg";
  o.server = "127.0.0.1:1";
  EXPECT_EQ(RunPlot(o, {}), 2);  // --track and --server
}

}  // namespace
}  // namespace seamnav::client
