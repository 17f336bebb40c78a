#pragma once
// The threads that serve requests, with a bound on the tasks waiting for
// one: enqueue waits when `max_waiting` are queued. The request guard
// (request_guard.hpp) queues at most one request per open connection and
// sizes the bound above its connection limit, so its loop never waits here.

#include <httplib.h>

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace grainflow::server {

class ConnectionPool : public httplib::TaskQueue {
 public:
  ConnectionPool(std::size_t threads, std::size_t max_waiting);
  ~ConnectionPool() override;

  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

 private:
  void work();

  std::size_t max_waiting_;
  std::mutex mutex_;
  std::condition_variable has_work_, has_room_;
  std::deque<std::function<void()>> waiting_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace grainflow::server
