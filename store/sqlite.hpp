// Thin RAII wrappers over the SQLite C API. Every failure throws store::Error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace grainflow::store {

// A failed SQLite call. The message holds SQLite's explanation and the SQL (or file) involved.
class Error : public std::runtime_error {
 public:
  Error(int code, const std::string& message);
  int code() const noexcept { return code_; }  // SQLite primary result code, e.g. SQLITE_BUSY
  // A failure of the moment rather than a defect: the database busy or
  // locked, out of space or over a file-size limit (an I/O error, which is
  // how SQLite reports EFBIG), read-only, or not there to open. A request
  // that met one may succeed when retried.
  bool transient() const noexcept;

 private:
  int code_;
};

// A prepared statement, created by Connection::prepare. Parameter indexes start at 1 and
// column indexes at 0, as in the C API.
class Statement {
 public:
  void bind(int index, std::int64_t value);
  void bind(int index, double value);
  void bind(int index, std::string_view text);
  void bind(int index, std::span<const std::byte> bytes);
  // Stored as a BLOB of little-endian IEEE-754 doubles, 8 bytes each, on every host.
  void bind(int index, std::span<const double> values);
  void bind(int index, std::nullopt_t);
  template <class T>
  void bind(int index, const std::optional<T>& value) {
    if (value) {
      bind(index, *value);
    } else {
      bind(index, std::nullopt);
    }
  }

  // True when a row is available; false when the statement has finished.
  bool step();
  // Makes the statement ready to run again and clears its bindings.
  void reset();

  bool is_null(int column) const;
  std::int64_t column_int64(int column) const;
  double column_double(int column) const;
  std::string column_text(int column) const;
  // Valid until the next step(), reset() or destruction.
  std::span<const std::byte> column_blob(int column) const;
  // Decodes a BLOB written by bind(int, std::span<const double>).
  std::vector<double> column_doubles(int column) const;
  std::optional<std::int64_t> column_optional_int64(int column) const;
  std::optional<std::string> column_optional_text(int column) const;

 private:
  friend class Connection;
  struct Finalize {
    void operator()(sqlite3_stmt* stmt) const noexcept;
  };
  explicit Statement(sqlite3_stmt* stmt) : stmt_(stmt) {}
  [[noreturn]] void fail(int code) const;

  std::unique_ptr<sqlite3_stmt, Finalize> stmt_;
};

inline constexpr int busy_timeout_ms = 5000;

// One database connection, opened read-write (created if missing) with a 5 s busy timeout and
// foreign keys enforced. Uses SQLite's default serialized threading mode, but keep each
// connection's transactions on one thread at a time.
class Connection {
 public:
  explicit Connection(const std::string& path);

  // Runs one or more statements that take no parameters.
  void exec(const std::string& sql);
  Statement prepare(std::string_view sql);

  std::int64_t changes() const;            // rows changed by the last INSERT/UPDATE/DELETE
  std::int64_t last_insert_rowid() const;
  bool read_only() const;                  // the file could only be opened for reading
  void set_busy_timeout(int ms);           // how long a statement waits for a lock

 private:
  struct Close {
    void operator()(sqlite3* db) const noexcept;
  };
  std::unique_ptr<sqlite3, Close> db_;
};

// BEGIN IMMEDIATE on construction, so the write lock is taken up front and waits under the busy
// timeout instead of failing later when a read would have to become a write. Rolls back in the
// destructor unless commit() succeeded.
class Transaction {
 public:
  explicit Transaction(Connection& connection);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;

  void commit();

 private:
  Connection& connection_;
  bool committed_ = false;
};

}  // namespace grainflow::store
