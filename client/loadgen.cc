#include "client/loadgen.h"

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <queue>
#include <sstream>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "client/client.h"
#include "client/eval.h"
#include "client/sim_batches.h"
#include "seamnav/v1/navigation.grpc.pb.h"

namespace seamnav::client {
namespace {

using Clock = std::chrono::steady_clock;

struct ProcSample {
  double cpu_s = 0.0;
  double rss_mib = 0.0;
};

ProcSample ReadProc(int pid) {
  ProcSample s;
  if (pid <= 0) return s;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string content((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = content.rfind(')');
  if (close == std::string::npos) return s;
  std::istringstream rest(content.substr(close + 2));
  std::vector<std::string> f;
  std::string tok;
  while (rest >> tok) f.push_back(tok);
  // Fields after "(comm)": state is f[0]; utime is field 14 -> f[11], stime f[12], rss f[21].
  if (f.size() < 22) return s;
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  s.cpu_s = (std::stod(f[11]) + std::stod(f[12])) / tick;
  s.rss_mib = std::stod(f[21]) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
  return s;
}

class Shared {
 public:
  std::mutex mu;
  std::vector<double> latencies_ms;  // steady window only
  std::atomic<int64_t> sent{0}, updates{0}, problems{0}, stream_errors{0}, open_failures{0},
      opened{0}, steady_updates{0};
  Clock::time_point steady_begin, steady_end;
};

class Phone final : public grpc::ClientBidiReactor<v1::NavigateRequest, v1::NavigateResponse> {
 public:
  Phone(v1::Navigation::Stub* stub, Shared* shared, const std::vector<v1::SensorBatch>* walk,
        int index)
      : shared_(shared), walk_(walk), index_(index) {
    stub->async()->Navigate(&context_, this);
    v1::NavigateRequest open;
    open.mutable_open()->set_device_id("loadgen-" + std::to_string(index));
    open.mutable_open()->set_fresh_device(true);
    Enqueue(std::move(open), Clock::time_point{});
    StartRead(&response_);
    AddHold();
    StartCall();
  }

  // Called by the scheduler when the next batch is due.
  void SendNext(Clock::time_point due) {
    v1::NavigateRequest r;
    *r.mutable_batch() = RepeatedBatch(*walk_, next_++);
    shared_->sent++;
    Enqueue(std::move(r), due);
  }

  void Stop() {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return;
    stopping_ = true;
    if (!writing_) StartWritesDone();
  }

  bool opened() const { return opened_.load(); }
  int index() const { return index_; }
  void Await() {
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, [this] { return done_; });
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard<std::mutex> lock(mu_);
    out_.pop_front();
    if (!ok) {
      writing_ = false;
      out_.clear();
      return;
    }
    if (!out_.empty()) {
      StartWrite(&out_.front().request);
    } else {
      writing_ = false;
      if (stopping_) StartWritesDone();
    }
  }

  void OnReadDone(bool ok) override {
    if (!ok) {
      RemoveHold();
      return;
    }
    const auto now = Clock::now();
    if (response_.has_opened()) {
      opened_ = true;
      shared_->opened++;
    } else if (response_.has_update()) {
      const auto& u = response_.update();
      shared_->updates++;
      if (u.has_problem()) shared_->problems++;
      Clock::time_point due;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (!due_.empty()) {
          due = due_.front();
          due_.pop_front();
        }
      }
      if (due >= shared_->steady_begin && due < shared_->steady_end) {
        shared_->steady_updates++;
        const double ms = std::chrono::duration<double, std::milli>(now - due).count();
        std::lock_guard<std::mutex> lock(shared_->mu);
        shared_->latencies_ms.push_back(ms);
      }
    }
    StartRead(&response_);
  }

  void OnDone(const grpc::Status& s) override {
    if (!s.ok()) {
      if (!opened_) {
        shared_->open_failures++;
      } else {
        shared_->stream_errors++;
      }
    }
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    done_cv_.notify_all();
  }

 private:
  struct Out {
    v1::NavigateRequest request;
  };
  void Enqueue(v1::NavigateRequest r, Clock::time_point due) {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_) return;
    if (r.has_batch()) due_.push_back(due);
    out_.push_back(Out{std::move(r)});
    if (!writing_) {
      writing_ = true;
      StartWrite(&out_.front().request);
    }
  }

  grpc::ClientContext context_;
  Shared* shared_;
  const std::vector<v1::SensorBatch>* walk_;
  int index_;
  v1::NavigateResponse response_;
  std::mutex mu_;
  std::condition_variable done_cv_;
  std::deque<Out> out_;
  std::deque<Clock::time_point> due_;
  bool writing_ = false;
  bool stopping_ = false;
  bool done_ = false;
  std::atomic<bool> opened_{false};
  uint64_t next_ = 0;
};

}  // namespace

core::Status LoadgenOptions::Validate() const {
  if (sessions < 1 || sessions > 100'000)
    return core::InvalidArgument("--sessions must be in [1, 100000]");
  if (connections < 1 || connections > 1024) {
    return core::InvalidArgument("--connections must be in [1, 1024]");
  }
  if (!(imu_hz >= 1 && imu_hz <= 1000))
    return core::InvalidArgument("--imu-hz must be in [1, 1000]");
  if (!(batch_hz > 0 && batch_hz <= 100))
    return core::InvalidArgument("--batch-hz must be in (0, 100]");
  if (!(duration_s > 0 && duration_s <= 86400)) {
    return core::InvalidArgument("--duration must be in (0, 86400] s");
  }
  if (!(ramp_s >= 0 && ramp_s < 3600))
    return core::InvalidArgument("--ramp must be in [0, 3600) s");
  return core::Status::Ok();
}

std::string LoadgenReport::Format() const {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "sessions opened %d (failed %d); batches sent %lld, updates %lld, refused %lld, "
                "stream errors %lld, unanswered %lld\n"
                "steady window %.1f s: %.0f updates/s; batch-to-update latency p50 %.2f ms, p99 "
                "%.2f ms, p99.9 %.2f ms, max %.2f ms\n",
                sessions_opened, open_failures, static_cast<long long>(batches_sent),
                static_cast<long long>(updates), static_cast<long long>(problems),
                static_cast<long long>(stream_errors), static_cast<long long>(unanswered),
                measured_s, updates_per_s, p50_ms, p99_ms, p999_ms, max_ms);
  std::string out = buf;
  if (generator_cpu_s > 0) {
    std::snprintf(buf, sizeof buf,
                  "load generator: %.1f CPU-s in the window, %.1f us CPU per update (its own "
                  "simulation, serialisation and gRPC; pin it apart from the server with "
                  "taskset to compare runs)\n",
                  generator_cpu_s, generator_cpu_us_per_update);
    out += buf;
  }
  if (server_cpu_s > 0) {
    std::snprintf(buf, sizeof buf,
                  "server: %.1f CPU-s in the window, %.1f us CPU per update; RSS %.1f MiB, %.1f "
                  "KiB per session\n",
                  server_cpu_s, server_cpu_us_per_update, server_rss_mib,
                  server_rss_kib_per_session);
    out += buf;
  }
  return out;
}

core::StatusOr<LoadgenReport> RunLoadgen(const LoadgenOptions& o) {
  if (auto s = o.Validate(); !s.ok()) return s;
  sim::SimOptions sim_options;
  sim_options.imu_rate_hz = o.imu_hz;
  sim_options.mag.rate_hz = o.imu_hz;
  auto walk = SimulateWalk("outdoor_loop", o.seed,
                           static_cast<int64_t>(std::llround(1e9 / o.batch_hz)), sim_options);
  if (!walk.ok()) return walk.status();
  if (o.imu_gnss_only) {
    for (auto& batch : walk->batches) {
      batch.clear_mag_uncalibrated_ut();
      batch.clear_light_lux();
      batch.clear_proximity_cm();
      batch.clear_pressure_hpa();
      batch.clear_attitude_deg();
      batch.clear_nmea();
      batch.clear_wifi();
    }
  }

  std::vector<std::shared_ptr<grpc::Channel>> channels;
  std::vector<std::unique_ptr<v1::Navigation::Stub>> stubs;
  const std::string api_key = ApiKeyFromEnvironment();
  for (int i = 0; i < o.connections; ++i) {
    grpc::ChannelArguments args;
    args.SetInt("seamnav.loadgen.channel", i);  // distinct args: distinct connections
    channels.push_back(Connect(o.server, api_key, args));
    stubs.push_back(v1::Navigation::NewStub(channels.back()));
  }
  Shared shared;
  const ProcSample before = ReadProc(o.server_pid);
  const auto start = Clock::now();
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / o.batch_hz));
  shared.steady_begin = start + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(o.ramp_s) + period);
  shared.steady_end = start + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(o.ramp_s + o.duration_s));

  std::vector<std::unique_ptr<Phone>> phones;
  phones.reserve(static_cast<size_t>(o.sessions));
  // Due times: a min-heap of (due, phone).
  using Item = std::pair<Clock::time_point, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> due;
  for (int i = 0; i < o.sessions; ++i) {
    const auto offset = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(o.ramp_s * i / o.sessions));
    due.emplace(start + offset, i);
  }
  ProcSample at_steady, self_at_steady;
  bool have_steady = false;
  while (!due.empty()) {
    auto [when, i] = due.top();
    if (when >= shared.steady_end) break;
    due.pop();
    std::this_thread::sleep_until(when);
    if (!have_steady && Clock::now() >= shared.steady_begin) {
      at_steady = ReadProc(o.server_pid);
      self_at_steady = ReadProc(static_cast<int>(getpid()));
      have_steady = true;
    }
    if (static_cast<size_t>(i) >= phones.size()) {
      phones.push_back(std::make_unique<Phone>(stubs[static_cast<size_t>(i % o.connections)].get(),
                                               &shared, &walk->batches, i));
    } else {
      phones[static_cast<size_t>(i)]->SendNext(when);
    }
    due.emplace(when + period, i);
  }
  const ProcSample at_end = ReadProc(o.server_pid);
  const ProcSample self_at_end = ReadProc(static_cast<int>(getpid()));
  // Let the last answers arrive, then close.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  for (auto& p : phones) p->Stop();
  for (auto& p : phones) p->Await();

  LoadgenReport r;
  r.sessions_opened = static_cast<int>(shared.opened.load());
  r.open_failures = static_cast<int>(shared.open_failures.load());
  r.batches_sent = shared.sent.load();
  r.updates = shared.updates.load();
  r.problems = shared.problems.load();
  r.stream_errors = shared.stream_errors.load();
  r.unanswered = r.batches_sent - r.updates;
  r.measured_s = std::chrono::duration<double>(shared.steady_end - shared.steady_begin).count();
  r.updates_per_s = static_cast<double>(shared.steady_updates.load()) / r.measured_s;
  auto& lat = shared.latencies_ms;
  r.p50_ms = Percentile(lat, 50);
  r.p99_ms = Percentile(lat, 99);
  r.p999_ms = Percentile(lat, 99.9);
  r.max_ms = lat.empty() ? 0.0 : *std::max_element(lat.begin(), lat.end());
  if (have_steady) {
    r.generator_cpu_s = self_at_end.cpu_s - self_at_steady.cpu_s;
    r.generator_cpu_us_per_update =
        shared.steady_updates.load() > 0
            ? r.generator_cpu_s * 1e6 / static_cast<double>(shared.steady_updates.load())
            : 0.0;
  }
  if (o.server_pid > 0 && have_steady) {
    r.server_cpu_s = at_end.cpu_s - at_steady.cpu_s;
    r.server_cpu_us_per_update =
        shared.steady_updates.load() > 0
            ? r.server_cpu_s * 1e6 / static_cast<double>(shared.steady_updates.load())
            : 0.0;
    r.server_rss_mib = at_end.rss_mib;
    r.server_rss_kib_per_session = (at_end.rss_mib - before.rss_mib) * 1024.0 / o.sessions;
  }
  return r;
}

}  // namespace seamnav::client
