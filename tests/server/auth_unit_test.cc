// API keys and tenants without the transport: the stored keys (a real SQLite
// file), the Authenticator's answers, the sessions' tenant columns and the
// migration of a database from before tenants.
#include "server/sessions/auth.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <stdlib.h>

#include "server/sessions/secrets.h"
#include "server/storage/schema.h"
#include "server/storage/sqlite.h"
#include "server/storage/store.h"

namespace seamnav::server {
namespace {

class AuthUnit : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = ::testing::TempDir() + "seamnav_authunit_XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    Reopen();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Reopen(bool require = true) {
    auth_.reset();
    store_.reset();
    storage::StoreOptions o;
    o.path = dir_ + "/s.db";
    auto store = storage::Store::Open(o);
    ASSERT_TRUE(store.ok()) << store.status().ToString();
    store_ = std::move(*store);
    auto auth = Authenticator::Open(store_.get(), require);
    ASSERT_TRUE(auth.ok()) << auth.status().ToString();
    auth_ = std::move(*auth);
  }
  static std::string Bearer(const std::string& key) { return "Bearer " + key; }

  std::string dir_;
  std::unique_ptr<storage::Store> store_;
  std::unique_ptr<Authenticator> auth_;
};

TEST_F(AuthUnit, AKeyIsShownOnceStoredHashedAndSurvivesARestart) {
  auto made = auth_->CreateKey("acme", Role::kViewer, "dashboard");
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  const std::string& key = made->key;
  ASSERT_EQ(key.size(), 4u + 16 + 1 + 64);
  EXPECT_EQ(key.rfind("snk_" + made->record.key_id + "_", 0), 0u);
  auto stored = store_->LoadApiKeys();
  ASSERT_TRUE(stored.ok());
  ASSERT_EQ(stored->size(), 1u);
  EXPECT_EQ((*stored)[0].secret_sha256, Sha256(key));
  EXPECT_EQ((*stored)[0].label, "dashboard");
  EXPECT_GT((*stored)[0].created_unix_ms, 0);
  // Nothing stored holds the key or its secret part.
  std::ifstream file(dir_ + "/s.db", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(file)), {});
  EXPECT_EQ(bytes.find(key.substr(21)), std::string::npos);
  Reopen();
  auto p = auth_->Authenticate(Bearer(key));
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->tenant_id, "acme");
  EXPECT_EQ(p->role, Role::kViewer);
  EXPECT_EQ(p->key_id, made->record.key_id);
}

// Two replicas on one database: a key made on one is accepted by the other
// at once, and a revocation on one holds on the other within the refresh.
TEST_F(AuthUnit, KeysMadeOrRevokedByAnotherReplicaHoldHere) {
  storage::StoreOptions o;
  o.path = dir_ + "/s.db";
  auto other_store = storage::Store::Open(o);
  ASSERT_TRUE(other_store.ok());
  auto other = Authenticator::Open(other_store->get(), true, std::chrono::milliseconds(300));
  ASSERT_TRUE(other.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // past the miss rate limit
  auto made = auth_->CreateKey("acme", Role::kDevice, "phone");
  ASSERT_TRUE(made.ok()) << made.status().ToString();
  auto p = (*other)->Authenticate(Bearer(made->key));
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->tenant_id, "acme");
  // Unknown keys reload at most once a second: a flood of them costs one read.
  for (int i = 0; i < 50; ++i) {
    EXPECT_FALSE(
        (*other)->Authenticate(Bearer("snk_0123456789abcdef_" + std::string(64, 'a'))).ok());
  }
  Principal admin;
  admin.role = Role::kAdmin;
  admin.tenant_id = "acme";
  ASSERT_TRUE(auth_->Revoke(made->record.key_id, admin).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  auto refused = (*other)->Authenticate(Bearer(made->key));
  EXPECT_EQ(refused.status().code(), core::StatusCode::kUnauthenticated);
}

// Two replicas starting together with the same first admin key: whichever
// stores it second is not refused.
TEST_F(AuthUnit, TheSameGivenKeyAddedByTwoReplicasIsStoredOnce) {
  storage::StoreOptions o;
  o.path = dir_ + "/s.db";
  auto other_store = storage::Store::Open(o);
  ASSERT_TRUE(other_store.ok());
  auto other = Authenticator::Open(other_store->get(), true);
  ASSERT_TRUE(other.ok());
  const std::string key = "snk_00112233445566ff_" + std::string(64, 'b');
  ASSERT_TRUE(auth_->AddKey(key, "default", Role::kAdmin, "first").ok());
  auto s = (*other)->AddKey(key, "default", Role::kAdmin, "first");
  EXPECT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(store_->LoadApiKeys()->size(), 1u);
  EXPECT_TRUE((*other)->Authenticate(Bearer(key)).ok());
}

TEST_F(AuthUnit, MissingMalformedUnknownAndRevokedKeysAreUnauthenticated) {
  auto made = auth_->CreateKey("default", Role::kDevice, "");
  ASSERT_TRUE(made.ok());
  std::string wrong = made->key;
  wrong.back() = wrong.back() == '0' ? '1' : '0';
  for (const std::optional<std::string_view> header :
       {std::optional<std::string_view>(), std::optional<std::string_view>("Basic abc"),
        std::optional<std::string_view>("Bearer "),
        std::optional<std::string_view>("Bearer snk_short"),
        std::optional<std::string_view>(Bearer(wrong))}) {
    auto p = auth_->Authenticate(header);
    EXPECT_EQ(p.status().code(), core::StatusCode::kUnauthenticated)
        << (header ? *header : "(none)");
    if (header) {
      EXPECT_EQ(p.status().message().find(wrong.substr(21)), std::string::npos);
    }
  }
  // Each says what is wrong with it.
  EXPECT_EQ(auth_->Authenticate("Basic abc").status().message(),
            "authorization must be 'Bearer <key>'");
  EXPECT_EQ(auth_->Authenticate("Bearer snk_short").status().message(),
            "authorization: not a seamnav API key");
  EXPECT_EQ(auth_->Authenticate(Bearer(wrong)).status().message(),
            "authorization: unknown or revoked API key");
  EXPECT_TRUE(auth_->Authenticate("bearer " + made->key).ok());  // the scheme is case-blind
  Principal admin;
  ASSERT_TRUE(auth_->Revoke(made->record.key_id, admin).ok());
  EXPECT_EQ(auth_->Authenticate(Bearer(made->key)).status().code(),
            core::StatusCode::kUnauthenticated);
  Reopen();  // and stays revoked
  EXPECT_EQ(auth_->Authenticate(Bearer(made->key)).status().code(),
            core::StatusCode::kUnauthenticated);
}

TEST_F(AuthUnit, WithoutRequiredKeysNoKeyIsTheDefaultAdminButABadKeyIsStillRefused) {
  Reopen(/*require=*/false);
  auto p = auth_->Authenticate(std::nullopt);
  ASSERT_TRUE(p.ok());
  EXPECT_EQ(p->tenant_id, kDefaultTenant);
  EXPECT_TRUE(p->is_admin());
  EXPECT_EQ(auth_->Authenticate(std::string_view("Bearer nope")).status().code(),
            core::StatusCode::kUnauthenticated);
}

TEST_F(AuthUnit, AdminsManageTheirTenantAndTheOperatorManagesAll) {
  auto acme_admin = auth_->CreateKey("acme", Role::kAdmin, "");
  auto other = auth_->CreateKey("globex", Role::kDevice, "");
  ASSERT_TRUE(acme_admin.ok() && other.ok());
  const Principal acme = *auth_->Authenticate(Bearer(acme_admin->key));
  EXPECT_TRUE(Authenticator::MayManage(acme, "acme"));
  EXPECT_FALSE(Authenticator::MayManage(acme, "globex"));
  EXPECT_EQ(auth_->List(acme).size(), 1u);
  EXPECT_EQ(auth_->Revoke(other->record.key_id, acme).code(), core::StatusCode::kNotFound);
  const Principal op;  // the default tenant's admin
  EXPECT_EQ(auth_->List(op).size(), 2u);
  EXPECT_TRUE(auth_->Revoke(other->record.key_id, op).ok());
  Principal device = acme;
  device.role = Role::kDevice;
  EXPECT_FALSE(Authenticator::MayManage(device, "acme"));
}

TEST_F(AuthUnit, AGivenKeyIsAddedOnceAndAMalformedOneIsRefused) {
  const std::string key = "snk_0123456789abcdef_" + std::string(64, 'c');
  ASSERT_TRUE(auth_->AddKey(key, kDefaultTenant, Role::kAdmin, "first").ok());
  ASSERT_TRUE(auth_->AddKey(key, kDefaultTenant, Role::kAdmin, "first").ok());
  EXPECT_EQ(store_->LoadApiKeys()->size(), 1u);
  EXPECT_EQ(auth_->AddKey("hunter2", kDefaultTenant, Role::kAdmin, "").code(),
            core::StatusCode::kInvalidArgument);
  // The same id with another secret is not silently accepted.
  EXPECT_EQ(
      auth_
          ->AddKey("snk_0123456789abcdef_" + std::string(64, 'd'), kDefaultTenant, Role::kAdmin, "")
          .code(),
      core::StatusCode::kFailedPrecondition);
  EXPECT_EQ(auth_->CreateKey("bad tenant!", Role::kDevice, "").status().code(),
            core::StatusCode::kInvalidArgument);
}

TEST_F(AuthUnit, SessionsAreSeenByTheirTenantAndDeviceKeysSeeOnlyTheirOwn) {
  storage::SessionRecord mine, theirs, legacy;
  mine.session_id = "s-mine";
  mine.device_id = "p";
  mine.tenant_id = "acme";
  mine.owner_key_id = "k1";
  theirs = mine;
  theirs.session_id = "s-theirs";
  theirs.owner_key_id = "k2";
  legacy.session_id = "s-legacy";
  legacy.device_id = "p";  // tenant "default", no owner
  for (const auto& s : {mine, theirs, legacy}) ASSERT_TRUE(store_->CreateSessionSync(s).ok());
  Principal device{"acme", Role::kDevice, "k1"};
  Principal viewer{"acme", Role::kViewer, "k3"};
  Principal op;
  EXPECT_TRUE(LoadVisibleSession(*store_, device, "s-mine").ok());
  const auto hidden = LoadVisibleSession(*store_, device, "s-theirs");
  const auto missing = LoadVisibleSession(*store_, device, "s-nope");
  EXPECT_EQ(hidden.status().code(), core::StatusCode::kNotFound);
  // A foreign session and a missing one read the same.
  EXPECT_EQ(hidden.status().message(), SessionNotFound("s-theirs").message());
  EXPECT_EQ(missing.status().message(), SessionNotFound("s-nope").message());
  EXPECT_TRUE(LoadVisibleSession(*store_, viewer, "s-theirs").ok());
  EXPECT_EQ(LoadVisibleSession(*store_, viewer, "s-legacy").status().code(),
            core::StatusCode::kNotFound);
  EXPECT_TRUE(LoadVisibleSession(*store_, op, "s-legacy").ok());
  storage::SessionFilter f;
  f.tenant_id = "acme";
  EXPECT_EQ(store_->ListSessions(f)->size(), 2u);
  f.owner_key_id = "k1";
  EXPECT_EQ(store_->ListSessions(f)->size(), 1u);
  EXPECT_EQ(DeviceKey("default", "p"), "p");
  EXPECT_EQ(DeviceKey("acme", "p"), std::string("acme\x1fp"));
}

TEST_F(AuthUnit, ADatabaseFromBeforeTenantsKeepsItsSessionsInTheDefaultTenant) {
  auth_.reset();
  store_.reset();
  const std::string path = dir_ + "/old.db";
  {
    auto db = storage::Database::Open(path);
    ASSERT_TRUE(db.ok());
    const auto all = storage::Migrations();
    ASSERT_TRUE(storage::Migrate(*db, all.subspan(0, 2)).ok());  // schema 2
    ASSERT_TRUE(db->Exec("INSERT INTO sessions (session_id, device_id, created_unix_ms, "
                         "open_request, initial_state) VALUES ('old', 'p', 1, x'', x'')")
                    .ok());
  }
  storage::StoreOptions o;
  o.path = path;
  auto store = storage::Store::Open(o);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  auto old = (*store)->LoadSession("old");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->tenant_id, kDefaultTenant);
  EXPECT_FALSE(old->owner_key_id.has_value());
}

}  // namespace
}  // namespace seamnav::server
