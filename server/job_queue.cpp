#include "server/job_queue.hpp"

#include "api/job_runner.hpp"
#include "api/jobs.hpp"
#include "api/onsets.hpp"
#include "server/log.hpp"
#include "store/clock.hpp"

#include <chrono>

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace grainflow::server {

namespace {

constexpr int worker_nice = 10;

const char* outcome_name(api::JobOutcome o) {
  switch (o) {
    case api::JobOutcome::succeeded: return "succeeded";
    case api::JobOutcome::failed: return "failed";
    case api::JobOutcome::cancelled: return "cancelled";
    case api::JobOutcome::released: return "released";
    case api::JobOutcome::lost: return "lost";
  }
  return "unknown";
}

std::string default_node_id() {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  return std::string(host) + ":" + std::to_string(getpid());
}

}  // namespace

JobQueue::JobQueue(store::JobStore& store, Metrics& metrics, int workers, QueueOptions options)
    : store_(store), metrics_(metrics), worker_count_(workers), options_(std::move(options)) {
  if (options_.node_id.empty()) options_.node_id = default_node_id();
  metrics_.set_workers(workers);
}

JobQueue::~JobQueue() { stop(); }

void JobQueue::start() {
  // Before the workers: a job whose worker died is queued again at once if its lease has ended.
  rescue();
  advance_onsets();
  housekeeper_ = std::thread([this] { housekeep(); });
  for (int i = 0; i < worker_count_; ++i) workers_.emplace_back([this, i] { work(i); });
}

void JobQueue::rescue() {
  try {
    const store::Rescued r = store_.rescue_expired(store::now_ms(), options_.max_attempts);
    if (r.total() == 0) return;
    metrics_.add_rescues(r.total());
    log("%lld interrupted jobs queued again, %lld failed, %lld cancelled: their leases ran out",
        static_cast<long long>(r.requeued), static_cast<long long>(r.failed), static_cast<long long>(r.cancelled));
    if (r.requeued > 0) notify();
  } catch (const std::exception& e) {
    log("cannot rescue expired leases: %s", e.what());
  }
}

void JobQueue::advance_onsets(const std::optional<std::string>& onset_id) {
  try {
    if (api::advance_onsets(store_, onset_id) > 0) notify();
  } catch (const std::exception& e) {
    log("cannot advance the onset studies: %s", e.what());
  }
}

void JobQueue::renew_own_leases() {
  std::vector<Running> running;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, r] : running_) running.push_back(r);
  }
  for (const Running& r : running) {
    try {
      const store::Renewal renewal = store_.renew_lease(r.lease, store::now_ms(), options_.lease_ms);
      metrics_.add_lease_renewals(1);
      if (renewal != store::Renewal::held) *r.stop = true;
    } catch (const std::exception& e) {
      log("cannot renew the lease of job %s: %s", r.lease.job_id.c_str(), e.what());
    }
  }
}

void JobQueue::housekeep() {
  using Clock = std::chrono::steady_clock;
  // A third of a lease between renewals: two may fail before the lease ends.
  const auto renew_every = std::chrono::milliseconds(std::max<std::int64_t>(options_.lease_ms / 3, 100));
  const auto rescue_every = std::chrono::milliseconds(std::max<std::int64_t>(options_.lease_ms / 2, 100));
  const auto wait = std::min(std::chrono::milliseconds(500), renew_every);
  auto next_renewal = Clock::now() + renew_every, next_rescue = Clock::now() + rescue_every;
  while (!shutting_down_) {
    if (store_.wait_for_queued(wait)) notify();
    const bool rescue_now = Clock::now() >= next_rescue;
    // Renewed right before a rescue, this node's own running jobs are never taken from it
    // however slowly its runs progress (a loaded machine); only other nodes' stale leases are.
    if (rescue_now || Clock::now() >= next_renewal) {
      next_renewal = Clock::now() + renew_every;
      renew_own_leases();
    }
    if (rescue_now) {
      next_rescue = Clock::now() + rescue_every;
      rescue();
      // A study whose last run finished on a node that stopped before deciding its next round.
      advance_onsets();
    }
  }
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
  if (auto it = running_.find(id); it != running_.end()) *it->second.stop = true;
}

void JobQueue::stop() {
  {
    std::lock_guard lock(mutex_);
    if (shutting_down_.exchange(true) && workers_.empty()) return;
    for (auto& [id, r] : running_) *r.stop = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  if (housekeeper_.joinable()) housekeeper_.join();
}

std::vector<store::Lease> JobQueue::running_jobs() {
  std::lock_guard lock(mutex_);
  std::vector<store::Lease> leases;
  for (const auto& [id, r] : running_) leases.push_back(r.lease);
  return leases;
}

void JobQueue::work(int index) {
  const std::string worker_id = options_.node_id + "/" + std::to_string(index);
  // Below the connection threads: with every core simulating, status polls
  // still get a core at once. On Linux a thread has its own nice value.
  setpriority(PRIO_PROCESS, id_t(syscall(SYS_gettid)), worker_nice);
  int failures = 0;  // claims failed in a row: the database is away
  while (!shutting_down_) {
    std::optional<store::Job> job;
    try {
      job = store_.claim_next(store::now_ms(), worker_id, options_.lease_ms);
      if (failures > 0) log("worker %s: the database answers again", worker_id.c_str());
      failures = 0;
    } catch (const std::exception& e) {
      ++failures;
      log("worker %s: cannot claim a job (try %d): %s", worker_id.c_str(), failures, e.what());
    }
    if (failures > 0) {
      // Back off 0.2, 0.4, 0.8 ... up to 5 s, so an outage is not met with a storm of reconnects.
      const auto pause = std::min<std::chrono::milliseconds>(std::chrono::milliseconds(100 << std::min(failures, 6)),
                                                             std::chrono::seconds(5));
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, pause, [&] { return bool(shutting_down_); });
      continue;
    }
    if (!job) {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, store_.idle_poll(), [&] { return pending_ || shutting_down_; });
      pending_ = false;
      continue;
    }
    auto stop = std::make_shared<std::atomic<bool>>(false);
    {
      std::lock_guard lock(mutex_);
      running_[job->id] = {stop, store::lease_of(*job)};
      if (shutting_down_) *stop = true;
    }
    log("job %s running on %s (attempt %lld)", job->id.c_str(), worker_id.c_str(),
        static_cast<long long>(job->attempt));
    metrics_.worker_busy(+1);
    const api::JobRun run = api::run_job(store_, *job, options_.lease_ms, *stop, shutting_down_);
    metrics_.worker_busy(-1);
    metrics_.add_particle_steps(run.particle_steps);
    metrics_.job_finished(outcome_name(run.outcome));
    {
      std::lock_guard lock(mutex_);
      running_.erase(job->id);
    }
    if (job->onset_id && run.outcome != api::JobOutcome::released && run.outcome != api::JobOutcome::lost)
      advance_onsets(job->onset_id);
    const std::string resumed =
        run.resumed_from >= 0 ? " (resumed from its checkpoint at period " + std::to_string(run.resumed_from) + ")"
                              : "";
    if (run.outcome == api::JobOutcome::failed)
      log("job %s failed after %.2f s: %s", job->id.c_str(), run.wall_seconds, run.message.c_str());
    else if (run.outcome == api::JobOutcome::released)
      log("job %s queued again: %s; it resumes from its last checkpoint", job->id.c_str(),
          run.message.empty() ? "the service is stopping" : run.message.c_str());
    else if (run.outcome == api::JobOutcome::lost)
      log("job %s attempt %lld: write refused, %s; this run stopped after %.2f s", job->id.c_str(),
          static_cast<long long>(job->attempt), run.message.c_str(), run.wall_seconds);
    else log("job %s %s after %.2f s%s", job->id.c_str(), outcome_name(run.outcome), run.wall_seconds, resumed.c_str());
  }
}

}  // namespace grainflow::server
