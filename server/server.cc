#include "server/server.h"

#include <fcntl.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/security/server_credentials.h>
#include <grpcpp/security/tls_certificate_provider.h>
#include <grpcpp/security/tls_credentials_options.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <utility>

#include "server/metrics.h"
#include "server/ocr/door_ocr.h"

extern const unsigned char kDemoCampusGeoJson[];
extern const std::size_t kDemoCampusGeoJson_size;

namespace seamnav::server {

namespace {
bool IsLoopback(const std::string& listen_address);
}  // namespace

core::Status ServerOptions::Validate() const {
  if (listen_address.empty()) return core::InvalidArgument("listen must not be empty");
  if (listen_address.find(':') == std::string::npos) {
    return core::InvalidArgument("listen must be HOST:PORT, got '" + listen_address + "'");
  }
  if (db_path.empty()) return core::InvalidArgument("db must not be empty (or \":memory:\")");
  if (shutdown_grace.count() < 0) return core::InvalidArgument("shutdown_grace_ms must be >= 0");
  if (max_message_bytes < (1 << 16) || max_message_bytes > (1 << 30)) {
    return core::InvalidArgument("max_message_bytes must be in [65536, 1073741824]");
  }
  if (max_connection_age.count() < 0 || max_connection_age.count() > 30 * 86400) {
    return core::InvalidArgument("max_connection_age_s must be in [0, 2592000] (0: never)");
  }
  if (max_connection_age_grace.count() < 0 || max_connection_age_grace.count() > 86400) {
    return core::InvalidArgument("max_connection_age_grace_s must be in [0, 86400]");
  }
  if (keepalive.count() < 0 || keepalive.count() > 86400) {
    return core::InvalidArgument("keepalive_s must be in [0, 86400] (0: no pings)");
  }
  if (keepalive_timeout.count() < 1 || keepalive_timeout.count() > 3600) {
    return core::InvalidArgument("keepalive_timeout_s must be in [1, 3600]");
  }
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return core::InvalidArgument("tls_cert and tls_key go together (both or neither)");
  }
  if (!tls_client_ca_file.empty() && tls_cert_file.empty()) {
    return core::InvalidArgument("tls_client_ca needs tls_cert and tls_key");
  }
  if (tls_refresh_s < 1 || tls_refresh_s > 86400) {
    return core::InvalidArgument("tls_refresh_s must be in [1, 86400]");
  }
  if (tls_cert_file.empty() && !allow_insecure && !IsLoopback(listen_address)) {
    return core::InvalidArgument(
        "listen " + listen_address +
        " is not a loopback address: serve TLS (--tls-cert, --tls-key) or say --allow-insecure "
        "(e.g. behind a proxy that terminates TLS)");
  }
  return service.Validate();
}

std::string ServerOptions::Describe() const {
  std::ostringstream o;
  o << "listen=" << listen_address << " db=" << storage::DescribeStorePath(db_path)
    << " demo_map=" << demo_map << " ocr=" << ocr << " workers=" << service.workers
    << " max_sessions=" << service.max_sessions
    << " max_sessions_per_tenant=" << service.max_sessions_per_tenant
    << " max_sessions_per_key=" << service.max_sessions_per_key
    << " max_batches_per_s_per_tenant=" << service.quotas.max_batches_per_s_per_tenant
    << " max_batches_per_s_per_key=" << service.quotas.max_batches_per_s_per_key
    << " max_stored_bytes_per_tenant=" << service.quotas.max_stored_bytes_per_tenant
    << " max_stored_bytes_per_key=" << service.quotas.max_stored_bytes_per_key
    << " retention_days=" << service.retention_days
    << " max_inflight_batches=" << service.max_inflight_batches
    << " idle_timeout_s=" << service.idle_timeout.count()
    << " detached_timeout_s=" << service.detached_timeout.count()
    << " shutdown_grace_ms=" << shutdown_grace.count() << " max_message_bytes=" << max_message_bytes
    << " max_connection_age_s=" << max_connection_age.count()
    << " keepalive_s=" << keepalive.count() << " keepalive_timeout_s=" << keepalive_timeout.count()
    << " replica_id=" << (service.replica_id.empty() ? "(default)" : service.replica_id)
    << " lease_ms=" << service.lease_time.count() << " snapshot_every=" << service.snapshot_every
    << " metrics_listen=" << metrics_listen << " require_api_keys=" << require_api_keys << " tls="
    << (tls_cert_file.empty()        ? "off"
        : tls_client_ca_file.empty() ? "on"
                                     : "mutual");
  return o.str();
}

namespace {

// 127.0.0.0/8, ::1 or localhost, as HOST:PORT or [HOST]:PORT.
bool IsLoopback(const std::string& listen_address) {
  std::string host = listen_address.substr(0, listen_address.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

// The file's bytes, or a status naming the option.
core::StatusOr<std::string> ReadPem(const std::string& path, const char* option) {
  std::ifstream in(path, std::ios::binary);
  std::string pem((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) {
    return core::InvalidArgument(std::string(option) + ": cannot read " + path);
  }
  if (pem.find("-----BEGIN ") == std::string::npos) {
    return core::InvalidArgument(std::string(option) + ": " + path + " is not a PEM file");
  }
  return pem;
}

// Plaintext, or TLS from files re-read every tls_refresh_s.
core::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ServerCredentialsFor(
    const ServerOptions& options) {
  if (options.tls_cert_file.empty()) return grpc::InsecureServerCredentials();
  // Checked now: the file watcher only logs what it cannot read.
  for (auto [path, option] : {std::pair{options.tls_cert_file, "tls_cert"},
                              {options.tls_key_file, "tls_key"},
                              {options.tls_client_ca_file, "tls_client_ca"}}) {
    if (path.empty()) continue;
    if (auto pem = ReadPem(path, option); !pem.ok()) return pem.status();
  }
  auto provider = std::make_shared<grpc::experimental::FileWatcherCertificateProvider>(
      options.tls_key_file, options.tls_cert_file, options.tls_client_ca_file,
      static_cast<unsigned int>(options.tls_refresh_s));
  grpc::experimental::TlsServerCredentialsOptions tls(provider);
  tls.watch_identity_key_cert_pairs();
  if (!options.tls_client_ca_file.empty()) {
    tls.watch_root_certs();
    tls.set_cert_request_type(GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  } else {
    tls.set_cert_request_type(GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE);
  }
  auto credentials = grpc::experimental::TlsServerCredentials(tls);
  if (credentials == nullptr) return core::InvalidArgument("tls: the credentials do not build");
  return credentials;
}

// The first admin key (ServerOptions::admin_key, admin_key_file).
core::Status SetUpAdminKey(const ServerOptions& options, Authenticator& auth) {
  auto log = spdlog::default_logger();
  std::string key = options.admin_key;
  if (key.empty() && !options.admin_key_file.empty()) {
    std::ifstream in(options.admin_key_file);
    if (in) {
      std::getline(in, key);
      if (key.empty()) {
        return core::InvalidArgument("admin_key_file " + options.admin_key_file + " is empty");
      }
    }
  }
  if (!key.empty()) {
    if (auto s = auth.AddKey(key, kDefaultTenant, Role::kAdmin, "first admin key"); !s.ok()) {
      return core::InvalidArgument("admin key: " + s.message());
    }
    return core::Status::Ok();
  }
  // A key file that does not exist yet always gets a new key (whoever may
  // write next to the database may make keys anyway); without one, only an
  // empty database gets one, printed.
  if (options.admin_key_file.empty() && (auth.has_keys() || !options.require_api_keys)) {
    return core::Status::Ok();
  }
  auto made = auth.CreateKey(kDefaultTenant, Role::kAdmin, "first admin key");
  if (!made.ok()) return made.status();
  if (!options.admin_key_file.empty()) {
    const int fd = ::open(options.admin_key_file.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
    const std::string line = made->key + "\n";
    if (fd < 0 || ::write(fd, line.data(), line.size()) != static_cast<ssize_t>(line.size())) {
      if (fd >= 0) ::close(fd);
      return core::FailedPrecondition("cannot write the admin key to " + options.admin_key_file);
    }
    ::close(fd);
    log->warn("a new admin key ({}) is in {}", made->record.key_id, options.admin_key_file);
  } else {
    log->warn("a new admin key for the empty database (shown once, keep it): {}", made->key);
  }
  return core::Status::Ok();
}

}  // namespace

core::StatusOr<std::unique_ptr<Server>> Server::Start(const ServerOptions& options) {
  if (core::Status s = options.Validate(); !s.ok()) return s;
  auto log = spdlog::default_logger();
  std::unique_ptr<Server> self(new Server());
  self->options_ = options;

  if (options.db_path != ":memory:" && !storage::IsPostgresUri(options.db_path)) {
    const auto dir = std::filesystem::path(options.db_path).parent_path();
    std::error_code ec;
    if (!dir.empty()) std::filesystem::create_directories(dir, ec);
  }
  storage::StoreOptions store_options;
  store_options.path = options.db_path;
  auto store = storage::Store::Open(store_options);
  if (!store.ok()) return store.status();
  self->store_ = std::move(*store);

  session::DoorReader reader;
  if (options.ocr) {
    ocr::DoorOcrOptions ocr_options;
    ocr_options.tessdata_dir = options.tessdata_dir;
    auto engine = ocr::DoorOcr::Create(ocr_options);
    if (engine.ok()) {
      std::shared_ptr<ocr::DoorOcr> shared(std::move(*engine));
      self->ocr_ = shared;
      self->ocr_available_ = true;
      reader = [shared](std::string_view image) -> core::StatusOr<std::vector<session::ReadText>> {
        auto result = shared->Read(image);
        if (!result.ok()) return result.status();
        std::vector<session::ReadText> texts;
        for (const auto& c : result->candidates) texts.push_back({c.text, c.confidence});
        return texts;
      };
    } else {
      log->warn("door OCR unavailable: {}", engine.status().ToString());
    }
  }

  auto auth = Authenticator::Open(self->store_.get(), options.require_api_keys);
  if (!auth.ok()) return auth.status();
  self->auth_ = std::move(*auth);
  if (auto s = SetUpAdminKey(options, *self->auth_); !s.ok()) return s;

  self->map_catalog_ = std::make_unique<MapCatalog>(self->store_.get());
  ServiceOptions service = options.service;
  service.max_batch_bytes = static_cast<size_t>(options.max_message_bytes);
  if (service.replica_id.empty()) {
    service.replica_id = DefaultReplicaId(options.db_path, options.listen_address);
  }
  self->sessions_ = std::make_unique<SessionManager>(service, self->store_.get(),
                                                     self->map_catalog_.get(), reader);
  if (options.demo_map) {
    auto existing = self->store_->ListBuildings();
    if (!existing.ok()) return existing.status();
    if (existing->empty()) {
      v1::ImportMapRequest demo;
      demo.set_geojson(
          std::string(reinterpret_cast<const char*>(kDemoCampusGeoJson), kDemoCampusGeoJson_size));
      auto imported = self->map_catalog_->Import(demo);
      if (!imported.ok()) {
        return core::FailedPrecondition("importing the demo map: " + imported.status().message());
      }
      log->info("imported the demo campus map ({} buildings, {} doors)",
                imported->building_ids_size(), imported->doors());
    }
  }
  if (auto s = self->map_catalog_->Load(); !s.ok()) return s;
  if (!options.metrics_listen.empty()) {
    self->call_metrics_ = std::make_unique<CallMetrics>();
    auto metrics = MetricsEndpoint::Start(options.metrics_listen, self->sessions_.get(),
                                          self->store_.get(), self->call_metrics_.get());
    if (!metrics.ok()) return metrics.status();
    self->metrics_ = std::move(*metrics);
  }

  self->navigation_ = std::make_unique<NavigationService>(self->sessions_.get(), self->auth_.get());
  self->tracks_ = std::make_unique<TracksService>(self->sessions_.get(), self->auth_.get());
  self->maps_ = std::make_unique<MapsService>(self->sessions_.get(), self->map_catalog_.get(),
                                              self->auth_.get());
  self->keys_ = std::make_unique<KeysService>(self->sessions_.get(), self->auth_.get());

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  auto credentials = ServerCredentialsFor(options);
  if (!credentials.ok()) return credentials.status();
  builder.AddListeningPort(options.listen_address, *credentials, &self->port_);
  // The transport takes up to twice max_message_bytes, so a batch above the
  // limit is refused in its update's problem and the stream goes on (the
  // session layer checks max_message_bytes); only beyond twice the limit
  // does gRPC itself end the stream (RESOURCE_EXHAUSTED).
  if (options.max_connection_age.count() > 0) {
    builder.AddChannelArgument(
        GRPC_ARG_MAX_CONNECTION_AGE_MS,
        static_cast<int>(std::min<int64_t>(options.max_connection_age.count() * 1000, INT32_MAX)));
    builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_AGE_GRACE_MS,
                               static_cast<int>(options.max_connection_age_grace.count() * 1000));
  }
  // A second server on a port that one already serves fails to bind rather
  // than share it (gRPC's default, SO_REUSEPORT, would split the connections
  // between them silently).
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  if (options.keepalive.count() > 0) {
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS,
                               static_cast<int>(options.keepalive.count() * 1000));
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                               static_cast<int>(options.keepalive_timeout.count() * 1000));
    // Ping a connection whose streams are quiet too (a walker standing still
    // sends a batch a second, but a paced GetTrack may be all there is).
    builder.AddChannelArgument(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
    builder.AddChannelArgument(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  }
  builder.SetMaxReceiveMessageSize(static_cast<int>(
      std::min<int64_t>(2 * static_cast<int64_t>(options.max_message_bytes), INT32_MAX)));
  builder.RegisterService(self->navigation_.get());
  builder.RegisterService(self->tracks_.get());
  builder.RegisterService(self->maps_.get());
  builder.RegisterService(self->keys_.get());
  if (self->call_metrics_) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> creators;
    creators.push_back(self->call_metrics_->Factory());
    builder.experimental().SetInterceptorCreators(std::move(creators));
  }
  self->server_ = builder.BuildAndStart();
  if (self->server_ == nullptr || self->port_ == 0) {
    return core::FailedPrecondition("cannot listen on " + options.listen_address);
  }
  self->server_->GetHealthCheckService()->SetServingStatus(true);
  return self;
}

Server::~Server() { Shutdown(); }

int Server::metrics_port() const { return metrics_ ? metrics_->port() : 0; }

void Server::Shutdown() {
  if (shut_down_ || server_ == nullptr) return;
  shut_down_ = true;
  server_->GetHealthCheckService()->SetServingStatus(false);
  sessions_->BeginDrain();
  server_->Shutdown(std::chrono::system_clock::now() + options_.shutdown_grace);
  server_->Wait();
  sessions_->SaveAndDropAll();
}

void Server::Wait() {
  if (server_ != nullptr) server_->Wait();
}

}  // namespace seamnav::server
