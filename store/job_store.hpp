// SQLite persistence of jobs, their results, named arrays (flow fields) and snapshots.
// JSON documents are opaque text here; this layer knows SQLite and the standard library only.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "store/sqlite.hpp"

namespace grainflow::store {

enum class JobState { queued, running, succeeded, failed, cancelled };
std::string_view to_string(JobState state);
std::optional<JobState> parse_job_state(std::string_view text);  // "queued", "running", ...
bool is_terminal(JobState state);                                 // succeeded, failed, cancelled

struct Job {
  std::string id;                      // chosen by caller (opaque text)
  std::int64_t seq = 0;                // insertion order; set by create_job
  JobState state = JobState::queued;
  std::string params_json;             // opaque JSON text
  std::optional<std::string> idempotency_key;
  std::string request_fingerprint;     // opaque (hash of request body) for idempotency comparison
  double progress = 0;                 // fraction 0..1
  std::int64_t periods_done = 0, periods_total = 0;
  std::int64_t created_at_ms = 0;      // ms since Unix epoch (caller supplies "now")
  std::optional<std::int64_t> started_at_ms, finished_at_ms;
  std::optional<std::string> error;    // message when failed
  std::int64_t attempts = 0;           // number of times a worker claimed it
  bool cancel_requested = false;
  std::optional<std::string> result_json;  // opaque JSON text when succeeded
  std::optional<std::string> sweep_id;     // the sweep that created it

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
struct Snapshot {
  SnapshotMeta meta;
  DoubleArray state;  // particles x 4 (x, y, vx, vy)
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

// A running job's state, opaque to the store, and the period it was taken at.
struct Checkpoint {
  std::int64_t period;
  std::vector<std::byte> data;
};

struct JobPage {
  std::vector<Job> jobs;
  std::optional<std::int64_t> next_before_seq;  // pass as before_seq to get the next page
};

// Thread-safe: share one JobStore between all threads. Writes go through one connection behind a
// mutex, each in a BEGIN IMMEDIATE transaction. Reads use a pool of read connections that grows to
// the number of threads reading at once, so in WAL mode they never wait for the writer.
// Failures of SQLite throw store::Error; invalid arguments throw std::invalid_argument.
class JobStore {
 public:
  // Opens or creates the database, switches it to WAL and migrates the schema. Throws Error with
  // the path and the reason when the file is not a database, is read-only, is locked, or has a
  // schema newer than this program knows.
  explicit JobStore(const std::string& path);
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
  JobPage list_jobs(std::optional<JobState> state, std::int64_t limit,
                    std::optional<std::int64_t> before_seq);
  // Atomically takes the oldest queued job that has not had cancel requested: state=running,
  // started_at=now, attempts+1, progress and periods_done reset to 0, and any arrays or snapshots
  // left from an earlier attempt deleted. Returns nullopt when none.
  std::optional<Job> claim_next(std::int64_t now_ms);
  // No effect unless the job is running.
  void update_progress(const std::string& id, double progress, std::int64_t periods_done,
                       std::int64_t periods_total);
  // Best effort cancel: queued -> cancelled immediately (finished_at=now); running ->
  // cancel_requested=1 (the worker notices via is_cancel_requested and finishes it as cancelled).
  // Terminal: unchanged. Returns the job after the change, nullopt if the id is unknown.
  std::optional<Job> request_cancel(const std::string& id, std::int64_t now_ms);
  // Also true when the job no longer exists (deleted while running), so its worker stops.
  bool is_cancel_requested(const std::string& id);
  // Throws Error if the job does not exist or already has a snapshot with this index.
  void add_snapshot(const std::string& id, const Snapshot& snapshot);
  // Terminal transition of a running job in one transaction. succeeded: stores result_json and
  // the named arrays (e.g. {"flow", ...}, {"row_flow", ...}) and sets progress=1; failed: stores
  // error; cancelled: stores nothing extra. Arguments that do not belong to final_state are
  // ignored. Returns false, changing nothing, if the job is unknown or not running.
  bool finish_job(const std::string& id, JobState final_state, std::int64_t now_ms,
                  const std::optional<std::string>& result_json,
                  const std::optional<std::string>& error,
                  const std::vector<std::pair<std::string, DoubleArray>>& arrays);
  std::optional<DoubleArray> get_array(const std::string& id, const std::string& name);
  std::vector<SnapshotMeta> list_snapshots(const std::string& id);  // by index
  std::optional<Snapshot> get_snapshot(const std::string& id, std::int64_t index);
  // Removes a job with all its arrays and snapshots. Returns false if the id is unknown.
  bool delete_job(const std::string& id);
  // For start-up of a single-process service, where every running job is an orphan of the
  // previous process. Running jobs go back to queued (keeping attempts), except: those that had
  // cancel requested become cancelled, and those with attempts >= max_attempts become failed with
  // error "abandoned after N attempts (the service stopped while it ran)". Returns how many were
  // requeued.
  // A graceful stop of the service hands a running job back to the queue: running -> queued,
  // the attempt not counted. Returns false, changing nothing, unless the job is running.
  bool release_job(const std::string& id);
  std::int64_t recover_orphans(std::int64_t max_attempts, std::int64_t now_ms);
  // A sweep and all its child jobs (queued, sweep_id set, no idempotency key of their own), in one
  // transaction. Idempotency as for create_job, on the sweep.
  CreateSweepOutcome create_sweep(const Sweep& sweep, const std::vector<Job>& children);
  std::optional<Sweep> get_sweep(const std::string& id);
  std::optional<Sweep> get_sweep_by_key(const std::string& idempotency_key);
  SweepPage list_sweeps(std::int64_t limit, std::optional<std::int64_t> before_seq);  // newest first
  std::vector<Job> sweep_children(const std::string& sweep_id);  // in creation order
  // Cancels the queued children at once and flags the running ones; returns the running ones' ids.
  std::vector<std::string> request_sweep_cancel(const std::string& sweep_id, std::int64_t now_ms);

  // Replaces the job's checkpoint; ignored unless the job is running. finish_job removes it.
  // claim_next keeps the snapshots of a job that has one, so that its run can resume.
  void save_checkpoint(const std::string& id, std::int64_t period, std::span<const std::byte> data);
  std::optional<Checkpoint> load_checkpoint(const std::string& id);
  void delete_snapshots_from(const std::string& id, std::int64_t first_index);

  std::map<JobState, std::int64_t> count_by_state();  // every state, zero included
  std::int64_t queue_depth();                          // queued jobs

 private:
  template <class Read>
  auto read(Read&& read);

  std::string path_;
  std::mutex write_mutex_;
  Connection writer_;
  std::mutex readers_mutex_;
  std::vector<std::unique_ptr<Connection>> idle_readers_;
};

}  // namespace grainflow::store
