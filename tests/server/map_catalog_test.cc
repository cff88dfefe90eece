// The map catalogue (Maps.ImportMap without gRPC) over a real SQLite file:
// plain GeoJSON floor plans become stored, shared walkable grids, on a
// building of their own or on a level of an existing one; seamnav.map/1
// re-imports keep them; bad requests name the field and store nothing.
#include "server/sessions/map_catalog.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/geo/wgs84.h"
#include "server/storage/store.h"
#include "tests/util/imdf_venue.h"
#include "tests/util/png_writer.h"
#include "tests/util/zip_writer.h"

namespace seamnav::server {
namespace {

// A plan of about 48 x 33 m near Hangzhou: the floor outline, then a shop
// (a square of about 10 m) in its middle, and a point (skipped).
constexpr char kPlan[] = R"({"type":"FeatureCollection","features":[
 {"type":"Feature","properties":{"type":"floor"},"geometry":{"type":"Polygon","coordinates":
   [[[120.0,30.0],[120.0005,30.0],[120.0005,30.0003],[120.0,30.0003],[120.0,30.0]]]}},
 {"type":"Feature","properties":{"type":"shop","name":"Tea"},"geometry":{"type":"Polygon",
   "coordinates":[[[120.0002,30.0001],[120.0003,30.0001],[120.0003,30.0002],[120.0002,30.0002],
   [120.0002,30.0001]]]}},
 {"type":"Feature","properties":{},"geometry":{"type":"Point","coordinates":[120.0001,30.0001]}}
]})";

// A seamnav.map/1 building whose origin is the plan's south-west corner, with
// a level 0 and a door, and a level 1.
constexpr char kBuilding[] = R"({"type":"FeatureCollection","schema":"seamnav.map/1","features":[
 {"type":"Feature","id":"mall","geometry":{"type":"Point","coordinates":[120.0,30.0]},
  "properties":{"feature_type":"building","name":"Mall",
                "origin":{"lat_deg":30.0,"lon_deg":120.0,"alt_m":10.0}}},
 {"type":"Feature","geometry":null,
  "properties":{"feature_type":"level","building_id":"mall","level":0,"name":"G"}},
 {"type":"Feature","geometry":null,
  "properties":{"feature_type":"level","building_id":"mall","level":1,"name":"1"}},
 {"type":"Feature","id":"d1","geometry":{"type":"Point","coordinates":[120.0001,30.00005]},
  "properties":{"feature_type":"opening","building_id":"mall","level":0,"text":"G-01",
                "corridor_bearing_deg":90.0,"side":"left"}}
]})";

class MapCatalogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("seamnav_map_catalog_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    Reopen();
  }
  void TearDown() override {
    catalog_.reset();
    store_.reset();
    std::filesystem::remove_all(dir_);
  }
  void Reopen() {
    catalog_.reset();
    store_.reset();
    storage::StoreOptions options;
    options.path = (dir_ / "s.db").string();
    auto store = storage::Store::Open(options);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    store_ = std::move(*store);
    catalog_ = std::make_unique<MapCatalog>(store_.get());
    ASSERT_TRUE(catalog_->Load().ok());
  }
  static v1::ImportMapRequest Plan(const std::string& building, int level,
                                   const std::string& geojson = kPlan) {
    v1::ImportMapRequest r;
    r.set_format(v1::MAP_FORMAT_FLOOR_PLAN_GEOJSON);
    r.set_geojson(geojson);
    r.set_building_id(building);
    r.set_level(level);
    return r;
  }
  static v1::ImportMapRequest Seamnav(const std::string& geojson) {
    v1::ImportMapRequest r;
    r.set_geojson(geojson);
    return r;
  }
  const core::map::Building* Find(const std::string& id) const {
    auto map = catalog_->map();
    return map ? map->FindBuilding(id) : nullptr;
  }

  std::filesystem::path dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<MapCatalog> catalog_;
};

// Where a plan vertex is on the earth, from its building's frame.
core::geo::Geodetic OnEarth(const core::map::Building& b, const core::map::Point2& p) {
  return core::geo::LocalFrame(b.origin).ToGeodetic({p.east_m, p.north_m, 0.0});
}

TEST_F(MapCatalogTest, AFloorPlanMakesABuildingWhoseGridSurvivesARestart) {
  auto response = catalog_->Import(Plan("hz-mall", 2));
  ASSERT_TRUE(response.ok()) << response.status().ToString();
  ASSERT_EQ(response->building_ids_size(), 1);
  EXPECT_EQ(response->building_ids(0), "hz-mall");
  EXPECT_EQ(response->levels(), 1);
  EXPECT_EQ(response->floor_plans(), 1);

  auto check = [&] {
    const core::map::Building* b = Find("hz-mall");
    ASSERT_NE(b, nullptr);
    ASSERT_EQ(b->floor_plans.size(), 1u);
    EXPECT_EQ(b->floor_plans[0].level, 2);
    EXPECT_EQ(b->floor_plans[0].outlines.size(), 1u);
    EXPECT_EQ(b->floor_plans[0].obstacles.size(), 1u);
    auto map = catalog_->map();
    auto grid = map->WalkableOf(*b, 2);
    ASSERT_NE(grid, nullptr);
    // The corridor beside the shop is walkable, the shop is not.
    const core::geo::LocalFrame frame(b->origin);
    auto at = [&](double lon, double lat) {
      const core::geo::Enu e = frame.ToEnu({lat, lon, 0.0});
      return grid->Walkable(e.east_m, e.north_m);
    };
    EXPECT_TRUE(at(120.0001, 30.00005));
    EXPECT_FALSE(at(120.00025, 30.00015));
    EXPECT_FALSE(at(120.0007, 30.00015));  // outside the outline
    ASSERT_TRUE(map->LocateOnPlan({30.00005, 120.0001, 0.0}, 2).has_value());
  };
  check();
  v1::ListBuildingsResponse list;
  ASSERT_TRUE(catalog_->ListBuildings({}, &list).ok());
  ASSERT_EQ(list.buildings_size(), 1);
  ASSERT_EQ(list.buildings(0).floor_plan_levels_size(), 1);
  EXPECT_EQ(list.buildings(0).floor_plan_levels(0), 2);
  Reopen();
  check();
}

// A 40 x 30 px plan at 0.5 m a pixel: a black wall across its middle row
// but for a 4 px door at its west end, white floor, transparent beyond its
// east edge (the last 4 columns).
std::string ImagePlan() {
  return testing::WriteRgbaPng(40, 30, [](uint32_t x, uint32_t y) {
    if (x >= 36) return std::tuple{0, 0, 0, 0};
    if (y == 15 && x >= 4) return std::tuple{0, 0, 0, 255};
    return std::tuple{255, 255, 255, 255};
  });
}

v1::ImportMapRequest ImageRequest(const std::string& building, int level) {
  v1::ImportMapRequest r;
  r.set_format(v1::MAP_FORMAT_FLOOR_PLAN_IMAGE);
  r.set_image(ImagePlan());
  r.set_building_id(building);
  r.set_level(level);
  auto* g = r.mutable_image_georef();
  g->set_centre_lat_deg(30.0001);
  g->set_centre_lon_deg(120.0002);
  g->set_m_per_px(0.5);
  return r;
}

TEST_F(MapCatalogTest, AFloorPlanImageIsStoredAsItsRasterAndJoinsABuildingInItsFrame) {
  // Into the building of kBuilding (origin 30.0, 120.0): the raster's centre
  // is where the georeference says, in the building's own frame.
  ASSERT_TRUE(catalog_->Import(Seamnav(kBuilding)).ok());
  auto response = catalog_->Import(ImageRequest("mall", 1));
  ASSERT_TRUE(response.ok()) << response.status().ToString();
  EXPECT_EQ(response->floor_plans(), 1);
  auto check = [&] {
    const core::map::Building* b = Find("mall");
    ASSERT_NE(b, nullptr);
    ASSERT_EQ(b->floor_plans.size(), 1u);
    const core::map::FloorPlan& fp = b->floor_plans[0];
    EXPECT_EQ(fp.level, 1);
    ASSERT_TRUE(fp.raster.has_value());
    EXPECT_EQ(fp.raster->width, 40u);
    EXPECT_EQ(fp.raster->height, 30u);
    const core::geo::Geodetic c = OnEarth(*b, fp.raster->centre);
    EXPECT_NEAR(c.lat_deg, 30.0001, 1e-9);
    EXPECT_NEAR(c.lon_deg, 120.0002, 1e-9);
    EXPECT_EQ(b->doors.size(), 1u);  // the rest of the building stays
    auto map = catalog_->map();
    auto grid = map->WalkableOf(*b, 1);
    ASSERT_NE(grid, nullptr);
    auto at = [&](uint32_t u, uint32_t v) { return fp.raster->PixelCentre(u, v); };
    const auto north = at(20, 5), south = at(20, 25), door_n = at(1, 13), door_s = at(1, 17);
    EXPECT_TRUE(grid->Walkable(north.east_m, north.north_m));
    EXPECT_FALSE(grid->StepClear(north.east_m, north.north_m, south.east_m, south.north_m));
    EXPECT_TRUE(grid->StepClear(door_n.east_m, door_n.north_m, door_s.east_m, door_s.north_m));
    const auto beyond = at(38, 5);
    EXPECT_FALSE(grid->InFootprint(beyond.east_m, beyond.north_m));
  };
  check();
  Reopen();  // read back from the floor plan tables
  check();
}

TEST_F(MapCatalogTest, ABadFloorPlanImageIsRefusedWithItsReason) {
  v1::ImportMapRequest no_georef = ImageRequest("hz", 0);
  no_georef.clear_image_georef();
  EXPECT_EQ(catalog_->Import(no_georef).status().message(),
            "image_georef: required (centre, rotation, m_per_px)");
  v1::ImportMapRequest huge = ImageRequest("hz", 0);
  {
    // 30000 x 30000 pixels declared over a few bytes of data.
    testing::PngWriterOptions o;
    o.declared_width = o.declared_height = 30000;
    huge.set_image(testing::WriteRgbaPng(
        2, 2,
        [](uint32_t, uint32_t) {
          return std::tuple{255, 255, 255, 255};
        },
        o));
  }
  const std::string why = catalog_->Import(huge).status().message();
  EXPECT_NE(why.find("image: PNG: IHDR: 30000 x 30000 pixels is more than allowed"),
            std::string::npos)
      << why;
  v1::ImportMapRequest scale = ImageRequest("hz", 0);
  scale.mutable_image_georef()->set_m_per_px(0.0);
  EXPECT_NE(catalog_->Import(scale).status().message().find("georef.m_per_px: 0 is outside"),
            std::string::npos);
  v1::ImportMapRequest stray = Seamnav(kBuilding);
  stray.set_image("x");
  EXPECT_EQ(catalog_->Import(stray).status().message(),
            "image: only for MAP_FORMAT_FLOOR_PLAN_IMAGE");
  v1::ImportMapRequest both = ImageRequest("hz", 0);
  both.set_geojson(kPlan);
  EXPECT_NE(catalog_->Import(both).status().message().find("geojson: not for"), std::string::npos);
  v1::ListBuildingsResponse list;
  ASSERT_TRUE(catalog_->ListBuildings({}, &list).ok());
  EXPECT_EQ(list.buildings_size(), 0);  // nothing stored
}

TEST_F(MapCatalogTest, AFloorPlanJoinsAnExistingBuildingInItsOwnFrame) {
  ASSERT_TRUE(catalog_->Import(Seamnav(kBuilding)).ok());
  auto response = catalog_->Import(Plan("mall", 0));
  ASSERT_TRUE(response.ok()) << response.status().ToString();
  EXPECT_EQ(response->levels(), 2);
  EXPECT_EQ(response->doors(), 1);
  const core::map::Building* b = Find("mall");
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->name, "Mall");
  EXPECT_EQ(b->origin.lat_deg, 30.0);  // the building's origin, not the plan's centre
  ASSERT_EQ(b->doors.size(), 1u);
  ASSERT_EQ(b->floor_plans.size(), 1u);
  // The outline's first vertex is the origin's own longitude and latitude.
  const auto& outline = b->floor_plans[0].outlines.at(0);
  const core::geo::Geodetic corner = OnEarth(*b, outline.at(0));
  EXPECT_NEAR(corner.lon_deg, 120.0, 1e-9);
  EXPECT_NEAR(corner.lat_deg, 30.0, 1e-9);
  EXPECT_NEAR(outline.at(0).east_m, 0.0, 1e-6);
  EXPECT_NEAR(outline.at(0).north_m, 0.0, 1e-6);

  // A plan for a level the building lacks adds the level; a second plan for
  // level 0 replaces the first.
  auto upper = Plan("mall", 3);
  upper.set_level_name("Roof");
  ASSERT_TRUE(catalog_->Import(upper).ok());
  ASSERT_TRUE(catalog_->Import(Plan("mall", 0)).ok());
  b = Find("mall");
  ASSERT_NE(b, nullptr);
  ASSERT_EQ(b->floor_plans.size(), 2u);
  EXPECT_EQ(b->floor_plans[0].level, 0);
  EXPECT_EQ(b->floor_plans[1].level, 3);
  const core::map::Level* roof = core::map::IndoorMap::FindLevel(*b, 3);
  ASSERT_NE(roof, nullptr);
  EXPECT_EQ(roof->name, "Roof");

  // Re-importing the seamnav.map/1 document (which has no plans, nor level 3)
  // keeps the plan of level 0 and drops the one of the level it lost.
  ASSERT_TRUE(catalog_->Import(Seamnav(kBuilding)).ok());
  Reopen();
  b = Find("mall");
  ASSERT_NE(b, nullptr);
  ASSERT_EQ(b->floor_plans.size(), 1u);
  EXPECT_EQ(b->floor_plans[0].level, 0);
  EXPECT_EQ(b->doors.size(), 1u);
  EXPECT_EQ(b->floor_plans[0].obstacles.size(), 1u);  // the plan's shop

  // A seamnav.map/1 document whose level 0 has an outline of its own
  // replaces the imported plan of that level.
  std::string with_outline = kBuilding;
  const std::string level0 =
      R"("properties":{"feature_type":"level","building_id":"mall","level":0,"name":"G"}})";
  const size_t at = with_outline.find(level0);
  ASSERT_NE(at, std::string::npos);
  with_outline.replace(
      at, level0.size(),
      R"("properties":{"feature_type":"level","building_id":"mall","level":0,"name":"G"},)"
      R"("geometry":{"type":"Polygon","coordinates":[[[120.0,30.0],[120.0004,30.0],)"
      R"([120.0004,30.0002],[120.0,30.0002],[120.0,30.0]]]}})");
  // (the feature had "geometry":null before its properties: drop it)
  const std::string null_geometry = R"("geometry":null,
  "properties":{"feature_type":"level","building_id":"mall","level":0)";
  const size_t g = with_outline.find(null_geometry);
  ASSERT_NE(g, std::string::npos);
  with_outline.erase(g, std::string(R"("geometry":null,)").size());
  ASSERT_TRUE(catalog_->Import(Seamnav(with_outline)).ok());
  b = Find("mall");
  ASSERT_NE(b, nullptr);
  ASSERT_EQ(b->floor_plans.size(), 1u);
  EXPECT_TRUE(b->floor_plans[0].obstacles.empty());
  ASSERT_EQ(b->floor_plans[0].outlines.size(), 1u);
  EXPECT_EQ(b->floor_plans[0].outlines[0].size(), 4u);
}

TEST_F(MapCatalogTest, EachTenantSeesTheSharedBuildingsAndItsOwnAndReplacesOnlyItsOwn) {
  const Principal acme{"acme", Role::kAdmin, "a1"}, other{"other", Role::kAdmin, "o1"};
  ASSERT_TRUE(catalog_->Import(Seamnav(kBuilding)).ok());  // the default tenant's: shared
  ASSERT_TRUE(catalog_->Import(Plan("acme-store", 0), acme).ok());
  auto denied = catalog_->Import(Plan("acme-store", 1), other);
  EXPECT_EQ(denied.status().code(), core::StatusCode::kPermissionDenied);
  EXPECT_EQ(denied.status().message(),
            "building acme-store belongs to another tenant: choose another id");
  EXPECT_EQ(catalog_->Import(Seamnav(kBuilding), other).status().code(),
            core::StatusCode::kPermissionDenied);
  EXPECT_EQ(catalog_->Import(Plan("mall", 3), acme).status().code(),
            core::StatusCode::kPermissionDenied);
  // The default tenant's admins may add to it; it stays acme's.
  ASSERT_TRUE(catalog_->Import(Plan("acme-store", 1)).ok());
  // A plan for the shared building: every tenant's map has it.
  ASSERT_TRUE(catalog_->Import(Plan("mall", 0)).ok());

  auto check = [&] {
    auto ids = [&](const std::string& tenant) {
      std::vector<std::string> out;
      if (auto m = catalog_->map(tenant)) {
        for (const auto& b : m->map().buildings) out.push_back(b.id);
      }
      return out;
    };
    EXPECT_EQ(ids("acme"), (std::vector<std::string>{"mall", "acme-store"}));
    EXPECT_EQ(ids("other"), (std::vector<std::string>{"mall"}));
    EXPECT_EQ(ids("default"), (std::vector<std::string>{"mall"}));
    const auto acme_map = catalog_->map("acme");
    ASSERT_NE(acme_map, nullptr);
    const core::map::Building* store = acme_map->FindBuilding("acme-store");
    ASSERT_NE(store, nullptr);
    EXPECT_EQ(store->floor_plans.size(), 2u);
    v1::ListBuildingsResponse list;
    ASSERT_TRUE(catalog_->ListBuildings({}, &list, other).ok());
    ASSERT_EQ(list.buildings_size(), 1);
    EXPECT_EQ(list.buildings(0).building_id(), "mall");
    v1::FindDoorRequest door;
    door.set_text("G-01");
    v1::FindDoorResponse found;
    ASSERT_TRUE(catalog_->FindDoor(door, &found, other).ok());
    EXPECT_EQ(found.candidates_size(), 1);  // the shared building's door
    // The shared building's walkable grid is derived once: every tenant's
    // map holds the same one.
    std::vector<const core::map::WalkableGrid*> grids;
    for (const char* tenant : {"default", "acme", "other"}) {
      const auto m = catalog_->map(tenant);
      ASSERT_NE(m, nullptr) << tenant;
      const core::map::Building* mall = m->FindBuilding("mall");
      ASSERT_NE(mall, nullptr) << tenant;
      grids.push_back(m->WalkableOf(*mall, 0).get());
    }
    ASSERT_NE(grids[0], nullptr);
    EXPECT_EQ(grids[1], grids[0]);
    EXPECT_EQ(grids[2], grids[0]);
    // acme's own building has grids of its own.
    EXPECT_NE(acme_map->WalkableOf(*store, 0), nullptr);
  };
  check();
  Reopen();
  check();
}

// An IMDF venue through the catalogue: its building, rooms, doors and floor
// plans are stored (as seamnav.map/1) and come back after a restart; the
// door is found by its number; requests that mix formats are refused.
TEST_F(MapCatalogTest, AnImdfVenueIsStoredAndItsDoorsFoundAfterARestart) {
  v1::ImportMapRequest r;
  r.set_format(v1::MAP_FORMAT_IMDF);
  for (const auto& f : testing::imdf::Venue()) {
    auto* file = r.add_files();
    file->set_name(f.name);
    file->set_content(f.content);
  }
  auto response = catalog_->Import(r);
  ASSERT_TRUE(response.ok()) << response.status().ToString();
  ASSERT_EQ(response->building_ids_size(), 1);
  EXPECT_EQ(response->building_ids(0), "b1");
  EXPECT_EQ(response->levels(), 2);
  EXPECT_EQ(response->rooms(), 2);
  EXPECT_EQ(response->doors(), 1);
  EXPECT_EQ(response->floor_plans(), 2);
  auto check = [&] {
    const core::map::Building* b = Find("b1");
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(b->name, "Main hall");
    EXPECT_EQ(b->floor_plans.size(), 2u);
    v1::FindDoorRequest find;
    find.set_text("Room 101");
    v1::FindDoorResponse found;
    ASSERT_TRUE(catalog_->FindDoor(find, &found, Principal{}).ok());
    ASSERT_GE(found.candidates_size(), 1);
    EXPECT_EQ(found.candidates(0).door_id(), "o1");
    EXPECT_EQ(found.candidates(0).building_id(), "b1");
  };
  check();
  Reopen();
  check();

  // The same venue as a ZIP archive.
  v1::ImportMapRequest zipped;
  zipped.set_format(v1::MAP_FORMAT_IMDF);
  std::vector<testing::ZipWriterEntry> entries;
  for (const auto& f : testing::imdf::Venue()) entries.push_back({f.name, f.content});
  zipped.set_archive(testing::MakeZip(entries));
  auto from_zip = catalog_->Import(zipped);
  ASSERT_TRUE(from_zip.ok()) << from_zip.status().ToString();
  EXPECT_EQ(from_zip->doors(), 1);
  check();
  zipped.set_archive("PK\x03\x04 is not a ZIP archive at all");
  EXPECT_EQ(catalog_->Import(zipped).status().message(),
            "archive: zip: no end of central directory (not a ZIP archive)");
  zipped.add_files()->set_name("level.geojson");
  EXPECT_EQ(catalog_->Import(zipped).status().message(),
            "archive: give the files or their archive, not both");

  v1::ImportMapRequest mixed = r;
  mixed.set_geojson(kPlan);
  EXPECT_EQ(catalog_->Import(mixed).status().message(),
            "geojson: not for MAP_FORMAT_IMDF (the files are in files)");
  v1::ImportMapRequest empty;
  empty.set_format(v1::MAP_FORMAT_IMDF);
  EXPECT_EQ(catalog_->Import(empty).status().message(),
            "files: MAP_FORMAT_IMDF needs the venue's files or archive");
  v1::ImportMapRequest stray = Seamnav(kBuilding);
  *stray.add_files() = r.files(0);
  EXPECT_EQ(catalog_->Import(stray).status().message(), "files: only for MAP_FORMAT_IMDF");
  v1::ImportMapRequest named = r;
  named.set_building_id("x");
  EXPECT_EQ(catalog_->Import(named).status().message(),
            "building_id: only for MAP_FORMAT_FLOOR_PLAN_GEOJSON or _IMAGE (an IMDF venue names "
            "its own buildings and levels)");
}

TEST_F(MapCatalogTest, BadRequestsNameTheFieldAndStoreNothing) {
  auto refused = [&](const v1::ImportMapRequest& r, const std::string& needle) {
    auto response = catalog_->Import(r);
    ASSERT_FALSE(response.ok()) << needle;
    EXPECT_EQ(response.status().code(), core::StatusCode::kInvalidArgument) << needle;
    EXPECT_NE(response.status().message().find(needle), std::string::npos)
        << response.status().message();
  };
  refused(Plan("", 0), "building_id must be 1..128 bytes");
  refused(Plan("mall\nforged", 0), "building_id: control character 0x0a");
  refused(Plan("mall", 201), "level must be in [-100, 200], got 201");
  refused(Plan("mall", -101), "level must be in [-100, 200]");
  auto named = Plan("mall", 0);
  named.set_building_name(std::string("Mall\0", 5));
  refused(named, "building_name: control character 0x00");
  // A ring of two distinct vertices, named by its feature.
  refused(Plan("mall", 0, R"({"type":"FeatureCollection","features":[
    {"type":"Feature","properties":{"type":"floor"},"geometry":{"type":"Polygon","coordinates":
      [[[120.0,30.0],[120.0005,30.0],[120.0,30.0]]]}}]})"),
          "features[0]");
  // A plan whose grid would not fit (about 2.9 x 2.2 km at 0.25 m).
  refused(Plan("mall", 0, R"({"type":"FeatureCollection","features":[
    {"type":"Feature","properties":{"type":"floor"},"geometry":{"type":"Polygon","coordinates":
      [[[120.0,30.0],[120.03,30.0],[120.03,30.02],[120.0,30.02],[120.0,30.0]]]}}]})"),
          "cells of 0.25 m a level's walkable grid may have");
  auto fields_on_seamnav = Seamnav(kBuilding);
  fields_on_seamnav.set_building_id("mall");
  refused(fields_on_seamnav, "building_id: only for MAP_FORMAT_FLOOR_PLAN_GEOJSON");
  auto level_on_seamnav = Seamnav(kBuilding);
  level_on_seamnav.set_level(1);
  refused(level_on_seamnav, "level: only for MAP_FORMAT_FLOOR_PLAN_GEOJSON");
  auto unknown = Plan("mall", 0);
  unknown.set_format(static_cast<v1::MapFormat>(99));
  refused(unknown, "format: unknown map format 99");
  EXPECT_EQ(catalog_->map(), nullptr);
  auto stored = store_->ListBuildings();
  ASSERT_TRUE(stored.ok());
  EXPECT_TRUE(stored->empty());
}

}  // namespace
}  // namespace seamnav::server
