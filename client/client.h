// The seamnav client library: a Navigate stream that survives reconnects,
// and thin helpers for the Tracks, Maps and health services.
//
// SessionStream sends SensorBatches with a window of unacknowledged batches
// and hands every BatchUpdate to a callback. If the stream breaks
// (UNAVAILABLE, a server restart, a network cut) it reconnects, resumes the
// session, and resends exactly the batches the server does not hold, so the
// stored track has no gaps and no duplicates. Not thread-safe: one thread
// drives a stream.
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "core/status.h"
#include "seamnav/v1/keys.grpc.pb.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"

namespace seamnav::client {

// A channel to a seamnav server. Every call on it carries
// `authorization: Bearer <api_key>` when api_key is not empty (the one-
// argument form takes it from the environment: SEAMNAV_API_KEY, or the first
// line of the file SEAMNAV_API_KEY_FILE names). The channel speaks TLS when
// SEAMNAV_TLS_CA names the server's CA certificate (PEM), presenting
// SEAMNAV_TLS_CERT and SEAMNAV_TLS_KEY when the server asks for a client
// certificate; else plaintext.
std::shared_ptr<grpc::Channel> Connect(const std::string& address, const std::string& api_key);
// With the caller's channel arguments (e.g. distinct ones for distinct
// connections).
std::shared_ptr<grpc::Channel> Connect(const std::string& address, const std::string& api_key,
                                       grpc::ChannelArguments args);
std::shared_ptr<grpc::Channel> Connect(const std::string& address);
// The key Connect(address) uses (empty: none).
std::string ApiKeyFromEnvironment();

// grpc::Status -> core::Status with the gRPC code name in the message.
core::Status FromGrpc(const grpc::Status& status);

struct StreamOptions {
  int max_inflight = 8;  // unacknowledged batches before Send waits
  // Attempts per outage: a stream that has not resumed after this many
  // gives up. The wait before each attempt doubles from reconnect_delay up
  // to max_reconnect_delay (20 attempts from 250 ms to 2 s: about 36 s,
  // beyond a dead replica's lease, the server's --lease-ms, 10 s by default).
  int max_reconnects = 20;
  std::chrono::milliseconds reconnect_delay{250};
  std::chrono::milliseconds max_reconnect_delay{2000};
  std::chrono::seconds connect_timeout{10};
};

class SessionStream {
 public:
  using UpdateFn = std::function<void(const v1::BatchUpdate&)>;

  static core::StatusOr<std::unique_ptr<SessionStream>> Open(std::shared_ptr<grpc::Channel> channel,
                                                             const v1::OpenSession& open,
                                                             const StreamOptions& options = {});
  // resume_secret: SessionOpened.resume_secret of the session's opening
  // (resume_secret() of the stream that opened it).
  static core::StatusOr<std::unique_ptr<SessionStream>> Resume(
      std::shared_ptr<grpc::Channel> channel, const std::string& session_id,
      const std::string& resume_secret, const StreamOptions& options = {});
  ~SessionStream();

  void set_on_update(UpdateFn fn) { on_update_ = std::move(fn); }
  // Sends one batch (its sequence must follow the previous one's).
  core::Status Send(v1::SensorBatch batch);
  // Waits for every acknowledgement and closes the stream.
  core::Status Close();
  // Drops the stream without closing it (a client dying mid-walk).
  void Abandon();

  const std::string& session_id() const { return session_id_; }
  const v1::SessionOpened& opened() const { return opened_; }
  // What a later Resume must present (kept across reconnects).
  const std::string& resume_secret() const { return resume_secret_; }
  uint64_t last_acked() const { return last_acked_; }
  // Successful reconnects (resumes after a break) so far.
  int reconnects() const { return reconnects_; }
  // The longest outage so far: from the break being seen to the resumed
  // stream (zero without one).
  std::chrono::steady_clock::duration longest_outage() const { return longest_outage_; }
  // Batches refused by a batches-per-second quota (each sent again after
  // the wait the server named).
  int rate_limited() const { return rate_limited_; }
  // When the last reconnect resumed the stream (epoch: never).
  std::chrono::steady_clock::time_point last_resumed() const { return last_resumed_; }

 private:
  SessionStream(std::shared_ptr<grpc::Channel> channel, const StreamOptions& options);
  core::Status Start(const v1::NavigateRequest& first);
  core::Status Reconnect(const core::Status& why);
  // Reads one response; false when the stream ended (status in *end).
  bool ReadOne(grpc::Status* end);
  core::Status Pump(size_t max_unacked);

  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Navigation::Stub> stub_;
  StreamOptions options_;
  std::unique_ptr<grpc::ClientContext> context_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::NavigateRequest, v1::NavigateResponse>> stream_;
  std::string session_id_;
  v1::SessionOpened opened_;
  std::string resume_secret_;
  std::deque<v1::SensorBatch> unacked_;
  uint64_t last_acked_ = 0;
  int reconnects_ = 0;
  int rate_limited_ = 0;
  std::chrono::milliseconds retry_after_{0};  // before the next reconnect
  std::chrono::steady_clock::duration longest_outage_{};
  std::chrono::steady_clock::time_point last_resumed_{};
  bool closed_ = false;
  grpc::StatusCode last_code_ = grpc::StatusCode::OK;  // of the last Start
  bool connect_timed_out_ = false;                     // the last Start found no server
  UpdateFn on_update_;
};

// SERVING? OK, or the reason (health status or RPC error).
core::Status CheckHealth(const std::shared_ptr<grpc::Channel>& channel,
                         std::chrono::milliseconds timeout = std::chrono::milliseconds(3000));

// All points of a stored track (Tracks.GetTrack, unpaced).
core::StatusOr<std::vector<v1::TrackPoint>> GetTrack(const std::shared_ptr<grpc::Channel>& channel,
                                                     const v1::GetTrackRequest& request);

}  // namespace seamnav::client
