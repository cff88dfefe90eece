#include "server/sessions/quotas.h"

#include <algorithm>
#include <cmath>

#include "core/numeric.h"

namespace seamnav::server {

core::Status QuotaOptions::Validate() const {
  constexpr double kMaxRate = 1e6;
  if (!(max_batches_per_s_per_tenant >= 0 && max_batches_per_s_per_tenant <= kMaxRate)) {
    return core::InvalidArgument("max_batches_per_s_per_tenant must be in [0, 1e6] (0: no limit)");
  }
  if (!(max_batches_per_s_per_key >= 0 && max_batches_per_s_per_key <= kMaxRate)) {
    return core::InvalidArgument("max_batches_per_s_per_key must be in [0, 1e6] (0: no limit)");
  }
  if (max_stored_bytes_per_tenant < 0) {
    return core::InvalidArgument("max_stored_bytes_per_tenant must be >= 0 (0: no limit)");
  }
  if (max_stored_bytes_per_key < 0) {
    return core::InvalidArgument("max_stored_bytes_per_key must be >= 0 (0: no limit)");
  }
  if (usage_refresh.count() < 1) return core::InvalidArgument("usage_refresh must be >= 1 s");
  return core::Status::Ok();
}

std::chrono::milliseconds Quotas::Wait(Bucket& bucket, double rate, Clock::time_point now) {
  const double capacity = std::max(1.0, rate * kBurstSeconds);
  if (!bucket.primed) {
    bucket.primed = true;
    bucket.tokens = capacity;
  } else if (now > bucket.filled) {
    const double dt = std::chrono::duration<double>(now - bucket.filled).count();
    bucket.tokens = std::min(capacity, bucket.tokens + dt * rate);
  }
  bucket.filled = std::max(bucket.filled, now);
  // (A steady sender at exactly the rate must not lose to rounding.)
  constexpr double kSlack = 1e-9;
  if (bucket.tokens >= 1 - kSlack) return std::chrono::milliseconds(0);
  return std::chrono::milliseconds(
      static_cast<int64_t>(std::ceil((1 - bucket.tokens) / rate * 1000)));
}

std::optional<QuotaRefusal> Quotas::StorageRefusal(
    const std::string& tenant, const std::optional<std::string>& owner_key) const {
  if (options_.max_stored_bytes_per_tenant > 0) {
    const auto it = tenant_bytes_.find(tenant);
    const int64_t used = it == tenant_bytes_.end() ? 0 : it->second;
    if (used >= options_.max_stored_bytes_per_tenant) {
      return QuotaRefusal{
          core::ResourceExhausted("tenant " + tenant + " stores " + std::to_string(used) +
                                  " bytes (the storage quota per tenant, " +
                                  std::to_string(options_.max_stored_bytes_per_tenant) +
                                  "); delete sessions to make room")};
    }
  }
  if (options_.max_stored_bytes_per_key > 0 && owner_key) {
    const auto it = key_bytes_.find(*owner_key);
    const int64_t used = it == key_bytes_.end() ? 0 : it->second;
    if (used >= options_.max_stored_bytes_per_key) {
      return QuotaRefusal{core::ResourceExhausted(
          "key " + *owner_key + " stores " + std::to_string(used) +
          " bytes (the storage quota per key, " +
          std::to_string(options_.max_stored_bytes_per_key) + "); delete sessions to make room")};
    }
  }
  return std::nullopt;
}

std::optional<QuotaRefusal> Quotas::AdmitBatch(const std::string& tenant, const std::string& key,
                                               const std::optional<std::string>& owner_key,
                                               Clock::time_point now) {
  std::lock_guard<std::mutex> lock(mu_);
  if (auto refused = StorageRefusal(tenant, owner_key)) return refused;
  const double tenant_rate = options_.max_batches_per_s_per_tenant;
  const double key_rate = key.empty() ? 0 : options_.max_batches_per_s_per_key;
  Bucket* tenant_bucket = tenant_rate > 0 ? &tenant_buckets_[tenant] : nullptr;
  Bucket* key_bucket = key_rate > 0 ? &key_buckets_[key] : nullptr;
  auto refuse = [](const std::string& who, double rate, std::chrono::milliseconds wait,
                   const char* per) {
    return QuotaRefusal{
        core::ResourceExhausted(who + " sends more than " + core::FormatNumber(rate) +
                                " batches per second (the limit per " + per +
                                "); send it again in " + std::to_string(wait.count()) + " ms"),
        wait};
  };
  // Both buckets are checked before either gives a token, so a refused
  // batch costs nothing.
  if (tenant_bucket != nullptr) {
    if (const auto wait = Wait(*tenant_bucket, tenant_rate, now); wait.count() > 0) {
      return refuse("tenant " + tenant, tenant_rate, wait, "tenant");
    }
  }
  if (key_bucket != nullptr) {
    if (const auto wait = Wait(*key_bucket, key_rate, now); wait.count() > 0) {
      return refuse("key " + key, key_rate, wait, "key");
    }
  }
  if (tenant_bucket != nullptr) tenant_bucket->tokens = std::max(0.0, tenant_bucket->tokens - 1);
  if (key_bucket != nullptr) key_bucket->tokens = std::max(0.0, key_bucket->tokens - 1);
  return std::nullopt;
}

std::optional<QuotaRefusal> Quotas::AdmitSession(
    const std::string& tenant, const std::optional<std::string>& owner_key) const {
  std::lock_guard<std::mutex> lock(mu_);
  return StorageRefusal(tenant, owner_key);
}

void Quotas::AddStored(const std::string& tenant, const std::optional<std::string>& owner_key,
                       int64_t bytes) {
  if (!options_.limits_storage()) return;
  std::lock_guard<std::mutex> lock(mu_);
  tenant_bytes_[tenant] += bytes;
  if (owner_key) key_bytes_[*owner_key] += bytes;
}

void Quotas::SetUsage(const std::vector<storage::StorageUsage>& usage) {
  std::map<std::string, int64_t> tenants, keys;
  for (const auto& u : usage) {
    tenants[u.tenant_id] += u.bytes;
    if (u.owner_key_id) keys[*u.owner_key_id] += u.bytes;
  }
  std::lock_guard<std::mutex> lock(mu_);
  tenant_bytes_ = std::move(tenants);
  key_bytes_ = std::move(keys);
}

int64_t Quotas::tenant_bytes(const std::string& tenant) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = tenant_bytes_.find(tenant);
  return it == tenant_bytes_.end() ? 0 : it->second;
}

int64_t Quotas::key_bytes(const std::string& key) const {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = key_bytes_.find(key);
  return it == key_bytes_.end() ? 0 : it->second;
}

}  // namespace seamnav::server
