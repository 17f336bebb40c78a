// Hostile and careless clients before routing (issue 12, items 1, 2, 10, 11):
// slow requests, header floods, bursts of connections, bad framing. Loopback
// only, a few hundred connections at most, each case bounded to seconds.

#include "service_fixture.hpp"
#include "server/log.hpp"

#include <doctest/doctest.h>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <cerrno>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

using namespace grainflow;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

sockaddr_in loopback(int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(std::uint16_t(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

// A blocking connection; -1 if refused.
int connect_to(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const sockaddr_in a = loopback(port);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

bool send_all(int fd, const std::string& s) {
  std::size_t sent = 0;
  while (sent < s.size()) {
    const ssize_t n = ::send(fd, s.data() + sent, s.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += std::size_t(n);
  }
  return true;
}

// Everything the server sends until it closes or `seconds` pass.
std::string read_all(int fd, double seconds) {
  std::string out;
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  char buf[4096];
  while (Clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    const int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count());
    if (::poll(&p, 1, std::max(left, 1)) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    out.append(buf, std::size_t(n));
  }
  return out;
}

// One response's status; 0 when none came.
int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0 || response.size() < 12) return 0;
  return std::stoi(response.substr(9, 3));
}

// Sends a whole request on a fresh connection and returns the response.
std::string exchange(int port, const std::string& request, double seconds = 5) {
  const int fd = connect_to(port);
  REQUIRE(fd >= 0);
  send_all(fd, request);
  std::string r = read_all(fd, seconds);
  ::close(fd);
  return r;
}

std::string post(const std::string& body, const std::string& extra_headers = "") {
  return "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nConnection: close\r\nContent-Type: application/json\r\n" +
         extra_headers + "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

const std::string small_job = R"({"periods_transient": 1, "periods_measure": 2, "snapshot_every": 0})";

}  // namespace

TEST_CASE("a request not in full by the request deadline is answered 408 and closed") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.http.request_timeout_seconds = 1;
  test::Service service(dir.file("jobs.db"), config);
  const int fd = connect_to(service.port());
  REQUIRE(fd >= 0);
  // One header byte every 100 ms: each read succeeds, the request never ends.
  std::string response;
  const std::string head = "GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: ";
  send_all(fd, head);
  for (int i = 0; i < 40 && response.empty(); ++i) {
    send_all(fd, "a");
    response = read_all(fd, 0.1);
  }
  response += read_all(fd, 2);
  ::close(fd);
  CHECK(status_of(response) == 408);
  CHECK(response.find("application/problem+json") != std::string::npos);
}

TEST_CASE("200 slow connections leave /healthz and a job POST answered") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  // Far beyond the test: the slow connections are all still open when the
  // fresh requests are answered, so no deadline made the room.
  config.http.request_timeout_seconds = 60;
  test::Service service(dir.file("jobs.db"), config);
  std::vector<int> slow;
  for (int i = 0; i < 200; ++i) {
    const int fd = connect_to(service.port());
    REQUIRE(fd >= 0);
    send_all(fd, i % 2 ? "GET /healthz HTTP/1.1\r\nHost: t\r\nX-Slow: " : post(small_job).substr(0, 90));
    slow.push_back(fd);
  }
  std::atomic<bool> done{false};
  std::thread trickle([&] {  // a byte per connection every 200 ms
    while (!done) {
      for (const int fd : slow) send_all(fd, "a");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  // 8 connection threads: if the slow connections held them, these would
  // wait for the 60 s deadline and the 5 s read below would see nothing.
  double worst_ms = 0;
  for (int i = 0; i < 5; ++i) {
    const auto t0 = Clock::now();
    CHECK(status_of(exchange(service.port(), "GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n")) == 200);
    const auto t1 = Clock::now();
    CHECK(status_of(exchange(service.port(), post(small_job))) == 201);
    const auto t2 = Clock::now();
    worst_ms = std::max({worst_ms, std::chrono::duration<double, std::milli>(t1 - t0).count(),
                         std::chrono::duration<double, std::milli>(t2 - t1).count()});
  }
  MESSAGE("with 200 slow connections open, the slowest of 5 /healthz and 5 POSTs took " << worst_ms << " ms");
  done = true;
  trickle.join();
  int still_open = 0;
  for (const int fd : slow) {
    pollfd p{fd, POLLIN, 0};
    still_open += ::poll(&p, 1, 0) == 0 ? 1 : 0;  // no answer, no close
    ::close(fd);
  }
  CHECK(still_open == 200);
}

TEST_CASE("more header lines than the cap are 431") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  std::string headers;
  for (int i = 0; i < 101; ++i) headers += "X-H" + std::to_string(i) + ": 1\r\n";
  const std::string r = exchange(service.port(), "GET /healthz HTTP/1.1\r\nHost: t\r\n" + headers + "\r\n");
  CHECK(status_of(r) == 431);
  // 99 headers with Host: 100 lines, the cap.
  headers.clear();
  for (int i = 0; i < 98; ++i) headers += "X-H" + std::to_string(i) + ": 1\r\n";
  CHECK(status_of(exchange(service.port(),
                           "GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n" + headers + "\r\n")) == 200);
}

TEST_CASE("a header flood is 431 once it passes the byte cap, long before it ends") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  const int fd = connect_to(service.port());
  REQUIRE(fd >= 0);
  send_all(fd, "GET /healthz HTTP/1.1\r\nHost: t\r\n");
  // Lines of 4 KiB under the 100-line cap would reach 400 KiB; the byte cap
  // is 32 KiB.
  const std::string line = "X-Flood: " + std::string(4000, 'a') + "\r\n";
  std::size_t sent = 0;
  std::string response;
  for (int i = 0; i < 95 && response.empty(); ++i) {
    if (!send_all(fd, line)) break;
    sent += line.size();
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 20) > 0) response = read_all(fd, 2);
  }
  if (response.empty()) response = read_all(fd, 2);
  ::close(fd);
  MESSAGE("the server answered after " << sent << " bytes of headers");
  CHECK(status_of(response) == 431);
  CHECK(sent < 100'000);
}

TEST_CASE("a burst of 300 connections waits in the listen backlog, and each is then served") {
  test::TempDir dir;
  store::JobStore store(dir.file("jobs.db"));
  server::Metrics metrics;
  api::JobService jobs(store, {}, {}, {});
  api::SweepService sweeps(store, {}, {}, {}, {});
  api::OnsetService onsets(store, {}, {}, {}, {});
  server::ServerOptions o;
  o.port = 0;
  o.log_requests = false;
  server::HttpServer http(jobs, sweeps, onsets, store, metrics, o);
  const int port = http.bind();
  // Nothing accepts yet: every connection must find room in the backlog
  // (httplib's was 5).
  std::vector<int> fds;
  for (int i = 0; i < 300; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    const sockaddr_in a = loopback(port);
    ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
    fds.push_back(fd);
  }
  int connected = 0;
  for (const int fd : fds) {
    pollfd p{fd, POLLOUT, 0};
    int error = -1;
    socklen_t len = sizeof error;
    if (::poll(&p, 1, 2000) > 0) ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &len);
    connected += error == 0 ? 1 : 0;
    ::fcntl(fd, F_SETFL, 0);
  }
  CHECK(connected == 300);
  std::thread listener([&] { http.listen(); });
  int answered = 0;
  for (const int fd : fds) send_all(fd, "GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n");
  for (const int fd : fds) {
    answered += status_of(read_all(fd, 5)) == 200 ? 1 : 0;
    ::close(fd);
  }
  CHECK(answered == 300);
  http.stop();
  listener.join();
}

TEST_CASE("30 simultaneous POSTs all get an answer") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  std::vector<std::thread> clients;
  std::atomic<int> created{0};
  for (int i = 0; i < 30; ++i)
    clients.emplace_back([&] { created += status_of(exchange(service.port(), post(small_job), 10)) == 201 ? 1 : 0; });
  for (std::thread& t : clients) t.join();
  CHECK(created == 30);
}

TEST_CASE("Content-Length that is not a number, or is given twice, is 400; chunked is 411") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  const std::string head = "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nContent-Type: application/json\r\n";
  CHECK(status_of(exchange(service.port(), head + "Content-Length: abc\r\n\r\n{}")) == 400);
  CHECK(status_of(exchange(service.port(), head + "Content-Length: 2\r\nContent-Length: 30\r\n\r\n{}")) == 400);
  CHECK(status_of(exchange(service.port(), head + "Content-Length: 2, 2\r\n\r\n{}")) == 400);
  CHECK(status_of(exchange(service.port(), head + "Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n")) == 411);
  // The same request framed well.
  CHECK(status_of(exchange(service.port(), head + "Connection: close\r\nContent-Length: 2\r\n\r\n{}")) == 201);
}

TEST_CASE("a body announced with Expect: 100-continue is asked for once and served") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  const int fd = connect_to(service.port());
  REQUIRE(fd >= 0);
  send_all(fd,
           "POST /v1/jobs HTTP/1.1\r\nHost: t\r\nConnection: close\r\nContent-Type: application/json\r\n"
           "Expect: 100-continue\r\nContent-Length: " +
               std::to_string(small_job.size()) + "\r\n\r\n");
  const std::string interim = read_all(fd, 1);
  CHECK(interim == "HTTP/1.1 100 Continue\r\n\r\n");
  send_all(fd, small_job);
  const std::string r = read_all(fd, 5);
  ::close(fd);
  CHECK(status_of(r) == 201);
  CHECK(r.find("100 Continue") == std::string::npos);
}

TEST_CASE("keep-alive and pipelined requests on one connection are each answered") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  const int fd = connect_to(service.port());
  REQUIRE(fd >= 0);
  const std::string get = "GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n";
  send_all(fd, get + get + "GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n");
  const std::string r = read_all(fd, 5);
  ::close(fd);
  std::size_t answers = 0;
  for (std::size_t at = r.find("HTTP/1.1 200"); at != std::string::npos; at = r.find("HTTP/1.1 200", at + 1)) ++answers;
  CHECK(answers == 3);
}

TEST_CASE("control characters from a client are escaped in the log") {
  CHECK(server::escape_for_log("GET /a\nb\r\x01\\ 200") == "GET /a\\nb\\r\\x01\\\\ 200");
  test::TempDir dir;
  const std::string log_file = dir.file("log.txt");
  // The log is stderr: point it at a file for the request.
  std::fflush(stderr);
  const int saved = ::dup(2);
  const int file = ::open(log_file.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0600);
  ::dup2(file, 2);
  {
    store::JobStore store(dir.file("jobs.db"));
    server::Metrics metrics;
    api::JobService jobs(store, {}, {}, {});
    api::SweepService sweeps(store, {}, {}, {}, {});
    api::OnsetService onsets(store, {}, {}, {}, {});
    server::ServerOptions o;
    o.port = 0;  // log_requests is on by default (the test fixture turns it off)
    server::HttpServer http(jobs, sweeps, onsets, store, metrics, o);
    const int port = http.bind();
    std::thread listener([&] { http.listen(); });
    exchange(port, "GET /x%0A2026-01-01T00:00:00.000Z%20forged HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n");
    http.stop();
    listener.join();
  }
  std::fflush(stderr);
  ::dup2(saved, 2);
  ::close(saved);
  ::close(file);
  std::ifstream in(log_file);
  std::string line, request_line;
  int forged = 0;
  while (std::getline(in, line)) {
    if (line.find("GET /x") != std::string::npos) request_line = line;
    if (line.find("Z forged") != std::string::npos && line.find("GET /x") == std::string::npos) ++forged;
  }
  CHECK(forged == 0);
  CHECK(request_line.find("GET /x\\n2026-01-01T00:00:00.000Z forged 404") != std::string::npos);
}

TEST_CASE("requests refused before routing are timed from their own first byte") {
  test::TempDir dir;
  test::Service service(dir.file("jobs.db"));
  // Served requests first, then a pause: a stale start time would count it.
  CHECK(status_of(exchange(service.port(), "GET /healthz HTTP/1.1\r\nHost: t\r\nConnection: close\r\n\r\n")) == 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  // httplib's own 400 (a request line it cannot parse) and the guard's 414.
  CHECK(status_of(exchange(service.port(), "NONSENSE\r\n\r\n")) == 400);
  CHECK(status_of(exchange(service.port(), "GET /" + std::string(9000, 'a') + " HTTP/1.1\r\n\r\n")) == 414);
  auto c = service.client();
  const std::string metrics = c.Get("/metrics")->body;
  for (const char* route : {"unmatched", "refused"}) {
    const std::string key = std::string("grainflow_http_request_duration_seconds_sum{route=\"") + route + "\"} ";
    const std::size_t at = metrics.find(key);
    REQUIRE_MESSAGE(at != std::string::npos, route);
    const double sum = std::stod(metrics.substr(at + key.size()));
    CHECK_MESSAGE(sum < 1.0, route << ": " << sum << " s");  // each took milliseconds, the pause was 1.5 s
  }
}
