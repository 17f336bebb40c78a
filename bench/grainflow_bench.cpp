// grainflow_bench: speed and memory of the DEM core on the vibrated bed,
// the case of the LAMMPS peer (../shared/peers/lammps/bench.sh): Gamma = 1.44,
// b = 1.1, W = 26 N / 100 (about 8 layers), fixed dt = 0.002, velocity Verlet.
//
// Per N the bed starts on a lattice of spacing 2.1, settles for 10 time units
// with the vessel at rest, vibrates for one period (warm-up), and then runs
// `reps` timed runs of whole periods (the cost of a step depends on the drive
// phase). Each (N, threads) runs in a child process of its own, so that its
// peak resident set over the child's baseline is the memory that N particles
// need; `rounds` children per (N, threads), the thread counts in turn. The
// row reports the median of all their runs. Several rounds, because on this
// VM a process runs at one of two speeds some 30% apart and keeps it for its
// lifetime: the runs of one child are not independent, nor is a speedup
// taken from one child of each thread count.
//
// Rates are per second of wall time, and also per second of the process's
// CPU time ("cpu"): on a shared machine the wall time includes the time the
// process waited for a core, the CPU time does not. With two threads the CPU
// time is that of both.
//
//   grainflow_bench [--n 100,1000,10000,100000] [--threads 1,2] [--steps S] [--reps 3] [--rounds 3]
//   grainflow_bench --child N THREADS STEPS REPS   (one case, as the children run it)
//   grainflow_bench --run N PERIODS [THREADS]      (sim::run, for bench/instructions.sh)
//
// The timed runs call sim::step with the fixed dt. --run goes the way of a
// service job instead: sim::run with its settling, the adaptive step
// (alpha = 0.01 and dt_max = 0.002, so nearly every step is dt_max), the
// landing on the sample times, the cancel check after every step and a
// progress report after every period; it prints nothing.
//
// Without --steps each timed run is about 1.4e8 particle-steps, rounded up
// to whole periods, as in the LAMMPS bench. "speedup" is over the first
// thread count given.

#include "bench/bench_case.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

using namespace grainflow;

namespace {

using bench::bench_params;
using bench::dt;
using bench::gamma_bench;
using bench::steps_per_period;

// A field of /proc/self/status in bytes (VmRSS: now, VmHWM: peak).
std::int64_t status_bytes(const std::string& key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key + ":", 0) == 0) return std::stoll(line.substr(key.size() + 1)) * 1024;
  return -1;
}

int default_steps(int n) {
  const int per = steps_per_period();
  return per * std::max(1, int(std::ceil(1.4e8 / n / per)));
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// One (N, threads) case; prints "wall cpu" seconds of each run, then the
// neighbour-list builds per period over all runs and the peak resident set
// in bytes over the baseline.
int child(int n, int threads, int steps, int reps) {
  const std::int64_t baseline = status_bytes("VmRSS");
  sim::System s = bench::settled_bed(n, threads);
  const std::int64_t builds0 = s.neighbors.builds();
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    for (int i = 0; i < steps; ++i) sim::step(s, sim::Integrator::verlet, dt);
    std::cout << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << ' '
              << cpu_seconds() - c0 << ' ';
  }
  std::cout << double(s.neighbors.builds() - builds0) * steps_per_period() / (double(steps) * reps) << ' '
            << status_bytes("VmHWM") - baseline << '\n';
  return 0;
}

// A service job's way through sim::run (above): PERIODS periods after the settling.
int run_job(int n, int periods, int threads) {
  sim::Params prm = bench_params(n, threads);
  prm.settle_time_max = 10;
  prm.periods_transient = 0;
  prm.periods_measure = periods;
  prm.snapshot_every = 0;
  prm.checkpoint_every = 0;
  std::atomic<bool> cancel{false};
  int reports = 0;
  sim::RunControl control;
  control.cancel = &cancel;
  control.on_progress = [&](const sim::Progress&) { ++reports; };
  return sim::run(prm, control).status == sim::RunStatus::completed && reports > periods ? 0 : 1;
}

std::vector<int> int_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) v.push_back(std::stoi(item));
  return v;
}

// The runs of the children of one (N, threads).
struct Runs {
  std::vector<std::pair<double, double>> wall_cpu;  // seconds of each run
  double builds_per_period = 0;                     // the mean over the children
  double bytes = 0;                                 // the largest peak over the baseline
  int children = 0;

  // The run of median wall time.
  std::pair<double, double> median() const {
    std::vector<std::pair<double, double>> sorted = wall_cpu;
    std::sort(sorted.begin(), sorted.end());
    return sorted[sorted.size() / 2];
  }
};

void run_child(const std::string& self, int n, int threads, int steps, int reps, Runs& into) {
  const std::string cmd = "'" + self + "' --child " + std::to_string(n) + " " + std::to_string(threads) + " " +
                          std::to_string(steps) + " " + std::to_string(reps);
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) throw std::runtime_error("cannot run " + cmd);
  std::vector<std::pair<double, double>> runs(static_cast<std::size_t>(reps));
  double builds = 0, rss = 0;
  bool ok = true;
  for (auto& [wall, cpu] : runs) ok = ok && std::fscanf(f, "%lf %lf", &wall, &cpu) == 2;
  ok = ok && std::fscanf(f, "%lf %lf", &builds, &rss) == 2;
  if (pclose(f) != 0 || !ok) throw std::runtime_error("failed: " + cmd);
  into.wall_cpu.insert(into.wall_cpu.end(), runs.begin(), runs.end());
  into.builds_per_period = (into.builds_per_period * into.children + builds) / (into.children + 1);
  into.bytes = std::max(into.bytes, rss);
  ++into.children;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() == 5 && args[0] == "--child")
    return child(std::stoi(args[1]), std::stoi(args[2]), std::stoi(args[3]), std::stoi(args[4]));
  if ((args.size() == 3 || args.size() == 4) && args[0] == "--run")
    return run_job(std::stoi(args[1]), std::stoi(args[2]), args.size() == 4 ? std::stoi(args[3]) : 1);

  const char* usage = "usage: grainflow_bench [--n N,...] [--threads T,...] [--steps S] [--reps R] [--rounds C]\n";
  std::vector<int> ns = {100, 1000, 10000, 100000}, threads = {1, 2};
  int steps = 0, reps = 3, rounds = 3;
  for (std::size_t i = 0; i + 1 < args.size(); i += 2) {
    if (args[i] == "--n") ns = int_list(args[i + 1]);
    else if (args[i] == "--threads") threads = int_list(args[i + 1]);
    else if (args[i] == "--steps") steps = std::stoi(args[i + 1]);
    else if (args[i] == "--reps") reps = std::stoi(args[i + 1]);
    else if (args[i] == "--rounds") rounds = std::stoi(args[i + 1]);
    else {
      std::cerr << usage;
      return 2;
    }
  }
  if (args.size() % 2 != 0 || reps < 1 || rounds < 1) {
    std::cerr << usage;
    return 2;
  }
  char self[4096];
  const ssize_t len = readlink("/proc/self/exe", self, sizeof self - 1);
  if (len <= 0) return 1;
  self[len] = '\0';

  std::printf("# vibrated bed, Gamma = %g, b = 1.1, W = 26 N/100, dt = %g, verlet; median of %d runs (%d x %d)\n",
              gamma_bench, dt, reps * rounds, rounds, reps);
  std::printf("%8s %7s %8s %14s %12s %11s %9s %14s %14s\n", "N", "threads", "steps", "particle-st/s", "steps/s",
              "bytes/part", "speedup", "p-st/cpu-s", "builds/period");
  for (int n : ns) {
    const int st = steps > 0 ? steps : default_steps(n);
    std::vector<Runs> runs(threads.size());
    for (int r = 0; r < rounds; ++r)
      for (std::size_t k = 0; k < threads.size(); ++k) run_child(self, n, threads[k], st, reps, runs[k]);
    double single = 0;
    for (std::size_t k = 0; k < threads.size(); ++k) {
      const auto [wall, cpu] = runs[k].median();
      const double rate = double(n) * st / wall;
      if (single == 0) single = rate;  // speedup over the first thread count
      std::printf("%8d %7d %8d %14.4g %12.4g %11.1f %9.2f %14.4g %14.1f\n", n, threads[k], st, rate, st / wall,
                  runs[k].bytes / n, rate / single, double(n) * st / cpu, runs[k].builds_per_period);
      std::fflush(stdout);
    }
  }
}
