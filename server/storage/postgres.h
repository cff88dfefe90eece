// A small RAII layer over libpq for PostgresStore, in the manner of
// sqlite.h: no exceptions, every failure a core::Status whose message carries
// the server's text. Parameters and results use libpq's binary format (exact
// doubles, bytea without escaping, no number parsing).
//
// Thread safety: a pg::Connection is used by one thread at a time; the caller
// serialises (PostgresStore gives each connection to one thread at a time).
//
// Status codes from SQLSTATE classes (core has no ALREADY_EXISTS): a lost or
// refused connection (class 08, 57P01-57P03, or an error without SQLSTATE:
// libpq's own, such as "server closed the connection unexpectedly") ->
// UNAVAILABLE; constraint violations (23), serialization failures and
// deadlocks (40), lock timeouts (55P03), cancelled statements (57014) and
// SQL errors -> FAILED_PRECONDITION; bad values (22) -> INVALID_ARGUMENT; a
// full disk (53100), I/O errors (58) and corruption (XX001, XX002) ->
// DATA_LOSS; other resource shortages (53: too many connections, memory) ->
// UNAVAILABLE.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

// libpq's handles (libpq-fe.h declares them the same way); this header does
// not pull libpq's headers into its users.
typedef struct pg_conn PGconn;
typedef struct pg_result PGresult;

namespace seamnav::storage::pg {

// Type OIDs of the parameters and columns this layer uses (pg_type.dat).
inline constexpr unsigned kBool = 16;
inline constexpr unsigned kBytea = 17;
inline constexpr unsigned kInt8 = 20;
inline constexpr unsigned kInt2 = 21;
inline constexpr unsigned kInt4 = 23;
inline constexpr unsigned kText = 25;
inline constexpr unsigned kFloat8 = 701;
inline constexpr unsigned kInt8Array = 1016;
inline constexpr unsigned kFloat8Array = 1022;
inline constexpr unsigned kByteaArray = 1001;

// A one-dimensional array parameter in binary format (unnest() turns it into
// rows: one statement for a whole batch of points).
class ArrayParam {
 public:
  explicit ArrayParam(unsigned element_oid) : element_oid_(element_oid) {}
  void AddInt64(int64_t value);
  void AddDouble(double value);
  void AddBytes(std::string_view bytes);
  void AddNull();
  void AddOptionalInt64(const std::optional<int64_t>& value);
  void AddOptionalDouble(const std::optional<double>& value);
  // The wire form: header, then each element as length + bytes.
  std::string Encode() const;

 private:
  unsigned element_oid_;
  std::string elements_;
  int32_t count_ = 0;
  bool has_null_ = false;
};

// A statement's parameters, $1 first. Values are copied (binary format).
class Params {
 public:
  Params& Int64(int64_t value);
  Params& Double(double value);
  Params& Bool(bool value);
  Params& Text(std::string_view text);
  Params& Bytes(std::string_view bytes);
  Params& Null(unsigned type_oid);
  Params& OptionalInt64(const std::optional<int64_t>& value);
  Params& OptionalDouble(const std::optional<double>& value);
  Params& OptionalText(const std::optional<std::string>& text);
  Params& OptionalBytes(const std::optional<std::string>& bytes);
  Params& Array(unsigned array_oid, const ArrayParam& array);

  int size() const { return static_cast<int>(types_.size()); }
  const unsigned* types() const { return types_.data(); }
  // Pointers into the stored values; valid until the next Add.
  std::vector<const char*> values() const;
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  Params& Add(unsigned type_oid, std::optional<std::string> value);
  std::vector<unsigned> types_;
  std::vector<std::optional<std::string>> values_;
  std::vector<int> lengths_;
  std::vector<int> formats_;
};

// A query's result (binary columns). Movable; cleared on destruction.
// Getters take a 0-based row and column; they assume the column's type is
// what the query selects (int2/int4/int8, float8, text, bytea, bool).
class Result {
 public:
  Result() = default;
  explicit Result(PGresult* result) : result_(result) {}
  Result(Result&& other) noexcept;
  Result& operator=(Result&& other) noexcept;
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;
  ~Result();

  int rows() const;
  // Rows an INSERT/UPDATE/DELETE changed.
  int64_t affected() const;
  bool IsNull(int row, int column) const;
  int64_t Int64(int row, int column) const;
  int Int(int row, int column) const { return static_cast<int>(Int64(row, column)); }
  double Double(int row, int column) const;
  bool Bool(int row, int column) const;
  std::string Text(int row, int column) const;  // text and bytea alike
  std::string Bytes(int row, int column) const { return Text(row, column); }
  std::optional<int64_t> OptionalInt64(int row, int column) const;
  std::optional<int> OptionalInt(int row, int column) const;
  std::optional<double> OptionalDouble(int row, int column) const;
  std::optional<std::string> OptionalText(int row, int column) const;
  std::optional<std::string> OptionalBytes(int row, int column) const {
    return OptionalText(row, column);
  }

 private:
  PGresult* result_ = nullptr;
};

// The conninfo (a postgresql:// URI or key=value string) described for
// messages and logs: host, port, database and user, never the password.
std::string DescribeConninfo(const std::string& conninfo);

// One connection. Movable, not copyable.
class Connection {
 public:
  // Connects (INVALID_ARGUMENT for a conninfo libpq cannot parse,
  // UNAVAILABLE when the server cannot be reached or refuses) and sets
  // client_encoding UTF8 and synchronous_commit on. `application_name` shows
  // in pg_stat_activity.
  static core::StatusOr<Connection> Open(const std::string& conninfo,
                                         std::string_view application_name);

  Connection();
  Connection(Connection&& other) noexcept;
  Connection& operator=(Connection&& other) noexcept;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection();

  // Runs one or more ';'-separated statements without parameters (schema
  // scripts, BEGIN, SAVEPOINT, SET).
  core::Status Exec(std::string_view sql);
  // Runs `sql` as this connection's prepared statement for that text
  // (prepared on first use with the parameter types of `params`; a given
  // text must always get the same types).
  core::StatusOr<Result> Query(const std::string& sql, const Params& params = {});
  // Runs `sql` once, unprepared.
  core::StatusOr<Result> QueryOnce(const std::string& sql, const Params& params = {});

  // False once the connection is lost.
  bool ok() const;
  // Reconnects with the same conninfo (prepared statements are prepared
  // again on use). UNAVAILABLE if the server cannot be reached.
  core::Status Reset();
  // True inside BEGIN ... COMMIT (also when the transaction is aborted).
  bool InTransaction() const;
  // The server process of this connection (pg_terminate_backend's argument).
  int BackendPid() const;
  // DescribeConninfo of the conninfo it was opened with.
  const std::string& description() const;
  PGconn* handle() const;

 private:
  struct State;
  core::Status Configure();
  core::StatusOr<Result> Check(PGresult* result, std::string_view sql);
  std::unique_ptr<State> state_;
};

// The status of a failed libpq call: "context: message" with the code of
// the file comment. `result` may be null (the connection's error then).
core::Status ErrorStatus(PGconn* connection, const PGresult* result, std::string_view context);

}  // namespace seamnav::storage::pg
