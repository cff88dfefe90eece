#include "client/failover.h"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>
#include <unordered_set>
#include <vector>

#include "client/client.h"
#include "client/sim/route.h"
#include "client/sim_batches.h"
#include "core/numeric.h"

namespace seamnav::client {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

struct WalkResult {
  bool completed = false;
  bool verified = false;
  bool resumed = false;
  Clock::time_point resumed_at{};
  double longest_outage_s = 0;
  int64_t batches = 0;
  std::string failure;
};

// Streams one walk, paced; the live points answered go to *live.
core::Status StreamWalk(const std::shared_ptr<grpc::Channel>& channel, const SimulatedWalk& walk,
                        const std::string& device_id, double speed, Clock::time_point start,
                        std::vector<std::string>* live, std::string* session_id,
                        WalkResult* result) {
  v1::OpenSession open;
  open.set_device_id(device_id);
  open.set_fresh_device(true);
  StreamOptions options;
  auto stream = SessionStream::Open(channel, open, options);
  if (!stream.ok()) return stream.status();
  (*stream)->set_on_update([live](const v1::BatchUpdate& u) {
    for (const auto& p : u.points()) live->push_back(p.SerializeAsString());
  });
  const int64_t t0 = walk.batches.front().t0_ns();
  for (const auto& batch : walk.batches) {
    const double due_s = static_cast<double>(batch.t0_ns() - t0) * 1e-9 / speed;
    std::this_thread::sleep_until(
        start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(due_s)));
    if (auto s = (*stream)->Send(batch); !s.ok()) return s;
    ++result->batches;
  }
  if (auto s = (*stream)->Close(); !s.ok()) return s;
  *session_id = (*stream)->session_id();
  if ((*stream)->last_acked() != walk.batches.back().sequence()) {
    return core::FailedPrecondition("acknowledged up to batch " +
                                    std::to_string((*stream)->last_acked()) + " of " +
                                    std::to_string(walk.batches.back().sequence()));
  }
  result->resumed = (*stream)->reconnects() > 0;
  result->resumed_at = (*stream)->last_resumed();
  result->longest_outage_s = std::chrono::duration<double>((*stream)->longest_outage()).count();
  return core::Status::Ok();
}

// The stored track against an uninterrupted run of the stored batches and
// against what was answered live.
core::Status Verify(const std::shared_ptr<grpc::Channel>& channel, const std::string& session_id,
                    int64_t batches, const std::vector<std::string>& live) {
  v1::GetTrackRequest get;
  get.set_session_id(session_id);
  auto stored = GetTrack(channel, get);
  if (!stored.ok()) return stored.status();
  auto stub = v1::Tracks::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::minutes(2));
  v1::ReprocessRequest request;
  request.set_session_id(session_id);
  request.set_return_points(true);
  v1::ReprocessResponse response;
  if (auto s = stub->ReprocessSession(&context, request, &response); !s.ok()) return FromGrpc(s);
  if (response.batches() != batches) {
    return core::FailedPrecondition("the session holds " + std::to_string(response.batches()) +
                                    " batches of " + std::to_string(batches));
  }
  if (!response.identical_to_stored() ||
      response.points_size() != static_cast<int>(stored->size())) {
    return core::FailedPrecondition("the stored track (" + std::to_string(stored->size()) +
                                    " points) differs from an uninterrupted run of its batches (" +
                                    std::to_string(response.points_size()) + " points, up to " +
                                    core::StrFormat("%.3f", response.max_position_difference_m()) +
                                    " m apart)");
  }
  std::unordered_set<std::string> kept;
  for (size_t i = 0; i < stored->size(); ++i) {
    std::string bytes = (*stored)[i].SerializeAsString();
    if (bytes != response.points(static_cast<int>(i)).SerializeAsString()) {
      return core::FailedPrecondition("stored point " + std::to_string(i) +
                                      " differs from the uninterrupted run's");
    }
    kept.insert(std::move(bytes));
  }
  for (size_t i = 0; i < live.size(); ++i) {
    if (kept.count(live[i]) == 0) {
      return core::FailedPrecondition("live point " + std::to_string(i) + " is not stored");
    }
  }
  return core::Status::Ok();
}

}  // namespace

core::Status FailoverOptions::Validate() const {
  if (target.empty()) return core::InvalidArgument("failover: target is empty");
  if (walks < 1 || walks > 5000)
    return core::InvalidArgument("failover: walks must be in [1, 5000]");
  if (!(speed > 0 && speed <= 1000)) {
    return core::InvalidArgument("failover: speed must be in (0, 1000]");
  }
  if (!(ramp_s >= 0)) return core::InvalidArgument("failover: ramp must be >= 0");
  if (kill_pid < 0) return core::InvalidArgument("failover: kill_pid must be >= 0");
  if (!(kill_after_s >= 0)) return core::InvalidArgument("failover: kill_after must be >= 0");
  if (kill_signal != SIGKILL && kill_signal != SIGTERM) {
    return core::InvalidArgument("failover: kill_signal must be SIGKILL (9) or SIGTERM (15)");
  }
  return core::Status::Ok();
}

std::string FailoverReport::Format() const {
  std::string out = core::StrFormat(
      "walks %d: completed %d, verified %d (stored track = uninterrupted run); %lld batches in "
      "%.1f s\n",
      walks, completed, verified, static_cast<long long>(batches), wall_s);
  if (killed_at_s >= 0) {
    out += core::StrFormat(
        "%s a replica at %.1f s: %d walks broke and resumed; the last resumed %.2f s after "
        "that; longest outage of one stream %.2f s\n",
        kill_signal == SIGTERM ? "stopped (SIGTERM)" : "killed (SIGKILL)", killed_at_s, resumed,
        last_resume_after_kill_s, longest_outage_s);
  }
  if (killed_at_s < 0 && resumed > 0) {
    out += core::StrFormat("%d walks' streams broke and resumed; longest outage %.2f s\n",
                           resumed, longest_outage_s);
  }
  if (!first_failure.empty()) out += "first failure: " + first_failure + "\n";
  return out;
}

core::StatusOr<FailoverReport> RunFailover(const FailoverOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  const std::vector<std::string> routes = sim::DemoRouteNames();
  std::vector<SimulatedWalk> walks;
  walks.reserve(static_cast<size_t>(options.walks));
  for (int i = 0; i < options.walks; ++i) {
    auto walk = SimulateWalk(routes[static_cast<size_t>(i) % routes.size()],
                             options.seed + static_cast<uint64_t>(i), 1'000'000'000);
    if (!walk.ok()) return walk.status();
    walks.push_back(std::move(*walk));
  }
  grpc::ChannelArguments args;
  args.SetLoadBalancingPolicyName("round_robin");
  auto channel = Connect(options.target, ApiKeyFromEnvironment(), args);

  FailoverReport report;
  report.walks = options.walks;
  std::vector<WalkResult> results(walks.size());
  std::vector<std::string> session_ids(walks.size());
  std::vector<std::vector<std::string>> live(walks.size());
  const Clock::time_point start = Clock::now();
  std::vector<std::thread> threads;
  threads.reserve(walks.size());
  for (size_t i = 0; i < walks.size(); ++i) {
    const auto walk_start =
        start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
                    options.ramp_s * static_cast<double>(i) / static_cast<double>(walks.size())));
    threads.emplace_back([&, i, walk_start] {
      std::this_thread::sleep_until(walk_start);
      WalkResult& r = results[i];
      auto s = StreamWalk(channel, walks[i], "failover-" + std::to_string(i), options.speed,
                          walk_start, &live[i], &session_ids[i], &r);
      if (!s.ok()) {
        r.failure = "walk " + std::to_string(i) + ": " + s.ToString();
        return;
      }
      r.completed = true;
    });
  }
  Clock::time_point killed{};
  if (options.kill_pid > 0) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(options.kill_after_s)));
    if (::kill(options.kill_pid, options.kill_signal) != 0) {
      for (auto& t : threads) t.join();
      return core::FailedPrecondition("cannot SIGKILL process " + std::to_string(options.kill_pid));
    }
    killed = Clock::now();
    report.killed_at_s = SecondsBetween(start, killed);
    report.kill_signal = options.kill_signal;
  }
  for (auto& t : threads) t.join();
  report.wall_s = SecondsBetween(start, Clock::now());

  // Verified a few at a time (each is a reprocess on the server).
  std::atomic<size_t> next{0};
  std::vector<std::thread> verifiers;
  for (int v = 0; v < 4; ++v) {
    verifiers.emplace_back([&] {
      for (size_t i = next++; i < walks.size(); i = next++) {
        WalkResult& r = results[i];
        if (!r.completed) continue;
        // A read that meets a connection going away (the server's
        // --max-connection-age) is tried again.
        core::Status s;
        for (int attempt = 0; attempt < 3; ++attempt) {
          if (attempt > 0) std::this_thread::sleep_for(std::chrono::milliseconds(250));
          s = Verify(channel, session_ids[i], static_cast<int64_t>(walks[i].batches.size()),
                     live[i]);
          if (s.code() != core::StatusCode::kUnavailable) break;
        }
        if (s.ok()) {
          r.verified = true;
        } else {
          r.failure =
              "walk " + std::to_string(i) + " (session " + session_ids[i] + "): " + s.ToString();
        }
      }
    });
  }
  for (auto& t : verifiers) t.join();

  for (const auto& r : results) {
    report.completed += r.completed;
    report.verified += r.verified;
    report.batches += r.batches;
    if (r.resumed) {
      ++report.resumed;
      report.longest_outage_s = std::max(report.longest_outage_s, r.longest_outage_s);
      if (options.kill_pid > 0 && r.resumed_at > killed) {
        report.last_resume_after_kill_s =
            std::max(report.last_resume_after_kill_s, SecondsBetween(killed, r.resumed_at));
      }
    }
    if (report.first_failure.empty() && !r.failure.empty()) report.first_failure = r.failure;
  }
  return report;
}

}  // namespace seamnav::client
