#include "server/storage/postgres.h"

#include <libpq-fe.h>

#include <bit>
#include <cstring>
#include <utility>

#include "server/storage/sqlite.h"  // Annotate

namespace seamnav::storage::pg {
namespace {

using core::Status;
using core::StatusOr;

void PutBe32(std::string& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out.push_back(static_cast<char>((v >> shift) & 0xffu));
}

void PutBe64(std::string& out, uint64_t v) {
  for (int shift = 56; shift >= 0; shift -= 8)
    out.push_back(static_cast<char>((v >> shift) & 0xffu));
}

uint64_t GetBe(const char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(p[i]);
  return v;
}

std::string Be64(uint64_t v) {
  std::string out;
  PutBe64(out, v);
  return out;
}

// libpq's messages end in a newline and may span lines; one line for a Status.
std::string OneLine(std::string_view text) {
  std::string out;
  for (char c : text) {
    if (c == '\n') {
      out += "; ";
    } else {
      out += c;
    }
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

core::StatusCode CodeFor(std::string_view sqlstate, bool connection_lost) {
  if (connection_lost) return core::StatusCode::kUnavailable;
  if (sqlstate.size() != 5) return core::StatusCode::kFailedPrecondition;
  const std::string_view cls = sqlstate.substr(0, 2);
  if (cls == "08" || sqlstate == "57P01" || sqlstate == "57P02" || sqlstate == "57P03") {
    return core::StatusCode::kUnavailable;
  }
  if (cls == "22") return core::StatusCode::kInvalidArgument;
  if (sqlstate == "53100" || cls == "58" || sqlstate == "XX001" || sqlstate == "XX002") {
    return core::StatusCode::kDataLoss;
  }
  if (cls == "53") return core::StatusCode::kUnavailable;
  return core::StatusCode::kFailedPrecondition;
}

}  // namespace

// ---------------------------------------------------------------------------
// Parameters

void ArrayParam::AddInt64(int64_t value) {
  PutBe32(elements_, 8);
  PutBe64(elements_, static_cast<uint64_t>(value));
  ++count_;
}

void ArrayParam::AddDouble(double value) {
  PutBe32(elements_, 8);
  PutBe64(elements_, std::bit_cast<uint64_t>(value));
  ++count_;
}

void ArrayParam::AddBytes(std::string_view bytes) {
  PutBe32(elements_, static_cast<uint32_t>(bytes.size()));
  elements_.append(bytes);
  ++count_;
}

void ArrayParam::AddNull() {
  PutBe32(elements_, 0xffffffffu);  // length -1
  has_null_ = true;
  ++count_;
}

void ArrayParam::AddOptionalInt64(const std::optional<int64_t>& value) {
  if (value) {
    AddInt64(*value);
  } else {
    AddNull();
  }
}

void ArrayParam::AddOptionalDouble(const std::optional<double>& value) {
  if (value) {
    AddDouble(*value);
  } else {
    AddNull();
  }
}

std::string ArrayParam::Encode() const {
  // array_recv: ndim, has-null flag, element type, then per dimension its
  // length and lower bound; an empty array has no dimensions.
  std::string out;
  PutBe32(out, count_ == 0 ? 0 : 1);
  PutBe32(out, has_null_ ? 1 : 0);
  PutBe32(out, element_oid_);
  if (count_ > 0) {
    PutBe32(out, static_cast<uint32_t>(count_));
    PutBe32(out, 1);
  }
  out += elements_;
  return out;
}

Params& Params::Add(unsigned type_oid, std::optional<std::string> value) {
  types_.push_back(type_oid);
  lengths_.push_back(value ? static_cast<int>(value->size()) : 0);
  formats_.push_back(1);
  values_.push_back(std::move(value));
  return *this;
}

Params& Params::Int64(int64_t value) { return Add(kInt8, Be64(static_cast<uint64_t>(value))); }
Params& Params::Double(double value) { return Add(kFloat8, Be64(std::bit_cast<uint64_t>(value))); }
Params& Params::Bool(bool value) { return Add(kBool, std::string(1, value ? '\1' : '\0')); }
Params& Params::Text(std::string_view text) { return Add(kText, std::string(text)); }
Params& Params::Bytes(std::string_view bytes) { return Add(kBytea, std::string(bytes)); }
Params& Params::Null(unsigned type_oid) { return Add(type_oid, std::nullopt); }

Params& Params::OptionalInt64(const std::optional<int64_t>& value) {
  return value ? Int64(*value) : Null(kInt8);
}
Params& Params::OptionalDouble(const std::optional<double>& value) {
  return value ? Double(*value) : Null(kFloat8);
}
Params& Params::OptionalText(const std::optional<std::string>& text) {
  return text ? Text(*text) : Null(kText);
}
Params& Params::OptionalBytes(const std::optional<std::string>& bytes) {
  return bytes ? Bytes(*bytes) : Null(kBytea);
}
Params& Params::Array(unsigned array_oid, const ArrayParam& array) {
  return Add(array_oid, array.Encode());
}

std::vector<const char*> Params::values() const {
  std::vector<const char*> out;
  out.reserve(values_.size());
  for (const std::optional<std::string>& v : values_) out.push_back(v ? v->data() : nullptr);
  return out;
}

// ---------------------------------------------------------------------------
// Results

Result::Result(Result&& other) noexcept : result_(std::exchange(other.result_, nullptr)) {}

Result& Result::operator=(Result&& other) noexcept {
  if (this != &other) {
    if (result_ != nullptr) PQclear(result_);
    result_ = std::exchange(other.result_, nullptr);
  }
  return *this;
}

Result::~Result() {
  if (result_ != nullptr) PQclear(result_);
}

int Result::rows() const { return result_ == nullptr ? 0 : PQntuples(result_); }

int64_t Result::affected() const {
  if (result_ == nullptr) return 0;
  const char* n = PQcmdTuples(result_);
  return (n == nullptr || *n == '\0') ? 0 : std::strtoll(n, nullptr, 10);
}

bool Result::IsNull(int row, int column) const { return PQgetisnull(result_, row, column) != 0; }

int64_t Result::Int64(int row, int column) const {
  const char* p = PQgetvalue(result_, row, column);
  switch (PQgetlength(result_, row, column)) {
    case 8:
      return static_cast<int64_t>(GetBe(p, 8));
    case 4:
      return static_cast<int32_t>(GetBe(p, 4));
    case 2:
      return static_cast<int16_t>(GetBe(p, 2));
    case 1:
      return static_cast<unsigned char>(p[0]);  // bool
    default:
      return 0;
  }
}

double Result::Double(int row, int column) const {
  const char* p = PQgetvalue(result_, row, column);
  if (PQgetlength(result_, row, column) == 4) {
    return std::bit_cast<float>(static_cast<uint32_t>(GetBe(p, 4)));
  }
  return std::bit_cast<double>(GetBe(p, 8));
}

bool Result::Bool(int row, int column) const { return Int64(row, column) != 0; }

std::string Result::Text(int row, int column) const {
  return std::string(PQgetvalue(result_, row, column),
                     static_cast<size_t>(PQgetlength(result_, row, column)));
}

std::optional<int64_t> Result::OptionalInt64(int row, int column) const {
  if (IsNull(row, column)) return std::nullopt;
  return Int64(row, column);
}

std::optional<int> Result::OptionalInt(int row, int column) const {
  if (IsNull(row, column)) return std::nullopt;
  return Int(row, column);
}

std::optional<double> Result::OptionalDouble(int row, int column) const {
  if (IsNull(row, column)) return std::nullopt;
  return Double(row, column);
}

std::optional<std::string> Result::OptionalText(int row, int column) const {
  if (IsNull(row, column)) return std::nullopt;
  return Text(row, column);
}

// ---------------------------------------------------------------------------
// Errors

Status ErrorStatus(PGconn* connection, const PGresult* result, std::string_view context) {
  std::string sqlstate;
  std::string message;
  if (result != nullptr) {
    if (const char* s = PQresultErrorField(result, PG_DIAG_SQLSTATE)) sqlstate = s;
    if (const char* primary = PQresultErrorField(result, PG_DIAG_MESSAGE_PRIMARY)) {
      message = primary;
      if (const char* detail = PQresultErrorField(result, PG_DIAG_MESSAGE_DETAIL)) {
        message += std::string(" (") + detail + ")";
      }
    } else {
      message = PQresultErrorMessage(result);
    }
  }
  if (message.empty() && connection != nullptr) message = PQerrorMessage(connection);
  if (message.empty()) message = "unknown libpq error";
  message = OneLine(message);
  if (!sqlstate.empty()) message += " [SQLSTATE " + sqlstate + "]";
  // An error without SQLSTATE is libpq's own: the connection failed (the
  // server went, a send failed). PQstatus may say so only on the next call.
  const bool lost =
      connection == nullptr || PQstatus(connection) != CONNECTION_OK || sqlstate.empty();
  return Annotate(Status(CodeFor(sqlstate, lost), message), context);
}

std::string DescribeConninfo(const std::string& conninfo) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(conninfo.c_str(), &error);
  if (options == nullptr) {
    if (error != nullptr) PQfreemem(error);
    return "PostgreSQL (a conninfo libpq cannot parse)";
  }
  std::string host;
  std::string port;
  std::string dbname;
  std::string user;
  for (PQconninfoOption* o = options; o->keyword != nullptr; ++o) {
    if (o->val == nullptr || *o->val == '\0') continue;
    const std::string_view key = o->keyword;
    if (key == "host" || (key == "hostaddr" && host.empty())) host = o->val;
    if (key == "port") port = o->val;
    if (key == "dbname") dbname = o->val;
    if (key == "user") user = o->val;
  }
  PQconninfoFree(options);
  std::string out = "PostgreSQL database \"" + (dbname.empty() ? user : dbname) + "\"";
  out += " on " + (host.empty() ? std::string("the default socket") : host);
  if (!port.empty()) out += " port " + port;
  if (!user.empty()) out += " as " + user;
  return out;
}

// ---------------------------------------------------------------------------
// Connection

struct Connection::State {
  std::string conninfo;
  std::string description;
  PGconn* conn = nullptr;
  std::map<std::string, std::string, std::less<>> prepared;  // sql -> statement name
  bool broken = false;                                       // an error said the connection is gone
  ~State() {
    if (conn != nullptr) PQfinish(conn);
  }
};

Connection::Connection() = default;
Connection::Connection(Connection&& other) noexcept = default;
Connection& Connection::operator=(Connection&& other) noexcept = default;
Connection::~Connection() = default;

StatusOr<Connection> Connection::Open(const std::string& conninfo,
                                      std::string_view application_name) {
  const std::string description = DescribeConninfo(conninfo);
  {
    char* error = nullptr;
    PQconninfoOption* parsed = PQconninfoParse(conninfo.c_str(), &error);
    if (parsed == nullptr) {
      std::string why = error != nullptr ? OneLine(error) : "out of memory";
      if (error != nullptr) PQfreemem(error);
      // The text may carry a password; libpq's message names the problem.
      return core::InvalidArgument("postgres: cannot parse the connection URI: " + why);
    }
    PQconninfoFree(parsed);
  }
  Connection c;
  c.state_ = std::make_unique<State>();
  c.state_->conninfo = conninfo;
  c.state_->description = description;
  const std::string app(application_name);
  // dbname is expanded as the whole conninfo; keywords after it override it.
  const char* keywords[] = {"dbname", "application_name", nullptr};
  const char* values[] = {conninfo.c_str(), app.c_str(), nullptr};
  c.state_->conn = PQconnectdbParams(keywords, values, /*expand_dbname=*/1);
  if (c.state_->conn == nullptr) return core::Unavailable("postgres: out of memory");
  if (PQstatus(c.state_->conn) != CONNECTION_OK) {
    return Status(core::StatusCode::kUnavailable, "postgres: connecting to " + description + ": " +
                                                      OneLine(PQerrorMessage(c.state_->conn)));
  }
  if (Status s = c.Configure(); !s.ok()) return s;
  return c;
}

namespace {

// The server's NOTICE and WARNING messages (e.g. "terminating connection
// due to administrator command" before a FATAL) would go to stderr; what
// matters arrives as the error of the statement.
void IgnoreNotice(void*, const char*) {}

}  // namespace

Status Connection::Configure() {
  PQsetNoticeProcessor(state_->conn, IgnoreNotice, nullptr);
  // Acknowledged = committed: whatever the server's default, COMMIT returns
  // only once the commit is flushed to the WAL.
  return Annotate(Exec("SET client_encoding = 'UTF8'; SET synchronous_commit = on"),
                  "postgres: configure " + state_->description);
}

Status Connection::Exec(std::string_view sql) {
  const std::string text(sql);
  PGresult* result = PQexec(state_->conn, text.c_str());
  StatusOr<Result> checked = Check(result, text);
  return checked.ok() ? Status::Ok() : checked.status();
}

StatusOr<Result> Connection::Check(PGresult* result, std::string_view) {
  const ExecStatusType status = result == nullptr ? PGRES_FATAL_ERROR : PQresultStatus(result);
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) return Result(result);
  Status error = ErrorStatus(state_->conn, result, "");
  if (error.code() == core::StatusCode::kUnavailable) state_->broken = true;
  if (result != nullptr) PQclear(result);
  return error;
}

StatusOr<Result> Connection::Query(const std::string& sql, const Params& params) {
  auto it = state_->prepared.find(sql);
  if (it == state_->prepared.end()) {
    std::string name = "s" + std::to_string(state_->prepared.size());
    PGresult* prepared = PQprepare(state_->conn, name.c_str(), sql.c_str(), params.size(),
                                   reinterpret_cast<const Oid*>(params.types()));
    StatusOr<Result> checked = Check(prepared, sql);
    if (!checked.ok()) return checked.status();
    it = state_->prepared.emplace(sql, std::move(name)).first;
  }
  const std::vector<const char*> values = params.values();
  return Check(PQexecPrepared(state_->conn, it->second.c_str(), params.size(), values.data(),
                              params.lengths(), params.formats(), /*resultFormat=*/1),
               sql);
}

StatusOr<Result> Connection::QueryOnce(const std::string& sql, const Params& params) {
  const std::vector<const char*> values = params.values();
  return Check(PQexecParams(state_->conn, sql.c_str(), params.size(),
                            reinterpret_cast<const Oid*>(params.types()), values.data(),
                            params.lengths(), params.formats(), /*resultFormat=*/1),
               sql);
}

bool Connection::ok() const {
  return state_ != nullptr && state_->conn != nullptr && !state_->broken &&
         PQstatus(state_->conn) == CONNECTION_OK;
}

Status Connection::Reset() {
  state_->prepared.clear();  // they lived in the old server session
  PQreset(state_->conn);
  state_->broken = false;
  if (PQstatus(state_->conn) != CONNECTION_OK) {
    return Status(core::StatusCode::kUnavailable, "postgres: reconnecting to " +
                                                      state_->description + ": " +
                                                      OneLine(PQerrorMessage(state_->conn)));
  }
  return Configure();
}

bool Connection::InTransaction() const {
  const PGTransactionStatusType t = PQtransactionStatus(state_->conn);
  return t == PQTRANS_INTRANS || t == PQTRANS_INERROR || t == PQTRANS_ACTIVE;
}

int Connection::BackendPid() const { return PQbackendPID(state_->conn); }

const std::string& Connection::description() const { return state_->description; }

PGconn* Connection::handle() const { return state_ == nullptr ? nullptr : state_->conn; }

}  // namespace seamnav::storage::pg
