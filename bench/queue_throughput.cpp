// Queue throughput of the job store: worker threads claim, renew once and finish empty jobs
// as fast as the database lets them, the store's share of every job the service runs.
//   queue_throughput DB [threads=8] [jobs=4000]
// DB is a SQLite file (created) or a PostgreSQL URI; bench/queue_throughput.sh runs both.
// Prints claims + finishes per second.
#include "store/clock.hpp"
#include "store/job_store.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

using namespace grainflow::store;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: queue_throughput DB [threads] [jobs]\n");
    return 2;
  }
  const std::string db = argv[1];
  const int threads = argc > 2 ? std::atoi(argv[2]) : 8;
  const int jobs = argc > 3 ? std::atoi(argv[3]) : 4000;
  JobStore store(db);
  const std::string params = R"({"particles": 2, "periods_transient": 0, "periods_measure": 1})";
  std::vector<Job> batch;
  for (int i = 0; i < jobs; ++i) {
    Job job;
    job.id = "bench-" + std::to_string(i);
    job.params_json = params;
    job.request_fingerprint = "bench";
    job.periods_total = 1;
    batch.push_back(job);
  }
  // One sweep inserts them all in one transaction, so the timed part is claims and finishes only.
  store.create_sweep({0, "bench", "{}", std::nullopt, "bench", 0, false}, batch);

  std::atomic<long> claims{0}, finishes{0};
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      const std::string worker = "bench/" + std::to_string(t);
      while (std::optional<Job> job = store.claim_next(now_ms(), worker, 30'000)) {
        ++claims;
        const Lease lease = lease_of(*job);
        store.update_progress(lease, 1.0, 1, 1, now_ms(), 30'000);
        if (store.finish_job(lease, JobState::succeeded, now_ms(), R"({"J": 0})", std::nullopt,
                             {{"row_flow", DoubleArray{{1}, {0.0}}}}))
          ++finishes;
      }
    });
  }
  for (std::thread& t : pool) t.join();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("%s: %d threads, %ld claims + %ld finishes in %.2f s: %.0f claims+finishes/s (%.0f jobs/s)\n",
              is_postgres_uri(db) ? "PostgreSQL" : "SQLite", threads, claims.load(), finishes.load(), seconds,
              (claims + finishes) / seconds, finishes / seconds);
  return claims == jobs && finishes == jobs ? 0 : 1;
}
