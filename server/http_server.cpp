#include "server/http_server.hpp"

#include "server/connection_pool.hpp"
#include "server/log.hpp"

#include <httplib.h>

#include <chrono>
#include <regex>
#include <stdexcept>

namespace grainflow::server {

using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

// Set by the route that served the request, read by the logger, which runs
// on the same connection thread right after.
thread_local std::string current_route;
thread_local Clock::time_point request_started;

void send_json(httplib::Response& res, int status, const json& body, const char* type = "application/json") {
  res.status = status;
  // A path or value that is not UTF-8 comes back with U+FFFD, not an exception.
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), type);
}

void send_problem(const httplib::Request& req, httplib::Response& res, const api::Problem& p) {
  send_json(res, p.status, api::problem_to_json(p, req.path), "application/problem+json");
  if (p.retry_after) res.set_header("Retry-After", std::to_string(*p.retry_after));
}

void send(const httplib::Request& req, httplib::Response& res, api::Reply reply) {
  for (const auto& [name, value] : reply.headers) res.set_header(name, value);
  if (reply.stream) {
    res.status = reply.status;
    // Runs after the handler, on the same connection thread; an exception
    // here would end the process, so it ends the response instead.
    res.set_chunked_content_provider(
        reply.content_type, [stream = std::move(reply.stream), path = req.path](std::size_t, httplib::DataSink& sink) {
          std::string piece;
          try {
            const bool more = stream(piece);
            if (!piece.empty() && !sink.write(piece.data(), piece.size())) return false;
            if (!more) sink.done();
            return true;
          } catch (const std::exception& e) {
            log("error while sending %s: %s", path.c_str(), e.what());
            return false;
          }
        });
    return;
  }
  if (!reply.content_type.empty()) {
    res.status = reply.status;
    res.set_content(reply.text, reply.content_type.c_str());
    return;
  }
  if (reply.status == 204) {
    res.status = 204;
    return;
  }
  if (reply.status >= 400) {
    reply.body["instance"] = req.path;
    send_json(res, reply.status, reply.body, "application/problem+json");
  } else {
    send_json(res, reply.status, reply.body);
  }
}

// Equal-length comparison whose time does not depend on where they differ.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= std::uint8_t(a[i]) ^ std::uint8_t(i < b.size() ? b[i] : 0);
  return diff == 0;
}

std::string status_title(int status) {
  switch (status) {
    case 400: return "Bad request";
    case 401: return "Unauthorized";
    case 404: return "Not found";
    case 405: return "Method not allowed";
    case 408: return "Request timeout";
    case 411: return "Length required";
    case 413: return "Payload too large";
    case 414: return "URI too long";
    case 415: return "Unsupported media type";
    case 416: return "Range not satisfiable";
    case 431: return "Request header fields too large";
    default: return status >= 500 ? "Internal error" : "Error";
  }
}

}  // namespace

const std::vector<Route>& HttpServer::routes() { return route_table(); }

HttpServer::HttpServer(api::JobService& jobs, api::SweepService& sweeps, store::JobStore& store, Metrics& metrics,
                       ServerOptions options)
    : jobs_(jobs), sweeps_(sweeps), store_(store), metrics_(metrics), options_(std::move(options)),
      http_(std::make_unique<httplib::Server>()) {
  http_->set_payload_max_length(options_.max_body_bytes);
  http_->set_read_timeout(options_.read_timeout_seconds);
  http_->set_write_timeout(options_.write_timeout_seconds);
  http_->set_keep_alive_timeout(options_.keep_alive_timeout_seconds);
  http_->set_keep_alive_max_count(std::size_t(options_.keep_alive_max_requests));
  // Without it every small response waits ~40 ms for the client's delayed ACK.
  http_->set_tcp_nodelay(true);
  const std::size_t threads = std::size_t(options_.connection_threads), waiting = std::size_t(options_.max_waiting_connections);
  http_->new_task_queue = [threads, waiting] { return new ConnectionPool(threads, waiting); };
  install_routes();
}

HttpServer::~HttpServer() { stop(); }

int HttpServer::bind() {
  const int port = options_.port == 0 ? http_->bind_to_any_port(options_.host)
                                      : (http_->bind_to_port(options_.host, options_.port) ? options_.port : -1);
  if (port < 0)
    throw std::runtime_error("cannot listen on " + options_.host + ":" + std::to_string(options_.port) +
                             " (in use, or not an address of this machine)");
  return port;
}

bool HttpServer::listen() { return http_->listen_after_bind(); }
void HttpServer::stop() {
  if (http_->is_running()) http_->stop();
}
bool HttpServer::is_running() const { return http_->is_running(); }

void HttpServer::install_routes() {
  using Req = const httplib::Request&;
  using Res = httplib::Response&;
  httplib::Server& s = *http_;

  s.set_pre_routing_handler([this](Req req, Res res) {
    request_started = Clock::now();
    current_route = "unmatched";
    // A chunked body is not bounded by the payload limit in this httplib.
    if (req.has_header("Transfer-Encoding")) {
      send_problem(req, res, {411, "Length required", "send the body with a Content-Length, not chunked"});
      return httplib::Server::HandlerResponse::Handled;
    }
    // A POST without a body often comes without Content-Length (curl -X POST
    // .../jobs/ID:cancel). This httplib would then read the body until the
    // connection closes, which for a request means until its read timeout;
    // RFC 9112 says such a request has no body, so it gets an explicit
    // length of zero. The Request is httplib's own, non-const object.
    if ((req.method == "POST" || req.method == "PUT" || req.method == "PATCH") && !req.has_header("Content-Length"))
      const_cast<httplib::Request&>(req).set_header("Content-Length", "0");
    // The page and its files hold no data, and a browser cannot send a token
    // to load them; the page then asks for the token and sends it itself.
    const bool open_path = req.path == "/healthz" || req.path == "/" || req.path == "/app.js" || req.path == "/style.css";
    if (options_.token && !open_path) {
      const std::string given = req.get_header_value("Authorization");
      if (!given.starts_with("Bearer ") || !same_secret(given.substr(7), *options_.token)) {
        send_problem(req, res, {401, "Unauthorized", "this server needs an Authorization: Bearer <token> header"});
        res.set_header("WWW-Authenticate", "Bearer");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // Errors httplib makes itself (404, 413, 400 on a bad request line, ...)
  // arrive with an empty body and become problems here.
  s.set_error_handler(httplib::Server::HandlerWithResponse([](Req req, Res res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    int status = res.status;
    std::string detail;
    if (status == 404) {
      std::string allowed;
      for (const Route& p : route_table())
        if (p.method != req.method && std::regex_match(req.path, p.compiled))
          allowed += (allowed.empty() ? "" : ", ") + p.method;
      if (!allowed.empty()) {
        status = 405;
        res.set_header("Allow", allowed);
        detail = req.method + " is not allowed on " + req.path + "; allowed: " + allowed;
      } else {
        detail = "no route " + req.method + " " + req.path + "; see /openapi.yaml";
      }
    } else if (status == 413) {
      detail = "the body is larger than this server's limit";
    } else {
      detail = status_title(status);
    }
    send_problem(req, res, {status, status_title(status), detail});
    return httplib::Server::HandlerResponse::Handled;
  }));

  s.set_exception_handler([](Req req, Res res, std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    log("error in %s %s: %s", req.method.c_str(), req.path.c_str(), what.c_str());
    // A store failure (locked, read-only, full disk) is the service's trouble,
    // not the request's: 503, and nothing was acknowledged.
    send_problem(req, res, {503, "Service unavailable", "the request could not be completed: " + what});
    res.set_header("Retry-After", "5");
  });

  s.set_logger([this](Req req, const httplib::Response& res) {
    const double seconds = std::chrono::duration<double>(Clock::now() - request_started).count();
    metrics_.observe_request(req.method, current_route, res.status, seconds);
    if (options_.log_requests)
      log("%s %s %d %.1f ms", req.method.c_str(), req.path.c_str(), res.status, seconds * 1e3);
  });

  for (const Route& r : route_table()) {
    const auto serve = [this, &r](Req req, Res res) {
      current_route = r.path;
      send(req, res, r.handler(services_, req));
    };
    if (r.method == "GET") s.Get(r.regex, serve);
    else if (r.method == "POST") s.Post(r.regex, serve);
    else if (r.method == "DELETE") s.Delete(r.regex, serve);
    else throw std::logic_error("no httplib registration for method " + r.method);
  }
}

}  // namespace grainflow::server
