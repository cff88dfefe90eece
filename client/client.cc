#include "client/client.h"

#include <grpcpp/support/client_interceptor.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <thread>
#include <vector>

#include "grpc/health/v1/health.grpc.pb.h"
#include "proto/grpc_status_name.h"

namespace seamnav::client {
namespace {

// Errors after which resuming the session can help.
bool Retryable(grpc::StatusCode code) {
  return code == grpc::StatusCode::UNAVAILABLE || code == grpc::StatusCode::CANCELLED ||
         code == grpc::StatusCode::ABORTED || code == grpc::StatusCode::UNKNOWN ||
         code == grpc::StatusCode::INTERNAL || code == grpc::StatusCode::DEADLINE_EXCEEDED;
}

// The wait before attempt `attempt` (0-based) of an outage.
std::chrono::milliseconds ReconnectDelay(const StreamOptions& options, int attempt) {
  auto delay = options.reconnect_delay;
  for (int i = 0; i < attempt && delay < options.max_reconnect_delay; ++i) delay *= 2;
  return std::min(delay, std::max(options.max_reconnect_delay, options.reconnect_delay));
}

}  // namespace

namespace {

// Adds the API key to the initial metadata of every call of the channel
// (call credentials would need a secure channel; a key also travels over
// plaintext loopback).
class ApiKeyInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit ApiKeyInterceptor(const std::string* header) : header_(header) {}
  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->insert({"authorization", *header_});
    }
    methods->Proceed();
  }

 private:
  const std::string* header_;
};

class ApiKeyInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit ApiKeyInterceptorFactory(const std::string& key) : header_("Bearer " + key) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* /*info*/) override {
    return new ApiKeyInterceptor(&header_);
  }

 private:
  const std::string header_;  // the channel owns the factory, which outlives its calls
};

}  // namespace

std::string ApiKeyFromEnvironment() {
  if (const char* key = std::getenv("SEAMNAV_API_KEY"); key != nullptr && *key != '\0') {
    return key;
  }
  if (const char* file = std::getenv("SEAMNAV_API_KEY_FILE"); file != nullptr && *file != '\0') {
    std::ifstream in(file);
    std::string key;
    if (in && std::getline(in, key)) return key;
  }
  return "";
}

std::shared_ptr<grpc::Channel> Connect(const std::string& address, const std::string& api_key) {
  return Connect(address, api_key, grpc::ChannelArguments());
}

namespace {

std::string ReadFileOrEmpty(const char* path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// TLS when SEAMNAV_TLS_CA names the server's CA (PEM), with a client
// certificate (SEAMNAV_TLS_CERT, SEAMNAV_TLS_KEY) for mutual TLS; else
// plaintext.
std::shared_ptr<grpc::ChannelCredentials> ChannelCredentialsFromEnvironment() {
  const char* ca = std::getenv("SEAMNAV_TLS_CA");
  if (ca == nullptr || *ca == '\0') return grpc::InsecureChannelCredentials();
  grpc::SslCredentialsOptions ssl;
  ssl.pem_root_certs = ReadFileOrEmpty(ca);
  const char* cert = std::getenv("SEAMNAV_TLS_CERT");
  const char* key = std::getenv("SEAMNAV_TLS_KEY");
  if (cert != nullptr && *cert != '\0' && key != nullptr && *key != '\0') {
    ssl.pem_cert_chain = ReadFileOrEmpty(cert);
    ssl.pem_private_key = ReadFileOrEmpty(key);
  }
  return grpc::SslCredentials(ssl);
}

}  // namespace

std::shared_ptr<grpc::Channel> Connect(const std::string& address, const std::string& api_key,
                                       grpc::ChannelArguments args) {
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  const auto credentials = ChannelCredentialsFromEnvironment();
  if (api_key.empty()) return grpc::CreateCustomChannel(address, credentials, args);
  std::vector<std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>> factories;
  factories.push_back(std::make_unique<ApiKeyInterceptorFactory>(api_key));
  return grpc::experimental::CreateCustomChannelWithInterceptors(address, credentials, args,
                                                                 std::move(factories));
}

std::shared_ptr<grpc::Channel> Connect(const std::string& address) {
  return Connect(address, ApiKeyFromEnvironment());
}

core::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return core::Status::Ok();
  const std::string message =
      std::string(grpc_names::StatusCodeName(status.error_code())) + ": " + status.error_message();
  switch (status.error_code()) {
    case grpc::StatusCode::INVALID_ARGUMENT:
      return core::InvalidArgument(message);
    case grpc::StatusCode::NOT_FOUND:
      return core::NotFound(message);
    case grpc::StatusCode::OUT_OF_RANGE:
      return core::OutOfRange(message);
    case grpc::StatusCode::DATA_LOSS:
      return core::Status(core::StatusCode::kDataLoss, message);
    case grpc::StatusCode::UNAVAILABLE:  // worth another try
      return core::Unavailable(message);
    default:
      return core::FailedPrecondition(message);
  }
}

SessionStream::SessionStream(std::shared_ptr<grpc::Channel> channel, const StreamOptions& options)
    : channel_(std::move(channel)), stub_(v1::Navigation::NewStub(channel_)), options_(options) {}

SessionStream::~SessionStream() {
  if (!closed_) Abandon();
}

core::StatusOr<std::unique_ptr<SessionStream>> SessionStream::Open(
    std::shared_ptr<grpc::Channel> channel, const v1::OpenSession& open,
    const StreamOptions& options) {
  std::unique_ptr<SessionStream> s(new SessionStream(std::move(channel), options));
  v1::NavigateRequest first;
  *first.mutable_open() = open;
  if (auto st = s->Start(first); !st.ok()) return st;
  return s;
}

core::StatusOr<std::unique_ptr<SessionStream>> SessionStream::Resume(
    std::shared_ptr<grpc::Channel> channel, const std::string& session_id,
    const std::string& resume_secret, const StreamOptions& options) {
  std::unique_ptr<SessionStream> s(new SessionStream(std::move(channel), options));
  s->resume_secret_ = resume_secret;
  v1::NavigateRequest first;
  first.mutable_resume()->set_session_id(session_id);
  first.mutable_resume()->set_resume_secret(resume_secret);
  // Resuming is idempotent, so a stream that fails after connecting (the
  // connection a dead stream shared going away) is retried like a reconnect;
  // no server within connect_timeout, or its answer (NOT_FOUND, ...), is final.
  for (int attempt = 0;; ++attempt) {
    auto st = s->Start(first);
    if (st.ok()) break;
    if (s->connect_timed_out_ || !Retryable(s->last_code_) || attempt >= options.max_reconnects) {
      return st;
    }
    std::this_thread::sleep_for(ReconnectDelay(options, attempt));
  }
  s->last_acked_ = s->opened_.last_sequence();
  return s;
}

core::Status SessionStream::Start(const v1::NavigateRequest& first) {
  context_ = std::make_unique<grpc::ClientContext>();
  context_->set_wait_for_ready(true);
  last_code_ = grpc::StatusCode::UNAVAILABLE;
  connect_timed_out_ = false;
  if (!channel_->WaitForConnected(std::chrono::system_clock::now() + options_.connect_timeout)) {
    connect_timed_out_ = true;
    return core::FailedPrecondition("UNAVAILABLE: cannot connect to the server");
  }
  stream_ = stub_->Navigate(context_.get());
  v1::NavigateResponse response;
  if (!stream_->Write(first) || !stream_->Read(&response)) {
    const grpc::Status s = stream_->Finish();
    stream_.reset();
    last_code_ = s.ok() ? grpc::StatusCode::UNAVAILABLE : s.error_code();
    return FromGrpc(s.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "no answer") : s);
  }
  last_code_ = grpc::StatusCode::OK;
  if (!response.has_opened()) {
    return core::FailedPrecondition("the server answered the opening with an update");
  }
  opened_ = response.opened();
  session_id_ = opened_.session_id();
  if (!opened_.resume_secret().empty()) resume_secret_ = opened_.resume_secret();
  return core::Status::Ok();
}

bool SessionStream::ReadOne(grpc::Status* end) {
  v1::NavigateResponse response;
  if (!stream_->Read(&response)) {
    const grpc::Status s = stream_->Finish();
    stream_.reset();
    *end = s.ok() ? grpc::Status(grpc::StatusCode::UNAVAILABLE, "the stream ended early") : s;
    return false;
  }
  if (!response.has_update()) return true;
  const auto& u = response.update();
  if (u.has_problem() && u.problem().retry_after_ms() > 0) {
    // Over a batches-per-second quota: this batch and the ones sent after it
    // were refused. End this stream; the reconnect waits as told, resumes
    // and sends them again.
    constexpr int64_t kMaxWaitMs = 60'000;
    retry_after_ = std::chrono::milliseconds(std::min(u.problem().retry_after_ms(), kMaxWaitMs));
    ++rate_limited_;
    context_->TryCancel();
    stream_->Finish();
    stream_.reset();
    *end = grpc::Status(grpc::StatusCode::UNAVAILABLE, u.problem().message());
    return false;
  }
  // One answer per batch, in order: this one answers the oldest unanswered.
  if (!unacked_.empty()) unacked_.pop_front();
  last_acked_ = std::max(last_acked_, u.sequence());
  if (on_update_) on_update_(u);
  return true;
}

core::Status SessionStream::Reconnect(const core::Status& why) {
  const auto broke = std::chrono::steady_clock::now();
  core::Status last = why;
  if (retry_after_.count() > 0) {
    std::this_thread::sleep_for(retry_after_);
    retry_after_ = {};
  }
  for (int attempt = 0;; ++attempt) {
    if (attempt >= options_.max_reconnects) {
      return core::FailedPrecondition("gave up after " + std::to_string(attempt) +
                                      " attempts to resume; last error: " + last.message());
    }
    std::this_thread::sleep_for(ReconnectDelay(options_, attempt));
    if (context_) context_->TryCancel();
    stream_.reset();
    v1::NavigateRequest first;
    first.mutable_resume()->set_session_id(session_id_);
    first.mutable_resume()->set_last_acked_sequence(last_acked_);
    first.mutable_resume()->set_resume_secret(resume_secret_);
    if (auto s = Start(first); !s.ok()) {
      // No server answering (connect_timeout), or one refusing for now (a
      // replica that does not hold the session yet: UNAVAILABLE): again.
      last = s;
      if (connect_timed_out_ || Retryable(last_code_)) continue;
      return s;
    }
    // The server holds everything up to last_sequence: resend only the rest.
    const uint64_t held = opened_.last_sequence();
    while (!unacked_.empty() && unacked_.front().sequence() <= held) unacked_.pop_front();
    last_acked_ = std::max(last_acked_, held);
    bool ok = true;
    for (const auto& b : unacked_) {
      v1::NavigateRequest r;
      *r.mutable_batch() = b;
      if (!stream_->Write(r)) {
        ok = false;
        break;
      }
    }
    if (ok) {
      ++reconnects_;
      last_resumed_ = std::chrono::steady_clock::now();
      longest_outage_ = std::max(longest_outage_, last_resumed_ - broke);
      return core::Status::Ok();
    }
  }
}

core::Status SessionStream::Pump(size_t max_unacked) {
  while (unacked_.size() > max_unacked) {
    grpc::Status end;
    if (!ReadOne(&end)) {
      if (!Retryable(end.error_code())) return FromGrpc(end);
      if (auto s = Reconnect(FromGrpc(end)); !s.ok()) return s;
    }
  }
  return core::Status::Ok();
}

core::Status SessionStream::Send(v1::SensorBatch batch) {
  if (closed_) return core::FailedPrecondition("the stream is closed");
  unacked_.push_back(batch);
  v1::NavigateRequest r;
  *r.mutable_batch() = std::move(batch);
  if (stream_ == nullptr || !stream_->Write(r)) {
    grpc::Status why(grpc::StatusCode::UNAVAILABLE, "write failed");
    if (stream_ != nullptr) {
      // Drain what was answered before the break, then resume.
      while (ReadOne(&why)) {
      }
    }
    if (!Retryable(why.error_code())) return FromGrpc(why);
    if (auto s = Reconnect(FromGrpc(why)); !s.ok()) return s;
  }
  return Pump(static_cast<size_t>(options_.max_inflight));
}

core::Status SessionStream::Close() {
  if (closed_) return core::Status::Ok();
  if (auto s = Pump(0); !s.ok()) return s;
  closed_ = true;
  if (stream_ == nullptr) return core::Status::Ok();
  stream_->WritesDone();
  v1::NavigateResponse extra;
  while (stream_->Read(&extra)) {
    if (extra.has_update() && on_update_) on_update_(extra.update());
  }
  const grpc::Status s = stream_->Finish();
  stream_.reset();
  return FromGrpc(s);
}

void SessionStream::Abandon() {
  closed_ = true;
  if (context_) context_->TryCancel();
  if (stream_) {
    (void)stream_->Finish();
    stream_.reset();
  }
}

core::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel,
                         std::chrono::milliseconds timeout) {
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + timeout);
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status s = stub->Check(&context, request, &response);
  if (!s.ok()) return FromGrpc(s);
  if (response.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return core::FailedPrecondition(
        "health: " + grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()));
  }
  return core::Status::Ok();
}

core::StatusOr<std::vector<v1::TrackPoint>> GetTrack(const std::shared_ptr<grpc::Channel>& channel,
                                                     const v1::GetTrackRequest& request) {
  auto stub = v1::Tracks::NewStub(channel);
  grpc::ClientContext context;
  auto reader = stub->GetTrack(&context, request);
  std::vector<v1::TrackPoint> points;
  v1::TrackChunk chunk;
  while (reader->Read(&chunk)) {
    for (auto& p : *chunk.mutable_points()) points.push_back(std::move(p));
  }
  const grpc::Status s = reader->Finish();
  if (!s.ok()) return FromGrpc(s);
  return points;
}

}  // namespace seamnav::client
