// The seamnav gRPC server: options, start-up and orderly shutdown.
//
// Start-up (Server::Start): validate the options once; open (create,
// migrate) the SQLite store; import the embedded demo campus map when the
// database has no building yet (unless disabled); load the maps; start the
// door OCR when its language data is installed; register Navigation, Tracks,
// Maps, gRPC health and reflection; bind and check the port.
//
// Shutdown: health NOT_SERVING, new streams refused with UNAVAILABLE, the
// calls in flight get the grace period, then every device's learned state is
// saved and the store flushed.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include "core/status.h"
#include "server/service.h"

namespace grpc {
class Server;
}

namespace seamnav::server {

class CallMetrics;
class MetricsEndpoint;

struct ServerOptions {
  std::string listen_address = "127.0.0.1:50051";
  // An SQLite file, ":memory:" for a throwaway store, or a PostgreSQL URI
  // (postgresql://...; see storage::StoreOptions::path).
  std::string db_path = "var/seamnav.db";
  // Import the built-in demo campus (maps/demo_campus.geojson) into an empty
  // database at start.
  bool demo_map = true;
  // Door OCR: Tesseract language data directory (empty: Tesseract's default).
  bool ocr = true;
  std::string tessdata_dir;
  std::chrono::milliseconds shutdown_grace{5000};
  // Receive limit per message (a batch with a door photo), bytes.
  int max_message_bytes = 16 << 20;
  // Connections older than this are asked to go (HTTP/2 GOAWAY) and their
  // streams ended after max_connection_age_grace, so that long Navigate
  // streams spread again over the replicas behind a load balancer (clients
  // resume elsewhere); 0: never.
  std::chrono::seconds max_connection_age{0};
  std::chrono::seconds max_connection_age_grace{30};
  // The server pings every connection that has been quiet this long and
  // closes it when the answer takes longer than keepalive_timeout: a phone
  // that changed networks leaves a half-open connection, and its session
  // must be let go (its lease freed) for a resume on another replica; 0: no
  // pings (the idle timeout still ends the session).
  std::chrono::seconds keepalive{30};
  std::chrono::seconds keepalive_timeout{10};
  ServiceOptions service;
  // Prometheus metrics (GET /metrics) on HOST:PORT; empty: none.
  std::string metrics_listen;
  // Every call must carry an API key (server/sessions/auth.h). Off: a call
  // without one acts as the default tenant's admin (embedding, tests; the
  // seamnav-server binary requires keys unless told --insecure-no-auth).
  bool require_api_keys = false;
  // The default tenant's first admin key: stored at start unless it already
  // is (e.g. from SEAMNAV_ADMIN_KEY). Empty: see admin_key_file.
  std::string admin_key;
  // Without admin_key: a file holding it. If the file does not exist, a new
  // admin key is made and written there (mode 0600). Empty, with keys
  // required and none stored: a new admin key is made and printed once in
  // the log.
  std::string admin_key_file;
  // TLS: the server's certificate chain and private key (PEM files, both or
  // neither), re-read every tls_refresh_s so a renewed certificate is used
  // without a restart. With tls_client_ca_file, clients must present a
  // certificate signed by it (mutual TLS).
  std::string tls_cert_file;
  std::string tls_key_file;
  std::string tls_client_ca_file;
  int tls_refresh_s = 60;
  // Listening on an address other than loopback without TLS is refused
  // unless this is set (e.g. behind a proxy that terminates TLS).
  bool allow_insecure = false;

  core::Status Validate() const;
  // One line per option, for the start-up log.
  std::string Describe() const;
};

class Server {
 public:
  // Builds and starts the server; fails with a Status when the options are
  // invalid, the store cannot be opened or the address cannot be bound.
  static core::StatusOr<std::unique_ptr<Server>> Start(const ServerOptions& options);
  ~Server();

  // The port actually bound (useful with port 0).
  int port() const { return port_; }
  // The metrics port bound (0 without metrics_listen).
  int metrics_port() const;
  // Marks the server NOT_SERVING, lets in-flight calls finish within the
  // grace period, saves device state and stops. Idempotent.
  void Shutdown();
  void Wait();

  SessionManager& sessions() { return *sessions_; }
  bool ocr_available() const { return ocr_available_; }

 private:
  Server() = default;
  ServerOptions options_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<Authenticator> auth_;
  std::unique_ptr<MapCatalog> map_catalog_;
  std::unique_ptr<SessionManager> sessions_;
  std::unique_ptr<CallMetrics> call_metrics_;  // with metrics_listen
  std::unique_ptr<MetricsEndpoint> metrics_;
  std::unique_ptr<NavigationService> navigation_;
  std::unique_ptr<TracksService> tracks_;
  std::unique_ptr<MapsService> maps_;
  std::unique_ptr<KeysService> keys_;
  std::shared_ptr<void> ocr_;  // the door OCR engine, type-erased
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  bool shut_down_ = false;
  bool ocr_available_ = false;
};

}  // namespace seamnav::server
