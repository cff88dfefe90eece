// Floor-plan images: the PNG decoder (mapformats/png_image.h) on every
// colour type, depth and filter, what it refuses, and the floor plan made of
// an image (mapformats/floor_plan_image.h), on made images and on the ILC
// 2020 floor images when the recordings are present.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "client/logs/ilc_log.h"
#include "core/geo/wgs84.h"
#include "core/map/indoor_map.h"
#include "mapformats/floor_plan_image.h"
#include "mapformats/map_geojson.h"
#include "mapformats/png_image.h"
#include "tests/util/png_writer.h"
#include "tests/util/test_data.h"

namespace seamnav::formats {
namespace {

using testing::PngWriterOptions;
using testing::WritePng;
using testing::WriteRgbaPng;

constexpr size_t kPixels = size_t{1} << 24;
constexpr uint32_t kSide = 16384;

std::tuple<int, int, int, int> Colourful(uint32_t x, uint32_t y) {
  return {static_cast<int>(x * 37 % 256), static_cast<int>(y * 91 % 256),
          static_cast<int>((x * y * 13 + 7) % 256), static_cast<int>((x + 3 * y) * 29 % 256)};
}

uint8_t Luma(int r, int g, int b) {
  return static_cast<uint8_t>((299 * r + 587 * g + 114 * b + 500) / 1000);
}

class PngFilters : public ::testing::TestWithParam<int> {};

TEST_P(PngFilters, RgbaDecodesToLuminanceAndAlphaWithEveryRowFilter) {
  PngWriterOptions o;
  o.filter = GetParam();
  const std::string png = WriteRgbaPng(13, 9, Colourful, o);
  auto image = DecodePng(png, kPixels, kSide);
  ASSERT_TRUE(image.ok()) << image.status().message();
  ASSERT_EQ(image->width, 13u);
  ASSERT_EQ(image->height, 9u);
  for (uint32_t y = 0; y < 9; ++y) {
    for (uint32_t x = 0; x < 13; ++x) {
      const auto [r, g, b, a] = Colourful(x, y);
      EXPECT_EQ(image->luminance[y * 13 + x], Luma(r, g, b)) << x << "," << y;
      EXPECT_EQ(image->alpha[y * 13 + x], a) << x << "," << y;
    }
  }
}
INSTANTIATE_TEST_SUITE_P(AllFilters, PngFilters, ::testing::Values(0, 1, 2, 3, 4));

TEST(Png, GreyAtEveryBitDepthWithItsTransparentKey) {
  for (const int depth : {1, 2, 4, 8, 16}) {
    const uint32_t width = 11;  // rows of 1, 2, 4 bits end in a partial byte
    const int max = (1 << depth) - 1;
    std::vector<std::string> rows;
    std::vector<int> values;
    for (uint32_t y = 0; y < 3; ++y) {
      std::string row((width * depth + 7) / 8, '\0');
      for (uint32_t x = 0; x < width; ++x) {
        const int v = static_cast<int>((x * 5 + y * 3) % (max + 1));
        values.push_back(v);
        if (depth == 16) {
          row[2 * x] = static_cast<char>(v >> 8);
          row[2 * x + 1] = static_cast<char>(v & 0xff);
        } else if (depth == 8) {
          row[x] = static_cast<char>(v);
        } else {
          const size_t bit = x * depth;
          row[bit / 8] = static_cast<char>(row[bit / 8] | (v << (8 - depth - bit % 8)));
        }
      }
      rows.push_back(row);
    }
    PngWriterOptions o;
    o.colour = 0;
    o.depth = depth;
    o.filter = depth == 16 ? 4 : 1;
    const int key = values[4];
    o.trns = std::string{static_cast<char>(key >> 8), static_cast<char>(key & 0xff)};
    auto image = DecodePng(WritePng(width, 3, rows, o), kPixels, kSide);
    ASSERT_TRUE(image.ok()) << depth << ": " << image.status().message();
    for (size_t i = 0; i < values.size(); ++i) {
      const int expected = depth == 16 ? values[i] >> 8 : values[i] * 255 / max;
      EXPECT_EQ(image->luminance[i], expected) << "depth " << depth << " pixel " << i;
      EXPECT_EQ(image->alpha[i], values[i] == key ? 0 : 255) << "depth " << depth << " pixel " << i;
    }
  }
}

TEST(Png, PaletteWithTransparencyAndIndexesPastThePaletteRefused) {
  PngWriterOptions o;
  o.colour = 3;
  o.depth = 4;
  o.palette = std::string("\xff\xff\xff\x00\x00\x00\x80\xc0\xe0", 9);  // white, black, blue
  o.trns = std::string("\xff\xff\x00", 3);                             // blue transparent
  // Two rows of five 4-bit indexes: 0 1 2 0 1 / 2 2 1 0 0.
  std::vector<std::string> rows = {std::string("\x01\x20\x10", 3), std::string("\x22\x10\x00", 3)};
  auto image = DecodePng(WritePng(5, 2, rows, o), kPixels, kSide);
  ASSERT_TRUE(image.ok()) << image.status().message();
  EXPECT_EQ(image->luminance,
            (std::vector<uint8_t>{255, 0, Luma(0x80, 0xc0, 0xe0), 255, 0, Luma(0x80, 0xc0, 0xe0),
                                  Luma(0x80, 0xc0, 0xe0), 0, 255, 255}));
  EXPECT_EQ(image->alpha, (std::vector<uint8_t>{255, 255, 0, 255, 255, 0, 0, 255, 255, 255}));
  rows[1] = std::string("\x23\x10\x00", 3);  // index 3 of a 3-entry palette
  auto bad = DecodePng(WritePng(5, 2, rows, o), kPixels, kSide);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("palette index 3"), std::string::npos)
      << bad.status().message();
}

std::string Refusal(const std::string& png, size_t max_pixels = kPixels) {
  auto image = DecodePng(png, max_pixels, kSide);
  EXPECT_FALSE(image.ok());
  if (image.ok()) return "";
  EXPECT_EQ(image.status().code(), core::StatusCode::kInvalidArgument);
  return image.status().message();
}

TEST(Png, DamagedAndHostileFilesAreRefusedWithTheReason) {
  auto grey = [](uint32_t w, uint32_t h, PngWriterOptions o) {
    o.colour = 0;
    o.depth = 8;
    return WritePng(w, h, std::vector<std::string>(h, std::string(w, '\x7f')), o);
  };
  EXPECT_NE(Refusal("GIF89a").find("signature"), std::string::npos);
  {
    PngWriterOptions o;
    o.interlaced = true;
    EXPECT_NE(Refusal(grey(4, 4, o)).find("interlaced"), std::string::npos);
  }
  {
    // A header claiming 30000 x 30000 over a few bytes of data: refused at
    // the header, nothing inflated.
    PngWriterOptions o;
    o.declared_width = o.declared_height = 30000;
    const std::string why = Refusal(grey(4, 4, o));
    EXPECT_NE(why.find("IHDR: 30000 x 30000 pixels is more than allowed"), std::string::npos)
        << why;
  }
  EXPECT_NE(Refusal(grey(64, 64, {}), 1000).find("at most 1000 pixels"), std::string::npos);
  {
    PngWriterOptions o;
    o.bad_crc = true;
    EXPECT_NE(Refusal(grey(4, 4, o)).find("IDAT: CRC mismatch"), std::string::npos);
  }
  {
    PngWriterOptions o;
    o.extra_bytes = 1 << 20;  // a megabyte of zeros more than 4 x 4 pixels need
    EXPECT_NE(Refusal(grey(4, 4, o)).find("inflates to more than the 20 bytes"), std::string::npos);
  }
  {
    PngWriterOptions o;
    o.cut_bytes = 6;
    EXPECT_NE(Refusal(grey(40, 40, o)).find("IDAT"), std::string::npos);
  }
  {
    PngWriterOptions o;
    o.depth = 8;
    o.colour = 0;
    // Filter type 9 on the first row.
    std::string png = WritePng(3, 1, {std::string("\x01\x02\x03", 3)}, o);
    // Rewrite it with a valid stream holding the bad filter byte.
    std::string raw("\x09\x01\x02\x03", 4);
    uLongf size = compressBound(4);
    std::string z(size, '\0');
    compress2(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
              4, 6);
    z.resize(size);
    std::string out = png.substr(0, 8 + 25);  // signature and IHDR
    testing::PngChunk(&out, "IDAT", z);
    testing::PngChunk(&out, "IEND", "");
    EXPECT_NE(Refusal(out).find("row 0 has unknown filter type 9"), std::string::npos);
  }
  {
    std::string png = grey(4, 4, {});
    std::string out = png.substr(0, 8 + 25);
    testing::PngChunk(&out, "ABCD", "x");  // unknown critical chunk
    out += png.substr(8 + 25);
    EXPECT_NE(Refusal(out).find("ABCD: unknown critical chunk"), std::string::npos);
    std::string ancillary = png.substr(0, 8 + 25);
    testing::PngChunk(&ancillary, "tEXt", "Title\0plan");  // skipped
    ancillary += png.substr(8 + 25);
    EXPECT_TRUE(DecodePng(ancillary, kPixels, kSide).ok());
  }
  EXPECT_NE(Refusal(grey(4, 4, {}).substr(0, 40)).find("truncated"), std::string::npos);
}

// A 20 x 10 plan: black border, white floor, a blue shop, transparent
// beyond its right edge.
std::tuple<int, int, int, int> SmallPlan(uint32_t x, uint32_t y) {
  if (x >= 18) return {0, 0, 0, 0};
  if (x == 0 || y == 0 || y == 9 || x == 17) return {0, 0, 0, 255};
  if (x >= 10 && x < 14 && y >= 3 && y < 7) return {190, 230, 242, 255};
  return {255, 255, 255, 255};
}

FloorPlanImageImport SmallImport() {
  FloorPlanImageImport i;
  i.plan.building_id = "mall";
  i.plan.level = 1;
  i.plan.level_name = "L1";
  i.georef = {30.0, 120.0, 0.0, 0.5};
  return i;
}

TEST(FloorPlanImage, PixelsAreClassifiedAndPlacedAtTheGeoreference) {
  auto doc = ParseFloorPlanImage(WriteRgbaPng(20, 10, SmallPlan), SmallImport());
  ASSERT_TRUE(doc.ok()) << doc.status().message();
  EXPECT_EQ(doc->width, 20u);
  EXPECT_EQ(doc->outside_pixels, 20u);
  EXPECT_EQ(doc->walkable_pixels, 16u * 8u - 16u);
  EXPECT_EQ(doc->blocked_pixels, 200u - 20u - 112u);
  const auto& b = doc->map.buildings.at(0);
  EXPECT_EQ(b.id, "mall");
  EXPECT_EQ(b.origin.lat_deg, 30.0);
  EXPECT_EQ(b.origin.lon_deg, 120.0);
  ASSERT_EQ(b.levels.size(), 1u);
  EXPECT_EQ(b.levels[0].index, 1);
  ASSERT_EQ(b.floor_plans.size(), 1u);
  const auto& fp = b.floor_plans[0];
  EXPECT_TRUE(fp.outlines.empty());
  ASSERT_TRUE(fp.raster.has_value());
  EXPECT_EQ(fp.raster->centre.east_m, 0.0);
  // The map matcher's grid: the floor walkable, the shop and border not,
  // beyond the transparent edge outside the footprint.
  auto indoor = core::map::IndoorMap::Create(doc->map);
  ASSERT_TRUE(indoor.ok()) << indoor.status().message();
  const auto grid = indoor->WalkableOf(indoor->map().buildings.at(0), 1);
  ASSERT_NE(grid, nullptr);
  auto at = [&](uint32_t u, uint32_t v) { return fp.raster->PixelCentre(u, v); };
  for (const auto& [u, v, walkable] : {std::tuple{3u, 4u, true}, std::tuple{11u, 4u, false},
                                       std::tuple{0u, 4u, false}, std::tuple{16u, 8u, true}}) {
    const auto p = at(u, v);
    EXPECT_EQ(grid->Walkable(p.east_m, p.north_m), walkable) << u << "," << v;
  }
  EXPECT_TRUE(grid->InFootprint(at(11, 4).east_m, at(11, 4).north_m));
  EXPECT_FALSE(grid->InFootprint(at(19, 4).east_m, at(19, 4).north_m));
  // The pixel centres are 0.5 m apart east and south of the top-left corner.
  EXPECT_NEAR(at(0, 0).east_m, -4.75, 1e-12);
  EXPECT_NEAR(at(0, 0).north_m, 2.25, 1e-12);
}

TEST(FloorPlanImage, ClassificationThresholdsAndGeorefErrorsNameTheField) {
  const std::string png = WriteRgbaPng(20, 10, SmallPlan);
  FloorPlanImageImport i = SmallImport();
  i.classes.walkable_min_luminance = 180;  // the light-blue shop becomes walkable
  auto doc = ParseFloorPlanImage(png, i);
  ASSERT_TRUE(doc.ok()) << doc.status().message();
  EXPECT_EQ(doc->walkable_pixels, 16u * 8u);
  i.classes.walkable_min_luminance = 256;
  EXPECT_NE(ParseFloorPlanImage(png, i).status().message().find("walkable_min_luminance: 256"),
            std::string::npos);
  for (const auto& [georef, field] :
       {std::pair{ImageGeoref{95.0, 120.0, 0.0, 0.5}, "georef.centre_lat_deg"},
        std::pair{ImageGeoref{30.0, 181.0, 0.0, 0.5}, "georef.centre_lon_deg"},
        std::pair{ImageGeoref{30.0, 120.0, NAN, 0.5}, "georef.rotation_deg"},
        std::pair{ImageGeoref{30.0, 120.0, 0.0, 0.0}, "georef.m_per_px: 0 is outside"},
        std::pair{ImageGeoref{30.0, 120.0, 0.0, 50.0}, "georef.m_per_px: 50"}}) {
    FloorPlanImageImport g = SmallImport();
    g.georef = georef;
    auto r = ParseFloorPlanImage(png, g);
    ASSERT_FALSE(r.ok()) << field;
    EXPECT_NE(r.status().message().find(field), std::string::npos) << r.status().message();
  }
  // All dark: nothing to walk on.
  auto dark = ParseFloorPlanImage(WriteRgbaPng(4, 4,
                                               [](uint32_t, uint32_t) {
                                                 return std::tuple{20, 20, 20, 255};
                                               }),
                                  SmallImport());
  EXPECT_NE(dark.status().message().find("no walkable pixel"), std::string::npos);
  // All floor and no outline: with outside_from_edge it is all outside.
  FloorPlanImageImport open_plan = SmallImport();
  open_plan.classes.outside_from_edge = true;
  auto open = ParseFloorPlanImage(WriteRgbaPng(40, 40,
                                               [](uint32_t, uint32_t) {
                                                 return std::tuple{255, 255, 255, 255};
                                               }),
                                  open_plan);
  EXPECT_NE(open.status().message().find("connects to the image's edge"), std::string::npos)
      << open.status().message();
  // The PNG's own problem is named under image.
  EXPECT_NE(ParseFloorPlanImage("not a png", SmallImport())
                .status()
                .message()
                .find("image: PNG: not a PNG file"),
            std::string::npos);
}

TEST(FloorPlanImage, GeorefTextNamesThePartThatIsWrong) {
  auto g = ParseImageGeoref("30.2745,120.1302,-15.5,0.3");
  ASSERT_TRUE(g.ok()) << g.status().message();
  EXPECT_EQ(g->centre_lat_deg, 30.2745);
  EXPECT_EQ(g->centre_lon_deg, 120.1302);
  EXPECT_EQ(g->rotation_deg, -15.5);
  EXPECT_EQ(g->m_per_px, 0.3);
  EXPECT_NE(ParseImageGeoref("30,120,0").status().message().find("need LAT,LON"),
            std::string::npos);
  EXPECT_NE(ParseImageGeoref("30,120,x,0.3").status().message().find("ROTATION_DEG \"x\""),
            std::string::npos);
  EXPECT_NE(ParseImageGeoref("30,120,0,0.3,9").status().message().find("M_PER_PX"),
            std::string::npos);
}

// The ILC 2020 floor images, placed like their GeoJSON plans (the image
// covers the plan's bounding box): the waypoints of every walk are on the
// image's walkable ground (the surveyors stood in the concourse), or within
// a metre of it.
TEST(FloorPlanImage, IlcFloorImagesHoldTheWaypoints) {
  SEAMNAV_REQUIRE_DATA("ilc2020");
  int floors = 0;
  for (const char* site : {"site1", "site2"}) {
    const auto floor = data_dir / site / "F1";
    if (!std::filesystem::exists(floor / "floor_image.png")) continue;
    auto georef = logs::ReadIlcGeoref(floor / "geojson_map.json", floor / "floor_info.json");
    ASSERT_TRUE(georef.ok()) << georef.status().message();
    auto png = logs::ReadWholeFile(floor / "floor_image.png");
    ASSERT_TRUE(png.ok());
    FloorPlanImageImport import = SmallImport();
    import.georef.centre_lat_deg = (georef->lat_min + georef->lat_max) / 2;
    import.georef.centre_lon_deg = (georef->lon_min + georef->lon_max) / 2;
    auto probe = DecodePng(*png, kPixels, kSide);
    ASSERT_TRUE(probe.ok()) << probe.status().message();
    import.georef.m_per_px = georef->width_m / probe->width;
    // The concourse and the surroundings are both transparent; the drawn
    // outline tells them apart.
    import.classes.transparent_walkable = true;
    import.classes.outside_from_edge = true;
    auto doc = ParseFloorPlanImage(*png, import);
    ASSERT_TRUE(doc.ok()) << doc.status().message();
    const auto& b = doc->map.buildings[0];
    const auto& raster = *b.floor_plans[0].raster;
    const core::geo::LocalFrame frame(b.origin);
    int on = 0, near = 0, total = 0;
    for (const auto& walk : std::filesystem::directory_iterator(floor / "path_data_files")) {
      auto log = logs::ReadIlcLog(walk.path());
      ASSERT_TRUE(log.ok()) << log.status().message();
      for (const auto& w : log->waypoints) {
        const core::geo::Geodetic g = georef->ToGeodetic(w.x_m, w.y_m);
        const core::map::Point2 p = TangentPlanePoint(frame, g.lat_deg, g.lon_deg);
        ++total;
        if (raster.Sample(p.east_m, p.north_m) == core::map::Occupancy::kWalkable) {
          ++on;
          continue;
        }
        bool close = false;
        for (double dx = -1.0; dx <= 1.0 && !close; dx += 0.25) {
          for (double dy = -1.0; dy <= 1.0 && !close; dy += 0.25) {
            close = raster.Sample(p.east_m + dx, p.north_m + dy) == core::map::Occupancy::kWalkable;
          }
        }
        near += close;
      }
    }
    std::printf(
        "%s: %d of %d waypoints on walkable pixels, %d within 1 m; %zu walkable, %zu "
        "blocked, %zu outside pixels\n",
        site, on, total, near, doc->walkable_pixels, doc->blocked_pixels, doc->outside_pixels);
    EXPECT_GT(total, 100) << site;
    EXPECT_GE(on, total * 95 / 100) << site << ": " << on << " of " << total << " on walkable";
    EXPECT_EQ(on + near, total) << site;
    ++floors;
  }
  if (floors == 0) GTEST_SKIP() << "no ILC floor images";
}

}  // namespace
}  // namespace seamnav::formats
