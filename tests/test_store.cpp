#include <doctest/doctest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdlib>
#include <cmath>
#include <fstream>
#include <limits>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "store/job_store.hpp"
#include "store/sqlite.hpp"
#include "temp_dir.hpp"

using namespace grainflow::store;
using grainflow::test::TempDir;

namespace {

// The database a test case runs on: a fresh SQLite file, or with GRAINFLOW_TEST_POSTGRES set
// (tools/with_postgres.sh), a fresh database on that PostgreSQL server. The same cases run on
// both; those of the "sqlite" suite look at SQLite's own files and run on it alone.
class TestDb {
 public:
  TestDb() {
    if (!std::getenv("GRAINFLOW_TEST_POSTGRES")) return;
    static std::atomic<int> counter{0};
    name_ = "grainflow_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++);
    admin("CREATE DATABASE " + name_);
  }
  ~TestDb() {
    if (!name_.empty()) admin("DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  }
  TestDb(const TestDb&) = delete;
  TestDb& operator=(const TestDb&) = delete;
  // PGHOST, PGPORT, PGUSER and PGPASSWORD (set by pg_virtualenv) fill in what the URI leaves out.
  std::string uri() const { return name_.empty() ? dir_.file("jobs.db") : "postgresql:///" + name_; }

 private:
  // On the server's default database, as the environment names it.
  static void admin(const std::string& sql) {
    PGconn* c = PQconnectdb("");
    REQUIRE_MESSAGE(PQstatus(c) == CONNECTION_OK, PQerrorMessage(c));
    PGresult* r = PQexec(c, sql.c_str());
    const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    const std::string error = PQerrorMessage(c);
    PQclear(r);
    PQfinish(c);
    REQUIRE_MESSAGE(ok, error);
  }

  TempDir dir_;
  std::string name_;
};

Job new_job(const std::string& id, std::optional<std::string> key = std::nullopt, std::string fingerprint = "fp") {
  Job job;
  job.id = id;
  job.params_json = R"({"job":")" + id + R"("})";
  job.idempotency_key = std::move(key);
  job.request_fingerprint = std::move(fingerprint);
  job.periods_total = 40;
  job.created_at_ms = 1'700'000'000'000;
  return job;
}

// A claim that must succeed, as the lease its writes name.
Lease claim(JobStore& store, std::int64_t now_ms, std::int64_t lease_ms = kDefaultLeaseMs) {
  std::optional<Job> job = store.claim_next(now_ms, "test", lease_ms);
  REQUIRE(job);
  return lease_of(*job);
}

std::int64_t query_int(const std::string& path, const std::string& sql) {
  Connection db(path);
  Statement st = db.prepare(sql);
  REQUIRE(st.step());
  return st.column_int64(0);
}

std::vector<std::string> ids(const std::vector<Job>& jobs) {
  std::vector<std::string> out;
  for (const Job& job : jobs) out.push_back(job.id);
  return out;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
  });
}

// Values whose bits a lossy encoding would change.
std::vector<double> awkward_doubles(std::size_t n) {
  const double specials[] = {0.1,
                             -0.0,
                             std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max(),
                             -std::numeric_limits<double>::infinity(),
                             std::bit_cast<double>(std::uint64_t{0x7ff8'0000'dead'beef}),  // NaN
                             1.0 / 3.0,
                             -123456.789e-300};
  std::vector<double> values(n);
  for (std::size_t i = 0; i < n; ++i) values[i] = specials[i % std::size(specials)];
  return values;
}

}  // namespace

TEST_CASE("migrations from an empty file set user_version 4 and reopening is a no-op" * doctest::test_suite("sqlite")) {
  TestDb db;
  const std::string path = db.uri();
  std::string schema_before;
  {
    JobStore store(path);
    store.create_job(new_job("a"));
  }
  CHECK(query_int(path, "PRAGMA user_version") == 4);
  {
    Connection db(path);
    Statement st = db.prepare("PRAGMA journal_mode");
    REQUIRE(st.step());
    CHECK(st.column_text(0) == "wal");
  }
  const auto schema = [&] {
    Connection db(path);
    Statement st = db.prepare("SELECT group_concat(sql, ';') FROM sqlite_schema");
    REQUIRE(st.step());
    return st.column_text(0);
  };
  schema_before = schema();
  CHECK(schema_before.find("STRICT") != std::string::npos);
  {
    JobStore store(path);
    CHECK(store.get_job("a").has_value());
  }
  CHECK(query_int(path, "PRAGMA user_version") == 4);
  CHECK(schema() == schema_before);
  CHECK(query_int(path, "SELECT count(*) FROM jobs") == 1);
}

TEST_CASE("a database with a newer user_version than the code knows is refused" * doctest::test_suite("sqlite")) {
  TempDir dir;
  const std::string path = dir.file("future.db");
  Connection(path).exec("PRAGMA user_version = 5");
  try {
    JobStore store(path);
    FAIL("opening a newer schema succeeded");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("newer") != std::string::npos);
    CHECK(std::string(e.what()).find(path) != std::string::npos);
  }
  CHECK(query_int(path, "PRAGMA user_version") == 5);
}

TEST_CASE("create_job and get_job round-trip every field") {
  TestDb db;
  JobStore store(db.uri());

  Job input = new_job("job-ü-1", "key-1", "sha256:abc");
  input.params_json = "{\"text\": \"quotes ' \\\" and\\nnewline\", \"n\": 3}";
  // Fields that belong to the job's life, not its request: create_job must not take them.
  input.seq = 99;
  input.state = JobState::running;
  input.progress = 0.5;
  input.periods_done = 7;
  input.started_at_ms = 5;
  input.finished_at_ms = 6;
  input.error = "no";
  input.attempts = 3;
  input.cancel_requested = true;
  input.result_json = "{}";

  CreateOutcome outcome = store.create_job(input);
  CHECK(outcome.created);
  const Job& job = outcome.job;
  CHECK(job.id == input.id);
  CHECK(job.seq >= 1);
  CHECK(job.seq != 99);
  CHECK(job.state == JobState::queued);
  CHECK(job.params_json == input.params_json);
  CHECK(job.idempotency_key == input.idempotency_key);
  CHECK(job.request_fingerprint == input.request_fingerprint);
  CHECK(job.progress == 0);
  CHECK(job.periods_done == 0);
  CHECK(job.periods_total == input.periods_total);
  CHECK(job.created_at_ms == input.created_at_ms);
  CHECK(job.started_at_ms == std::nullopt);
  CHECK(job.finished_at_ms == std::nullopt);
  CHECK(job.error == std::nullopt);
  CHECK(job.attempts == 0);
  CHECK(job.cancel_requested == false);
  CHECK(job.result_json == std::nullopt);

  std::optional<Job> fetched = store.get_job(input.id);
  REQUIRE(fetched);
  CHECK(*fetched == job);

  Job keyless = new_job("job-2");
  keyless.params_json = "";
  keyless.request_fingerprint = "";
  CreateOutcome second = store.create_job(keyless);
  CHECK(second.job.seq > job.seq);
  CHECK(second.job.idempotency_key == std::nullopt);
  CHECK(second.job.params_json.empty());
  CHECK(store.get_job("job-2") == second.job);

  CHECK(store.get_job("missing") == std::nullopt);
}

TEST_CASE("a duplicate job id throws store::Error") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("same"));
  try {
    store.create_job(new_job("same"));
    FAIL("duplicate id accepted");
  } catch (const Error& e) {
    CHECK(e.code() == SQLITE_CONSTRAINT);
  }
}

TEST_CASE("the same idempotency key and fingerprint return the existing job") {
  TestDb db;
  JobStore store(db.uri());
  CreateOutcome first = store.create_job(new_job("a", "key", "fp-1"));
  CreateOutcome again = store.create_job(new_job("b", "key", "fp-1"));
  CHECK(first.created);
  CHECK_FALSE(again.created);
  CHECK(again.job == first.job);
  CHECK(store.get_job("b") == std::nullopt);
  CHECK(store.queue_depth() == 1);
}

TEST_CASE("get_job_by_key finds a job by its idempotency key") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a", "key-a"));
  store.create_job(new_job("b"));
  CHECK(store.get_job_by_key("key-a")->id == "a");
  CHECK_FALSE(store.get_job_by_key("key-b"));
}

TEST_CASE("the same idempotency key with a different fingerprint throws IdempotencyConflict") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a", "key", "fp-1"));
  CHECK_THROWS_AS(store.create_job(new_job("b", "key", "fp-2")), IdempotencyConflict);
  CHECK(store.get_job("b") == std::nullopt);
  CHECK(store.queue_depth() == 1);
  // Without a key there is nothing to compare.
  CHECK(store.create_job(new_job("c", std::nullopt, "fp-1")).created);
}

TEST_CASE("list_jobs returns newest first and filters by state") {
  TestDb db;
  JobStore store(db.uri());
  for (const char* id : {"a", "b", "c", "d"}) store.create_job(new_job(id));
  store.claim_next(10);  // a
  store.claim_next(10);  // b

  JobPage all = store.list_jobs(std::nullopt, 10, std::nullopt);
  CHECK(ids(all.jobs) == std::vector<std::string>{"d", "c", "b", "a"});
  CHECK(all.next_before_seq == std::nullopt);

  CHECK(ids(store.list_jobs(JobState::running, 10, std::nullopt).jobs) == std::vector<std::string>{"b", "a"});
  CHECK(ids(store.list_jobs(JobState::queued, 10, std::nullopt).jobs) == std::vector<std::string>{"d", "c"});
  CHECK(store.list_jobs(JobState::failed, 10, std::nullopt).jobs.empty());
  CHECK_THROWS_AS(store.list_jobs(std::nullopt, 0, std::nullopt), std::invalid_argument);
}

TEST_CASE("list_jobs pages via next_before_seq cover every row exactly once") {
  TestDb db;
  JobStore store(db.uri());
  constexpr int kJobs = 23;
  for (int i = 0; i < kJobs; ++i) store.create_job(new_job("job-" + std::to_string(i)));
  for (int i = 0; i < 8; ++i) store.claim_next(10);  // job-0 .. job-7 running

  const auto collect = [&](std::optional<JobState> state, std::int64_t page_size) {
    std::vector<Job> seen;
    std::optional<std::int64_t> before;
    int pages = 0;
    do {
      JobPage page = store.list_jobs(state, page_size, before);
      CHECK(static_cast<std::int64_t>(page.jobs.size()) <= page_size);
      if (page.next_before_seq) CHECK(static_cast<std::int64_t>(page.jobs.size()) == page_size);
      seen.insert(seen.end(), page.jobs.begin(), page.jobs.end());
      before = page.next_before_seq;
      ++pages;
    } while (before);
    return std::pair{seen, pages};
  };

  auto [all, pages] = collect(std::nullopt, 5);
  CHECK(pages == 5);
  REQUIRE(all.size() == kJobs);
  for (std::size_t i = 0; i < all.size(); ++i) {
    CHECK(all[i].id == "job-" + std::to_string(kJobs - 1 - static_cast<int>(i)));
  }

  auto [queued, queued_pages] = collect(JobState::queued, 5);
  CHECK(queued_pages == 3);
  CHECK(queued.size() == kJobs - 8);
  const std::vector<std::string> queued_ids = ids(queued);
  CHECK(std::set<std::string>(queued_ids.begin(), queued_ids.end()).size() == queued_ids.size());

  // An exact multiple of the page size ends without an empty extra page.
  auto [running, running_pages] = collect(JobState::running, 4);
  CHECK(running_pages == 2);
  CHECK(running.size() == 8);
}

TEST_CASE("claim_next takes the oldest queued job and marks it running") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("first"));
  store.create_job(new_job("second"));

  std::optional<Job> claimed = store.claim_next(5000);
  REQUIRE(claimed);
  CHECK(claimed->id == "first");
  CHECK(claimed->state == JobState::running);
  CHECK(claimed->started_at_ms == 5000);
  CHECK(claimed->attempts == 1);
  CHECK(claimed->progress == 0);
  CHECK(store.get_job("first") == claimed);
  CHECK(store.get_job("second")->state == JobState::queued);
  CHECK(store.claim_next(5001)->id == "second");
}

TEST_CASE("claim_next returns nullopt when no job is queued") {
  TestDb db;
  JobStore store(db.uri());
  CHECK(store.claim_next(1) == std::nullopt);
  store.create_job(new_job("only"));
  CHECK(store.claim_next(1).has_value());
  CHECK(store.claim_next(2) == std::nullopt);
}

TEST_CASE("claim_next skips jobs with cancel requested" * doctest::test_suite("sqlite")) {
  TempDir dir;
  const std::string path = dir.file("jobs.db");
  JobStore store(path);
  store.create_job(new_job("flagged"));
  store.create_job(new_job("cancelled"));
  store.create_job(new_job("ready"));
  // The API never leaves a queued job flagged; set the flag directly to exercise the guard.
  Connection(path).exec("UPDATE jobs SET cancel_requested = 1 WHERE id = 'flagged'");
  store.request_cancel("cancelled", 10);

  CHECK(store.claim_next(20)->id == "ready");
  CHECK(store.claim_next(21) == std::nullopt);
}

TEST_CASE("update_progress records the progress of a running job only") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("run"));
  store.create_job(new_job("wait"));
  const Lease run = claim(store, 1);

  CHECK(store.update_progress(run, 0.25, 10, 40, 2, 1000) == Renewal::held);
  Job job = *store.get_job("run");
  CHECK(job.progress == 0.25);
  CHECK(job.periods_done == 10);
  CHECK(job.periods_total == 40);
  CHECK(job.lease_until_ms == 1002);  // renewed: now + lease

  CHECK(store.update_progress({"wait", 0}, 0.5, 20, 40, 2, 1000) == Renewal::lost);
  CHECK(store.get_job("wait")->progress == 0);
  CHECK_THROWS_AS(store.update_progress(run, 1.5, 60, 40, 3, 1000), Error);
}

TEST_CASE("request_cancel of a queued job cancels it at once") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("q"));
  std::optional<Job> job = store.request_cancel("q", 777);
  REQUIRE(job);
  CHECK(job->state == JobState::cancelled);
  CHECK(job->finished_at_ms == 777);
  CHECK(job->cancel_requested);
  CHECK(store.get_job("q") == job);
  CHECK(store.queue_depth() == 0);
}

TEST_CASE("request_cancel of a running job flags it for its worker") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("r"));
  const Lease r = claim(store, 1);
  CHECK_FALSE(store.is_cancel_requested("r"));
  CHECK(store.renew_lease(r, 2, 1000) == Renewal::held);

  std::optional<Job> job = store.request_cancel("r", 50);
  REQUIRE(job);
  CHECK(job->state == JobState::running);
  CHECK(job->cancel_requested);
  CHECK(job->finished_at_ms == std::nullopt);
  CHECK(store.is_cancel_requested("r"));
  CHECK(store.renew_lease(r, 51, 1000) == Renewal::cancel_requested);

  CHECK(store.finish_job(r, JobState::cancelled, 60, std::nullopt, std::nullopt, {}));
  Job done = *store.get_job("r");
  CHECK(done.state == JobState::cancelled);
  CHECK(done.finished_at_ms == 60);
  CHECK(done.result_json == std::nullopt);
  CHECK(done.error == std::nullopt);
}

TEST_CASE("request_cancel leaves a terminal job unchanged and ignores unknown ids") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("done"));
  store.finish_job(claim(store, 1), JobState::succeeded, 2, "{\"ok\":true}", std::nullopt, {});
  Job before = *store.get_job("done");

  CHECK(store.request_cancel("done", 3) == before);
  CHECK(store.get_job("done") == before);
  CHECK(store.request_cancel("nope", 3) == std::nullopt);
  CHECK(store.is_cancel_requested("nope"));  // a deleted job's worker must stop
}

TEST_CASE("finish_job success stores the result and arrays bit-exactly with their shape") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("s"));
  const Lease s = claim(store, 100);
  store.update_progress(s, 0.9, 36, 40, 101, 1000);

  const DoubleArray flow{{3, 4}, awkward_doubles(12)};
  const DoubleArray row_flow{{5}, awkward_doubles(5)};
  const DoubleArray empty{{0, 4}, {}};
  const std::vector<std::pair<std::string, DoubleArray>> arrays = {
      {"flow", flow}, {"row_flow", row_flow}, {"empty", empty}};
  CHECK(store.finish_job(s, JobState::succeeded, 200, "{\"mass\": 1.5}", "ignored", arrays));

  Job job = *store.get_job("s");
  CHECK(job.state == JobState::succeeded);
  CHECK(job.progress == 1);
  CHECK(job.finished_at_ms == 200);
  CHECK(job.result_json == "{\"mass\": 1.5}");
  CHECK(job.error == std::nullopt);

  for (const auto& [name, expected] : arrays) {
    CAPTURE(name);
    std::optional<DoubleArray> got = store.get_array("s", name);
    REQUIRE(got);
    CHECK(got->shape == expected.shape);
    CHECK(same_bits(got->data, expected.data));
  }
  CHECK(store.get_array("s", "missing") == std::nullopt);
  CHECK(std::isnan(store.get_array("s", "flow")->data[5]));
}

TEST_CASE("finish_job failure stores the error and nothing else") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("f"));
  const Lease f = claim(store, 100);
  store.update_progress(f, 0.5, 20, 40, 101, 1000);
  CHECK(store.finish_job(f, JobState::failed, 300, "{}", "particles escaped the vessel",
                         {{"flow", DoubleArray{{1}, {1.0}}}}));

  Job job = *store.get_job("f");
  CHECK(job.state == JobState::failed);
  CHECK(job.error == "particles escaped the vessel");
  CHECK(job.result_json == std::nullopt);
  CHECK(job.progress == 0.5);
  CHECK(job.finished_at_ms == 300);
  CHECK(store.get_array("f", "flow") == std::nullopt);
}

TEST_CASE("finish_job changes nothing unless the job is running") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("queued"));
  CHECK_FALSE(store.finish_job({"queued", 0}, JobState::succeeded, 1, "{}", std::nullopt, {}));
  CHECK(store.get_job("queued")->state == JobState::queued);
  CHECK_FALSE(store.finish_job({"unknown", 1}, JobState::failed, 1, std::nullopt, "x", {}));
  const Lease queued = claim(store, 1);
  CHECK_THROWS_AS(store.finish_job(queued, JobState::running, 1, std::nullopt, std::nullopt, {}),
                  std::invalid_argument);
}

TEST_CASE("finish_job rejects an array whose shape does not match its data") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("s"));
  CHECK_THROWS_AS(store.finish_job(claim(store, 1), JobState::succeeded, 2, "{}", std::nullopt,
                                   {{"flow", DoubleArray{{2, 2}, {1, 2, 3}}}}),
                  std::invalid_argument);
  CHECK(store.get_job("s")->state == JobState::running);
}

TEST_CASE("snapshots round-trip through add, list and get") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("s"));
  const Lease s = claim(store, 1);

  std::vector<Snapshot> added;
  for (std::int64_t i = 0; i < 3; ++i) {
    const std::int64_t particles = 10 + i;
    Snapshot snapshot{{i, i * 5, 0.125 * static_cast<double>(i), -0.3 - static_cast<double>(i), particles,
                       i == 2 ? "final" : "periodic"},
                      {{particles, 4}, awkward_doubles(static_cast<std::size_t>(particles * 4))}};
    CHECK(store.add_snapshot(s, snapshot));
    added.push_back(snapshot);
  }

  std::vector<SnapshotMeta> metas = store.list_snapshots("s");
  REQUIRE(metas.size() == 3);
  for (std::size_t i = 0; i < metas.size(); ++i) CHECK(metas[i] == added[i].meta);

  std::optional<Snapshot> got = store.get_snapshot("s", 1);
  REQUIRE(got);
  CHECK(got->meta == added[1].meta);
  CHECK(got->state.shape == std::vector<std::int64_t>{11, 4});
  CHECK(same_bits(got->state.data, added[1].state.data));

  CHECK(store.get_snapshot("s", 7) == std::nullopt);
  CHECK(store.list_snapshots("other").empty());
  CHECK_THROWS_AS(store.add_snapshot(s, added[0]), Error);    // index already taken
  CHECK_FALSE(store.add_snapshot({"unknown", 1}, added[0]));  // no such job
}

TEST_CASE("a snapshot keeps a radius per particle beside the 4-column rows written before sizes") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("s"));
  const Lease s = claim(store, 1);
  // Three disks of three sizes (x, y, vx, vy, radius), and an old row of two disks without radii.
  const Snapshot sized{
      {1, 0, 0.5, 0, 3, "sample"},
      {{3, std::int64_t(snapshot_columns)}, {0.5, 1, 0, 0, 0.45, 2, 1, 0, 0, 0.5, 3.5, 1, 0, 0, 0.55}}};
  const Snapshot old{{0, -1, 0, -0.1, 2, "settled"}, {{2, 4}, {0.5, 1, 0, 0, 2, 1, 0, 0}}};
  REQUIRE(store.add_snapshot(s, old));
  REQUIRE(store.add_snapshot(s, sized));

  const std::optional<Snapshot> got = store.get_snapshot("s", 1);
  REQUIRE(got);
  CHECK(got->state.shape == std::vector<std::int64_t>{3, 5});
  CHECK(same_bits(got->state.data, sized.state.data));
  const std::optional<Snapshot> got_old = store.get_snapshot("s", 0);
  REQUIRE(got_old);
  CHECK(got_old->state.shape == std::vector<std::int64_t>{2, 4});
  CHECK(same_bits(got_old->state.data, old.state.data));
}

TEST_CASE("delete_job removes the job with its arrays and snapshots") {
  TestDb db;
  const std::string path = db.uri();
  JobStore store(path);
  store.create_job(new_job("gone"));
  store.create_job(new_job("kept"));
  for (int i = 0; i < 2; ++i) {
    const Lease lease = claim(store, 1);
    store.add_snapshot(lease, {{0, 0, 0, 0, 1, "periodic"}, {{1, 4}, {1, 2, 3, 4}}});
    store.finish_job(lease, JobState::succeeded, 2, "{}", std::nullopt, {{"flow", DoubleArray{{1}, {1}}}});
  }

  CHECK(store.delete_job("gone"));
  CHECK(store.get_job("gone") == std::nullopt);
  CHECK(store.get_array("gone", "flow") == std::nullopt);
  CHECK(store.list_snapshots("gone").empty());

  CHECK(store.get_array("kept", "flow").has_value());
  CHECK(store.list_snapshots("kept").size() == 1);
  CHECK_FALSE(store.delete_job("gone"));
}

TEST_CASE("claim_next marks the job with the worker, the attempt and the lease's end") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a"));
  const Job job = *store.claim_next(1000, "host-1:42/0", 30'000);
  CHECK(job.worker_id == "host-1:42/0");
  CHECK(job.attempt == 1);
  CHECK(job.attempts == 1);
  CHECK(job.lease_until_ms == 31'000);
  CHECK(store.get_job("a") == job);
}

TEST_CASE("rescue_expired requeues expired leases only and fails jobs at max_attempts") {
  TestDb db;
  JobStore store(db.uri());
  constexpr std::int64_t kMaxAttempts = 2, kLease = 100;
  for (const char* id : {"a", "b", "c"}) store.create_job(new_job(id));
  const Lease a = lease_of(*store.claim_next(10, "w1", kLease));  // lease ends at 110
  store.claim_next(50, "w2", kLease);                             // b, lease ends at 150
  store.add_snapshot(a, {{0, 0, 0, 0, 1, "periodic"}, {{1, 4}, {1, 2, 3, 4}}});

  CHECK(store.rescue_expired(110, kMaxAttempts).total() == 0);  // a's lease holds up to its end
  const Rescued first = store.rescue_expired(120, kMaxAttempts);
  CHECK(first.requeued == 1);
  CHECK(first.total() == 1);
  Job rescued = *store.get_job("a");
  CHECK(rescued.state == JobState::queued);
  CHECK(rescued.attempts == 1);
  CHECK(rescued.started_at_ms == std::nullopt);
  CHECK(rescued.lease_until_ms == std::nullopt);
  CHECK(store.get_job("b")->state == JobState::running);

  const Job again = *store.claim_next(130, "w3", kLease);
  CHECK(again.id == "a");
  CHECK(again.attempt == 2);
  CHECK(again.worker_id == "w3");
  CHECK(store.list_snapshots("a").empty());  // left from the first attempt, which had no checkpoint

  // Nobody renews: a at its second attempt fails, b at its first goes back to the queue.
  const Rescued second = store.rescue_expired(1000, kMaxAttempts);
  CHECK(second.failed == 1);
  CHECK(second.requeued == 1);
  const Job failed = *store.get_job("a");
  CHECK(failed.state == JobState::failed);
  CHECK(failed.error == "abandoned after 2 attempts (its worker stopped renewing its lease)");
  CHECK(failed.finished_at_ms == 1000);
  CHECK(store.get_job("b")->state == JobState::queued);
  CHECK(store.get_job("c")->state == JobState::queued);
  CHECK(store.rescue_expired(2000, kMaxAttempts).total() == 0);
}

TEST_CASE("a renewed lease is not rescued") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a"));
  const Lease a = claim(store, 0, 100);
  for (std::int64_t now = 50; now <= 500; now += 50) {
    CHECK(store.update_progress(a, 0.1, 1, 40, now, 100) == Renewal::held);
    CHECK(store.rescue_expired(now + 60, 3).total() == 0);
  }
  CHECK(store.get_job("a")->state == JobState::running);
}

TEST_CASE("every write of an attempt whose lease was rescued is refused and changes nothing") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a"));
  const std::vector<std::byte> state = {std::byte{7}};
  const Lease stale = claim(store, 0, 100);
  CHECK(store.save_checkpoint(stale, 4, state));
  store.rescue_expired(200, 3);
  const Lease fresh = claim(store, 210, 100);
  CHECK(fresh.attempt == stale.attempt + 1);
  CHECK(store.update_progress(fresh, 0.5, 20, 40, 220, 100) == Renewal::held);

  // The first attempt wakes up (a paused process) and goes on writing.
  CHECK(store.update_progress(stale, 0.9, 36, 40, 230, 100) == Renewal::lost);
  CHECK(store.renew_lease(stale, 230, 100) == Renewal::lost);
  CHECK_FALSE(store.add_snapshot(stale, {{0, 0, 0, 0, 1, "periodic"}, {{1, 4}, {1, 2, 3, 4}}}));
  CHECK_FALSE(store.save_checkpoint(stale, 36, state));
  CHECK_FALSE(store.delete_snapshots_from(stale, 0));
  CHECK_FALSE(store.finish_job(stale, JobState::succeeded, 240, R"({"stale":true})", std::nullopt,
                               {{"flow", DoubleArray{{1}, {1}}}}));
  CHECK_FALSE(store.release_job(stale));

  const Job job = *store.get_job("a");
  CHECK(job.state == JobState::running);
  CHECK(job.attempt == fresh.attempt);
  CHECK(job.progress == 0.5);
  CHECK(store.list_snapshots("a").empty());
  CHECK(store.load_checkpoint("a")->period == 4);
  CHECK_FALSE(store.get_array("a", "flow"));

  CHECK(store.finish_job(fresh, JobState::succeeded, 300, "{}", std::nullopt, {}));
  CHECK(store.get_job("a")->state == JobState::succeeded);
  CHECK(store.get_job("a")->attempt == 2);
}

TEST_CASE("two stores on one database claim each job once and cannot finish each other's") {
  TestDb db;
  JobStore first(db.uri());
  JobStore second(db.uri());
  for (const char* id : {"j0", "j1", "j2", "j3", "j4", "j5"}) first.create_job(new_job(id));
  std::set<std::string> claimed;
  for (int i = 0; i < 3; ++i) {
    claimed.insert(first.claim_next(1, "node-1", 100)->id);
    claimed.insert(second.claim_next(1, "node-2", 100)->id);
  }
  CHECK(claimed.size() == 6);
  CHECK_FALSE(first.claim_next(2, "node-1", 100));
  // node-1's j0 cannot be finished through node-2's attempt number of another job, nor rescued early.
  const Job j0 = *first.get_job("j0");
  CHECK(j0.worker_id == "node-1");
  CHECK(second.rescue_expired(50, 3).total() == 0);
  CHECK_FALSE(second.finish_job({"j0", j0.attempt + 1}, JobState::succeeded, 3, "{}", std::nullopt, {}));
  CHECK(first.finish_job(lease_of(j0), JobState::succeeded, 3, "{}", std::nullopt, {}));
}

TEST_CASE("release_job hands a running job back to the queue without counting the attempt") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("a"));
  const Lease a = claim(store, 10);
  store.update_progress(a, 0.5, 20, 40, 11, 1000);
  CHECK(store.release_job(a));
  Job released = *store.get_job("a");
  CHECK(released.state == JobState::queued);
  CHECK(released.attempts == 0);
  CHECK(released.progress == 0);
  CHECK(released.started_at_ms == std::nullopt);
  CHECK_FALSE(store.release_job(a));  // no longer running
  CHECK_FALSE(store.release_job({"unknown", 1}));
  const Job again = *store.claim_next(20);
  CHECK(again.attempts == 1);
  CHECK(again.attempt == 2);  // the fence still moves on: the released attempt cannot write
}

TEST_CASE("rescue_expired finishes a cancel-requested job as cancelled") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("x"));
  claim(store, 1, 100);
  store.request_cancel("x", 2);
  const Rescued r = store.rescue_expired(500, 3);
  CHECK(r.cancelled == 1);
  CHECK(r.requeued == 0);
  Job job = *store.get_job("x");
  CHECK(job.state == JobState::cancelled);
  CHECK(job.finished_at_ms == 500);
}

TEST_CASE("count_by_state and queue_depth count jobs by state") {
  TestDb db;
  JobStore store(db.uri());
  std::map<JobState, std::int64_t> empty = store.count_by_state();
  CHECK(empty.size() == 5);
  for (const auto& [state, count] : empty) CHECK(count == 0);

  for (const char* id : {"a", "b", "c", "d"}) store.create_job(new_job(id));
  store.claim_next(1);
  store.request_cancel("d", 1);
  std::map<JobState, std::int64_t> counts = store.count_by_state();
  CHECK(counts[JobState::queued] == 2);
  CHECK(counts[JobState::running] == 1);
  CHECK(counts[JobState::cancelled] == 1);
  CHECK(counts[JobState::succeeded] == 0);
  CHECK(store.queue_depth() == 2);
}

TEST_CASE("job states convert to and from text") {
  for (JobState state :
       {JobState::queued, JobState::running, JobState::succeeded, JobState::failed, JobState::cancelled}) {
    CHECK(parse_job_state(to_string(state)) == state);
  }
  CHECK(to_string(JobState::cancelled) == "cancelled");
  CHECK(parse_job_state("Queued") == std::nullopt);
  CHECK_FALSE(is_terminal(JobState::queued));
  CHECK_FALSE(is_terminal(JobState::running));
  CHECK(is_terminal(JobState::succeeded));
  CHECK(is_terminal(JobState::failed));
  CHECK(is_terminal(JobState::cancelled));
}

TEST_CASE("opening a file that is not a database throws store::Error with a message" * doctest::test_suite("sqlite")) {
  TempDir dir;
  const std::string path = dir.file("garbage.db");
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 random(42);
    for (int i = 0; i < 8192; ++i) out.put(static_cast<char>(random()));
  }
  try {
    JobStore store(path);
    FAIL("garbage opened as a database");
  } catch (const Error& e) {
    CHECK(e.code() == SQLITE_NOTADB);
    const std::string message = e.what();
    CHECK(message.find(path) != std::string::npos);
    CHECK(message.find("not a database") != std::string::npos);
  }
}

TEST_CASE("opening a database in a missing directory throws store::Error with a message" *
          doctest::test_suite("sqlite")) {
  TempDir dir;
  const std::string path = dir.file("no/such/dir/jobs.db");
  try {
    JobStore store(path);
    FAIL("opened a database in a missing directory");
  } catch (const Error& e) {
    CHECK(e.code() == SQLITE_CANTOPEN);
    CHECK(std::string(e.what()).find(path) != std::string::npos);
  }
}

TEST_CASE("Transaction rolls back unless committed" * doctest::test_suite("sqlite")) {
  TempDir dir;
  const std::string path = dir.file("plain.db");
  Connection db(path);
  db.exec("CREATE TABLE t (v INTEGER) STRICT");
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
  }
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (2)");
    tx.commit();
  }
  Statement st = db.prepare("SELECT group_concat(v) FROM t");
  REQUIRE(st.step());
  CHECK(st.column_text(0) == "2");
}

TEST_CASE("SQLite failures throw store::Error with the result code and the SQL" * doctest::test_suite("sqlite")) {
  TempDir dir;
  Connection db(dir.file("plain.db"));
  try {
    db.prepare("SELECT nope FROM nowhere");
    FAIL("bad SQL prepared");
  } catch (const Error& e) {
    CHECK(e.code() == SQLITE_ERROR);
    CHECK(std::string(e.what()).find("SELECT nope FROM nowhere") != std::string::npos);
  }
  db.exec("CREATE TABLE t (v INTEGER NOT NULL) STRICT");
  Statement st = db.prepare("INSERT INTO t VALUES (?1)");
  st.bind(1, std::optional<std::int64_t>());
  CHECK_THROWS_AS(st.step(), Error);
}

TEST_CASE("concurrent creators and workers lose no job and claim none twice") {
  TestDb db;
  JobStore store(db.uri());
  constexpr int kCreators = 4;
  constexpr int kJobsEach = 50;
  constexpr int kWorkers = 2;

  std::mutex mutex;
  std::vector<std::string> claimed;
  std::vector<std::string> errors;  // doctest assertions stay on the main thread
  const auto record_error = [&](const std::exception& e) {
    std::lock_guard lock(mutex);
    errors.emplace_back(e.what());
  };
  std::atomic<int> creators_left{kCreators};

  std::vector<std::thread> threads;
  for (int c = 0; c < kCreators; ++c) {
    threads.emplace_back([&, c] {
      try {
        for (int i = 0; i < kJobsEach; ++i) {
          const std::string id = std::string("c").append(std::to_string(c)).append("-").append(std::to_string(i));
          store.create_job(new_job(id, "key-" + id));
          if (!store.get_job(id)) throw std::runtime_error("created job not readable: " + id);
          store.list_jobs(std::nullopt, 10, std::nullopt);
        }
      } catch (const std::exception& e) {
        record_error(e);
      }
      --creators_left;
    });
  }
  for (int w = 0; w < kWorkers; ++w) {
    threads.emplace_back([&] {
      try {
        for (;;) {
          // Read before claiming: if creators were done then, an empty queue stays empty.
          const bool creators_done = creators_left == 0;
          std::optional<Job> job = store.claim_next(2000);
          if (!job) {
            if (creators_done) return;
            std::this_thread::yield();
            continue;
          }
          const Lease lease = lease_of(*job);
          store.update_progress(lease, 0.5, 20, 40, 2001, 30'000);
          store.add_snapshot(lease, {{0, 20, 1.0, 0.0, 1, "periodic"}, {{1, 4}, {1, 2, 3, 4}}});
          const double seq = static_cast<double>(job->seq);
          if (!store.finish_job(lease, JobState::succeeded, 3000, "{}", std::nullopt,
                                {{"flow", DoubleArray{{1}, {seq}}}})) {
            throw std::runtime_error("could not finish " + job->id);
          }
          std::lock_guard lock(mutex);
          claimed.push_back(job->id);
        }
      } catch (const std::exception& e) {
        record_error(e);
      }
    });
  }
  for (std::thread& t : threads) t.join();

  CHECK(errors.empty());
  for (const std::string& error : errors) MESSAGE(error);
  constexpr std::size_t kTotal = kCreators * kJobsEach;
  CHECK(claimed.size() == kTotal);
  CHECK(std::set<std::string>(claimed.begin(), claimed.end()).size() == kTotal);
  CHECK(store.count_by_state()[JobState::succeeded] == static_cast<std::int64_t>(kTotal));
  CHECK(store.queue_depth() == 0);
  JobPage page = store.list_jobs(std::nullopt, 1000, std::nullopt);
  REQUIRE(page.jobs.size() == kTotal);
  for (const Job& job : page.jobs) {
    CHECK(job.attempts == 1);
    CHECK(store.get_array(job.id, "flow")->data == std::vector<double>{static_cast<double>(job.seq)});
  }
}

TEST_CASE("a sweep is created with all its children in one transaction and lists newest first") {
  TestDb db;
  JobStore store(db.uri());
  Sweep sweep{0, "s1", R"({"gamma":[1,2]})", "sweep-key", "fp", 5, false};
  const std::vector<Job> children = {new_job("c1", "ignored-key"), new_job("c2")};
  CreateSweepOutcome out = store.create_sweep(sweep, children);
  CHECK(out.created);
  CHECK(out.sweep.id == "s1");
  const std::vector<Job> got = store.sweep_children("s1");
  REQUIRE(got.size() == 2);
  CHECK(ids(got) == std::vector<std::string>{"c1", "c2"});
  CHECK(got[0].sweep_id == "s1");
  CHECK(got[0].idempotency_key == std::nullopt);  // only the sweep has one
  CHECK(store.queue_depth() == 2);

  CHECK_FALSE(store.create_sweep({0, "s2", "{}", "sweep-key", "fp", 6, false}, {new_job("c3")}).created);
  CHECK_FALSE(store.get_job("c3"));
  CHECK_THROWS_AS(store.create_sweep({0, "s3", "{}", "sweep-key", "other", 6, false}, {}), IdempotencyConflict);

  store.create_sweep({0, "s4", "{}", std::nullopt, "fp", 7, false}, {});
  SweepPage page = store.list_sweeps(1, std::nullopt);
  REQUIRE(page.sweeps.size() == 1);
  CHECK(page.sweeps[0].id == "s4");
  REQUIRE(page.next_before_seq);
  page = store.list_sweeps(5, page.next_before_seq);
  REQUIRE(page.sweeps.size() == 1);
  CHECK(page.sweeps[0].id == "s1");
  CHECK_FALSE(page.next_before_seq);
}

TEST_CASE("a failing child rolls the whole sweep back") {
  TestDb db;
  JobStore store(db.uri());
  store.create_job(new_job("taken"));
  CHECK_THROWS_AS(store.create_sweep({0, "s1", "{}", std::nullopt, "fp", 5, false}, {new_job("c1"), new_job("taken")}),
                  Error);
  CHECK_FALSE(store.get_sweep("s1"));
  CHECK_FALSE(store.get_job("c1"));
}

TEST_CASE("cancelling a sweep cancels queued children and flags running ones") {
  TestDb db;
  JobStore store(db.uri());
  store.create_sweep({0, "s1", "{}", std::nullopt, "fp", 5, false}, {new_job("c1"), new_job("c2")});
  store.claim_next(10);  // c1 runs
  CHECK(store.request_sweep_cancel("s1", 20) == std::vector<std::string>{"c1"});
  CHECK(store.get_sweep("s1")->cancel_requested);
  CHECK(store.get_job("c1")->state == JobState::running);
  CHECK(store.get_job("c1")->cancel_requested);
  CHECK(store.get_job("c2")->state == JobState::cancelled);
}

TEST_CASE("an onset study is created with its first round and advances by compare-and-set, across a reopen") {
  TestDb db;
  const std::string path = db.uri();
  {
    JobStore store(path);
    const Onset onset{0,           "o1", R"({"tolerance":0.02})", "onset-key", "fp", 5, false, 0, "[]", std::nullopt,
                      std::nullopt};
    const CreateOnsetOutcome out = store.create_onset(onset, {new_job("c1", "ignored-key"), new_job("c2")});
    CHECK(out.created);
    CHECK(out.onset.rounds == 1);
    CHECK(out.onset.history_json == "[]");
    CHECK_FALSE(
        store.create_onset({0, "o2", "{}", "onset-key", "fp", 6, false, 0, "[]", std::nullopt, std::nullopt}, {})
            .created);
    CHECK_THROWS_AS(
        store.create_onset({0, "o3", "{}", "onset-key", "other", 6, false, 0, "[]", std::nullopt, std::nullopt}, {}),
        IdempotencyConflict);
    const std::vector<Job> children = store.onset_children("o1");
    CHECK(ids(children) == std::vector<std::string>{"c1", "c2"});
    CHECK(children[0].onset_id == "o1");
    CHECK(children[0].sweep_id == std::nullopt);
    CHECK(children[0].idempotency_key == std::nullopt);
    CHECK(store.unfinished_onsets() == std::vector<std::string>{"o1"});
  }
  // Reopened (a restart): the second round is written once, by the first of two deciders.
  JobStore store(path);
  const OnsetRound round{1, R"([{"round":1}])", {new_job("c3")}, std::nullopt};
  CHECK(store.advance_onset("o1", round, 10));
  CHECK_FALSE(store.advance_onset("o1", {1, R"([{"round":1,"late":true}])", {new_job("c4")}, std::nullopt}, 11));
  CHECK_FALSE(store.get_job("c4"));
  std::optional<Onset> o = store.get_onset("o1");
  CHECK(o->rounds == 2);
  CHECK(o->history_json == R"([{"round":1}])");
  CHECK(store.onset_children("o1").back().onset_id == "o1");
  // The stop: no children, rounds unchanged, the finished state and time set; nothing after it.
  CHECK(store.advance_onset("o1", {2, "[1,2]", {}, "succeeded"}, 20));
  o = store.get_onset("o1");
  CHECK(o->rounds == 2);
  CHECK(o->finished_state == "succeeded");
  CHECK(o->finished_at_ms == 20);
  CHECK_FALSE(store.advance_onset("o1", {2, "[1,2,3]", {new_job("c5")}, std::nullopt}, 30));
  CHECK(store.unfinished_onsets().empty());
  const OnsetPage page = store.list_onsets(5, std::nullopt);
  REQUIRE(page.onsets.size() == 1);
  CHECK(page.onsets[0] == *o);
}

TEST_CASE("cancelling an onset study cancels queued children, flags running ones and stops its rounds") {
  TestDb db;
  JobStore store(db.uri());
  store.create_onset({0, "o1", "{}", std::nullopt, "fp", 5, false, 0, "[]", std::nullopt, std::nullopt},
                     {new_job("c1"), new_job("c2")});
  store.claim_next(10);  // c1 runs
  CHECK(store.request_onset_cancel("o1", 20) == std::vector<std::string>{"c1"});
  CHECK(store.get_onset("o1")->cancel_requested);
  CHECK(store.get_job("c1")->cancel_requested);
  CHECK(store.get_job("c2")->state == JobState::cancelled);
  CHECK_FALSE(store.advance_onset("o1", {1, "[]", {new_job("c3")}, std::nullopt}, 30));
  CHECK(store.unfinished_onsets().empty());
}

TEST_CASE("a checkpoint is kept for a running job, survives a restart and goes with its end") {
  TestDb db;
  const std::string path = db.uri();
  const std::vector<std::byte> state = {std::byte{1}, std::byte{0}, std::byte{255}};
  {
    JobStore store(path);
    store.create_job(new_job("a"));
    CHECK_FALSE(store.save_checkpoint({"a", 0}, 5, state));  // queued: refused
    CHECK_FALSE(store.load_checkpoint("a"));
    const Lease a = claim(store, 10, 5);
    store.add_snapshot(a, {{0, -1, 0, 1, 1, "settled"}, {{1, 4}, {1, 2, 3, 4}}});
    store.add_snapshot(a, {{1, 0, 1, 0, 1, "sample"}, {{1, 4}, {1, 2, 3, 4}}});
    store.save_checkpoint(a, 5, state);
    store.save_checkpoint(a, 10, state);
  }  // the process dies holding the job
  JobStore store(path);
  CHECK(store.rescue_expired(20, 3).requeued == 1);
  const std::optional<Checkpoint> cp = store.load_checkpoint("a");
  REQUIRE(cp);
  CHECK(cp->period == 10);
  CHECK(cp->data == state);
  const Lease a = claim(store, 30);
  CHECK(store.list_snapshots("a").size() == 2);  // kept for the resumed run
  store.delete_snapshots_from(a, 1);
  CHECK(store.list_snapshots("a").size() == 1);
  store.finish_job(a, JobState::succeeded, 40, "{}", std::nullopt, {});
  CHECK_FALSE(store.load_checkpoint("a"));
}

TEST_CASE("a PostgreSQL session idle inside a transaction is ended by the server after 10 s") {
  // A worker stopped inside a write would hold its job's row lock, and every other node's
  // rescue of expired leases would wait on it for as long as it sleeps (store/postgres.cpp).
  if (!std::getenv("GRAINFLOW_TEST_POSTGRES")) return;
  TestDb db;
  const std::unique_ptr<Database> d = open_database(db.uri());
  std::string setting;
  d->read([&](Session& s) { setting = s.run("SHOW idle_in_transaction_session_timeout").rows.at(0).column_text(0); });
  CHECK(setting == "10s");
}
