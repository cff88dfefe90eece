// seamnav-server: the positioning service's executable.
//
// Options come from flags and, with --config FILE, from an INI/TOML file of
// the same names (flags win). They are validated once and logged once.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>

#include <semaphore.h>

#include "server/server.h"
#include "server/storage/store.h"

namespace {

sem_t g_stop;

void OnSignal(int) { sem_post(&g_stop); }  // async-signal-safe

// How to call the command-line tool in the start-up hints: "seamnav" when
// the one beside this server is the one on PATH (an installed copy, the
// container image), else its path from the build tree (build/client/seamnav
// beside build/server/seamnav-server), relative to the working directory
// when inside it.
std::string CliCommand() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "seamnav";
  const std::filesystem::path dir = self.parent_path();
  for (const auto& candidate : {dir / "seamnav", dir.parent_path() / "client" / "seamnav"}) {
    if (!std::filesystem::is_regular_file(candidate, ec)) continue;
    if (const char* path = std::getenv("PATH"); path != nullptr) {
      std::string_view rest(path);
      while (!rest.empty()) {
        const size_t colon = rest.find(':');
        const std::filesystem::path entry(std::string(rest.substr(0, colon)));
        if (std::filesystem::equivalent(entry / "seamnav", candidate, ec)) return "seamnav";
        rest = colon == std::string_view::npos ? std::string_view() : rest.substr(colon + 1);
      }
    }
    const auto cwd = std::filesystem::current_path(ec);
    const auto relative = candidate.lexically_relative(cwd);
    if (!ec && !relative.empty() && *relative.begin() != "..") return relative.string();
    return candidate.string();
  }
  return "seamnav";
}

}  // namespace

int main(int argc, char** argv) {
  seamnav::server::ServerOptions options;
  CLI::App app{"seamnav-server: indoor/outdoor pedestrian positioning over gRPC"};
  app.set_config("--config", "", "read options from an INI/TOML file (flags win)");
  app.add_option("--listen", options.listen_address, "HOST:PORT to serve on")
      ->capture_default_str();
  app.add_option("--db", options.db_path,
                 "SQLite database file (created if missing), or a PostgreSQL URI "
                 "postgresql://[user[:password]@]host[:port]/dbname (an existing database)")
      ->capture_default_str();
  bool no_demo_map = false;
  app.add_flag("--no-demo-map", no_demo_map,
               "do not import the demo campus map into an empty database");
  bool no_ocr = false;
  app.add_flag("--no-ocr", no_ocr, "do not start the door OCR");
  app.add_option("--tessdata", options.tessdata_dir, "Tesseract language data directory");
  app.add_option("--workers", options.service.workers, "navigation worker threads")
      ->capture_default_str();
  app.add_option("--max-sessions", options.service.max_sessions, "live sessions limit")
      ->capture_default_str();
  app.add_option("--max-sessions-per-tenant", options.service.max_sessions_per_tenant,
                 "live sessions one tenant may hold (0: no limit but --max-sessions)")
      ->capture_default_str();
  app.add_option("--max-sessions-per-key", options.service.max_sessions_per_key,
                 "live sessions one API key may hold (0: no limit but --max-sessions)")
      ->capture_default_str();
  app.add_option("--max-batches-per-s-per-tenant",
                 options.service.quotas.max_batches_per_s_per_tenant,
                 "batches per second one tenant may send, with 30 s of burst (0: no limit)")
      ->capture_default_str();
  app.add_option("--max-batches-per-s-per-key", options.service.quotas.max_batches_per_s_per_key,
                 "batches per second one API key may send, with 30 s of burst (0: no limit)")
      ->capture_default_str();
  int64_t stored_mb_tenant = 0, stored_mb_key = 0;
  app.add_option("--max-stored-mb-per-tenant", stored_mb_tenant,
                 "MiB of raw batches and tracks one tenant may store (0: no limit)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--max-stored-mb-per-key", stored_mb_key,
                 "MiB of raw batches and tracks the sessions of one device key may store "
                 "(0: no limit)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--retention-days", options.service.retention_days,
                 "delete stored sessions (raw batches, tracks) created more than this many days "
                 "ago, checked every 10 minutes (0: keep for ever)")
      ->capture_default_str();
  app.add_option("--max-inflight-batches", options.service.max_inflight_batches,
                 "batches processed or awaiting commit per stream")
      ->capture_default_str();
  int idle_s = static_cast<int>(options.service.idle_timeout.count());
  int detached_s = static_cast<int>(options.service.detached_timeout.count());
  app.add_option("--idle-timeout-s", idle_s, "a session with no batch for this long is closed")
      ->capture_default_str();
  app.add_option("--detached-timeout-s", detached_s,
                 "a session whose stream is gone leaves memory after this long (resumable)")
      ->capture_default_str();
  int max_age_s = 0, max_age_grace_s = static_cast<int>(options.max_connection_age_grace.count());
  app.add_option("--max-connection-age-s", max_age_s,
                 "ask connections older than this to reconnect (HTTP/2 GOAWAY), so long streams "
                 "spread again over the replicas; 0: never")
      ->capture_default_str();
  app.add_option("--max-connection-age-grace-s", max_age_grace_s,
                 "how long the streams of such a connection may go on before they are ended "
                 "(clients resume)")
      ->capture_default_str();
  int keepalive_s = static_cast<int>(options.keepalive.count());
  int keepalive_timeout_s = static_cast<int>(options.keepalive_timeout.count());
  app.add_option("--keepalive-s", keepalive_s,
                 "ping connections quiet for this long, and close those that do not answer "
                 "within --keepalive-timeout-s (half-open connections of phones that changed "
                 "networks free their sessions); 0: no pings")
      ->capture_default_str();
  app.add_option("--keepalive-timeout-s", keepalive_timeout_s, "see --keepalive-s")
      ->capture_default_str();
  app.add_option("--replica-id", options.service.replica_id,
                 "this process's name among the replicas sharing the database (default: the "
                 "host name and 8 random hex digits)");
  int lease_ms = static_cast<int>(options.service.lease_time.count());
  app.add_option("--lease-ms", lease_ms,
                 "a replica's sessions move to another replica this long after it stops "
                 "renewing its heartbeat (a replica that shuts down frees them at once)")
      ->capture_default_str();
  app.add_option("--snapshot-every", options.service.snapshot_every,
                 "store a session's navigation state every this many batches, so a resume "
                 "replays only the batches after it (0: never)")
      ->capture_default_str();
  int grace_ms = static_cast<int>(options.shutdown_grace.count());
  app.add_option("--shutdown-grace-ms", grace_ms, "time in-flight calls get at SIGTERM")
      ->capture_default_str();
  app.add_option("--max-message-bytes", options.max_message_bytes, "largest request accepted")
      ->capture_default_str();
  std::string log_level = "info";
  app.add_option("--metrics-listen", options.metrics_listen,
                 "HOST:PORT for Prometheus metrics (GET /metrics); default none");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  bool no_auth = false;
  app.add_flag("--insecure-no-auth", no_auth,
               "accept calls without an API key (as the default tenant's admin); for a trusted "
               "network only");
  app.add_option("--admin-key-file", options.admin_key_file,
                 "the default tenant's admin key: read from FILE, or made and written there "
                 "(0600) when FILE does not exist (env SEAMNAV_ADMIN_KEY gives the key itself)");
  app.add_option("--tls-cert", options.tls_cert_file,
                 "serve TLS with this PEM certificate chain (re-read every --tls-refresh-s)");
  app.add_option("--tls-key", options.tls_key_file, "the certificate's PEM private key");
  app.add_option("--tls-client-ca", options.tls_client_ca_file,
                 "require client certificates signed by this PEM CA (mutual TLS)");
  app.add_option("--tls-refresh-s", options.tls_refresh_s,
                 "how often the TLS files are re-read (renewed certificates, no restart)")
      ->capture_default_str();
  app.add_flag("--allow-insecure", options.allow_insecure,
               "allow plaintext on a non-loopback address (e.g. behind a TLS-terminating proxy)");
  CLI11_PARSE(app, argc, argv);
  options.require_api_keys = !no_auth;
  if (const char* key = std::getenv("SEAMNAV_ADMIN_KEY"); key != nullptr && *key != '\0') {
    options.admin_key = key;
  }

  // Logs go to stderr; stdout carries the one "listening" line tools read.
  spdlog::set_default_logger(spdlog::stderr_color_mt("seamnav"));
  options.demo_map = !no_demo_map;
  options.ocr = !no_ocr;
  options.service.idle_timeout = std::chrono::seconds(idle_s);
  options.service.detached_timeout = std::chrono::seconds(detached_s);
  options.shutdown_grace = std::chrono::milliseconds(grace_ms);
  options.service.lease_time = std::chrono::milliseconds(lease_ms);
  constexpr int64_t kMiB = int64_t{1} << 20;
  constexpr int64_t kMaxMiB = std::numeric_limits<int64_t>::max() / kMiB;
  options.service.quotas.max_stored_bytes_per_tenant = std::min(stored_mb_tenant, kMaxMiB) * kMiB;
  options.service.quotas.max_stored_bytes_per_key = std::min(stored_mb_key, kMaxMiB) * kMiB;
  options.max_connection_age = std::chrono::seconds(max_age_s);
  options.keepalive = std::chrono::seconds(keepalive_s);
  options.keepalive_timeout = std::chrono::seconds(keepalive_timeout_s);
  options.max_connection_age_grace = std::chrono::seconds(max_age_grace_s);
  spdlog::set_level(spdlog::level::from_str(log_level));
  if (auto s = options.Validate(); !s.ok()) {
    std::fprintf(stderr, "seamnav-server: invalid option: %s\n", s.message().c_str());
    return 2;
  }
  spdlog::info("seamnav-server options: {}", options.Describe());
  auto server = seamnav::server::Server::Start(options);
  if (!server.ok()) {
    std::fprintf(stderr, "seamnav-server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  sem_init(&g_stop, 0, 0);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  const std::string host = options.listen_address.substr(0, options.listen_address.rfind(':'));
  const std::string address = (host == "0.0.0.0" || host == "[::]" ? "127.0.0.1" : host) + ":" +
                              std::to_string((*server)->port());
  std::string metrics = "off";
  if ((*server)->metrics_port() != 0) {
    const std::string mhost = options.metrics_listen.substr(0, options.metrics_listen.rfind(':'));
    metrics = "http://" + (mhost == "0.0.0.0" || mhost.empty() ? "127.0.0.1" : mhost) + ":" +
              std::to_string((*server)->metrics_port()) + "/metrics";
  }
  std::string key_hint;
  if (!options.require_api_keys) {
    key_hint = "  API keys: not required (--insecure-no-auth)\n";
  } else if (!options.admin_key_file.empty()) {
    key_hint = "  API keys: required; the admin key is in " + options.admin_key_file +
               ": export SEAMNAV_API_KEY_FILE=" + options.admin_key_file + "\n";
  } else {
    key_hint = "  API keys: required (export SEAMNAV_API_KEY=<an admin key>)\n";
  }
  const std::string cli = CliCommand();
  std::printf(
      "seamnav-server listening on %s (port %d); database %s; gRPC health: SERVING; door OCR: "
      "%s; metrics: %s\n"
      "%s"
      "  try: %s maps list --server %s\n"
      "       %s maps find-door --server %s --text \"Room 112\"\n"
      "       %s replay --server %s --input LOG.txt --out track.csv\n"
      "       %s tracks list --server %s\n"
      "  stop with Ctrl-C (SIGTERM drains)\n",
      options.listen_address.c_str(), (*server)->port(),
      seamnav::storage::DescribeStorePath(options.db_path).c_str(),
      (*server)->ocr_available() ? "on" : "off", metrics.c_str(), key_hint.c_str(), cli.c_str(),
      address.c_str(), cli.c_str(), address.c_str(), cli.c_str(), address.c_str(), cli.c_str(),
      address.c_str());
  std::fflush(stdout);
  while (sem_wait(&g_stop) != 0 && errno == EINTR) {
  }
  spdlog::info("seamnav-server: draining");
  (*server)->Shutdown();
  spdlog::info("seamnav-server: stopped");
  return 0;
}
