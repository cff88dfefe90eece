#include "server/storage/sqlite.h"

#include <sqlite3.h>

#include <functional>
#include <string>
#include <unordered_map>
#include <utility>

namespace seamnav::storage {
namespace {

core::StatusCode CodeFor(int rc) {
  switch (rc & 0xff) {
    case SQLITE_IOERR:
    case SQLITE_CORRUPT:
    case SQLITE_FULL:
    case SQLITE_NOTADB:
    case SQLITE_CANTOPEN:
    case SQLITE_PROTOCOL:
      return core::StatusCode::kDataLoss;
    case SQLITE_TOOBIG:
    case SQLITE_RANGE:
    case SQLITE_MISUSE:
    case SQLITE_MISMATCH:
      return core::StatusCode::kInvalidArgument;
    default:
      return core::StatusCode::kFailedPrecondition;
  }
}

// Enough of the SQL to recognise the statement in a message.
std::string ShortSql(std::string_view sql) {
  constexpr size_t kMax = 72;
  std::string s(sql.substr(0, kMax));
  for (char& c : s) {
    if (c == '\n' || c == '\t') c = ' ';
  }
  if (sql.size() > kMax) s += "...";
  return s;
}

core::Status ErrorFrom(sqlite3* db, int rc, std::string_view context) {
  std::string message(context);
  message += ": ";
  message += db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  return {CodeFor(rc), std::move(message)};
}

struct StringHash {
  using is_transparent = void;
  size_t operator()(std::string_view s) const { return std::hash<std::string_view>{}(s); }
};

}  // namespace

core::Status Annotate(const core::Status& status, std::string_view context) {
  if (status.ok() || context.empty()) return status;
  std::string message(context);
  message += ": ";
  message += status.message();
  return {status.code(), std::move(message)};
}

// ---------------------------------------------------------------------------
// Statement

Statement::Statement(Statement&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)),
      stmt_(std::exchange(other.stmt_, nullptr)),
      bind_rc_(std::exchange(other.bind_rc_, 0)),
      bind_index_(std::exchange(other.bind_index_, 0)) {}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
    db_ = std::exchange(other.db_, nullptr);
    stmt_ = std::exchange(other.stmt_, nullptr);
    bind_rc_ = std::exchange(other.bind_rc_, 0);
    bind_index_ = std::exchange(other.bind_index_, 0);
  }
  return *this;
}

Statement::~Statement() {
  if (stmt_ != nullptr) sqlite3_finalize(stmt_);
}

void Statement::NoteBind(int rc, int index) {
  if (rc != SQLITE_OK && bind_rc_ == 0) {
    bind_rc_ = rc;
    bind_index_ = index;
  }
}

void Statement::BindNull(int index) { NoteBind(sqlite3_bind_null(stmt_, index), index); }

void Statement::BindInt64(int index, int64_t value) {
  NoteBind(sqlite3_bind_int64(stmt_, index, value), index);
}

void Statement::BindDouble(int index, double value) {
  NoteBind(sqlite3_bind_double(stmt_, index, value), index);
}

void Statement::BindText(int index, std::string_view text) {
  // A null pointer would bind NULL; "" must stay an empty string.
  static constexpr char kEmpty[] = "";
  const char* data = text.data() != nullptr ? text.data() : kEmpty;
  NoteBind(sqlite3_bind_text64(stmt_, index, data, text.size(), SQLITE_STATIC, SQLITE_UTF8), index);
}

void Statement::BindBlob(int index, std::string_view bytes) {
  if (bytes.empty()) {
    NoteBind(sqlite3_bind_zeroblob(stmt_, index, 0), index);
    return;
  }
  NoteBind(sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_STATIC), index);
}

void Statement::BindOptionalInt64(int index, const std::optional<int64_t>& value) {
  if (value) {
    BindInt64(index, *value);
  } else {
    BindNull(index);
  }
}

void Statement::BindOptionalDouble(int index, const std::optional<double>& value) {
  if (value) {
    BindDouble(index, *value);
  } else {
    BindNull(index);
  }
}

void Statement::BindOptionalText(int index, const std::optional<std::string>& text) {
  if (text) {
    BindText(index, *text);
  } else {
    BindNull(index);
  }
}

void Statement::BindOptionalBlob(int index, const std::optional<std::string>& bytes) {
  if (bytes) {
    BindBlob(index, *bytes);
  } else {
    BindNull(index);
  }
}

core::StatusOr<bool> Statement::Step() {
  if (stmt_ == nullptr) return core::FailedPrecondition("step: statement not prepared");
  if (bind_rc_ != 0) {
    return core::Status(CodeFor(bind_rc_), "bind ?" + std::to_string(bind_index_) + ": " +
                                               sqlite3_errstr(bind_rc_) + " [" + ShortSql(sql()) +
                                               "]");
  }
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return core::Status(CodeFor(rc), std::string(sqlite3_errmsg(db_)) + " [" + ShortSql(sql()) + "]");
}

core::Status Statement::Run() {
  ResetOnExit reset(this);
  while (true) {
    core::StatusOr<bool> row = Step();
    if (!row.ok()) return row.status();
    if (!*row) return core::Status::Ok();
  }
}

void Statement::Reset() {
  if (stmt_ == nullptr) return;
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  bind_rc_ = 0;
  bind_index_ = 0;
}

int Statement::ColumnCount() const { return sqlite3_column_count(stmt_); }

bool Statement::ColumnIsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

int64_t Statement::ColumnInt64(int column) const { return sqlite3_column_int64(stmt_, column); }

int Statement::ColumnInt(int column) const { return sqlite3_column_int(stmt_, column); }

double Statement::ColumnDouble(int column) const { return sqlite3_column_double(stmt_, column); }

std::string Statement::ColumnText(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);  // after the conversion above
  if (text == nullptr) return {};
  return {reinterpret_cast<const char*>(text), static_cast<size_t>(size)};
}

std::string Statement::ColumnBlob(int column) const {
  const void* blob = sqlite3_column_blob(stmt_, column);
  const int size = sqlite3_column_bytes(stmt_, column);
  if (blob == nullptr) return {};
  return {static_cast<const char*>(blob), static_cast<size_t>(size)};
}

std::optional<int64_t> Statement::ColumnOptionalInt64(int column) const {
  if (ColumnIsNull(column)) return std::nullopt;
  return ColumnInt64(column);
}

std::optional<int> Statement::ColumnOptionalInt(int column) const {
  if (ColumnIsNull(column)) return std::nullopt;
  return ColumnInt(column);
}

std::optional<double> Statement::ColumnOptionalDouble(int column) const {
  if (ColumnIsNull(column)) return std::nullopt;
  return ColumnDouble(column);
}

std::optional<std::string> Statement::ColumnOptionalText(int column) const {
  if (ColumnIsNull(column)) return std::nullopt;
  return ColumnText(column);
}

std::optional<std::string> Statement::ColumnOptionalBlob(int column) const {
  if (ColumnIsNull(column)) return std::nullopt;
  return ColumnBlob(column);
}

std::string_view Statement::sql() const {
  if (stmt_ == nullptr) return {};
  const char* sql = sqlite3_sql(stmt_);
  return sql != nullptr ? std::string_view(sql) : std::string_view();
}

// ---------------------------------------------------------------------------
// Database

struct Database::State {
  sqlite3* db = nullptr;
  std::string path;
  std::unordered_map<std::string, std::unique_ptr<Statement>, StringHash, std::equal_to<>> cache;

  ~State() {
    cache.clear();  // finalize before closing
    if (db != nullptr) sqlite3_close_v2(db);
  }
};

Database::Database() = default;
Database::Database(Database&& other) noexcept = default;
Database& Database::operator=(Database&& other) noexcept = default;
Database::~Database() = default;

core::StatusOr<Database> Database::Open(const std::string& path, const DatabaseOptions& options) {
  Database database;
  database.state_ = std::make_unique<State>();
  database.state_->path = path;
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;
  if (options.create) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &database.state_->db, flags, nullptr);
  const std::string context = "open \"" + path + "\"";
  if (rc != SQLITE_OK) return ErrorFrom(database.state_->db, rc, context);
  sqlite3* db = database.state_->db;
  sqlite3_extended_result_codes(db, 1);
  sqlite3_busy_timeout(db, static_cast<int>(options.busy_timeout.count()));

  if (!options.query_only) {
    // Space freed by deletions can be returned to the file system (PRAGMA
    // incremental_vacuum). Takes effect only in a database that has no
    // tables yet: an older file keeps its mode.
    if (core::Status s = database.Exec("PRAGMA auto_vacuum=INCREMENTAL"); !s.ok()) {
      return Annotate(s, context);
    }
  }
  if (options.wal && path != ":memory:") {
    // Also the first read of the file: a non-database fails here.
    core::StatusOr<Statement> mode = database.Prepare("PRAGMA journal_mode=WAL");
    if (!mode.ok()) return Annotate(mode.status(), context);
    core::StatusOr<bool> row = mode->Step();
    if (!row.ok()) return Annotate(row.status(), context);
    const std::string journal = *row ? mode->ColumnText(0) : std::string();
    if (journal != "wal") {
      return core::FailedPrecondition(context + ": cannot enable WAL (journal_mode is \"" +
                                      journal + "\")");
    }
  }
  std::string pragmas = "PRAGMA synchronous=NORMAL;";
  pragmas += options.foreign_keys ? "PRAGMA foreign_keys=ON;" : "PRAGMA foreign_keys=OFF;";
  pragmas += "PRAGMA cache_size=-" + std::to_string(options.cache_size_kib) + ";";
  if (options.query_only) pragmas += "PRAGMA query_only=ON;";
  // Reads the schema, so a file that is no database fails here at the latest.
  pragmas += "SELECT count(*) FROM sqlite_schema;";
  if (core::Status s = database.Exec(pragmas); !s.ok()) return Annotate(s, context);
  return database;
}

core::Status Database::Exec(std::string_view sql) {
  if (!is_open()) return core::FailedPrecondition("exec: database not open");
  const std::string text(sql);
  char* error = nullptr;
  const int rc = sqlite3_exec(state_->db, text.c_str(), nullptr, nullptr, &error);
  if (rc == SQLITE_OK) return core::Status::Ok();
  std::string message = error != nullptr ? error : sqlite3_errstr(rc);
  sqlite3_free(error);
  return {CodeFor(rc), std::move(message) + " [" + ShortSql(sql) + "]"};
}

core::StatusOr<Statement> Database::Prepare(std::string_view sql) {
  if (!is_open()) return core::FailedPrecondition("prepare: database not open");
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(state_->db, sql.data(), static_cast<int>(sql.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) return ErrorFrom(state_->db, rc, "prepare [" + ShortSql(sql) + "]");
  if (stmt == nullptr)
    return core::InvalidArgument("prepare: no statement in \"" + ShortSql(sql) + "\"");
  return Statement(state_->db, stmt);
}

core::StatusOr<Statement*> Database::Cached(std::string_view sql) {
  if (!is_open()) return core::FailedPrecondition("prepare: database not open");
  auto it = state_->cache.find(sql);
  if (it != state_->cache.end()) return it->second.get();
  core::StatusOr<Statement> statement = Prepare(sql);
  if (!statement.ok()) return statement.status();
  auto owned = std::make_unique<Statement>(std::move(statement).value());
  Statement* raw = owned.get();
  state_->cache.emplace(std::string(sql), std::move(owned));
  return raw;
}

core::Status Database::LastError(std::string_view context) const {
  if (!is_open()) return core::FailedPrecondition(std::string(context) + ": database not open");
  return ErrorFrom(state_->db, sqlite3_extended_errcode(state_->db), context);
}

int64_t Database::Changes() const { return is_open() ? sqlite3_changes64(state_->db) : 0; }

bool Database::InTransaction() const {
  return is_open() && sqlite3_get_autocommit(state_->db) == 0;
}

core::StatusOr<int64_t> Database::UserVersion() {
  core::StatusOr<Statement*> stmt = Cached("PRAGMA user_version");
  if (!stmt.ok()) return stmt.status();
  ResetOnExit reset(*stmt);
  core::StatusOr<bool> row = (*stmt)->Step();
  if (!row.ok()) return row.status();
  return *row ? (*stmt)->ColumnInt64(0) : int64_t{0};
}

bool Database::is_open() const { return state_ != nullptr && state_->db != nullptr; }

const std::string& Database::path() const {
  static const std::string kNone;
  return state_ != nullptr ? state_->path : kNone;
}

sqlite3* Database::handle() const { return state_ != nullptr ? state_->db : nullptr; }

// ---------------------------------------------------------------------------
// Transaction

core::StatusOr<Transaction> Transaction::Begin(Database& db, Mode mode) {
  core::StatusOr<Statement*> begin =
      db.Cached(mode == Mode::kImmediate ? "BEGIN IMMEDIATE" : "BEGIN DEFERRED");
  if (!begin.ok()) return Annotate(begin.status(), "begin transaction");
  if (core::Status s = (*begin)->Run(); !s.ok()) return Annotate(s, "begin transaction");
  return Transaction(&db);
}

Transaction::Transaction(Transaction&& other) noexcept : db_(std::exchange(other.db_, nullptr)) {}

Transaction& Transaction::operator=(Transaction&& other) noexcept {
  if (this != &other) {
    End();
    db_ = std::exchange(other.db_, nullptr);
  }
  return *this;
}

Transaction::~Transaction() { End(); }

void Transaction::End() noexcept {
  if (db_ == nullptr) return;
  try {
    (void)Rollback();
  } catch (...) {
    // Only allocation can throw here; this must not.
  }
  db_ = nullptr;
}

core::Status Transaction::Commit() {
  if (db_ == nullptr) return core::FailedPrecondition("commit: transaction not active");
  if (!db_->InTransaction()) {
    db_ = nullptr;
    return core::FailedPrecondition("commit: SQLite already rolled the transaction back");
  }
  core::StatusOr<Statement*> commit = db_->Cached("COMMIT");
  core::Status s = commit.ok() ? (*commit)->Run() : commit.status();
  // A failed COMMIT (e.g. SQLITE_BUSY) leaves the transaction open: the
  // destructor (or Rollback()) ends it.
  if (s.ok() || !db_->InTransaction()) db_ = nullptr;
  return Annotate(s, "commit");
}

core::Status Transaction::Rollback() {
  if (db_ == nullptr) return core::Status::Ok();
  Database* db = std::exchange(db_, nullptr);
  if (!db->InTransaction()) return core::Status::Ok();
  core::StatusOr<Statement*> rollback = db->Cached("ROLLBACK");
  core::Status s = rollback.ok() ? (*rollback)->Run() : rollback.status();
  return Annotate(s, "rollback");
}

// ---------------------------------------------------------------------------
// Savepoint

core::StatusOr<Savepoint> Savepoint::Begin(Database& db, std::string_view name) {
  core::StatusOr<Statement*> begin = db.Cached("SAVEPOINT " + std::string(name));
  if (!begin.ok()) return Annotate(begin.status(), "savepoint");
  if (core::Status s = (*begin)->Run(); !s.ok()) return Annotate(s, "savepoint");
  return Savepoint(&db, std::string(name));
}

Savepoint::Savepoint(Savepoint&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)), name_(std::move(other.name_)) {}

Savepoint& Savepoint::operator=(Savepoint&& other) noexcept {
  if (this != &other) {
    End();
    db_ = std::exchange(other.db_, nullptr);
    name_ = std::move(other.name_);
  }
  return *this;
}

Savepoint::~Savepoint() { End(); }

void Savepoint::End() noexcept {
  if (db_ == nullptr) return;
  try {
    (void)RollbackTo();
  } catch (...) {
    // Only allocation can throw here; this must not.
  }
  db_ = nullptr;
}

core::Status Savepoint::Release() {
  if (db_ == nullptr) return core::FailedPrecondition("release: savepoint not active");
  Database* db = std::exchange(db_, nullptr);
  if (!db->InTransaction()) {
    return core::FailedPrecondition("release " + name_ +
                                    ": SQLite already rolled the transaction back");
  }
  core::StatusOr<Statement*> release = db->Cached("RELEASE " + name_);
  core::Status s = release.ok() ? (*release)->Run() : release.status();
  return Annotate(s, "release " + name_);
}

core::Status Savepoint::RollbackTo() {
  if (db_ == nullptr) return core::Status::Ok();
  Database* db = std::exchange(db_, nullptr);
  if (!db->InTransaction()) {
    return core::FailedPrecondition("rollback to " + name_ +
                                    ": SQLite already rolled the transaction back");
  }
  // ROLLBACK TO keeps the savepoint on the stack; RELEASE pops it.
  core::StatusOr<Statement*> rollback = db->Cached("ROLLBACK TO " + name_);
  core::Status s = rollback.ok() ? (*rollback)->Run() : rollback.status();
  if (!s.ok()) return Annotate(s, "rollback to " + name_);
  core::StatusOr<Statement*> release = db->Cached("RELEASE " + name_);
  s = release.ok() ? (*release)->Run() : release.status();
  return Annotate(s, "release " + name_);
}

}  // namespace seamnav::storage
