// libFuzzer target for the route and path parsing. The first byte picks:
//  - even: the HTTP-free routes. The rest, split on newlines, gives an id, a
//    snapshot index and the list query (state, limit, page_token), each
//    present or not by a bit of the first byte; ids reach JobService only if
//    they match the router's id pattern, as over HTTP. The store holds a
//    queued, a succeeded (with flow field and snapshots) and a failed job.
//  - odd: a real server::HttpServer on loopback, started once; the rest is
//    the request-target of one raw HTTP/1.1 request (method from the first
//    byte) sent over a socket. The reply must be a complete HTTP response
//    with an allowed status, an error a problem+json body; a 500, or a 503
//    other than "Queue full", is a bug.

#include "api/json_codec.hpp"
#include "common.hpp"
#include "server/http_server.hpp"
#include "server/metrics.hpp"
#include "store/clock.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <regex>
#include <string>
#include <thread>
#include <vector>

using namespace grainflow;
using nlohmann::json;

namespace {

struct World {
  fuzz::DirGuard dir{fuzz::fresh_dir("fuzz-route")};
  store::JobStore store{dir.path + "/jobs.db"};
  api::Limits limits = [] {
    api::Limits l;
    l.max_queued = 20;  // POSTs that reach /v1/jobs soon meet a full queue
    return l;
  }();
  api::JobService jobs{store, limits, [] {}, [](const std::string&) {}};
  api::SweepService sweeps{store, limits, api::SweepLimits{10}, [] {}, [](const std::string&) {}};
  api::OnsetService onsets{store, limits, api::OnsetLimits{10}, [] {}, [](const std::string&) {}};
  server::Metrics metrics;
  std::unique_ptr<server::HttpServer> http;
  int port = 0;
  std::string sweep_id;

  World() {
    seed();
    server::ServerOptions o;
    o.host = "127.0.0.1";
    o.port = 0;
    o.log_requests = false;
    o.request_timeout_seconds = 1;
    o.write_timeout_seconds = 1;
    o.keep_alive_timeout_seconds = 1;
    o.connection_threads = 4;
    http = std::make_unique<server::HttpServer>(jobs, sweeps, onsets, store, metrics, o);
    port = http->bind();
    std::thread([this] { http->listen(); }).detach();
    for (int i = 0; i < 1000 && !http->is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  void add(const std::string& id, store::JobState final_state) {
    store::Job job;
    job.id = id;
    job.params_json = api::params_to_json(sim::with_defaults(sim::Params{})).dump();
    job.request_fingerprint = job.params_json;
    job.periods_total = 600;
    job.created_at_ms = store::now_ms();
    store.create_job(job);
    if (final_state == store::JobState::queued) return;
    const store::Lease lease = store::lease_of(*store.claim_next(store::now_ms()));
    if (final_state == store::JobState::succeeded) {
      for (std::int64_t i = 0; i < 3; ++i)
        store.add_snapshot(
            lease, {{i, i - 1, double(i), 0.0, 2, i == 0 ? "settled" : "sample"}, {{2, 4}, {1, 2, 3, 4, 5, 6, 7, 8}}});
      store.finish_job(lease, final_state, store::now_ms(), R"({"J": 1.5, "R": 2.0, "Ybar": 3})", std::nullopt,
                       {{"flow_jx", {{2, 3}, {1, 2, 3, 4, 5, 6}}},
                        {"flow_jy", {{2, 3}, {6, 5, 4, 3, 2, 1}}},
                        {"row_flow", {{2}, {0.5, 0.25}}}});
    } else {
      store.finish_job(lease, final_state, store::now_ms(), std::nullopt, "it went wrong", {});
    }
  }
  void seed() {
    const api::Reply sweep = sweeps.create(R"({"gamma": [1.2, 2.0], "seeds": 2, "base": {"periods_measure": 4}})",
                                           std::string("seeded-sweep"));
    FUZZ_CHECK(sweep.status == 201, sweep.body.dump());
    sweep_id = sweep.body["id"];
    add("job-done", store::JobState::succeeded);
    add("job-failed", store::JobState::failed);
    add("job-queued", store::JobState::queued);
  }
};

World& world() {
  static World* w = new World;  // never destroyed: the listener thread outlives main
  return *w;
}

bool routable_id(const std::string& id) {
  static const std::regex pattern("[A-Za-z0-9_-]{1,64}");
  return std::regex_match(id, pattern);
}

bool seeded(const std::string& id) { return id == "job-done" || id == "job-failed" || id == "job-queued"; }

void api_routes(World& w, std::uint8_t flags, const std::string& rest) {
  std::vector<std::string> parts;
  std::size_t pos = 0;
  while (parts.size() < 5) {
    const auto nl = rest.find('\n', pos);
    parts.push_back(rest.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  parts.resize(5);
  const std::string& id = parts[0];
  const std::string& index = parts[1];

  api::ListQuery q;
  if (flags & 0x02) q.state = parts[2];
  if (flags & 0x04) q.limit = parts[3];
  if (flags & 0x08) q.page_token = parts[4];
  const api::Reply sweeps = w.sweeps.list(q);
  fuzz::check_reply(sweeps, {200, 400}, "sweeps list");
  const api::Reply list = w.jobs.list(q);
  fuzz::check_reply(list, {200, 400}, "list");
  if (list.status == 200) {
    FUZZ_CHECK(list.body["jobs"].is_array() && list.body["jobs"].size() <= 100, "list");
    // The next page token the server gave out must be accepted back.
    if (list.body["next_page_token"].is_string()) {
      api::ListQuery next = q;
      next.page_token = list.body["next_page_token"].get<std::string>();
      FUZZ_CHECK(w.jobs.list(next).status == 200, "a next_page_token was refused");
    }
  }

  if (!routable_id(id)) return;
  const std::string ctx = "id " + id;
  fuzz::check_reply(w.jobs.get(id), {200, 404}, "get " + ctx);
  fuzz::check_reply(w.jobs.result(id), {200, 404, 409}, "result " + ctx);
  fuzz::check_reply(w.jobs.flow(id), {200, 404, 409}, "flow " + ctx);
  fuzz::check_reply(w.jobs.snapshots(id), {200, 404}, "snapshots " + ctx);
  fuzz::check_reply(w.jobs.flow_svg(id), {200, 404, 409}, "flow.svg " + ctx);
  const std::string sweep = (flags & 0x20) ? w.sweep_id : id;
  fuzz::check_reply(w.sweeps.get(sweep), {200, 404}, "sweep " + sweep);
  // The router has one route per quantity: J.svg and R.svg.
  const std::string quantity = (flags & 0x40) ? "R" : "J";
  fuzz::check_reply(w.sweeps.curve_svg(sweep, quantity), {200, 404, 409}, "sweep curve " + sweep + " " + quantity);
  // The router passes any 1 to 32 characters but '/' as the index.
  if (!index.empty() && index.size() <= 32 && index.find('/') == std::string::npos) {
    fuzz::check_reply(w.jobs.snapshot(id, index), {200, 400, 404}, "snapshot " + ctx + " index " + index);
    // The picture's color is any text (an unknown one is 400).
    const std::optional<std::string> color = (flags & 0x80) ? std::optional(parts[2]) : std::nullopt;
    fuzz::check_reply(w.jobs.snapshot_svg(id, index, color), {200, 400, 404, 409},
                      "snapshot.svg " + ctx + " index " + index);
  }
  if (!seeded(id) && (flags & 0x10)) {
    fuzz::check_reply(w.jobs.cancel(id), {200, 404, 409}, "cancel " + ctx);
    fuzz::check_reply(w.jobs.remove(id), {204, 404, 409}, "remove " + ctx);
  }
}

std::string exchange(int port, const std::string& request) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  FUZZ_CHECK(fd >= 0, "socket");
  timeval tv{5, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(std::uint16_t(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  FUZZ_CHECK(connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0, "connect to the server");
  // The server sends headers and body in two writes without TCP_NODELAY
  // (bug 3, docs/reliability.md): ACK at once, or each exchange waits 40 ms.
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  setsockopt(fd, IPPROTO_TCP, TCP_QUICKACK, &one, sizeof one);
  std::size_t sent = 0;
  while (sent < request.size()) {
    const ssize_t n = send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += std::size_t(n);
  }
  std::string response;
  char buf[4096];
  for (;;) {
    setsockopt(fd, IPPROTO_TCP, TCP_QUICKACK, &one, sizeof one);  // quick-ACK mode does not last
    const ssize_t n = recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    response.append(buf, std::size_t(n));
  }
  close(fd);
  return response;
}

void http_route(World& w, std::uint8_t flags, std::string target) {
  static const char* const methods[] = {"GET", "POST", "DELETE", "PUT", "HEAD", "GET", "OPTIONS", "GET"};
  const std::string method = methods[(flags >> 1) & 7];
  std::erase_if(target, [](char c) { return c == '\r' || c == '\n'; });
  if (target.size() > 9000) target.resize(9000);
  const std::string request = method + " " + target + " HTTP/1.1\r\nHost: fuzz\r\nConnection: close\r\n" +
                              (method == "POST" || method == "PUT" ? "Content-Length: 0\r\n" : "") + "\r\n";
  std::string response = exchange(w.port, request);
  // Seen once in a few hundred inputs on a loaded machine, not reproducible:
  // the connection closed without a byte. Only a second one in a row counts.
  if (response.empty()) response = exchange(w.port, request);
  const std::string ctx = method + " " + json(target).dump(-1, ' ', false, json::error_handler_t::replace);

  FUZZ_CHECK(response.starts_with("HTTP/1.1 ") && response.size() >= 12,
             ctx + ": no HTTP response: " + response.substr(0, 200));
  const int status = std::atoi(response.substr(9, 3).c_str());
  const auto head_end = response.find("\r\n\r\n");
  FUZZ_CHECK(head_end != std::string::npos, ctx + ": incomplete response");
  const std::string body = response.substr(head_end + 4);
  static const std::vector<int> allowed = {200, 201, 204, 400, 404, 405, 409, 414, 415, 503};
  FUZZ_CHECK(std::find(allowed.begin(), allowed.end(), status) != allowed.end(),
             ctx + ": status " + std::to_string(status) + ": " + body.substr(0, 300));
  if (status >= 400 && method != "HEAD") {
    const json problem = json::parse(body, nullptr, false);
    FUZZ_CHECK(problem.is_object() && problem.value("status", 0) == status && problem.contains("type") &&
                   problem.contains("title") && problem.contains("detail") && problem.contains("instance"),
               ctx + ": not a problem: " + body.substr(0, 300));
    FUZZ_CHECK(status != 503 || problem["title"] == "Queue full", ctx + ": " + body.substr(0, 300));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  World& w = world();
  const std::uint8_t flags = size ? data[0] : 0;
  const std::string rest = size ? std::string(reinterpret_cast<const char*>(data) + 1, size - 1) : std::string();
  if (flags & 1) http_route(w, flags, rest);
  else api_routes(w, flags, rest);
  return 0;
}
