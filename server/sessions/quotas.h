// Quotas per tenant and per API key on what a session may send and keep:
// batches per second (a token bucket each) and bytes stored (raw batches and
// track points). Live-session counts are limited by the session manager
// itself (ServiceOptions::max_sessions_per_*).
//
// Batches per second: each tenant and each key has a bucket of
// rate * kBurstSeconds batches (at least one), refilled at `rate` per second,
// so a phone that buffered half a minute offline may send it at once; a
// batch that finds an empty bucket is refused (RESOURCE_EXHAUSTED, with the
// time until the next batch is admitted) and takes no token.
//
// Bytes stored: the usage per tenant and per device key is read from the
// store (Store::LoadStorageUsage) at start and every refresh (a minute), so
// it includes what other replicas wrote and what was deleted; between
// refreshes this replica adds what it commits. A session over its quota
// cannot open, and its batches are refused until usage falls (deletion,
// retention) or the quota is raised.
//
// Thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "server/storage/records.h"

namespace seamnav::server {

struct QuotaOptions {
  // 0: no limit.
  double max_batches_per_s_per_tenant = 0;
  double max_batches_per_s_per_key = 0;
  int64_t max_stored_bytes_per_tenant = 0;
  int64_t max_stored_bytes_per_key = 0;  // per device key (the sessions it opened)
  std::chrono::seconds usage_refresh{60};

  bool limits_storage() const {
    return max_stored_bytes_per_tenant > 0 || max_stored_bytes_per_key > 0;
  }
  core::Status Validate() const;
};

// What a refusal says: RESOURCE_EXHAUSTED naming the quota, and for a rate
// limit how long until the batch would be admitted (0: not transient).
struct QuotaRefusal {
  core::Status status;
  std::chrono::milliseconds retry_after{0};
};

class Quotas {
 public:
  using Clock = std::chrono::steady_clock;
  // A bucket holds this many seconds of batches at its rate.
  static constexpr double kBurstSeconds = 30;

  explicit Quotas(QuotaOptions options) : options_(options) {}

  const QuotaOptions& options() const { return options_; }

  // A batch of a session of `tenant` sent with `key` ("": none) and opened by
  // `owner_key` (a device key, or none): admitted (a token taken from each
  // bucket) or refused, by the rate or the storage quota.
  std::optional<QuotaRefusal> AdmitBatch(const std::string& tenant, const std::string& key,
                                         const std::optional<std::string>& owner_key,
                                         Clock::time_point now);
  // Whether a session of `tenant` opened by `owner_key` may open (storage).
  std::optional<QuotaRefusal> AdmitSession(const std::string& tenant,
                                           const std::optional<std::string>& owner_key) const;
  // Bytes this replica committed for such a session.
  void AddStored(const std::string& tenant, const std::optional<std::string>& owner_key,
                 int64_t bytes);
  // The usage as stored (replaces what was counted).
  void SetUsage(const std::vector<storage::StorageUsage>& usage);
  int64_t tenant_bytes(const std::string& tenant) const;
  int64_t key_bytes(const std::string& key) const;

 private:
  struct Bucket {
    double tokens = 0;
    Clock::time_point filled{};
    bool primed = false;
  };
  // Refills the bucket to `now`; the wait until it holds one token (0: it does).
  static std::chrono::milliseconds Wait(Bucket& bucket, double rate, Clock::time_point now);
  std::optional<QuotaRefusal> StorageRefusal(const std::string& tenant,
                                             const std::optional<std::string>& owner_key) const;

  QuotaOptions options_;
  mutable std::mutex mu_;
  std::map<std::string, Bucket> tenant_buckets_, key_buckets_;
  std::map<std::string, int64_t> tenant_bytes_, key_bytes_;
};

}  // namespace seamnav::server
