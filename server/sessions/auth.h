// Who is calling: API keys, tenants and roles, without the transport.
//
// A key is "snk_" + a 16-hex-digit key id + "_" + 64 hex digits of secret
// (256 bits from the OS's CSPRNG). The store keeps the SHA-256 of the whole
// key, never the key; it is shown once, when created. The gRPC edge passes
// the `authorization: Bearer <key>` metadata of every call to Authenticate,
// which answers a Principal (tenant, role, key id) or UNAUTHENTICATED.
//
// Roles: `device` opens and resumes its own sessions and reads their tracks;
// `viewer` reads every track of its tenant; `admin` does both, and imports
// maps, reprocesses sessions and manages its tenant's keys. The admins of the
// operator's tenant ("default") may also create keys for other tenants.
// Another tenant's session is NOT_FOUND, as if it did not exist; a role
// that may not do something gets PERMISSION_DENIED.
//
// With keys not required (ServerOptions::require_api_keys false: embedding,
// tests), a call without a key is the admin of the default tenant; a call
// with a key is still checked.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/status.h"
#include "server/storage/records.h"
#include "server/storage/store.h"

namespace seamnav::server {

inline constexpr char kDefaultTenant[] = "default";

enum class Role { kDevice, kViewer, kAdmin };
const char* RoleName(Role role);  // "device", "viewer", "admin"
// INVALID_ARGUMENT naming the accepted roles.
core::StatusOr<Role> ParseRole(std::string_view name);

struct Principal {
  std::string tenant_id = kDefaultTenant;
  Role role = Role::kAdmin;
  std::string key_id;  // empty: no key (keys not required)

  bool may_stream() const { return role != Role::kViewer; }
  bool is_admin() const { return role == Role::kAdmin; }
  // Whether the session (tenant, opening key) is this principal's to see:
  // its tenant's, and for a device key only the sessions it opened.
  bool Sees(const storage::SessionRecord& session) const;
  bool Sees(std::string_view session_tenant_id,
            const std::optional<std::string>& owner_key_id) const;
  std::string Describe() const;  // "tenant/role/key" for logs
};

// A key just made: its record (as stored) and the key itself (shown once).
struct NewApiKey {
  storage::ApiKeyRecord record;
  std::string key;
};

// Tenant ids: 1-64 characters of [A-Za-z0-9._-]. INVALID_ARGUMENT naming
// `field` otherwise.
core::Status CheckTenantId(std::string_view tenant_id, std::string_view field);

// Where a device's learned state is stored for a tenant: the device id
// itself in the default tenant (databases from before tenants keep theirs),
// else tenant + U+001F + device id (device ids refuse control characters, so
// two tenants' devices never share a row).
std::string DeviceKey(std::string_view tenant_id, std::string_view device_id);

// The stored session `session_id` if `principal` sees it; a session it does
// not see is NOT_FOUND with the same message as one that does not exist.
core::StatusOr<storage::SessionRecord> LoadVisibleSession(const storage::Store& store,
                                                          const Principal& principal,
                                                          std::string_view session_id);
// That NOT_FOUND.
core::Status SessionNotFound(std::string_view session_id);

class Authenticator {
 public:
  // Loads the keys from the store (it must outlive the Authenticator).
  // refresh: see Authenticate.
  static core::StatusOr<std::unique_ptr<Authenticator>> Open(
      storage::Store* store, bool require_keys,
      std::chrono::milliseconds refresh = std::chrono::seconds(10));

  bool require_keys() const { return require_keys_; }
  bool has_keys() const;

  // From the `authorization` metadata (absent: nullopt). UNAUTHENTICATED
  // for a missing key when keys are required, a malformed header, an
  // unknown or revoked key; the message never echoes the key.
  // Keys made or revoked by another replica on the same database count too:
  // the keys are read again from the store when they are older than
  // `refresh` (so a revocation elsewhere holds here within it), and at once
  // (at most once a second) when a key is not known here.
  core::StatusOr<Principal> Authenticate(
      const std::optional<std::string_view>& authorization) const;

  // Reads every key from the store again, unless another thread did since
  // `seen` (the time of the read the caller found stale).
  core::Status Refresh(std::chrono::steady_clock::time_point seen = {}) const;

  // Makes and stores a key (synchronously: not from a storage callback).
  core::StatusOr<NewApiKey> CreateKey(std::string_view tenant_id, Role role, std::string label);
  // Stores a key given from outside (the first admin key by flag or
  // environment), unless it is stored already. INVALID_ARGUMENT for a
  // string that is not a key.
  core::Status AddKey(std::string_view key, std::string_view tenant_id, Role role,
                      std::string label);
  // NOT_FOUND for an unknown key or one of another tenant (unless `by` may
  // manage every tenant).
  core::Status Revoke(std::string_view key_id, const Principal& by);
  // The keys `by` may manage: its tenant's, or every tenant's for the
  // operator's admins.
  std::vector<storage::ApiKeyRecord> List(const Principal& by) const;
  // Whether `by` may manage keys of `tenant_id`.
  static bool MayManage(const Principal& by, std::string_view tenant_id);

 private:
  Authenticator(storage::Store* store, bool require_keys, std::chrono::milliseconds refresh)
      : store_(store), require_keys_(require_keys), refresh_(refresh) {}

  storage::Store* store_;
  bool require_keys_;
  std::chrono::milliseconds refresh_;
  mutable std::mutex mu_;
  // Refreshed by a const Authenticate: mutable, under mu_.
  mutable std::unordered_map<std::string, storage::ApiKeyRecord> by_hash_;  // live keys only
  mutable std::unordered_map<std::string, storage::ApiKeyRecord> by_id_;    // every key
  mutable std::chrono::steady_clock::time_point refreshed_at_{};
  mutable std::mutex refresh_mu_;  // one reload at a time
};

}  // namespace seamnav::server
