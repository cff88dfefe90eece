// The security model over real loopback gRPC, against a real server process
// that requires API keys: for every RPC, each role of the caller's tenant,
// another tenant's keys, no key and a bad key get the expected code; a
// takeover fails and the owner's stream goes on; keys are revocable.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "client/client.h"
#include "seamnav/v1/keys.grpc.pb.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "seamnav/v1/navigation.grpc.pb.h"
#include "seamnav/v1/tracks.grpc.pb.h"
#include "server/sessions/session_manager.h"
#include "tests/util/batches.h"
#include "tests/util/server_process.h"

namespace seamnav {
namespace {

using grpc::StatusCode;
using testing::kTestAdminKey;

class Auth : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("auth");
    ASSERT_TRUE(server_.Start(dir_ + "/s.db", 0, {"--no-ocr"})) << server_.error();
    keys_["admin"] = kTestAdminKey;
    keys_["device"] = Create("", "device");
    keys_["device2"] = Create("", "device");
    keys_["viewer"] = Create("", "viewer");
    keys_["other_admin"] = Create("acme", "admin");
    keys_["other_device"] = Create("acme", "device");
    keys_["none"] = "";
    keys_["bad"] = "snk_0000000000000000_" + std::string(64, '0');
    // A session of `device`, with a few stored points.
    auto stream = client::SessionStream::Open(Channel("device"), testing::OpenWithStart("p1"));
    ASSERT_TRUE(stream.ok()) << stream.status().ToString();
    for (uint64_t s = 1; s <= 3; ++s) {
      ASSERT_TRUE(
          (*stream)->Send(testing::StillSecond(s, static_cast<int64_t>(s) * 1'000'000'000)).ok());
    }
    session_ = (*stream)->session_id();
    secret_ = (*stream)->resume_secret();
    owner_ = std::move(*stream);
  }

  std::shared_ptr<grpc::Channel> Channel(const std::string& who) {
    return client::Connect(server_.address(), keys_.at(who));
  }

  std::string Create(const std::string& tenant, const std::string& role) {
    auto stub = v1::Keys::NewStub(client::Connect(server_.address(), kTestAdminKey));
    grpc::ClientContext context;
    v1::CreateKeyRequest request;
    request.set_tenant_id(tenant);
    request.set_role(role);
    v1::CreateKeyResponse response;
    const grpc::Status s = stub->CreateKey(&context, request, &response);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return response.api_key();
  }

  // The code a call gets, per caller.
  using Call = std::function<grpc::Status(const std::shared_ptr<grpc::Channel>&)>;
  void Expect(const std::string& rpc, const Call& call,
              const std::map<std::string, StatusCode>& expected) {
    for (const auto& [who, code] : expected) {
      const grpc::Status s = call(Channel(who));
      EXPECT_EQ(s.error_code(), code) << rpc << " as " << who << ": " << s.error_message();
    }
  }

  std::string dir_;
  testing::ServerProcess server_;
  std::map<std::string, std::string> keys_;
  std::string session_, secret_;
  std::unique_ptr<client::SessionStream> owner_;
};

// Who may do what: everyone who is not allowed to know the session exists
// gets NOT_FOUND; a known session with a role that may not act on it,
// PERMISSION_DENIED; no key or a bad one, UNAUTHENTICATED.
TEST_F(Auth, EveryRpcAnswersEachCallerAsTheModelSays) {
  const auto ok = StatusCode::OK, nf = StatusCode::NOT_FOUND, pd = StatusCode::PERMISSION_DENIED,
             un = StatusCode::UNAUTHENTICATED;
  const std::map<std::string, StatusCode> read_own = {
      {"admin", ok},       {"device", ok},       {"viewer", ok}, {"device2", nf},
      {"other_admin", nf}, {"other_device", nf}, {"none", un},   {"bad", un}};
  Expect(
      "GetTrack",
      [&](const auto& ch) {
        auto stub = v1::Tracks::NewStub(ch);
        grpc::ClientContext context;
        v1::GetTrackRequest request;
        request.set_session_id(session_);
        auto reader = stub->GetTrack(&context, request);
        v1::TrackChunk chunk;
        while (reader->Read(&chunk)) {
        }
        return reader->Finish();
      },
      read_own);
  Expect(
      "ExportTrack",
      [&](const auto& ch) {
        auto stub = v1::Tracks::NewStub(ch);
        grpc::ClientContext context;
        v1::ExportTrackRequest request;
        request.set_session_id(session_);
        request.set_format(v1::ExportTrackRequest::FORMAT_CSV);
        v1::ExportTrackResponse response;
        return stub->ExportTrack(&context, request, &response);
      },
      read_own);
  Expect("ReprocessSession",
         [&](const auto& ch) {
           auto stub = v1::Tracks::NewStub(ch);
           grpc::ClientContext context;
           v1::ReprocessRequest request;
           request.set_session_id(session_);
           v1::ReprocessResponse response;
           return stub->ReprocessSession(&context, request, &response);
         },
         {{"admin", ok},
          {"device", pd},
          {"viewer", pd},
          {"device2", nf},
          {"other_admin", nf},
          {"none", un},
          {"bad", un}});
  Expect("ListSessions",
         [&](const auto& ch) {
           auto stub = v1::Tracks::NewStub(ch);
           grpc::ClientContext context;
           v1::ListSessionsResponse response;
           return stub->ListSessions(&context, v1::ListSessionsRequest(), &response);
         },
         {{"admin", ok},
          {"device", ok},
          {"viewer", ok},
          {"other_admin", ok},
          {"none", un},
          {"bad", un}});
  Expect("ImportMap",
         [&](const auto& ch) {
           auto stub = v1::Maps::NewStub(ch);
           grpc::ClientContext context;
           v1::ImportMapRequest request;
           request.set_geojson("{}");  // refused as a map by an admin, before that by role
           v1::ImportMapResponse response;
           return stub->ImportMap(&context, request, &response);
         },
         {{"admin", StatusCode::INVALID_ARGUMENT},
          {"device", pd},
          {"viewer", pd},
          {"other_device", pd},
          {"none", un},
          {"bad", un}});
  for (const char* rpc : {"ListBuildings", "FindDoor"}) {
    Expect(rpc,
           [&](const auto& ch) {
             auto stub = v1::Maps::NewStub(ch);
             grpc::ClientContext context;
             if (std::string(rpc) == "ListBuildings") {
               v1::ListBuildingsResponse response;
               return stub->ListBuildings(&context, v1::ListBuildingsRequest(), &response);
             }
             v1::FindDoorRequest request;
             request.set_text("Room 112");
             v1::FindDoorResponse response;
             return stub->FindDoor(&context, request, &response);
           },
           {{"admin", ok},
            {"device", ok},
            {"viewer", ok},
            {"other_device", ok},
            {"none", un},
            {"bad", un}});
  }
  Expect("ListKeys",
         [&](const auto& ch) {
           auto stub = v1::Keys::NewStub(ch);
           grpc::ClientContext context;
           v1::ListKeysResponse response;
           return stub->ListKeys(&context, v1::ListKeysRequest(), &response);
         },
         {{"admin", ok},
          {"other_admin", ok},
          {"device", pd},
          {"viewer", pd},
          {"none", un},
          {"bad", un}});
  Expect("CreateKey for the default tenant",
         [&](const auto& ch) {
           auto stub = v1::Keys::NewStub(ch);
           grpc::ClientContext context;
           v1::CreateKeyRequest request;
           request.set_tenant_id("default");
           request.set_role("viewer");
           v1::CreateKeyResponse response;
           return stub->CreateKey(&context, request, &response);
         },
         {{"admin", ok},
          {"other_admin", pd},
          {"device", pd},
          {"viewer", pd},
          {"none", un},
          {"bad", un}});
  Expect("Navigate open",
         [&](const auto& ch) {
           auto stream = client::SessionStream::Open(ch, testing::OpenWithStart("p9"));
           if (stream.ok()) (void)(*stream)->Close();
           // The client library words its status; the code is what counts.
           if (stream.ok()) return grpc::Status::OK;
           const std::string m = stream.status().message();
           for (auto [name, code] : {std::pair{"PERMISSION_DENIED", pd}, {"UNAUTHENTICATED", un}}) {
             if (m.rfind(name, 0) == 0) return grpc::Status(code, m);
           }
           return grpc::Status(StatusCode::UNKNOWN, m);
         },
         {{"admin", ok},
          {"device", ok},
          {"other_device", ok},
          {"viewer", pd},
          {"none", un},
          {"bad", un}});
}

// Resume with the right secret but the wrong key: NOT_FOUND, and the
// owner's stream goes on undisturbed.
TEST_F(Auth, AResumeNeedsTheOwnersKeyAsWellAsTheSecret) {
  for (const char* who : {"device2", "other_admin", "other_device", "viewer"}) {
    auto stub = v1::Navigation::NewStub(Channel(who));
    grpc::ClientContext context;
    auto raw = stub->Navigate(&context);
    v1::NavigateRequest first;
    first.mutable_resume()->set_session_id(session_);
    first.mutable_resume()->set_resume_secret(secret_);
    ASSERT_TRUE(raw->Write(first));
    raw->WritesDone();
    v1::NavigateResponse r;
    EXPECT_FALSE(raw->Read(&r));
    const grpc::Status s = raw->Finish();
    EXPECT_EQ(s.error_code(),
              std::string(who) == "viewer" ? StatusCode::PERMISSION_DENIED : StatusCode::NOT_FOUND)
        << who << ": " << s.error_message();
  }
  std::vector<v1::BatchUpdate> updates;
  owner_->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  for (uint64_t seq = 4; seq <= 6; ++seq) {
    ASSERT_TRUE(
        owner_->Send(testing::StillSecond(seq, static_cast<int64_t>(seq) * 1'000'000'000)).ok());
  }
  ASSERT_TRUE(owner_->Close().ok());
  EXPECT_EQ(owner_->reconnects(), 0);
  for (const auto& u : updates) EXPECT_FALSE(u.has_problem()) << u.problem().message();
  // The owner itself may resume: its key and the secret.
  auto resumed = client::SessionStream::Resume(Channel("device"), session_, secret_);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ((*resumed)->opened().last_sequence(), 6u);
  EXPECT_TRUE((*resumed)->Close().ok());
}

TEST_F(Auth, OnlyTheTenantsAdminDeletesASessionAndItsLiveStreamEnds) {
  auto del = [&](const std::string& who) {
    auto stub = v1::Tracks::NewStub(Channel(who));
    grpc::ClientContext context;
    v1::DeleteSessionRequest request;
    request.set_session_id(session_);
    v1::DeleteSessionResponse response;
    const grpc::Status s = stub->DeleteSession(&context, request, &response);
    return std::pair{s, response};
  };
  for (const auto& [who, code] :
       std::vector<std::pair<std::string, StatusCode>>{{"device", StatusCode::PERMISSION_DENIED},
                                                       {"viewer", StatusCode::PERMISSION_DENIED},
                                                       {"device2", StatusCode::NOT_FOUND},
                                                       {"other_admin", StatusCode::NOT_FOUND},
                                                       {"none", StatusCode::UNAUTHENTICATED}}) {
    EXPECT_EQ(del(who).first.error_code(), code) << who;
  }
  const auto [status, response] = del("admin");
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.last_sequence(), 3u);
  EXPECT_GT(response.points(), 0);
  EXPECT_EQ(del("admin").first.error_code(), StatusCode::NOT_FOUND);  // gone
  // The owner's stream was ended; the session cannot be resumed.
  EXPECT_FALSE(owner_->Send(testing::StillSecond(4, 4'000'000'000)).ok() && owner_->Close().ok());
  auto resumed = client::SessionStream::Resume(Channel("device"), session_, secret_);
  EXPECT_FALSE(resumed.ok());
}

TEST_F(Auth, ListingShowsEachCallerItsOwnSessionsOnly) {
  auto count = [&](const std::string& who) {
    auto stub = v1::Tracks::NewStub(Channel(who));
    grpc::ClientContext context;
    v1::ListSessionsResponse response;
    EXPECT_TRUE(stub->ListSessions(&context, v1::ListSessionsRequest(), &response).ok());
    return response.sessions_size();
  };
  EXPECT_EQ(count("device"), 1);
  EXPECT_EQ(count("viewer"), 1);
  EXPECT_EQ(count("admin"), 1);
  EXPECT_EQ(count("device2"), 0);
  EXPECT_EQ(count("other_admin"), 0);
}

// Maps per tenant: the shared (default tenant's) demo campus is in every
// tenant's map and only its own admins replace it; a tenant's building is in
// its own map only.
TEST_F(Auth, ATenantsMapHoldsTheSharedBuildingsAndItsOwnOnly) {
  auto list = [&](const std::string& who) {
    auto stub = v1::Maps::NewStub(Channel(who));
    grpc::ClientContext context;
    v1::ListBuildingsResponse response;
    EXPECT_TRUE(stub->ListBuildings(&context, v1::ListBuildingsRequest(), &response).ok());
    std::vector<std::string> ids;
    for (const auto& b : response.buildings()) ids.push_back(b.building_id());
    return ids;
  };
  auto import_plan = [&](const std::string& who, const std::string& building) {
    auto stub = v1::Maps::NewStub(Channel(who));
    grpc::ClientContext context;
    v1::ImportMapRequest request;
    request.set_format(v1::MAP_FORMAT_FLOOR_PLAN_GEOJSON);
    request.set_building_id(building);
    request.set_geojson(R"({"type":"FeatureCollection","features":[{"type":"Feature",
        "properties":{"type":"floor"},"geometry":{"type":"Polygon","coordinates":
        [[[120.0,30.0],[120.0005,30.0],[120.0005,30.0003],[120.0,30.0003],[120.0,30.0]]]}}]})");
    v1::ImportMapResponse response;
    return stub->ImportMap(&context, request, &response);
  };
  const std::vector<std::string> shared = list("admin");
  ASSERT_FALSE(shared.empty());  // the demo campus
  EXPECT_EQ(import_plan("other_admin", shared.front()).error_code(),
            StatusCode::PERMISSION_DENIED);
  ASSERT_TRUE(import_plan("other_admin", "acme-mall").ok());
  std::vector<std::string> acme = shared;
  acme.push_back("acme-mall");
  EXPECT_EQ(list("other_admin"), acme);
  EXPECT_EQ(list("other_device"), acme);
  EXPECT_EQ(list("admin"), shared);
  EXPECT_EQ(list("device"), shared);
}

TEST_F(Auth, ARevokedKeyIsRefusedAtOnce) {
  auto keys = v1::Keys::NewStub(Channel("admin"));
  grpc::ClientContext list_context;
  v1::ListKeysResponse list;
  ASSERT_TRUE(keys->ListKeys(&list_context, v1::ListKeysRequest(), &list).ok());
  std::string viewer_id;
  for (const auto& k : list.keys()) {
    EXPECT_EQ(k.tenant_id() == "acme" || k.tenant_id() == "default", true);
    // The listing never carries a secret.
    EXPECT_EQ(keys_["viewer"].find(k.label()) == std::string::npos || k.label().empty(), true);
    if (k.role() == "viewer") viewer_id = k.key_id();
  }
  ASSERT_FALSE(viewer_id.empty());
  EXPECT_NE(keys_["viewer"].find(viewer_id), std::string::npos);  // the id is public
  grpc::ClientContext revoke_context;
  v1::RevokeKeyRequest revoke;
  revoke.set_key_id(viewer_id);
  v1::RevokeKeyResponse revoked;
  ASSERT_TRUE(keys->RevokeKey(&revoke_context, revoke, &revoked).ok());
  auto stub = v1::Maps::NewStub(Channel("viewer"));
  grpc::ClientContext context;
  v1::ListBuildingsResponse response;
  EXPECT_EQ(stub->ListBuildings(&context, v1::ListBuildingsRequest(), &response).error_code(),
            StatusCode::UNAUTHENTICATED);
  // Another tenant's admin cannot revoke (or learn of) this tenant's keys.
  auto other = v1::Keys::NewStub(Channel("other_admin"));
  grpc::ClientContext other_context;
  revoke.set_key_id(keys_["device"].substr(4, 16));
  EXPECT_EQ(other->RevokeKey(&other_context, revoke, &revoked).error_code(), StatusCode::NOT_FOUND);
}

TEST(SessionIds, AMillionAreDistinctAndFromTheCsprng) {
  std::set<std::string> ids;
  for (int i = 0; i < 1'000'000; ++i) ids.insert(server::NewSessionId());
  EXPECT_EQ(ids.size(), 1'000'000u);
  EXPECT_EQ(ids.begin()->size(), 32u);
}

}  // namespace
}  // namespace seamnav
