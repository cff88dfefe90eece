// A private PostgreSQL server for tests: Debian's `postgresql` binaries
// ($SEAMNAV_TEST_POSTGRES_BINDIR if set, else pg_config --bindir,
// /usr/lib/postgresql/*/bin or PATH), initdb into a fresh temporary
// directory, pg_ctl start listening only on a Unix socket in
// that directory (listen_addresses=''), trust authentication for the
// superuser `postgres`. Torn down with pg_ctl stop -m immediate and the
// directory removed; a watchdog process does the same should the test
// process die first (a crash, a ctest timeout).
//
// initdb takes over a second, so its result is kept as a template next to
// the temporary directories ($TMPDIR or /tmp, seamnav_pg_template_<uid>_<hash
// of the server version and initdb's options>, about 40 MB, private to the
// server's user) and later servers start from a copy of it. Removing it is
// always safe: the next test makes it again.
//
// initdb and the server refuse to run as root: as root (CI) they run as the
// `postgres` user through runuser, the directory owned by it; the tests
// connect over the socket either way.
//
// One server per test binary: SharedPostgresServer() starts it on first use
// and StopSharedPostgresServer() (a gtest Environment's TearDown) stops it;
// each test takes a fresh database (CreateDatabase) so they do not see each
// other's rows. No gtest here, so benchmarks can use it too.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "core/status.h"

namespace seamnav::testing {

class PostgresServer {
 public:
  // Starts a server. Null with *why_not set (naming the reason: no
  // binaries, no postgres user as root, initdb or start failed with its
  // log) when PostgreSQL cannot run here.
  static std::unique_ptr<PostgresServer> Start(std::string* why_not);
  ~PostgresServer();
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  // The libpq URI of database `dbname` on this server (over the socket).
  std::string Uri(const std::string& dbname) const;
  // A new empty database `dbname` (a plain identifier); its URI.
  core::StatusOr<std::string> CreateDatabase(const std::string& dbname);
  // Drops it, closing whatever is still connected to it.
  core::Status DropDatabase(const std::string& dbname);
  // Runs SQL (no parameters, no result) in database `dbname` as superuser.
  core::Status Exec(const std::string& dbname, const std::string& sql);

  // pg_ctl stop: -m immediate, the server dies as in a crash (its restart
  // then runs crash recovery, seconds); -m fast, it rolls back what is open
  // and shuts down cleanly. Either way clients see their connections drop.
  // Restart() brings it back on the same socket.
  core::Status Stop(bool immediate);
  core::Status Restart();

  const std::string& socket_dir() const { return dir_; }

 private:
  PostgresServer() = default;
  core::Status PgCtlStart();
  // dir_/data: a copy of the template, or initdb (which then makes the template).
  core::Status MakeDataDir(const std::string& base, uid_t owner);
  core::Status Run(const std::vector<std::string>& argv, const std::string& log) const;

  int VersionNum();  // server_version_num, e.g. 150018; 0 if unknown

  std::string bin_dir_;
  int version_num_ = 0;
  std::string dir_;           // the temporary directory: data/, the socket, logs
  bool as_postgres_ = false;  // running as root: commands go through runuser
  std::string runuser_;
  int watchdog_fd_ = -1;  // write end of the watchdog's pipe
  bool running_ = false;
};

// The binary's server, started on the first call (later calls return it,
// or null with the same *why_not).
PostgresServer* SharedPostgresServer(std::string* why_not);

// Stops and removes the shared server (if it was started).
void StopSharedPostgresServer();

}  // namespace seamnav::testing
