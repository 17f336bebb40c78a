#include "api/job_runner.hpp"

#include "api/jobs.hpp"
#include "api/json_codec.hpp"
#include "sim/checkpoint.hpp"
#include "sim/run.hpp"

#include <chrono>
#include <stdexcept>

namespace grainflow::api {

namespace {

using Clock = std::chrono::steady_clock;

// Writing progress every period would cost more than the period at small N.
constexpr auto progress_interval = std::chrono::milliseconds(250);
// On a graceful stop a run goes on to its next checkpoint if it expects to
// reach it within this time, and so loses none of its periods.
constexpr double checkpoint_grace_seconds = 3;

store::Snapshot to_store(const sim::Snapshot& s) {
  const std::size_t n = s.x.size();
  store::Snapshot out{{s.index, s.period, s.time, s.bottom_y, std::int64_t(n), s.period < 0 ? "settled" : "sample"},
                      {{std::int64_t(n), 4}, std::vector<double>(4 * n)}};
  for (std::size_t i = 0; i < n; ++i) {
    out.state.data[4 * i] = s.x[i];
    out.state.data[4 * i + 1] = s.y[i];
    out.state.data[4 * i + 2] = s.vx[i];
    out.state.data[4 * i + 3] = s.vy[i];
  }
  return out;
}

}  // namespace

JobRun run_job(store::JobStore& store, const store::Job& job, std::atomic<bool>& stop,
               const std::atomic<bool>& shutting_down) {
  const auto started = Clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(Clock::now() - started).count(); };
  // The user's cancel reaches the run through `stop` from this process, and
  // through the store from anywhere else (a deleted job reads as cancelled).
  auto last_write = Clock::now();
  const auto poll = [&](const sim::Progress& p) {
    const auto now = Clock::now();
    if (now - last_write < progress_interval && p.fraction < 1) return;
    last_write = now;
    store.update_progress(job.id, p.fraction, p.periods_done, p.periods_total);
    if (store.is_cancel_requested(job.id)) stop = true;
  };

  try {
    const ParsedParams parsed = params_from_json(nlohmann::json::parse(job.params_json));
    if (!parsed.errors.empty()) throw std::invalid_argument("stored parameters are invalid: " + parsed.errors[0].field +
                                                            " " + parsed.errors[0].message);
    sim::RunControl control;
    // A checkpoint left by an earlier attempt: go on from it, with the
    // snapshots it had taken (a checkpoint that does not decode is ignored).
    std::optional<sim::Checkpoint> resume;
    if (const std::optional<store::Checkpoint> saved = store.load_checkpoint(job.id)) resume = sim::decode(saved->data);
    // Snapshots after the checkpoint (all of them without one) belong to the
    // attempt that died; the run takes them again.
    store.delete_snapshots_from(job.id, resume ? resume->snapshots : 0);
    if (resume) control.resume = &*resume;
    int first_period = resume ? resume->period : 0, last_period = first_period;
    control.on_progress = [&](const sim::Progress& p) {
      last_period = p.periods_done;
      poll(p);
    };
    control.on_snapshot = [&](const sim::Snapshot& s) { store.add_snapshot(job.id, to_store(s)); };
    control.on_checkpoint = [&](const sim::Checkpoint& c) { store.save_checkpoint(job.id, c.period, sim::encode(c)); };
    control.finish_to_checkpoint = [&](int periods) {
      if (!shutting_down || store.is_cancel_requested(job.id)) return false;
      const int done = last_period - first_period;
      return done > 0 && seconds() / done * periods < checkpoint_grace_seconds;
    };
    control.cancel = &stop;
    // A period can last hours (a tiny time step): a cancel from another
    // process is looked for within the period too.
    control.on_tick = [&] {
      if (Clock::now() - last_write < progress_interval) return;
      last_write = Clock::now();
      if (store.is_cancel_requested(job.id)) stop = true;
    };
    const sim::RunResult r = sim::run(parsed.params, control);
    const std::int64_t particle_steps = r.steps * parsed.params.particles;
    const auto now = now_ms();

    const int resumed_from = resume ? resume->period : -1;
    if (r.status == sim::RunStatus::cancelled) {
      if (shutting_down && !store.is_cancel_requested(job.id)) {
        store.release_job(job.id);
        return {JobOutcome::released, "", particle_steps, seconds(), resumed_from};
      }
      store.finish_job(job.id, store::JobState::cancelled, now, std::nullopt, std::nullopt, {});
      return {JobOutcome::cancelled, "", particle_steps, seconds(), resumed_from};
    }
    const std::int64_t rows = r.flow.rows, columns = r.flow.columns;
    store.finish_job(job.id, store::JobState::succeeded, now, result_to_json(r).dump(), std::nullopt,
                     {{"flow_jx", {{rows, columns}, r.flow.jx}},
                      {"flow_jy", {{rows, columns}, r.flow.jy}},
                      {"row_flow", {{rows}, r.row_flow}}});
    return {JobOutcome::succeeded, "", particle_steps, seconds(), resumed_from};
  } catch (const std::exception& e) {
    // The job fails with its message; if even that cannot be written (the
    // disk is full, say), it stays running and a restart runs it again.
    try {
      store.finish_job(job.id, store::JobState::failed, now_ms(), std::nullopt, std::string(e.what()), {});
    } catch (const std::exception&) {
    }
    return {JobOutcome::failed, e.what(), 0, seconds()};
  }
}

}  // namespace grainflow::api
