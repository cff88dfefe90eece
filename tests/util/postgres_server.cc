#include "tests/util/postgres_server.h"

#include <fcntl.h>
#include <pwd.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "server/storage/postgres.h"

namespace seamnav::testing {
namespace {

namespace fs = std::filesystem;

bool IsExecutable(const fs::path& p) {
  return access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
}

bool HasServerBinaries(const fs::path& dir) {
  return IsExecutable(dir / "initdb") && IsExecutable(dir / "pg_ctl") &&
         IsExecutable(dir / "postgres");
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

std::string CommandOutput(const std::string& command) {
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return "";
  std::string out;
  char buf[256];
  while (fgets(buf, sizeof(buf), pipe) != nullptr) out += buf;
  pclose(pipe);
  return Trim(out);
}

std::string FindInPath(const std::string& name) {
  const char* path = getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && IsExecutable(fs::path(dir) / name)) return (fs::path(dir) / name).string();
  }
  return "";
}

// Where initdb, pg_ctl and postgres are: pg_config's bindir (libpq-dev's
// pg_config names the server's directory even when only the client is
// installed, hence the check), Debian's versioned directories (newest
// first), then PATH (following a symlink such as /usr/local/bin/initdb).
std::string FindBinDir() {
  std::vector<fs::path> candidates;
  if (!FindInPath("pg_config").empty()) {
    const std::string bindir = CommandOutput("pg_config --bindir 2>/dev/null");
    if (!bindir.empty()) candidates.emplace_back(bindir);
  }
  std::error_code ec;
  std::vector<fs::path> versions;
  for (const auto& entry : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    versions.push_back(entry.path() / "bin");
  }
  std::sort(versions.begin(), versions.end(), [](const fs::path& a, const fs::path& b) {
    return std::atoi(a.parent_path().filename().c_str()) >
           std::atoi(b.parent_path().filename().c_str());
  });
  candidates.insert(candidates.end(), versions.begin(), versions.end());
  if (std::string initdb = FindInPath("initdb"); !initdb.empty()) {
    candidates.push_back(fs::canonical(initdb, ec).parent_path());
  }
  for (const fs::path& dir : candidates) {
    if (HasServerBinaries(dir)) return dir.string();
  }
  return "";
}

std::string Tail(const std::string& path, size_t max_bytes = 1500) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  if (text.size() > max_bytes) text = "..." + text.substr(text.size() - max_bytes);
  return text;
}

// ' quoting for /bin/sh.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

}  // namespace

std::unique_ptr<PostgresServer> PostgresServer::Start(std::string* why_not) {
  std::unique_ptr<PostgresServer> server(new PostgresServer());
  if (const char* dir = getenv("SEAMNAV_TEST_POSTGRES_BINDIR"); dir != nullptr && *dir != '\0') {
    if (!HasServerBinaries(dir)) {
      *why_not = std::string("SEAMNAV_TEST_POSTGRES_BINDIR=") + dir +
                 " has no initdb, pg_ctl and postgres";
      return nullptr;
    }
    server->bin_dir_ = dir;
  } else {
    server->bin_dir_ = FindBinDir();
  }
  if (server->bin_dir_.empty()) {
    *why_not =
        "PostgreSQL server binaries (initdb, pg_ctl, postgres) not found via pg_config "
        "--bindir, /usr/lib/postgresql/*/bin or PATH (Debian: apt-get install postgresql)";
    return nullptr;
  }
  uid_t owner = geteuid();
  gid_t group = getegid();
  if (geteuid() == 0) {
    // initdb and postgres refuse root.
    const passwd* pw = getpwnam("postgres");
    if (pw == nullptr) {
      *why_not = "running as root, and there is no 'postgres' user to run the server as";
      return nullptr;
    }
    for (const char* p : {"/usr/sbin/runuser", "/sbin/runuser", "/usr/bin/runuser"}) {
      if (IsExecutable(p)) {
        server->runuser_ = p;
        break;
      }
    }
    if (server->runuser_.empty()) server->runuser_ = FindInPath("runuser");
    if (server->runuser_.empty()) {
      *why_not =
          "running as root, and runuser (util-linux) is not there to start the server as "
          "'postgres'";
      return nullptr;
    }
    server->as_postgres_ = true;
    owner = pw->pw_uid;
    group = pw->pw_gid;
  }
  // The socket path must fit sockaddr_un (107 bytes): a short directory.
  std::string base = "/tmp";
  if (const char* tmp = getenv("TMPDIR"); tmp != nullptr && *tmp != '\0' && strlen(tmp) < 60) {
    base = tmp;
  }
  std::string pattern = base + "/seamnav_pg_XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) {
    *why_not = "cannot create a temporary directory under " + base;
    return nullptr;
  }
  server->dir_ = pattern;
  if (server->as_postgres_ && chown(server->dir_.c_str(), owner, group) != 0) {
    *why_not = "cannot give " + server->dir_ + " to the postgres user";
    fs::remove_all(server->dir_);
    server->dir_.clear();
    return nullptr;
  }

  // The watchdog: a detached shell that waits for this process to go (the
  // pipe's write end closes however it ends), then stops the server and
  // removes the directory. After a normal teardown it finds nothing to do.
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) == 0) {
    const std::string stop =
        (server->as_postgres_ ? ShellQuote(server->runuser_) + " -u postgres -- " : std::string()) +
        ShellQuote(server->bin_dir_ + "/pg_ctl") + " -D " + ShellQuote(server->dir_ + "/data") +
        " -m immediate stop";
    const std::string script =
        "cat >/dev/null; " + stop + " >/dev/null 2>&1; rm -rf " + ShellQuote(server->dir_);
    const pid_t pid = fork();
    if (pid == 0) {
      setsid();
      dup2(fds[0], 0);
      const int devnull = open("/dev/null", O_WRONLY);
      dup2(devnull, 1);
      dup2(devnull, 2);
      close_range(3, ~0u, 0);
      execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[0]);
    if (pid > 0) {
      server->watchdog_fd_ = fds[1];
    } else {
      close(fds[1]);
    }
  }

  if (core::Status s = server->MakeDataDir(base, owner); !s.ok()) {
    *why_not = s.message();
    return nullptr;
  }
  if (core::Status s = server->PgCtlStart(); !s.ok()) {
    *why_not =
        "the server did not start (" + s.message() + "): " + Tail(server->dir_ + "/server.log");
    return nullptr;
  }
  return server;
}

PostgresServer::~PostgresServer() {
  std::error_code ec;
  if (running_ || fs::exists(dir_ + "/data/postmaster.pid", ec)) (void)Stop(/*immediate=*/true);
  if (!dir_.empty()) fs::remove_all(dir_, ec);
  if (watchdog_fd_ >= 0) close(watchdog_fd_);
}

namespace {

// FNV-1a: a stable name for the template of one server build and user.
uint64_t Fnv1a(std::string_view text) {
  uint64_t h = 1469598103934665603ull;
  for (char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

// A template another process left is used only if it is complete, owned by
// the user the server runs as and private to it.
bool UsableTemplate(const std::string& dir, uid_t owner) {
  struct stat st;
  if (lstat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return false;
  if (st.st_uid != owner || (st.st_mode & 077) != 0) return false;
  std::error_code ec;
  return fs::exists(dir + "/PG_VERSION", ec) && fs::exists(dir + "/global/pg_control", ec);
}

}  // namespace

core::Status PostgresServer::MakeDataDir(const std::string& base, uid_t owner) {
  const std::string data = dir_ + "/data";
  const std::string log = dir_ + "/initdb.log";
  const std::string cp = IsExecutable("/bin/cp") ? "/bin/cp" : "/usr/bin/cp";
  const std::vector<std::string> initdb = {
      bin_dir_ + "/initdb", "-D", data,   "-A",         "trust", "-U",
      "postgres",           "-E", "UTF8", "--locale=C", "-N"};
  std::string key = CommandOutput(ShellQuote(bin_dir_ + "/postgres") + " --version 2>&1");
  for (const std::string& arg : initdb) key += " " + (arg == data ? std::string("DATA") : arg);
  char name[96];
  std::snprintf(name, sizeof(name), "/seamnav_pg_template_%u_%016llx", static_cast<unsigned>(owner),
                static_cast<unsigned long long>(Fnv1a(bin_dir_ + "\n" + key)));
  const std::string templ = base + name;
  std::error_code ec;
  if (UsableTemplate(templ, owner) && Run({cp, "-a", templ, data}, log).ok()) return {};
  fs::remove_all(data, ec);
  if (core::Status s = Run(initdb, log); !s.ok()) {
    return core::FailedPrecondition("initdb failed (" + s.message() + "): " + Tail(log));
  }
  // Offer the fresh cluster, never started, as the template of the next
  // test processes: copying it takes a few tens of ms where initdb takes
  // more than a second. Renamed into place whole, so a reader sees all or
  // nothing; when another process was first, its template stays.
  const std::string staging = templ + ".tmp" + std::to_string(getpid());
  if (Run({cp, "-a", data, staging}, log).ok() && rename(staging.c_str(), templ.c_str()) == 0) {
    return {};
  }
  fs::remove_all(staging, ec);
  return {};
}

core::Status PostgresServer::Run(const std::vector<std::string>& argv,
                                 const std::string& log) const {
  std::vector<std::string> full;
  if (as_postgres_) full = {runuser_, "-u", "postgres", "--"};
  full.insert(full.end(), argv.begin(), argv.end());
  std::vector<char*> args;
  for (std::string& a : full) args.push_back(a.data());
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return core::FailedPrecondition("fork failed");
  if (pid == 0) {
    // A file, not a pipe: pg_ctl's server keeps its output descriptors.
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0666);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, 0);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) != pid) return core::FailedPrecondition("waitpid failed");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return core::FailedPrecondition(fs::path(argv[0]).filename().string() + " exited with " +
                                    std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1));
  }
  return core::Status::Ok();
}

core::Status PostgresServer::PgCtlStart() {
  // A log file the postgres user can write (the directory is its own).
  const std::string log = dir_ + "/server.log";
  core::Status s =
      Run({bin_dir_ + "/pg_ctl", "-D", dir_ + "/data", "-l", log, "-w", "-t", "60", "-o",
           "-c listen_addresses='' -k " + dir_ + " -c shared_buffers=32MB -c max_connections=60",
           "start"},
          dir_ + "/pg_ctl.log");
  running_ = s.ok();
  return s;
}

core::Status PostgresServer::Stop(bool immediate) {
  core::Status s = Run(
      {bin_dir_ + "/pg_ctl", "-D", dir_ + "/data", "-m", immediate ? "immediate" : "fast", "stop"},
      dir_ + "/pg_ctl.log");
  if (s.ok()) running_ = false;
  return s;
}

core::Status PostgresServer::Restart() { return PgCtlStart(); }

std::string PostgresServer::Uri(const std::string& dbname) const {
  return "postgresql:///" + dbname + "?host=" + dir_ + "&user=postgres";
}

core::Status PostgresServer::Exec(const std::string& dbname, const std::string& sql) {
  core::StatusOr<storage::pg::Connection> c =
      storage::pg::Connection::Open(Uri(dbname), "seamnav test");
  if (!c.ok()) return c.status();
  return c->Exec(sql);
}

int PostgresServer::VersionNum() {
  if (version_num_ == 0) {
    core::StatusOr<storage::pg::Connection> c =
        storage::pg::Connection::Open(Uri("postgres"), "seamnav test");
    if (!c.ok()) return 0;
    core::StatusOr<storage::pg::Result> r =
        c->QueryOnce("SELECT current_setting('server_version_num')::int4");
    if (r.ok() && r->rows() == 1) version_num_ = r->Int(0, 0);
  }
  return version_num_;
}

core::StatusOr<std::string> PostgresServer::CreateDatabase(const std::string& dbname) {
  // The default strategy: 15's FILE_COPY would checkpoint twice per database.
  if (core::Status s = Exec("postgres", "CREATE DATABASE " + dbname); !s.ok()) return s;
  return Uri(dbname);
}

core::Status PostgresServer::DropDatabase(const std::string& dbname) {
  // FORCE (13+) ends connections a failed test may have left open.
  const std::string force = VersionNum() >= 130000 ? " WITH (FORCE)" : "";
  return Exec("postgres", "DROP DATABASE IF EXISTS " + dbname + force);
}

namespace {

struct Shared {
  bool tried = false;
  std::string why_not;
  std::unique_ptr<PostgresServer> server;
};

Shared& TheShared() {
  static Shared shared;
  return shared;
}

}  // namespace

PostgresServer* SharedPostgresServer(std::string* why_not) {
  Shared& shared = TheShared();
  if (!shared.tried) {
    shared.tried = true;
    shared.server = PostgresServer::Start(&shared.why_not);
  }
  if (shared.server == nullptr) *why_not = shared.why_not;
  return shared.server.get();
}

void StopSharedPostgresServer() { TheShared().server.reset(); }

}  // namespace seamnav::testing
