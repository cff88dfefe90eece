// TLS and mutual TLS over real loopback gRPC against a real server process,
// with certificates made here by openssl (skipped, saying so, without it);
// plaintext refused on a non-loopback address unless allowed.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "client/client.h"
#include "seamnav/v1/maps.grpc.pb.h"
#include "server/server.h"
#include "tests/util/server_process.h"

namespace seamnav {
namespace {

bool Sh(const std::string& command) {
  return std::system((command + " >/dev/null 2>&1").c_str()) == 0;
}

// A CA, a server certificate for 127.0.0.1 and a client certificate, in dir.
bool MakeCertificates(const std::string& dir) {
  const std::string ec = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
  std::ofstream(dir + "/server.ext") << "subjectAltName=IP:127.0.0.1,DNS:localhost\n";
  return Sh("openssl req -x509 " + ec + " -keyout " + dir + "/ca.key -out " + dir +
            "/ca.pem -days 2 -subj /CN=seamnav-test-ca") &&
         Sh("openssl req " + ec + " -keyout " + dir + "/server.key -out " + dir +
            "/server.csr -subj /CN=localhost") &&
         Sh("openssl x509 -req -in " + dir + "/server.csr -CA " + dir + "/ca.pem -CAkey " + dir +
            "/ca.key -CAcreateserial -out " + dir + "/server.pem -days 2 -extfile " + dir +
            "/server.ext") &&
         Sh("openssl req " + ec + " -keyout " + dir + "/client.key -out " + dir +
            "/client.csr -subj /CN=phone") &&
         Sh("openssl x509 -req -in " + dir + "/client.csr -CA " + dir + "/ca.pem -CAkey " + dir +
            "/ca.key -CAcreateserial -out " + dir + "/client.pem -days 2");
}

class Tls : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!Sh("openssl version")) GTEST_SKIP() << "openssl is not installed: no certificates";
    dir_ = testing::TempDir("tls");
    ASSERT_TRUE(MakeCertificates(dir_)) << "openssl could not make the test certificates";
  }
  void TearDown() override {
    for (const char* v : {"SEAMNAV_TLS_CA", "SEAMNAV_TLS_CERT", "SEAMNAV_TLS_KEY"}) unsetenv(v);
  }
  void TrustTheCa(bool with_client_certificate) {
    setenv("SEAMNAV_TLS_CA", (dir_ + "/ca.pem").c_str(), 1);
    if (with_client_certificate) {
      setenv("SEAMNAV_TLS_CERT", (dir_ + "/client.pem").c_str(), 1);
      setenv("SEAMNAV_TLS_KEY", (dir_ + "/client.key").c_str(), 1);
    } else {
      unsetenv("SEAMNAV_TLS_CERT");
      unsetenv("SEAMNAV_TLS_KEY");
    }
  }
  grpc::Status ListBuildings(const std::string& address) {
    auto stub = v1::Maps::NewStub(client::Connect(address));
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::ListBuildingsResponse response;
    return stub->ListBuildings(&context, v1::ListBuildingsRequest(), &response);
  }

  std::string dir_;
  testing::ServerProcess server_;
};

TEST_F(Tls, TheServerSpeaksTlsAndRefusesPlaintext) {
  TrustTheCa(false);
  ASSERT_TRUE(server_.Start(
      dir_ + "/s.db", 0,
      {"--no-ocr", "--tls-cert", dir_ + "/server.pem", "--tls-key", dir_ + "/server.key"}))
      << server_.error();
  EXPECT_TRUE(ListBuildings(server_.address()).ok());
  unsetenv("SEAMNAV_TLS_CA");
  EXPECT_EQ(ListBuildings(server_.address()).error_code(), grpc::StatusCode::UNAVAILABLE);
}

TEST_F(Tls, MutualTlsNeedsAClientCertificateFromTheCa) {
  TrustTheCa(true);
  ASSERT_TRUE(server_.Start(dir_ + "/s.db", 0,
                            {"--no-ocr", "--tls-cert", dir_ + "/server.pem", "--tls-key",
                             dir_ + "/server.key", "--tls-client-ca", dir_ + "/ca.pem"}))
      << server_.error();
  EXPECT_TRUE(ListBuildings(server_.address()).ok());
  TrustTheCa(false);  // no client certificate
  EXPECT_FALSE(ListBuildings(server_.address()).ok());
}

// A renewed certificate is served without a restart: gRPC's file watcher
// re-reads the files every --tls-refresh-s.
TEST_F(Tls, ARenewedCertificateIsServedWithoutARestart) {
  const std::string renewed = testing::TempDir("tls-renewed");
  ASSERT_TRUE(MakeCertificates(renewed)) << "openssl could not make the second certificates";
  const std::string live = testing::TempDir("tls-live");
  auto install = [&](const std::string& from) {
    // As a certificate manager does: new files renamed over the old ones.
    for (const char* f : {"server.pem", "server.key"}) {
      std::filesystem::copy_file(from + "/" + f, live + "/" + f + ".new",
                                 std::filesystem::copy_options::overwrite_existing);
    }
    for (const char* f : {"server.key", "server.pem"}) {
      std::filesystem::rename(live + "/" + f + ".new", live + "/" + f);
    }
  };
  install(dir_);
  TrustTheCa(false);
  ASSERT_TRUE(server_.Start(dir_ + "/s.db", 0,
                            {"--no-ocr", "--tls-cert", live + "/server.pem", "--tls-key",
                             live + "/server.key", "--tls-refresh-s", "1"}))
      << server_.error();
  ASSERT_TRUE(ListBuildings(server_.address()).ok());
  setenv("SEAMNAV_TLS_CA", (renewed + "/ca.pem").c_str(), 1);
  EXPECT_FALSE(ListBuildings(server_.address()).ok());  // not that CA's certificate yet

  install(renewed);
  bool served = false;
  for (int i = 0; i < 40 && !served; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    served = ListBuildings(server_.address()).ok();
  }
  EXPECT_TRUE(served) << "the renewed certificate was not served within 10 s";
  setenv("SEAMNAV_TLS_CA", (dir_ + "/ca.pem").c_str(), 1);
  EXPECT_FALSE(ListBuildings(server_.address()).ok());  // the old one is gone
}

TEST(TlsOptions, PlaintextOffLoopbackIsRefusedUnlessAllowedAndBadFilesAreNamed) {
  server::ServerOptions o;
  o.listen_address = "0.0.0.0:0";
  o.db_path = ":memory:";
  const core::Status refused = o.Validate();
  EXPECT_EQ(refused.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.message().find("--tls-cert"), std::string::npos) << refused.message();
  o.allow_insecure = true;
  EXPECT_TRUE(o.Validate().ok());
  for (const char* loopback : {"127.0.0.1:0", "localhost:50051", "[::1]:0"}) {
    server::ServerOptions l;
    l.listen_address = loopback;
    EXPECT_TRUE(l.Validate().ok()) << loopback;
  }
  server::ServerOptions half;
  half.tls_cert_file = "/nonexistent.pem";
  EXPECT_EQ(half.Validate().code(), core::StatusCode::kInvalidArgument);  // no key
  half.tls_key_file = "/etc/hostname";
  half.listen_address = "127.0.0.1:0";
  half.db_path = ":memory:";
  half.ocr = false;
  auto started = server::Server::Start(half);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("tls_cert"), std::string::npos)
      << started.status().message();
}

}  // namespace
}  // namespace seamnav
