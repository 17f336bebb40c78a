#pragma once
// Runs one claimed job: the simulation with its progress and snapshots
// written to the store as they come, then its result, flow field and row
// flow, or its failure.

#include "store/job_store.hpp"

#include <atomic>
#include <cstdint>
#include <string>

namespace grainflow::api {

// lost: the job's lease ran out and another attempt took it over; this run's writes were
// refused and it stopped.
enum class JobOutcome { succeeded, failed, cancelled, released, lost };

struct JobRun {
  JobOutcome outcome;
  std::string message;              // the error when failed
  std::int64_t particle_steps = 0;  // particles x steps simulated
  double wall_seconds = 0;
  int resumed_from = -1;  // the checkpoint's period when the run went on from one
};

// `stop` is set by a user's cancel or by the service shutting down (and by
// the run itself when the store says the job was cancelled); the
// simulation checks it at least once a period. A job stopped while
// `shutting_down` is set, and not cancelled by its user, goes back to the
// queue (released) to run again after a restart. Every write names the job's
// lease (the claim's attempt); each progress write renews the lease for
// lease_ms.
JobRun run_job(store::JobStore&, const store::Job&, std::int64_t lease_ms, std::atomic<bool>& stop,
               const std::atomic<bool>& shutting_down);

}  // namespace grainflow::api
