// doc_figures: prints the figures that docs/model.md and the README quote
// from runs, each table in its document's own Markdown format, so that a
// document is brought up to date by pasting the output over its table.
//
//   doc_figures checks      docs/model.md "Checks (tests/)" (about 10 s)
//   doc_figures dashpot     docs/model.md "The dashpot and the order of the integrators"
//   doc_figures defaults    docs/model.md "The defaults for periods_transient and
//                           periods_measure": 4 lengths x 8 seeds at Gamma = 1.44 (about 60 s of CPU)
//   doc_figures seeds [--gamma 1.44,2.71] [--seeds 8] [--periods 200,400]
//                           docs/model.md "Seen against the paper": J, R and the rolls per
//                           seed, and their mean and standard deviation (about 2.5 s a run)
//   doc_figures readme      the README's example result and flow lines (a default run)
//
// The wall seconds in `readme` are of this process on whatever else the
// machine is doing, the CPU seconds in `defaults` are the process's own;
// every other figure is deterministic for one build on one kind of CPU
// (docs/model.md, "start").

#include "sim/run.hpp"
#include "tests/model_checks.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <sstream>
#include <string>
#include <vector>

using namespace grainflow;

namespace {

struct Spread {
  double mean = 0, sd = 0, lo = 0, hi = 0;
};

// The sample standard deviation (n - 1), as the sweeps report it.
Spread spread(const std::vector<double>& v) {
  Spread s;
  if (v.empty()) return s;
  s.lo = s.hi = v[0];
  for (double x : v) s.mean += x / double(v.size()), s.lo = std::min(s.lo, x), s.hi = std::max(s.hi, x);
  for (double x : v) s.sd += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(s.sd / double(v.size() - 1)) : 0;
  return s;
}

std::vector<double> numbers(const std::string& text) {
  std::vector<double> out;
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) out.push_back(std::stod(item));
  return out;
}

sim::Params at(double gamma, std::uint64_t seed, int transient, int measure) {
  sim::Params p;
  p.gamma = gamma;
  p.seed = seed;
  p.periods_transient = transient;
  p.periods_measure = measure;
  p.snapshot_every = 0;
  return p;
}

// 12,044 with thousands separators.
std::string grouped(long long n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

// The process's CPU time: unlike the wall time, it does not count the time
// the run waited for a core on a shared machine.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

void checks() {
  const sim::Params paper;
  sim::Params other;
  other.restitution = 0.7;
  other.collision_time = 0.05;
  const test::Collision c1 = test::head_on(sim::Integrator::verlet, paper);
  const test::Collision c2 = test::head_on(sim::Integrator::verlet, other);
  const double drift = test::elastic_lattice_drift(100'000);

  // Free fall with verlet to t = 10: the deviation from y0 - t^2/2.
  const sim::Derived d = sim::derive(paper);
  sim::Particles p(1);
  p.y << 100;
  sim::System fall = test::free_space(std::move(p), d, 1);
  sim::advance_to(fall, sim::Integrator::verlet, d.dt_max, paper.alpha, 10);
  const double fall_error = std::abs(fall.p.y[0] - 50) / 50;

  sim::System bed = sim::initial_system(paper, d);
  const sim::Settling st = sim::settle(bed, paper, d);
  const double overlap = test::largest_overlap(bed, paper.diameter);

  sim::Params low = at(0.5, 1, 10, 30), high = at(2.0, 1, 10, 30);
  const double J_low = sim::run(low).J, J_high = sim::run(high).J;

  const double t = 0.75 * d.T;
  const double euler_ahead = test::snapshots_of(test::free_fall_run(sim::Integrator::verlet))[1].y[0] -
                             test::snapshots_of(test::free_fall_run(sim::Integrator::euler))[1].y[0];

  sim::Params riding = at(0.5, 1, 5, 10);
  riding.snapshot_every = 5;
  const sim::Derived dr = sim::derive(riding);
  double vy_lo = 1e300, vy_hi = -1e300;
  for (const sim::Snapshot& s : test::snapshots_of(riding))
    if (s.period >= 0) vy_lo = std::min(vy_lo, test::mean(s.vy)), vy_hi = std::max(vy_hi, test::mean(s.vy));

  std::printf("| check of the specification | test | measured |\n|---|---|---|\n");
  std::printf(
      "| head-on collision: restitution within 1%% of e, duration within 2%% of t_col | `test_collision.cpp` | "
      "%+.2f%% and %+.2f%% (e = 0.9, t_col = 0.1); %+.2f%% and %+.2f%% (e = 0.7, t_col = 0.05); the errors are "
      "first order in dt (above) |\n",
      100 * (c1.restitution / 0.9 - 1), 100 * (c1.duration / 0.1 - 1), 100 * (c2.restitution / 0.7 - 1),
      100 * (c2.duration / 0.05 - 1));
  std::printf(
      "| eta = 0, no gravity, no walls: energy drift < 1e-4 over 1e5 verlet steps | `test_energy.cpp` | %.3g "
      "(36 disks colliding from a lattice of spacing 2.2); the error comes from the kinks of the force where "
      "contacts begin and end and scales as dt^2 |\n",
      drift);
  std::printf(
      "| free fall y0 - t^2/2 | `test_energy.cpp` | exact to rounding with verlet (%.1g relative at t = 10) |\n",
      fall_error);
  std::printf(
      "| 100 settled particles: overlap < 2%% of d, none outside | `test_run.cpp` | largest overlap %.2f%% of "
      "d; settled at t = %.1f (%s steps) |\n",
      100 * overlap, st.time, grouped(st.steps).c_str());
  std::printf("| bit-identical J, R, snapshots for the same seed | `test_run.cpp` | |\n");
  std::printf("| flow measurement on hand-made sequences | `test_flow.cpp` | |\n");
  std::printf(
      "| short runs: J(Gamma = 0.5) far below J(Gamma = 2.0) | `test_run.cpp` | J(0.5) = %.3g, J(2.0) = %.4g "
      "(10 + 30 periods) |\n",
      J_low, J_high);
  std::printf(
      "| `integrator` is used: one particle's free fall in a run to t = 3T/4 | `test_run.cpp` | verlet exact; euler "
      "%.5f lower, against g t dt_max / 2 = %.5f |\n",
      euler_ahead, t * d.dt_max / 2);
  std::printf(
      "| J(X,Y) averages exactly periods_measure intervals | `test_run.cpp` | recomputed from the snapshots, equal "
      "to the last bit |\n");
  std::printf(
      "| samples at 3T/4, the vessel moving up | `test_run.cpp` | a bed riding the bottom at Gamma = 0.5: mean vy "
      "%.3f-%.3f against b omega0 = %.3f |\n",
      vy_lo, vy_hi, dr.b * dr.omega0);
  std::printf(
      "| rolls up in the centre, down at the walls (Gamma = 2.71); J and R of a default run there | "
      "`test_run.cpp` | the seeds table below |\n");
}

void dashpot() {
  std::printf("| dt | restitution / e - 1 | duration / t_col - 1 |\n|---|---|---|\n");
  for (int per : {50, 500, 5000}) {
    sim::Params prm;
    prm.dt_max = 0.1 / per;
    const test::Collision c = test::head_on(sim::Integrator::verlet, prm);
    std::printf("| t_col / %d | %.2e | %.2e |\n", per, c.restitution / 0.9 - 1, c.duration / 0.1 - 1);
  }
}

void defaults() {
  const int seeds = 8;
  std::printf(
      "| periods_transient | periods_measure | mean J | sd | sd/mean | sd/mean of the %d-seed mean | CPU s per "
      "run |\n|---|---|---|---|---|---|---|\n",
      seeds);
  for (auto [transient, measure] : {std::pair{50, 200}, {100, 400}, {200, 400}, {100, 800}}) {
    std::vector<double> J;
    const double cpu0 = cpu_seconds();
    for (int seed = 1; seed <= seeds; ++seed)
      J.push_back(sim::run(at(1.44, std::uint64_t(seed), transient, measure)).J);
    const double cpu = (cpu_seconds() - cpu0) / seeds;
    const Spread s = spread(J);
    std::printf("| %d | %d | %.3f | %.3f | %.0f%% | %.0f%% | %.1f |\n", transient, measure, s.mean, s.sd,
                100 * s.sd / s.mean, 100 * s.sd / s.mean / std::sqrt(double(seeds)), cpu);
    std::fflush(stdout);
  }
}

void seeds(const std::vector<double>& gammas, int n, int transient, int measure) {
  std::printf(
      "| Gamma | seed | J | R | J_y centre (columns 5-7) | J_y walls (columns 0, 12) |\n"
      "|---|---|---|---|---|---|\n");
  for (double gamma : gammas) {
    std::vector<double> J, R, up, down;
    for (int seed = 1; seed <= n; ++seed) {
      const sim::RunResult r = sim::run(at(gamma, std::uint64_t(seed), transient, measure));
      const test::Rolls rolls = test::rolls(r.flow);
      J.push_back(r.J), R.push_back(r.R), up.push_back(rolls.centre), down.push_back(rolls.walls);
      std::printf("| %.2f | %d | %.3f | %.3f | %+.3f | %+.3f |\n", gamma, seed, r.J, r.R, rolls.centre, rolls.walls);
      std::fflush(stdout);
    }
    if (n < 2) continue;
    const Spread j = spread(J), q = spread(R), u = spread(up), w = spread(down);
    std::printf("| %.2f | mean +- sd | %.3f +- %.3f | %.3f +- %.3f | %+.3f +- %.3f | %+.3f +- %.3f |\n", gamma, j.mean,
                j.sd, q.mean, q.sd, u.mean, u.sd, w.mean, w.sd);
    std::printf("| %.2f | range | %.3f-%.3f | %.3f-%.3f | %+.3f to %+.3f | %+.3f to %+.3f |\n", gamma, j.lo, j.hi, q.lo,
                q.hi, u.lo, u.hi, w.lo, w.hi);
  }
}

void readme() {
  sim::Params prm;
  const sim::RunResult r = sim::run(prm);
  const sim::Derived& d = r.derived;
  std::printf(
      "{\"J\":%.3f,\"R\":%.3f,\"Ybar\":%d,\"surface_height\":%.2f,\"derived\":{\"k\":%.2f,\"eta\":%.4f,"
      "\"omega0\":%.4f,\"T\":%.2f,...},\n \"steps\":%lld,\"sim_time\":%.1f,\"wall_seconds\":%.1f,...}\n",
      r.J, r.R, r.Ybar, r.surface_height, d.k, d.eta, d.omega0, d.T, (long long)r.steps, r.sim_time, r.wall_seconds);
  std::printf(
      "{\"cell_size\":%.1f,\"columns\":%d,\"rows\":%d,\"cells\":[{\"X\":0,\"Y\":0,\"jx\":%.1f,\"jy\":%.1f},...],"
      "\"row_flow\":[...],\"Ybar\":%d,\"J\":%.3f}\n",
      prm.diameter, r.flow.columns, r.flow.rows, r.flow.Jx(0, 0), r.flow.Jy(0, 0), r.Ybar, r.J);
  std::printf("steps %s, snapshots %d\n", grouped(r.steps).c_str(), r.snapshots);
}

int usage() {
  std::fprintf(stderr,
               "usage: doc_figures checks | dashpot | defaults | seeds [--gamma G,G] [--seeds N] "
               "[--periods T,M] | readme\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string what = argv[1];
  if (what == "checks") checks();
  else if (what == "dashpot") dashpot();
  else if (what == "defaults") defaults();
  else if (what == "readme") readme();
  else if (what == "seeds") {
    std::vector<double> gammas{1.44, 2.71}, periods{200, 400};
    int n = 8;
    for (int i = 2; i + 1 < argc; i += 2) {
      if (!std::strcmp(argv[i], "--gamma")) gammas = numbers(argv[i + 1]);
      else if (!std::strcmp(argv[i], "--seeds")) n = std::atoi(argv[i + 1]);
      else if (!std::strcmp(argv[i], "--periods")) periods = numbers(argv[i + 1]);
      else return usage();
    }
    if (periods.size() != 2 || n < 1 || gammas.empty()) return usage();
    seeds(gammas, n, int(periods[0]), int(periods[1]));
  } else {
    return usage();
  }
  return 0;
}
