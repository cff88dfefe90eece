#include <spdlog/spdlog.h>

#include "server/service.h"

namespace seamnav::server {

namespace {

void FillInfo(const storage::ApiKeyRecord& k, v1::KeyInfo* info) {
  info->set_key_id(k.key_id);
  info->set_tenant_id(k.tenant_id);
  info->set_role(k.role);
  info->set_label(k.label);
  info->set_created_unix_ms(k.created_unix_ms);
  if (k.revoked_unix_ms) info->set_revoked_unix_ms(*k.revoked_unix_ms);
}

core::Status RequireAdmin(const Principal& principal) {
  if (principal.is_admin()) return core::Status::Ok();
  return core::PermissionDenied("managing API keys takes an admin key");
}

}  // namespace

grpc::ServerUnaryReactor* KeysService::CreateKey(grpc::CallbackServerContext* context,
                                                 const v1::CreateKeyRequest* request,
                                                 v1::CreateKeyResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request, response](const Principal& principal) -> core::Status {
                    if (auto s = RequireAdmin(principal); !s.ok()) return s;
                    const std::string tenant =
                        request->tenant_id().empty() ? principal.tenant_id : request->tenant_id();
                    if (!Authenticator::MayManage(principal, tenant)) {
                      return core::PermissionDenied(
                          "only the default tenant's admins create keys for other tenants");
                    }
                    auto role = ParseRole(request->role());
                    if (!role.ok()) return role.status();
                    auto made = auth_->CreateKey(tenant, *role, request->label());
                    if (!made.ok()) return made.status();
                    FillInfo(made->record, response->mutable_key());
                    response->set_api_key(made->key);
                    ServiceLog()->info("API key {} ({} of tenant {}) created by {}",
                                       made->record.key_id, made->record.role, tenant,
                                       principal.Describe());
                    return core::Status::Ok();
                  });
}

grpc::ServerUnaryReactor* KeysService::ListKeys(grpc::CallbackServerContext* context,
                                                const v1::ListKeysRequest* /*request*/,
                                                v1::ListKeysResponse* response) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, response](const Principal& principal) -> core::Status {
                    if (auto s = RequireAdmin(principal); !s.ok()) return s;
                    for (const auto& k : auth_->List(principal)) FillInfo(k, response->add_keys());
                    return core::Status::Ok();
                  });
}

grpc::ServerUnaryReactor* KeysService::RevokeKey(grpc::CallbackServerContext* context,
                                                 const v1::RevokeKeyRequest* request,
                                                 v1::RevokeKeyResponse* /*response*/) {
  return RunUnary(context, *auth_, sessions_->pool(),
                  [this, request](const Principal& principal) -> core::Status {
                    if (auto s = RequireAdmin(principal); !s.ok()) return s;
                    if (auto s = auth_->Revoke(request->key_id(), principal); !s.ok()) return s;
                    ServiceLog()->info("API key {} revoked by {}", request->key_id(),
                                       principal.Describe());
                    return core::Status::Ok();
                  });
}

}  // namespace seamnav::server
