// seamnav-server: the positioning service's executable.
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include <semaphore.h>

#include "server/server.h"

namespace {

sem_t g_stop;

void OnSignal(int) { sem_post(&g_stop); }  // async-signal-safe

void Usage() {
  std::fprintf(stderr,
               "usage: seamnav-server [--listen HOST:PORT]\n"
               "  --listen HOST:PORT   address to serve on (default 127.0.0.1:50051)\n");
}

}  // namespace

int main(int argc, char** argv) {
  seamnav::server::ServerOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--listen" && i + 1 < argc) {
      options.listen_address = argv[++i];
    } else if (arg.rfind("--listen=", 0) == 0) {
      options.listen_address = arg.substr(9);
    } else if (arg == "--help" || arg == "-h") {
      Usage();
      return 0;
    } else {
      std::fprintf(stderr, "seamnav-server: unknown argument '%s'\n", arg.c_str());
      Usage();
      return 2;
    }
  }
  auto server = seamnav::server::Server::Start(options);
  if (!server.ok()) {
    std::fprintf(stderr, "seamnav-server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  sem_init(&g_stop, 0, 0);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::printf("seamnav-server listening on %s (port %d); gRPC health: SERVING\n",
              options.listen_address.c_str(), (*server)->port());
  std::fflush(stdout);
  while (sem_wait(&g_stop) != 0 && errno == EINTR) {
  }
  std::printf("seamnav-server: draining\n");
  std::fflush(stdout);
  (*server)->Shutdown();
  (*server)->Wait();
  return 0;
}
