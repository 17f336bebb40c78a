#include "store/sqlite.hpp"

#include <sqlite3.h>

#include <sys/stat.h>

#include <filesystem>
#include <thread>

namespace grainflow::store {

namespace {

constexpr int kBusyTimeoutMs = busy_timeout_ms;

std::string with_sql(sqlite3* db, std::string_view sql) {
  return std::string(sqlite3_errmsg(db)) + " (SQL: " + std::string(sql) + ")";
}

}  // namespace

void Connection::set_busy_timeout(int ms) { sqlite3_busy_timeout(db_.get(), ms); }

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
  int rc = bytes.empty() ? sqlite3_bind_zeroblob(stmt_.get(), index, 0)
                         : sqlite3_bind_blob64(stmt_.get(), index, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) fail(rc);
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

bool Statement::is_null(int column) const { return sqlite3_column_type(stmt_.get(), column) == SQLITE_NULL; }

std::int64_t Statement::column_int64(int column) const { return sqlite3_column_int64(stmt_.get(), column); }

double Statement::column_double(int column) const { return sqlite3_column_double(stmt_.get(), column); }

std::string Statement::column_text(int column) const {
  const unsigned char* text = sqlite3_column_text(stmt_.get(), column);
  int size = sqlite3_column_bytes(stmt_.get(), column);  // after the text call, as the API requires
  return text ? std::string(reinterpret_cast<const char*>(text), static_cast<std::size_t>(size)) : std::string();
}

std::span<const std::byte> Statement::column_blob(int column) const {
  const void* data = sqlite3_column_blob(stmt_.get(), column);
  int size = sqlite3_column_bytes(stmt_.get(), column);
  if (!data) return {};
  return {static_cast<const std::byte*>(data), static_cast<std::size_t>(size)};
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

Transaction::Transaction(Connection& connection) : connection_(connection) { connection_.exec("BEGIN IMMEDIATE"); }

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

// ---- SqliteDatabase ----------------------------------------------------------------------

namespace {

class SqliteSession final : public Session {
 public:
  explicit SqliteSession(Connection& db) : db_(db) {}
  Result execute(std::string_view sql, std::vector<Value> params) override {
    Statement st = db_.prepare(sql);
    for (std::size_t i = 0; i < params.size(); ++i) {
      const int index = static_cast<int>(i) + 1;
      std::visit(
          [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, std::nullptr_t>) st.bind(index, std::nullopt);
            else if constexpr (std::is_same_v<T, Bytes>) st.bind(index, std::span<const std::byte>(v));
            else if constexpr (std::is_same_v<T, std::string>) st.bind(index, std::string_view(v));
            else st.bind(index, v);
          },
          params[i]);
    }
    Result result;
    while (st.step()) result.rows.emplace_back(st.row());
    result.changes = db_.changes();
    return result;
  }

 private:
  Connection& db_;
};

Connection open_writer(const std::string& path) {
  Connection db(path);
  try {
    if (db.read_only()) throw Error(SQLITE_READONLY, "the file is read-only");
    // WAL lets readers run while the writer writes; the mode is stored in the file.
    Statement st = db.prepare("PRAGMA journal_mode = WAL");
    st.step();
    std::string mode = st.column_text(0);
    if (mode != "wal") throw Error(SQLITE_ERROR, "cannot switch it to WAL journal mode (it stays '" + mode + "')");
  } catch (const Error& e) {
    throw Error(e.code(), "cannot open job store '" + path + "': " + e.what());
  }
  return db;
}

}  // namespace

std::vector<Value> Statement::row() const {
  const int n = sqlite3_column_count(stmt_.get());
  std::vector<Value> cells;
  cells.reserve(static_cast<std::size_t>(n));
  for (int c = 0; c < n; ++c) {
    switch (sqlite3_column_type(stmt_.get(), c)) {
      case SQLITE_INTEGER: cells.emplace_back(column_int64(c)); break;
      case SQLITE_FLOAT: cells.emplace_back(column_double(c)); break;
      case SQLITE_TEXT: cells.emplace_back(column_text(c)); break;
      case SQLITE_BLOB: {
        const std::span<const std::byte> blob = column_blob(c);
        cells.emplace_back(Bytes(blob.begin(), blob.end()));
        break;
      }
      default: cells.emplace_back(nullptr);
    }
  }
  return cells;
}

namespace {

std::optional<std::pair<dev_t, ino_t>> identity_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return std::nullopt;
  return std::pair{st.st_dev, st.st_ino};
}

}  // namespace

SqliteDatabase::SqliteDatabase(const std::string& path)
    : path_(std::filesystem::absolute(path).string()), writer_(open_writer(path_)), identity_(identity_of(path_)) {}

void SqliteDatabase::check_file() const {
  // An open connection reads and writes an unlinked file without complaint,
  // and a restart would find none of it: refuse rather than acknowledge.
  if (identity_of(path_) != identity_)
    throw Error(SQLITE_CANTOPEN, "the database file " + path_ + " was removed or replaced while the service ran");
}

void SqliteDatabase::transaction(const std::function<void(Session&)>& fn) {
  check_file();
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  SqliteSession session(writer_);
  fn(session);
  tx.commit();
}

void SqliteDatabase::brief_transaction(const std::function<void(Session&)>& fn, std::chrono::milliseconds lock_wait) {
  check_file();
  std::lock_guard lock(write_mutex_);
  struct ShortWait {
    Connection& c;
    ShortWait(Connection& c, int ms) : c(c) { c.set_busy_timeout(ms); }
    ~ShortWait() { c.set_busy_timeout(kBusyTimeoutMs); }
  } short_wait(writer_, int(lock_wait.count()));
  Transaction tx(writer_);
  SqliteSession session(writer_);
  fn(session);
  tx.commit();
}

void SqliteDatabase::read(const std::function<void(Session&)>& fn) {
  check_file();
  std::unique_ptr<Connection> db;
  {
    std::lock_guard lock(readers_mutex_);
    if (!idle_readers_.empty()) {
      db = std::move(idle_readers_.back());
      idle_readers_.pop_back();
    }
  }
  if (!db) db = std::make_unique<Connection>(path_);
  // If fn throws, this connection is closed rather than returned; the pool refills on demand.
  SqliteSession session(*db);
  fn(session);
  std::lock_guard lock(readers_mutex_);
  idle_readers_.push_back(std::move(db));
}

void SqliteDatabase::migrate(std::span<const std::string_view> steps) {
  try {
    std::lock_guard lock(write_mutex_);
    Transaction tx(writer_);
    std::int64_t version = 0;
    {
      Statement st = writer_.prepare("PRAGMA user_version");
      st.step();
      version = st.column_int64(0);
    }
    const auto latest = static_cast<std::int64_t>(steps.size());
    if (version > latest) {
      throw Error(SQLITE_ERROR, "its schema version " + std::to_string(version) +
                                    " is newer than this program supports (" + std::to_string(latest) +
                                    "); use a newer grainflow");
    }
    for (std::int64_t v = version; v < latest; ++v) {
      writer_.exec(std::string(steps[static_cast<std::size_t>(v)]));
      // PRAGMA takes no parameters; the number comes from this code, not from input.
      writer_.exec("PRAGMA user_version = " + std::to_string(v + 1));
    }
    tx.commit();
  } catch (const Error& e) {
    throw Error(e.code(), "cannot open job store '" + path_ + "': " + e.what());
  }
}

bool SqliteDatabase::wait_for_queued(std::chrono::milliseconds timeout) {
  // No channel between processes: the in-process wake-up and the idle poll do the work.
  std::this_thread::sleep_for(timeout);
  return false;
}

}  // namespace grainflow::store
