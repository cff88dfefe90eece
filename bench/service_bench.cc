// The service's per-session costs (Google Benchmark).
//   build/bench/seamnav_service_bench
//
// BM_SessionEngineMemory: heap held by one session's navigation state (a
//   session::SessionEngine: the navigator, its filters and detectors, the batch
//   decoder) after a minute of 50 Hz batches; the counter is KiB per
//   session, measured with mallinfo2 over 200 sessions.
// BM_SessionEngineBatch: one 1 s batch (50 Hz accelerometer, gyroscope and
//   magnetometer, a GNSS fix) decoded and navigated; items are IMU samples.
// BM_StoreBatch/0: a 1 s batch of the simulated phone (every stream the
//   load generator sends) serialized as protobuf, as batches were stored
//   before; /1 packed (wire::PackBatch), as they are stored now. Counter:
//   bytes per batch.
// BM_LoadBatch: a packed batch read back (wire::UnpackBatch).
// BM_GetTrackOneHour: Tracks.GetTrack over loopback gRPC for a session that
//   walked one hour (3600 one-second batches streamed through a real
//   in-process server into a real SQLite file, then read back whole).
#include <malloc.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "client/client.h"
#include "client/sim_batches.h"
#include "proto/wire/batch_pack.h"
#include "server/server.h"
#include "session/session_engine.h"

namespace seamnav {
namespace {

const client::SimulatedWalk& Walk() {
  static const client::SimulatedWalk w = [] {
    auto walk = client::SimulateWalk("outdoor_loop", 1, 1'000'000'000);
    if (!walk.ok()) std::abort();
    return std::move(walk).value();
  }();
  return w;
}

size_t HeapInUse() { return mallinfo2().uordblks; }

std::unique_ptr<session::SessionEngine> NewEngine() {
  session::SessionParams params;
  v1::OpenSession open;
  open.set_device_id("bench");
  *open.mutable_start() = Walk().start;
  if (!session::ParamsFromOpen(open, &params).ok()) std::abort();
  auto engine = session::SessionEngine::Create(std::move(params));
  if (!engine.ok()) std::abort();
  return std::move(engine).value();
}

void BM_SessionEngineMemory(benchmark::State& state) {
  const int sessions = 200;
  const int batches = 60;
  double kib = 0.0;
  Walk();  // the shared walk is not a session's
  for (auto _ : state) {
    const size_t before = HeapInUse();
    std::vector<std::unique_ptr<session::SessionEngine>> engines;
    engines.reserve(sessions);
    v1::BatchUpdate update;
    for (int i = 0; i < sessions; ++i) {
      engines.push_back(NewEngine());
      for (int k = 0; k < batches; ++k) {
        update.Clear();
        if (!engines.back()->Apply(client::RepeatedBatch(Walk().batches, k), &update).ok()) {
          std::abort();
        }
      }
    }
    update.Clear();
    const size_t after = HeapInUse();
    kib = static_cast<double>(after - before) / 1024.0 / sessions;
    benchmark::DoNotOptimize(engines.data());
  }
  state.counters["KiB_per_session"] = kib;
}
BENCHMARK(BM_SessionEngineMemory)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_SessionEngineBatch(benchmark::State& state) {
  auto engine = NewEngine();
  std::vector<v1::SensorBatch> batches;
  for (uint64_t k = 0; k < 600; ++k) batches.push_back(client::RepeatedBatch(Walk().batches, k));
  int64_t samples = 0;
  for (const auto& b : batches) samples += b.accel_mps2().dt_ns_size();
  v1::BatchUpdate update;
  uint64_t k = 0;
  for (auto _ : state) {
    // Keep the times increasing: after the prepared ten minutes, a fresh
    // engine (outside the timing) takes them again.
    if (k == batches.size()) {
      state.PauseTiming();
      engine = NewEngine();
      k = 0;
      state.ResumeTiming();
    }
    update.Clear();
    benchmark::DoNotOptimize(engine->Apply(batches[k++], &update).ok());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * 3 * samples /
                          static_cast<int64_t>(batches.size()));
}
BENCHMARK(BM_SessionEngineBatch)->Unit(benchmark::kMicrosecond);

void BM_StoreBatch(benchmark::State& state) {
  const bool packed = state.range(0) == 1;
  std::vector<v1::SensorBatch> batches;
  for (uint64_t k = 0; k < 60; ++k) batches.push_back(client::RepeatedBatch(Walk().batches, k));
  size_t bytes = 0, k = 0;
  for (auto _ : state) {
    const v1::SensorBatch& b = batches[k++ % batches.size()];
    std::string out = packed ? wire::PackBatch(b) : b.SerializeAsString();
    bytes += out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_StoreBatch)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// A stored batch read back (wire::UnpackBatch of BM_StoreBatch/1's packed
// batches), as a session resumed or replayed from storage reads each.
void BM_LoadBatch(benchmark::State& state) {
  std::vector<std::string> packed;
  for (uint64_t k = 0; k < 60; ++k) {
    packed.push_back(wire::PackBatch(client::RepeatedBatch(Walk().batches, k)));
  }
  v1::SensorBatch out;
  size_t k = 0;
  for (auto _ : state) {
    if (!wire::UnpackBatch(packed[k++ % packed.size()], &out).ok()) std::abort();
    benchmark::DoNotOptimize(out.accel_mps2().x_size());
  }
}
BENCHMARK(BM_LoadBatch)->Unit(benchmark::kMicrosecond);

// A server with one stored one-hour session, started once.
struct HourSession {
  std::filesystem::path dir;
  std::unique_ptr<server::Server> server;
  std::shared_ptr<grpc::Channel> channel;
  std::string session_id;
  int64_t points = 0;
};

HourSession* g_hour = nullptr;

HourSession& Hour() {
  static HourSession* h = [] {
    auto* s = new HourSession;
    s->dir = std::filesystem::temp_directory_path() /
             ("seamnav_service_bench_" + std::to_string(::getpid()));
    std::filesystem::create_directories(s->dir);
    server::ServerOptions o;
    o.listen_address = "127.0.0.1:0";
    o.db_path = (s->dir / "bench.db").string();
    o.ocr = false;
    auto started = server::Server::Start(o);
    if (!started.ok()) std::abort();
    s->server = std::move(started).value();
    s->channel = client::Connect("127.0.0.1:" + std::to_string(s->server->port()));
    v1::OpenSession open;
    open.set_device_id("bench-hour");
    *open.mutable_start() = Walk().start;
    auto stream = client::SessionStream::Open(s->channel, open);
    if (!stream.ok()) std::abort();
    (*stream)->set_on_update([s](const v1::BatchUpdate& u) { s->points += u.points_size(); });
    for (uint64_t k = 0; k < 3600; ++k) {
      if (!(*stream)->Send(client::RepeatedBatch(Walk().batches, k)).ok()) std::abort();
    }
    if (!(*stream)->Close().ok()) std::abort();
    s->session_id = (*stream)->session_id();
    g_hour = s;
    return s;
  }();
  return *h;
}

void BM_GetTrackOneHour(benchmark::State& state) {
  HourSession& h = Hour();
  v1::GetTrackRequest request;
  request.set_session_id(h.session_id);
  size_t points = 0;
  for (auto _ : state) {
    auto track = client::GetTrack(h.channel, request);
    if (!track.ok()) {
      state.SkipWithError(track.status().ToString().c_str());
      return;
    }
    points = track->size();
  }
  state.counters["points"] = static_cast<double>(points);
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * points));
}
BENCHMARK(BM_GetTrackOneHour)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace seamnav

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (seamnav::g_hour != nullptr) {
    seamnav::g_hour->server->Shutdown();
    std::error_code ec;
    std::filesystem::remove_all(seamnav::g_hour->dir, ec);
  }
  return 0;
}
