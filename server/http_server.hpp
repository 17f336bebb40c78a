#pragma once
// The HTTP face of the service: cpp-httplib routes onto api::JobService,
// problem+json for every error, one log line and one metrics sample per
// request.

#include "api/jobs.hpp"
#include "api/sweeps.hpp"
#include "server/metrics.hpp"
#include "server/routes.hpp"

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace httplib {
class Server;
}

namespace grainflow::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                        // 0: any free port
  std::size_t max_body_bytes = 64 * 1024;
  int connection_threads = 8;             // connections served at once
  int max_waiting_connections = 64;       // accepted, waiting for a thread; beyond, the listen backlog
  int read_timeout_seconds = 5;
  int write_timeout_seconds = 5;
  int keep_alive_timeout_seconds = 2;     // also how long stop() may wait for idle connections
  int keep_alive_max_requests = 1000;
  std::optional<std::string> token;       // bearer token every route but /healthz requires
  bool log_requests = true;
};

class HttpServer {
 public:
  HttpServer(api::JobService&, api::SweepService&, store::JobStore&, Metrics&, ServerOptions);
  ~HttpServer();

  // Binds the socket and returns the port; throws std::runtime_error with
  // the address when it cannot.
  int bind();
  // Serves until stop(); returns false if it could not.
  bool listen();
  void stop();
  bool is_running() const;

  static const std::vector<Route>& routes();

 private:
  void install_routes();

  api::JobService& jobs_;
  api::SweepService& sweeps_;
  store::JobStore& store_;
  Metrics& metrics_;
  ServerOptions options_;
  std::unique_ptr<httplib::Server> http_;
  api::Downloads downloads_{store_, jobs_};
  Services services_{jobs_, sweeps_, downloads_, store_, metrics_};
};

// Compiled in from openapi.yaml and web/.
extern const char* const openapi_yaml;
extern const char* const web_index_html;
extern const char* const web_app_js;
extern const char* const web_style_css;

}  // namespace grainflow::server
