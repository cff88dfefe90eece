// seamnav_storage: the SQLite wrapper, migrations, every table's round trip,
// the batching writer (isolation of failing ops, ordering, backpressure),
// concurrency, and durability across a SIGKILL.
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/calib/mag_calibrator.h"
#include "core/map/indoor_map.h"
#include "server/storage/postgres.h"
#include "server/storage/postgres_schema.h"
#include "server/storage/records.h"
#include "server/storage/schema.h"
#include "server/storage/sqlite.h"
#include "server/storage/store.h"
#include "server/storage/tables.h"
#include "tests/util/postgres_server.h"

namespace seamnav::storage {
namespace {

// One PostgreSQL server for the whole binary (started by the first test
// that needs it), stopped when the tests end.
class PostgresEnvironment : public ::testing::Environment {
 public:
  void TearDown() override { seamnav::testing::StopSharedPostgresServer(); }
};
[[maybe_unused]] ::testing::Environment* const kPostgresEnvironment =
    ::testing::AddGlobalTestEnvironment(new PostgresEnvironment);

using core::Status;
using core::StatusCode;
using core::map::Building;

#define ASSERT_OK(expr)                                    \
  do {                                                     \
    const ::seamnav::core::Status assert_ok_ = (expr);     \
    ASSERT_TRUE(assert_ok_.ok()) << assert_ok_.ToString(); \
  } while (0)
#define EXPECT_OK(expr)                                    \
  do {                                                     \
    const ::seamnav::core::Status expect_ok_ = (expr);     \
    EXPECT_TRUE(expect_ok_.ok()) << expect_ok_.ToString(); \
  } while (0)

// A fresh directory per test, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "seamnav_storage_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  std::string Path(const std::string& name = "seamnav.db") const { return dir_ + "/" + name; }

  std::unique_ptr<Store> OpenStore(StoreOptions options = {}) {
    if (options.path.empty()) options.path = Path();
    core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
    EXPECT_TRUE(store.ok()) << store.status().ToString();
    return store.ok() ? std::move(store).value() : nullptr;
  }

  std::string dir_;
};

// The databases a Store can be opened on.
enum class Backend { kSqlite, kPostgres };

std::string BackendName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "SQLite" : "PostgreSQL";
}

// For gtest's messages and test list (not "4-byte object <01-00 00-00>").
void PrintTo(Backend backend, std::ostream* os) {
  *os << (backend == Backend::kSqlite ? "SQLite" : "PostgreSQL");
}

// A fresh database per test on either backend: an SQLite file in a fresh
// directory, or a new database on the binary's PostgreSQL server (the test
// is skipped, naming the reason, where PostgreSQL cannot run).
class BackendTest : public TempDirTest {
 protected:
  void SetUpBackend(Backend backend) {
    TempDirTest::SetUp();
    backend_ = backend;
    if (backend_ != Backend::kPostgres) return;
    std::string why_not;
    postgres_ = seamnav::testing::SharedPostgresServer(&why_not);
    if (postgres_ == nullptr) GTEST_SKIP() << "PostgreSQL tests skipped: " << why_not;
    static int counter = 0;
    dbname_ = "seamnav_test_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
    core::StatusOr<std::string> uri = postgres_->CreateDatabase(dbname_);
    ASSERT_TRUE(uri.ok()) << uri.status().ToString();
    uri_ = *uri;
  }
  void TearDown() override {
    if (postgres_ != nullptr && !dbname_.empty()) {
      EXPECT_OK(postgres_->DropDatabase(dbname_));
    }
    TempDirTest::TearDown();
  }

  bool postgres() const { return backend_ == Backend::kPostgres; }
  // What StoreOptions::path names for this test's database.
  std::string StorePath() const { return postgres() ? uri_ : Path(); }
  std::unique_ptr<Store> OpenStore(StoreOptions options = {}) {
    if (options.path.empty()) options.path = StorePath();
    return TempDirTest::OpenStore(options);
  }
  // Runs SQL on the test's database behind the Store's back.
  Status ExecSql(const std::string& sqlite_sql, const std::string& postgres_sql) {
    if (postgres()) return postgres_->Exec(dbname_, postgres_sql);
    core::StatusOr<Database> db = Database::Open(Path());
    if (!db.ok()) return db.status();
    return db->Exec(sqlite_sql);
  }
  // How each database words a violated constraint.
  std::string UniqueViolation(const std::string& sqlite_target,
                              const std::string& postgres_constraint) const {
    return postgres() ? "violates unique constraint \"" + postgres_constraint + "\""
                      : "UNIQUE constraint failed: " + sqlite_target;
  }
  const char* ForeignKeyViolation() const {
    return postgres() ? "violates foreign key constraint" : "FOREIGN KEY";
  }

  Backend backend_ = Backend::kSqlite;
  seamnav::testing::PostgresServer* postgres_ = nullptr;
  std::string dbname_;
  std::string uri_;
};

// The backend-independent tests: each runs on SQLite and on PostgreSQL.
class StoreTest : public BackendTest, public ::testing::WithParamInterface<Backend> {
 protected:
  void SetUp() override { SetUpBackend(GetParam()); }
};

INSTANTIATE_TEST_SUITE_P(, StoreTest, ::testing::Values(Backend::kSqlite, Backend::kPostgres),
                         BackendName);

// PostgreSQL only.
class PostgresStoreTest : public BackendTest {
 protected:
  void SetUp() override { SetUpBackend(Backend::kPostgres); }
};

std::vector<core::map::Point2> Rect(double e0, double n0, double e1, double n1) {
  return {{e0, n0}, {e1, n0}, {e1, n1}, {e0, n1}};
}

// Valid, with every optional field both present and absent somewhere and
// numbers that are not short decimals.
Building MuseumBuilding() {
  Building b;
  b.id = "museum";
  b.name = "Germanisches Nationalmuseum";
  b.origin = {49.44823456789012, 11.07612345678901, 320.123456789};
  b.levels = {{-1, "UG", {}, 3.5}, {0, "EG", 0.0, 4.5}, {1, "OG1", {}, {}}, {3, "", 13.25, {}}};
  core::map::Room hall;
  hall.id = "hall";
  hall.number = "H";
  hall.level = 0;
  hall.polygon = {{0, 0}, {20, 0}, {20, 10}, {10, 10}, {10, 20}, {0, 20.000000000000004}};
  core::map::Room cabinet;
  cabinet.id = "r012";
  cabinet.number = "0.12";
  cabinet.level = 0;
  cabinet.polygon = Rect(2.1, 2.2, 6.3, 6.4);
  core::map::Room upstairs;
  upstairs.id = "r112";
  upstairs.number = "1.12";
  upstairs.level = 1;
  upstairs.polygon = Rect(-0.1, -0.2, 20, 20);
  core::map::Room lift;  // a level link
  lift.id = "lift-0";
  lift.number = "Lift";
  lift.level = 0;
  lift.polygon = Rect(15, 15, 17, 17);
  lift.use = core::map::RoomUse::kLift;
  b.rooms = {hall, cabinet, upstairs, lift};
  core::map::Door d1;
  d1.id = "d012";
  d1.text = "0.12";
  d1.level = 0;
  d1.position = {4.123456789012345, 7.000000000000001};
  d1.corridor_bearing_deg = 90.0;
  d1.side = core::map::DoorSide::kLeft;
  core::map::Door d2;
  d2.id = "d112";
  d2.text = "Raum 1.12";
  d2.level = 1;
  d2.position = {1.0 / 3.0, 2.0 / 3.0};
  d2.corridor_bearing_deg = 359.99999999;
  d2.side = core::map::DoorSide::kRight;
  b.doors = {d1, d2};
  core::map::Corridor c;
  c.id = "c0";
  c.level = 0;
  c.polyline = {{0, 8}, {10, 8.5}, {20, 8}};
  b.corridors = {c};
  b.traffic = core::map::Traffic::kLeftHand;
  // Plans on two levels, in level order (the order the store gives them
  // back in): two outlines and an obstacle; one outline.
  core::map::FloorPlan ground;
  ground.level = 0;
  ground.outlines = {Rect(-1, -1, 21, 21), Rect(30, 0, 40, 1.0 / 7.0)};
  ground.obstacles = {Rect(2.1, 2.2, 6.3, 6.4)};
  core::map::FloorPlan basement;
  basement.level = -1;
  basement.outlines = {{{0, 0}, {20, 0}, {20, 10}, {10, 10}, {10, 20}, {0, 20.000000000000004}}};
  // And an image's raster on level 1 (kind 'raster'): a 70 x 3 strip,
  // blocked in the middle row, rotated and off-centre.
  core::map::FloorPlan upper;
  upper.level = 1;
  core::map::OccupancyRaster raster;
  raster.width = 70;
  raster.height = 3;
  raster.m_per_px = 0.05;
  raster.rotation_deg = -7.25;
  raster.centre = {3.5, -1.0 / 3.0};
  raster.cells.assign(210, 0);
  for (size_t i = 70; i < 140; ++i) raster.cells[i] = i % 9 == 0 ? 2 : 1;
  upper.raster = raster;
  b.floor_plans = {basement, ground, upper};
  return b;
}

void ExpectSameBuilding(const Building& a, const Building& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.origin.lat_deg, b.origin.lat_deg);
  EXPECT_EQ(a.origin.lon_deg, b.origin.lon_deg);
  EXPECT_EQ(a.origin.alt_m, b.origin.alt_m);
  EXPECT_EQ(a.traffic, b.traffic);
  ASSERT_EQ(a.levels.size(), b.levels.size());
  for (size_t i = 0; i < a.levels.size(); ++i) {
    SCOPED_TRACE("level " + std::to_string(i));
    EXPECT_EQ(a.levels[i].index, b.levels[i].index);
    EXPECT_EQ(a.levels[i].name, b.levels[i].name);
    EXPECT_EQ(a.levels[i].elevation_m, b.levels[i].elevation_m);
    EXPECT_EQ(a.levels[i].height_m, b.levels[i].height_m);
  }
  ASSERT_EQ(a.rooms.size(), b.rooms.size());
  for (size_t i = 0; i < a.rooms.size(); ++i) {
    SCOPED_TRACE("room " + std::to_string(i));
    EXPECT_EQ(a.rooms[i].id, b.rooms[i].id);
    EXPECT_EQ(a.rooms[i].number, b.rooms[i].number);
    EXPECT_EQ(a.rooms[i].level, b.rooms[i].level);
    EXPECT_EQ(a.rooms[i].use, b.rooms[i].use);
    ASSERT_EQ(a.rooms[i].polygon.size(), b.rooms[i].polygon.size());
    for (size_t k = 0; k < a.rooms[i].polygon.size(); ++k) {
      EXPECT_EQ(a.rooms[i].polygon[k].east_m, b.rooms[i].polygon[k].east_m);
      EXPECT_EQ(a.rooms[i].polygon[k].north_m, b.rooms[i].polygon[k].north_m);
    }
  }
  ASSERT_EQ(a.doors.size(), b.doors.size());
  for (size_t i = 0; i < a.doors.size(); ++i) {
    SCOPED_TRACE("door " + std::to_string(i));
    EXPECT_EQ(a.doors[i].id, b.doors[i].id);
    EXPECT_EQ(a.doors[i].text, b.doors[i].text);
    EXPECT_EQ(a.doors[i].level, b.doors[i].level);
    EXPECT_EQ(a.doors[i].position.east_m, b.doors[i].position.east_m);
    EXPECT_EQ(a.doors[i].position.north_m, b.doors[i].position.north_m);
    EXPECT_EQ(a.doors[i].corridor_bearing_deg, b.doors[i].corridor_bearing_deg);
    EXPECT_EQ(a.doors[i].side, b.doors[i].side);
  }
  ASSERT_EQ(a.corridors.size(), b.corridors.size());
  for (size_t i = 0; i < a.corridors.size(); ++i) {
    SCOPED_TRACE("corridor " + std::to_string(i));
    EXPECT_EQ(a.corridors[i].id, b.corridors[i].id);
    EXPECT_EQ(a.corridors[i].level, b.corridors[i].level);
    ASSERT_EQ(a.corridors[i].polyline.size(), b.corridors[i].polyline.size());
    for (size_t k = 0; k < a.corridors[i].polyline.size(); ++k) {
      EXPECT_EQ(a.corridors[i].polyline[k].east_m, b.corridors[i].polyline[k].east_m);
      EXPECT_EQ(a.corridors[i].polyline[k].north_m, b.corridors[i].polyline[k].north_m);
    }
  }
  ASSERT_EQ(a.floor_plans.size(), b.floor_plans.size());
  auto same_rings = [](const std::vector<std::vector<core::map::Point2>>& x,
                       const std::vector<std::vector<core::map::Point2>>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (size_t r = 0; r < x.size(); ++r) {
      ASSERT_EQ(x[r].size(), y[r].size()) << "ring " << r;
      for (size_t k = 0; k < x[r].size(); ++k) {
        EXPECT_EQ(x[r][k].east_m, y[r][k].east_m) << "ring " << r << " vertex " << k;
        EXPECT_EQ(x[r][k].north_m, y[r][k].north_m) << "ring " << r << " vertex " << k;
      }
    }
  };
  for (size_t i = 0; i < a.floor_plans.size(); ++i) {
    SCOPED_TRACE("floor plan " + std::to_string(i));
    EXPECT_EQ(a.floor_plans[i].level, b.floor_plans[i].level);
    same_rings(a.floor_plans[i].outlines, b.floor_plans[i].outlines);
    same_rings(a.floor_plans[i].obstacles, b.floor_plans[i].obstacles);
    ASSERT_EQ(a.floor_plans[i].raster.has_value(), b.floor_plans[i].raster.has_value());
    if (a.floor_plans[i].raster) {
      const auto &x = *a.floor_plans[i].raster, &y = *b.floor_plans[i].raster;
      EXPECT_EQ(x.width, y.width);
      EXPECT_EQ(x.height, y.height);
      EXPECT_EQ(x.m_per_px, y.m_per_px);
      EXPECT_EQ(x.rotation_deg, y.rotation_deg);
      EXPECT_EQ(x.centre.east_m, y.centre.east_m);
      EXPECT_EQ(x.centre.north_m, y.centre.north_m);
      EXPECT_EQ(x.cells, y.cells);
    }
  }
}

SessionRecord NewSession(const std::string& id, const std::string& device = "phone-1",
                         int64_t created_unix_ms = 1700000000000) {
  SessionRecord s;
  s.session_id = id;
  s.device_id = device;
  s.created_unix_ms = created_unix_ms;
  s.open_request = std::string("open\0request", 12);
  s.initial_state = std::string("\x01\x00\xff state", 9);
  return s;
}

// `n` points of batch `sequence`, 10 ms apart, starting at sequence * 1 s.
std::vector<TrackPointRow> Points(int64_t sequence, int n) {
  std::vector<TrackPointRow> points;
  for (int i = 0; i < n; ++i) {
    TrackPointRow p;
    p.t_ns = sequence * 1'000'000'000 + i * 10'000'000;
    if (i % 3 != 0) {
      p.lat_deg = 49.448 + 1e-7 * i;
      p.lon_deg = 11.076 - 1e-7 * i;
    }
    if (i % 2 == 0) p.floor = (i % 4) - 1;
    p.mode = i % 3;
    p.payload = "pt" + std::to_string(sequence) + "." + std::to_string(i) + std::string(1, '\0');
    points.push_back(std::move(p));
  }
  return points;
}

Status Append(Store& store, const std::string& session, int64_t sequence, int n) {
  std::vector<TrackPointRow> points = Points(sequence, n);
  const int64_t first = sequence * 1'000'000'000;
  const int64_t last = first + std::max(0, n - 1) * 10'000'000;
  return store.AppendBatchSync(session, sequence, "batch" + std::to_string(sequence),
                               std::move(points), first, last);
}

int64_t CountRows(Database& db, const std::string& sql) {
  core::StatusOr<Statement> stmt = db.Prepare(sql);
  EXPECT_TRUE(stmt.ok()) << stmt.status().ToString();
  if (!stmt.ok()) return -1;
  core::StatusOr<bool> row = stmt->Step();
  EXPECT_TRUE(row.ok() && *row) << row.status().ToString();
  return stmt->ColumnInt64(0);
}

// ---------------------------------------------------------------------------
// The SQLite wrapper

TEST(SqliteTest, TransactionDestructorRollsBack) {
  core::StatusOr<Database> db = Database::Open(":memory:");
  ASSERT_TRUE(db.ok()) << db.status().ToString();
  ASSERT_OK(db->Exec("CREATE TABLE t (x INTEGER NOT NULL)"));
  {
    core::StatusOr<Transaction> tx = Transaction::Begin(*db, Transaction::Mode::kImmediate);
    ASSERT_TRUE(tx.ok()) << tx.status().ToString();
    ASSERT_OK(db->Exec("INSERT INTO t VALUES (1)"));
    EXPECT_TRUE(db->InTransaction());
  }  // not committed
  EXPECT_FALSE(db->InTransaction());
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM t"), 0);
  {
    core::StatusOr<Transaction> tx = Transaction::Begin(*db);
    ASSERT_TRUE(tx.ok());
    ASSERT_OK(db->Exec("INSERT INTO t VALUES (2)"));
    ASSERT_OK(tx->Commit());
    EXPECT_FALSE(tx->active());
  }
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM t"), 1);
}

TEST(SqliteTest, SavepointUndoesOnlyItsOwnWork) {
  core::StatusOr<Database> db = Database::Open(":memory:");
  ASSERT_TRUE(db.ok());
  ASSERT_OK(db->Exec("CREATE TABLE t (x INTEGER PRIMARY KEY)"));
  core::StatusOr<Transaction> tx = Transaction::Begin(*db, Transaction::Mode::kImmediate);
  ASSERT_TRUE(tx.ok());
  ASSERT_OK(db->Exec("INSERT INTO t VALUES (1)"));
  {
    core::StatusOr<Savepoint> sp = Savepoint::Begin(*db, "op");
    ASSERT_TRUE(sp.ok()) << sp.status().ToString();
    ASSERT_OK(db->Exec("INSERT INTO t VALUES (2)"));
    Status dup = db->Exec("INSERT INTO t VALUES (1)");
    EXPECT_EQ(dup.code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(dup.message().find("UNIQUE constraint failed"), std::string::npos) << dup.message();
  }  // rolled back to the savepoint
  {
    core::StatusOr<Savepoint> sp = Savepoint::Begin(*db, "op");
    ASSERT_TRUE(sp.ok());
    ASSERT_OK(db->Exec("INSERT INTO t VALUES (3)"));
    ASSERT_OK(sp->Release());
  }
  ASSERT_OK(tx->Commit());
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM t"), 2);
  EXPECT_EQ(CountRows(*db, "SELECT sum(x) FROM t"), 4);
}

TEST(SqliteTest, StatementBindsAndReadsBack) {
  core::StatusOr<Database> db = Database::Open(":memory:");
  ASSERT_TRUE(db.ok());
  ASSERT_OK(db->Exec("CREATE TABLE t (i INTEGER, d REAL, s TEXT, b BLOB) STRICT"));
  core::StatusOr<Statement*> insert = db->Cached("INSERT INTO t VALUES (?1, ?2, ?3, ?4)");
  ASSERT_TRUE(insert.ok()) << insert.status().ToString();
  const std::string blob("\0\1\2", 3);
  (*insert)->BindInt64(1, -(int64_t{1} << 62));
  (*insert)->BindDouble(2, 0.1 + 0.2);
  (*insert)->BindText(3, "");
  (*insert)->BindBlob(4, std::string());
  ASSERT_OK((*insert)->Run());
  (*insert)->BindOptionalInt64(1, std::nullopt);
  (*insert)->BindOptionalDouble(2, std::nullopt);
  (*insert)->BindOptionalText(3, std::nullopt);
  (*insert)->BindBlob(4, blob);
  ASSERT_OK((*insert)->Run());
  EXPECT_EQ(*db->Cached("INSERT INTO t VALUES (?1, ?2, ?3, ?4)"), *insert);  // cached

  core::StatusOr<Statement> select = db->Prepare("SELECT i, d, s, b FROM t ORDER BY rowid");
  ASSERT_TRUE(select.ok());
  ASSERT_TRUE(*select->Step());
  EXPECT_EQ(select->ColumnInt64(0), -(int64_t{1} << 62));
  EXPECT_EQ(select->ColumnDouble(1), 0.1 + 0.2);
  EXPECT_EQ(select->ColumnOptionalText(2), std::optional<std::string>(""));  // not NULL
  EXPECT_EQ(select->ColumnOptionalBlob(3), std::optional<std::string>(""));
  ASSERT_TRUE(*select->Step());
  EXPECT_EQ(select->ColumnOptionalInt64(0), std::nullopt);
  EXPECT_EQ(select->ColumnOptionalDouble(1), std::nullopt);
  EXPECT_EQ(select->ColumnOptionalText(2), std::nullopt);
  EXPECT_EQ(select->ColumnBlob(3), blob);
  EXPECT_FALSE(*select->Step());
}

TEST(SqliteTest, ErrorsCarrySqliteText) {
  core::StatusOr<Database> db = Database::Open(":memory:");
  ASSERT_TRUE(db.ok());
  core::StatusOr<Statement> bad = db->Prepare("SELEC 1");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("syntax error"), std::string::npos)
      << bad.status().message();

  ASSERT_OK(db->Exec("CREATE TABLE t (x INTEGER) STRICT"));
  core::StatusOr<Statement*> insert = db->Cached("INSERT INTO t VALUES (?1)");
  ASSERT_TRUE(insert.ok());
  (*insert)->BindText(1, "not a number");
  Status s = (*insert)->Run();
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("cannot store TEXT value in INTEGER column"), std::string::npos)
      << s.message();

  (*insert)->BindInt64(7, 1);  // no such parameter: reported by the next step
  s = (*insert)->Run();
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("bind ?7"), std::string::npos) << s.message();
}

TEST_F(TempDirTest, OpenRefusesNonDatabaseFile) {
  {
    FILE* f = fopen(Path("junk.db").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    fputs("this is certainly not an SQLite database, it is much too chatty for that", f);
    fclose(f);
  }
  StoreOptions options;
  options.path = Path("junk.db");
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kDataLoss) << store.status().ToString();
  EXPECT_NE(store.status().message().find("junk.db"), std::string::npos);

  options.path = Path("no/such/dir/x.db");
  store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_NE(store.status().message().find("unable to open"), std::string::npos)
      << store.status().ToString();
}

// ---------------------------------------------------------------------------
// Migrations

TEST_F(TempDirTest, FreshDatabaseIsMigratedAndReopenKeepsData) {
  {
    std::unique_ptr<Store> store = OpenStore();
    ASSERT_NE(store, nullptr);
    ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  }
  core::StatusOr<Database> db = Database::Open(Path());
  ASSERT_TRUE(db.ok());
  EXPECT_EQ(*db->UserVersion(), LatestSchemaVersion());
  for (const char* table : {"buildings", "levels", "rooms", "doors", "corridors", "devices",
                            "sessions", "raw_batches", "track_points"}) {
    EXPECT_EQ(CountRows(*db, std::string("SELECT count(*) FROM sqlite_schema WHERE type = "
                                         "'table' AND name = '") +
                                 table + "'"),
              1)
        << table;
  }
  EXPECT_EQ(CountRows(*db,
                      "SELECT count(*) FROM sqlite_schema WHERE name = "
                      "'track_points_by_time'"),
            1);
  // WAL is persistent in the file.
  core::StatusOr<Statement> mode = db->Prepare("PRAGMA journal_mode");
  ASSERT_TRUE(mode.ok() && *mode->Step());
  EXPECT_EQ(mode->ColumnText(0), "wal");

  std::unique_ptr<Store> reopened = OpenStore();  // migrations are not re-run
  ASSERT_NE(reopened, nullptr);
  core::StatusOr<SessionRecord> s1 = reopened->LoadSession("s1");
  ASSERT_TRUE(s1.ok()) << s1.status().ToString();
  EXPECT_EQ(s1->device_id, "phone-1");
}

TEST_F(TempDirTest, MigrationsApplyInOrderAndOnlyOnce) {
  core::StatusOr<Database> db = Database::Open(Path());
  ASSERT_TRUE(db.ok());
  const Migration v1[] = {{1, "CREATE TABLE a (x INTEGER)"}};
  const Migration v2[] = {{1, "CREATE TABLE a (x INTEGER)"},
                          {2, "CREATE TABLE b (y INTEGER); INSERT INTO a VALUES (7)"}};
  ASSERT_OK(Migrate(*db, v1));
  EXPECT_EQ(*db->UserVersion(), 1);
  ASSERT_OK(Migrate(*db, v1));  // nothing to do ("CREATE TABLE a" would fail if re-run)
  ASSERT_OK(Migrate(*db, v2));
  EXPECT_EQ(*db->UserVersion(), 2);
  ASSERT_OK(Migrate(*db, v2));
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM a"), 1);

  // An older build refuses a newer file.
  Status older = Migrate(*db, v1);
  EXPECT_EQ(older.code(), StatusCode::kFailedPrecondition) << older.ToString();
  EXPECT_NE(older.message().find("newer"), std::string::npos);

  // A malformed list.
  const Migration gap[] = {{1, "SELECT 1"}, {3, "SELECT 1"}};
  EXPECT_EQ(Migrate(*db, gap).code(), StatusCode::kInvalidArgument);
}

TEST_F(TempDirTest, FailedMigrationLeavesThePreviousVersion) {
  core::StatusOr<Database> db = Database::Open(Path());
  ASSERT_TRUE(db.ok());
  const Migration broken[] = {{1, "CREATE TABLE a (x INTEGER)"},
                              {2, "CREATE TABLE b (y INTEGER); INSERT INTO nowhere VALUES (1)"}};
  Status s = Migrate(*db, broken);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("schema migration 2"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("no such table: nowhere"), std::string::npos) << s.message();
  EXPECT_EQ(*db->UserVersion(), 1);
  EXPECT_FALSE(db->InTransaction());
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM sqlite_schema WHERE name = 'b'"), 0);
}

TEST_F(TempDirTest, Migration7KeepsTheFloorPlanRingsAndAdmitsRasters) {
  {
    // A database at version 6 with a building and one ring of its plan.
    core::StatusOr<Database> db = Database::Open(Path());
    ASSERT_TRUE(db.ok());
    const auto all = Migrations();
    ASSERT_GE(all.size(), 7u);
    ASSERT_OK(Migrate(*db, all.first(6)));
    ASSERT_OK(db->Exec(
        "INSERT INTO buildings (id, name, origin_lat_deg, origin_lon_deg, origin_alt_m, traffic, "
        "imported_unix_ms, source_geojson) VALUES ('b', '', 30, 120, 0, NULL, 1, '{}')"));
    ASSERT_OK(db->Exec("INSERT INTO floor_plan_rings VALUES ('b', 0, 0, 'outline', x'00')"));
    EXPECT_FALSE(db->Exec("INSERT INTO floor_plan_rings VALUES ('b', 0, 1, 'raster', x'00')").ok());
    ASSERT_OK(Migrate(*db, all.first(7)));
    EXPECT_EQ(*db->UserVersion(), 7);
    EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM floor_plan_rings WHERE kind = 'outline'"), 1);
    ASSERT_OK(db->Exec("INSERT INTO floor_plan_rings VALUES ('b', 0, 1, 'raster', x'00')"));
    EXPECT_FALSE(db->Exec("INSERT INTO floor_plan_rings VALUES ('b', 0, 2, 'other', x'00')").ok());
    // The cascade from buildings still holds.
    ASSERT_OK(db->Exec("PRAGMA foreign_keys = ON"));
    ASSERT_OK(db->Exec("DELETE FROM buildings WHERE id = 'b'"));
    EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM floor_plan_rings"), 0);
  }
}

TEST_F(TempDirTest, Migration8GivesEveryStoredRoomTheUseRoom) {
  core::StatusOr<Database> db = Database::Open(Path());
  ASSERT_TRUE(db.ok());
  const auto all = Migrations();
  ASSERT_GE(all.size(), 8u);
  ASSERT_OK(Migrate(*db, all.first(7)));
  ASSERT_OK(db->Exec(
      "INSERT INTO buildings (id, name, origin_lat_deg, origin_lon_deg, origin_alt_m, traffic, "
      "imported_unix_ms, source_geojson) VALUES ('b', '', 30, 120, 0, NULL, 1, '{}')"));
  ASSERT_OK(db->Exec("INSERT INTO rooms VALUES ('b', 0, 'r1', '1', 0, x'00')"));
  ASSERT_OK(Migrate(*db, all.first(8)));
  EXPECT_EQ(*db->UserVersion(), 8);
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM rooms WHERE room_use = 'room'"), 1);
  ASSERT_OK(db->Exec("INSERT INTO rooms VALUES ('b', 1, 'r2', '2', 0, x'00', 'stairs')"));
  EXPECT_FALSE(db->Exec("INSERT INTO rooms VALUES ('b', 2, 'r3', '3', 0, x'00', 'ramp')").ok());
}

TEST_F(TempDirTest, Migration9KeysTheStoredBatchesAndPointsByAnIntegerAndKeepsThem) {
  {
    // A database at version 8 with two sessions, their batches and points.
    core::StatusOr<Database> db = Database::Open(Path());
    ASSERT_TRUE(db.ok());
    const auto all = Migrations();
    ASSERT_GE(all.size(), 9u);
    ASSERT_OK(Migrate(*db, all.first(8)));
    for (const char* id : {"s1", "s2"}) {
      ASSERT_OK(db->Exec(std::string("INSERT INTO sessions (session_id, device_id, "
                                     "created_unix_ms, open_request, initial_state) VALUES ('") +
                         id + "', 'phone-1', 1, x'', x'')"));
    }
    ASSERT_OK(
        db->Exec("INSERT INTO raw_batches VALUES ('s1', 1, 10, x'0a'), ('s1', 2, 11, x'0b'), "
                 "('s2', 1, 12, x'0c')"));
    ASSERT_OK(
        db->Exec("INSERT INTO track_points VALUES ('s1', 0, 1, 100, 30.5, 120.25, 2, 1, "
                 "x'01'), ('s2', 0, 1, 200, NULL, NULL, NULL, 2, x'02')"));
    ASSERT_OK(
        db->Exec("UPDATE sessions SET last_sequence = 2, point_count = 1 WHERE "
                 "session_id = 's1'"));
    ASSERT_OK(
        db->Exec("UPDATE sessions SET last_sequence = 1, point_count = 1 WHERE "
                 "session_id = 's2'"));
    ASSERT_OK(Migrate(*db, all.first(9)));
    EXPECT_EQ(*db->UserVersion(), 9);
    EXPECT_EQ(CountRows(*db, "SELECT count(DISTINCT session_key) FROM sessions"), 2);
    EXPECT_EQ(CountRows(*db,
                        "SELECT count(*) FROM pragma_table_info('raw_batches') WHERE name = "
                        "'session_id'"),
              0);
  }
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  core::StatusOr<std::vector<BatchRow>> batches = store->LoadBatches("s1");
  ASSERT_TRUE(batches.ok()) << batches.status().ToString();
  ASSERT_EQ(batches->size(), 2u);
  EXPECT_EQ((*batches)[1].sequence, 2);
  EXPECT_EQ((*batches)[1].received_unix_ms, 11);
  EXPECT_EQ((*batches)[1].payload, "\x0b");
  EXPECT_EQ(store->LoadBatches("s2")->size(), 1u);
  core::StatusOr<std::vector<TrackPointRow>> points = store->LoadTrack("s1");
  ASSERT_TRUE(points.ok()) << points.status().ToString();
  ASSERT_EQ(points->size(), 1u);
  EXPECT_EQ((*points)[0].t_ns, 100);
  EXPECT_EQ((*points)[0].lat_deg, 30.5);
  EXPECT_EQ((*points)[0].floor, 2);
  EXPECT_EQ((*points)[0].payload, "\x01");
  EXPECT_EQ((*store->LoadTrack("s2"))[0].mode, 2);
  // A session created after the migration gets a key of its own and appends.
  ASSERT_OK(store->CreateSessionSync(NewSession("s3")));
  ASSERT_OK(store->AppendBatchSync("s3", 1, "b", Points(0, 2), 1, 2));
  EXPECT_EQ(store->LoadBatches("s3")->size(), 1u);
  EXPECT_EQ(store->LoadTrack("s3")->size(), 2u);
  EXPECT_EQ(store->LoadBatches("s1")->size(), 2u);
  // Deleting a session still deletes its rows.
  ASSERT_OK(store->DeleteSessionSync("s1"));
  core::StatusOr<Database> db = Database::Open(Path());
  ASSERT_TRUE(db.ok());
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM raw_batches"), 2);
  EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM track_points"), 3);
}

TEST_F(TempDirTest, ANewSessionsKeyIsNeverThatOfRowsLeftBehind) {
  {
    std::unique_ptr<Store> store = OpenStore();
    ASSERT_NE(store, nullptr);
    ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
    ASSERT_OK(store->CreateSessionSync(NewSession("s2")));
    ASSERT_OK(store->AppendBatchSync("s2", 1, "b", Points(1, 2), 1, 2));
  }
  {
    // The newest session deleted by a connection without foreign keys (the
    // sqlite3 shell's default): its batch and points stay behind.
    DatabaseOptions options;
    options.foreign_keys = false;
    core::StatusOr<Database> db = Database::Open(Path(), options);
    ASSERT_TRUE(db.ok());
    ASSERT_OK(db->Exec("DELETE FROM sessions WHERE session_id = 's2'"));
    EXPECT_EQ(CountRows(*db, "SELECT count(*) FROM raw_batches"), 1);
  }
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s3")));
  EXPECT_TRUE(store->LoadBatches("s3")->empty());
  EXPECT_TRUE(store->LoadTrack("s3")->empty());
  ASSERT_OK(store->AppendBatchSync("s3", 1, "b", Points(1, 1), 1, 2));
  EXPECT_EQ(store->LoadTrack("s3")->size(), 1u);
}

TEST_F(TempDirTest, StoreRefusesNewerSchema) {
  {
    core::StatusOr<Database> db = Database::Open(Path());
    ASSERT_TRUE(db.ok());
    ASSERT_OK(db->Exec("PRAGMA user_version = 99"));
  }
  StoreOptions options;
  options.path = Path();
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(store.status().message().find("99"), std::string::npos) << store.status().message();
}

TEST(StoreOptionsTest, Validate) {
  StoreOptions options;
  EXPECT_EQ(options.Validate().code(), StatusCode::kInvalidArgument);  // no path
  options.path = ":memory:";
  EXPECT_OK(options.Validate());
  StoreOptions bad = options;
  bad.max_rows_per_txn = 0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = options;
  bad.read_connections = 0;
  EXPECT_FALSE(bad.Validate().ok());
  bad = options;
  bad.max_batch_delay = std::chrono::microseconds(-1);
  EXPECT_FALSE(bad.Validate().ok());
  bad = options;
  bad.max_queued_ops = 0;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_FALSE(Store::Open(bad).ok());
}

// ---------------------------------------------------------------------------
// Buildings

TEST_P(StoreTest, BuildingRoundTripIsExact) {
  StoreOptions options;
  options.clock_unix_ms = [] { return int64_t{1712345678901}; };
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  const Building museum = MuseumBuilding();
  Building plain = MuseumBuilding();
  plain.id = "annex";
  plain.name = "Annex";
  plain.traffic.reset();
  plain.corridors.clear();
  plain.doors.clear();
  plain.floor_plans.clear();
  plain.levels = {{0, "", {}, {}}, {1, "1", {}, 3.0}};
  const std::string geojson = R"({"type":"FeatureCollection","features":[]})";
  ASSERT_OK(store->SaveBuildingSync(museum, geojson));
  ASSERT_OK(store->SaveBuildingSync(plain, "", "acme"));

  core::StatusOr<StoredBuilding> loaded = store->LoadBuilding("museum");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ExpectSameBuilding(loaded->building, museum);
  EXPECT_EQ(loaded->source_geojson, geojson);
  EXPECT_EQ(loaded->imported_unix_ms, 1712345678901);

  core::StatusOr<std::vector<StoredBuilding>> all = store->LoadBuildings();
  ASSERT_TRUE(all.ok()) << all.status().ToString();
  ASSERT_EQ(all->size(), 2u);
  ExpectSameBuilding((*all)[0].building, plain);  // id order: "annex" < "museum"
  ExpectSameBuilding((*all)[1].building, museum);
  EXPECT_EQ((*all)[0].tenant_id, "acme");
  EXPECT_EQ((*all)[1].tenant_id, "default");
  EXPECT_EQ((*all)[1].source_geojson, "");  // not asked for
  all = store->LoadBuildings(/*include_source_geojson=*/true);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ((*all)[1].source_geojson, geojson);

  // The loaded buildings make a usable map.
  core::map::Map map;
  for (const StoredBuilding& b : *all) map.buildings.push_back(b.building);
  EXPECT_TRUE(core::map::IndoorMap::Create(map).ok());

  core::StatusOr<std::vector<BuildingSummary>> list = store->ListBuildings();
  ASSERT_TRUE(list.ok()) << list.status().ToString();
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[1].id, "museum");
  EXPECT_EQ((*list)[1].name, museum.name);
  EXPECT_EQ((*list)[1].origin.lat_deg, museum.origin.lat_deg);
  EXPECT_EQ((*list)[1].level_count, 4u);
  EXPECT_EQ((*list)[1].room_count, 4u);
  EXPECT_EQ((*list)[1].door_count, 2u);
  EXPECT_EQ((*list)[1].corridor_count, 1u);
  EXPECT_EQ((*list)[0].door_count, 0u);

  // Survives reopening (read from the file, not from a cache).
  store.reset();
  store = OpenStore();
  loaded = store->LoadBuilding("museum");
  ASSERT_TRUE(loaded.ok());
  ExpectSameBuilding(loaded->building, museum);
}

TEST_P(StoreTest, SaveBuildingReplacesAndValidates) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->SaveBuildingSync(MuseumBuilding(), "v1"));
  Building smaller = MuseumBuilding();
  smaller.name = "Museum (v2)";
  smaller.rooms.resize(1);
  smaller.doors.resize(1);
  smaller.doors[0].text = "0.12a";
  ASSERT_OK(store->SaveBuildingSync(smaller, "v2"));
  core::StatusOr<StoredBuilding> loaded = store->LoadBuilding("museum");
  ASSERT_TRUE(loaded.ok());
  ExpectSameBuilding(loaded->building, smaller);
  EXPECT_EQ(loaded->source_geojson, "v2");
  ASSERT_EQ(store->ListBuildings()->size(), 1u);

  Building invalid = MuseumBuilding();
  invalid.id = "broken";
  invalid.doors[0].level = 7;  // no such level
  Status s = store->SaveBuildingSync(invalid, "");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("buildings: save \"broken\""), std::string::npos) << s.message();
  EXPECT_EQ(store->LoadBuilding("broken").status().code(), StatusCode::kNotFound);
}

TEST(PointBlobTest, EncodeDecodeIsExactAndChecksSize) {
  const std::vector<core::map::Point2> points = {{0.1, -0.2}, {1e300, -1e-300}, {-0.0, 42}};
  const std::string blob = tables::EncodePoints(points);
  EXPECT_EQ(blob.size(), 48u);
  EXPECT_EQ(static_cast<unsigned char>(blob[0]), 0x9a);  // 0.1 little-endian: 9a 99 .. b9 3f
  core::StatusOr<std::vector<core::map::Point2>> decoded = tables::DecodePoints(blob);
  ASSERT_TRUE(decoded.ok());
  ASSERT_EQ(decoded->size(), 3u);
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ((*decoded)[i].east_m, points[i].east_m);
    EXPECT_EQ((*decoded)[i].north_m, points[i].north_m);
  }
  EXPECT_TRUE(std::signbit((*decoded)[2].east_m));
  EXPECT_EQ(tables::DecodePoints(blob.substr(0, 40)).status().code(), StatusCode::kDataLoss);
}

// ---------------------------------------------------------------------------
// Sessions, batches, tracks

TEST_P(StoreTest, SessionCreateAppendLoad) {
  StoreOptions options;
  options.clock_unix_ms = [] { return int64_t{1700000000500}; };
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  SessionRecord record = NewSession("s1");
  record.building_id = "museum";
  ASSERT_OK(store->CreateSessionSync(record));

  core::StatusOr<SessionRecord> fresh = store->LoadSession("s1");
  ASSERT_TRUE(fresh.ok()) << fresh.status().ToString();
  EXPECT_EQ(fresh->device_id, "phone-1");
  EXPECT_EQ(fresh->building_id, std::optional<std::string>("museum"));
  EXPECT_EQ(fresh->created_unix_ms, 1700000000000);
  EXPECT_EQ(fresh->open_request, record.open_request);  // NUL bytes kept
  EXPECT_EQ(fresh->initial_state, record.initial_state);
  EXPECT_EQ(fresh->last_sequence, 0);
  EXPECT_EQ(fresh->point_count, 0);
  EXPECT_EQ(fresh->first_t_ns, std::nullopt);
  EXPECT_EQ(fresh->last_t_ns, std::nullopt);
  EXPECT_EQ(fresh->closed_unix_ms, std::nullopt);
  EXPECT_EQ(fresh->reprocessed_from, std::nullopt);

  ASSERT_OK(Append(*store, "s1", 1, 5));
  ASSERT_OK(Append(*store, "s1", 2, 0));  // a batch without points is still a batch
  ASSERT_OK(Append(*store, "s1", 3, 4));

  core::StatusOr<SessionRecord> s = store->LoadSession("s1");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->last_sequence, 3);
  EXPECT_EQ(s->point_count, 9);
  EXPECT_EQ(s->first_t_ns, std::optional<int64_t>(1'000'000'000));
  EXPECT_EQ(s->last_t_ns, std::optional<int64_t>(3'030'000'000));

  core::StatusOr<std::vector<BatchRow>> batches = store->LoadBatches("s1");
  ASSERT_TRUE(batches.ok()) << batches.status().ToString();
  ASSERT_EQ(batches->size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ((*batches)[i].sequence, i + 1);
    EXPECT_EQ((*batches)[i].payload, "batch" + std::to_string(i + 1));
    EXPECT_EQ((*batches)[i].received_unix_ms, 1700000000500);
  }
  batches = store->LoadBatches("s1", /*after_sequence=*/1);
  ASSERT_TRUE(batches.ok());
  ASSERT_EQ(batches->size(), 2u);
  EXPECT_EQ((*batches)[0].sequence, 2);
  batches = store->LoadBatches("s1", 0, /*limit=*/1);
  ASSERT_TRUE(batches.ok());
  ASSERT_EQ(batches->size(), 1u);
  EXPECT_EQ((*batches)[0].sequence, 1);

  core::StatusOr<std::vector<TrackPointRow>> track = store->LoadTrack("s1");
  ASSERT_TRUE(track.ok()) << track.status().ToString();
  ASSERT_EQ(track->size(), 9u);
  std::vector<TrackPointRow> expected = Points(1, 5);
  for (TrackPointRow& p : Points(3, 4)) expected.push_back(std::move(p));
  for (size_t i = 0; i < expected.size(); ++i) {
    SCOPED_TRACE("point " + std::to_string(i));
    const TrackPointRow& got = (*track)[i];
    EXPECT_EQ(got.seq, static_cast<int64_t>(i));
    EXPECT_EQ(got.batch_sequence, i < 5 ? 1 : 3);
    EXPECT_EQ(got.t_ns, expected[i].t_ns);
    EXPECT_EQ(got.lat_deg, expected[i].lat_deg);
    EXPECT_EQ(got.lon_deg, expected[i].lon_deg);
    EXPECT_EQ(got.floor, expected[i].floor);
    EXPECT_EQ(got.mode, expected[i].mode);
    EXPECT_EQ(got.payload, expected[i].payload);
  }
}

TEST_P(StoreTest, ApiKeysAndSessionTenantsRoundTrip) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ApiKeyRecord key;
  key.key_id = "00000000000000a1";
  key.tenant_id = "acme";
  key.role = "device";
  key.secret_sha256 = std::string(32, '\x07');
  key.label = "phone";
  ASSERT_OK(store->SaveApiKeySync(key));
  EXPECT_EQ(store->SaveApiKeySync(key).code(), core::StatusCode::kFailedPrecondition);  // same id
  ApiKeyRecord bad = key;
  bad.key_id = "b";
  bad.role = "root";
  EXPECT_EQ(store->SaveApiKeySync(bad).code(), core::StatusCode::kInvalidArgument);
  ASSERT_OK(store->RevokeApiKeySync(key.key_id, 1234));
  ASSERT_OK(store->RevokeApiKeySync(key.key_id, 9999));  // the first time stays
  EXPECT_EQ(store->RevokeApiKeySync("nope", 1).code(), core::StatusCode::kNotFound);
  auto keys = store->LoadApiKeys();
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  ASSERT_EQ(keys->size(), 1u);
  EXPECT_EQ((*keys)[0].secret_sha256, key.secret_sha256);
  EXPECT_EQ((*keys)[0].revoked_unix_ms, 1234);
  EXPECT_GT((*keys)[0].created_unix_ms, 0);

  SessionRecord a, b;
  a.session_id = "t-a";
  a.device_id = "p";
  a.tenant_id = "acme";
  a.owner_key_id = key.key_id;
  b.session_id = "t-b";
  b.device_id = "p";  // the default tenant, no owner
  ASSERT_OK(store->CreateSessionSync(a));
  ASSERT_OK(store->CreateSessionSync(b));
  auto loaded = store->LoadSession("t-a");
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->tenant_id, "acme");
  EXPECT_EQ(loaded->owner_key_id, key.key_id);
  EXPECT_EQ(store->LoadSession("t-b")->tenant_id, "default");
  SessionFilter f;
  f.tenant_id = "acme";
  EXPECT_EQ(store->ListSessions(f)->size(), 1u);
  f.device_id = "p";
  f.owner_key_id = "someone-else";
  EXPECT_EQ(store->ListSessions(f)->size(), 0u);
  f = {};
  f.tenant_id = "default";
  ASSERT_EQ(store->ListSessions(f)->size(), 1u);
  EXPECT_EQ(store->ListSessions(f)->front().session_id, "t-b");
}

TEST_P(StoreTest, DeleteSessionRemovesItsBatchesAndPointsOnly) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  for (const char* id : {"del-a", "del-b"}) {
    SessionRecord s;
    s.session_id = id;
    s.device_id = "p";
    ASSERT_OK(store->CreateSessionSync(s));
    TrackPointRow p;
    p.t_ns = 5;
    ASSERT_OK(store->AppendBatchSync(id, 1, "raw", {p}, 1, 5));
  }
  SessionRecord copy;
  copy.session_id = "del-copy";
  copy.device_id = "p";
  copy.reprocessed_from = "del-a";
  ASSERT_OK(store->CreateSessionSync(copy));
  ASSERT_OK(store->DeleteSessionSync("del-a"));
  EXPECT_EQ(store->LoadSession("del-a").status().code(), core::StatusCode::kNotFound);
  EXPECT_EQ(store->LoadTrack("del-a", std::nullopt, std::nullopt).status().code(),
            core::StatusCode::kNotFound);
  EXPECT_EQ(store->DeleteSessionSync("del-a").code(), core::StatusCode::kNotFound);
  EXPECT_EQ(store->LoadTrack("del-b", std::nullopt, std::nullopt)->size(), 1u);
  EXPECT_EQ(store->LoadBatches("del-b", 0, 0)->size(), 1u);
  auto kept = store->LoadSession("del-copy");
  ASSERT_TRUE(kept.ok());
  EXPECT_FALSE(kept->reprocessed_from.has_value());
}

// The bytes behind the storage quotas: raw batch and track point payloads,
// summed per tenant and opening device key; a deleted session's go.
TEST_P(StoreTest, StorageUsageSumsPayloadsPerTenantAndDeviceKey) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  auto add = [&](const std::string& id, const std::string& tenant, std::optional<std::string> key,
                 const std::string& raw, int points) {
    SessionRecord s = NewSession(id);
    s.tenant_id = tenant;
    s.owner_key_id = std::move(key);
    ASSERT_OK(store->CreateSessionSync(s));
    if (raw.empty()) return;
    std::vector<TrackPointRow> rows = Points(1, points);
    ASSERT_OK(store->AppendBatchSync(id, 1, raw, rows, 1, 2));
  };
  add("u1", "acme", "k1", std::string(1000, 'r'), 3);
  add("u2", "acme", "k1", std::string(500, 'r'), 0);
  add("u3", "acme", std::nullopt, std::string(70, 'r'), 1);
  add("u4", "other", "k9", "", 0);  // no batches: 0 bytes
  int64_t point_bytes = 0;
  for (const auto& p : Points(1, 3)) point_bytes += static_cast<int64_t>(p.payload.size());
  const int64_t one_point = static_cast<int64_t>(Points(1, 1)[0].payload.size());
  auto usage = store->LoadStorageUsage();
  ASSERT_TRUE(usage.ok()) << usage.status().ToString();
  std::map<std::pair<std::string, std::string>, int64_t> got;
  for (const auto& u : *usage) got[{u.tenant_id, u.owner_key_id.value_or("-")}] = u.bytes;
  const std::map<std::pair<std::string, std::string>, int64_t> want = {
      {{"acme", "k1"}, 1500 + point_bytes}, {{"acme", "-"}, 70 + one_point}, {{"other", "k9"}, 0}};
  EXPECT_EQ(got, want);
  ASSERT_OK(store->DeleteSessionSync("u1"));
  usage = store->LoadStorageUsage();
  ASSERT_TRUE(usage.ok());
  for (const auto& u : *usage) {
    if (u.tenant_id == "acme" && u.owner_key_id == "k1") {
      EXPECT_EQ(u.bytes, 500);
    }
  }
}

TEST_P(StoreTest, DuplicateSequenceIsRefusedAndChangesNothing) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(Append(*store, "s1", 1, 3));
  ASSERT_OK(Append(*store, "s1", 2, 3));
  for (int64_t sequence : {2, 1}) {
    Status dup = Append(*store, "s1", sequence, 7);
    EXPECT_EQ(dup.code(), StatusCode::kFailedPrecondition) << dup.ToString();
    EXPECT_TRUE(IsDuplicateBatch(dup)) << dup.ToString();
    EXPECT_NE(dup.message().find("\"s1\""), std::string::npos) << dup.message();
  }
  core::StatusOr<SessionRecord> s = store->LoadSession("s1");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->last_sequence, 2);
  EXPECT_EQ(s->point_count, 6);
  EXPECT_EQ(store->LoadTrack("s1")->size(), 6u);
  EXPECT_EQ(store->LoadBatches("s1")->size(), 2u);

  ASSERT_OK(Append(*store, "s1", 5, 1));  // gaps are allowed
  s = store->LoadSession("s1");
  EXPECT_EQ(s->last_sequence, 5);
  EXPECT_EQ(s->point_count, 7);
  EXPECT_TRUE(IsDuplicateBatch(Append(*store, "s1", 4, 1)));
  EXPECT_FALSE(IsDuplicateBatch(Append(*store, "nope", 1, 1)));
}

TEST_P(StoreTest, SessionErrors) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->LoadSession("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store->LoadTrack("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store->LoadBatches("nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store->CloseSessionSync("nope", 5).code(), StatusCode::kNotFound);
  Status unknown = Append(*store, "nope", 1, 1);
  EXPECT_EQ(unknown.code(), StatusCode::kNotFound);
  EXPECT_NE(unknown.message().find("raw_batches: append session \"nope\""), std::string::npos)
      << unknown.message();

  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  Status again = store->CreateSessionSync(NewSession("s1"));
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(again.message().find(UniqueViolation("sessions.session_id", "sessions_pkey")),
            std::string::npos)
      << again.message();

  SessionRecord bad = NewSession("s2");
  bad.point_count = 3;
  EXPECT_EQ(store->CreateSessionSync(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store->CreateSessionSync(NewSession("")).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store->CreateSessionSync(NewSession("s3", "")).code(), StatusCode::kInvalidArgument);
  SessionRecord orphan = NewSession("s4");
  orphan.reprocessed_from = "never-existed";
  Status fk = store->CreateSessionSync(orphan);
  EXPECT_EQ(fk.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(fk.message().find(ForeignKeyViolation()), std::string::npos) << fk.message();
  SessionRecord rerun = NewSession("s5");
  rerun.reprocessed_from = "s1";
  ASSERT_OK(store->CreateSessionSync(rerun));
  EXPECT_EQ(store->LoadSession("s5")->reprocessed_from, std::optional<std::string>("s1"));

  // Argument checks.
  EXPECT_EQ(Append(*store, "s1", 0, 1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store->AppendBatchSync("s1", 1, "", {}, 10, 9).code(), StatusCode::kInvalidArgument);
  std::vector<TrackPointRow> nan_point(1);
  nan_point[0].lat_deg = std::nan("");
  EXPECT_EQ(store->AppendBatchSync("s1", 1, "", nan_point, 0, 0).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store->LoadSession("s1")->last_sequence, 0);

  // Created with the store's clock when created_unix_ms is 0.
  SessionRecord now = NewSession("s6", "phone-1", 0);
  ASSERT_OK(store->CreateSessionSync(now));
  EXPECT_GT(store->LoadSession("s6")->created_unix_ms, 1600000000000);
}

// Stored points are positions on the globe: a latitude past +-90 or a
// longitude past +-180 is refused with the point's index (the whole batch,
// nothing stored), the poles and the antimeridian are accepted.
TEST_P(StoreTest, PointsOffTheGlobeAreRefusedByIndex) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  auto with = [](std::optional<double> lat, std::optional<double> lon) {
    std::vector<TrackPointRow> points = Points(1, 3);
    points[1].lat_deg = lat;
    points[1].lon_deg = lon;
    return points;
  };
  struct Case {
    std::optional<double> lat, lon;
    const char* refusal;
  };
  for (const Case& c :
       {Case{49.4, 200.0, "points[1].lon_deg"}, Case{49.4, -180.5, "points[1].lon_deg"},
        Case{-90.5, 11.0, "points[1].lat_deg"}, Case{49.4, std::nan(""), "points[1].lon_deg"}}) {
    SCOPED_TRACE(c.refusal);
    const Status s = store->AppendBatchSync("s1", 1, "b", with(c.lat, c.lon), 0, 20'000'000);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find(c.refusal), std::string::npos) << s.message();
  }
  EXPECT_EQ(store->LoadSession("s1")->last_sequence, 0);
  EXPECT_EQ(store->LoadTrack("s1")->size(), 0u);

  int64_t seq = 0;
  for (const auto& [lat, lon] : std::vector<std::pair<double, double>>{
           {90.0, 180.0}, {-90.0, -180.0}, {0.0, 179.99999999}}) {
    ASSERT_OK(store->AppendBatchSync("s1", ++seq, "b", with(lat, lon), 0, 20'000'000));
  }
  const auto track = store->LoadTrack("s1");
  ASSERT_TRUE(track.ok());
  ASSERT_EQ(track->size(), 9u);
  EXPECT_EQ((*track)[1].lon_deg, std::optional<double>(180.0));
  EXPECT_EQ((*track)[4].lat_deg, std::optional<double>(-90.0));
}

TEST_P(StoreTest, ClosedSessionTakesNoBatches) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(Append(*store, "s1", 1, 2));
  ASSERT_OK(store->CloseSessionSync("s1", 1700000009000));
  ASSERT_OK(store->CloseSessionSync("s1", 1700000099000));  // keeps the first time
  EXPECT_EQ(store->LoadSession("s1")->closed_unix_ms, std::optional<int64_t>(1700000009000));
  Status late = Append(*store, "s1", 2, 2);
  EXPECT_EQ(late.code(), StatusCode::kFailedPrecondition);
  EXPECT_FALSE(IsDuplicateBatch(late));
  EXPECT_NE(late.message().find("closed"), std::string::npos) << late.message();
  EXPECT_EQ(store->LoadSession("s1")->point_count, 2);
}

TEST_P(StoreTest, TrackWindowQuery) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(store->CreateSessionSync(NewSession("s2")));
  for (int64_t seq = 1; seq <= 10; ++seq) {
    ASSERT_OK(Append(*store, "s1", seq, 100));  // t = seq s + [0, 990] ms
    ASSERT_OK(Append(*store, "s2", seq, 10));
  }
  const int64_t kSecond = 1'000'000'000;
  core::StatusOr<std::vector<TrackPointRow>> window =
      store->LoadTrack("s1", 3 * kSecond + 500'000'000, 5 * kSecond);
  ASSERT_TRUE(window.ok()) << window.status().ToString();
  ASSERT_EQ(window->size(), 150u);  // [3.5 s, 5 s): 50 + 100 points
  EXPECT_EQ(window->front().t_ns, 3 * kSecond + 500'000'000);
  EXPECT_EQ(window->back().t_ns, 4 * kSecond + 990'000'000);
  for (size_t i = 1; i < window->size(); ++i) {
    EXPECT_EQ((*window)[i].seq, (*window)[i - 1].seq + 1);
  }
  EXPECT_EQ(window->front().seq, 250);
  EXPECT_EQ(store->LoadTrack("s1", 9 * kSecond)->size(), 200u);
  EXPECT_EQ(store->LoadTrack("s1", std::nullopt, 2 * kSecond)->size(), 100u);
  EXPECT_EQ(store->LoadTrack("s1", 20 * kSecond)->size(), 0u);
  EXPECT_EQ(store->LoadTrack("s2", 0, 100 * kSecond)->size(), 100u);  // other session apart
}

TEST_P(StoreTest, ListSessionsFilters) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("a1", "A", 1000)));
  ASSERT_OK(store->CreateSessionSync(NewSession("a2", "A", 2000)));
  ASSERT_OK(store->CreateSessionSync(NewSession("b3", "B", 3000)));
  ASSERT_OK(store->CreateSessionSync(NewSession("a4", "A", 4000)));
  ASSERT_OK(store->CreateSessionSync(NewSession("a5", "A", 4000)));
  auto ids = [&](const SessionFilter& filter) {
    std::vector<std::string> out;
    core::StatusOr<std::vector<SessionRecord>> sessions = store->ListSessions(filter);
    EXPECT_TRUE(sessions.ok()) << sessions.status().ToString();
    if (sessions.ok()) {
      for (const SessionRecord& s : *sessions) out.push_back(s.session_id);
    }
    return out;
  };
  using V = std::vector<std::string>;
  EXPECT_EQ(ids({}), (V{"a5", "a4", "b3", "a2", "a1"}));
  EXPECT_EQ(ids({.device_id = "A"}), (V{"a5", "a4", "a2", "a1"}));
  EXPECT_EQ(ids({.device_id = "B"}), (V{"b3"}));
  EXPECT_EQ(ids({.device_id = "C"}), V{});
  EXPECT_EQ(ids({.created_from_unix_ms = 2000, .created_to_unix_ms = 4000}), (V{"b3", "a2"}));
  EXPECT_EQ(ids({.device_id = "A", .created_from_unix_ms = 1500}), (V{"a5", "a4", "a2"}));
  EXPECT_EQ(ids({.device_id = "A", .created_to_unix_ms = 2000}), (V{"a1"}));
  EXPECT_EQ(ids({.device_id = "A", .limit = 2}), (V{"a5", "a4"}));
  EXPECT_EQ(ids({.limit = 0}).size(), 5u);
  core::StatusOr<std::vector<SessionRecord>> full = store->ListSessions({.device_id = "B"});
  ASSERT_TRUE(full.ok());
  EXPECT_EQ((*full)[0].open_request, NewSession("x").open_request);
}

TEST_P(StoreTest, Devices) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  core::StatusOr<std::optional<DeviceRecord>> none = store->LoadDevice("phone-1");
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_FALSE(none->has_value());

  core::calib::MagCalibration cal;
  cal.model = core::calib::MagModel::kEllipsoid3d;
  cal.offset_uT = {1.5, -2.25, 3.125};
  cal.soft_iron << 1.01, 0.02, 0.0, 0.02, 0.99, 0.01, 0.0, 0.01, 1.0;
  cal.scale_diag = {1.01, 0.99, 1.0};
  cal.field_uT = 48.5;
  cal.coverage = 0.75;
  cal.residual_uT = 0.8;
  cal.offset_sigma_uT = 0.3;
  cal.sample_count = 1200;
  ASSERT_OK(cal.Validate());
  DeviceRecord device;
  device.device_id = "phone-1";
  device.mag_calibration = cal;
  device.step_length_m = 0.71;
  device.step_length_confidence = 0.5;
  device.updated_unix_ms = 1700000000123;
  ASSERT_OK(store->SaveDeviceSync(device));
  core::StatusOr<std::optional<DeviceRecord>> loaded = store->LoadDevice("phone-1");
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ASSERT_TRUE(loaded->has_value());
  const DeviceRecord& d = **loaded;
  EXPECT_EQ(d.device_id, "phone-1");
  ASSERT_TRUE(d.mag_calibration.has_value());
  EXPECT_EQ(d.mag_calibration->Export(), cal.Export());
  EXPECT_EQ(d.step_length_m, std::optional<double>(0.71));
  EXPECT_EQ(d.step_length_confidence, std::optional<double>(0.5));
  EXPECT_EQ(d.updated_unix_ms, 1700000000123);

  DeviceRecord replaced;
  replaced.device_id = "phone-1";
  replaced.step_length_m = 0.65;
  ASSERT_OK(store->SaveDeviceSync(replaced));  // the whole row is replaced
  loaded = store->LoadDevice("phone-1");
  ASSERT_TRUE(loaded.ok() && loaded->has_value());
  EXPECT_FALSE((*loaded)->mag_calibration.has_value());
  EXPECT_EQ((*loaded)->step_length_m, std::optional<double>(0.65));
  EXPECT_EQ((*loaded)->step_length_confidence, std::nullopt);
  EXPECT_GT((*loaded)->updated_unix_ms, 1600000000000);  // the store's clock

  DeviceRecord bad;
  bad.device_id = "phone-2";
  bad.step_length_m = -1.0;
  EXPECT_EQ(store->SaveDeviceSync(bad).code(), StatusCode::kInvalidArgument);
  // The step length's confidence is a fraction: [0, 1], both ends included.
  bad.step_length_m = 0.7;
  for (double confidence : {1.5, 1.0000001, -0.1, std::nan("")}) {
    bad.step_length_confidence = confidence;
    const Status s = store->SaveDeviceSync(bad);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << confidence;
    EXPECT_NE(s.message().find("step_length_confidence"), std::string::npos) << s.message();
  }
  for (double confidence : {0.0, 1.0}) {
    DeviceRecord edge;
    edge.device_id = "phone-3";
    edge.step_length_m = 0.7;
    edge.step_length_confidence = confidence;
    ASSERT_OK(store->SaveDeviceSync(edge));
    EXPECT_EQ((*store->LoadDevice("phone-3"))->step_length_confidence,
              std::optional<double>(confidence));
  }
  bad.step_length_confidence.reset();
  bad.step_length_m.reset();
  bad.mag_calibration = core::calib::MagCalibration();  // field_uT = 0
  EXPECT_EQ(store->SaveDeviceSync(bad).code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(store->LoadDevice("phone-2")->has_value());
}

TEST(MemoryStoreTest, InMemoryDatabaseWorks) {
  StoreOptions options;
  options.path = ":memory:";
  core::StatusOr<std::unique_ptr<Store>> opened = Store::Open(options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  Store& store = **opened;
  ASSERT_OK(store.SaveBuildingSync(MuseumBuilding(), "{}"));
  ASSERT_OK(store.CreateSessionSync(NewSession("m1")));
  ASSERT_OK(Append(store, "m1", 1, 3));
  EXPECT_EQ(store.LoadTrack("m1")->size(), 3u);
  ExpectSameBuilding(store.LoadBuilding("museum")->building, MuseumBuilding());
}

// ---------------------------------------------------------------------------
// The batching writer

// Holds the writer thread inside a callback until Release().
class WriterGate {
 public:
  Callback Blocker() {
    return [this](Status) {
      entered_.set_value();
      release_.get_future().wait();
    };
  }
  void WaitEntered() { entered_.get_future().wait(); }
  void Release() { release_.set_value(); }

 private:
  std::promise<void> entered_;
  std::promise<void> release_;
};

TEST_P(StoreTest, FailingOpInABatchDoesNotFailTheOthers) {
  StoreOptions options;
  options.max_batch_delay = std::chrono::seconds(30);  // one transaction for everything queued
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));

  WriterGate gate;
  store->CloseSession("s1-not-there", 1, gate.Blocker());
  gate.WaitEntered();
  const uint64_t transactions_before = store->stats().transactions;

  std::vector<std::optional<Status>> results(7);
  auto record = [&](size_t i) { return [&results, i](Status s) { results[i] = std::move(s); }; };
  store->CreateSession(NewSession("s2"), record(0));                 // ok
  store->CreateSession(NewSession("s1"), record(1));                 // exists
  store->AppendBatch("s1", 1, "b1", Points(1, 3), 1, 2, record(2));  // ok
  store->AppendBatch("s1", 1, "b1", Points(1, 3), 1, 2, record(3));  // duplicate
  store->AppendBatch("zz", 1, "b1", Points(1, 3), 1, 2, record(4));  // unknown session
  store->AppendBatch("s2", 1, "b1", Points(1, 2), 1, 2, record(5));  // ok (s2 created above)
  DeviceRecord device;
  device.device_id = "phone-1";
  store->SaveDevice(device, record(6));  // ok
  gate.Release();
  ASSERT_OK(store->Flush());

  for (size_t i = 0; i < results.size(); ++i) ASSERT_TRUE(results[i].has_value()) << i;
  EXPECT_OK(*results[0]);
  EXPECT_EQ(results[1]->code(), StatusCode::kFailedPrecondition);
  EXPECT_OK(*results[2]);
  EXPECT_TRUE(IsDuplicateBatch(*results[3])) << results[3]->ToString();
  EXPECT_EQ(results[4]->code(), StatusCode::kNotFound);
  EXPECT_OK(*results[5]);
  EXPECT_OK(*results[6]);
  // All seven went into one transaction.
  EXPECT_EQ(store->stats().transactions, transactions_before + 1);
  EXPECT_GE(store->stats().max_ops_per_txn, 7u);
  EXPECT_EQ(store->stats().retried_ops, 0u);

  EXPECT_EQ(store->LoadSession("s1")->point_count, 3);
  EXPECT_EQ(store->LoadSession("s2")->point_count, 2);
  EXPECT_TRUE(store->LoadDevice("phone-1")->has_value());
}

TEST_P(StoreTest, OpFailingMidwayIsRolledBackAlone) {
  {
    std::unique_ptr<Store> store = OpenStore();
    ASSERT_NE(store, nullptr);
    ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
    ASSERT_OK(store->CreateSessionSync(NewSession("s2")));
  }
  // A stray point where s1's next batch will put its second point: the
  // append fails after writing the raw batch (and, on SQLite, the first point).
  ASSERT_OK(
      ExecSql("INSERT INTO track_points (session_key, seq, batch_sequence, t_ns, mode, payload) "
              "SELECT session_key, 1, 0, 0, 0, x'' FROM sessions WHERE session_id = 's1'",
              "INSERT INTO track_points (session_id, seq, batch_sequence, t_ns, mode, payload) "
              "VALUES ('s1', 1, 0, 0, 0, ''::bytea)"));
  StoreOptions options;
  options.max_batch_delay = std::chrono::seconds(30);
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("gate")));
  WriterGate gate;
  store->CloseSession("gate", 1, gate.Blocker());
  gate.WaitEntered();
  std::optional<Status> s1_result;
  std::optional<Status> s2_result;
  store->AppendBatch("s1", 1, "b", Points(1, 3), 1, 2, [&](Status s) { s1_result = s; });
  store->AppendBatch("s2", 1, "b", Points(1, 3), 1, 2, [&](Status s) { s2_result = s; });
  gate.Release();
  ASSERT_OK(store->Flush());

  ASSERT_TRUE(s1_result && s2_result);
  EXPECT_EQ(s1_result->code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(s1_result->message().find(UniqueViolation("track_points", "track_points_pkey")),
            std::string::npos)
      << s1_result->message();
  if (!postgres()) {
    // SQLite inserts point by point; PostgreSQL all of a batch's points at once.
    EXPECT_NE(s1_result->message().find("track_points[1]"), std::string::npos);
  }
  EXPECT_OK(*s2_result);
  // Nothing of the failed append remains: no raw batch, no first point, session unchanged.
  core::StatusOr<SessionRecord> s1 = store->LoadSession("s1");
  ASSERT_TRUE(s1.ok());
  EXPECT_EQ(s1->last_sequence, 0);
  EXPECT_EQ(s1->point_count, 0);
  EXPECT_EQ(s1->first_t_ns, std::nullopt);
  EXPECT_EQ(store->LoadBatches("s1")->size(), 0u);
  core::StatusOr<std::vector<TrackPointRow>> stray = store->LoadTrack("s1");
  ASSERT_TRUE(stray.ok());
  ASSERT_EQ(stray->size(), 1u);  // only the stray row
  EXPECT_EQ(stray->front().seq, 1);
  EXPECT_EQ(store->LoadSession("s2")->point_count, 3);
}

TEST_P(StoreTest, CallbacksRunInQueueOrderAndFlushWaitsForThem) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  std::vector<int64_t> order;  // written only by the writer thread
  std::atomic<int> ok{0};
  for (int64_t seq = 1; seq <= 300; ++seq) {
    store->AppendBatch("s1", seq, "b", Points(seq, 2), 0, 0, [&, seq](Status s) {
      order.push_back(seq);
      if (s.ok()) ++ok;
    });
  }
  ASSERT_OK(store->Flush());
  EXPECT_EQ(ok.load(), 300);
  ASSERT_EQ(order.size(), 300u);
  EXPECT_TRUE(std::is_sorted(order.begin(), order.end()));
  EXPECT_EQ(store->LoadSession("s1")->point_count, 600);
  const StoreStats stats = store->stats();
  EXPECT_EQ(stats.ops_failed, 0u);
  EXPECT_EQ(stats.queued, 0u);
  EXPECT_EQ(stats.rows_written, 1u + 300u * 3u);
}

TEST_P(StoreTest, SyncCallsFromACallbackAreRefused) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  std::optional<Status> flush;
  std::optional<Status> sync;
  std::optional<Status> nested;
  store->CreateSession(NewSession("s1"), [&](Status) {
    flush = store->Flush();
    sync = store->CreateSessionSync(NewSession("s2"));
    // Queuing from a callback is fine.
    store->CreateSession(NewSession("s3"), [&](Status s) { nested = s; });
  });
  ASSERT_OK(store->Flush());
  ASSERT_OK(store->Flush());  // the nested op was queued during the first Flush
  ASSERT_TRUE(flush && sync && nested);
  EXPECT_EQ(flush->code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(sync->code(), StatusCode::kFailedPrecondition);
  EXPECT_OK(*nested);
  EXPECT_EQ(store->LoadSession("s2").status().code(), StatusCode::kNotFound);
}

TEST_P(StoreTest, FullQueueRefusesThroughTheCallback) {
  StoreOptions options;
  options.max_queued_ops = 2;
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  WriterGate gate;
  store->CreateSession(NewSession("gate"), gate.Blocker());
  gate.WaitEntered();
  std::vector<std::optional<Status>> results(4);
  for (size_t i = 0; i < results.size(); ++i) {
    store->CreateSession(NewSession("s" + std::to_string(i)),
                         [&results, i](Status s) { results[i] = s; });
  }
  for (const std::optional<Status>& r : results) EXPECT_FALSE(r.has_value());  // never inline
  gate.Release();
  ASSERT_OK(store->Flush());
  EXPECT_OK(*results[0]);
  EXPECT_OK(*results[1]);
  for (size_t i = 2; i < results.size(); ++i) {
    EXPECT_EQ(results[i]->code(), StatusCode::kFailedPrecondition);
    EXPECT_NE(results[i]->message().find("queue full"), std::string::npos);
  }
  EXPECT_EQ(store->LoadSession("s3").status().code(), StatusCode::kNotFound);
}

TEST_P(StoreTest, DestructorAppliesEverythingQueued) {
  std::atomic<int> ok{0};
  {
    std::unique_ptr<Store> store = OpenStore();
    ASSERT_NE(store, nullptr);
    store->CreateSession(NewSession("s1"), [&](Status s) { ok += s.ok(); });
    for (int64_t seq = 1; seq <= 50; ++seq) {
      store->AppendBatch("s1", seq, "b", Points(seq, 4), 0, 0, [&](Status s) { ok += s.ok(); });
    }
  }
  EXPECT_EQ(ok.load(), 51);
  std::unique_ptr<Store> store = OpenStore();
  EXPECT_EQ(store->LoadSession("s1")->point_count, 200);
}

// ---------------------------------------------------------------------------
// Concurrency

TEST_P(StoreTest, ConcurrentAppendsFromManyThreads) {
  StoreOptions options;
  options.max_rows_per_txn = 500;  // several commits even when everything is queued at once
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  constexpr int kThreads = 6;
  constexpr int kBatches = 120;
  constexpr int kPoints = 12;
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_OK(
        store->CreateSessionSync(NewSession("t" + std::to_string(t), "d" + std::to_string(t))));
  }
  std::atomic<int> ok{0};
  std::atomic<int> failed{0};
  std::atomic<bool> writing{true};
  std::atomic<int> read_errors{0};
  std::atomic<int> reads{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      const std::string session = "t" + std::to_string(t);
      for (int64_t seq = 1; seq <= kBatches; ++seq) {
        store->AppendBatch(session, seq, "payload", Points(seq, kPoints), seq, seq + 1,
                           [&](Status s) { (s.ok() ? ok : failed)++; });
        if (seq % 40 == 0) std::this_thread::yield();
      }
    });
  }
  // Readers see consistent snapshots while the writer writes: a session's
  // point_count always matches its stored points.
  std::thread reader([&] {
    while (writing.load()) {
      for (int t = 0; t < kThreads && writing.load(); ++t) {
        const std::string session = "t" + std::to_string(t);
        core::StatusOr<SessionRecord> s = store->LoadSession(session);
        core::StatusOr<std::vector<TrackPointRow>> track = store->LoadTrack(session);
        if (!s.ok() || !track.ok()) {
          ++read_errors;
          continue;
        }
        if (static_cast<int64_t>(track->size()) < s->point_count) ++read_errors;
        ++reads;
      }
    }
  });
  for (std::thread& t : threads) t.join();
  ASSERT_OK(store->Flush());
  writing = false;
  reader.join();

  EXPECT_EQ(ok.load(), kThreads * kBatches);
  EXPECT_EQ(failed.load(), 0);
  EXPECT_EQ(read_errors.load(), 0);
  EXPECT_GT(reads.load(), 0);
  for (int t = 0; t < kThreads; ++t) {
    const std::string session = "t" + std::to_string(t);
    core::StatusOr<SessionRecord> s = store->LoadSession(session);
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->last_sequence, kBatches);
    EXPECT_EQ(s->point_count, kBatches * kPoints);
    core::StatusOr<std::vector<TrackPointRow>> track = store->LoadTrack(session);
    ASSERT_EQ(track->size(), static_cast<size_t>(kBatches * kPoints));
    for (size_t i = 0; i < track->size(); ++i) {
      ASSERT_EQ((*track)[i].seq, static_cast<int64_t>(i));
      ASSERT_EQ((*track)[i].batch_sequence, static_cast<int64_t>(i / kPoints) + 1);
    }
  }
  const StoreStats stats = store->stats();
  EXPECT_LT(stats.transactions, stats.ops_ok);  // batched
  EXPECT_GT(stats.transactions, 1u);
}

TEST_P(StoreTest, RacingAppendsOfOneSessionApplyEachSequenceOnce) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  constexpr int kThreads = 4;
  constexpr int kBatches = 60;
  std::mutex mu;
  std::map<int64_t, int> accepted;  // sequence -> OK callbacks
  int duplicates = 0;
  int others = 0;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int64_t seq = 1; seq <= kBatches; ++seq) {
        store->AppendBatch("s1", seq, "b", Points(seq, 2), 0, 0, [&, seq](Status s) {
          std::lock_guard<std::mutex> lock(mu);
          if (s.ok()) {
            ++accepted[seq];
          } else if (IsDuplicateBatch(s)) {
            ++duplicates;
          } else {
            ++others;
          }
        });
      }
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_OK(store->Flush());
  EXPECT_EQ(others, 0);
  for (const auto& [seq, count] : accepted) EXPECT_EQ(count, 1) << "sequence " << seq;
  EXPECT_EQ(static_cast<int>(accepted.size()) + duplicates, kThreads * kBatches);
  EXPECT_EQ(accepted.count(kBatches), 1u);  // the highest is always accepted by someone
  core::StatusOr<SessionRecord> s = store->LoadSession("s1");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->last_sequence, kBatches);
  EXPECT_EQ(s->point_count, static_cast<int64_t>(accepted.size()) * 2);
  EXPECT_EQ(store->LoadBatches("s1")->size(), accepted.size());
}

// ---------------------------------------------------------------------------
// Leases and snapshots

ReplicaRecord Replica(const std::string& id, int64_t now_ms, int64_t ttl_ms = 10'000) {
  return ReplicaRecord{id, "host-" + id, now_ms, now_ms, now_ms + ttl_ms};
}

Status FencedAppend(Store& store, const std::string& session, int64_t sequence, int64_t token) {
  BatchWrite batch;
  batch.session_id = session;
  batch.sequence = sequence;
  batch.payload = "fenced" + std::to_string(sequence);
  batch.points = Points(sequence, 2);
  batch.first_t_ns = sequence;
  batch.last_t_ns = sequence;
  batch.lease_token = token;
  std::promise<Status> done;
  store.AppendBatch(std::move(batch), [&](Status s) { done.set_value(std::move(s)); });
  return done.get_future().get();
}

TEST_P(StoreTest, LeasesGrantFenceExpireAndRelease) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  constexpr int64_t kNow = 1'800'000'000'000;
  ASSERT_OK(store->HeartbeatSync(Replica("r1", kNow)));
  ASSERT_OK(store->HeartbeatSync(Replica("r2", kNow)));
  SessionRecord record = NewSession("s1");
  record.lease_holder = "r1";
  ASSERT_OK(store->CreateSessionSync(record));
  auto loaded = store->LoadSession("s1");
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->lease_holder, "r1");
  EXPECT_EQ(loaded->lease_token, 1);
  ASSERT_OK(FencedAppend(*store, "s1", 1, 1));

  // r1 is alive: r2 is refused, naming the holder; nothing changes.
  auto refused = store->AcquireLeaseSync("s1", "r2", kNow + 1000);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(IsLeaseHeld(refused.status())) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("\"r1\""), std::string::npos);
  EXPECT_NE(refused.status().message().find("expires in 9000 ms"), std::string::npos)
      << refused.status().message();
  EXPECT_EQ(store->LoadSession("s1")->lease_token, 1);

  // Its holder takes it again: a new token, the old one is fenced out.
  auto again = store->AcquireLeaseSync("s1", "r1", kNow + 1000);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_EQ(again->token, 2);
  EXPECT_EQ(again->last_sequence, 1);
  Status stale = FencedAppend(*store, "s1", 2, 1);
  EXPECT_TRUE(IsLeaseLost(stale)) << stale.ToString();
  EXPECT_FALSE(IsDuplicateBatch(stale));
  EXPECT_EQ(store->LoadSession("s1")->last_sequence, 1);
  EXPECT_EQ(store->LoadBatches("s1")->size(), 1u);
  ASSERT_OK(FencedAppend(*store, "s1", 2, 2));

  // r1's heartbeat expires: r2 takes the session over, r1 can no longer write.
  auto taken = store->AcquireLeaseSync("s1", "r2", kNow + 10'001);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  EXPECT_EQ(taken->token, 3);
  EXPECT_EQ(taken->last_sequence, 2);
  EXPECT_TRUE(IsLeaseLost(FencedAppend(*store, "s1", 3, 2)));
  ASSERT_OK(FencedAppend(*store, "s1", 3, 3));
  EXPECT_EQ(store->LoadSession("s1")->lease_holder, "r2");
  // Unfenced writes (tools) are not checked.
  ASSERT_OK(Append(*store, "s1", 4, 1));

  // A release with a stale token does nothing; with the current one it frees the lease.
  ASSERT_OK(store->ReleaseLeaseSync("s1", "r2", 2));
  EXPECT_EQ(store->LoadSession("s1")->lease_holder, "r2");
  ASSERT_OK(store->ReleaseLeaseSync("s1", "r1", 3));
  EXPECT_EQ(store->LoadSession("s1")->lease_holder, "r2");
  ASSERT_OK(store->ReleaseLeaseSync("s1", "r2", 3));
  EXPECT_FALSE(store->LoadSession("s1")->lease_holder.has_value());
  auto freed = store->AcquireLeaseSync("s1", "r1", kNow + 1000);  // r1's clock: free anyway
  ASSERT_TRUE(freed.ok()) << freed.status().ToString();
  EXPECT_EQ(freed->token, 4);

  // A replica that leaves frees its sessions at once.
  ASSERT_OK(store->HeartbeatSync(Replica("r1", kNow + 2000)));
  ASSERT_OK(store->RemoveReplicaSync("r1"));
  EXPECT_FALSE(store->LoadSession("s1")->lease_holder.has_value());
  auto replicas = store->ListReplicas();
  ASSERT_TRUE(replicas.ok());
  ASSERT_EQ(replicas->size(), 1u);
  EXPECT_EQ((*replicas)[0].replica_id, "r2");
  EXPECT_EQ((*replicas)[0].host, "host-r2");

  EXPECT_EQ(store->AcquireLeaseSync("nope", "r2", kNow).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store->AcquireLeaseSync("s1", "", kNow).status().code(), StatusCode::kInvalidArgument);
}

TEST_P(StoreTest, HeartbeatKeepsTheStartAndForgetsLongDeadReplicas) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  constexpr int64_t kNow = 1'800'000'000'000;
  ASSERT_OK(store->HeartbeatSync(Replica("old", kNow)));
  ASSERT_OK(store->HeartbeatSync(Replica("r1", kNow)));
  ReplicaRecord later = Replica("r1", kNow + 5000);
  later.started_unix_ms = kNow + 5000;
  ASSERT_OK(store->HeartbeatSync(later));
  auto replicas = store->ListReplicas();
  ASSERT_TRUE(replicas.ok());
  ASSERT_EQ(replicas->size(), 2u);
  EXPECT_EQ((*replicas)[1].replica_id, "r1");
  EXPECT_EQ((*replicas)[1].started_unix_ms, kNow);
  EXPECT_EQ((*replicas)[1].heartbeat_unix_ms, kNow + 5000);
  EXPECT_EQ((*replicas)[1].expires_unix_ms, kNow + 15'000);
  // A day and a bit later, "old" (never heard of again) is forgotten.
  ASSERT_OK(store->HeartbeatSync(Replica("r1", kNow + 86'400'000 + 20'000)));
  replicas = store->ListReplicas();
  ASSERT_EQ(replicas->size(), 1u);
  EXPECT_EQ((*replicas)[0].replica_id, "r1");
  ReplicaRecord bad = Replica("r1", kNow);
  bad.expires_unix_ms = kNow - 1;
  EXPECT_EQ(store->HeartbeatSync(bad).code(), StatusCode::kInvalidArgument);
}

// Two stores on one database, as two replicas: for every session exactly one
// of two simultaneous acquisitions wins, the other is told who holds it.
TEST_P(StoreTest, TwoStoresRacingForALeaseGrantItOnce) {
  std::unique_ptr<Store> a = OpenStore();
  std::unique_ptr<Store> b = OpenStore();
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  const int64_t now = 1'800'000'000'000;
  ASSERT_OK(a->HeartbeatSync(Replica("ra", now)));
  ASSERT_OK(b->HeartbeatSync(Replica("rb", now)));
  constexpr int kSessions = 40;
  for (int i = 0; i < kSessions; ++i) {
    ASSERT_OK(a->CreateSessionSync(NewSession("race-" + std::to_string(i))));
  }
  std::atomic<int> granted{0}, held{0}, other{0};
  auto run = [&](Store* store, const std::string& replica) {
    for (int i = 0; i < kSessions; ++i) {
      auto r = store->AcquireLeaseSync("race-" + std::to_string(i), replica, now + 1);
      if (r.ok()) {
        ++granted;
        if (r->token != 1) ++other;
      } else if (IsLeaseHeld(r.status())) {
        ++held;
      } else {
        ++other;
        ADD_FAILURE() << r.status().ToString();
      }
    }
  };
  std::thread ta(run, a.get(), "ra"), tb(run, b.get(), "rb");
  ta.join();
  tb.join();
  EXPECT_EQ(granted.load(), kSessions);
  EXPECT_EQ(held.load(), kSessions);
  EXPECT_EQ(other.load(), 0);
  for (int i = 0; i < kSessions; ++i) {
    auto s = a->LoadSession("race-" + std::to_string(i));
    ASSERT_TRUE(s.ok());
    EXPECT_EQ(s->lease_token, 1);
    EXPECT_TRUE(s->lease_holder == "ra" || s->lease_holder == "rb");
  }
}

TEST_P(StoreTest, SnapshotsKeepTheLatestAreFencedAndGoWithTheSession) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  SessionRecord record = NewSession("s1");
  record.lease_holder = "r1";
  ASSERT_OK(store->CreateSessionSync(record));
  auto none = store->LoadSnapshot("s1");
  ASSERT_TRUE(none.ok()) << none.status().ToString();
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(store->LoadSnapshot("nope").status().code(), StatusCode::kNotFound);
  ASSERT_OK(FencedAppend(*store, "s1", 1, 1));
  ASSERT_OK(FencedAppend(*store, "s1", 2, 1));
  // Not beyond the stored batches.
  EXPECT_EQ(store->SaveSnapshotSync("s1", 3, 1, "x").code(), StatusCode::kFailedPrecondition);
  const std::string state("\x00\x01\xffstate", 8);
  ASSERT_OK(store->SaveSnapshotSync("s1", 2, 1, state));
  ASSERT_OK(store->SaveSnapshotSync("s1", 1, 1, "older"));  // kept: the later one
  auto kept = store->LoadSnapshot("s1");
  ASSERT_TRUE(kept.ok() && kept->has_value());
  EXPECT_EQ((*kept)->sequence, 2);
  EXPECT_EQ((*kept)->lease_token, 1);
  EXPECT_EQ((*kept)->state, state);
  EXPECT_GT((*kept)->created_unix_ms, 0);
  // Fenced like the batches.
  ASSERT_OK(store->HeartbeatSync(Replica("r2", 1)));
  auto grant = store->AcquireLeaseSync("s1", "r2", 2);  // r1 has no heartbeat row
  ASSERT_TRUE(grant.ok()) << grant.status().ToString();
  ASSERT_OK(FencedAppend(*store, "s1", 3, grant->token));
  EXPECT_TRUE(IsLeaseLost(store->SaveSnapshotSync("s1", 3, 1, "stale")));
  ASSERT_OK(store->SaveSnapshotSync("s1", 3, grant->token, "new"));
  EXPECT_EQ((*store->LoadSnapshot("s1"))->state, "new");
  EXPECT_EQ(store->SaveSnapshotSync("nope", 1, 0, "x").code(), StatusCode::kNotFound);
  ASSERT_OK(store->DeleteSessionSync("s1"));
  EXPECT_EQ(store->LoadSnapshot("s1").status().code(), StatusCode::kNotFound);
  if (!postgres()) {
    core::StatusOr<Database> db = Database::Open(Path());
    ASSERT_TRUE(db.ok());
    EXPECT_EQ(CountRows(*db, "SELECT COUNT(*) FROM session_snapshots"), 0);
  }
}

// ---------------------------------------------------------------------------
// Durability

// The child appends batches as fast as it can and writes each acknowledged
// sequence to a pipe from the callback; the parent SIGKILLs it mid-stream and
// reopens the file. Every acknowledged batch must be there, complete.
TEST_P(StoreTest, AcknowledgedBatchesSurviveSigkill) {
  constexpr int kPoints = 7;
  constexpr int64_t kAcksBeforeKill = 400;
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const std::string path = StorePath();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    StoreOptions options;
    options.path = path;
    core::StatusOr<std::unique_ptr<Store>> opened = Store::Open(options);
    if (!opened.ok()) _exit(2);
    Store& store = **opened;
    if (!store.CreateSessionSync(NewSession("victim")).ok()) _exit(3);
    std::atomic<int64_t> acked{0};
    const int fd = fds[1];
    for (int64_t seq = 1;; ++seq) {
      while (seq - acked.load() > 64) std::this_thread::sleep_for(std::chrono::microseconds(50));
      store.AppendBatch("victim", seq, std::string(200, 'r'), Points(seq, kPoints), seq, seq,
                        [&acked, fd, seq](Status s) {
                          if (!s.ok()) _exit(4);
                          if (write(fd, &seq, sizeof(seq)) != sizeof(seq)) _exit(5);
                          acked = seq;
                        });
    }
  }
  close(fds[1]);
  int64_t max_acked = 0;
  int64_t acks = 0;
  bool killed = false;
  while (true) {
    pollfd p{fds[0], POLLIN, 0};
    const int ready = poll(&p, 1, 30000);
    ASSERT_GT(ready, 0) << "child stopped acknowledging";
    int64_t seq = 0;
    const ssize_t n = read(fds[0], &seq, sizeof(seq));
    if (n == 0) break;  // the child is gone and its end closed
    ASSERT_EQ(n, static_cast<ssize_t>(sizeof(seq)));
    EXPECT_EQ(seq, max_acked + 1);  // acknowledged in order
    max_acked = std::max(max_acked, seq);
    if (++acks == kAcksBeforeKill && !killed) {
      ASSERT_EQ(kill(pid, SIGKILL), 0);
      killed = true;
    }
  }
  close(fds[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "child exited with " << WEXITSTATUS(status);
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
  ASSERT_GE(max_acked, kAcksBeforeKill);

  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  core::StatusOr<SessionRecord> s = store->LoadSession("victim");
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_GE(s->last_sequence, max_acked);  // later batches may have committed unacknowledged
  EXPECT_EQ(s->point_count, s->last_sequence * kPoints);
  core::StatusOr<std::vector<BatchRow>> batches = store->LoadBatches("victim");
  ASSERT_TRUE(batches.ok());
  ASSERT_EQ(static_cast<int64_t>(batches->size()), s->last_sequence);
  for (size_t i = 0; i < batches->size(); ++i) {
    ASSERT_EQ((*batches)[i].sequence, static_cast<int64_t>(i) + 1);
    ASSERT_EQ((*batches)[i].payload.size(), 200u);
  }
  core::StatusOr<std::vector<TrackPointRow>> track = store->LoadTrack("victim");
  ASSERT_TRUE(track.ok());
  ASSERT_EQ(static_cast<int64_t>(track->size()), s->point_count);
  std::map<int64_t, int> per_batch;
  for (size_t i = 0; i < track->size(); ++i) {
    ASSERT_EQ((*track)[i].seq, static_cast<int64_t>(i));
    ++per_batch[(*track)[i].batch_sequence];
  }
  for (const auto& [seq, count] : per_batch) EXPECT_EQ(count, kPoints) << "batch " << seq;
  // The database is intact and still writable.
  if (!postgres()) {
    core::StatusOr<Database> db = Database::Open(Path());
    ASSERT_TRUE(db.ok());
    core::StatusOr<Statement> check = db->Prepare("PRAGMA integrity_check");
    ASSERT_TRUE(check.ok() && *check->Step());
    EXPECT_EQ(check->ColumnText(0), "ok");
  }
  EXPECT_OK(Append(*store, "victim", s->last_sequence + 1, 1));
}

// ---------------------------------------------------------------------------
// PostgreSQL specifics

// A query's single int8 (or count) on a connection of the test's own.
int64_t PgScalar(pg::Connection& c, const std::string& sql) {
  core::StatusOr<pg::Result> r = c.QueryOnce(sql);
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  if (!r.ok() || r->rows() != 1 || r->IsNull(0, 0)) return -1;
  return r->Int64(0, 0);
}

TEST(PostgresUriTest, SelectsTheBackendAndHidesThePassword) {
  EXPECT_TRUE(IsPostgresUri("postgresql://db.example/seamnav"));
  EXPECT_TRUE(IsPostgresUri("postgres:///seamnav?host=/run/postgresql"));
  EXPECT_FALSE(IsPostgresUri("/var/lib/seamnav/seamnav.db"));
  EXPECT_FALSE(IsPostgresUri("postgresql.db"));
  EXPECT_FALSE(IsPostgresUri(":memory:"));
  EXPECT_EQ(DescribeStorePath("postgresql://app:s3cret@db:5432/seamnav?sslmode=require"),
            "postgresql://app:***@db:5432/seamnav?sslmode=require");
  EXPECT_EQ(DescribeStorePath("postgresql://db/seamnav?user=app&password=s3cret&x=1"),
            "postgresql://db/seamnav?user=app&password=***&x=1");
  EXPECT_EQ(DescribeStorePath("postgresql://app@db/seamnav"), "postgresql://app@db/seamnav");
  EXPECT_EQ(DescribeStorePath("/tmp/a:b@c.db"), "/tmp/a:b@c.db");
}

// Needs no server: libpq refuses the URI before connecting.
TEST(PostgresUriTest, MalformedUriIsInvalidArgumentNamingTheProblem) {
  StoreOptions options;
  options.path = "postgresql://app:s3cret@localhost/seamnav?no_such_option=1";
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kInvalidArgument) << store.status().ToString();
  EXPECT_NE(store.status().message().find("no_such_option"), std::string::npos)
      << store.status().message();
  EXPECT_EQ(store.status().message().find("s3cret"), std::string::npos) << store.status().message();
}

// Needs no server either: nothing listens in an empty directory.
TEST_F(TempDirTest, PostgresConnectionRefusedIsUnavailable) {
  StoreOptions options;
  options.path = "postgresql://app:s3cret@/seamnav?host=" + dir_ + "&connect_timeout=5";
  const auto start = std::chrono::steady_clock::now();
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_EQ(store.status().code(), StatusCode::kUnavailable) << store.status().ToString();
  const std::string& message = store.status().message();
  EXPECT_NE(message.find("connecting to PostgreSQL database \"seamnav\""), std::string::npos)
      << message;
  EXPECT_NE(message.find(dir_), std::string::npos) << message;  // where it tried
  EXPECT_EQ(message.find("s3cret"), std::string::npos) << message;
}

TEST_F(PostgresStoreTest, UnknownDatabaseIsUnavailableNamingIt) {
  StoreOptions options;
  options.path = postgres_->Uri("no_such_database");
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kUnavailable) << store.status().ToString();
  EXPECT_NE(store.status().message().find("\"no_such_database\" does not exist"), std::string::npos)
      << store.status().message();
}

TEST_F(PostgresStoreTest, FreshDatabaseIsMigratedAndReopenIsIdempotent) {
  {
    std::unique_ptr<Store> store = OpenStore();
    ASSERT_NE(store, nullptr);
    ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  }
  core::StatusOr<pg::Connection> c = pg::Connection::Open(uri_, "test");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(PostgresMigrations().size(), Migrations().size());  // the same numbering
  EXPECT_EQ(*PostgresSchemaVersion(*c), LatestSchemaVersion());
  for (const char* table : {"buildings", "levels", "rooms", "doors", "corridors", "devices",
                            "sessions", "raw_batches", "track_points", "track_points_by_time"}) {
    EXPECT_EQ(
        PgScalar(*c, std::string("SELECT count(*) FROM pg_class WHERE relname = '") + table + "'"),
        1)
        << table;
  }
  for (int i = 0; i < 2; ++i) {
    std::unique_ptr<Store> reopened = OpenStore();  // migrations are not re-run
    ASSERT_NE(reopened, nullptr);
    core::StatusOr<SessionRecord> s1 = reopened->LoadSession("s1");
    ASSERT_TRUE(s1.ok()) << s1.status().ToString();
    EXPECT_EQ(s1->device_id, "phone-1");
  }
  EXPECT_EQ(PgScalar(*c, "SELECT count(*) FROM schema_version"), 1);
  EXPECT_EQ(*PostgresSchemaVersion(*c), LatestSchemaVersion());
}

TEST_F(PostgresStoreTest, ConcurrentOpensOfAFreshDatabaseMigrateOnce) {
  constexpr int kOpeners = 4;
  std::vector<std::unique_ptr<Store>> stores(kOpeners);
  std::vector<std::thread> threads;
  for (int i = 0; i < kOpeners; ++i) {
    threads.emplace_back([&, i] {
      StoreOptions options;
      options.path = uri_;
      options.read_connections = 1;
      core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
      EXPECT_TRUE(store.ok()) << store.status().ToString();
      if (store.ok()) stores[i] = std::move(store).value();
    });
  }
  for (std::thread& t : threads) t.join();
  for (const auto& store : stores) ASSERT_NE(store, nullptr);
  ASSERT_OK(stores[0]->CreateSessionSync(NewSession("s1")));
  EXPECT_TRUE(stores[3]->LoadSession("s1").ok());
}

TEST_F(PostgresStoreTest, MigrationsApplyInOrderAndOnlyOnce) {
  core::StatusOr<pg::Connection> c = pg::Connection::Open(uri_, "test");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  const Migration v1[] = {{1, "CREATE TABLE a (x BIGINT)"}};
  const Migration v2[] = {{1, "CREATE TABLE a (x BIGINT)"},
                          {2, "CREATE TABLE b (y BIGINT); INSERT INTO a VALUES (7)"}};
  EXPECT_EQ(*PostgresSchemaVersion(*c), 0);
  ASSERT_OK(MigratePostgres(*c, v1));
  EXPECT_EQ(*PostgresSchemaVersion(*c), 1);
  ASSERT_OK(MigratePostgres(*c, v1));  // "CREATE TABLE a" would fail if re-run
  ASSERT_OK(MigratePostgres(*c, v2));
  EXPECT_EQ(*PostgresSchemaVersion(*c), 2);
  ASSERT_OK(MigratePostgres(*c, v2));
  EXPECT_EQ(PgScalar(*c, "SELECT count(*) FROM a"), 1);

  Status older = MigratePostgres(*c, v1);
  EXPECT_EQ(older.code(), StatusCode::kFailedPrecondition) << older.ToString();
  EXPECT_NE(older.message().find("newer"), std::string::npos) << older.message();

  const Migration gap[] = {{1, "SELECT 1"}, {3, "SELECT 1"}};
  EXPECT_EQ(MigratePostgres(*c, gap).code(), StatusCode::kInvalidArgument);

  // A failing migration leaves the previous version and nothing of itself.
  const Migration broken[] = {
      v2[0], v2[1], {3, "CREATE TABLE c (z BIGINT); INSERT INTO nowhere VALUES (1)"}};
  Status s = MigratePostgres(*c, broken);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("schema migration 3"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("\"nowhere\" does not exist"), std::string::npos) << s.message();
  EXPECT_EQ(*PostgresSchemaVersion(*c), 2);
  EXPECT_FALSE(c->InTransaction());
  EXPECT_EQ(PgScalar(*c, "SELECT count(*) FROM pg_class WHERE relname = 'c'"), 0);
}

TEST_F(PostgresStoreTest, StoreRefusesNewerSchema) {
  { ASSERT_NE(OpenStore(), nullptr); }
  ASSERT_OK(postgres_->Exec(dbname_, "UPDATE schema_version SET version = 99"));
  StoreOptions options;
  options.path = uri_;
  core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(store.status().message().find("99"), std::string::npos) << store.status().message();
  EXPECT_NE(store.status().message().find(dbname_), std::string::npos) << store.status().message();
}

// Waits (up to 20 s) until `sql` returns a count > 0.
bool WaitForCount(pg::Connection& c, const std::string& sql) {
  for (int i = 0; i < 2000; ++i) {
    if (PgScalar(c, sql) > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// The store's connections as pg_stat_activity shows them.
std::string Backends(const std::string& dbname, const std::string& application_name) {
  return "FROM pg_stat_activity WHERE datname = '" + dbname + "' AND application_name = '" +
         application_name + "'";
}

// A writer connection that died while idle (server restart, a proxy's idle
// timeout) is replaced before the next transaction: the write succeeds.
TEST_F(PostgresStoreTest, WriterReconnectsAfterItsConnectionWasKilled) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(Append(*store, "s1", 1, 3));
  core::StatusOr<pg::Connection> admin = pg::Connection::Open(uri_, "test");
  ASSERT_TRUE(admin.ok());
  const std::string writers = Backends(dbname_, "seamnav writer");
  ASSERT_EQ(PgScalar(*admin, "SELECT count(*) " + writers), 1);
  ASSERT_EQ(PgScalar(*admin, "SELECT count(*) FROM (SELECT pg_terminate_backend(pid) " + writers +
                                 ") AS t"),
            1);
  ASSERT_OK(Append(*store, "s1", 2, 3));
  // Reads reconnect too.
  ASSERT_EQ(PgScalar(*admin, "SELECT count(*) FROM (SELECT pg_terminate_backend(pid) " +
                                 Backends(dbname_, "seamnav reader") + ") AS t"),
            2);
  core::StatusOr<SessionRecord> s1 = store->LoadSession("s1");
  ASSERT_TRUE(s1.ok()) << s1.status().ToString();
  EXPECT_EQ(s1->last_sequence, 2);
  EXPECT_EQ(store->LoadTrack("s1")->size(), 6u);
}

// The writer's connection is killed while a transaction waits on a row lock
// another client holds: the callback still comes (no hang), the operations
// of the lost transaction are retried alone on a new connection, and the
// batch is stored once.
TEST_F(PostgresStoreTest, ConnectionKilledMidTransactionIsReportedThroughTheCallback) {
  StoreOptions options;
  options.busy_timeout = std::chrono::seconds(30);  // the lock wait ends by the kill
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(store->CreateSessionSync(NewSession("s2")));
  core::StatusOr<pg::Connection> locker = pg::Connection::Open(uri_, "test locker");
  ASSERT_TRUE(locker.ok());
  ASSERT_OK(locker->Exec("BEGIN; SELECT 1 FROM sessions WHERE session_id = 's1' FOR UPDATE"));

  std::promise<Status> s2_done;
  std::promise<Status> s1_done;
  store->AppendBatch("s2", 1, "b", Points(1, 2), 0, 0, [&](Status s) { s2_done.set_value(s); });
  store->AppendBatch("s1", 1, "b", Points(1, 2), 0, 0, [&](Status s) { s1_done.set_value(s); });
  core::StatusOr<pg::Connection> admin = pg::Connection::Open(uri_, "test");
  ASSERT_TRUE(admin.ok());
  const std::string writers = Backends(dbname_, "seamnav writer");
  ASSERT_TRUE(WaitForCount(*admin, "SELECT count(*) " + writers + " AND wait_event_type = 'Lock'"))
      << "the writer never waited for the lock";
  ASSERT_EQ(PgScalar(*admin, "SELECT count(*) FROM (SELECT pg_terminate_backend(pid) " + writers +
                                 ") AS t"),
            1);
  // The retry of s1 waits for the lock again: release it.
  ASSERT_TRUE(WaitForCount(*admin, "SELECT count(*) " + writers + " AND wait_event_type = 'Lock'"));
  ASSERT_OK(locker->Exec("ROLLBACK"));

  std::future<Status> s1_future = s1_done.get_future();
  ASSERT_EQ(s1_future.wait_for(std::chrono::seconds(30)), std::future_status::ready);
  EXPECT_OK(s1_future.get());
  EXPECT_OK(s2_done.get_future().get());
  EXPECT_GE(store->stats().retried_ops, 1u);
  EXPECT_EQ(store->LoadSession("s1")->point_count, 2);
  EXPECT_EQ(store->LoadSession("s2")->point_count, 2);
  EXPECT_EQ(store->LoadBatches("s1")->size(), 1u);
}

// With the server gone, writes fail through their callbacks and reads
// return, both UNAVAILABLE, instead of hanging; once it is back, the store
// carries on without being reopened.
TEST_F(PostgresStoreTest, ServerDownIsUnavailableAndTheStoreRecovers) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  ASSERT_OK(store->CreateSessionSync(NewSession("s1")));
  ASSERT_OK(Append(*store, "s1", 1, 3));
  ASSERT_OK(postgres_->Stop(/*immediate=*/false));
  const Status write = Append(*store, "s1", 2, 3);
  EXPECT_EQ(write.code(), StatusCode::kUnavailable) << write.ToString();
  const core::StatusOr<SessionRecord> read = store->LoadSession("s1");
  EXPECT_EQ(read.status().code(), StatusCode::kUnavailable) << read.status().ToString();
  ASSERT_OK(postgres_->Restart());
  ASSERT_OK(Append(*store, "s1", 2, 3));
  core::StatusOr<SessionRecord> s1 = store->LoadSession("s1");
  ASSERT_TRUE(s1.ok()) << s1.status().ToString();
  EXPECT_EQ(s1->last_sequence, 2);
  EXPECT_EQ(s1->point_count, 6);
}

// A deferred constraint fails the COMMIT itself, after every op's savepoint
// was released: nothing of the transaction is stored, so each op runs again
// in a transaction of its own and only the one that breaks the constraint
// fails.
TEST_F(PostgresStoreTest, FailedCommitRetriesEachOpAlone) {
  StoreOptions options;
  options.max_batch_delay = std::chrono::seconds(30);  // one transaction for everything queued
  std::unique_ptr<Store> store = OpenStore(options);
  ASSERT_NE(store, nullptr);
  ASSERT_OK(postgres_->Exec(dbname_,
                            "ALTER TABLE devices ADD CONSTRAINT one_step_length UNIQUE "
                            "(step_length_m) DEFERRABLE INITIALLY DEFERRED"));
  auto device = [](const std::string& id, double step_length_m) {
    DeviceRecord d;
    d.device_id = id;
    d.step_length_m = step_length_m;
    return d;
  };
  WriterGate gate;
  store->CreateSession(NewSession("gate"), gate.Blocker());
  gate.WaitEntered();
  const uint64_t transactions_before = store->stats().transactions;
  std::vector<std::optional<Status>> results(3);
  auto record = [&](size_t i) { return [&results, i](Status s) { results[i] = std::move(s); }; };
  store->SaveDevice(device("a", 0.70), record(0));
  store->SaveDevice(device("b", 0.70), record(1));  // the same step length: COMMIT fails
  store->CreateSession(NewSession("s1"), record(2));
  gate.Release();
  ASSERT_OK(store->Flush());

  for (const auto& r : results) ASSERT_TRUE(r.has_value());
  EXPECT_OK(*results[0]);
  EXPECT_EQ(results[1]->code(), StatusCode::kFailedPrecondition) << results[1]->ToString();
  EXPECT_NE(results[1]->message().find("one_step_length"), std::string::npos)
      << results[1]->message();
  EXPECT_OK(*results[2]);
  EXPECT_EQ(store->stats().retried_ops, 3u);
  EXPECT_EQ(store->stats().transactions, transactions_before + 2);  // a and s1, alone
  EXPECT_TRUE(store->LoadDevice("a")->has_value());
  EXPECT_FALSE(store->LoadDevice("b")->has_value());
  EXPECT_TRUE(store->LoadSession("s1").ok());
}

// Text that PostgreSQL's TEXT cannot hold is refused, not altered.
TEST_F(PostgresStoreTest, TextThatIsNotUtf8IsInvalidArgument) {
  std::unique_ptr<Store> store = OpenStore();
  ASSERT_NE(store, nullptr);
  const Status s =
      store->CreateSessionSync(NewSession("bad\xff"
                                          "id"));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_OK(store->CreateSessionSync(NewSession("gut-\xc3\xa4")));  // valid UTF-8 is fine
  EXPECT_TRUE(store->LoadSession("gut-\xc3\xa4").ok());
}

}  // namespace
}  // namespace seamnav::storage
