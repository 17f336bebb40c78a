#pragma once
// A fixed set of threads that run one job on every thread and wait for all
// of them (fork-join). It lives as long as the system it steps, so that a
// step pays for no thread creation, and a job is passed without allocation.

#include <atomic>
#include <cstdint>
#include <thread>
#include <utility>
#include <vector>

namespace grainflow::sim {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);  // threads - 1 workers; the caller is thread 0
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return int(workers_.size()) + 1; }

  // Calls job(t) for t = 0 .. size()-1, t = 0 on the calling thread, and
  // returns when all calls have returned. Not reentrant.
  template <class Job>
  void run(Job& job) {
    job_ = &job;
    call_ = [](void* j, int t) { (*static_cast<Job*>(j))(t); };
    dispatch();
  }

  // A meeting point inside a job: after arrive() on every thread of the
  // current job, await_arrivals() returns on each. A thread that has work
  // to do between the two rarely waits.
  void arrive();
  void await_arrivals() const;

 private:
  void dispatch();
  void work(int t);

  void* job_ = nullptr;
  void (*call_)(void*, int) = nullptr;
  std::atomic<std::uint64_t> generation_{0};  // one more for every job; ~0 asks the workers to stop
  std::atomic<int> pending_{0};               // workers still busy with the current job
  std::atomic<int> arrived_{0};               // threads of the current job past arrive()
  std::vector<std::thread> workers_;
  bool spin_;  // whether a wait spins before it sleeps (sim/thread_pool.cpp)
};

// The slots [lo, hi) of part t when n slots are split into `parts` parts.
// One part, the usual case, without the two 64-bit divisions: for_parts asks
// before each pass over the slots, twice a step, and at N = 100 they stood
// in the way of the pass (docs/performance.md, eleventh round).
inline std::pair<int, int> part_range(int n, int parts, int t) {
  if (parts == 1) return {0, n};
  return {int(std::int64_t(n) * t / parts), int(std::int64_t(n) * (t + 1) / parts)};
}

// job(t) for every part t: on the pool's threads (one part each), or one
// after the other on the calling thread when there is no pool.
template <class Job>
void run_parts(ThreadPool* pool, int parts, Job&& job) {
  if (pool) pool->run(job);
  else
    for (int t = 0; t < parts; ++t) job(t);
}

}  // namespace grainflow::sim
