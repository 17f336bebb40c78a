#include "store/postgres.hpp"

#include <libpq-fe.h>
#include <poll.h>
#include <sqlite3.h>  // the result codes store::Error carries

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <thread>

namespace grainflow::store {

namespace {

constexpr const char* kChannel = "grainflow_jobs";
// Any number that no other program's advisory lock on the same database is likely to use.
constexpr std::int64_t kMigrationLock = 0x6772'6169'6e66;  // "grainf"

// PostgreSQL type OIDs (catalog/pg_type_d.h, stable across versions).
constexpr Oid kBool = 16, kBytea = 17, kInt8 = 20, kInt2 = 21, kInt4 = 23, kText = 25, kFloat4 = 700, kFloat8 = 701,
              kNumeric = 1700;

struct ClearResult {
  void operator()(PGresult* r) const noexcept { PQclear(r); }
};
using ResultPtr = std::unique_ptr<PGresult, ClearResult>;

// The password of a URI stays out of messages.
std::string redact(const std::string& uri) {
  const auto scheme = uri.find("://");
  if (scheme == std::string::npos) return uri;
  const auto at = uri.find('@', scheme + 3), colon = uri.find(':', scheme + 3);
  if (at == std::string::npos || colon == std::string::npos || colon > at) return uri;
  return uri.substr(0, colon + 1) + "***" + uri.substr(at);
}

std::string trimmed(const char* message) {
  std::string s = message ? message : "";
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

int code_of(const PGresult* r, const PGconn* c) {
  if (PQstatus(c) != CONNECTION_OK) return SQLITE_CANTOPEN;
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  if (!state) return SQLITE_ERROR;
  const std::string_view s(state);
  if (s.starts_with("23")) return SQLITE_CONSTRAINT;                        // integrity constraint violation
  if (s.starts_with("08") || s.starts_with("57P")) return SQLITE_CANTOPEN;  // connection, shutdown
  return SQLITE_ERROR;
}

// ?1, ?2 ... as $1, $2 ... outside quoted literals.
std::string dollar_parameters(std::string_view sql) {
  std::string out;
  out.reserve(sql.size());
  bool quoted = false;
  for (char c : sql) {
    if (c == '\'') quoted = !quoted;
    out += (c == '?' && !quoted) ? '$' : c;
  }
  return out;
}

std::string text_of(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "Infinity" : "-Infinity";
  char buf[32];
  return std::string(buf, std::to_chars(buf, buf + sizeof buf, v).ptr);  // shortest exact
}

Value cell(const PGresult* r, int row, int column) {
  if (PQgetisnull(r, row, column)) return nullptr;
  const char* text = PQgetvalue(r, row, column);
  const int length = PQgetlength(r, row, column);
  switch (PQftype(r, column)) {
    case kInt8:
    case kInt4:
    case kInt2: {
      std::int64_t v = 0;
      std::from_chars(text, text + length, v);
      return v;
    }
    case kBool: return std::int64_t{text[0] == 't'};
    case kFloat8:
    case kFloat4:
    case kNumeric: return std::strtod(text, nullptr);  // PostgreSQL prints shortest-exact digits
    case kBytea: {
      std::size_t size = 0;
      unsigned char* raw = PQunescapeBytea(reinterpret_cast<const unsigned char*>(text), &size);
      if (!raw) throw Error(SQLITE_NOMEM, "cannot decode a bytea value");
      Bytes bytes(reinterpret_cast<const std::byte*>(raw), reinterpret_cast<const std::byte*>(raw) + size);
      PQfreemem(raw);
      return bytes;
    }
    default: return std::string(text, static_cast<std::size_t>(length));
  }
}

class PgSession final : public Session {
 public:
  explicit PgSession(PgConnection& c) : c_(c) {}
  Result execute(std::string_view sql, std::vector<Value> params) override { return c_.execute(sql, params); }

 private:
  PgConnection& c_;
};

}  // namespace

// ---- PgConnection ------------------------------------------------------------------------

void PgConnection::Finish::operator()(pg_conn* c) const noexcept { PQfinish(c); }

PgConnection::PgConnection(const std::string& uri) {
  // connect_timeout first: a value in the URI overrides it. A session idle
  // inside a transaction for 10 s is ended by the server: its process has
  // stalled there (a stopped or swapped-out worker), and the row locks it
  // holds would otherwise keep every other node's rescue of expired leases
  // waiting for as long as it sleeps (tests/multi_node.py's SIGSTOP, when it
  // fell inside a progress write). Its own transactions take milliseconds.
  const char* keywords[] = {"connect_timeout", "application_name", "options", "dbname", nullptr};
  const char* values[] = {"5", "grainflow", "-c idle_in_transaction_session_timeout=10000", uri.c_str(), nullptr};
  conn_.reset(PQconnectdbParams(keywords, values, 1));
  if (!conn_ || PQstatus(conn_.get()) != CONNECTION_OK) {
    throw Error(SQLITE_CANTOPEN, "cannot connect to PostgreSQL at '" + redact(uri) +
                                     "': " + trimmed(conn_ ? PQerrorMessage(conn_.get()) : "out of memory"));
  }
  // The store's messages are its own; the server's notices (NOTICE: relation exists...) are not.
  PQsetNoticeProcessor(
      conn_.get(), [](void*, const char*) {}, nullptr);
}

bool PgConnection::healthy() const { return PQstatus(conn_.get()) == CONNECTION_OK; }

void PgConnection::exec_simple(const std::string& sql) {
  ResultPtr r(PQexec(conn_.get(), sql.c_str()));
  const ExecStatusType status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    throw Error(code_of(r.get(), conn_.get()), trimmed(PQerrorMessage(conn_.get())) + " (SQL: " + sql + ")");
  }
}

Result PgConnection::execute(std::string_view sql, const std::vector<Value>& params) {
  std::vector<Oid> types;
  std::vector<std::string> texts(params.size());
  std::vector<const char*> values(params.size());
  std::vector<int> lengths(params.size()), formats(params.size());
  std::string key;
  for (std::size_t i = 0; i < params.size(); ++i) {
    std::visit(
        [&](const auto& v) {
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::nullptr_t>) {
            types.push_back(0);  // the server infers it
            values[i] = nullptr;
          } else if constexpr (std::is_same_v<T, std::int64_t>) {
            types.push_back(kInt8);
            texts[i] = std::to_string(v);
          } else if constexpr (std::is_same_v<T, double>) {
            types.push_back(kFloat8);
            texts[i] = text_of(v);
          } else if constexpr (std::is_same_v<T, std::string>) {
            types.push_back(kText);
            texts[i] = v;
          } else {
            types.push_back(kBytea);
            static const char empty = 0;
            values[i] = v.empty() ? &empty : reinterpret_cast<const char*>(v.data());
            lengths[i] = static_cast<int>(v.size());
            formats[i] = 1;  // binary: the bytes as they are
          }
          if constexpr (!std::is_same_v<T, std::nullptr_t> && !std::is_same_v<T, Bytes>) values[i] = texts[i].c_str();
        },
        params[i]);
    key += std::to_string(types.back()) + ",";
  }
  key.append(";").append(sql);
  std::string name = "s";
  name += std::to_string(prepared_.size());
  auto [it, added] = prepared_.try_emplace(key, std::move(name));
  const std::string pg_sql = dollar_parameters(sql);
  if (added) {
    ResultPtr r(
        PQprepare(conn_.get(), it->second.c_str(), pg_sql.c_str(), static_cast<int>(types.size()), types.data()));
    if (!r || PQresultStatus(r.get()) != PGRES_COMMAND_OK) {
      const int code = code_of(r.get(), conn_.get());
      prepared_.erase(it);
      throw Error(code, trimmed(PQerrorMessage(conn_.get())) + " (SQL: " + pg_sql + ")");
    }
  }
  ResultPtr r(PQexecPrepared(conn_.get(), it->second.c_str(), static_cast<int>(params.size()), values.data(),
                             lengths.data(), formats.data(), 0));
  const ExecStatusType status = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (status != PGRES_COMMAND_OK && status != PGRES_TUPLES_OK) {
    throw Error(code_of(r.get(), conn_.get()), trimmed(PQerrorMessage(conn_.get())) + " (SQL: " + pg_sql + ")");
  }
  Result result;
  const int rows = PQntuples(r.get()), columns = PQnfields(r.get());
  for (int row = 0; row < rows; ++row) {
    std::vector<Value> cells;
    cells.reserve(static_cast<std::size_t>(columns));
    for (int c = 0; c < columns; ++c) cells.push_back(cell(r.get(), row, c));
    result.rows.emplace_back(std::move(cells));
  }
  const char* changed = PQcmdTuples(r.get());
  if (changed && *changed) result.changes = std::strtoll(changed, nullptr, 10);
  return result;
}

// ---- PgDatabase --------------------------------------------------------------------------

PgDatabase::PgDatabase(std::string uri) : uri_(std::move(uri)) { give_back(take()); }

PgDatabase::~PgDatabase() = default;

std::unique_ptr<PgConnection> PgDatabase::take() {
  {
    std::lock_guard lock(pool_mutex_);
    if (!idle_.empty()) {
      std::unique_ptr<PgConnection> c = std::move(idle_.back());
      idle_.pop_back();
      return c;
    }
  }
  return std::make_unique<PgConnection>(uri_);
}

void PgDatabase::give_back(std::unique_ptr<PgConnection> c) {
  if (!c->healthy()) return;  // dropped: the next take() connects afresh
  std::lock_guard lock(pool_mutex_);
  idle_.push_back(std::move(c));
}

template <class Fn>
void PgDatabase::with_connection(Fn&& fn) {
  // An idle connection of the pool may have outlived its server (a restart); its first
  // statement then fails on a dead socket. fn says, by its exception and the connection's health,
  // whether nothing was done yet: then one more try on a fresh connection.
  for (bool first = true;; first = false) {
    std::unique_ptr<PgConnection> c = take();
    try {
      fn(*c);
      give_back(std::move(c));
      return;
    } catch (const Stale&) {
      if (!first) throw Error(SQLITE_CANTOPEN, "the PostgreSQL server closed the connection");
    } catch (...) {
      give_back(std::move(c));
      throw;
    }
  }
}

void PgDatabase::transaction(const std::function<void(Session&)>& fn) {
  with_connection([&](PgConnection& c) {
    try {
      c.execute("BEGIN", {});
    } catch (const Error&) {
      if (!c.healthy()) throw Stale{};
      throw;
    }
    try {
      PgSession session(c);
      fn(session);
      c.execute("COMMIT", {});
    } catch (...) {
      if (c.healthy()) {
        try {
          c.execute("ROLLBACK", {});
        } catch (const Error&) {
        }
      }
      throw;
    }
  });
}

void PgDatabase::read(const std::function<void(Session&)>& fn) {
  with_connection([&](PgConnection& c) {
    PgSession session(c);
    try {
      fn(session);
    } catch (const Error&) {
      if (!c.healthy()) throw Stale{};  // a read may run again
      throw;
    }
  });
}

void PgDatabase::migrate(std::span<const std::string_view> steps) {
  try {
    with_connection([&](PgConnection& c) {
      c.exec_simple("BEGIN");
      try {
        // Nodes that start together take turns; the second finds the schema done.
        c.execute("SELECT pg_advisory_xact_lock(?1)", {kMigrationLock});
        c.exec_simple("CREATE TABLE IF NOT EXISTS grainflow_schema (version bigint NOT NULL)");
        const Result r = c.execute("SELECT version FROM grainflow_schema", {});
        const std::int64_t version = r.rows.empty() ? 0 : r.rows[0].column_int64(0);
        const auto latest = static_cast<std::int64_t>(steps.size());
        if (version > latest) {
          throw Error(SQLITE_ERROR, "its schema version " + std::to_string(version) +
                                        " is newer than this program supports (" + std::to_string(latest) +
                                        "); use a newer grainflow");
        }
        // A step holds several statements, which only the simple query protocol runs.
        for (std::int64_t v = version; v < latest; ++v) c.exec_simple(std::string(steps[static_cast<std::size_t>(v)]));
        if (r.rows.empty()) c.execute("INSERT INTO grainflow_schema (version) VALUES (?1)", {latest});
        else c.execute("UPDATE grainflow_schema SET version = ?1", {latest});
        c.exec_simple("COMMIT");
      } catch (...) {
        if (c.healthy()) {
          try {
            c.exec_simple("ROLLBACK");
          } catch (const Error&) {
          }
        }
        throw;
      }
    });
  } catch (const Error& e) {
    throw Error(e.code(), "cannot open job store '" + redact(uri_) + "': " + e.what());
  }
}

void PgDatabase::notify_queued(Session& s) { s.run("SELECT pg_notify(?1, '')", std::string(kChannel)); }

bool PgDatabase::wait_for_queued(std::chrono::milliseconds timeout) {
  std::lock_guard lock(listener_mutex_);
  try {
    if (!listener_ || !listener_->healthy()) {
      listener_.reset();
      listener_ = std::make_unique<PgConnection>(uri_);
      listener_->exec_simple(std::string("LISTEN ") + kChannel);
    }
  } catch (const Error&) {
    listener_.reset();  // the server is away: wait, and try again next time
    std::this_thread::sleep_for(timeout);
    return false;
  }
  PGconn* c = listener_->raw();
  pollfd fd{PQsocket(c), POLLIN, 0};
  if (poll(&fd, 1, static_cast<int>(timeout.count())) <= 0) return false;
  if (!PQconsumeInput(c)) return false;  // broken: reconnected on the next call
  bool woken = false;
  while (PGnotify* n = PQnotifies(c)) {
    woken = true;
    PQfreemem(n);
  }
  return woken;
}

}  // namespace grainflow::store
