#pragma once
// The worker threads: each takes the oldest queued job from the store, runs
// it, and waits for the next. The queue itself is the jobs table, so it
// survives restarts; this class only wakes and stops the workers.

#include "server/metrics.hpp"
#include "store/job_store.hpp"

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace grainflow::server {

class JobQueue {
 public:
  JobQueue(store::JobStore&, Metrics&, int workers);
  ~JobQueue();
  JobQueue(const JobQueue&) = delete;
  JobQueue& operator=(const JobQueue&) = delete;

  void start();
  void notify();                       // a job was queued
  void cancel(const std::string& id);  // stops the job's run if it is running here
  // Stops the runs in progress, hands them back to the queue and joins the
  // workers. Idempotent.
  void stop();
  // The jobs this process runs at the moment.
  std::vector<std::string> running_jobs();

 private:
  void work();

  store::JobStore& store_;
  Metrics& metrics_;
  int worker_count_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool pending_ = false;  // a notify() not yet seen by a worker
  std::atomic<bool> shutting_down_{false};
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> running_;  // id -> its stop flag
};

}  // namespace grainflow::server
