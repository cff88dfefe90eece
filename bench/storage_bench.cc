// The store's write path on each backend: AppendBatch of service-sized
// batches (5 KB raw payload, 2 track points of 100 B; one batch is one
// walker-second) through Store::Open, on an SQLite file and on a private
// PostgreSQL server (tests/util/postgres_server.h; skipped with the reason
// where it cannot start). Both with their defaults: SQLite WAL +
// synchronous=NORMAL, PostgreSQL synchronous_commit=on with fsync.
//   BM_AppendBatchQueued: 1,000 batches over 50 sessions queued at once,
//     then Flush: the writer's throughput when it can group commits.
//   BM_AppendBatchSync: one batch, wait for its commit, the next: the
//     latency of a commit when nothing else is queued.
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "server/storage/store.h"
#include "tests/util/postgres_server.h"

namespace seamnav::storage {
namespace {

constexpr int kSessions = 50;

// A store on a fresh database of the backend (0 SQLite, 1 PostgreSQL); the
// directory or database goes with it.
class Fixture {
 public:
  explicit Fixture(int backend) {
    char pattern[] = "/tmp/seamnav_storage_bench_XXXXXX";
    dir_ = mkdtemp(pattern);
    StoreOptions options;
    if (backend == 0) {
      options.path = dir_ + "/bench.db";
    } else {
      server_ = seamnav::testing::SharedPostgresServer(&why_not_);
      if (server_ == nullptr) return;
      static int counter = 0;
      dbname_ = "seamnav_bench_" + std::to_string(getpid()) + "_" + std::to_string(++counter);
      core::StatusOr<std::string> uri = server_->CreateDatabase(dbname_);
      if (!uri.ok()) {
        why_not_ = uri.status().ToString();
        return;
      }
      options.path = *uri;
    }
    core::StatusOr<std::unique_ptr<Store>> store = Store::Open(options);
    if (!store.ok()) {
      why_not_ = store.status().ToString();
      return;
    }
    store_ = std::move(store).value();
    for (int i = 0; i < kSessions; ++i) {
      SessionRecord s;
      s.session_id = "bench-" + std::to_string(i);
      s.device_id = "phone-" + std::to_string(i);
      s.open_request = std::string(200, 'o');
      s.initial_state = std::string(100, 'i');
      if (core::Status st = store_->CreateSessionSync(s); !st.ok()) {
        why_not_ = st.ToString();
        store_.reset();
        return;
      }
    }
  }
  ~Fixture() {
    store_.reset();
    if (server_ != nullptr && !dbname_.empty()) (void)server_->DropDatabase(dbname_);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }

  Store* store() { return store_.get(); }
  const std::string& why_not() const { return why_not_; }

  // The next batch of session `i`.
  void Append(int i, Callback done) {
    const int64_t seq = ++sequence_[i];
    std::vector<TrackPointRow> points(2);
    for (size_t k = 0; k < points.size(); ++k) {
      points[k].t_ns = seq * 1'000'000'000 + static_cast<int64_t>(k) * 500'000'000;
      points[k].lat_deg = 49.448;
      points[k].lon_deg = 11.076;
      points[k].floor = 0;
      points[k].payload = std::string(100, 'p');
    }
    store_->AppendBatch("bench-" + std::to_string(i), seq, std::string(5000, 'r'),
                        std::move(points), seq * 1'000'000'000, seq * 1'000'000'000 + 999'000'000,
                        std::move(done));
  }

 private:
  std::string dir_;
  seamnav::testing::PostgresServer* server_ = nullptr;
  std::string dbname_;
  std::string why_not_;
  std::unique_ptr<Store> store_;
  int64_t sequence_[kSessions] = {};
};

const char* Name(int backend) { return backend == 0 ? "SQLite" : "PostgreSQL"; }

void BM_AppendBatchQueued(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)));
  state.SetLabel(Name(static_cast<int>(state.range(0))));
  if (f.store() == nullptr) {
    state.SkipWithError(f.why_not().c_str());
    return;
  }
  constexpr int kBatches = 1000;
  std::atomic<int> failed{0};
  const StoreStats before = f.store()->stats();
  for (auto _ : state) {
    for (int b = 0; b < kBatches; ++b) {
      f.Append(b % kSessions, [&](core::Status s) { failed += !s.ok(); });
    }
    (void)f.store()->Flush();
  }
  if (failed.load() > 0) state.SkipWithError("appends failed");
  const StoreStats after = f.store()->stats();
  state.SetItemsProcessed(state.iterations() * kBatches);
  state.counters["ops_per_txn"] =
      static_cast<double>(after.ops_ok - before.ops_ok) /
      static_cast<double>(std::max<uint64_t>(1, after.transactions - before.transactions));
}
BENCHMARK(BM_AppendBatchQueued)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AppendBatchSync(benchmark::State& state) {
  Fixture f(static_cast<int>(state.range(0)));
  state.SetLabel(Name(static_cast<int>(state.range(0))));
  if (f.store() == nullptr) {
    state.SkipWithError(f.why_not().c_str());
    return;
  }
  int i = 0;
  for (auto _ : state) {
    std::promise<core::Status> done;
    f.Append(i++ % kSessions, [&](core::Status s) { done.set_value(s); });
    if (!done.get_future().get().ok()) {
      state.SkipWithError("append failed");
      break;
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AppendBatchSync)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace seamnav::storage

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  seamnav::testing::StopSharedPostgresServer();
  return 0;
}
