#include "server/http_server.hpp"

#include "server/log.hpp"
#include "server/request_guard.hpp"

#include <httplib.h>

#include <chrono>
#include <regex>
#include <stdexcept>

namespace grainflow::server {

using nlohmann::json;

// httplib's request processing without its accept loop and connection
// threads: process_request is protected, and takes any Stream.
class Processor : public httplib::Server {
 public:
  bool process(httplib::Stream& stream, bool close, bool& closed) {
    return process_request(stream, close, closed, nullptr);
  }
};

namespace {

// Set before httplib processes a request (the guard knows when its first
// byte came) and by the route that served it; read by the logger, which
// runs on the same connection thread right after. A request httplib refuses
// before routing (400, 414) is logged with these too.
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
    // Built here in full: httplib's content providers stop at their first
    // piece in a server without a listening socket of its own, which it
    // takes for one shutting down, and the guard (request_guard.hpp) feeds
    // requests to such a server. An exception goes to the 500 handler.
    std::string body;
    for (bool more = true; more;) {
      std::string piece;
      more = reply.stream(piece);
      body += piece;
    }
    res.status = reply.status;
    res.set_content(body, reply.content_type.c_str());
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

// The credentials of `Authorization: Bearer <token>`; the scheme is
// case-insensitive (RFC 9110, 11.1), one or more spaces follow it.
std::string bearer_token(const std::string& authorization) {
  constexpr std::string_view scheme = "bearer";
  if (authorization.size() <= scheme.size() || authorization[scheme.size()] != ' ') return {};
  for (std::size_t i = 0; i < scheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(authorization[i])) != scheme[i]) return {};
  const std::size_t start = authorization.find_first_not_of(' ', scheme.size());
  return start == std::string::npos ? std::string() : authorization.substr(start);
}

}  // namespace

const std::vector<Route>& HttpServer::routes() { return route_table(); }

HttpServer::HttpServer(api::JobService& jobs, api::SweepService& sweeps, api::OnsetService& onsets,
                       store::JobStore& store, Metrics& metrics, ServerOptions options)
    : jobs_(jobs),
      sweeps_(sweeps),
      onsets_(onsets),
      store_(store),
      metrics_(metrics),
      options_(std::move(options)),
      http_(std::make_unique<Processor>()) {
  http_->set_payload_max_length(options_.max_body_bytes);
  // Named in its Keep-Alive response header; the guard applies both.
  http_->set_keep_alive_timeout(options_.keep_alive_timeout_seconds);
  http_->set_keep_alive_max_count(std::size_t(options_.keep_alive_max_requests));
  GuardOptions g;
  g.host = options_.host;
  g.port = options_.port;
  g.backlog = options_.listen_backlog;
  g.max_connections = options_.max_connections;
  g.threads = options_.connection_threads;
  g.request_timeout = std::chrono::seconds(options_.request_timeout_seconds);
  g.keep_alive_timeout = std::chrono::seconds(options_.keep_alive_timeout_seconds);
  g.keep_alive_max_requests = options_.keep_alive_max_requests;
  g.max_header_count = options_.max_header_count;
  g.max_header_bytes = options_.max_header_bytes;
  g.max_body_bytes = options_.max_body_bytes;
  const auto write_timeout = std::chrono::milliseconds(1000 * options_.write_timeout_seconds);
  guard_ = std::make_unique<RequestGuard>(
      g,
      [this, write_timeout](int fd, const std::string& request, Clock::time_point started, bool last) {
        request_started = started;
        current_route = "unmatched";
        RequestStream stream(fd, request, write_timeout);
        bool closed = false;
        const bool ok = http_->process(stream, last, closed);
        return ok && !closed && !last;
      },
      [this](const Refusal& r) {
        current_route = "refused";  // on the guard's thread
        observe(r.method, r.path, r.status, r.started);
      });
  install_routes();
}

HttpServer::~HttpServer() { stop(); }

int HttpServer::bind() { return guard_->bind(); }

bool HttpServer::listen() {
  guard_->run();
  return true;
}
void HttpServer::stop() { guard_->stop(); }
bool HttpServer::is_running() const { return guard_->is_running(); }

void HttpServer::observe(const std::string& method, const std::string& path, int status,
                         std::chrono::steady_clock::time_point started) {
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
  metrics_.observe_request(method, current_route, status, seconds);
  if (options_.log_requests) log("%s %s %d %.1f ms", method.c_str(), path.c_str(), status, seconds * 1e3);
}

void HttpServer::install_routes() {
  using Req = const httplib::Request&;
  using Res = httplib::Response&;
  httplib::Server& s = *http_;

  s.set_pre_routing_handler([this](Req req, Res res) {
    // A chunked body (not bounded by the payload limit in this httplib) and a
    // bad or repeated Content-Length are refused by the guard.
    // A POST without a body often comes without Content-Length (curl -X POST
    // .../jobs/ID:cancel). This httplib would then read the body until the
    // connection closes, which for a request means until its read timeout;
    // RFC 9112 says such a request has no body, so it gets an explicit
    // length of zero. The Request is httplib's own, non-const object.
    if ((req.method == "POST" || req.method == "PUT" || req.method == "PATCH") && !req.has_header("Content-Length"))
      const_cast<httplib::Request&>(req).set_header("Content-Length", "0");
    // The routes of Access::open (routes.hpp) need no token; the page asks
    // for it and sends it with its own requests.
    if (options_.token && !open_path(req.path)) {
      if (!same_secret(bearer_token(req.get_header_value("Authorization")), *options_.token)) {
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
      detail = api::status_title(status);
    }
    send_problem(req, res, {status, api::status_title(status), detail});
    return httplib::Server::HandlerResponse::Handled;
  }));

  s.set_exception_handler([](Req req, Res res, std::exception_ptr ep) {
    std::string what = "unknown exception";
    bool transient = false;
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const store::Error& e) {
      what = e.what();
      transient = e.transient();
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    // The full text (paths, SQL) goes to the log only, under an id the
    // client gets.
    const std::string id = api::new_id();
    log("error %s in %s %s: %s", id.c_str(), req.method.c_str(), req.path.c_str(), what.c_str());
    if (transient) {
      // A store failure of the moment (busy, locked, full, read-only): the
      // service's trouble, not the request's, and nothing was acknowledged.
      api::Problem p{503, "Service unavailable",
                     "the database could not complete the request (busy, locked, out of space or read-only); "
                     "nothing was changed; retry later (request id " +
                         id + ")"};
      p.retry_after = 5;
      p.request_id = id;
      send_problem(req, res, p);
    } else {
      api::Problem p{500, "Internal error", "the service failed on this request (request id " + id + ")"};
      p.request_id = id;
      send_problem(req, res, p);
    }
  });

  s.set_logger(
      [this](Req req, const httplib::Response& res) { observe(req.method, req.path, res.status, request_started); });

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
