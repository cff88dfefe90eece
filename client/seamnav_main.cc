// seamnav: the command line.
//   seamnav replay --offline --format ipin --input LOG --out TRACK.csv
//                  [--start LAT,LON[,FLOOR[,HEADING_DEG]]] [--start-from-first-posi]
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "client/experiment.h"
#include "client/replay.h"

namespace {

int RunReplay(bool offline, const std::string& format, const std::string& input,
              const std::string& out, const std::string& start, bool first_posi) {
  using seamnav::client::ReplayOptions;
  if (!offline) {
    std::fprintf(stderr, "seamnav replay: only --offline is available in this build\n");
    return 2;
  }
  ReplayOptions o;
  auto fmt = seamnav::client::ParseLogFormat(format);
  if (!fmt.ok()) {
    std::fprintf(stderr, "seamnav replay: %s\n", fmt.status().message().c_str());
    return 2;
  }
  o.format = *fmt;
  o.input = input;
  if (!start.empty()) {
    auto s = seamnav::client::ParseStart(start);
    if (!s.ok()) {
      std::fprintf(stderr, "seamnav replay: %s\n", s.status().message().c_str());
      return 2;
    }
    o.start = *s;
  }
  o.start_from_first_posi = first_posi;
  auto summary = seamnav::client::ReplayOfflineToCsv(o, out);
  if (!summary.ok()) {
    std::fprintf(stderr, "seamnav replay: %s\n", summary.status().ToString().c_str());
    return 1;
  }
  for (const auto& w : summary->warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  std::fprintf(stderr,
               "seamnav replay: %lld records, %lld updates, %lld steps; seconds indoor %lld, "
               "outdoor %lld, unknown %lld -> %s\n",
               static_cast<long long>(summary->records), static_cast<long long>(summary->updates),
               static_cast<long long>(summary->steps),
               static_cast<long long>(summary->indoor_seconds),
               static_cast<long long>(summary->outdoor_seconds),
               static_cast<long long>(summary->unknown_seconds), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"seamnav: seamless indoor/outdoor pedestrian navigation"};
  app.require_subcommand(1);

  auto* replay = app.add_subcommand("replay", "run a recorded log through the navigator");
  bool offline = false, first_posi = false;
  std::string format = "ipin", input, out, start;
  replay->add_flag("--offline", offline, "run the navigator in this process (no server)");
  replay->add_option("--format", format, "log format: ipin")->capture_default_str();
  replay->add_option("--input", input, "the recorded log")->required()->check(CLI::ExistingFile);
  replay->add_option("--out", out, "the track CSV to write")->required();
  auto* start_opt =
      replay->add_option("--start", start, "start pose LAT,LON[,FLOOR[,HEADING_DEG]]");
  replay->add_flag("--start-from-first-posi", first_posi,
                   "anchor at the log's first ground-truth point (IPIN POSI)")
      ->excludes(start_opt);

  auto* experiment = app.add_subcommand("experiment", "regenerate the paper's experiments");
  experiment->require_subcommand(1);
  auto* tables = experiment->add_subcommand(
      "paper-tables", "Tables III and IV of Zeng et al. 2018 on seeded simulated walks");
  int seeds = 5;
  uint64_t seed = 1;
  tables->add_option("--seeds", seeds, "number of seeded runs averaged per row")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  tables->add_option("--seed", seed, "first seed")->capture_default_str();

  CLI11_PARSE(app, argc, argv);
  if (replay->parsed()) return RunReplay(offline, format, input, out, start, first_posi);
  if (tables->parsed()) {
    auto t = seamnav::client::RunPaperTables(seeds, seed);
    if (!t.ok()) {
      std::fprintf(stderr, "seamnav experiment: %s\n", t.status().ToString().c_str());
      return 1;
    }
    std::fputs(seamnav::client::FormatPaperTables(*t).c_str(), stdout);
    return 0;
  }
  return 2;
}
