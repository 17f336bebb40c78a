#include "server/request_guard.hpp"

#include "api/problem.hpp"
#include "server/connection_pool.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <unordered_map>
#include <utility>
#include <vector>

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

namespace grainflow::server {

namespace {

// httplib's own limits on one line (CPPHTTPLIB_REQUEST_URI_MAX_LENGTH and
// CPPHTTPLIB_HEADER_MAX_LENGTH, compiled into the library).
constexpr std::size_t max_line_bytes = 8192;
// After answering a request it refused, the guard reads and drops what the
// client still sends for this long before it closes, so that the client
// reads the answer instead of a reset (nginx's lingering close).
constexpr auto linger_time = std::chrono::seconds(1);
// How often deadlines are looked at.
constexpr int tick_ms = 50;
// After accept() ran out of file descriptors.
constexpr auto accept_pause = std::chrono::milliseconds(100);

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.remove_suffix(1);
  return s;
}

// Writes what the socket takes now; the guard's own answers are small.
void send_now(int fd, const std::string& bytes) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n <= 0) return;
    sent += std::size_t(n);
  }
}

std::string problem_response(int status, const std::string& detail, const std::string& path) {
  const std::string title = api::status_title(status);
  const std::string body = api::problem_to_json({status, title, detail}, path)
                               .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return "HTTP/1.1 " + std::to_string(status) + " " + title +
         "\r\nContent-Type: application/problem+json\r\nContent-Length: " + std::to_string(body.size()) +
         "\r\nConnection: close\r\n\r\n" + body;
}

// A connection while the guard owns it: reading a request, idle between
// two, or lingering after a refusal. While a connection thread serves its
// request (busy) only that thread touches the socket.
struct Conn {
  std::string buf;  // what has arrived and is not yet served
  Clock::time_point started, deadline;
  bool in_request = false;  // a byte of the next request has arrived
  bool busy = false;
  bool lingering = false;
  int served = 0;
  // The head as far as it has been scanned.
  std::size_t scanned = 0, head_end = 0, body_bytes = 0;
  int lines = 0;
  std::string method, path;
  int content_lengths = 0;
  bool bad_length = false, chunked = false;
  std::size_t expect_begin = 0, expect_end = 0;  // an Expect: 100-continue line, if any

  void next_request() {
    scanned = head_end = body_bytes = 0;
    lines = content_lengths = 0;
    method.clear();
    path.clear();
    bad_length = chunked = false;
    expect_begin = expect_end = 0;
  }
};

}  // namespace

struct RequestGuard::Loop {
  int epoll_fd = -1;
  std::unordered_map<int, Conn> conns;
  int busy = 0;
  bool accepting = false;
  Clock::time_point accept_resume{};
  std::mutex returned_mutex;
  std::vector<std::pair<int, bool>> returned;  // fd, keep open
  std::unique_ptr<ConnectionPool> pool;
};

RequestGuard::RequestGuard(GuardOptions options, ServeRequest serve, std::function<void(const Refusal&)> refused)
    : options_(std::move(options)),
      serve_(std::move(serve)),
      refused_(std::move(refused)),
      wake_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      loop_(std::make_unique<Loop>()) {
  loop_->epoll_fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (wake_fd_ < 0 || loop_->epoll_fd < 0) throw std::runtime_error(std::string("epoll: ") + std::strerror(errno));
}

RequestGuard::~RequestGuard() {
  stop();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  if (loop_->epoll_fd >= 0) ::close(loop_->epoll_fd);
}

int RequestGuard::bind() {
  addrinfo hints{}, *found = nullptr;
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  const std::string port = std::to_string(options_.port);
  const auto fail = [&](const std::string& why) {
    return std::runtime_error("cannot listen on " + options_.host + ":" + port + " (" + why + ")");
  };
  if (const int rc = ::getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found); rc != 0)
    throw fail(gai_strerror(rc));
  std::string why = "no address";
  for (addrinfo* a = found; a; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, options_.backlog) == 0) {
      listen_fd_ = fd;
      break;
    }
    why = std::strerror(errno);
    ::close(fd);
  }
  ::freeaddrinfo(found);
  if (listen_fd_ < 0) throw fail(why + ": in use, or not an address of this machine");
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  return addr.ss_family == AF_INET6 ? ntohs(reinterpret_cast<sockaddr_in6*>(&addr)->sin6_port)
                                    : ntohs(reinterpret_cast<sockaddr_in*>(&addr)->sin_port);
}

void RequestGuard::stop() {
  stopping_ = true;
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

void RequestGuard::run() {
  if (listen_fd_ < 0) throw std::logic_error("RequestGuard::run before bind");
  Loop& L = *loop_;
  L.pool = std::make_unique<ConnectionPool>(std::size_t(options_.threads), std::size_t(options_.max_connections) + 1);
  const auto watch = [&](int fd, int op) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.fd = fd;
    ::epoll_ctl(L.epoll_fd, op, fd, &ev);
  };
  watch(wake_fd_, EPOLL_CTL_ADD);
  const auto set_accepting = [&](bool on) {
    if (on == L.accepting || listen_fd_ < 0) return;
    L.accepting = on;
    watch(listen_fd_, on ? EPOLL_CTL_ADD : EPOLL_CTL_DEL);
  };
  set_accepting(true);

  const auto close_conn = [&](int fd) {
    ::close(fd);  // also leaves the epoll set
    L.conns.erase(fd);
  };
  const auto refuse = [&](int fd, Conn& c, int status, const std::string& detail) {
    send_now(fd, problem_response(status, detail, c.path));
    if (refused_) refused_({status, c.method, c.path, c.started});
    ::shutdown(fd, SHUT_WR);
    c.lingering = true;
    c.buf.clear();
    c.deadline = Clock::now() + linger_time;
  };
  const auto dispatch = [&](int fd, Conn& c) {
    std::string request = c.buf.substr(0, c.head_end + c.body_bytes);
    c.buf.erase(0, c.head_end + c.body_bytes);
    c.busy = true;
    ++L.busy;
    ++c.served;
    ::epoll_ctl(L.epoll_fd, EPOLL_CTL_DEL, fd, nullptr);
    const bool last = c.served >= options_.keep_alive_max_requests;
    const Clock::time_point started = c.started;
    L.pool->enqueue([this, fd, request = std::move(request), started, last] {
      bool keep = false;
      try {
        keep = serve_(fd, request, started, last);
      } catch (const std::exception&) {
      }
      {
        std::lock_guard lock(loop_->returned_mutex);
        loop_->returned.emplace_back(fd, keep);
      }
      const std::uint64_t one = 1;
      [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    });
  };

  // Scans the head as far as it has arrived; dispatches or refuses the
  // request once that is decided. Returns false if the connection closed.
  const auto parse = [&](int fd, Conn& c) {
    while (c.head_end == 0) {
      const std::size_t nl = c.buf.find('\n', c.scanned);
      if (nl == std::string::npos) {
        const std::size_t partial = c.buf.size() - c.scanned;
        if (c.lines == 0 && partial > max_line_bytes)
          return refuse(fd, c, 414, "the request line is longer than " + std::to_string(max_line_bytes) + " bytes");
        if (partial > max_line_bytes || c.buf.size() > options_.max_header_bytes)
          return refuse(fd, c, 431,
                        "the request headers are larger than " + std::to_string(options_.max_header_bytes) + " bytes");
        return;
      }
      const std::string_view line(c.buf.data() + c.scanned, nl + 1 - c.scanned);
      const std::size_t begin = c.scanned;
      c.scanned = nl + 1;
      if (c.lines++ == 0) {
        if (line.size() > max_line_bytes)
          return refuse(fd, c, 414, "the request line is longer than " + std::to_string(max_line_bytes) + " bytes");
        const std::string_view l = trim(line);
        const std::size_t sp = l.find(' ');
        c.method = std::string(l.substr(0, std::min(sp, std::size_t(32))));
        if (sp != std::string_view::npos) {
          const std::string_view rest = l.substr(sp + 1);
          c.path = std::string(rest.substr(0, rest.find(' ')));
          c.path = c.path.substr(0, c.path.find('?'));
        }
        continue;
      }
      if (line == "\r\n") {
        c.head_end = c.scanned;
        break;
      }
      if (line.size() > max_line_bytes || c.lines - 1 > options_.max_header_count ||
          c.scanned > options_.max_header_bytes)
        return refuse(fd, c, 431,
                      "at most " + std::to_string(options_.max_header_count) + " header lines and " +
                          std::to_string(options_.max_header_bytes) + " bytes of request head");
      const std::size_t colon = line.find(':');
      if (colon == std::string_view::npos) continue;  // httplib's to judge
      const std::string_view name = line.substr(0, colon), value = trim(line.substr(colon + 1));
      if (iequals(name, "Content-Length")) {
        ++c.content_lengths;
        const bool digits = !value.empty() && value.size() <= 18 &&
                            std::all_of(value.begin(), value.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
        if (!digits) c.bad_length = true;
        else c.body_bytes = std::stoull(std::string(value));
      } else if (iequals(name, "Transfer-Encoding")) {
        c.chunked = true;
      } else if (iequals(name, "Expect") && iequals(value, "100-continue")) {
        c.expect_begin = begin;
        c.expect_end = c.scanned;
      }
    }
    // The head is complete: decide on the body (RFC 9112, 6.3).
    if (c.chunked) return refuse(fd, c, 411, "send the body with a Content-Length, not chunked");
    if (c.bad_length || c.content_lengths > 1)
      return refuse(fd, c, 400,
                    c.content_lengths > 1 ? "more than one Content-Length header"
                                          : "Content-Length must be a decimal number of bytes");
    if (c.body_bytes > options_.max_body_bytes)
      return refuse(
          fd, c, 413,
          "the body is larger than this server's limit of " + std::to_string(options_.max_body_bytes) + " bytes");
    if (c.expect_end > 0) {
      // The guard reads the body, so it says continue, and httplib must not say it again.
      c.buf.erase(c.expect_begin, c.expect_end - c.expect_begin);
      c.head_end -= c.expect_end - c.expect_begin;
      c.scanned = c.head_end;
      c.expect_begin = c.expect_end = 0;
      if (c.buf.size() < c.head_end + c.body_bytes) send_now(fd, "HTTP/1.1 100 Continue\r\n\r\n");
    }
    if (c.buf.size() >= c.head_end + c.body_bytes) dispatch(fd, c);
  };

  const auto read_from = [&](int fd) {
    auto it = L.conns.find(fd);
    if (it == L.conns.end()) return;
    Conn& c = it->second;
    char chunk[16384];
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) return close_conn(fd);
    if (n < 0) return;
    if (c.lingering) return;
    if (!c.in_request) {
      c.in_request = true;
      c.started = Clock::now();
      // A new connection's deadline runs from its accept.
      if (c.served > 0) c.deadline = c.started + options_.request_timeout;
    }
    c.buf.append(chunk, std::size_t(n));
    parse(fd, c);
  };

  const auto accept_all = [&] {
    while (int(L.conns.size()) < options_.max_connections) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
          set_accepting(false);
          L.accept_resume = Clock::now() + accept_pause;
        }
        return;
      }
      // Without it every small response waits ~40 ms for the client's delayed ACK.
      const int yes = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof yes);
      Conn& c = L.conns[fd];
      c.started = Clock::now();
      c.deadline = c.started + options_.request_timeout;
      watch(fd, EPOLL_CTL_ADD);
    }
    set_accepting(false);  // full: the rest wait in the backlog
  };

  const auto take_returned = [&] {
    std::vector<std::pair<int, bool>> back;
    {
      std::lock_guard lock(L.returned_mutex);
      back.swap(L.returned);
    }
    for (const auto& [fd, keep] : back) {
      Conn& c = L.conns[fd];
      c.busy = false;
      --L.busy;
      if (!keep || stopping_) {
        close_conn(fd);
        continue;
      }
      c.next_request();
      c.in_request = !c.buf.empty();  // a pipelined request
      c.started = Clock::now();
      c.deadline = c.started + (c.in_request ? options_.request_timeout : options_.keep_alive_timeout);
      watch(fd, EPOLL_CTL_ADD);
      if (c.in_request) parse(fd, c);
    }
  };

  const auto check_deadlines = [&] {
    const auto now = Clock::now();
    std::vector<int> expired;
    for (const auto& [fd, c] : L.conns)
      if (!c.busy && now >= c.deadline) expired.push_back(fd);
    for (const int fd : expired) {
      Conn& c = L.conns[fd];
      if (c.lingering || (!c.in_request && c.served > 0)) close_conn(fd);
      else
        refuse(fd, c, 408,
               "the request did not arrive in full within " +
                   nlohmann::json(options_.request_timeout.count() / 1000.0).dump() + " s");
    }
    if (!L.accepting && !stopping_ && int(L.conns.size()) < options_.max_connections && now >= L.accept_resume)
      set_accepting(true);
  };

  running_ = true;
  auto last_tick = Clock::now();
  epoll_event events[256];
  for (;;) {
    if (stopping_ && listen_fd_ >= 0) {
      set_accepting(false);
      ::close(listen_fd_);
      listen_fd_ = -1;
      std::vector<int> idle;
      for (const auto& [fd, c] : L.conns)
        if (!c.busy) idle.push_back(fd);
      for (const int fd : idle) close_conn(fd);
    }
    if (stopping_ && L.conns.empty()) break;
    const int n = ::epoll_wait(L.epoll_fd, events, 256, tick_ms);
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == wake_fd_) {
        std::uint64_t count;
        [[maybe_unused]] const ssize_t r = ::read(wake_fd_, &count, sizeof count);
        take_returned();
      } else if (fd == listen_fd_) {
        accept_all();
      } else {
        read_from(fd);
      }
    }
    if (Clock::now() - last_tick >= std::chrono::milliseconds(tick_ms)) {
      last_tick = Clock::now();
      take_returned();
      if (!stopping_) check_deadlines();
    }
  }
  L.pool->shutdown();
  running_ = false;
}

bool RequestStream::is_writable() const {
  pollfd p{fd_, POLLOUT, 0};
  return ::poll(&p, 1, int(write_timeout_.count())) > 0 && (p.revents & POLLOUT);
}

ssize_t RequestStream::read(char* ptr, size_t size) {
  const std::size_t n = std::min(size, request_.size() - read_);
  std::memcpy(ptr, request_.data() + read_, n);
  read_ += n;
  return ssize_t(n);
}

ssize_t RequestStream::write(const char* ptr, size_t size) {
  std::size_t sent = 0;
  while (sent < size) {
    const ssize_t n = ::send(fd_, ptr + sent, size - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += std::size_t(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      // The client takes the response slowly: wait as long as httplib's write timeout allows per write.
      if (!is_writable()) return -1;
    } else {
      return -1;
    }
  }
  return ssize_t(sent);
}

namespace {

void address_of(int fd, bool peer, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof addr;
  const int rc = peer ? ::getpeername(fd, reinterpret_cast<sockaddr*>(&addr), &len)
                      : ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  if (rc != 0) return;
  char host[NI_MAXHOST], serv[NI_MAXSERV];
  if (::getnameinfo(reinterpret_cast<sockaddr*>(&addr), len, host, sizeof host, serv, sizeof serv,
                    NI_NUMERICHOST | NI_NUMERICSERV) == 0) {
    ip = host;
    port = std::atoi(serv);
  }
}

}  // namespace

void RequestStream::get_remote_ip_and_port(std::string& ip, int& port) const { address_of(fd_, true, ip, port); }
void RequestStream::get_local_ip_and_port(std::string& ip, int& port) const { address_of(fd_, false, ip, port); }

}  // namespace grainflow::server
