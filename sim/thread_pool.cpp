#include "sim/thread_pool.hpp"

#include <chrono>

namespace grainflow::sim {

namespace {

constexpr std::uint64_t stop = ~std::uint64_t{0};

// A join inside a step waits a few microseconds: for the slower part, or
// for the calling thread's short serial pieces. A system call costs more
// than that here (a futex wait and its wake-up, 5-50 us on a virtual
// machine), so a thread spins first, with the CPU's pause hint, for up to
// spin_budget; past it (a rebuild's serial sort, or the run is idle) it
// sleeps in the kernel and leaves the core to others. Of a run's 23,500
// joins at N = 100,000 on 2 threads, 18,603 futex calls with a budget of
// 20,000 plain loads (a few us), 1,861 with 20 us, 992 with 50 us, 403 with
// 200 us; 50 us bounds what a spinner takes from others when the cores are
// shared. A pool with more threads than the machine has does not spin: the
// thread it waits for may need its core.
constexpr auto spin_budget = std::chrono::microseconds(50);

inline void pause() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Whether done(a) came true within the spin budget.
template <class T, class Pred>
bool spun(const std::atomic<T>& a, Pred done) {
  if (done(a.load(std::memory_order_acquire))) return true;
  const auto until = std::chrono::steady_clock::now() + spin_budget;
  for (int i = 1;; ++i) {
    pause();
    if (done(a.load(std::memory_order_acquire))) return true;
    if (i % 64 == 0 && std::chrono::steady_clock::now() > until) return false;
  }
}

template <class T, class Pred>
void await(const std::atomic<T>& a, bool spin, Pred done) {
  if (spin && spun(a, done)) return;
  for (T v = a.load(std::memory_order_acquire); !done(v); v = a.load(std::memory_order_acquire)) a.wait(v);
}

}  // namespace

ThreadPool::ThreadPool(int threads)
    : spin_(std::thread::hardware_concurrency() == 0 || unsigned(threads) <= std::thread::hardware_concurrency()) {
  for (int t = 1; t < threads; ++t) workers_.emplace_back([this, t] { work(t); });
}

ThreadPool::~ThreadPool() {
  generation_.store(stop, std::memory_order_release);
  generation_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void ThreadPool::dispatch() {
  pending_.store(int(workers_.size()), std::memory_order_relaxed);
  arrived_.store(0, std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  call_(job_, 0);
  await(pending_, spin_, [](int n) { return n == 0; });
}

void ThreadPool::arrive() {
  if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == size()) arrived_.notify_all();
}

void ThreadPool::await_arrivals() const {
  await(arrived_, spin_, [n = size()](int a) { return a == n; });
}

void ThreadPool::work(int t) {
  std::uint64_t seen = 0;
  for (;;) {
    await(generation_, spin_, [seen](std::uint64_t g) { return g != seen; });
    seen = generation_.load(std::memory_order_acquire);
    if (seen == stop) return;
    call_(job_, t);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
  }
}

}  // namespace grainflow::sim
