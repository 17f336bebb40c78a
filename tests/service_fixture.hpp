#pragma once
// The real service on an ephemeral loopback port with a database in a fresh
// temporary directory, for tests that talk to it over HTTP.

#include "api/jobs.hpp"
#include "server/http_server.hpp"
#include "server/job_queue.hpp"
#include "server/metrics.hpp"
#include "store/job_store.hpp"
#include "temp_dir.hpp"

#include <doctest/doctest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>

namespace grainflow::test {

struct ServiceConfig {
  int workers = 2;
  api::Limits limits{};
  server::ServerOptions http{};
};

// One running service on `db`. Destroying it stops it the way SIGTERM does:
// the server first, then the workers, whose running jobs go back to the queue.
class Service {
 public:
  explicit Service(const std::string& db, ServiceConfig config = {})
      : store_(db),
        queue_(store_, metrics_, config.workers),
        jobs_(
            store_, config.limits, [this] { queue_.notify(); }, [this](const std::string& id) { queue_.cancel(id); }),
        sweeps_(
            store_, config.limits, {}, [this] { queue_.notify(); },
            [this](const std::string& id) { queue_.cancel(id); }),
        onsets_(
            store_, config.limits, {}, [this] { queue_.notify(); },
            [this](const std::string& id) { queue_.cancel(id); }),
        http_(jobs_, sweeps_, onsets_, store_, metrics_, with_test_defaults(config.http)) {
    port_ = http_.bind();
    queue_.start();
    listener_ = std::thread([this] { http_.listen(); });
    for (int i = 0; i < 500 && !http_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    if (!http_.is_running()) throw std::runtime_error("the test server did not start");
  }
  ~Service() {
    http_.stop();
    listener_.join();
    queue_.stop();
  }

  int port() const { return port_; }
  store::JobStore& store() { return store_; }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(10);
    return c;
  }

 private:
  static server::ServerOptions with_test_defaults(server::ServerOptions o) {
    o.host = "127.0.0.1";
    o.port = 0;
    o.log_requests = false;
    o.keep_alive_timeout_seconds = 1;
    return o;
  }

  store::JobStore store_;
  server::Metrics metrics_;
  server::JobQueue queue_;
  api::JobService jobs_;
  api::SweepService sweeps_;
  api::OnsetService onsets_;
  server::HttpServer http_;
  int port_ = 0;
  std::thread listener_;
};

inline nlohmann::json body_of(const httplib::Result& r) {
  if (!r) throw std::runtime_error("no response: " + httplib::to_string(r.error()));
  return nlohmann::json::parse(r->body);
}

// The fields a problem's errors name.
inline std::set<std::string> error_fields(const httplib::Result& r) {
  std::set<std::string> fields;
  const nlohmann::json problem = nlohmann::json::parse(r->body);
  for (const nlohmann::json& e : problem["errors"]) fields.insert(e["field"].get<std::string>());
  return fields;
}

inline httplib::Result post_json(httplib::Client& c, const std::string& path, const std::string& body,
                                 httplib::Headers headers = {}) {
  return c.Post(path.c_str(), headers, body, "application/json");
}

// Polls `path` (a job or a sweep) until its state is one of `states`; fails
// the test after `seconds`. Answers other than 200 (a database made to fail)
// are polled past.
inline nlohmann::json wait_for_state(httplib::Client& c, const std::string& path, const std::set<std::string>& states,
                                     double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  nlohmann::json body;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto r = c.Get(path.c_str());
    if (r && r->status == 200) {
      body = nlohmann::json::parse(r->body);
      if (states.count(body["state"].get<std::string>())) return body;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  FAIL(path << " still " << body.value("state", "unknown") << " after " << seconds << " s");
  return body;
}

inline nlohmann::json wait_for(httplib::Client& c, const std::string& job_id, const std::set<std::string>& states,
                               double seconds = 60) {
  return wait_for_state(c, "/v1/jobs/" + job_id, states, seconds);
}

inline nlohmann::json wait_sweep(httplib::Client& c, const std::string& sweep_id, const std::set<std::string>& states,
                                 double seconds = 90) {
  return wait_for_state(c, "/v1/sweeps/" + sweep_id, states, seconds);
}

}  // namespace grainflow::test
