#include "store/job_store.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <filesystem>
#include <limits>

namespace grainflow::store {

namespace {

// In the order of the JobState enumerators.
constexpr std::array<std::string_view, 5> kStateNames = {"queued", "running", "succeeded", "failed", "cancelled"};

// Step i takes the schema from user_version i to i + 1. Released steps are never edited: a
// change to the schema is a new step appended here.
constexpr std::array<std::string_view, 4> kSqliteMigrations = {
    R"sql(
CREATE TABLE jobs (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  params_json TEXT NOT NULL,
  idempotency_key TEXT UNIQUE,
  request_fingerprint TEXT NOT NULL,
  progress REAL NOT NULL CHECK (progress BETWEEN 0 AND 1),
  periods_done INTEGER NOT NULL,
  periods_total INTEGER NOT NULL,
  created_at_ms INTEGER NOT NULL,
  started_at_ms INTEGER,
  finished_at_ms INTEGER,
  error TEXT,
  attempts INTEGER NOT NULL,
  cancel_requested INTEGER NOT NULL CHECK (cancel_requested IN (0, 1)),
  result_json TEXT
) STRICT;
CREATE INDEX jobs_by_state ON jobs (state, seq);

-- Arrays live in their own tables so that listing jobs never reads them.
CREATE TABLE job_arrays (
  job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  name TEXT NOT NULL,
  shape TEXT NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (job_id, name)
) STRICT;

CREATE TABLE job_snapshots (
  job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  period INTEGER NOT NULL,
  time REAL NOT NULL,
  bottom_y REAL NOT NULL,
  particles INTEGER NOT NULL,
  kind TEXT NOT NULL,
  shape TEXT NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (job_id, idx)
) STRICT;
)sql",
    R"sql(
-- A sweep is a set of child jobs created together; its state and table are
-- derived from its children.
CREATE TABLE sweeps (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  spec_json TEXT NOT NULL,
  idempotency_key TEXT UNIQUE,
  request_fingerprint TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL,
  cancel_requested INTEGER NOT NULL CHECK (cancel_requested IN (0, 1))
) STRICT;
ALTER TABLE jobs ADD COLUMN sweep_id TEXT REFERENCES sweeps (id) ON DELETE CASCADE;
CREATE INDEX jobs_by_sweep ON jobs (sweep_id, seq);

-- The latest checkpoint of a running job: an opaque blob the runner resumes from.
CREATE TABLE job_checkpoints (
  job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  period INTEGER NOT NULL,
  data BLOB NOT NULL
) STRICT;
)sql",
    R"sql(
-- Leases: the claim that holds a running job, and until when. attempt is the fencing token
-- (every claim increments it); a running job without a lease (from before this step) counts
-- as expired.
ALTER TABLE jobs ADD COLUMN attempt INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN worker_id TEXT;
ALTER TABLE jobs ADD COLUMN lease_until_ms INTEGER;
UPDATE jobs SET attempt = attempts;
)sql",
    R"sql(
-- Adaptive onset studies (api/onsets.hpp): their children are jobs, created round by round;
-- rounds counts the rounds created and is what advance_onset compares and sets.
CREATE TABLE onsets (
  seq INTEGER PRIMARY KEY,
  id TEXT NOT NULL UNIQUE,
  spec_json TEXT NOT NULL,
  idempotency_key TEXT UNIQUE,
  request_fingerprint TEXT NOT NULL,
  created_at_ms INTEGER NOT NULL,
  cancel_requested INTEGER NOT NULL CHECK (cancel_requested IN (0, 1)),
  rounds INTEGER NOT NULL,
  history_json TEXT NOT NULL,
  finished_state TEXT CHECK (finished_state IN ('succeeded', 'failed')),
  finished_at_ms INTEGER
) STRICT;
ALTER TABLE jobs ADD COLUMN onset_id TEXT REFERENCES onsets (id) ON DELETE CASCADE;
CREATE INDEX jobs_by_onset ON jobs (onset_id, seq);
)sql",
};

// The same schema on PostgreSQL (which started at the third SQLite step), with the same
// rule: append steps, never edit a released one.
constexpr std::array<std::string_view, 2> kPostgresMigrations = {
    R"sql(
CREATE TABLE sweeps (
  seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text NOT NULL UNIQUE,
  spec_json text NOT NULL,
  idempotency_key text UNIQUE,
  request_fingerprint text NOT NULL,
  created_at_ms bigint NOT NULL,
  cancel_requested bigint NOT NULL CHECK (cancel_requested IN (0, 1))
);
CREATE TABLE jobs (
  seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text NOT NULL UNIQUE,
  state text NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  params_json text NOT NULL,
  idempotency_key text UNIQUE,
  request_fingerprint text NOT NULL,
  progress double precision NOT NULL CHECK (progress BETWEEN 0 AND 1),
  periods_done bigint NOT NULL,
  periods_total bigint NOT NULL,
  created_at_ms bigint NOT NULL,
  started_at_ms bigint,
  finished_at_ms bigint,
  error text,
  attempts bigint NOT NULL,
  cancel_requested bigint NOT NULL CHECK (cancel_requested IN (0, 1)),
  result_json text,
  sweep_id text REFERENCES sweeps (id) ON DELETE CASCADE,
  attempt bigint NOT NULL DEFAULT 0,
  worker_id text,
  lease_until_ms bigint
);
CREATE INDEX jobs_by_state ON jobs (state, seq);
CREATE INDEX jobs_by_sweep ON jobs (sweep_id, seq);
CREATE TABLE job_arrays (
  job_id text NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  name text NOT NULL,
  shape text NOT NULL,
  data bytea NOT NULL,
  PRIMARY KEY (job_id, name)
);
CREATE TABLE job_snapshots (
  job_id text NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  idx bigint NOT NULL,
  period bigint NOT NULL,
  time double precision NOT NULL,
  bottom_y double precision NOT NULL,
  particles bigint NOT NULL,
  kind text NOT NULL,
  shape text NOT NULL,
  data bytea NOT NULL,
  PRIMARY KEY (job_id, idx)
);
CREATE TABLE job_checkpoints (
  job_id text PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  period bigint NOT NULL,
  data bytea NOT NULL
);
)sql",
    R"sql(
CREATE TABLE onsets (
  seq bigint GENERATED ALWAYS AS IDENTITY PRIMARY KEY,
  id text NOT NULL UNIQUE,
  spec_json text NOT NULL,
  idempotency_key text UNIQUE,
  request_fingerprint text NOT NULL,
  created_at_ms bigint NOT NULL,
  cancel_requested bigint NOT NULL CHECK (cancel_requested IN (0, 1)),
  rounds bigint NOT NULL,
  history_json text NOT NULL,
  finished_state text CHECK (finished_state IN ('succeeded', 'failed')),
  finished_at_ms bigint
);
ALTER TABLE jobs ADD COLUMN onset_id text REFERENCES onsets (id) ON DELETE CASCADE;
CREATE INDEX jobs_by_onset ON jobs (onset_id, seq);
)sql",
};

constexpr std::string_view kJobColumns =
    "seq, id, state, params_json, idempotency_key, request_fingerprint, progress, periods_done, "
    "periods_total, created_at_ms, started_at_ms, finished_at_ms, error, attempts, "
    "cancel_requested, result_json, sweep_id, attempt, worker_id, lease_until_ms, onset_id";

std::string select_jobs(std::string_view tail) {
  return std::string("SELECT ").append(kJobColumns).append(" FROM jobs ").append(tail);
}

Job job_from_row(const Row& st) {
  Job job;
  job.seq = st.column_int64(0);
  job.id = st.column_text(1);
  std::string state = st.column_text(2);
  std::optional<JobState> parsed = parse_job_state(state);
  if (!parsed) throw Error(SQLITE_CORRUPT, "unknown job state '" + state + "' in job " + job.id);
  job.state = *parsed;
  job.params_json = st.column_text(3);
  job.idempotency_key = st.column_optional_text(4);
  job.request_fingerprint = st.column_text(5);
  job.progress = st.column_double(6);
  job.periods_done = st.column_int64(7);
  job.periods_total = st.column_int64(8);
  job.created_at_ms = st.column_int64(9);
  job.started_at_ms = st.column_optional_int64(10);
  job.finished_at_ms = st.column_optional_int64(11);
  job.error = st.column_optional_text(12);
  job.attempts = st.column_int64(13);
  job.cancel_requested = st.column_int64(14) != 0;
  job.result_json = st.column_optional_text(15);
  job.sweep_id = st.column_optional_text(16);
  job.attempt = st.column_int64(17);
  job.worker_id = st.column_optional_text(18);
  job.lease_until_ms = st.column_optional_int64(19);
  job.onset_id = st.column_optional_text(20);
  return job;
}

// `condition` is a fixed SQL condition with one parameter, ?1.
std::optional<Job> find_job(Session& db, std::string_view condition, const std::string& value) {
  const Result r = db.run(select_jobs(std::string("WHERE ").append(condition)), value);
  if (r.rows.empty()) return std::nullopt;
  return job_from_row(r.rows[0]);
}

// nullopt when a dimension is negative or the product overflows.
std::optional<std::int64_t> element_count(const std::vector<std::int64_t>& shape) {
  std::int64_t count = 1;
  for (std::int64_t dim : shape) {
    if (dim < 0 || (dim != 0 && count > std::numeric_limits<std::int64_t>::max() / dim)) {
      return std::nullopt;
    }
    count *= dim;
  }
  return count;
}

// Rejects an array whose shape does not match its data, so that every stored array decodes.
std::string shape_text(const DoubleArray& array) {
  if (element_count(array.shape) != static_cast<std::int64_t>(array.data.size())) {
    throw std::invalid_argument("array shape does not match its " + std::to_string(array.data.size()) + " values");
  }
  std::string text;
  for (std::size_t i = 0; i < array.shape.size(); ++i) {
    if (i > 0) text += ',';
    text += std::to_string(array.shape[i]);
  }
  return text;
}

DoubleArray array_from_row(const Row& st, int shape_column, int data_column) {
  const std::string text = st.column_text(shape_column);
  const auto corrupt = [&] { return Error(SQLITE_CORRUPT, "stored array with shape '" + text + "' does not decode"); };
  DoubleArray array;
  for (std::size_t pos = 0; !text.empty() && pos <= text.size();) {
    std::size_t end = std::min(text.find(',', pos), text.size());
    std::int64_t dim = 0;
    auto [ptr, ec] = std::from_chars(text.data() + pos, text.data() + end, dim);
    if (ec != std::errc() || ptr != text.data() + end) throw corrupt();
    array.shape.push_back(dim);
    pos = end + 1;
  }
  array.data = st.column_doubles(data_column);
  if (element_count(array.shape) != static_cast<std::int64_t>(array.data.size())) throw corrupt();
  return array;
}

constexpr std::string_view kSnapshotMetaColumns = "idx, period, time, bottom_y, particles, kind";

SnapshotMeta snapshot_meta_from_row(const Row& st) {
  return SnapshotMeta{st.column_int64(0),  st.column_int64(1), st.column_double(2),
                      st.column_double(3), st.column_int64(4), st.column_text(5)};
}

void insert_job(Session& db, const Job& job) {
  db.run(
      "INSERT INTO jobs (id, state, params_json, idempotency_key, request_fingerprint, progress, "
      "periods_done, periods_total, created_at_ms, attempts, cancel_requested, sweep_id, onset_id) "
      "VALUES (?1, 'queued', ?2, ?3, ?4, 0, 0, ?5, ?6, 0, 0, ?7, ?8)",
      job.id, job.params_json, job.idempotency_key, job.request_fingerprint, job.periods_total, job.created_at_ms,
      job.sweep_id, job.onset_id);
}

constexpr std::string_view kSweepColumns =
    "seq, id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested";

Sweep sweep_from_row(const Row& st) {
  return Sweep{st.column_int64(0), st.column_text(1),  st.column_text(2),      st.column_optional_text(3),
               st.column_text(4),  st.column_int64(5), st.column_int64(6) != 0};
}

std::optional<Sweep> find_sweep(Session& db, std::string_view condition, const std::string& value) {
  const Result r =
      db.run(std::string("SELECT ").append(kSweepColumns).append(" FROM sweeps WHERE ").append(condition), value);
  if (r.rows.empty()) return std::nullopt;
  return sweep_from_row(r.rows[0]);
}

constexpr std::string_view kOnsetColumns =
    "seq, id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested, rounds, "
    "history_json, finished_state, finished_at_ms";

Onset onset_from_row(const Row& st) {
  return Onset{st.column_int64(0), st.column_text(1),          st.column_text(2),           st.column_optional_text(3),
               st.column_text(4),  st.column_int64(5),         st.column_int64(6) != 0,     st.column_int64(7),
               st.column_text(8),  st.column_optional_text(9), st.column_optional_int64(10)};
}

std::optional<Onset> find_onset(Session& db, std::string_view condition, const std::string& value) {
  const Result r =
      db.run(std::string("SELECT ").append(kOnsetColumns).append(" FROM onsets WHERE ").append(condition), value);
  if (r.rows.empty()) return std::nullopt;
  return onset_from_row(r.rows[0]);
}

// One page, newest first, of the limit + 1 rows read: the extra row tells that there is another.
template <class Item, class Page>
Page page_of(const Result& r, std::int64_t limit, Item (*from_row)(const Row&), std::vector<Item> Page::*items) {
  Page page;
  std::vector<Item>& out = page.*items;
  for (const Row& row : r.rows) {
    if (static_cast<std::int64_t>(out.size()) == limit) {
      page.next_before_seq = out.back().seq;
      break;
    }
    out.push_back(from_row(row));
  }
  return page;
}

// The sweep or study created before under the same idempotency key, if any; throws
// IdempotencyConflict when it was made by another request.
template <class T>
std::optional<T> same_request(std::optional<T> existing, const std::string& key, const std::string& fingerprint,
                              const char* what) {
  if (existing && existing->request_fingerprint != fingerprint)
    throw IdempotencyConflict("idempotency key '" + key + "' was already used for " + what + " " + existing->id +
                              " with a different request");
  return existing;
}

// Queued children of a sweep or study, without idempotency keys of their own.
void insert_children(Session& s, const std::vector<Job>& children, std::optional<std::string> Job::*parent,
                     const std::string& id) {
  for (Job child : children) {
    child.*parent = id;
    child.idempotency_key.reset();
    insert_job(s, child);
  }
}

// A sweep's or study's children; `parent` is the fixed column "sweep_id" or "onset_id".
std::vector<Job> children_of(Session& s, std::string_view parent, const std::string& id) {
  std::vector<Job> jobs;
  for (const Row& row : s.run(select_jobs(std::string("WHERE ").append(parent).append(" = ?1 ORDER BY seq")), id).rows)
    jobs.push_back(job_from_row(row));
  return jobs;
}

// Cancels the queued children at once and flags the running ones; their ids.
std::vector<std::string> cancel_children(Session& s, std::string_view parent, const std::string& id,
                                         std::int64_t now_ms) {
  s.run(std::string("UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at_ms = ?1 WHERE ")
            .append(parent)
            .append(" = ?2 AND state = 'queued'"),
        now_ms, id);
  std::vector<std::string> running;
  for (const Row& row : s.run(std::string("UPDATE jobs SET cancel_requested = 1 WHERE ")
                                  .append(parent)
                                  .append(" = ?1 AND state = 'running' RETURNING id"),
                              id)
                            .rows)
    running.push_back(row.column_text(0));
  return running;
}

// The row lock a claim or a fenced write takes so that concurrent transactions (PostgreSQL)
// skip or wait for each other; SQLite runs one write transaction at a time and needs none.
std::string_view lock_clause(Dialect d, bool skip_locked) {
  if (d == Dialect::sqlite) return "";
  return skip_locked ? " FOR UPDATE SKIP LOCKED" : " FOR UPDATE";
}

std::unique_ptr<Database> open_and_migrate(const std::string& db) {
  std::unique_ptr<Database> database = open_database(db);
  if (database->dialect() == Dialect::sqlite) database->migrate(kSqliteMigrations);
  else database->migrate(kPostgresMigrations);
  return database;
}

}  // namespace

std::string_view to_string(JobState state) { return kStateNames[static_cast<std::size_t>(state)]; }

std::optional<JobState> parse_job_state(std::string_view text) {
  for (std::size_t i = 0; i < kStateNames.size(); ++i) {
    if (kStateNames[i] == text) return static_cast<JobState>(i);
  }
  return std::nullopt;
}

bool is_terminal(JobState state) {
  return state == JobState::succeeded || state == JobState::failed || state == JobState::cancelled;
}

JobStore::JobStore(const std::string& db) : db_(open_and_migrate(db)) {}

template <class Fn>
auto JobStore::write(Fn&& fn) {
  using R = std::invoke_result_t<Fn&, Session&>;
  if constexpr (std::is_void_v<R>) {
    db_->transaction([&](Session& s) { fn(s); });
  } else {
    std::optional<R> out;
    db_->transaction([&](Session& s) { out.emplace(fn(s)); });
    return std::move(*out);
  }
}

template <class Fn>
auto JobStore::read(Fn&& fn) {
  std::optional<std::invoke_result_t<Fn&, Session&>> out;
  db_->read([&](Session& s) { out.emplace(fn(s)); });
  return std::move(*out);
}

template <class Fn>
bool JobStore::fenced(const Lease& lease, Fn&& fn) {
  const std::string holds = std::string("SELECT 1 FROM jobs WHERE id = ?1 AND state = 'running' AND attempt = ?2")
                                .append(lock_clause(db_->dialect(), false));
  return write([&](Session& s) {
    if (s.run(holds, lease.job_id, lease.attempt).rows.empty()) return false;
    fn(s);
    return true;
  });
}

CreateOutcome JobStore::create_job(const Job& job) {
  return write([&](Session& s) -> CreateOutcome {
    if (job.idempotency_key)
      if (std::optional<Job> existing = same_request(find_job(s, "idempotency_key = ?1", *job.idempotency_key),
                                                     *job.idempotency_key, job.request_fingerprint, "job"))
        return {std::move(*existing), false};
    insert_job(s, job);
    db_->notify_queued(s);
    return {*find_job(s, "id = ?1", job.id), true};
  });
}

std::optional<Job> JobStore::get_job(const std::string& id) {
  return read([&](Session& s) { return find_job(s, "id = ?1", id); });
}

std::optional<Job> JobStore::get_job_by_key(const std::string& idempotency_key) {
  return read([&](Session& s) { return find_job(s, "idempotency_key = ?1", idempotency_key); });
}

JobPage JobStore::list_jobs(std::optional<JobState> state, std::int64_t limit, std::optional<std::int64_t> before_seq) {
  if (limit < 1) throw std::invalid_argument("list_jobs: limit must be at least 1");
  const std::int64_t before = before_seq.value_or(std::numeric_limits<std::int64_t>::max());
  return read([&](Session& s) {
    // One row past the page tells whether there is another page.
    const Result r = state ? s.run(select_jobs("WHERE state = ?1 AND seq < ?2 ORDER BY seq DESC LIMIT ?3"),
                                   to_string(*state), before, limit + 1)
                           : s.run(select_jobs("WHERE seq < ?1 ORDER BY seq DESC LIMIT ?2"), before, limit + 1);
    return page_of(r, limit, job_from_row, &JobPage::jobs);
  });
}

std::optional<Job> JobStore::claim_next(std::int64_t now_ms, std::string_view worker_id, std::int64_t lease_ms) {
  if (lease_ms < 1) throw std::invalid_argument("claim_next: lease_ms must be at least 1");
  // One statement picks and marks the job; on PostgreSQL concurrent claimers skip each other's
  // locked rows instead of waiting for them.
  const std::string claim =
      std::string(
          "UPDATE jobs SET state = 'running', started_at_ms = ?1, attempts = attempts + 1, attempt = attempt + 1, "
          "worker_id = ?2, lease_until_ms = ?3, progress = 0, periods_done = 0 "
          "WHERE seq = (SELECT seq FROM jobs WHERE state = 'queued' AND cancel_requested = 0 ORDER BY seq LIMIT 1")
          .append(lock_clause(db_->dialect(), true))
          .append(") RETURNING ")
          .append(kJobColumns);
  // An idle worker asks every second and, on SQLite, holds the writer while it waits for the
  // lock: with the full busy timeout a submission behind it would wait that long on top of its
  // own (9 s instead of 5 s, issue 12). So a claim waits only briefly.
  constexpr std::chrono::milliseconds claim_lock_wait{100};
  std::optional<Job> claimed;
  db_->brief_transaction(
      [&](Session& s) {
        const Result r = s.run(claim, now_ms, worker_id, now_ms + lease_ms);
        if (r.rows.empty()) return;
        Job job = job_from_row(r.rows[0]);
        s.run("DELETE FROM job_arrays WHERE job_id = ?1", job.id);
        // A job with a checkpoint resumes from it and keeps the snapshots taken before it; the runner
        // removes the later ones.
        s.run(
            "DELETE FROM job_snapshots WHERE job_id = ?1 "
            "AND NOT EXISTS (SELECT 1 FROM job_checkpoints WHERE job_id = ?1)",
            job.id);
        claimed = std::move(job);
      },
      claim_lock_wait);
  return claimed;
}

Renewal JobStore::renew_lease(const Lease& lease, std::int64_t now_ms, std::int64_t lease_ms) {
  return write([&](Session& s) {
    const Result r = s.run(
        "UPDATE jobs SET lease_until_ms = ?1 WHERE id = ?2 AND state = 'running' AND attempt = ?3 "
        "RETURNING cancel_requested",
        now_ms + lease_ms, lease.job_id, lease.attempt);
    if (r.rows.empty()) return Renewal::lost;
    return r.rows[0].column_int64(0) != 0 ? Renewal::cancel_requested : Renewal::held;
  });
}

Renewal JobStore::update_progress(const Lease& lease, double progress, std::int64_t periods_done,
                                  std::int64_t periods_total, std::int64_t now_ms, std::int64_t lease_ms) {
  return write([&](Session& s) {
    const Result r = s.run(
        "UPDATE jobs SET progress = ?1, periods_done = ?2, periods_total = ?3, lease_until_ms = ?4 "
        "WHERE id = ?5 AND state = 'running' AND attempt = ?6 RETURNING cancel_requested",
        progress, periods_done, periods_total, now_ms + lease_ms, lease.job_id, lease.attempt);
    if (r.rows.empty()) return Renewal::lost;
    return r.rows[0].column_int64(0) != 0 ? Renewal::cancel_requested : Renewal::held;
  });
}

std::optional<Job> JobStore::request_cancel(const std::string& id, std::int64_t now_ms) {
  return write([&](Session& s) {
    s.run(
        "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at_ms = ?1 "
        "WHERE id = ?2 AND state = 'queued'",
        now_ms, id);
    s.run("UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND state = 'running'", id);
    return find_job(s, "id = ?1", id);
  });
}

bool JobStore::is_cancel_requested(const std::string& id) {
  return read([&](Session& s) {
    const Result r = s.run("SELECT cancel_requested FROM jobs WHERE id = ?1", id);
    return r.rows.empty() || r.rows[0].column_int64(0) != 0;
  });
}

bool JobStore::add_snapshot(const Lease& lease, const Snapshot& snapshot) {
  const std::string shape = shape_text(snapshot.state);
  const SnapshotMeta& m = snapshot.meta;
  return fenced(lease, [&](Session& s) {
    s.run(
        "INSERT INTO job_snapshots (job_id, idx, period, time, bottom_y, particles, kind, shape, data) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
        lease.job_id, m.index, m.period, m.time, m.bottom_y, m.particles, m.kind, shape,
        std::span<const double>(snapshot.state.data));
  });
}

bool JobStore::finish_job(const Lease& lease, JobState final_state, std::int64_t now_ms,
                          const std::optional<std::string>& result_json, const std::optional<std::string>& error,
                          const std::vector<std::pair<std::string, DoubleArray>>& arrays) {
  if (!is_terminal(final_state)) {
    throw std::invalid_argument("finish_job: " + std::string(to_string(final_state)) + " is not a terminal state");
  }
  const bool succeeded = final_state == JobState::succeeded;
  std::vector<std::string> shapes;  // validated before anything is written
  if (succeeded) {
    for (const auto& [name, array] : arrays) shapes.push_back(shape_text(array));
  }
  return fenced(lease, [&](Session& s) {
    s.run(
        "UPDATE jobs SET state = ?1, finished_at_ms = ?2, result_json = ?3, error = ?4, "
        "progress = CASE WHEN ?1 = 'succeeded' THEN 1.0 ELSE progress END, lease_until_ms = NULL "
        "WHERE id = ?5",
        to_string(final_state), now_ms, succeeded ? result_json : std::nullopt,
        final_state == JobState::failed ? error : std::nullopt, lease.job_id);
    for (std::size_t i = 0; i < shapes.size(); ++i) {
      s.run("INSERT INTO job_arrays (job_id, name, shape, data) VALUES (?1, ?2, ?3, ?4)", lease.job_id, arrays[i].first,
            shapes[i], std::span<const double>(arrays[i].second.data));
    }
    s.run("DELETE FROM job_checkpoints WHERE job_id = ?1", lease.job_id);
  });
}

std::optional<DoubleArray> JobStore::get_array(const std::string& id, const std::string& name) {
  return read([&](Session& s) -> std::optional<DoubleArray> {
    const Result r = s.run("SELECT shape, data FROM job_arrays WHERE job_id = ?1 AND name = ?2", id, name);
    if (r.rows.empty()) return std::nullopt;
    return array_from_row(r.rows[0], 0, 1);
  });
}

std::vector<SnapshotMeta> JobStore::list_snapshots(const std::string& id) {
  return read([&](Session& s) {
    const Result r = s.run(std::string("SELECT ")
                               .append(kSnapshotMetaColumns)
                               .append(" FROM job_snapshots WHERE job_id = ?1 ORDER BY idx"),
                           id);
    std::vector<SnapshotMeta> metas;
    for (const Row& row : r.rows) metas.push_back(snapshot_meta_from_row(row));
    return metas;
  });
}

std::optional<Snapshot> JobStore::get_snapshot(const std::string& id, std::int64_t index) {
  return read([&](Session& s) -> std::optional<Snapshot> {
    const Result r = s.run(std::string("SELECT ")
                               .append(kSnapshotMetaColumns)
                               .append(", shape, data FROM job_snapshots WHERE job_id = ?1 AND idx = ?2"),
                           id, index);
    if (r.rows.empty()) return std::nullopt;
    return Snapshot{snapshot_meta_from_row(r.rows[0]), array_from_row(r.rows[0], 6, 7)};
  });
}

bool JobStore::delete_job(const std::string& id) {
  return write([&](Session& s) { return s.run("DELETE FROM jobs WHERE id = ?1", id).changes > 0; });
}

bool JobStore::release_job(const Lease& lease) {
  return write([&](Session& s) {
    const bool released =
        s.run(
             "UPDATE jobs SET state = 'queued', started_at_ms = NULL, progress = 0, periods_done = 0, "
             "attempts = attempts - 1, lease_until_ms = NULL WHERE id = ?1 AND state = 'running' AND attempt = ?2",
             lease.job_id, lease.attempt)
            .changes == 1;
    if (released) db_->notify_queued(s);
    return released;
  });
}

Rescued JobStore::rescue_expired(std::int64_t now_ms, std::int64_t max_attempts) {
  if (max_attempts < 1) throw std::invalid_argument("rescue_expired: max_attempts must be >= 1");
  constexpr std::string_view expired = "state = 'running' AND (lease_until_ms IS NULL OR lease_until_ms < ?1)";
  return write([&](Session& s) {
    Rescued rescued;
    // Requeued, a cancel-requested job would never be claimed again: finish the cancel instead.
    rescued.cancelled =
        s.run(std::string("UPDATE jobs SET state = 'cancelled', finished_at_ms = ?1, lease_until_ms = NULL WHERE ")
                  .append(expired)
                  .append(" AND cancel_requested = 1"),
              now_ms)
            .changes;
    rescued.failed = s.run(std::string("UPDATE jobs SET state = 'failed', finished_at_ms = ?1, lease_until_ms = NULL, "
                                       "error = 'abandoned after ' || attempts || "
                                       "' attempts (its worker stopped renewing its lease)' WHERE ")
                               .append(expired)
                               .append(" AND attempts >= ?2"),
                           now_ms, max_attempts)
                         .changes;
    rescued.requeued = s.run(std::string("UPDATE jobs SET state = 'queued', started_at_ms = NULL, progress = 0, "
                                         "periods_done = 0, lease_until_ms = NULL WHERE ")
                                 .append(expired),
                             now_ms)
                           .changes;
    if (rescued.cancelled + rescued.failed > 0) {
      s.run(
          "DELETE FROM job_checkpoints WHERE job_id IN "
          "(SELECT id FROM jobs WHERE state IN ('failed', 'cancelled'))");
    }
    if (rescued.requeued > 0) db_->notify_queued(s);
    return rescued;
  });
}

CreateSweepOutcome JobStore::create_sweep(const Sweep& sweep, const std::vector<Job>& children) {
  return write([&](Session& s) -> CreateSweepOutcome {
    if (sweep.idempotency_key)
      if (std::optional<Sweep> existing = same_request(find_sweep(s, "idempotency_key = ?1", *sweep.idempotency_key),
                                                       *sweep.idempotency_key, sweep.request_fingerprint, "sweep"))
        return {std::move(*existing), false};
    s.run(
        "INSERT INTO sweeps (id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested) "
        "VALUES (?1, ?2, ?3, ?4, ?5, 0)",
        sweep.id, sweep.spec_json, sweep.idempotency_key, sweep.request_fingerprint, sweep.created_at_ms);
    insert_children(s, children, &Job::sweep_id, sweep.id);
    if (!children.empty()) db_->notify_queued(s);
    return {*find_sweep(s, "id = ?1", sweep.id), true};
  });
}

std::optional<Sweep> JobStore::get_sweep(const std::string& id) {
  return read([&](Session& s) { return find_sweep(s, "id = ?1", id); });
}

std::optional<Sweep> JobStore::get_sweep_by_key(const std::string& idempotency_key) {
  return read([&](Session& s) { return find_sweep(s, "idempotency_key = ?1", idempotency_key); });
}

SweepPage JobStore::list_sweeps(std::int64_t limit, std::optional<std::int64_t> before_seq) {
  if (limit < 1) throw std::invalid_argument("list_sweeps: limit must be at least 1");
  const std::int64_t before = before_seq.value_or(std::numeric_limits<std::int64_t>::max());
  return read([&](Session& s) {
    const Result r = s.run(
        std::string("SELECT ").append(kSweepColumns).append(" FROM sweeps WHERE seq < ?1 ORDER BY seq DESC LIMIT ?2"),
        before, limit + 1);
    return page_of(r, limit, sweep_from_row, &SweepPage::sweeps);
  });
}

std::vector<Job> JobStore::sweep_children(const std::string& sweep_id) {
  return read([&](Session& s) { return children_of(s, "sweep_id", sweep_id); });
}

std::vector<std::string> JobStore::request_sweep_cancel(const std::string& sweep_id, std::int64_t now_ms) {
  return write([&](Session& s) {
    s.run("UPDATE sweeps SET cancel_requested = 1 WHERE id = ?1", sweep_id);
    return cancel_children(s, "sweep_id", sweep_id, now_ms);
  });
}

CreateOnsetOutcome JobStore::create_onset(const Onset& onset, const std::vector<Job>& children) {
  return write([&](Session& s) -> CreateOnsetOutcome {
    if (onset.idempotency_key)
      if (std::optional<Onset> existing =
              same_request(find_onset(s, "idempotency_key = ?1", *onset.idempotency_key), *onset.idempotency_key,
                           onset.request_fingerprint, "onset study"))
        return {std::move(*existing), false};
    s.run(
        "INSERT INTO onsets (id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested, "
        "rounds, history_json) VALUES (?1, ?2, ?3, ?4, ?5, 0, 1, '[]')",
        onset.id, onset.spec_json, onset.idempotency_key, onset.request_fingerprint, onset.created_at_ms);
    insert_children(s, children, &Job::onset_id, onset.id);
    if (!children.empty()) db_->notify_queued(s);
    return {*find_onset(s, "id = ?1", onset.id), true};
  });
}

std::optional<Onset> JobStore::get_onset(const std::string& id) {
  return read([&](Session& s) { return find_onset(s, "id = ?1", id); });
}

std::optional<Onset> JobStore::get_onset_by_key(const std::string& idempotency_key) {
  return read([&](Session& s) { return find_onset(s, "idempotency_key = ?1", idempotency_key); });
}

OnsetPage JobStore::list_onsets(std::int64_t limit, std::optional<std::int64_t> before_seq) {
  if (limit < 1) throw std::invalid_argument("list_onsets: limit must be at least 1");
  const std::int64_t before = before_seq.value_or(std::numeric_limits<std::int64_t>::max());
  return read([&](Session& s) {
    const Result r = s.run(
        std::string("SELECT ").append(kOnsetColumns).append(" FROM onsets WHERE seq < ?1 ORDER BY seq DESC LIMIT ?2"),
        before, limit + 1);
    return page_of(r, limit, onset_from_row, &OnsetPage::onsets);
  });
}

std::vector<Job> JobStore::onset_children(const std::string& onset_id) {
  return read([&](Session& s) { return children_of(s, "onset_id", onset_id); });
}

std::vector<std::string> JobStore::unfinished_onsets() {
  return read([&](Session& s) {
    std::vector<std::string> ids;
    for (const Row& row :
         s.run("SELECT id FROM onsets WHERE finished_state IS NULL AND cancel_requested = 0 ORDER BY seq").rows)
      ids.push_back(row.column_text(0));
    return ids;
  });
}

bool JobStore::advance_onset(const std::string& onset_id, const OnsetRound& round, std::int64_t now_ms) {
  return write([&](Session& s) {
    const bool won =
        s.run(
             "UPDATE onsets SET rounds = rounds + ?1, history_json = ?2, finished_state = ?3, finished_at_ms = ?4 "
             "WHERE id = ?5 AND rounds = ?6 AND finished_state IS NULL AND cancel_requested = 0",
             std::int64_t(round.children.empty() ? 0 : 1), round.history_json, round.finished_state,
             round.finished_state ? std::optional<std::int64_t>(now_ms) : std::nullopt, onset_id, round.after_rounds)
            .changes == 1;
    if (!won) return false;
    insert_children(s, round.children, &Job::onset_id, onset_id);
    if (!round.children.empty()) db_->notify_queued(s);
    return true;
  });
}

std::vector<std::string> JobStore::request_onset_cancel(const std::string& onset_id, std::int64_t now_ms) {
  return write([&](Session& s) {
    s.run("UPDATE onsets SET cancel_requested = 1 WHERE id = ?1", onset_id);
    return cancel_children(s, "onset_id", onset_id, now_ms);
  });
}

bool JobStore::save_checkpoint(const Lease& lease, std::int64_t period, std::span<const std::byte> data) {
  return fenced(lease, [&](Session& s) {
    s.run(
        "INSERT INTO job_checkpoints (job_id, period, data) VALUES (?1, ?2, ?3) "
        "ON CONFLICT (job_id) DO UPDATE SET period = excluded.period, data = excluded.data",
        lease.job_id, period, data);
  });
}

std::optional<Checkpoint> JobStore::load_checkpoint(const std::string& id) {
  return read([&](Session& s) -> std::optional<Checkpoint> {
    const Result r = s.run("SELECT period, data FROM job_checkpoints WHERE job_id = ?1", id);
    if (r.rows.empty()) return std::nullopt;
    const std::span<const std::byte> blob = r.rows[0].column_blob(1);
    return Checkpoint{r.rows[0].column_int64(0), std::vector<std::byte>(blob.begin(), blob.end())};
  });
}

bool JobStore::delete_snapshots_from(const Lease& lease, std::int64_t first_index) {
  return fenced(lease, [&](Session& s) {
    s.run("DELETE FROM job_snapshots WHERE job_id = ?1 AND idx >= ?2", lease.job_id, first_index);
  });
}

std::map<JobState, std::int64_t> JobStore::count_by_state() {
  return read([&](Session& s) {
    std::map<JobState, std::int64_t> counts;
    for (std::size_t i = 0; i < kStateNames.size(); ++i) counts[static_cast<JobState>(i)] = 0;
    for (const Row& row : s.run("SELECT state, count(*) FROM jobs GROUP BY state").rows) {
      if (std::optional<JobState> state = parse_job_state(row.column_text(0))) counts[*state] = row.column_int64(1);
    }
    return counts;
  });
}

std::int64_t JobStore::queue_depth() {
  return read(
      [&](Session& s) { return s.run("SELECT count(*) FROM jobs WHERE state = 'queued'").rows[0].column_int64(0); });
}

bool JobStore::wait_for_queued(std::chrono::milliseconds timeout) { return db_->wait_for_queued(timeout); }

std::chrono::milliseconds JobStore::idle_poll() const { return db_->idle_poll(); }

}  // namespace grainflow::store
