#include "store/sqlite.hpp"

#include <sqlite3.h>

#include <bit>

namespace grainflow::store {

namespace {

constexpr int kBusyTimeoutMs = busy_timeout_ms;

std::string with_sql(sqlite3* db, std::string_view sql) {
  return std::string(sqlite3_errmsg(db)) + " (SQL: " + std::string(sql) + ")";
}

}  // namespace

void Connection::set_busy_timeout(int ms) { sqlite3_busy_timeout(db_.get(), ms); }

Error::Error(int code, const std::string& message) : std::runtime_error(message), code_(code) {}

bool Error::transient() const noexcept {
  switch (code_ & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_FULL:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN:
      return true;
    default:
      return false;
  }
}

// ---- Statement ---------------------------------------------------------------------------

void Statement::Finalize::operator()(sqlite3_stmt* stmt) const noexcept { sqlite3_finalize(stmt); }

void Statement::fail(int code) const {
  throw Error(code, with_sql(sqlite3_db_handle(stmt_.get()), sqlite3_sql(stmt_.get())));
}

void Statement::bind(int index, std::int64_t value) {
  if (int rc = sqlite3_bind_int64(stmt_.get(), index, value); rc != SQLITE_OK) fail(rc);
}

void Statement::bind(int index, double value) {
  if (int rc = sqlite3_bind_double(stmt_.get(), index, value); rc != SQLITE_OK) fail(rc);
}

void Statement::bind(int index, std::string_view text) {
  // A null data pointer would bind SQL NULL instead of an empty string.
  const char* data = text.data() ? text.data() : "";
  int rc = sqlite3_bind_text64(stmt_.get(), index, data, text.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) fail(rc);
}

void Statement::bind(int index, std::span<const std::byte> bytes) {
  // A null data pointer would bind SQL NULL instead of an empty BLOB.
  int rc = bytes.empty()
               ? sqlite3_bind_zeroblob(stmt_.get(), index, 0)
               : sqlite3_bind_blob64(stmt_.get(), index, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) fail(rc);
}

void Statement::bind(int index, std::span<const double> values) {
  // Byte by byte rather than memcpy so the file reads the same on any host byte order.
  std::vector<std::byte> bytes(values.size() * 8);
  for (std::size_t i = 0; i < values.size(); ++i) {
    auto bits = std::bit_cast<std::uint64_t>(values[i]);
    for (std::size_t b = 0; b < 8; ++b) bytes[i * 8 + b] = static_cast<std::byte>(bits >> (8 * b));
  }
  bind(index, std::span<const std::byte>(bytes));
}

void Statement::bind(int index, std::nullopt_t) {
  if (int rc = sqlite3_bind_null(stmt_.get(), index); rc != SQLITE_OK) fail(rc);
}

bool Statement::step() {
  int rc = sqlite3_step(stmt_.get());
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  fail(rc);
}

void Statement::reset() {
  // reset() repeats the error of a failed step(), which step() has already thrown.
  sqlite3_reset(stmt_.get());
  sqlite3_clear_bindings(stmt_.get());
}

bool Statement::is_null(int column) const {
  return sqlite3_column_type(stmt_.get(), column) == SQLITE_NULL;
}

std::int64_t Statement::column_int64(int column) const {
  return sqlite3_column_int64(stmt_.get(), column);
}

double Statement::column_double(int column) const {
  return sqlite3_column_double(stmt_.get(), column);
}

std::string Statement::column_text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_.get(), column);
  int size = sqlite3_column_bytes(stmt_.get(), column);  // after the text call, as the API requires
  return text ? std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(size))
              : std::string();
}

std::span<const std::byte> Statement::column_blob(int column) const {
  const void* data = sqlite3_column_blob(stmt_.get(), column);
  int size = sqlite3_column_bytes(stmt_.get(), column);
  if (!data) return {};
  return {static_cast<const std::byte*>(data), static_cast<std::size_t>(size)};
}

std::vector<double> Statement::column_doubles(int column) const {
  std::span<const std::byte> bytes = column_blob(column);
  if (bytes.size() % 8 != 0) {
    throw Error(SQLITE_MISMATCH, "BLOB of " + std::to_string(bytes.size()) +
                                     " bytes is not an array of doubles (SQL: " +
                                     sqlite3_sql(stmt_.get()) + ")");
  }
  std::vector<double> values(bytes.size() / 8);
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::uint64_t bits = 0;
    for (std::size_t b = 0; b < 8; ++b) {
      bits |= static_cast<std::uint64_t>(bytes[i * 8 + b]) << (8 * b);
    }
    values[i] = std::bit_cast<double>(bits);
  }
  return values;
}

std::optional<std::int64_t> Statement::column_optional_int64(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_int64(column);
}

std::optional<std::string> Statement::column_optional_text(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_text(column);
}

// ---- Connection --------------------------------------------------------------------------

void Connection::Close::operator()(sqlite3* db) const noexcept {
  // close_v2 defers the close until any statement still alive is finalized.
  sqlite3_close_v2(db);
}

Connection::Connection(const std::string& path) {
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  db_.reset(raw);  // SQLite allocates a handle even when opening fails; it must still be closed
  if (rc != SQLITE_OK) {
    std::string reason = raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc);
    throw Error(rc, "cannot open SQLite database '" + path + "': " + reason);
  }
  sqlite3_busy_timeout(raw, kBusyTimeoutMs);
  exec("PRAGMA foreign_keys = ON");
}

void Connection::exec(const std::string& sql) {
  if (int rc = sqlite3_exec(db_.get(), sql.c_str(), nullptr, nullptr, nullptr); rc != SQLITE_OK) {
    throw Error(rc, with_sql(db_.get(), sql));
  }
}

Statement Connection::prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  int rc = sqlite3_prepare_v2(db_.get(), sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) throw Error(rc, with_sql(db_.get(), sql));
  return Statement(stmt);
}

std::int64_t Connection::changes() const { return sqlite3_changes64(db_.get()); }

std::int64_t Connection::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_.get()); }

bool Connection::read_only() const { return sqlite3_db_readonly(db_.get(), "main") == 1; }

// ---- Transaction -------------------------------------------------------------------------

Transaction::Transaction(Connection& connection) : connection_(connection) {
  connection_.exec("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  if (committed_) return;
  try {
    connection_.exec("ROLLBACK");
  } catch (...) {
    // SQLite may already have rolled back after the error that brought us here.
  }
}

void Transaction::commit() {
  connection_.exec("COMMIT");
  committed_ = true;
}

}  // namespace grainflow::store
