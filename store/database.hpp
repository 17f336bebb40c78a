// The driver interface under JobStore, after River's riverdriver: the store's
// logic and its SQL are written once against it, and each backend (SQLite,
// PostgreSQL) supplies connections, transactions, the schema version and
// wake-ups. Values cross it as a small variant, so a backend's own types stay
// in its own file.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace grainflow::store {

// A failed database call. The message holds the backend's explanation and the SQL (or file or
// URI) involved. code(): the SQLite primary result code, e.g. SQLITE_BUSY; for PostgreSQL the
// nearest one (SQLITE_CONSTRAINT for a unique violation, SQLITE_CANTOPEN when the server cannot
// be reached, SQLITE_ERROR otherwise).
class Error : public std::runtime_error {
 public:
  Error(int code, const std::string& message);
  int code() const noexcept { return code_; }  // SQLite primary result code, e.g. SQLITE_BUSY (PostgreSQL's are mapped)
  // A failure of the moment rather than a defect: the database busy or
  // locked, out of space or over a file-size limit (an I/O error, which is
  // how SQLite reports EFBIG), read-only, or not there to open or reach. A
  // request that met one may succeed when retried.
  bool transient() const noexcept;

 private:
  int code_;
};

using Bytes = std::vector<std::byte>;
using Value = std::variant<std::nullptr_t, std::int64_t, double, std::string, Bytes>;

// Each double as little-endian IEEE-754 binary64, 8 bytes, on every host.
Bytes encode_doubles(std::span<const double> values);
std::vector<double> decode_doubles(std::span<const std::byte> bytes);  // throws Error unless size % 8 == 0

// One row of a result, with the accessors of a prepared statement's columns (index from 0).
class Row {
 public:
  explicit Row(std::vector<Value> cells) : cells_(std::move(cells)) {}
  bool is_null(int column) const;
  std::int64_t column_int64(int column) const;
  double column_double(int column) const;
  std::string column_text(int column) const;
  std::span<const std::byte> column_blob(int column) const;
  std::vector<double> column_doubles(int column) const;
  std::optional<std::int64_t> column_optional_int64(int column) const;
  std::optional<std::string> column_optional_text(int column) const;

 private:
  const Value& at(int column) const;
  std::vector<Value> cells_;
};

struct Result {
  std::vector<Row> rows;
  std::int64_t changes = 0;  // rows inserted, updated or deleted
};

// What a statement's parameters may be, converted to a Value.
inline Value to_value(std::int64_t v) { return v; }
inline Value to_value(int v) { return std::int64_t{v}; }
inline Value to_value(double v) { return v; }
inline Value to_value(std::string_view v) { return std::string(v); }
inline Value to_value(const std::string& v) { return v; }
inline Value to_value(const char* v) { return std::string(v); }
inline Value to_value(std::span<const std::byte> v) { return Bytes(v.begin(), v.end()); }
inline Value to_value(std::span<const double> v) { return encode_doubles(v); }
inline Value to_value(std::nullopt_t) { return nullptr; }
template <class T>
Value to_value(const std::optional<T>& v) {
  return v ? to_value(*v) : Value(nullptr);
}

// One connection, inside a transaction (Database::transaction) or not (Database::read).
// SQL uses ?1, ?2, ... for parameters; a backend rewrites them as it needs.
class Session {
 public:
  virtual ~Session() = default;
  virtual Result execute(std::string_view sql, std::vector<Value> params) = 0;

  template <class... Params>
  Result run(std::string_view sql, const Params&... params) {
    return execute(sql, {to_value(params)...});
  }
};

enum class Dialect { sqlite, postgres };

class Database {
 public:
  virtual ~Database() = default;
  virtual Dialect dialect() const = 0;
  // Runs fn in one write transaction, committed when fn returns and rolled back when it throws.
  // Transactions of one Database on SQLite run one at a time; on PostgreSQL concurrently.
  virtual void transaction(const std::function<void(Session&)>& fn) = 0;
  // As transaction, but waiting at most about `lock_wait` for a lock held by another process:
  // an idle claimer that holds the writer while it waits would make a submission behind it wait
  // twice the busy timeout (issue 12). Where transactions do not queue behind one writer, the
  // same as transaction.
  virtual void brief_transaction(const std::function<void(Session&)>& fn, std::chrono::milliseconds lock_wait) {
    (void)lock_wait;
    transaction(fn);
  }
  // Runs fn on a connection of its own, outside any write transaction.
  virtual void read(const std::function<void(Session&)>& fn) = 0;
  // Applies steps[version..] in one transaction that also records the new version, after
  // checking that the stored version is not newer than steps.size(). Safe when several
  // processes start at once.
  virtual void migrate(std::span<const std::string_view> steps) = 0;
  // Inside a transaction: tell sleeping workers of every process that a job was queued (when
  // the transaction commits). A no-op where the backend has no such channel.
  virtual void notify_queued(Session&) {}
  // Waits up to `timeout` for such a notice; false on timeout or where there is no channel.
  virtual bool wait_for_queued(std::chrono::milliseconds timeout) = 0;
  // How often an idle worker looks for work unprompted: the fallback when a notice is missed.
  virtual std::chrono::milliseconds idle_poll() const = 0;
};

// `db` is a PostgreSQL connection URI (postgresql://... or postgres://...) or else a SQLite file.
std::unique_ptr<Database> open_database(const std::string& db);
bool is_postgres_uri(std::string_view db);

}  // namespace grainflow::store
