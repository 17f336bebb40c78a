#pragma once
// Prometheus text exposition (version 0.0.4) of the service's counters:
// requests and their latencies by route, jobs by state, queue depth and the
// particle-steps simulated. Written by hand: Debian has no prometheus-cpp.

#include "store/job_store.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

namespace grainflow::server {

class Metrics {
 public:
  // route is the pattern as in openapi.yaml ("/v1/jobs/{id}"), so that ids
  // do not make a label value each.
  void observe_request(const std::string& method, const std::string& route, int status, double seconds);
  void add_particle_steps(std::int64_t n) { particle_steps_ += n; }
  void job_finished(const std::string& outcome);
  void set_workers(int total) { workers_ = total; }
  void worker_busy(int delta) { busy_ += delta; }
  void add_lease_renewals(std::int64_t n) { renewals_ += n; }
  void add_rescues(std::int64_t n) { rescues_ += n; }

  std::string render(store::JobStore&) const;

  static constexpr std::array<double, 12> latency_buckets = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                             0.05,   0.1,   0.25,   0.5,   1,    5};

 private:
  struct Histogram {
    std::array<std::int64_t, latency_buckets.size()> buckets{};
    std::int64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mutex_;
  std::map<std::tuple<std::string, std::string, int>, std::int64_t> requests_;
  std::map<std::string, Histogram> latency_;  // by route
  std::map<std::string, std::int64_t> finished_;
  std::atomic<std::int64_t> particle_steps_{0}, renewals_{0}, rescues_{0};
  std::atomic<int> workers_{0}, busy_{0};
};

}  // namespace grainflow::server
