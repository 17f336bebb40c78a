// Persistence of jobs, their results, named arrays (flow fields) and snapshots, and the queue
// with its leases, over a Database driver (SQLite file or PostgreSQL server). JSON documents are
// opaque text here; this layer knows SQL and the standard library only.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "store/database.hpp"

namespace grainflow::store {

enum class JobState { queued, running, succeeded, failed, cancelled };
std::string_view to_string(JobState state);
std::optional<JobState> parse_job_state(std::string_view text);  // "queued", "running", ...
bool is_terminal(JobState state);                                // succeeded, failed, cancelled

struct Job {
  std::string id;        // chosen by caller (opaque text)
  std::int64_t seq = 0;  // insertion order; set by create_job
  JobState state = JobState::queued;
  std::string params_json;  // opaque JSON text
  std::optional<std::string> idempotency_key;
  std::string request_fingerprint;  // opaque (hash of request body) for idempotency comparison
  double progress = 0;              // fraction 0..1
  std::int64_t periods_done = 0, periods_total = 0;
  std::int64_t created_at_ms = 0;  // ms since Unix epoch (caller supplies "now")
  std::optional<std::int64_t> started_at_ms, finished_at_ms;
  std::optional<std::string> error;  // message when failed
  std::int64_t attempts = 0;         // claims that count towards max_attempts (not hand-backs)
  // The fencing token: every claim increments it, hand-backs included, and every write of a
  // worker about the job names it (Lease), so the writes of an attempt that lost the job are
  // refused.
  std::int64_t attempt = 0;
  std::optional<std::string> worker_id;        // who claimed it last
  std::optional<std::int64_t> lease_until_ms;  // while running: rescued by any node after this
  bool cancel_requested = false;
  std::optional<std::string> result_json;  // opaque JSON text when succeeded
  std::optional<std::string> sweep_id;     // the sweep that created it
  std::optional<std::string> onset_id;     // the onset study that created it

  friend bool operator==(const Job&, const Job&) = default;
};

// A row-major array of doubles: data.size() must equal the product of shape (an empty shape is a
// scalar). Stored as a BLOB of data.size() * 8 bytes, each double as little-endian IEEE-754
// binary64, in row-major order, with the shape beside it as text "d0,d1,..." (e.g. "64,32").
struct DoubleArray {
  std::vector<std::int64_t> shape;
  std::vector<double> data;
};

struct SnapshotMeta {
  std::int64_t index;
  std::int64_t period;
  double time;
  double bottom_y;
  std::int64_t particles;
  std::string kind;

  friend bool operator==(const SnapshotMeta&, const SnapshotMeta&) = default;
};
// A row of state per particle: x, y, vx, vy, radius. Rows written before
// the disks had sizes have 4 columns (no radius); they stay readable as they
// are, the shape is stored beside the data (api::to_sim reads both).
inline constexpr std::size_t snapshot_columns = 5;
struct Snapshot {
  SnapshotMeta meta;
  DoubleArray state;  // particles x snapshot_columns
};

// created=false: an existing job with the same idempotency key was returned.
struct CreateOutcome {
  Job job;
  bool created;
};
// Same idempotency key, different request fingerprint.
struct IdempotencyConflict : std::runtime_error {
  using runtime_error::runtime_error;
};

struct Sweep {
  std::int64_t seq = 0;
  std::string id;
  std::string spec_json;  // opaque JSON text: the request as understood
  std::optional<std::string> idempotency_key;
  std::string request_fingerprint;
  std::int64_t created_at_ms = 0;
  bool cancel_requested = false;

  friend bool operator==(const Sweep&, const Sweep&) = default;
};
struct CreateSweepOutcome {
  Sweep sweep;
  bool created;
};
struct SweepPage {
  std::vector<Sweep> sweeps;
  std::optional<std::int64_t> next_before_seq;
};

// An adaptive onset study (api/onsets.hpp): child jobs created round by round, each round
// decided from the results of the ones before.
struct Onset {
  std::int64_t seq = 0;
  std::string id;
  std::string spec_json;  // opaque JSON text: the request as understood
  std::optional<std::string> idempotency_key;
  std::string request_fingerprint;
  std::int64_t created_at_ms = 0;
  bool cancel_requested = false;
  std::int64_t rounds = 0;                    // rounds of children created so far
  std::string history_json = "[]";            // opaque JSON text: what each finished round gave
  std::optional<std::string> finished_state;  // "succeeded" or "failed" once it stopped placing runs
  std::optional<std::int64_t> finished_at_ms;

  friend bool operator==(const Onset&, const Onset&) = default;
};
struct CreateOnsetOutcome {
  Onset onset;
  bool created;
};
struct OnsetPage {
  std::vector<Onset> onsets;
  std::optional<std::int64_t> next_before_seq;
};
// The next round of a study as advance_onset writes it.
struct OnsetRound {
  std::int64_t after_rounds = 0;  // the study's rounds when the round was decided
  std::string history_json;
  std::vector<Job> children;                  // the next round's jobs; none when the study stops
  std::optional<std::string> finished_state;  // set when the study stops
};

// A running job's state, opaque to the store, and the period it was taken at.
struct Checkpoint {
  std::int64_t period;
  std::vector<std::byte> data;
};

// A worker's hold on a claimed job: the job and the attempt that claimed it.
struct Lease {
  std::string job_id;
  std::int64_t attempt = 0;
};
inline Lease lease_of(const Job& job) { return {job.id, job.attempt}; }

// What a lease renewal found.
enum class Renewal {
  held,              // renewed; carry on
  cancel_requested,  // renewed, and the job's user asked to cancel it
  lost,              // the job was rescued, finished or deleted: stop, write nothing more
};

// Jobs that rescue_expired took from workers whose lease ran out.
struct Rescued {
  std::int64_t requeued = 0, failed = 0, cancelled = 0;
  std::int64_t total() const { return requeued + failed + cancelled; }
};

constexpr std::int64_t kDefaultLeaseMs = 30'000;

struct JobPage {
  std::vector<Job> jobs;
  std::optional<std::int64_t> next_before_seq;  // pass as before_seq to get the next page
};

// Thread-safe: share one JobStore between all threads of a process, and one database between any
// number of processes. Every write is one transaction of the driver (SQLite: BEGIN IMMEDIATE on
// one writer connection; PostgreSQL: a pooled connection). Failures of the database throw
// store::Error; invalid arguments throw std::invalid_argument.
//
// The queue: claim_next marks a job running under a lease (worker id, attempt, expiry). The
// worker renews the lease (renew_lease, update_progress); its other writes (snapshots,
// checkpoint, finish, release) name the lease and are refused once the job was rescued. Any
// node calls rescue_expired now and then: expired leases go back to the queue (or fail after
// max_attempts) and resume from their checkpoint. A process that died holding jobs is the
// case of a lease nobody renews.
class JobStore {
 public:
  // `db`: a SQLite file (created if missing) or a PostgreSQL connection URI (postgresql://...).
  // Opens it, migrates the schema, and throws Error naming the file or URI and the reason when
  // it is not a database, is read-only, is locked, cannot be reached, or has a schema newer than
  // this program knows.
  explicit JobStore(const std::string& db);
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Inserts a queued job, committed before return. Taken from `job`: id, params_json,
  // idempotency_key, request_fingerprint, periods_total, created_at_ms; the other fields start
  // at their initial values. With an idempotency key already present: same fingerprint -> returns
  // the existing job (created=false); different fingerprint -> throws IdempotencyConflict.
  // A duplicate id throws Error (SQLITE_CONSTRAINT).
  CreateOutcome create_job(const Job& job);
  std::optional<Job> get_job(const std::string& id);
  std::optional<Job> get_job_by_key(const std::string& idempotency_key);
  // Newest first (seq descending); optional state filter; before_seq: only seq < before_seq.
  // limit >= 1. next_before_seq is set when more rows exist.
  JobPage list_jobs(std::optional<JobState> state, std::int64_t limit, std::optional<std::int64_t> before_seq);
  // Atomically takes the oldest queued job that has not had cancel requested: state=running,
  // started_at=now, attempts+1, attempt+1, worker_id, lease_until=now+lease_ms, progress and
  // periods_done reset to 0, and any arrays or snapshots left from an earlier attempt deleted
  // (snapshots are kept when there is a checkpoint to resume from). nullopt when none.
  std::optional<Job> claim_next(std::int64_t now_ms, std::string_view worker_id = "local",
                                std::int64_t lease_ms = kDefaultLeaseMs);
  // Extends the lease to now + lease_ms while the lease still holds the job.
  Renewal renew_lease(const Lease& lease, std::int64_t now_ms, std::int64_t lease_ms);
  // Records progress and renews the lease, as renew_lease.
  Renewal update_progress(const Lease& lease, double progress, std::int64_t periods_done, std::int64_t periods_total,
                          std::int64_t now_ms, std::int64_t lease_ms);
  // Best effort cancel: queued -> cancelled immediately (finished_at=now); running ->
  // cancel_requested=1 (the worker notices via is_cancel_requested and finishes it as cancelled).
  // Terminal: unchanged. Returns the job after the change, nullopt if the id is unknown.
  std::optional<Job> request_cancel(const std::string& id, std::int64_t now_ms);
  // Also true when the job no longer exists (deleted while running), so its worker stops.
  bool is_cancel_requested(const std::string& id);
  // False, writing nothing, unless the lease holds the job. Throws Error if the job already has
  // a snapshot with this index.
  bool add_snapshot(const Lease& lease, const Snapshot& snapshot);
  // Terminal transition of a running job in one transaction. succeeded: stores result_json and
  // the named arrays (e.g. {"flow", ...}, {"row_flow", ...}) and sets progress=1; failed: stores
  // error; cancelled: stores nothing extra. Arguments that do not belong to final_state are
  // ignored. Returns false, changing nothing, unless the lease holds the job.
  bool finish_job(const Lease& lease, JobState final_state, std::int64_t now_ms,
                  const std::optional<std::string>& result_json, const std::optional<std::string>& error,
                  const std::vector<std::pair<std::string, DoubleArray>>& arrays);
  std::optional<DoubleArray> get_array(const std::string& id, const std::string& name);
  std::vector<SnapshotMeta> list_snapshots(const std::string& id);  // by index
  std::optional<Snapshot> get_snapshot(const std::string& id, std::int64_t index);
  // Removes a job with all its arrays and snapshots. Returns false if the id is unknown.
  bool delete_job(const std::string& id);
  // A graceful stop hands a running job back to the queue: running -> queued, the attempt not
  // counted in attempts (attempt, the fence, stays). False, changing nothing, unless the lease
  // holds the job.
  bool release_job(const Lease& lease);
  // Running jobs whose lease ended before now_ms (or that have none, as after an upgrade): those
  // with cancel requested become cancelled, those with attempts >= max_attempts become failed
  // with error "abandoned after N attempts (its worker stopped renewing its lease)", the others
  // go back to the queue keeping their checkpoint and attempts.
  Rescued rescue_expired(std::int64_t now_ms, std::int64_t max_attempts);
  // A sweep and all its child jobs (queued, sweep_id set, no idempotency key of their own), in one
  // transaction. Idempotency as for create_job, on the sweep.
  CreateSweepOutcome create_sweep(const Sweep& sweep, const std::vector<Job>& children);
  std::optional<Sweep> get_sweep(const std::string& id);
  std::optional<Sweep> get_sweep_by_key(const std::string& idempotency_key);
  SweepPage list_sweeps(std::int64_t limit, std::optional<std::int64_t> before_seq);  // newest first
  std::vector<Job> sweep_children(const std::string& sweep_id);                       // in creation order
  // Cancels the queued children at once and flags the running ones; returns the running ones' ids.
  std::vector<std::string> request_sweep_cancel(const std::string& sweep_id, std::int64_t now_ms);

  // An onset study with the children of its first round (rounds = 1), in one transaction, as
  // create_sweep.
  CreateOnsetOutcome create_onset(const Onset& onset, const std::vector<Job>& children);
  std::optional<Onset> get_onset(const std::string& id);
  std::optional<Onset> get_onset_by_key(const std::string& idempotency_key);
  OnsetPage list_onsets(std::int64_t limit, std::optional<std::int64_t> before_seq);  // newest first
  std::vector<Job> onset_children(const std::string& onset_id);                       // in creation order
  // The ids of the studies that have neither stopped nor been cancelled.
  std::vector<std::string> unfinished_onsets();
  // Compare-and-set: writes the round (history, children, finished state; rounds + 1 when
  // there are children) only if
  // the study still has round.after_rounds rounds, has not stopped and has no cancel requested.
  // False, writing nothing, otherwise: another node decided the round first, or it was cancelled.
  bool advance_onset(const std::string& onset_id, const OnsetRound& round, std::int64_t now_ms);
  // As request_sweep_cancel, for a study's children.
  std::vector<std::string> request_onset_cancel(const std::string& onset_id, std::int64_t now_ms);

  // Replaces the job's checkpoint; false, writing nothing, unless the lease holds the job.
  // finish_job removes it. claim_next keeps the snapshots of a job that has one, so that its run
  // can resume.
  bool save_checkpoint(const Lease& lease, std::int64_t period, std::span<const std::byte> data);
  std::optional<Checkpoint> load_checkpoint(const std::string& id);
  bool delete_snapshots_from(const Lease& lease, std::int64_t first_index);

  std::map<JobState, std::int64_t> count_by_state();  // every state, zero included
  std::int64_t queue_depth();                         // queued jobs

  // Waits up to `timeout` for a job to be queued by any process (PostgreSQL LISTEN/NOTIFY);
  // false on timeout, and always after the timeout on SQLite, which has no such channel.
  bool wait_for_queued(std::chrono::milliseconds timeout);
  std::chrono::milliseconds idle_poll() const;  // how often idle workers look unprompted

 private:
  template <class Fn>
  auto write(Fn&& fn);
  template <class Fn>
  auto read(Fn&& fn);
  // A write of the lease's worker: fn runs only if the lease still holds the job (locked
  // against a concurrent rescue until the commit). False when it does not.
  template <class Fn>
  bool fenced(const Lease& lease, Fn&& fn);

  std::unique_ptr<Database> db_;
};

}  // namespace grainflow::store
