#include "client/simulate.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <fstream>
#include <thread>

#include "client/client.h"
#include "client/eval_cli.h"
#include "client/sim/route.h"
#include "client/sim_batches.h"
#include "core/geo/wgs84.h"
#include "core/numeric.h"
#include "proto/wire/convert.h"

namespace seamnav::client {
namespace {

// Where the demo routes' start doors are (client/sim/route.h).
constexpr const char* kStartBuilding = "building-a";
constexpr int kStartFloor = 0;

// The simulator's truth record in force at t_ns (the latest at or before it).
const sim::GroundTruth& HeldTruth(const std::vector<sim::GroundTruth>& truth, int64_t t_ns) {
  const auto it = std::upper_bound(truth.begin(), truth.end(), t_ns,
                                   [](int64_t t, const sim::GroundTruth& g) { return t < g.t_ns; });
  return it == truth.begin() ? truth.front() : *(it - 1);
}

// One live line: phone time, mode, error against the truth, floor.
std::string LiveLine(const v1::TrackPoint& p, const std::vector<EvalTruthPoint>& truth,
                     const std::vector<sim::GroundTruth>& sim_truth) {
  const EvalTruthPoint g = TruthAt(truth, p.t_ns());
  std::string line =
      "  t " + core::StrFormat("%6.1f", static_cast<double>(p.t_ns()) * 1e-9) + " s  mode ";
  char mode[16];
  std::snprintf(mode, sizeof mode, "%-8s", core::detect::ModeName(wire::FromProto(p.mode())));
  line += mode;
  if (p.has_lat_deg() && p.has_lon_deg()) {
    const double e = core::geo::HaversineDistanceM(p.lat_deg(), p.lon_deg(), g.lat_deg, g.lon_deg);
    line += "  error " + core::StrFormat("%6.2f", e) + " m";
  } else {
    line += "  error      - (no position)";
  }
  if (p.has_floor() && g.floor) {
    line += "  floor " + std::to_string(p.floor()) +
            (p.floor() == *g.floor ? " ok" : " WRONG (truth " + std::to_string(*g.floor) + ")");
  } else {
    line += "  floor -";
  }
  if (g.indoor.has_value() && p.mode() != v1::MODE_UNKNOWN &&
      (p.mode() == v1::MODE_INDOOR) != *g.indoor) {
    line += std::string("  (truth ") + (*g.indoor ? "indoor" : "outdoor") + ": " +
            sim::EnvironmentClassName(HeldTruth(sim_truth, p.t_ns()).environment) + ")";
  }
  return line;
}

struct StreamOutcome {
  SimulateResult result;
  bool door_failed = false;
  std::string door_problem;
};

core::StatusOr<StreamOutcome> StreamOnce(const std::shared_ptr<grpc::Channel>& channel,
                                         const SimulateOptions& options, PreparedWalk walk,
                                         const std::function<void(const std::string&)>& say) {
  StreamOutcome out;
  SimulateResult& r = out.result;
  r.start = walk.door_text ? "door " + *walk.door_text : "start fix";
  const std::vector<EvalTruthPoint> truth = ToEvalTruth(walk.truth);

  v1::OpenSession open;
  open.set_device_id(options.device_id);
  open.set_client("seamnav-simulate");
  open.set_fresh_device(true);  // a simulated phone: nothing learned earlier applies
  if (walk.door_text) open.set_building_id(kStartBuilding);
  StreamOptions stream_options;
  stream_options.max_inflight = options.max_inflight;
  auto stream = SessionStream::Open(channel, open, stream_options);
  if (!stream.ok()) return stream.status();

  const int64_t walk_t0_ns = walk.batches.front().t0_ns();
  const int64_t period_ns =
      options.progress_period_s > 0
          ? static_cast<int64_t>(std::llround(options.progress_period_s * 1e9))
          : 0;
  int64_t next_line_ns = 0;
  if (say && period_ns > 0) {
    say("live, every " + core::StrFormat("%g", options.progress_period_s) +
        " s of walk (t: phone clock, s, as in the track and truth CSVs):");
  }
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) {
    if (u.has_problem()) {
      ++r.refused_batches;
      if (say) {
        say("batch " + std::to_string(u.sequence()) + " refused: " + u.problem().message());
      }
    }
    r.dropped_samples += u.samples().dropped();
    if (walk.door_text && u.sequence() == 1 && !u.duplicate()) {
      if (u.doors_size() == 0) {
        out.door_failed = true;
        out.door_problem = "the server answered no door match";
      } else {
        r.door = u.doors(0);
        if (!r.door->applied()) {
          out.door_failed = true;
          out.door_problem = r.door->message();
        } else if (r.door->door_text() != *walk.door_text) {
          out.door_failed = true;
          out.door_problem = "matched door " + r.door->door_text() + " instead";
        } else if (say) {
          say("start: door " + r.door->door_text() + " (" + r.door->building_id() + ", score " +
              core::StrFormat("%.2f", r.door->score()) + ") applied by the server");
        }
      }
    }
    for (const auto& p : u.points()) {
      r.live.push_back(p);
      if (period_ns > 0 && say && p.t_ns() - walk_t0_ns >= next_line_ns) {
        say(LiveLine(p, truth, walk.truth));
        while (next_line_ns <= p.t_ns() - walk_t0_ns) next_line_ns += period_ns;
      }
    }
  });

  const auto wall_start = std::chrono::steady_clock::now();
  for (const auto& batch : walk.batches) {
    if (options.speed > 0) {
      // A phone sends a batch when its window has passed.
      const double due_s =
          static_cast<double>(batch.t0_ns() + options.batch_period_ns - walk_t0_ns) * 1e-9 /
          options.speed;
      std::this_thread::sleep_until(wall_start +
                                    std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                        std::chrono::duration<double>(due_s)));
    }
    if (auto s = (*stream)->Send(batch); !s.ok()) return s;
    if (out.door_failed) break;
  }
  if (auto s = (*stream)->Close(); !s.ok()) return s;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  r.session_id = (*stream)->session_id();
  r.reconnects = (*stream)->reconnects();
  if (out.door_failed) return out;

  std::vector<EvalTrackPoint> track;
  track.reserve(r.live.size());
  for (const auto& p : r.live) track.push_back(ToEvalTrack(p));
  if (track.empty()) return core::FailedPrecondition("the server sent no track points");
  auto e = Evaluate(track, truth);
  if (!e.ok()) return e.status();
  r.evaluation = std::move(*e);
  r.walk = std::move(walk);
  return out;
}

}  // namespace

core::Status SimulateOptions::Validate() const {
  bool known = false;
  for (const auto& n : sim::DemoRouteNames()) known = known || n == route;
  if (!known) {
    std::string names;
    for (const auto& n : sim::DemoRouteNames()) names += (names.empty() ? "" : ", ") + n;
    return core::InvalidArgument("--route must be one of " + names + "; got '" + route + "'");
  }
  if (!std::isfinite(imu_rate_hz) || imu_rate_hz <= 0) {
    return core::InvalidArgument("--rate must be a positive number of Hz");
  }
  if (!std::isfinite(speed) || speed < 0) {
    return core::InvalidArgument("--speed must be > 0 (a multiple of real time)");
  }
  if (batch_period_ns <= 0) return core::InvalidArgument("batch period must be > 0");
  if (max_inflight < 1) return core::InvalidArgument("max_inflight must be >= 1");
  if (device_id.empty() || device_id.size() > 128) {
    return core::InvalidArgument("device id must be 1..128 bytes");
  }
  return core::Status::Ok();
}

std::optional<std::string> StartDoorText(const std::string& route) {
  if (route == "indoor_corridor") return std::string("103");
  return std::nullopt;
}

core::StatusOr<PreparedWalk> PrepareWalk(const SimulateOptions& options, bool door_start) {
  if (auto s = options.Validate(); !s.ok()) return s;
  sim::SimOptions sim_options;
  sim_options.imu_rate_hz = options.imu_rate_hz;
  if (auto s = sim_options.Validate(); !s.ok())
    return core::InvalidArgument("--rate: " + s.message());
  auto walk = SimulateWalk(options.route, options.seed, options.batch_period_ns, sim_options);
  if (!walk.ok()) return walk.status();
  if (walk->batches.empty()) return core::FailedPrecondition("the simulated walk is empty");
  PreparedWalk out;
  out.batches = std::move(walk->batches);
  out.truth = std::move(walk->truth);
  out.start = walk->start;
  v1::SensorBatch& first = out.batches.front();
  const int64_t t0 = first.t0_ns();
  const auto door = door_start ? StartDoorText(options.route) : std::nullopt;
  if (door) {
    auto* d = first.add_doors();
    d->set_t_ns(t0);
    d->set_text(*door);
    d->set_building_id(kStartBuilding);
    d->set_floor(kStartFloor);
    out.door_text = door;
  } else {
    auto* a = first.add_anchors();
    a->set_t_ns(t0);
    *a->mutable_fix() = out.start;
  }
  return out;
}

std::filesystem::path TruthPathFor(const std::filesystem::path& recording) {
  return std::filesystem::path(recording.string() + ".truth.csv");
}

core::Status WriteTruthCsv(const std::filesystem::path& path,
                           const std::vector<sim::GroundTruth>& truth) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return core::FailedPrecondition("cannot write " + path.string());
  std::fprintf(f, "%s\n", kTruthCsvHeader);
  for (const auto& g : truth) {
    std::string zone = g.zone;
    for (char& c : zone) {
      if (c == ',' || c == '\n' || c == '\r') c = ';';
    }
    const int64_t t = g.t_ns;
    std::fprintf(f,
                 "%" PRId64 ".%09" PRId64 ",%.9f,%.9f,%d,%s,%" PRId64
                 ",%.3f,%s,%.3f,%.3f,%.3f,%.2f,%s,%s,%s\n",
                 t / 1'000'000'000, t % 1'000'000'000, g.lat_deg, g.lon_deg, g.level,
                 g.indoor ? "indoor" : "outdoor", g.step_index, g.distance_m,
                 g.trigger == sim::GroundTruth::Trigger::kStep ? "step" : "tick", g.east_m,
                 g.north_m, g.height_m, g.heading_rad * 180.0 / core::geo::kPi,
                 sim::EnvironmentClassName(g.environment), zone.c_str(),
                 sim::ActivityName(g.activity));
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) {
    return core::Status(core::StatusCode::kDataLoss, "write error on " + path.string());
  }
  return core::Status::Ok();
}

core::Status WriteRecording(const std::filesystem::path& file,
                            const std::vector<v1::SensorBatch>& batches,
                            const std::vector<sim::GroundTruth>& truth) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) return core::FailedPrecondition("cannot write " + file.string());
  std::string json;
  for (const auto& b : batches) {
    json.clear();
    const auto s = google::protobuf::util::MessageToJsonString(b, &json);
    if (!s.ok()) {
      const auto why = s.message();
      return core::InvalidArgument("batch " + std::to_string(b.sequence()) +
                                   " to JSON: " + std::string(why.data(), why.size()));
    }
    out << json << '\n';
  }
  out.close();
  if (!out) return core::Status(core::StatusCode::kDataLoss, "write error on " + file.string());
  return WriteTruthCsv(TruthPathFor(file), truth);
}

std::vector<EvalTruthPoint> ToEvalTruth(const std::vector<sim::GroundTruth>& truth) {
  std::vector<EvalTruthPoint> out;
  out.reserve(truth.size());
  for (const auto& g : truth) {
    EvalTruthPoint p;
    p.t_ns = g.t_ns;
    p.lat_deg = g.lat_deg;
    p.lon_deg = g.lon_deg;
    p.floor = g.level;
    p.indoor = g.indoor;
    p.step_count = g.step_index;
    p.distance_m = g.distance_m;
    p.score_position = g.trigger == sim::GroundTruth::Trigger::kTick;
    out.push_back(p);
  }
  return out;
}

EvalTrackPoint ToEvalTrack(const v1::TrackPoint& p) {
  EvalTrackPoint e;
  e.t_ns = p.t_ns();
  if (p.has_lat_deg() && p.has_lon_deg()) {
    e.lat_deg = p.lat_deg();
    e.lon_deg = p.lon_deg();
  }
  if (p.has_floor()) e.floor = p.floor();
  switch (p.mode()) {
    case v1::MODE_INDOOR:
      e.mode = core::detect::Mode::kIndoor;
      break;
    case v1::MODE_OUTDOOR:
      e.mode = core::detect::Mode::kOutdoor;
      break;
    default:
      e.mode = core::detect::Mode::kUnknown;
      break;
  }
  e.step_count = p.step_count();
  return e;
}

core::StatusOr<SimulateResult> Simulate(const SimulateOptions& options,
                                        const std::function<void(const std::string&)>& progress) {
  if (auto s = options.Validate(); !s.ok()) return s;
  auto channel = Connect(options.server);
  const bool try_door = options.door_start && StartDoorText(options.route).has_value();
  std::optional<v1::DoorMatch> refused_door;
  for (bool door : {try_door, false}) {
    auto walk = PrepareWalk(options, door);
    if (!walk.ok()) return walk.status();
    auto outcome = StreamOnce(channel, options, std::move(*walk), progress);
    if (!outcome.ok()) return outcome.status();
    if (outcome->door_failed) {
      if (progress) {
        progress("door " + *StartDoorText(options.route) + " gave no start (" +
                 outcome->door_problem + "; session " + outcome->result.session_id +
                 " abandoned): streaming again from the start fix");
      }
      refused_door = outcome->result.door;
      if (!refused_door) refused_door.emplace();  // no answer at all: an empty match
      continue;
    }
    SimulateResult result = std::move(outcome->result);
    if (refused_door) result.door = std::move(refused_door);
    if (!options.record.empty()) {
      if (auto s = WriteRecording(options.record, result.walk.batches, result.walk.truth);
          !s.ok()) {
        return s;
      }
    }
    if (!options.out_csv.empty()) {
      auto stub = v1::Tracks::NewStub(channel);
      grpc::ClientContext context;
      v1::ExportTrackRequest request;
      request.set_session_id(result.session_id);
      request.set_format(v1::ExportTrackRequest::FORMAT_CSV);
      v1::ExportTrackResponse response;
      if (auto s = stub->ExportTrack(&context, request, &response); !s.ok()) return FromGrpc(s);
      std::ofstream out(options.out_csv, std::ios::binary | std::ios::trunc);
      out << response.content();
      out.close();
      if (!out) return core::FailedPrecondition("cannot write " + options.out_csv.string());
    }
    return result;
  }
  return core::FailedPrecondition("no start could be tried");
}

int RunSimulate(const SimulateOptions& options) {
  if (auto s = options.Validate(); !s.ok()) {
    std::fprintf(stderr, "seamnav simulate: %s\n", s.message().c_str());
    return 2;
  }
  std::printf("seamnav simulate: route %s, seed %" PRIu64 ", IMU %.0f Hz, %s, server %s\n",
              options.route.c_str(), options.seed, options.imu_rate_hz,
              options.speed > 0 ? ("speed x" + core::StrFormat("%g", options.speed)).c_str()
                                : "as fast as possible",
              options.server.c_str());
  std::fflush(stdout);
  auto result = Simulate(options, [](const std::string& line) {
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  });
  if (!result.ok()) {
    std::fprintf(stderr, "seamnav simulate: %s\n", result.status().message().c_str());
    return 1;
  }
  const auto& r = *result;
  std::printf(
      "session %s: started from the %s, %zu batches in %.1f s, %zu points (%d reconnects, %" PRId64
      " refused, %" PRId64 " samples dropped)\n",
      r.session_id.c_str(), r.start.c_str(), r.walk.batches.size(), r.wall_s, r.live.size(),
      r.reconnects, r.refused_batches, r.dropped_samples);
  std::fputs(FormatEvaluationText(r.evaluation).c_str(), stdout);
  if (!options.record.empty()) {
    std::printf("recorded %s and %s\n", options.record.c_str(),
                TruthPathFor(options.record).c_str());
  }
  if (!options.out_csv.empty()) std::printf("track %s\n", options.out_csv.c_str());
  return 0;
}

}  // namespace seamnav::client
