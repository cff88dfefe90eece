// A real seamnav-server process for integration tests: started on a
// loopback port it picks itself (or a given one), with its own SQLite file,
// killed or terminated on demand.
#pragma once

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "client/client.h"

namespace seamnav::testing {

// The admin key every test server starts with (SEAMNAV_ADMIN_KEY), and that
// the test's own clients send (SEAMNAV_API_KEY: client::Connect reads it).
inline constexpr char kTestAdminKey[] =
    "snk_7e577e577e577e57_00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

class ServerProcess {
 public:
  // Starts the server; port 0 lets it choose. Returns false (and says why in
  // error()) if it does not come up SERVING.
  bool Start(const std::string& db_path, int port = 0, std::vector<std::string> extra = {}) {
    int out[2];
    if (pipe(out) != 0) return Error("pipe failed");
    std::vector<std::string> args = {
        SEAMNAV_SERVER_BIN, "--listen", "127.0.0.1:" + std::to_string(port), "--db", db_path,
        "--log-level",      "warn"};
    for (auto& e : extra) args.push_back(std::move(e));
    setenv("SEAMNAV_ADMIN_KEY", kTestAdminKey, 1);
    setenv("SEAMNAV_API_KEY", kTestAdminKey, 1);
    pid_ = fork();
    if (pid_ < 0) return Error("fork failed");
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    out_ = fdopen(out[0], "r");
    char line[1024] = {0};
    if (fgets(line, sizeof line, out_) == nullptr) return Error("server printed nothing");
    banner_ = line;
    const char* p = std::strstr(line, "(port ");
    if (p == nullptr) return Error(std::string("unexpected first line: ") + line);
    port_ = std::atoi(p + 6);
    address_ = "127.0.0.1:" + std::to_string(port_);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < deadline) {
      if (client::CheckHealth(client::Connect(address_)).ok()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return Error("server not SERVING within 20 s");
  }

  void Kill() { Stop(SIGKILL); }
  // SIGTERM; returns the exit status.
  int Terminate() { return Stop(SIGTERM); }

  ~ServerProcess() { Stop(SIGKILL); }

  int port() const { return port_; }
  int pid() const { return static_cast<int>(pid_); }
  const std::string& address() const { return address_; }
  const std::string& error() const { return error_; }
  // The server's first line ("seamnav-server listening on ...; door OCR: on").
  const std::string& banner() const { return banner_; }

 private:
  bool Error(std::string e) {
    error_ = std::move(e);
    return false;
  }
  int Stop(int signal) {
    if (pid_ <= 0) return -1;
    kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    if (out_ != nullptr) {
      fclose(out_);
      out_ = nullptr;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }

  pid_t pid_ = -1;
  FILE* out_ = nullptr;
  int port_ = 0;
  std::string address_;
  std::string error_;
  std::string banner_;
};

// A fresh temporary directory (not removed: tests inspect files on failure).
inline std::string TempDir(const std::string& name) {
  std::string tmpl = ::testing::TempDir() + "seamnav_" + name + "_XXXXXX";
  char* d = mkdtemp(tmpl.data());
  return d == nullptr ? std::string("/tmp") : std::string(d);
}

}  // namespace seamnav::testing
