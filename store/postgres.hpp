// The PostgreSQL driver of the job store: libpq's C API behind small RAII wrappers. Every
// statement with parameters is prepared once per connection (PQprepare) and then executed
// (PQexecPrepared); schema steps and LISTEN, which take none, go through PQexec.
#pragma once

#include "store/database.hpp"

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

struct pg_conn;
struct pg_result;

namespace grainflow::store {

// One server connection with its prepared statements. Throws Error when it cannot connect.
class PgConnection {
 public:
  explicit PgConnection(const std::string& uri);
  // Prepares sql (with ?N parameters) for these parameter types on first use, then executes it.
  Result execute(std::string_view sql, const std::vector<Value>& params);
  void exec_simple(const std::string& sql);  // no parameters, possibly several statements
  bool healthy() const;                      // still connected: may go back to the pool
  pg_conn* raw() const { return conn_.get(); }

 private:
  struct Finish {
    void operator()(pg_conn* c) const noexcept;
  };
  std::unique_ptr<pg_conn, Finish> conn_;
  std::map<std::string, std::string> prepared_;  // parameter types + SQL -> statement name
};

// Connections are pooled (one per thread using the store at once) and transactions run
// concurrently, READ COMMITTED, with row locks where the store asks for them. A connection that
// failed is dropped, so that the store comes back when the server does.
class PgDatabase final : public Database {
 public:
  explicit PgDatabase(std::string uri);  // connects once to check the URI
  ~PgDatabase() override;
  Dialect dialect() const override { return Dialect::postgres; }
  void transaction(const std::function<void(Session&)>& fn) override;
  void read(const std::function<void(Session&)>& fn) override;
  void migrate(std::span<const std::string_view> steps) override;
  void notify_queued(Session&) override;
  bool wait_for_queued(std::chrono::milliseconds timeout) override;
  // Notices wake idle workers; the poll only covers a notice lost with a dropped connection.
  std::chrono::milliseconds idle_poll() const override { return std::chrono::seconds(5); }

 private:
  std::unique_ptr<PgConnection> take();
  struct Stale {};  // thrown inside with_connection: the connection was dead before any effect
  void give_back(std::unique_ptr<PgConnection> c);
  template <class Fn>
  void with_connection(Fn&& fn);

  std::string uri_;
  std::mutex pool_mutex_;
  std::vector<std::unique_ptr<PgConnection>> idle_;
  std::mutex listener_mutex_;
  std::unique_ptr<PgConnection> listener_;  // LISTENs on the channel; opened on first wait
};

}  // namespace grainflow::store
