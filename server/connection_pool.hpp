#pragma once
// The threads that serve connections, with a bound on the connections
// waiting for one. httplib's own pool queues without limit; here the
// accepting thread waits when `max_waiting` connections are queued, so
// further clients wait in the kernel's listen backlog, holding no memory of
// ours, until a thread is free.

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
