// Faults (issue 6): a database that is corrupt, read-only, locked or on a
// full disk gives a clear error at start or a failed request, never a crash
// or a lost acknowledged job; an exception inside a run fails that job with
// its message and the workers go on serving.

#include "service_fixture.hpp"
#include "store/clock.hpp"

#include <doctest/doctest.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <grp.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <random>
#include <set>

using namespace grainflow;
using nlohmann::json;
using test::body_of;
using test::post_json;
using test::wait_for;

namespace {

const std::string short_run = R"({"periods_transient": 2, "periods_measure": 4, "snapshot_every": 0, "seed": 3})";
// Passes validation (side_damping below 1/dt_max) but contacts this soft
// let the bed sink through the bottom: sim::run throws "unstable" in the
// first few time units.
const std::string unstable_run =
    R"({"collision_time": 10, "side_damping": 1, "particles": 20, "periods_transient": 0,
        "periods_measure": 2, "snapshot_every": 0})";

void check_problem(const httplib::Result& r, int status) {
  REQUIRE(r);
  CHECK(r->status == status);
  CHECK(r->get_header_value("Content-Type") == "application/problem+json");
  const json p = json::parse(r->body);
  CHECK(p["status"] == status);
  CHECK(!p["title"].get<std::string>().empty());
  CHECK(!p["detail"].get<std::string>().empty());
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const store::Error& e) {
    return e.what();
  }
  return "";
}

// What opening the store gives in a child process that has become the user
// nobody: root's way to meet a file it may not write (chmod does not stop
// root itself, and CI runs as root).
std::string error_as_nobody(const std::string& db) {
  int fd[2];
  REQUIRE(pipe(fd) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    close(fd[0]);
    std::string message = "could not become nobody";
    if (setgroups(0, nullptr) == 0 && setgid(65534) == 0 && setuid(65534) == 0)
      message = error_of([&] { store::JobStore store(db); });
    const ssize_t ignored = write(fd[1], message.data(), message.size());
    (void)ignored;
    _exit(0);
  }
  close(fd[1]);
  std::string message;
  char buf[512];
  for (ssize_t n; (n = read(fd[0], buf, sizeof buf)) > 0;) message.append(buf, std::size_t(n));
  close(fd[0]);
  int status = 0;
  REQUIRE(waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  return message;
}

// A raw connection of SQLite's own, as another program would hold one.
struct RawConnection {
  sqlite3* db = nullptr;
  // It waits out the service's own short writes (a worker's claim, a
  // lease's renewal) as any SQLite client would: without a busy timeout,
  // BEGIN EXCLUSIVE failed at once (SQLITE_BUSY) when it met one, as it did
  // once under the sanitizers.
  explicit RawConnection(const std::string& path) {
    REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
  }
  ~RawConnection() { sqlite3_close(db); }
  int exec(const std::string& sql) { return sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr); }
};

// Every job the service acknowledged (201) is in the store, in a fresh
// process's view of the file.
void check_all_present(const std::string& db, const std::vector<std::string>& ids) {
  store::JobStore store(db);
  for (const std::string& id : ids) CHECK_MESSAGE(store.get_job(id).has_value(), "acknowledged job " << id << " lost");
}

}  // namespace

TEST_CASE(
    "a database with corrupt pages fails every request with 500, or is refused at start when its schema is gone") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  {
    store::JobStore store(db);
    for (int i = 0; i < 200; ++i) {
      store::Job job;
      job.id = "job-" + std::to_string(i);
      job.params_json = R"({"padding": ")" + std::string(400, 'x') + R"("})";
      job.request_fingerprint = job.params_json;
      job.created_at_ms = 1;
      store.create_job(job);
    }
  }  // the last connection checkpoints the WAL into the file
  const auto size = std::filesystem::file_size(db);
  REQUIRE(size > 16 * 4096);
  std::mt19937 random(7);
  for (int round = 0; round < 2; ++round) {
    {
      // Round 0 keeps the header and schema page and ruins the pages of the
      // jobs table; round 1 ruins the schema page too.
      std::fstream f(db, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(round == 0 ? 2 * 4096 : 100);
      for (std::uintmax_t i = round == 0 ? 2 * 4096 : 100; i < size; ++i) f.put(char(random()));
    }
    if (round == 0) {
      // The schema is readable, so the service starts (the start-up rescue
      // logs its failure); every request that reads the ruined pages is a
      // 500 with a generic detail: a malformed database is a defect, not a
      // failure of the moment (so no 503 and no Retry-After).
      test::Service service(db);
      auto c = service.client();
      for (const char* path : {"/v1/jobs", "/v1/jobs/job-3", "/v1/jobs?limit=100", "/healthz", "/metrics"}) {
        const auto r = c.Get(path);
        REQUIRE_MESSAGE(r, path);
        CHECK_MESSAGE(r->status == 500, path);
        check_problem(r, 500);
        CHECK_MESSAGE(json::parse(r->body)["detail"].get<std::string>().find("malformed") == std::string::npos, path);
      }
      const auto created = post_json(c, "/v1/jobs", short_run);
      REQUIRE(created);
      check_problem(created, 500);
    } else {
      // The schema page is gone: refused when the store opens the file.
      const std::string refused = error_of([&] { test::Service service(db); });
      MESSAGE("round 1: refused at start: " << refused);
      CHECK(refused.starts_with("cannot open job store '" + db + "'"));
      CHECK(refused.find("malformed") != std::string::npos);
    }
  }
}

TEST_CASE("a read-only database or one that cannot be created is refused at start with the reason") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  { store::JobStore store(db); }

  // Read-only file and folder: SQLite opens it read-only, which the store
  // refuses. Root opens them from a child that has become nobody.
  REQUIRE(chmod(db.c_str(), 0444) == 0);
  REQUIRE(chmod(std::filesystem::path(db).parent_path().c_str(), 0555) == 0);
  std::string message = geteuid() == 0 ? error_as_nobody(db) : error_of([&] { store::JobStore store(db); });
  chmod(std::filesystem::path(db).parent_path().c_str(), 0755);
  chmod(db.c_str(), 0644);
  MESSAGE("read-only: " << message);
  CHECK(message.find(db) != std::string::npos);
  CHECK(message.find("read-only") != std::string::npos);

  // A path under a regular file, and a folder in place of the file.
  const std::string under_file = db + "/inner.db";
  message = error_of([&] { store::JobStore store(under_file); });
  CHECK(message == "cannot open SQLite database '" + under_file + "': unable to open database file");

  const std::string folder = dir.file("folder.db");
  std::filesystem::create_directory(folder);
  message = error_of([&] { store::JobStore store(folder); });
  CHECK(message == "cannot open SQLite database '" + folder + "': unable to open database file");
}

TEST_CASE("a database locked by another program is refused at start after the busy timeout") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  // A new file in rollback-journal mode, held by an exclusive transaction:
  // switching it to WAL must wait, and gives up after the busy timeout.
  RawConnection other(db);
  REQUIRE(other.exec("CREATE TABLE t (x); BEGIN EXCLUSIVE; INSERT INTO t VALUES (1);") == SQLITE_OK);
  const auto started = std::chrono::steady_clock::now();
  const std::string message = error_of([&] { store::JobStore store(db); });
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  CHECK(message.find(db) != std::string::npos);
  CHECK(message.find("locked") != std::string::npos);
  CHECK(waited < 15);
  other.exec("COMMIT");
  CHECK(error_of([&] { store::JobStore store(db); }).empty());  // free again: it opens
}

TEST_CASE("store failures of the moment are transient (503), defects are not (500)") {
  for (const int code : {SQLITE_BUSY, SQLITE_LOCKED, SQLITE_FULL, SQLITE_IOERR_WRITE, SQLITE_READONLY, SQLITE_CANTOPEN})
    CHECK_MESSAGE(store::Error(code, "x").transient(), code);
  for (const int code : {SQLITE_CORRUPT, SQLITE_MISUSE, SQLITE_CONSTRAINT, SQLITE_MISMATCH, SQLITE_ERROR})
    CHECK_FALSE_MESSAGE(store::Error(code, "x").transient(), code);
}

TEST_CASE("while another program holds the write lock, submissions fail with 503 and reads go on") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  std::vector<std::string> acknowledged;
  {
    test::ServiceConfig config;
    config.workers = 1;
    test::Service service(db, config);
    auto c = service.client();
    const auto first = post_json(c, "/v1/jobs", short_run);
    REQUIRE(first);
    REQUIRE(first->status == 201);
    acknowledged.push_back(body_of(first)["id"]);
    wait_for(c, acknowledged[0], {"succeeded"});

    RawConnection other(db);
    REQUIRE(other.exec("BEGIN EXCLUSIVE") == SQLITE_OK);  // in WAL mode: the write lock
    const auto read = c.Get(("/v1/jobs/" + acknowledged[0]).c_str());
    REQUIRE(read);
    CHECK(read->status == 200);  // WAL readers do not wait for the writer
    // The idle worker asks for a job every second: by now it is inside a
    // claim, holding the store's write mutex while it waits for the lock.
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    const auto t0 = std::chrono::steady_clock::now();
    const auto blocked = post_json(c, "/v1/jobs", short_run);  // waits the busy timeout, then gives up
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MESSAGE("503 after " << waited << " s");
    // The documented 5 s busy timeout, not 5 s behind the worker's own 5 s
    // wait (9.5 s before the claim waited 100 ms only); 2.5 s of slack.
    CHECK(waited < 7.5);
    check_problem(blocked, 503);
    // A generic detail and a request id; the database's text (its path, the
    // SQL) stays in the log.
    const json problem = json::parse(blocked->body);
    const std::string detail = problem["detail"];
    CHECK(detail.find("locked") != std::string::npos);
    CHECK(detail.find("SQL") == std::string::npos);
    CHECK(detail.find(db) == std::string::npos);
    CHECK(detail.find(problem["request_id"].get<std::string>()) != std::string::npos);
    CHECK(blocked->get_header_value("Retry-After") == "5");
    REQUIRE(other.exec("COMMIT") == SQLITE_OK);

    const auto after = post_json(c, "/v1/jobs", short_run);
    REQUIRE(after);
    REQUIRE(after->status == 201);  // the service recovers by itself
    acknowledged.push_back(body_of(after)["id"]);
    CHECK(wait_for(c, acknowledged[1], {"succeeded", "failed"})["state"] == "succeeded");
    const json list = body_of(c.Get("/v1/jobs"));
    CHECK(list["jobs"].size() == 2);  // nothing half-made by the refused request
  }
  check_all_present(db, acknowledged);
}

TEST_CASE("a database file deleted while the service runs makes /healthz and submissions 503, never 201") {
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(db, config);
  auto c = service.client();
  const auto first = post_json(c, "/v1/jobs", short_run);
  REQUIRE(first);
  REQUIRE(first->status == 201);
  wait_for(c, body_of(first)["id"], {"succeeded"});
  // The open connections would go on writing to the unlinked file, which a
  // restart would never see.
  for (const char* suffix : {"", "-wal", "-shm"}) std::remove((db + suffix).c_str());
  const auto health = c.Get("/healthz");
  REQUIRE(health);
  check_problem(health, 503);
  const auto created = post_json(c, "/v1/jobs", short_run);
  REQUIRE(created);
  check_problem(created, 503);
  CHECK(json::parse(created->body)["detail"].get<std::string>().find(db) == std::string::npos);  // generic
}

TEST_CASE("on a full disk submissions fail with 503, acknowledged jobs are kept, and the service recovers") {
  // RLIMIT_FSIZE stands in for a full disk (it works as root too): a write
  // past the limit fails with EFBIG, which SQLite reports as a disk I/O or
  // full-disk error. SIGXFSZ would kill the process instead; ignore it.
  test::TempDir dir;
  const std::string db = dir.file("jobs.db");
  std::vector<std::string> acknowledged;
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  rlimit old_limit{};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &old_limit) == 0);
  {
    test::ServiceConfig config;
    config.workers = 1;
    test::Service service(db, config);
    auto c = service.client();
    for (int i = 0; i < 3; ++i) {
      const auto r = post_json(c, "/v1/jobs", short_run);
      REQUIRE(r);
      REQUIRE(r->status == 201);
      acknowledged.push_back(body_of(r)["id"]);
    }
    for (const std::string& id : acknowledged) wait_for(c, id, {"succeeded"});

    rlimit full = old_limit;
    full.rlim_cur = 4096;  // every file is "full" past its first page
    REQUIRE(setrlimit(RLIMIT_FSIZE, &full) == 0);
    // Every commit appends at least one WAL frame (4096 + 24 bytes) after the
    // WAL's 32-byte header, so none fits under the limit: all 20 are 503.
    for (int i = 0; i < 20; ++i) {
      const auto r = post_json(c, "/v1/jobs", std::string(R"({"seed": )") + std::to_string(100 + i) + "}");
      check_problem(r, 503);
    }
    const auto read = c.Get(("/v1/jobs/" + acknowledged[0]).c_str());
    REQUIRE(read);
    CHECK(read->status == 200);  // reads need no space
    REQUIRE(setrlimit(RLIMIT_FSIZE, &old_limit) == 0);

    const auto after = post_json(c, "/v1/jobs", short_run);
    REQUIRE(after);
    REQUIRE(after->status == 201);
    acknowledged.push_back(body_of(after)["id"]);
    CHECK(wait_for(c, acknowledged.back(), {"succeeded", "failed"})["state"] == "succeeded");
  }
  setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);
  check_all_present(db, acknowledged);
}

TEST_CASE("an exception inside a run fails that job with its message and the worker serves the next") {
  test::TempDir dir;
  test::ServiceConfig config;
  config.workers = 1;
  test::Service service(dir.file("jobs.db"), config);
  auto c = service.client();

  const auto r = post_json(c, "/v1/jobs", unstable_run);
  REQUIRE(r);
  REQUIRE(r->status == 201);  // valid parameters: the failure comes from inside sim::run
  const std::string unstable = body_of(r)["id"];

  // Stored parameters that no longer validate (an older program wrote them,
  // say): the runner refuses them with the field named.
  store::Job bad;
  bad.id = "bad-stored-params";
  bad.params_json = R"({"particles": -5})";
  bad.request_fingerprint = bad.params_json;
  bad.periods_total = 6;
  bad.created_at_ms = store::now_ms();
  service.store().create_job(bad);

  const auto next = post_json(c, "/v1/jobs", short_run);
  REQUIRE(next);
  REQUIRE(next->status == 201);
  const std::string good = body_of(next)["id"];

  const json failed = wait_for(c, unstable, {"succeeded", "failed"});
  CHECK(failed["state"] == "failed");
  CHECK(failed["error"].get<std::string>().find("unstable") != std::string::npos);
  const auto result = c.Get(("/v1/jobs/" + unstable + "/result").c_str());
  check_problem(result, 409);
  CHECK(json::parse(result->body)["detail"].get<std::string>().find("unstable") != std::string::npos);

  const json refused = wait_for(c, bad.id, {"succeeded", "failed"});
  CHECK(refused["state"] == "failed");
  CHECK(refused["error"].get<std::string>().find("particles") != std::string::npos);

  CHECK(wait_for(c, good, {"succeeded", "failed"})["state"] == "succeeded");
  const json metrics_ok = body_of(c.Get("/healthz"));
  CHECK(metrics_ok["status"] == "ok");
}
