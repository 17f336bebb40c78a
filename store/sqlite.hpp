// Thin RAII wrappers over the SQLite C API, and the SQLite driver of the job store.
// Every failure throws store::Error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>

#include <sys/types.h>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "store/database.hpp"

#include <mutex>

struct sqlite3;
struct sqlite3_stmt;

namespace grainflow::store {

// A prepared statement, created by Connection::prepare. Parameter indexes start at 1 and
// column indexes at 0, as in the C API.
class Statement {
 public:
  void bind(int index, std::int64_t value);
  void bind(int index, double value);
  void bind(int index, std::string_view text);
  void bind(int index, std::span<const std::byte> bytes);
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
  std::vector<Value> row() const;  // every column of the current row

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

  std::int64_t changes() const;  // rows changed by the last INSERT/UPDATE/DELETE
  std::int64_t last_insert_rowid() const;
  bool read_only() const;         // the file could only be opened for reading
  void set_busy_timeout(int ms);  // how long a statement waits for a lock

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

// The SQLite driver: one writer connection behind a mutex, each transaction BEGIN IMMEDIATE;
// reads on a pool of connections that grows to the number of threads reading at once, so in
// WAL mode they never wait for the writer. Other processes on the same file take turns through
// SQLite's file locks (under the busy timeout).
class SqliteDatabase final : public Database {
 public:
  // Opens or creates the file and switches it to WAL. Throws Error naming the path when it is not
  // a database, is read-only or is locked.
  explicit SqliteDatabase(const std::string& path);
  Dialect dialect() const override { return Dialect::sqlite; }
  void transaction(const std::function<void(Session&)>& fn) override;
  void brief_transaction(const std::function<void(Session&)>& fn, std::chrono::milliseconds lock_wait) override;
  void read(const std::function<void(Session&)>& fn) override;
  void migrate(std::span<const std::string_view> steps) override;
  bool wait_for_queued(std::chrono::milliseconds timeout) override;
  std::chrono::milliseconds idle_poll() const override { return std::chrono::seconds(1); }

 private:
  std::string path_;
  std::mutex write_mutex_;
  Connection writer_;
  std::mutex readers_mutex_;
  std::vector<std::unique_ptr<Connection>> idle_readers_;
  // The file's (device, inode) when opened: every transaction and read checks that the path
  // still names it (issue 12: a deleted database must not acknowledge jobs).
  std::optional<std::pair<dev_t, ino_t>> identity_;
  void check_file() const;
};

}  // namespace grainflow::store
