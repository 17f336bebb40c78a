#pragma once
// The front of the connections, before cpp-httplib: one thread accepts and
// reads every request's line, headers and body, without a thread per
// connection, under a total deadline and caps on the header count and
// bytes; only a request read in full goes to a connection thread.
//
// Why: httplib 0.11.4 bounds each read, not a request, keeps any number of
// header lines, listens with a backlog of 5 and gives every connection a
// thread for as long as it is open (SERVICE-NOTES.md). A client sending a
// byte a second on as many connections as there are threads stopped the
// whole service. Its accept loop cannot be replaced, but its request
// processing can be reused: Server::process_request (protected) takes any
// httplib::Stream, here RequestStream over the bytes already read.

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>

namespace grainflow::server {

using Clock = std::chrono::steady_clock;

struct GuardOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                                      // 0: any free port
  int backlog = 1024;                                   // the kernel caps it at net.core.somaxconn
  int max_connections = 4096;                           // open at once; beyond, new ones wait in the backlog
  int threads = 8;                                      // connection threads: complete requests served at once
  std::chrono::milliseconds request_timeout{10'000};    // a request's line, headers and body, in total
  std::chrono::milliseconds keep_alive_timeout{2'000};  // idle between two requests
  int keep_alive_max_requests = 1000;
  int max_header_count = 100;
  std::size_t max_header_bytes = 32 * 1024;  // the request line and the headers
  std::size_t max_body_bytes = 64 * 1024;
};

// A request the guard answered itself (400, 408, 411, 413, 414, 431), for
// the log and the metrics.
struct Refusal {
  int status;
  std::string method, path;   // empty when the request line did not arrive
  Clock::time_point started;  // the request's first byte, or the accept
};

// One request read in full, served on a connection thread. `last` asks for
// `Connection: close`. Returns whether the connection stays open.
using ServeRequest = std::function<bool(int fd, const std::string& request, Clock::time_point started, bool last)>;

class RequestGuard {
 public:
  RequestGuard(GuardOptions, ServeRequest, std::function<void(const Refusal&)> refused);
  ~RequestGuard();
  RequestGuard(const RequestGuard&) = delete;
  RequestGuard& operator=(const RequestGuard&) = delete;

  // Binds and listens; returns the port. Throws std::runtime_error.
  int bind();
  // Serves until stop(): requests in flight finish, other connections close.
  void run();
  void stop();
  bool is_running() const { return running_; }

 private:
  struct Loop;
  GuardOptions options_;
  ServeRequest serve_;
  std::function<void(const Refusal&)> refused_;
  int listen_fd_ = -1;
  int wake_fd_;  // an eventfd: stop() and the connection threads wake the loop
  std::atomic<bool> running_{false};
  std::atomic<bool> stopping_{false};
  std::unique_ptr<Loop> loop_;
};

// The bytes of one request, then the socket for the response: what
// httplib's process_request reads and writes through.
class RequestStream : public httplib::Stream {
 public:
  RequestStream(int fd, const std::string& request, std::chrono::milliseconds write_timeout)
      : fd_(fd), request_(request), write_timeout_(write_timeout) {}
  bool is_readable() const override { return read_ < request_.size(); }
  bool is_writable() const override;
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  socket_t socket() const override { return fd_; }

 private:
  int fd_;
  const std::string& request_;
  std::size_t read_ = 0;
  std::chrono::milliseconds write_timeout_;
};

}  // namespace grainflow::server
