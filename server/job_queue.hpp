#pragma once
// The worker threads: each claims the oldest queued job from the store under
// a lease, runs it, and waits for the next. The queue itself is the jobs
// table, so it survives restarts and is shared by every process on the same
// database; this class wakes and stops the workers, and its housekeeping
// thread (also with no workers) renews this node's leases, rescues expired
// ones of any node, decides the next rounds of onset studies (api/onsets.hpp) whose last run
// finished elsewhere, and turns the database's notices into wake-ups.

#include "server/metrics.hpp"
#include "store/job_store.hpp"

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace grainflow::server {

struct QueueOptions {
  std::int64_t lease_ms = store::kDefaultLeaseMs;
  int max_attempts = 3;  // claims of a job whose leases ran out before it fails
  std::string node_id;   // names this process in worker ids; empty: host:pid
};

class JobQueue {
 public:
  JobQueue(store::JobStore&, Metrics&, int workers, QueueOptions = {});
  ~JobQueue();
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;

  void start();
  void notify();                       // a job was queued
  void cancel(const std::string& id);  // stops the job's run if it is running here
  // Stops the runs in progress, hands them back to the queue and joins the
  // workers. Idempotent.
  void stop();
  // The leases of the jobs this process runs at the moment.
  std::vector<store::Lease> running_jobs();

 private:
  struct Running {
    std::shared_ptr<std::atomic<bool>> stop;
    store::Lease lease;
  };
  void work(int index);
  void housekeep();
  void renew_own_leases();
  void rescue();
  // Decides the next round of onset studies whose runs have all finished (all, or one).
  void advance_onsets(const std::optional<std::string>& onset_id = std::nullopt);

  store::JobStore& store_;
  Metrics& metrics_;
  int worker_count_;
  QueueOptions options_;
  std::vector<std::thread> workers_;
  std::thread housekeeper_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool pending_ = false;  // a notify() not yet seen by a worker
  std::atomic<bool> shutting_down_{false};
  std::map<std::string, Running> running_;  // by job id
};

}  // namespace grainflow::server
