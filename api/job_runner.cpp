#include "api/job_runner.hpp"

#include "api/downloads.hpp"
#include "api/jobs.hpp"
#include "api/json_codec.hpp"
#include "sim/checkpoint.hpp"
#include "sim/run.hpp"
#include "store/clock.hpp"

#include <chrono>
#include <stdexcept>

namespace grainflow::api {

using store::now_ms;

namespace {

using Clock = std::chrono::steady_clock;

// Writing progress every period would cost more than the period at small N.
constexpr auto progress_interval = std::chrono::milliseconds(250);
// On a graceful stop a run goes on to its next checkpoint if it expects to
// reach it within this time, and so loses none of its periods.
constexpr double checkpoint_grace_seconds = 3;

}  // namespace

JobRun run_job(store::JobStore& store, const store::Job& job, std::int64_t lease_ms, std::atomic<bool>& stop,
               const std::atomic<bool>& shutting_down) {
  const auto started = Clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - started).count(); };
  const store::Lease lease = store::lease_of(job);
  // Set when the store refuses a write: another attempt holds the job now.
  bool lost = false;
  const auto held = [&](bool written) {
    if (!written) lost = stop = true;
  };
  // The user's cancel reaches the run through `stop` from this process, and
  // through the store from anywhere else (a deleted job reads as lost).
  auto last_write = Clock::now();
  // Every write that renews the lease also says whether the job was
  // cancelled or taken over meanwhile. A store error means the database is
  // out of reach for now: simulate on; the next write tries again, and
  // fencing refuses it if the lease ran out meanwhile.
  const auto renew = [&](const auto& write) {
    last_write = Clock::now();
    try {
      const store::Renewal r = write();
      if (r == store::Renewal::cancel_requested) stop = true;
      held(r != store::Renewal::lost);
    } catch (const store::Error&) {
    }
  };
  const auto poll = [&](const sim::Progress& p) {
    if (Clock::now() - last_write < progress_interval && p.fraction < 1) return;
    renew(
        [&] { return store.update_progress(lease, p.fraction, p.periods_done, p.periods_total, now_ms(), lease_ms); });
  };
  const auto lost_run = [&](std::int64_t particle_steps, int resumed_from) {
    return JobRun{JobOutcome::lost, "its lease ran out and another attempt holds it", particle_steps, seconds(),
                  resumed_from};
  };

  try {
    const sim::Params params = job_params(job);
    sim::RunControl control;
    // A checkpoint left by an earlier attempt: go on from it, with the
    // snapshots it had taken (a checkpoint that does not decode is ignored).
    std::optional<sim::Checkpoint> resume;
    if (const std::optional<store::Checkpoint> saved = store.load_checkpoint(job.id)) resume = sim::decode(saved->data);
    // Snapshots after the checkpoint (all of them without one) belong to the
    // attempt that died; the run takes them again.
    held(store.delete_snapshots_from(lease, resume ? resume->snapshots : 0));
    if (resume) control.resume = &*resume;
    int first_period = resume ? resume->period : 0, last_period = first_period;
    control.on_progress = [&](const sim::Progress& p) {
      last_period = p.periods_done;
      poll(p);
    };
    control.on_snapshot = [&](const sim::Snapshot& s) {
      if (!lost) held(store.add_snapshot(lease, to_store(s, params)));
    };
    control.on_checkpoint = [&](const sim::Checkpoint& c) {
      if (!lost) held(store.save_checkpoint(lease, c.period, sim::encode(c)));
    };
    control.finish_to_checkpoint = [&](int periods) {
      if (!shutting_down || store.is_cancel_requested(job.id)) return false;
      const int done = last_period - first_period;
      return done > 0 && seconds() / done * periods < checkpoint_grace_seconds;
    };
    control.cancel = &stop;
    // A period can last hours (a tiny time step): within it the lease is
    // renewed, and a cancel from another process seen, as at progress.
    control.on_tick = [&] {
      if (Clock::now() - last_write < progress_interval) return;
      renew([&] { return store.renew_lease(lease, now_ms(), lease_ms); });
    };
    const sim::RunResult r = sim::run(params, control);
    const std::int64_t particle_steps = r.steps * params.particles;
    const auto now = now_ms();

    const int resumed_from = resume ? resume->period : -1;
    if (lost) return lost_run(particle_steps, resumed_from);
    if (r.status == sim::RunStatus::cancelled) {
      if (shutting_down && !store.is_cancel_requested(job.id)) {
        if (!store.release_job(lease)) return lost_run(particle_steps, resumed_from);
        return {JobOutcome::released, "", particle_steps, seconds(), resumed_from};
      }
      if (!store.finish_job(lease, store::JobState::cancelled, now, std::nullopt, std::nullopt, {}))
        return lost_run(particle_steps, resumed_from);
      return {JobOutcome::cancelled, "", particle_steps, seconds(), resumed_from};
    }
    const std::int64_t rows = r.flow.rows, columns = r.flow.columns;
    std::vector<std::pair<std::string, store::DoubleArray>> fields{{"flow_jx", {{rows, columns}, r.flow.jx}},
                                                                   {"flow_jy", {{rows, columns}, r.flow.jy}},
                                                                   {"row_flow", {{rows}, r.row_flow}}};
    // A run too short for error bars has none to store; its flow document
    // then has no per-cell errors, as a job from before they existed.
    if (r.stats.valid) {
      fields.push_back({"flow_jx_stderr", {{rows, columns}, r.stats.jx_stderr}});
      fields.push_back({"flow_jy_stderr", {{rows, columns}, r.stats.jy_stderr}});
      fields.push_back({"row_flow_corrected", {{rows}, r.stats.row_flow_corrected}});
    }
    if (!store.finish_job(lease, store::JobState::succeeded, now, result_to_json(r).dump(), std::nullopt, fields))
      return lost_run(particle_steps, resumed_from);
    return {JobOutcome::succeeded, "", particle_steps, seconds(), resumed_from};
  } catch (const store::Error& e) {
    // The database failed, not the job: hand it back (or, if even that
    // cannot be written, leave it to the rescue when its lease ends), to go
    // on from its last checkpoint.
    try {
      store.release_job(lease);
    } catch (const store::Error&) {
    }
    return {JobOutcome::released, e.what(), 0, seconds()};
  } catch (const std::exception& e) {
    // The job fails with its message; if even that cannot be written (the
    // disk is full, say), it stays running and is rescued when its lease ends.
    try {
      if (lost || !store.finish_job(lease, store::JobState::failed, now_ms(), std::nullopt, std::string(e.what()), {}))
        return lost_run(0, -1);
    } catch (const std::exception&) {
    }
    return {JobOutcome::failed, e.what(), 0, seconds()};
  }
}

}  // namespace grainflow::api
