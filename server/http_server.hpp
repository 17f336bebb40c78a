#pragma once
// The HTTP face of the service: cpp-httplib routes onto api::JobService,
// problem+json for every error, one log line and one metrics sample per
// request.

#include "api/jobs.hpp"
#include "api/onsets.hpp"
#include "api/sweeps.hpp"
#include "server/metrics.hpp"
#include "server/routes.hpp"

#include <chrono>
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace grainflow::server {

class Processor;
class RequestGuard;

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port
  std::size_t max_body_bytes = 64 * 1024;
  // Connections are read by one thread (server/request_guard.hpp); a
  // connection thread serves a request only once it has arrived in full.
  int connection_threads = 8;  // requests served at once
  int max_connections = 4096;  // open at once; beyond, new ones wait in the listen backlog
  int listen_backlog = 1024;
  int request_timeout_seconds = 10;          // a request's line, headers and body, in total; then 408
  int max_header_count = 100;                // beyond: 431
  std::size_t max_header_bytes = 32 * 1024;  // request line and headers; beyond: 431
  int write_timeout_seconds = 5;
  int keep_alive_timeout_seconds = 2;  // also how long stop() may wait for idle connections
  int keep_alive_max_requests = 1000;
  std::optional<std::string> token;  // bearer token every route but /healthz requires
  bool log_requests = true;
};

class HttpServer {
 public:
  HttpServer(api::JobService&, api::SweepService&, api::OnsetService&, store::JobStore&, Metrics&, ServerOptions);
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
  // One log line and one metrics sample per request, refused ones included.
  void observe(const std::string& method, const std::string& path, int status,
               std::chrono::steady_clock::time_point started);

  api::JobService& jobs_;
  api::SweepService& sweeps_;
  api::OnsetService& onsets_;
  store::JobStore& store_;
  Metrics& metrics_;
  ServerOptions options_;
  std::unique_ptr<Processor> http_;  // httplib's request processing, fed by guard_
  std::unique_ptr<RequestGuard> guard_;
  api::Downloads downloads_{store_, jobs_};
  Services services_{jobs_, sweeps_, onsets_, downloads_, store_, metrics_};
};

// Compiled in from openapi.yaml and web/.
extern const char* const openapi_yaml;

// A file of web/, served at path: "/" for index.html, else "/" and its path
// under web/ ("/views/job.js"), with the media type of its suffix.
struct WebFile {
  std::string_view path;
  std::string_view content_type;
  std::string_view body;
};
// Every file under web/, by path.
const std::vector<WebFile>& web_files();

}  // namespace grainflow::server
