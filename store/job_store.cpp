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
constexpr std::array<std::string_view, 5> kStateNames = {"queued", "running", "succeeded",
                                                         "failed", "cancelled"};

// Step i takes the schema from user_version i to i + 1. Released steps are never edited: a
// change to the schema is a new step appended here.
constexpr std::array<std::string_view, 2> kMigrations = {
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
};

constexpr std::string_view kJobColumns =
    "seq, id, state, params_json, idempotency_key, request_fingerprint, progress, periods_done, "
    "periods_total, created_at_ms, started_at_ms, finished_at_ms, error, attempts, "
    "cancel_requested, result_json, sweep_id";

template <class... Params>
Statement query(Connection& db, std::string_view sql, const Params&... params) {
  Statement st = db.prepare(sql);
  [[maybe_unused]] int index = 0;
  (st.bind(++index, params), ...);
  return st;
}

std::string select_jobs(std::string_view tail) {
  return std::string("SELECT ").append(kJobColumns).append(" FROM jobs ").append(tail);
}

Job job_from_row(const Statement& st) {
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
  return job;
}

// `condition` is a fixed SQL condition with one parameter, ?1.
std::optional<Job> find_job(Connection& db, std::string_view condition, const std::string& value) {
  Statement st = query(db, select_jobs(std::string("WHERE ").append(condition)), value);
  if (!st.step()) return std::nullopt;
  return job_from_row(st);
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
    throw std::invalid_argument("array shape does not match its " +
                                std::to_string(array.data.size()) + " values");
  }
  std::string text;
  for (std::size_t i = 0; i < array.shape.size(); ++i) {
    if (i > 0) text += ',';
    text += std::to_string(array.shape[i]);
  }
  return text;
}

DoubleArray array_from_row(const Statement& st, int shape_column, int data_column) {
  const std::string text = st.column_text(shape_column);
  const auto corrupt = [&] {
    return Error(SQLITE_CORRUPT, "stored array with shape '" + text + "' does not decode");
  };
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

SnapshotMeta snapshot_meta_from_row(const Statement& st) {
  return SnapshotMeta{st.column_int64(0), st.column_int64(1), st.column_double(2),
                      st.column_double(3), st.column_int64(4), st.column_text(5)};
}

void migrate(Connection& db) {
  Transaction tx(db);
  std::int64_t version = 0;
  {
    Statement st = db.prepare("PRAGMA user_version");
    st.step();
    version = st.column_int64(0);
  }
  const auto latest = static_cast<std::int64_t>(kMigrations.size());
  if (version > latest) {
    throw Error(SQLITE_ERROR, "its schema version " + std::to_string(version) +
                                  " is newer than this program supports (" +
                                  std::to_string(latest) + "); use a newer grainflow");
  }
  for (std::int64_t v = version; v < latest; ++v) {
    db.exec(std::string(kMigrations[static_cast<std::size_t>(v)]));
    // PRAGMA takes no parameters; the number comes from this code, not from input.
    db.exec("PRAGMA user_version = " + std::to_string(v + 1));
  }
  tx.commit();
}

void insert_job(Connection& db, const Job& job) {
  query(db,
        "INSERT INTO jobs (id, state, params_json, idempotency_key, request_fingerprint, progress, "
        "periods_done, periods_total, created_at_ms, attempts, cancel_requested, sweep_id) "
        "VALUES (?1, 'queued', ?2, ?3, ?4, 0, 0, ?5, ?6, 0, 0, ?7)",
        job.id, job.params_json, job.idempotency_key, job.request_fingerprint, job.periods_total,
        job.created_at_ms, job.sweep_id)
      .step();
}

constexpr std::string_view kSweepColumns =
    "seq, id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested";

Sweep sweep_from_row(const Statement& st) {
  return Sweep{st.column_int64(0),          st.column_text(1),         st.column_text(2),
               st.column_optional_text(3),  st.column_text(4),         st.column_int64(5),
               st.column_int64(6) != 0};
}

std::optional<Sweep> find_sweep(Connection& db, std::string_view condition, const std::string& value) {
  Statement st = query(db, std::string("SELECT ").append(kSweepColumns).append(" FROM sweeps WHERE ").append(condition),
                       value);
  if (!st.step()) return std::nullopt;
  return sweep_from_row(st);
}

Connection open_writer(const std::string& path) {
  Connection db(path);
  try {
    if (db.read_only()) throw Error(SQLITE_READONLY, "the file is read-only");
    {
      // WAL lets readers run while the writer writes; the mode is stored in the file.
      Statement st = db.prepare("PRAGMA journal_mode = WAL");
      st.step();
      std::string mode = st.column_text(0);
      if (mode != "wal") {
        throw Error(SQLITE_ERROR, "cannot switch it to WAL journal mode (it stays '" + mode + "')");
      }
    }
    migrate(db);
  } catch (const Error& e) {
    throw Error(e.code(), "cannot open job store '" + path + "': " + e.what());
  }
  return db;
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
  return state == JobState::succeeded || state == JobState::failed ||
         state == JobState::cancelled;
}

JobStore::JobStore(const std::string& path)
    : path_(std::filesystem::absolute(path).string()), writer_(open_writer(path_)) {}

template <class Read>
auto JobStore::read(Read&& fn) {
  std::unique_ptr<Connection> db;
  {
    std::lock_guard lock(readers_mutex_);
    if (!idle_readers_.empty()) {
      db = std::move(idle_readers_.back());
      idle_readers_.pop_back();
    }
  }
  if (!db) db = std::make_unique<Connection>(path_);
  // If fn throws, this connection is closed rather than returned; the pool refills on demand.
  auto result = fn(*db);
  std::lock_guard lock(readers_mutex_);
  idle_readers_.push_back(std::move(db));
  return result;
}

CreateOutcome JobStore::create_job(const Job& job) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  if (job.idempotency_key) {
    if (std::optional<Job> existing = find_job(writer_, "idempotency_key = ?1", *job.idempotency_key)) {
      if (existing->request_fingerprint != job.request_fingerprint) {
        throw IdempotencyConflict("idempotency key '" + *job.idempotency_key +
                                  "' was already used for job " + existing->id +
                                  " with a different request");
      }
      return {std::move(*existing), false};
    }
  }
  insert_job(writer_, job);
  std::optional<Job> created = find_job(writer_, "id = ?1", job.id);
  tx.commit();
  return {std::move(*created), true};
}

std::optional<Job> JobStore::get_job(const std::string& id) {
  return read([&](Connection& db) { return find_job(db, "id = ?1", id); });
}

std::optional<Job> JobStore::get_job_by_key(const std::string& idempotency_key) {
  return read([&](Connection& db) { return find_job(db, "idempotency_key = ?1", idempotency_key); });
}

JobPage JobStore::list_jobs(std::optional<JobState> state, std::int64_t limit,
                            std::optional<std::int64_t> before_seq) {
  if (limit < 1) throw std::invalid_argument("list_jobs: limit must be at least 1");
  const std::int64_t before = before_seq.value_or(std::numeric_limits<std::int64_t>::max());
  return read([&](Connection& db) {
    // No LIMIT: rows come lazily in index order, so reading one row past the page tells whether
    // there is another page.
    Statement st =
        state ? query(db, select_jobs("WHERE state = ?1 AND seq < ?2 ORDER BY seq DESC"),
                      to_string(*state), before)
              : query(db, select_jobs("WHERE seq < ?1 ORDER BY seq DESC"), before);
    JobPage page;
    while (st.step()) {
      if (static_cast<std::int64_t>(page.jobs.size()) == limit) {
        page.next_before_seq = page.jobs.back().seq;
        break;
      }
      page.jobs.push_back(job_from_row(st));
    }
    return page;
  });
}

std::optional<Job> JobStore::claim_next(std::int64_t now_ms) {
  std::lock_guard lock(write_mutex_);
  // An idle worker asks every second and holds the write mutex while it
  // waits for the lock: with the full busy timeout, a submission behind it
  // would wait that long on top of its own (9 s instead of 5 s, issue 12).
  constexpr int claim_busy_timeout_ms = 100;
  struct ShortWait {
    Connection& c;
    explicit ShortWait(Connection& c) : c(c) { c.set_busy_timeout(claim_busy_timeout_ms); }
    ~ShortWait() { c.set_busy_timeout(busy_timeout_ms); }
  } short_wait(writer_);
  Transaction tx(writer_);
  std::string id;
  {
    Statement st = writer_.prepare(
        "SELECT id FROM jobs WHERE state = 'queued' AND cancel_requested = 0 ORDER BY seq LIMIT 1");
    if (!st.step()) return std::nullopt;
    id = st.column_text(0);
  }
  query(writer_,
        "UPDATE jobs SET state = 'running', started_at_ms = ?1, attempts = attempts + 1, "
        "progress = 0, periods_done = 0 WHERE id = ?2",
        now_ms, id)
      .step();
  query(writer_, "DELETE FROM job_arrays WHERE job_id = ?1", id).step();
  // A job with a checkpoint resumes from it and keeps the snapshots taken before it; the runner
  // removes the later ones.
  query(writer_,
        "DELETE FROM job_snapshots WHERE job_id = ?1 "
        "AND NOT EXISTS (SELECT 1 FROM job_checkpoints WHERE job_id = ?1)",
        id)
      .step();
  std::optional<Job> claimed = find_job(writer_, "id = ?1", id);
  tx.commit();
  return claimed;
}

void JobStore::update_progress(const std::string& id, double progress, std::int64_t periods_done,
                               std::int64_t periods_total) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "UPDATE jobs SET progress = ?1, periods_done = ?2, periods_total = ?3 "
        "WHERE id = ?4 AND state = 'running'",
        progress, periods_done, periods_total, id)
      .step();
  tx.commit();
}

std::optional<Job> JobStore::request_cancel(const std::string& id, std::int64_t now_ms) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at_ms = ?1 "
        "WHERE id = ?2 AND state = 'queued'",
        now_ms, id)
      .step();
  query(writer_, "UPDATE jobs SET cancel_requested = 1 WHERE id = ?1 AND state = 'running'", id)
      .step();
  std::optional<Job> job = find_job(writer_, "id = ?1", id);
  tx.commit();
  return job;
}

bool JobStore::is_cancel_requested(const std::string& id) {
  return read([&](Connection& db) {
    Statement st = query(db, "SELECT cancel_requested FROM jobs WHERE id = ?1", id);
    return !st.step() || st.column_int64(0) != 0;
  });
}

void JobStore::add_snapshot(const std::string& id, const Snapshot& snapshot) {
  const std::string shape = shape_text(snapshot.state);
  const SnapshotMeta& m = snapshot.meta;
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "INSERT INTO job_snapshots (job_id, idx, period, time, bottom_y, particles, kind, shape, "
        "data) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
        id, m.index, m.period, m.time, m.bottom_y, m.particles, m.kind, shape,
        std::span<const double>(snapshot.state.data))
      .step();
  tx.commit();
}

bool JobStore::finish_job(const std::string& id, JobState final_state, std::int64_t now_ms,
                          const std::optional<std::string>& result_json,
                          const std::optional<std::string>& error,
                          const std::vector<std::pair<std::string, DoubleArray>>& arrays) {
  if (!is_terminal(final_state)) {
    throw std::invalid_argument("finish_job: " + std::string(to_string(final_state)) +
                                " is not a terminal state");
  }
  const bool succeeded = final_state == JobState::succeeded;
  std::vector<std::string> shapes;  // validated before anything is written
  if (succeeded) {
    for (const auto& [name, array] : arrays) shapes.push_back(shape_text(array));
  }
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "UPDATE jobs SET state = ?1, finished_at_ms = ?2, result_json = ?3, error = ?4, "
        "progress = CASE WHEN ?1 = 'succeeded' THEN 1.0 ELSE progress END "
        "WHERE id = ?5 AND state = 'running'",
        to_string(final_state), now_ms, succeeded ? result_json : std::nullopt,
        final_state == JobState::failed ? error : std::nullopt, id)
      .step();
  if (writer_.changes() == 0) return false;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    query(writer_, "INSERT INTO job_arrays (job_id, name, shape, data) VALUES (?1, ?2, ?3, ?4)", id,
          arrays[i].first, shapes[i], std::span<const double>(arrays[i].second.data))
        .step();
  }
  query(writer_, "DELETE FROM job_checkpoints WHERE job_id = ?1", id).step();
  tx.commit();
  return true;
}

std::optional<DoubleArray> JobStore::get_array(const std::string& id, const std::string& name) {
  return read([&](Connection& db) -> std::optional<DoubleArray> {
    Statement st =
        query(db, "SELECT shape, data FROM job_arrays WHERE job_id = ?1 AND name = ?2", id, name);
    if (!st.step()) return std::nullopt;
    return array_from_row(st, 0, 1);
  });
}

std::vector<SnapshotMeta> JobStore::list_snapshots(const std::string& id) {
  return read([&](Connection& db) {
    Statement st = query(db,
                         std::string("SELECT ").append(kSnapshotMetaColumns)
                             .append(" FROM job_snapshots WHERE job_id = ?1 ORDER BY idx"),
                         id);
    std::vector<SnapshotMeta> metas;
    while (st.step()) metas.push_back(snapshot_meta_from_row(st));
    return metas;
  });
}

std::optional<Snapshot> JobStore::get_snapshot(const std::string& id, std::int64_t index) {
  return read([&](Connection& db) -> std::optional<Snapshot> {
    Statement st = query(db,
                         std::string("SELECT ").append(kSnapshotMetaColumns)
                             .append(", shape, data FROM job_snapshots WHERE job_id = ?1 AND idx = ?2"),
                         id, index);
    if (!st.step()) return std::nullopt;
    return Snapshot{snapshot_meta_from_row(st), array_from_row(st, 6, 7)};
  });
}

bool JobStore::delete_job(const std::string& id) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_, "DELETE FROM jobs WHERE id = ?1", id).step();
  const bool deleted = writer_.changes() > 0;
  tx.commit();
  return deleted;
}

bool JobStore::release_job(const std::string& id) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "UPDATE jobs SET state = 'queued', started_at_ms = NULL, progress = 0, periods_done = 0, "
        "attempts = attempts - 1 WHERE id = ?1 AND state = 'running'",
        id)
      .step();
  const bool released = writer_.changes() == 1;
  tx.commit();
  return released;
}

std::int64_t JobStore::recover_orphans(std::int64_t max_attempts, std::int64_t now_ms) {
  if (max_attempts < 1) throw std::invalid_argument("recover_orphans: max_attempts must be >= 1");
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  // Requeued, a cancel-requested job would never be claimed again: finish the cancel instead.
  query(writer_,
        "UPDATE jobs SET state = 'cancelled', finished_at_ms = ?1 "
        "WHERE state = 'running' AND cancel_requested = 1",
        now_ms)
      .step();
  query(writer_,
        "UPDATE jobs SET state = 'failed', finished_at_ms = ?1, "
        "error = 'abandoned after ' || attempts || ' attempts (the service stopped while it ran)' "
        "WHERE state = 'running' AND attempts >= ?2",
        now_ms, max_attempts)
      .step();
  query(writer_,
        "UPDATE jobs SET state = 'queued', started_at_ms = NULL, progress = 0, periods_done = 0 "
        "WHERE state = 'running'")
      .step();
  const std::int64_t requeued = writer_.changes();
  tx.commit();
  return requeued;
}

CreateSweepOutcome JobStore::create_sweep(const Sweep& sweep, const std::vector<Job>& children) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  if (sweep.idempotency_key) {
    if (std::optional<Sweep> existing = find_sweep(writer_, "idempotency_key = ?1", *sweep.idempotency_key)) {
      if (existing->request_fingerprint != sweep.request_fingerprint) {
        throw IdempotencyConflict("idempotency key '" + *sweep.idempotency_key + "' was already used for sweep " +
                                  existing->id + " with a different request");
      }
      return {std::move(*existing), false};
    }
  }
  query(writer_,
        "INSERT INTO sweeps (id, spec_json, idempotency_key, request_fingerprint, created_at_ms, cancel_requested) "
        "VALUES (?1, ?2, ?3, ?4, ?5, 0)",
        sweep.id, sweep.spec_json, sweep.idempotency_key, sweep.request_fingerprint, sweep.created_at_ms)
      .step();
  for (Job child : children) {
    child.sweep_id = sweep.id;
    child.idempotency_key.reset();
    insert_job(writer_, child);
  }
  std::optional<Sweep> created = find_sweep(writer_, "id = ?1", sweep.id);
  tx.commit();
  return {std::move(*created), true};
}

std::optional<Sweep> JobStore::get_sweep(const std::string& id) {
  return read([&](Connection& db) { return find_sweep(db, "id = ?1", id); });
}

std::optional<Sweep> JobStore::get_sweep_by_key(const std::string& idempotency_key) {
  return read([&](Connection& db) { return find_sweep(db, "idempotency_key = ?1", idempotency_key); });
}

SweepPage JobStore::list_sweeps(std::int64_t limit, std::optional<std::int64_t> before_seq) {
  if (limit < 1) throw std::invalid_argument("list_sweeps: limit must be at least 1");
  const std::int64_t before = before_seq.value_or(std::numeric_limits<std::int64_t>::max());
  return read([&](Connection& db) {
    Statement st = query(db,
                         std::string("SELECT ").append(kSweepColumns).append(
                             " FROM sweeps WHERE seq < ?1 ORDER BY seq DESC"),
                         before);
    SweepPage page;
    while (st.step()) {
      if (static_cast<std::int64_t>(page.sweeps.size()) == limit) {
        page.next_before_seq = page.sweeps.back().seq;
        break;
      }
      page.sweeps.push_back(sweep_from_row(st));
    }
    return page;
  });
}

std::vector<Job> JobStore::sweep_children(const std::string& sweep_id) {
  return read([&](Connection& db) {
    Statement st = query(db, select_jobs("WHERE sweep_id = ?1 ORDER BY seq"), sweep_id);
    std::vector<Job> jobs;
    while (st.step()) jobs.push_back(job_from_row(st));
    return jobs;
  });
}

std::vector<std::string> JobStore::request_sweep_cancel(const std::string& sweep_id, std::int64_t now_ms) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_, "UPDATE sweeps SET cancel_requested = 1 WHERE id = ?1", sweep_id).step();
  query(writer_,
        "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at_ms = ?1 "
        "WHERE sweep_id = ?2 AND state = 'queued'",
        now_ms, sweep_id)
      .step();
  query(writer_, "UPDATE jobs SET cancel_requested = 1 WHERE sweep_id = ?1 AND state = 'running'", sweep_id).step();
  std::vector<std::string> running;
  {
    Statement st = query(writer_, "SELECT id FROM jobs WHERE sweep_id = ?1 AND state = 'running'", sweep_id);
    while (st.step()) running.push_back(st.column_text(0));
  }
  tx.commit();
  return running;
}

void JobStore::save_checkpoint(const std::string& id, std::int64_t period, std::span<const std::byte> data) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_,
        "INSERT INTO job_checkpoints (job_id, period, data) SELECT ?1, ?2, ?3 "
        "WHERE EXISTS (SELECT 1 FROM jobs WHERE id = ?1 AND state = 'running') "
        "ON CONFLICT (job_id) DO UPDATE SET period = excluded.period, data = excluded.data",
        id, period, data)
      .step();
  tx.commit();
}

std::optional<Checkpoint> JobStore::load_checkpoint(const std::string& id) {
  return read([&](Connection& db) -> std::optional<Checkpoint> {
    Statement st = query(db, "SELECT period, data FROM job_checkpoints WHERE job_id = ?1", id);
    if (!st.step()) return std::nullopt;
    const std::span<const std::byte> blob = st.column_blob(1);
    return Checkpoint{st.column_int64(0), std::vector<std::byte>(blob.begin(), blob.end())};
  });
}

void JobStore::delete_snapshots_from(const std::string& id, std::int64_t first_index) {
  std::lock_guard lock(write_mutex_);
  Transaction tx(writer_);
  query(writer_, "DELETE FROM job_snapshots WHERE job_id = ?1 AND idx >= ?2", id, first_index).step();
  tx.commit();
}

std::map<JobState, std::int64_t> JobStore::count_by_state() {
  return read([&](Connection& db) {
    std::map<JobState, std::int64_t> counts;
    for (std::size_t i = 0; i < kStateNames.size(); ++i) counts[static_cast<JobState>(i)] = 0;
    Statement st = db.prepare("SELECT state, count(*) FROM jobs GROUP BY state");
    while (st.step()) {
      if (std::optional<JobState> state = parse_job_state(st.column_text(0))) {
        counts[*state] = st.column_int64(1);
      }
    }
    return counts;
  });
}

std::int64_t JobStore::queue_depth() {
  return read([&](Connection& db) {
    Statement st = db.prepare("SELECT count(*) FROM jobs WHERE state = 'queued'");
    st.step();
    return st.column_int64(0);
  });
}

}  // namespace grainflow::store
