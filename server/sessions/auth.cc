#include "server/sessions/auth.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <tuple>
#include <utility>

#include "server/sessions/secrets.h"

namespace seamnav::server {

namespace {

constexpr std::string_view kKeyPrefix = "snk_";
constexpr size_t kKeyIdHex = 16;   // 64 bits: an id, not a secret
constexpr size_t kSecretHex = 64;  // 256 bits

bool IsHex(std::string_view s) {
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'); });
}

// The key id of a well-formed key, else nullopt.
std::optional<std::string> KeyIdOf(std::string_view key) {
  if (key.size() != kKeyPrefix.size() + kKeyIdHex + 1 + kSecretHex) return std::nullopt;
  if (key.substr(0, kKeyPrefix.size()) != kKeyPrefix) return std::nullopt;
  const std::string_view id = key.substr(kKeyPrefix.size(), kKeyIdHex);
  if (key[kKeyPrefix.size() + kKeyIdHex] != '_') return std::nullopt;
  const std::string_view secret = key.substr(kKeyPrefix.size() + kKeyIdHex + 1);
  if (!IsHex(id) || !IsHex(secret)) return std::nullopt;
  return std::string(id);
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

const char* RoleName(Role role) {
  switch (role) {
    case Role::kDevice:
      return "device";
    case Role::kViewer:
      return "viewer";
    case Role::kAdmin:
      return "admin";
  }
  return "unknown";
}

core::StatusOr<Role> ParseRole(std::string_view name) {
  for (Role r : {Role::kDevice, Role::kViewer, Role::kAdmin}) {
    if (name == RoleName(r)) return r;
  }
  return core::InvalidArgument("role must be device, viewer or admin, got '" +
                               std::string(name.substr(0, 32)) + "'");
}

bool Principal::Sees(const storage::SessionRecord& session) const {
  return Sees(session.tenant_id, session.owner_key_id);
}

bool Principal::Sees(std::string_view session_tenant_id,
                     const std::optional<std::string>& owner_key_id) const {
  if (session_tenant_id != tenant_id) return false;
  if (role != Role::kDevice) return true;
  return owner_key_id && *owner_key_id == key_id;
}

std::string Principal::Describe() const {
  return tenant_id + "/" + RoleName(role) + "/" + (key_id.empty() ? "-" : key_id);
}

core::Status SessionNotFound(std::string_view session_id) {
  // As the store words it (tables::ReadSession), so that the answer does not
  // tell a foreign session from a missing one.
  return core::NotFound("sessions: load \"" + std::string(session_id) + "\": no such session");
}

core::StatusOr<storage::SessionRecord> LoadVisibleSession(const storage::Store& store,
                                                          const Principal& principal,
                                                          std::string_view session_id) {
  auto record = store.LoadSession(session_id);
  if (!record.ok()) return record.status();
  if (!principal.Sees(*record)) return SessionNotFound(session_id);
  return record;
}

core::Status CheckTenantId(std::string_view tenant_id, std::string_view field) {
  if (tenant_id.empty() || tenant_id.size() > 64) {
    return core::InvalidArgument(std::string(field) + " must be 1-64 characters, got " +
                                 std::to_string(tenant_id.size()));
  }
  for (char c : tenant_id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) {
      return core::InvalidArgument(std::string(field) +
                                   " may hold only letters, digits, '.', '_' and '-'");
    }
  }
  return core::Status::Ok();
}

std::string DeviceKey(std::string_view tenant_id, std::string_view device_id) {
  if (tenant_id == kDefaultTenant) return std::string(device_id);
  std::string key(tenant_id);
  key += '\x1f';
  key += device_id;
  return key;
}

core::StatusOr<std::unique_ptr<Authenticator>> Authenticator::Open(
    storage::Store* store, bool require_keys, std::chrono::milliseconds refresh) {
  std::unique_ptr<Authenticator> auth(new Authenticator(store, require_keys, refresh));
  if (auto s = auth->Refresh(); !s.ok()) return s;
  return auth;
}

core::Status Authenticator::Refresh(std::chrono::steady_clock::time_point seen) const {
  std::lock_guard<std::mutex> one(refresh_mu_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (refreshed_at_ > seen && seen != std::chrono::steady_clock::time_point{}) {
      return core::Status::Ok();
    }
  }
  const auto started = std::chrono::steady_clock::now();
  auto keys = store_->LoadApiKeys();
  if (!keys.ok()) return keys.status();
  std::unordered_map<std::string, storage::ApiKeyRecord> by_hash, by_id;
  for (storage::ApiKeyRecord& k : *keys) {
    if (!k.revoked_unix_ms) by_hash[k.secret_sha256] = k;
    by_id[k.key_id] = std::move(k);
  }
  std::lock_guard<std::mutex> lock(mu_);
  by_hash_.swap(by_hash);
  by_id_.swap(by_id);
  refreshed_at_ = started;
  return core::Status::Ok();
}

bool Authenticator::has_keys() const {
  std::lock_guard<std::mutex> lock(mu_);
  return !by_hash_.empty();
}

core::StatusOr<Principal> Authenticator::Authenticate(
    const std::optional<std::string_view>& authorization) const {
  if (!authorization) {
    if (require_keys_) {
      return core::Unauthenticated("an API key is required: send 'authorization: Bearer <key>'");
    }
    return Principal{};
  }
  std::string_view value = *authorization;
  constexpr std::string_view kBearer = "bearer ";
  if (value.size() <= kBearer.size() ||
      !std::equal(kBearer.begin(), kBearer.end(), value.begin(), [](char a, char b) {
        return a == std::tolower(static_cast<unsigned char>(b));
      })) {
    return core::Unauthenticated("authorization must be 'Bearer <key>'");
  }
  value.remove_prefix(kBearer.size());
  if (!KeyIdOf(value)) return core::Unauthenticated("authorization: not a seamnav API key");
  const std::string hash = Sha256(value);
  {
    // Stale keys, or a key unknown here: read them again (another replica
    // may have made or revoked keys); a failed read keeps what is known.
    const auto now = std::chrono::steady_clock::now();
    bool stale = false;
    std::chrono::steady_clock::time_point seen;
    {
      std::lock_guard<std::mutex> lock(mu_);
      seen = refreshed_at_;
      const auto age = now - refreshed_at_;
      stale = age > refresh_ || (by_hash_.count(hash) == 0 && age > std::chrono::seconds(1));
    }
    if (stale) (void)Refresh(seen);
  }
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = by_hash_.find(hash);
  if (it == by_hash_.end() || !SecretMatches(value, it->second.secret_sha256)) {
    return core::Unauthenticated("authorization: unknown or revoked API key");
  }
  Principal p;
  p.tenant_id = it->second.tenant_id;
  p.role = *ParseRole(it->second.role);
  p.key_id = it->second.key_id;
  return p;
}

core::StatusOr<NewApiKey> Authenticator::CreateKey(std::string_view tenant_id, Role role,
                                                   std::string label) {
  if (auto s = CheckTenantId(tenant_id, "tenant_id"); !s.ok()) return s;
  if (label.size() > 256) return core::InvalidArgument("label must be at most 256 bytes");
  NewApiKey out;
  out.key = std::string(kKeyPrefix) + RandomHex(kKeyIdHex / 2) + "_" + RandomHex(kSecretHex / 2);
  out.record.key_id = *KeyIdOf(out.key);
  out.record.tenant_id = std::string(tenant_id);
  out.record.role = RoleName(role);
  out.record.secret_sha256 = Sha256(out.key);
  out.record.label = std::move(label);
  if (auto s = store_->SaveApiKeySync(out.record); !s.ok()) return s;
  // The stored creation time is the store's clock; keep ours close to it.
  if (auto keys = store_->LoadApiKeys(); keys.ok()) {
    for (const auto& k : *keys) {
      if (k.key_id == out.record.key_id) out.record = k;
    }
  }
  std::lock_guard<std::mutex> lock(mu_);
  by_hash_[out.record.secret_sha256] = out.record;
  by_id_[out.record.key_id] = out.record;
  return out;
}

core::Status Authenticator::AddKey(std::string_view key, std::string_view tenant_id, Role role,
                                   std::string label) {
  const std::optional<std::string> id = KeyIdOf(key);
  if (!id) {
    return core::InvalidArgument(
        "not an API key: expected snk_<16 hex digits>_<64 hex digits> (seamnav keys create "
        "prints one)");
  }
  if (auto s = CheckTenantId(tenant_id, "tenant_id"); !s.ok()) return s;
  const std::string hash = Sha256(key);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (by_hash_.count(hash)) return core::Status::Ok();
    if (by_id_.count(*id)) {
      return core::FailedPrecondition("API key " + *id + " exists with another secret or revoked");
    }
  }
  storage::ApiKeyRecord record;
  record.key_id = *id;
  record.tenant_id = std::string(tenant_id);
  record.role = RoleName(role);
  record.secret_sha256 = hash;
  record.label = std::move(label);
  if (auto s = store_->SaveApiKeySync(record); !s.ok()) {
    // Another replica starting with the same key may have stored it first.
    if (Refresh().ok()) {
      std::lock_guard<std::mutex> lock(mu_);
      if (by_hash_.count(hash)) return core::Status::Ok();
    }
    return s;
  }
  std::lock_guard<std::mutex> lock(mu_);
  by_hash_[hash] = record;
  by_id_[*id] = std::move(record);
  return core::Status::Ok();
}

bool Authenticator::MayManage(const Principal& by, std::string_view tenant_id) {
  return by.is_admin() && (by.tenant_id == tenant_id || by.tenant_id == kDefaultTenant);
}

core::Status Authenticator::Revoke(std::string_view key_id, const Principal& by) {
  std::string hash;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto it = by_id_.find(std::string(key_id));
    if (it == by_id_.end() || !MayManage(by, it->second.tenant_id)) {
      return core::NotFound("no API key " + std::string(key_id.substr(0, 64)));
    }
    if (it->second.revoked_unix_ms) return core::Status::Ok();
    hash = it->second.secret_sha256;
  }
  const int64_t now = NowMs();
  if (auto s = store_->RevokeApiKeySync(std::string(key_id), now); !s.ok()) return s;
  std::lock_guard<std::mutex> lock(mu_);
  by_hash_.erase(hash);
  by_id_[std::string(key_id)].revoked_unix_ms = now;
  return core::Status::Ok();
}

std::vector<storage::ApiKeyRecord> Authenticator::List(const Principal& by) const {
  std::vector<storage::ApiKeyRecord> out;
  std::lock_guard<std::mutex> lock(mu_);
  for (const auto& [id, k] : by_id_) {
    if (MayManage(by, k.tenant_id)) out.push_back(k);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return std::tie(a.tenant_id, a.created_unix_ms, a.key_id) <
           std::tie(b.tenant_id, b.created_unix_ms, b.key_id);
  });
  return out;
}

}  // namespace seamnav::server
