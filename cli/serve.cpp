#include "cli/serve.hpp"

#include "api/jobs.hpp"
#include "server/http_server.hpp"
#include "server/job_queue.hpp"
#include "server/log.hpp"
#include "server/metrics.hpp"
#include "store/job_store.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <optional>
#include <thread>

#include <sys/resource.h>

namespace grainflow::cli {

namespace {

using server::log;

struct ServeOptions {
  server::ServerOptions http;
  api::Limits limits;
  std::string db = "data/grainflow.db";
  int workers = int(std::max(1u, std::thread::hardware_concurrency()));
  int max_attempts = 3;
  int lease_seconds = 30;
  int max_seconds = 0;  // grainflow worker: stop taking jobs after this long (0: never)
  int stop_deadline_seconds = 10;
  std::optional<std::string> token_file;
};

struct Option {
  const char* name;
  const char* help;
  std::function<std::string(ServeOptions&)> show;              // the default
  std::function<bool(ServeOptions&, const std::string&)> set;  // false: not a valid value
};

bool to_int(const std::string& s, int lo, int hi, int& out) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < lo || v > hi) return false;
  out = int(v);
  return true;
}

bool to_double(const std::string& s, double lo, double& out) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !(v >= lo) || !std::isfinite(v)) return false;
  out = v;
  return true;
}

#define INT_OPTION(NAME, HELP, FIELD, LO, HI)                                                    \
  Option {                                                                                       \
    NAME, HELP " (" #LO " to " #HI ")", [](ServeOptions& o) { return std::to_string(o.FIELD); }, \
        [](ServeOptions& o, const std::string& v) { return to_int(v, LO, HI, o.FIELD); }         \
  }

const std::vector<Option>& options() {
  static const std::vector<Option> all = {
      {"host", "address to listen on; keep the loopback default unless a proxy or token guards it",
       [](ServeOptions& o) { return o.http.host; },
       [](ServeOptions& o, const std::string& v) {
         o.http.host = v;
         return !v.empty();
       }},
      INT_OPTION("port", "TCP port; 0 picks a free one", http.port, 0, 65535),
      {"db",
       "SQLite database file, created with its folder if missing, or a PostgreSQL URI "
       "(postgresql://user@host/dbname) shared by any number of nodes",
       [](ServeOptions& o) { return o.db; },
       [](ServeOptions& o, const std::string& v) {
         o.db = v;
         return !v.empty();
       }},
      INT_OPTION("workers", "simulations run at once; serve --workers 0 is an API node only", workers, 0, 256),
      INT_OPTION("lease-seconds",
                 "a running job's lease, renewed by its worker; after it ends any node rescues "
                 "the job",
                 lease_seconds, 2, 86400),
      {"token-file",
       "file holding a bearer token every route but /healthz requires "
       "(or set GRAINFLOW_TOKEN)",
       [](ServeOptions&) { return std::string("none"); },
       [](ServeOptions& o, const std::string& v) {
         o.token_file = v;
         return !v.empty();
       }},
      INT_OPTION("max-attempts", "runs of a job whose lease ran out before it fails", max_attempts, 1, 100),
      INT_OPTION("max-seconds",
                 "grainflow worker only: hand back running jobs and exit after this long "
                 "(a Slurm allocation); 0 never",
                 max_seconds, 0, 100'000'000),
      INT_OPTION("stop-deadline",
                 "seconds a stop may take; then running jobs go back to the queue without "
                 "a checkpoint and the process exits (status 1)",
                 stop_deadline_seconds, 1, 3600),
      INT_OPTION("max-particles", "largest particles of one job", limits.max_particles, 1, 10'000'000),
      INT_OPTION("max-periods", "largest periods_transient + periods_measure", limits.max_periods, 1, 100'000'000),
      {"max-work", "largest particles x periods of one job",
       [](ServeOptions& o) { return nlohmann::json(o.limits.max_work).dump(); },
       [](ServeOptions& o, const std::string& v) { return to_double(v, 1, o.limits.max_work); }},
      {"max-steps", "most time steps of one job, (settle_time_max + periods T) / dt_max",
       [](ServeOptions& o) { return nlohmann::json(o.limits.max_steps).dump(); },
       [](ServeOptions& o, const std::string& v) { return to_double(v, 1, o.limits.max_steps); }},
      {"max-particle-steps", "most particles x time steps of one job",
       [](ServeOptions& o) { return nlohmann::json(o.limits.max_particle_steps).dump(); },
       [](ServeOptions& o, const std::string& v) { return to_double(v, 1, o.limits.max_particle_steps); }},
      INT_OPTION("max-snapshots", "most snapshots of one job", limits.max_snapshots, 1, 1'000'000),
      {"max-snapshot-values", "most values (4 per particle) in the snapshots of one job",
       [](ServeOptions& o) { return nlohmann::json(o.limits.max_snapshot_values).dump(); },
       [](ServeOptions& o, const std::string& v) { return to_double(v, 1, o.limits.max_snapshot_values); }},
      {"max-queued", "most jobs waiting; beyond, POST /v1/jobs answers 503",
       [](ServeOptions& o) { return std::to_string(o.limits.max_queued); },
       [](ServeOptions& o, const std::string& v) {
         int n = 0;
         if (!to_int(v, 1, 100'000'000, n)) return false;
         o.limits.max_queued = n;
         return true;
       }},
      {"max-body-bytes", "largest request body", [](ServeOptions& o) { return std::to_string(o.http.max_body_bytes); },
       [](ServeOptions& o, const std::string& v) {
         int n = 0;
         if (!to_int(v, 1, 64 << 20, n)) return false;
         o.http.max_body_bytes = std::size_t(n);
         return true;
       }},
      INT_OPTION("connection-threads", "requests served at once (a request is read in full first, by one thread)",
                 http.connection_threads, 1, 1024),
      INT_OPTION("max-connections", "connections open at once; beyond, new ones wait in the listen backlog",
                 http.max_connections, 1, 1'000'000),
      INT_OPTION("listen-backlog",
                 "connections the kernel queues before they are accepted (capped by "
                 "net.core.somaxconn)",
                 http.listen_backlog, 1, 1'000'000),
      INT_OPTION("request-timeout", "seconds a request's line, headers and body may take to arrive; then 408",
                 http.request_timeout_seconds, 1, 3600),
      INT_OPTION("max-header-count", "most request header lines; beyond, 431", http.max_header_count, 1, 10'000),
      {"max-header-bytes", "most bytes of request line and headers; beyond, 431",
       [](ServeOptions& o) { return std::to_string(o.http.max_header_bytes); },
       [](ServeOptions& o, const std::string& v) {
         int n = 0;
         if (!to_int(v, 1024, 1 << 20, n)) return false;
         o.http.max_header_bytes = std::size_t(n);
         return true;
       }},
      INT_OPTION("write-timeout", "seconds to wait for a client to take a response", http.write_timeout_seconds, 1,
                 3600),
      INT_OPTION("keep-alive-timeout", "seconds an idle connection stays open", http.keep_alive_timeout_seconds, 1,
                 3600),
  };
  return all;
}

#undef INT_OPTION

// The options grainflow worker takes; the others are the HTTP node's.
bool for_worker(const std::string& name) {
  return name == "db" || name == "workers" || name == "lease-seconds" || name == "max-attempts" ||
         name == "max-seconds";
}

void print_help(bool is_worker) {
  ServeOptions defaults;
  if (is_worker)
    std::cout << "Usage: grainflow worker --db URI [options]\n\n"
                 "Runs queued jobs of a shared database without serving HTTP; logs to stderr. Exits 0 after\n"
                 "SIGTERM, SIGINT or --max-seconds (running jobs save a checkpoint and go back to the queue),\n"
                 "1 when the database cannot be opened. See docs/scale-out.md.\n\n"
                 "Options (default in brackets):\n";
  else
    std::cout << "Usage: grainflow serve [options]\n\n"
                 "Serves the job API over HTTP (see /openapi.yaml): POST /v1/jobs queues a run, workers run\n"
                 "them, results, flow fields and snapshots are kept in SQLite or PostgreSQL. SIGTERM or SIGINT\n"
                 "stops it gracefully: requests in flight finish, running jobs go back to the queue (at their\n"
                 "next checkpoint if it is near); after --stop-deadline seconds, or at a second signal,\n"
                 "running jobs go back to the queue as they are and the process exits.\n\n"
                 "Options (default in brackets):\n";
  for (const Option& o : options()) {
    if (is_worker ? !for_worker(o.name) : std::string(o.name) == "max-seconds") continue;
    std::string left = std::string("  --") + o.name + " X";
    if (left.size() < 26) left.resize(26, ' ');
    std::cout << left << o.help << " [" << o.show(defaults) << "]\n";
  }
  std::cout << "  --help                  this text\n";
}

std::optional<std::string> read_token(const ServeOptions& o, std::string& error) {
  if (o.token_file) {
    std::ifstream in(*o.token_file);
    std::string token;
    if (!in || !std::getline(in, token)) {
      error = "cannot read the token file " + *o.token_file;
      return std::nullopt;
    }
    while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
    if (token.size() < 16) error = "the token in " + *o.token_file + " is shorter than 16 characters";
    return token;
  }
  if (const char* env = std::getenv("GRAINFLOW_TOKEN"); env && *env) {
    if (std::string(env).size() < 16) error = "GRAINFLOW_TOKEN is shorter than 16 characters";
    return std::string(env);
  }
  return std::nullopt;
}

// Reads --name value and --name=value into o; nonzero: the exit status of a usage error.
int parse_options(const std::vector<std::string>& args, const std::string& command, bool is_worker, ServeOptions& o) {
  const std::string see = " (see 'grainflow " + command + " --help')\n";
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string name = args[i], value;
    if (name == "--help" || name == "-h") {
      print_help(is_worker);
      return -1;
    }
    if (!name.starts_with("--")) {
      std::cerr << "grainflow " << command << ": unexpected argument '" << name << "'" << see;
      return 2;
    }
    name = name.substr(2);
    if (const auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      std::cerr << "grainflow " << command << ": --" << name << " needs a value" << see;
      return 2;
    }
    const Option* opt = nullptr;
    for (const Option& c : options())
      if (name == c.name) opt = &c;
    if (!opt || (is_worker && !for_worker(name)) || (!is_worker && name == "max-seconds")) {
      std::cerr << "grainflow " << command << ": unknown option --" << name << see;
      return 2;
    }
    if (!opt->set(o, value)) {
      std::cerr << "grainflow " << command << ": --" << name << " " << value << " is not valid: " << opt->help << "\n";
      return 2;
    }
  }
  return 0;
}

// SIGTERM and SIGINT are taken by sigwait, not by whichever thread they hit.
sigset_t block_stop_signals() {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  // A file-size limit (ulimit -f) would kill the process at its next write
  // past it; ignored, the write fails with EFBIG, which SQLite reports as an
  // I/O error: a 503, as for a full disk.
  std::signal(SIGXFSZ, SIG_IGN);
  return signals;
}

std::unique_ptr<store::JobStore> open_store(const std::string& db) {
  if (!store::is_postgres_uri(db)) {
    const std::filesystem::path path(db);
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  }
  return std::make_unique<store::JobStore>(db);
}

server::QueueOptions queue_options(const ServeOptions& o) {
  server::QueueOptions q;
  q.lease_ms = std::int64_t(o.lease_seconds) * 1000;
  q.max_attempts = o.max_attempts;
  return q;
}

// A URI's password is not for the log.
std::string shown_db(const std::string& db) {
  if (!store::is_postgres_uri(db)) return db;
  const auto scheme = db.find("://") + 3, at = db.find('@', scheme), colon = db.find(':', scheme);
  if (at == std::string::npos || colon == std::string::npos || colon > at) return db;
  return db.substr(0, colon + 1) + "***" + db.substr(at);
}

}  // namespace

int serve_command(const std::vector<std::string>& args) {
  ServeOptions o;
  if (const int rc = parse_options(args, "serve", false, o)) return rc < 0 ? 0 : rc;
  std::string token_error;
  o.http.token = read_token(o, token_error);
  if (!token_error.empty()) {
    std::cerr << "grainflow serve: " << token_error << "\n";
    return 2;
  }

  sigset_t signals = block_stop_signals();
  // Every open connection is a file descriptor (--max-connections); the
  // soft limit is often 1024, the hard one far higher.
  if (rlimit files{}; getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur < files.rlim_max) {
    files.rlim_cur = files.rlim_max;
    setrlimit(RLIMIT_NOFILE, &files);
  }

  try {
    const std::unique_ptr<store::JobStore> opened = open_store(o.db);
    store::JobStore& store = *opened;
    server::Metrics metrics;
    server::JobQueue queue(store, metrics, o.workers, queue_options(o));
    api::JobService jobs(
        store, o.limits, [&] { queue.notify(); }, [&](const std::string& id) { queue.cancel(id); });
    api::SweepService sweeps(
        store, o.limits, {}, [&] { queue.notify(); }, [&](const std::string& id) { queue.cancel(id); });
    api::OnsetService onsets(
        store, o.limits, {}, [&] { queue.notify(); }, [&](const std::string& id) { queue.cancel(id); });
    server::HttpServer http(jobs, sweeps, onsets, store, metrics, o.http);
    const int port = http.bind();
    queue.start();
    std::thread listener([&] { http.listen(); });
    log("grainflow serving on http://%s:%d with %d workers, database %s%s", o.http.host.c_str(), port, o.workers,
        shown_db(o.db).c_str(), o.http.token ? ", bearer token required" : "");

    int sig = 0;
    sigwait(&signals, &sig);
    log("%s: stopping; running jobs go back to the queue", sig == SIGTERM ? "SIGTERM" : "SIGINT");
    // A stop that does not end by the deadline (a run that cannot reach a
    // check, a client that takes no response) ends here: the jobs still
    // running are released as they are, to run again from their last
    // checkpoint, and the process exits without waiting for anything.
    std::atomic<bool> stopped{false};
    std::thread deadline_watch([&] {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(o.stop_deadline_seconds);
      const timespec slice{0, 100'000'000};
      bool second = false;
      while (!stopped && !second && std::chrono::steady_clock::now() < deadline)
        second = sigtimedwait(&signals, nullptr, &slice) > 0;
      if (stopped) return;
      int released = 0;
      for (const store::Lease& lease : queue.running_jobs()) {
        try {
          released += store.release_job(lease) ? 1 : 0;
        } catch (const std::exception& e) {
          log("job %s could not be released: %s", lease.job_id.c_str(), e.what());
        }
      }
      log("%s: exiting, %d running jobs released without a checkpoint",
          second ? "second signal" : "stop deadline passed", released);
      std::_Exit(1);
    });
    http.stop();
    listener.join();
    queue.stop();
    stopped = true;
    deadline_watch.join();
    log("stopped");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "grainflow serve: " << e.what() << "\n";
    return 1;
  }
}

int worker_command(const std::vector<std::string>& args) {
  ServeOptions o;
  if (const int rc = parse_options(args, "worker", true, o)) return rc < 0 ? 0 : rc;
  sigset_t signals = block_stop_signals();
  try {
    const std::unique_ptr<store::JobStore> store = open_store(o.db);
    server::Metrics metrics;
    server::JobQueue queue(*store, metrics, o.workers, queue_options(o));
    queue.start();
    log("grainflow worker with %d workers, lease %d s, database %s%s", o.workers, o.lease_seconds,
        shown_db(o.db).c_str(), o.max_seconds > 0 ? (", for " + std::to_string(o.max_seconds) + " s").c_str() : "");
    int sig = 0;
    if (o.max_seconds > 0) {
      const timespec limit{o.max_seconds, 0};
      sig = sigtimedwait(&signals, nullptr, &limit);
    } else {
      sigwait(&signals, &sig);
    }
    log("%s: stopping; running jobs save a checkpoint and go back to the queue", sig == SIGTERM ? "SIGTERM"
                                                                                 : sig == SIGINT
                                                                                     ? "SIGINT"
                                                                                     : "--max-seconds reached");
    queue.stop();
    log("stopped");
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "grainflow worker: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace grainflow::cli
