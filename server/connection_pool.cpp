#include "server/connection_pool.hpp"

namespace grainflow::server {

ConnectionPool::ConnectionPool(std::size_t threads, std::size_t max_waiting) : max_waiting_(max_waiting) {
  for (std::size_t i = 0; i < threads; ++i) threads_.emplace_back([this] { work(); });
}

ConnectionPool::~ConnectionPool() { shutdown(); }

void ConnectionPool::enqueue(std::function<void()> fn) {
  {
    std::unique_lock lock(mutex_);
    has_room_.wait(lock, [&] { return waiting_.size() < max_waiting_ || stopping_; });
    waiting_.push_back(std::move(fn));
  }
  has_work_.notify_one();
}

void ConnectionPool::shutdown() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  has_work_.notify_all();
  has_room_.notify_all();
  for (std::thread& t : threads_) t.join();
  threads_.clear();
}

void ConnectionPool::work() {
  for (;;) {
    std::function<void()> fn;
    {
      std::unique_lock lock(mutex_);
      has_work_.wait(lock, [&] { return !waiting_.empty() || stopping_; });
      // Connections accepted before the stop are still served.
      if (waiting_.empty()) return;
      fn = std::move(waiting_.front());
      waiting_.pop_front();
    }
    has_room_.notify_one();
    fn();
  }
}

}  // namespace grainflow::server
