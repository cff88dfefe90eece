// RAII over the sqlite3 C API (in the manner of SQLiteCpp's Database,
// Statement and Transaction), without exceptions: every failure is a
// core::Status whose message carries SQLite's error text.
//
// Thread safety. Connections are opened in SQLite's multi-thread mode
// (SQLITE_OPEN_NOMUTEX): a Database and every Statement prepared on it must be
// used by one thread at a time; the caller serialises (Store holds a mutex per
// connection). Different Database objects may be used concurrently.
//
// Status codes from SQLite result codes (core has no ALREADY_EXISTS, INTERNAL
// or UNAVAILABLE): constraint violations, SQLITE_BUSY/LOCKED and SQL errors
// -> FAILED_PRECONDITION; I/O errors, a full disk, corruption, "not a
// database" -> DATA_LOSS; SQLITE_TOOBIG, SQLITE_RANGE, SQLITE_MISUSE ->
// INVALID_ARGUMENT.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "core/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace seamnav::storage {

// Prefixes `context` ("sessions: insert \"s1\"") to a failed status's message;
// OK, or an empty context, leaves the status as it is.
core::Status Annotate(const core::Status& status, std::string_view context);

// A prepared statement. Movable, not copyable; finalized on destruction.
//
// Binding: indices are 1-based (SQLite's "?N"). Text and blobs are bound
// without copying (SQLITE_STATIC): the bytes must stay alive and unchanged
// until the statement is Reset() or re-bound. A failed bind is remembered
// and returned by the next Step()/Run(), so call sites need not check each one.
// Columns: indices are 0-based; getters are valid only after Step() returned
// true and until the next Step()/Reset().
class Statement {
 public:
  Statement() = default;
  Statement(sqlite3* db, sqlite3_stmt* stmt) : db_(db), stmt_(stmt) {}
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  void BindNull(int index);
  void BindInt64(int index, int64_t value);
  void BindDouble(int index, double value);  // NaN is stored as NULL by SQLite
  void BindText(int index, std::string_view text);
  void BindBlob(int index, std::string_view bytes);  // an empty blob, never NULL
  void BindOptionalInt64(int index, const std::optional<int64_t>& value);
  void BindOptionalDouble(int index, const std::optional<double>& value);
  void BindOptionalText(int index, const std::optional<std::string>& text);
  void BindOptionalBlob(int index, const std::optional<std::string>& bytes);

  // Advances: true when a row is available, false when the statement is done.
  core::StatusOr<bool> Step();
  // Steps to completion (rows are skipped), then Reset()s, for statements
  // that return nothing (INSERT, UPDATE, BEGIN, ...).
  core::Status Run();
  // Makes the statement runnable again and clears all bindings. Never fails
  // (the error of a failed step was already returned by Step()).
  void Reset();

  int ColumnCount() const;
  bool ColumnIsNull(int column) const;
  int64_t ColumnInt64(int column) const;
  int ColumnInt(int column) const;
  double ColumnDouble(int column) const;
  std::string ColumnText(int column) const;
  std::string ColumnBlob(int column) const;
  std::optional<int64_t> ColumnOptionalInt64(int column) const;
  std::optional<int> ColumnOptionalInt(int column) const;
  std::optional<double> ColumnOptionalDouble(int column) const;
  std::optional<std::string> ColumnOptionalText(int column) const;
  std::optional<std::string> ColumnOptionalBlob(int column) const;

  bool valid() const { return stmt_ != nullptr; }
  std::string_view sql() const;
  sqlite3_stmt* handle() const { return stmt_; }

 private:
  void NoteBind(int rc, int index);

  sqlite3* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  int bind_rc_ = 0;  // first failed bind's result code, 0 = none
  int bind_index_ = 0;
};

// Calls Reset() on a statement when the scope ends, so a cached statement
// never keeps a read snapshot or dangling bindings alive.
class ResetOnExit {
 public:
  explicit ResetOnExit(Statement* statement) : statement_(statement) {}
  ResetOnExit(const ResetOnExit&) = delete;
  ResetOnExit& operator=(const ResetOnExit&) = delete;
  ~ResetOnExit() {
    if (statement_ != nullptr) statement_->Reset();
  }

 private:
  Statement* statement_;
};

struct DatabaseOptions {
  bool create = true;       // create the file if missing
  bool query_only = false;  // PRAGMA query_only: refuse writes on this connection
  // WAL journal (persistent in the file). ":memory:" databases keep their
  // in-memory journal.
  bool wal = true;
  bool foreign_keys = true;
  // How long a statement waits for a lock held by another connection.
  std::chrono::milliseconds busy_timeout{5000};
  // Page cache per connection, KiB.
  int64_t cache_size_kib = 8192;
};

// One connection. Movable, not copyable; closing finalizes the cached
// statements. Pragmas set at open: journal_mode=WAL (file databases),
// synchronous=NORMAL (with WAL: a commit survives a process crash; an OS
// crash or power loss may lose the last commits, never corrupts), foreign_keys,
// busy_timeout, cache_size.
class Database {
 public:
  // `path` is a file path or ":memory:" (a private database per connection).
  static core::StatusOr<Database> Open(const std::string& path,
                                       const DatabaseOptions& options = {});

  Database();
  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  // Runs one or more ';'-separated statements without parameters or results
  // (schema scripts, pragmas).
  core::Status Exec(std::string_view sql);
  // Prepares one statement; the caller owns it.
  core::StatusOr<Statement> Prepare(std::string_view sql);
  // The connection's cached statement for `sql`, prepared on first use. The
  // pointer lives as long as the Database. Reset it after use (ResetOnExit).
  core::StatusOr<Statement*> Cached(std::string_view sql);

  // A status built from the connection's last error: "context: errmsg".
  core::Status LastError(std::string_view context) const;
  // Rows changed by the last INSERT/UPDATE/DELETE.
  int64_t Changes() const;
  // True inside BEGIN ... COMMIT. SQLite may roll a transaction back by
  // itself after some errors (SQLITE_FULL, SQLITE_IOERR, SQLITE_NOMEM).
  bool InTransaction() const;
  // PRAGMA user_version.
  core::StatusOr<int64_t> UserVersion();

  bool is_open() const;
  const std::string& path() const;
  sqlite3* handle() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// BEGIN ... COMMIT. The destructor rolls back when Commit() was not called
// (or failed) and never throws; a rollback error there is ignored.
class Transaction {
 public:
  enum class Mode {
    kDeferred,   // read transaction until the first write
    kImmediate,  // takes the write lock at BEGIN (what writers should use)
  };
  static core::StatusOr<Transaction> Begin(Database& db, Mode mode = Mode::kDeferred);

  Transaction(Transaction&& other) noexcept;
  // Rolls back this transaction if still active, then takes over `other`.
  Transaction& operator=(Transaction&& other) noexcept;
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();

  core::Status Commit();
  // Explicit rollback; OK if SQLite had already rolled back by itself.
  core::Status Rollback();
  bool active() const { return db_ != nullptr; }

 private:
  explicit Transaction(Database* db) : db_(db) {}
  void End() noexcept;  // rolls back if active; never throws
  Database* db_;        // nullptr once committed or rolled back
};

// SAVEPOINT `name` ... RELEASE, nestable inside a Transaction. The
// destructor rolls back to the savepoint (undoing only its work, the outer
// transaction stays open) when Release() was not called. `name` must be a
// plain SQL identifier.
class Savepoint {
 public:
  static core::StatusOr<Savepoint> Begin(Database& db, std::string_view name);

  Savepoint(Savepoint&& other) noexcept;
  // Rolls back to this savepoint if still active, then takes over `other`.
  Savepoint& operator=(Savepoint&& other) noexcept;
  Savepoint(const Savepoint&) = delete;
  Savepoint& operator=(const Savepoint&) = delete;
  ~Savepoint();

  core::Status Release();
  core::Status RollbackTo();  // undoes the work and ends the savepoint
  bool active() const { return db_ != nullptr; }

 private:
  Savepoint(Database* db, std::string name) : db_(db), name_(std::move(name)) {}
  void End() noexcept;  // rolls back to the savepoint if active; never throws
  Database* db_;
  std::string name_;
};

}  // namespace seamnav::storage
