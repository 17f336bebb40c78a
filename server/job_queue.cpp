#include "server/job_queue.hpp"

#include "api/job_runner.hpp"
#include "api/jobs.hpp"
#include "server/log.hpp"

#include <chrono>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace grainflow::server {

namespace {

// Workers also look for work this often unprompted: a job queued by
// recovery or by another process is not missed.
constexpr auto idle_poll = std::chrono::seconds(1);

constexpr int worker_nice = 10;

const char* outcome_name(api::JobOutcome o) {
  switch (o) {
    case api::JobOutcome::succeeded: return "succeeded";
    case api::JobOutcome::failed: return "failed";
    case api::JobOutcome::cancelled: return "cancelled";
    case api::JobOutcome::released: return "released";
  }
  return "unknown";
}

}  // namespace

JobQueue::JobQueue(store::JobStore& store, Metrics& metrics, int workers)
    : store_(store), metrics_(metrics), worker_count_(workers) {
  metrics_.set_workers(workers);
}

JobQueue::~JobQueue() { stop(); }

void JobQueue::start() {
  for (int i = 0; i < worker_count_; ++i) workers_.emplace_back([this] { work(); });
}

void JobQueue::notify() {
  {
    std::lock_guard lock(mutex_);
    pending_ = true;
  }
  wake_.notify_one();
}

void JobQueue::cancel(const std::string& id) {
  std::lock_guard lock(mutex_);
  if (auto it = running_.find(id); it != running_.end()) *it->second = true;
}

void JobQueue::stop() {
  {
    std::lock_guard lock(mutex_);
    if (shutting_down_.exchange(true) && workers_.empty()) return;
    for (auto& [id, flag] : running_) *flag = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
}

std::vector<std::string> JobQueue::running_jobs() {
  std::lock_guard lock(mutex_);
  std::vector<std::string> ids;
  for (const auto& [id, flag] : running_) ids.push_back(id);
  return ids;
}

void JobQueue::work() {
  // Below the connection threads: with every core simulating, status polls
  // still get a core at once. On Linux a thread has its own nice value.
  setpriority(PRIO_PROCESS, id_t(syscall(SYS_gettid)), worker_nice);
  while (!shutting_down_) {
    std::optional<store::Job> job;
    try {
      job = store_.claim_next(api::now_ms());
    } catch (const std::exception& e) {
      log("worker: cannot claim a job: %s", e.what());
    }
    if (!job) {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, idle_poll, [&] { return pending_ || shutting_down_; });
      pending_ = false;
      continue;
    }
    auto stop = std::make_shared<std::atomic<bool>>(false);
    {
      std::lock_guard lock(mutex_);
      running_[job->id] = stop;
      if (shutting_down_) *stop = true;
    }
    log("job %s running (attempt %lld)", job->id.c_str(), static_cast<long long>(job->attempts));
    metrics_.worker_busy(+1);
    const api::JobRun run = api::run_job(store_, *job, *stop, shutting_down_);
    metrics_.worker_busy(-1);
    metrics_.add_particle_steps(run.particle_steps);
    metrics_.job_finished(outcome_name(run.outcome));
    {
      std::lock_guard lock(mutex_);
      running_.erase(job->id);
    }
    const std::string resumed =
        run.resumed_from >= 0 ? " (resumed from its checkpoint at period " + std::to_string(run.resumed_from) + ")" : "";
    if (run.outcome == api::JobOutcome::failed)
      log("job %s failed after %.2f s: %s", job->id.c_str(), run.wall_seconds, run.message.c_str());
    else if (run.outcome == api::JobOutcome::released)
      log("job %s queued again: the service is stopping; it resumes from its last checkpoint", job->id.c_str());
    else
      log("job %s %s after %.2f s%s", job->id.c_str(), outcome_name(run.outcome), run.wall_seconds, resumed.c_str());
  }
}

}  // namespace grainflow::server
