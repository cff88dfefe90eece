// Floor plans as occupancy rasters (core/map/occupancy.h): placement,
// rotation, the storage codec, and the walkable grid built from them.
#include "core/map/occupancy.h"

#include <gtest/gtest.h>

#include "core/map/walkable.h"

namespace seamnav::core::map {
namespace {

// w x h pixels of `fill`, 0.5 m each, centred on (10, 20).
OccupancyRaster Raster(uint32_t w, uint32_t h, Occupancy fill = Occupancy::kWalkable) {
  OccupancyRaster r;
  r.width = w;
  r.height = h;
  r.m_per_px = 0.5;
  r.centre = {10.0, 20.0};
  r.cells.assign(static_cast<size_t>(w) * h, static_cast<uint8_t>(fill));
  return r;
}

void Set(OccupancyRaster& r, uint32_t u, uint32_t v, Occupancy o) {
  r.cells[static_cast<size_t>(v) * r.width + u] = static_cast<uint8_t>(o);
}

TEST(OccupancyRaster, NorthUpPixelsLieEastAndSouthOfTheTopLeftCorner) {
  OccupancyRaster r = Raster(4, 2);
  Set(r, 0, 0, Occupancy::kBlocked);
  // Top-left pixel's centre: 1.75 m west and 0.25 m north of the centre.
  const Point2 p = r.PixelCentre(0, 0);
  EXPECT_NEAR(p.east_m, 10.0 - 0.75, 1e-12);
  EXPECT_NEAR(p.north_m, 20.0 + 0.25, 1e-12);
  EXPECT_EQ(r.Sample(p.east_m, p.north_m), Occupancy::kBlocked);
  EXPECT_EQ(r.Sample(10.9, 19.6), Occupancy::kWalkable);  // bottom-right pixel
  EXPECT_EQ(r.Sample(11.1, 20.0), Occupancy::kOutside);   // beyond the right edge
  EXPECT_EQ(r.Sample(10.0, 20.6), Occupancy::kOutside);   // beyond the top edge
  const auto corners = r.Corners();
  ASSERT_EQ(corners.size(), 4u);
  EXPECT_NEAR(corners[0].east_m, 9.0, 1e-12);  // top-left
  EXPECT_NEAR(corners[0].north_m, 20.5, 1e-12);
  EXPECT_NEAR(corners[2].east_m, 11.0, 1e-12);  // bottom-right
  EXPECT_NEAR(corners[2].north_m, 19.5, 1e-12);
}

TEST(OccupancyRaster, RotationTurnsTheImageClockwise) {
  // Up pointing east: the top row runs north to south on the east side.
  OccupancyRaster r = Raster(4, 2);
  r.rotation_deg = 90.0;
  Set(r, 0, 0, Occupancy::kBlocked);
  const Point2 p = r.PixelCentre(0, 0);
  EXPECT_NEAR(p.east_m, 10.25, 1e-12);
  EXPECT_NEAR(p.north_m, 20.75, 1e-12);
  EXPECT_EQ(r.Sample(10.25, 20.75), Occupancy::kBlocked);
  EXPECT_EQ(r.Sample(10.25, 19.25), Occupancy::kWalkable);  // pixel (3, 0)
  EXPECT_EQ(r.Sample(10.75, 20.0), Occupancy::kOutside);    // the image is 1 m wide east-west
  for (uint32_t v = 0; v < r.height; ++v) {
    for (uint32_t u = 0; u < r.width; ++u) {
      const Point2 c = r.PixelCentre(u, v);
      EXPECT_EQ(r.Sample(c.east_m, c.north_m), r.At(u, v)) << u << "," << v;
    }
  }
}

TEST(OccupancyRaster, EncodeDecodeRoundTripsAndDamageIsNamed) {
  OccupancyRaster r = Raster(300, 7, Occupancy::kOutside);
  r.rotation_deg = -12.5;
  for (uint32_t u = 0; u < 300; u += 3) Set(r, u, 3, Occupancy::kBlocked);
  for (uint32_t u = 10; u < 290; ++u) Set(r, u, 5, Occupancy::kWalkable);
  const std::string bytes = EncodeRaster(r);
  auto back = DecodeRaster(bytes);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->width, r.width);
  EXPECT_EQ(back->height, r.height);
  EXPECT_EQ(back->m_per_px, r.m_per_px);
  EXPECT_EQ(back->rotation_deg, r.rotation_deg);
  EXPECT_EQ(back->centre.east_m, r.centre.east_m);
  EXPECT_EQ(back->centre.north_m, r.centre.north_m);
  EXPECT_EQ(back->cells, r.cells);
  // Long runs take several LEB128 bytes: a 2,100-pixel image of one value
  // is the header and 3 bytes.
  EXPECT_EQ(EncodeRaster(Raster(300, 7)).size(), 44u + 3u);

  auto err = DecodeRaster(bytes.substr(0, bytes.size() - 1));
  ASSERT_FALSE(err.ok());
  EXPECT_EQ(err.status().code(), StatusCode::kDataLoss);
  std::string bad = bytes;
  bad[44] = 7;  // the first run's value
  EXPECT_NE(DecodeRaster(bad).status().message().find("bad cell value 7"), std::string::npos);
  EXPECT_NE(DecodeRaster("SNR0").status().message().find("header"), std::string::npos);
  std::string longer = bytes + std::string("\x00\x05", 2);
  EXPECT_NE(DecodeRaster(longer).status().message().find("exceed"), std::string::npos);
}

TEST(OccupancyRaster, ErrorsNameTheField) {
  OccupancyRaster r = Raster(4, 4);
  EXPECT_TRUE(RasterErrors(r).empty());
  r.m_per_px = 0.0;
  r.cells.pop_back();
  const auto errors = RasterErrors(r);
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NE(errors[0].find("15 cells for 4 x 4"), std::string::npos);
  EXPECT_NE(errors[1].find("m_per_px"), std::string::npos);
  OccupancyRaster huge = Raster(1, 1);
  huge.width = huge.height = 30000;
  EXPECT_NE(RasterErrors(huge)[0].find("30000 x 30000"), std::string::npos);
}

// An 8 m x 8 m room of 5 cm pixels (12 m x 12 m of image) in a 1 m band of blocked
// border, outside beyond it; a wall one pixel thin from the room's south-west to its
// north-east corner, with no gap.
OccupancyRaster DiagonalWallRoom() {
  OccupancyRaster r = Raster(240, 240, Occupancy::kOutside);
  r.m_per_px = 0.05;
  r.centre = {0.0, 0.0};
  for (uint32_t v = 20; v < 220; ++v) {
    for (uint32_t u = 20; u < 220; ++u) {
      const bool border = u < 40 || v < 40 || u >= 200 || v >= 200;
      Set(r, u, v, border ? Occupancy::kBlocked : Occupancy::kWalkable);
    }
  }
  for (uint32_t k = 40; k < 200; ++k) Set(r, k, 239 - k, Occupancy::kBlocked);
  return r;
}

TEST(WalkableGridRaster, APixelThinDiagonalWallStopsEveryStepAcrossIt) {
  const OccupancyRaster r = DiagonalWallRoom();
  LevelPlan plan;
  plan.raster = &r;
  const WalkableGrid g = WalkableGrid::Build(plan);
  ASSERT_FALSE(g.empty());
  // Both sides of the wall are walkable and in the footprint.
  EXPECT_TRUE(g.Walkable(-2.0, 2.0));
  EXPECT_TRUE(g.Walkable(2.0, -2.0));
  EXPECT_TRUE(g.InFootprint(-2.0, 2.0));
  EXPECT_GT(g.FootprintDepthM(0.0, 0.0), 4.0);
  // The border is blocked, beyond the image is outside the footprint.
  EXPECT_FALSE(g.Walkable(-4.5, 0.0));
  EXPECT_TRUE(g.InFootprint(-4.5, 0.0));
  EXPECT_FALSE(g.InFootprint(-5.8, 0.0));
  EXPECT_FALSE(g.Walkable(7.0, 0.0));
  // No step from the north-west half to the south-east half gets through.
  int crossings = 0;
  for (double s = -3.4; s <= 3.4; s += 0.07) {
    for (const double d : {0.3, 0.6, 1.2}) {
      crossings += g.StepClear(s - d, s + d, s + d, s - d);
    }
  }
  EXPECT_EQ(crossings, 0);
  // Steps along the wall, on either side, are clear.
  EXPECT_TRUE(g.StepClear(-2.0, -1.0, 1.0, 2.0));
  EXPECT_TRUE(g.StepClear(-1.0, -2.0, 2.0, 1.0));
}

TEST(WalkableGridRaster, AnInvalidRasterBuildsNoGridOfItsOwn) {
  OccupancyRaster r = DiagonalWallRoom();
  r.cells.resize(10);
  LevelPlan plan;
  plan.raster = &r;
  EXPECT_TRUE(WalkableGrid::Build(plan).empty());
}

}  // namespace
}  // namespace seamnav::core::map
