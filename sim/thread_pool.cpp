#include "sim/thread_pool.hpp"

namespace grainflow::sim {

namespace {

constexpr std::uint64_t stop = ~std::uint64_t{0};

// A step of a large bed is a few milliseconds with two or three joins in it:
// a short spin catches the next job without a system call; past it, the
// thread sleeps in the kernel and leaves the core to others.
constexpr int spins = 20000;

template <class T, class Pred>
void await(const std::atomic<T>& a, Pred done) {
  for (int i = 0; i < spins; ++i)
    if (done(a.load(std::memory_order_acquire))) return;
  for (T v = a.load(std::memory_order_acquire); !done(v); v = a.load(std::memory_order_acquire)) a.wait(v);
}

}  // namespace

ThreadPool::ThreadPool(int threads) {
  for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
}

ThreadPool::~ThreadPool() {
  generation_.store(stop, std::memory_order_release);
  generation_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void ThreadPool::dispatch() {
  pending_.store(int(workers_.size()), std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  call_(job_, 0);
  await(pending_, [](int n) { return n == 0; });
}

void ThreadPool::work(int t) {
  std::uint64_t seen = 0;
  for (;;) {
    await(generation_, [seen](std::uint64_t g) { return g != seen; });
    seen = generation_.load(std::memory_order_acquire);
    if (seen == stop) return;
    call_(job_, t);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
  }
}

}  // namespace grainflow::sim
