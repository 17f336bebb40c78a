// compute_limit: how fast this CPU can do the arithmetic of a grainflow
// step, and how far grainflow is from it (docs/performance.md, "The limit").
//
// The bench case of grainflow_bench (Gamma = 1.44, b = 1.1, W = 26 N/100,
// dt = 0.002, verlet) is settled and run for warm_periods periods, into the
// state the long bench runs spend their time in:
// at N = 100 the bed takes some 20 periods to reach it, its touching pairs
// per particle-step rising from 0.59 in the first period to about 1.0
// (N = 1,000 and 10,000 stay at 0.6-0.7 from the start). Over the next
// count_periods periods the program counts the listed pairs L and the
// touching pairs T per particle-step. A step's work is then
//   L x the contact test (x_i - x_j, y_i - y_j, r^2 < d^2: 5 flops),
//   T x the force (21 flops, one sqrt and one division among them, and the
//       four additions into a_i and a_j),
//   1 x the per-slot passes (kick and drift, kick, the rebuild test, max|v|,
//       gravity: 22 flops),
//   1 x the wall tests (left = x, right = W - x, bottom = y - y_b, each
//       against the radius: 2 flops),
//   C x a wall's force, C the wall contacts per particle-step (Contact's
//       force with len = 1: 11 flops, the two additions into a_i among
//       them),
//   1 / N x the drive, y_b and v_b from one sincos (Vessel::bottom).
// The same arithmetic is then timed on contiguous arrays (no indices, no
// gathers, no scatter, every wall's force on contacts in a row), compiled
// for the widest instruction set of the CPU (sim/dispatch.hpp), over arrays
// of the size of the bed's: its rate
//   1 / (L t_test + T t_force + t_slot + t_wall_test + C t_wall + t_drive / N)
// is the compute limit, the rate of a step whose loads and stores were free
// of indexing and whose arithmetic was fully vectorised. The rate without
// the walls and the drive, 1 / (L t_test + T t_force + t_slot), the limit
// of the rounds before the eleventh, is printed too. The program also
// times grainflow's own steps in the same process, right after, from the
// same state, and prints
// the bytes per particle-step grainflow's loops move. Times are the
// thread's CPU time, which the other processes of a shared machine change
// less than the wall time.
//
//   compute_limit [--n 100,10000] [--rounds 3]

#include "bench/bench_case.hpp"
#include "sim/dispatch.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <sstream>
#include <string>
#include <ctime>
#include <vector>

using namespace grainflow;

namespace {

using bench::dt;

// The contact test of n listed pairs: how many touch.
[[gnu::always_inline]] inline std::int64_t test_body(const double* __restrict xi, const double* __restrict xj,
                                                     const double* __restrict yi, const double* __restrict yj,
                                                     double d2, int n) {
  std::int64_t touching = 0;
  for (int k = 0; k < n; ++k) {
    const double rx = xi[k] - xj[k], ry = yi[k] - yj[k];
    touching += rx * rx + ry * ry < d2;
  }
  return touching;
}
GRAINFLOW_VARIANTS(std::int64_t, test_pairs, test_body,
                   (const double* __restrict xi, const double* __restrict xj, const double* __restrict yi,
                    const double* __restrict yj, double d2, int n),
                   (xi, xj, yi, yj, d2, n))

// The force of n touching pairs (sim/contact.hpp, the same operations), added
// to a_i and subtracted from a_j.
struct PairArrays {
  std::vector<double> xi, xj, yi, yj, vxi, vxj, vyi, vyj, axi, axj, ayi, ayj;
};
#define GRAINFLOW_PAIR_PARAMS                                                                                          \
  (const double* __restrict xi, const double* __restrict xj, const double* __restrict yi, const double* __restrict yj, \
   const double* __restrict vxi, const double* __restrict vxj, const double* __restrict vyi,                           \
   const double* __restrict vyj, double* __restrict axi, double* __restrict axj, double* __restrict ayi,               \
   double* __restrict ayj, double k, double eta, double d, int n)
[[gnu::always_inline]] inline void force_body GRAINFLOW_PAIR_PARAMS {
  for (int m = 0; m < n; ++m) {
    const double rx = xi[m] - xj[m], ry = yi[m] - yj[m];
    const double r = std::sqrt(rx * rx + ry * ry);
    const double s = k * (d - r) / r;
    const double fx = s * rx - eta * (vxi[m] - vxj[m]), fy = s * ry - eta * (vyi[m] - vyj[m]);
    axi[m] += fx;
    ayi[m] += fy;
    axj[m] -= fx;
    ayj[m] -= fy;
  }
}
GRAINFLOW_VARIANTS(void, force_pairs, force_body, GRAINFLOW_PAIR_PARAMS,
                   (xi, xj, yi, yj, vxi, vxj, vyi, vyj, axi, axj, ayi, ayj, k, eta, d, n))

// The per-slot passes of a step: kick and drift, gravity, kick, the
// rebuild test, max|v|^2.
struct SlotArrays {
  std::vector<double> x, y, vx, vy, ax, ay, xb, yb;
};
[[gnu::always_inline]] inline double slot_body(double* __restrict x, double* __restrict y, double* __restrict vx,
                                               double* __restrict vy, double* __restrict ax, double* __restrict ay,
                                               const double* __restrict xb, const double* __restrict yb, double h,
                                               double g, int n) {
  std::int64_t beyond = 0, vmax = 0;
  for (int i = 0; i < n; ++i) {
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
    x[i] += 2 * h * vx[i];
    y[i] += 2 * h * vy[i];
    const double dx = x[i] - xb[i] - h, dy = y[i] - yb[i] - h;
    beyond |= std::int64_t(dx * dx + dy * dy > 1.0);
    ax[i] = 0;
    ay[i] = -g;
  }
  for (int i = 0; i < n; ++i) {
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
    vmax = std::max(vmax, std::bit_cast<std::int64_t>(vx[i] * vx[i] + vy[i] * vy[i]));
  }
  return double(beyond) + std::bit_cast<double>(vmax);
}
GRAINFLOW_VARIANTS(double, slot_pass, slot_body,
                   (double* __restrict x, double* __restrict y, double* __restrict vx, double* __restrict vy,
                    double* __restrict ax, double* __restrict ay, const double* __restrict xb,
                    const double* __restrict yb, double h, double g, int n),
                   (x, y, vx, vy, ax, ay, xb, yb, h, g, n))

// The wall tests of n slots: how many wall contacts (for_each_wall_contact's
// tests, sim/vessel.cpp).
[[gnu::always_inline]] inline std::int64_t wall_test_body(const double* __restrict x, const double* __restrict y,
                                                          double W, double yb, double r, int n) {
  std::int64_t contacts = 0;
  for (int i = 0; i < n; ++i) {
    const double left = x[i], right = W - x[i], bottom = y[i] - yb;
    contacts += std::int64_t(left < r) + std::int64_t(right < r) + std::int64_t(bottom < r);
  }
  return contacts;
}
GRAINFLOW_VARIANTS(std::int64_t, wall_tests, wall_test_body,
                   (const double* __restrict x, const double* __restrict y, double W, double yb, double r, int n),
                   (x, y, W, yb, r, n))

// The force of n wall contacts (Contact with len = 1, as the wall pass),
// each at its distance from the wall along the normal (nx, ny), added to
// a_i. The normals and eta come from arrays, where the wall pass has
// constants for each wall: 4 loads a contact more, which the limit pays.
struct WallArrays {
  std::vector<double> dist, nx, ny, eta, vx, vy, ax, ay;
};
#define GRAINFLOW_WALL_PARAMS                                                                                     \
  (const double* __restrict dist, const double* __restrict nx, const double* __restrict ny,                       \
   const double* __restrict eta, const double* __restrict vx, const double* __restrict vy, double* __restrict ax, \
   double* __restrict ay, double k, double r, double vw, int n)
[[gnu::always_inline]] inline void wall_force_body GRAINFLOW_WALL_PARAMS {
  for (int m = 0; m < n; ++m) {
    const double s = k * (r - dist[m]);
    ax[m] += s * nx[m] - eta[m] * vx[m];
    ay[m] += s * ny[m] - eta[m] * (vy[m] - vw);
  }
}
GRAINFLOW_VARIANTS(void, wall_forces, wall_force_body, GRAINFLOW_WALL_PARAMS,
                   (dist, nx, ny, eta, vx, vy, ax, ay, k, r, vw, n))

// CPU seconds of this thread: on a shared machine the wall time also counts
// the time spent waiting for a core.
double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// CPU seconds per call of f, from enough calls for ~0.2 s, best of 3.
template <class F>
double per_call(F&& f) {
  int calls = 1;
  for (;;) {
    const double t0 = cpu_now();
    for (int c = 0; c < calls; ++c) f();
    if (cpu_now() - t0 > 0.05) break;
    calls *= 2;
  }
  calls *= 4;
  double best = 1e30;
  for (int r = 0; r < 3; ++r) {
    const double t0 = cpu_now();
    for (int c = 0; c < calls; ++c) f();
    best = std::min(best, (cpu_now() - t0) / calls);
  }
  return best;
}

volatile double sink;  // keeps the timed results alive

constexpr int warm_periods = 31, count_periods = 10;

void one(int n, int rounds) {
  sim::System s = bench::settled_bed(n, 1, warm_periods);
  const int period = bench::steps_per_period();

  // L, T and C over count_periods periods, from the list the steps use.
  double listed = 0, touching = 0, wall_contacts = 0;
  const double W = s.vessel.W, r_wall = s.walls.radius;
  const double d2 = s.contact.d * s.contact.d;
  const int counted = count_periods * period;
  for (int i = 0; i < counted; ++i) {
    sim::step(s, sim::Integrator::verlet, dt);
    for (int t = 0; t < s.neighbors.parts(); ++t)
      for (const auto* q : {&s.neighbors.part(t).pairs, &s.neighbors.part(t).straddling}) {
        listed += double(q->size());
        for (std::size_t k = 0; k < q->size(); ++k) {
          const double rx = s.p.x[q->i[k]] - s.p.x[q->j[k]], ry = s.p.y[q->i[k]] - s.p.y[q->j[k]];
          touching += rx * rx + ry * ry < d2;
        }
      }
    wall_contacts += double(wall_tests(s.p.x.data(), s.p.y.data(), W, s.vessel.bottom_y(s.t), r_wall, n));
  }
  const double L = listed / (double(n) * counted), T = touching / (double(n) * counted),
               C = wall_contacts / (double(n) * counted);

  // Arrays of the bed's sizes, filled from the bed's own pairs and slots,
  // so that the share of touching pairs is the bed's.
  const int nl = int(std::lround(L * n)), nt = std::max(1, int(std::lround(T * n)));
  std::vector<double> xi(static_cast<std::size_t>(nl)), xj(xi), yi(xi), yj(xi);
  PairArrays pa;
  for (auto* v :
       {&pa.xi, &pa.xj, &pa.yi, &pa.yj, &pa.vxi, &pa.vxj, &pa.vyi, &pa.vyj, &pa.axi, &pa.axj, &pa.ayi, &pa.ayj})
    v->assign(std::size_t(nt), 0.0);
  {
    const auto& q = s.neighbors.part(0).pairs;
    int m = 0;
    for (int k = 0; k < nl; ++k) {
      const std::size_t e = std::size_t(k) % q.size();
      const int i = q.i[e], j = q.j[e];
      xi[std::size_t(k)] = s.p.x[i];
      xj[std::size_t(k)] = s.p.x[j];
      yi[std::size_t(k)] = s.p.y[i];
      yj[std::size_t(k)] = s.p.y[j];
      const double rx = s.p.x[i] - s.p.x[j], ry = s.p.y[i] - s.p.y[j];
      if (m < nt && rx * rx + ry * ry < d2) {
        pa.xi[std::size_t(m)] = s.p.x[i], pa.xj[std::size_t(m)] = s.p.x[j];
        pa.yi[std::size_t(m)] = s.p.y[i], pa.yj[std::size_t(m)] = s.p.y[j];
        pa.vxi[std::size_t(m)] = s.p.vx()[i], pa.vxj[std::size_t(m)] = s.p.vx()[j];
        pa.vyi[std::size_t(m)] = s.p.vy()[i], pa.vyj[std::size_t(m)] = s.p.vy()[j];
        ++m;
      }
    }
    for (; m < nt; ++m) pa.xi[std::size_t(m)] = 0.5, pa.xj[std::size_t(m)] = 0.0;  // a touching pair
  }
  SlotArrays sa;
  // The limit's passes take each component in an array of its own.
  const Eigen::ArrayXd vx = s.p.vx(), vy = s.p.vy(), ax = s.p.ax(), ay = s.p.ay();
  using Copy = std::pair<std::vector<double>*, const Eigen::ArrayXd*>;
  for (auto [v, src] : std::initializer_list<Copy>{{&sa.x, &s.p.x},
                                                   {&sa.y, &s.p.y},
                                                   {&sa.vx, &vx},
                                                   {&sa.vy, &vy},
                                                   {&sa.ax, &ax},
                                                   {&sa.ay, &ay},
                                                   {&sa.xb, &s.p.x},
                                                   {&sa.yb, &s.p.y}})
    v->assign(src->data(), src->data() + n);

  // The wall contacts of the bed's last state, repeated to C n of them.
  const int nc = std::max(1, int(std::lround(C * n)));
  WallArrays wa;
  {
    const double yb = s.vessel.bottom_y(s.t);
    struct Touch {
      double dist, nx, ny, eta;
      int slot;
    };
    std::vector<Touch> touches;
    for (int k = 0; k < n; ++k) {
      if (s.p.x[k] < r_wall) touches.push_back({s.p.x[k], 1, 0, s.walls.eta_side, k});
      if (W - s.p.x[k] < r_wall) touches.push_back({W - s.p.x[k], -1, 0, s.walls.eta_side, k});
      if (s.p.y[k] - yb < r_wall) touches.push_back({s.p.y[k] - yb, 0, 1, s.walls.eta_bottom, k});
    }
    if (touches.empty()) touches.push_back({0.5 * r_wall, 0, 1, s.walls.eta_bottom, 0});
    for (auto* v : {&wa.dist, &wa.nx, &wa.ny, &wa.eta, &wa.vx, &wa.vy, &wa.ax, &wa.ay}) v->assign(std::size_t(nc), 0.0);
    for (int m = 0; m < nc; ++m) {
      const Touch& c = touches[std::size_t(m) % touches.size()];
      wa.dist[std::size_t(m)] = c.dist, wa.nx[std::size_t(m)] = c.nx, wa.ny[std::size_t(m)] = c.ny;
      wa.eta[std::size_t(m)] = c.eta;
      wa.vx[std::size_t(m)] = s.p.vx()[c.slot], wa.vy[std::size_t(m)] = s.p.vy()[c.slot];
    }
  }

  std::printf("%7d %6s %6.2f %6.2f %6.3f", n, sim::isa_name(sim::isa()), L, T, C);
  const double k = s.contact.k, eta = s.contact.eta, d = s.contact.d;
  std::vector<double> limit, pairs_limit, ours, test_ns, force_ns, slot_ns, wall_ns, drive_ns;
  for (int r = 0; r < rounds; ++r) {
    const double t_test =
        per_call([&] { sink = double(test_pairs(xi.data(), xj.data(), yi.data(), yj.data(), d2, nl)); });
    const double t_force = per_call([&] {
      force_pairs(pa.xi.data(), pa.xj.data(), pa.yi.data(), pa.yj.data(), pa.vxi.data(), pa.vxj.data(), pa.vyi.data(),
                  pa.vyj.data(), pa.axi.data(), pa.axj.data(), pa.ayi.data(), pa.ayj.data(), k, eta, d, nt);
    });
    const double t_slot = per_call([&] {
      sink = slot_pass(sa.x.data(), sa.y.data(), sa.vx.data(), sa.vy.data(), sa.ax.data(), sa.ay.data(), sa.xb.data(),
                       sa.yb.data(), 1e-12, 0.0, n);
    });
    const double t_wall_test =
        per_call([&] { sink = double(wall_tests(sa.x.data(), sa.y.data(), W, 0.3 * r_wall, r_wall, n)); });
    const double t_wall = per_call([&] {
      wall_forces(wa.dist.data(), wa.nx.data(), wa.ny.data(), wa.eta.data(), wa.vx.data(), wa.vy.data(), wa.ax.data(),
                  wa.ay.data(), s.walls.k, r_wall, 0.1, nc);
    });
    // A new time for every call, as every step has.
    double t_drive_at = s.t;
    const double t_drive = per_call([&] {
      t_drive_at += dt;
      const sim::Vessel::Bottom b = s.vessel.bottom(t_drive_at);
      sink = b.y + b.v;
    });
    pairs_limit.push_back(n / (t_test + t_force + t_slot));
    limit.push_back(n / (t_test + t_force + t_slot + t_wall_test + t_wall + t_drive));
    test_ns.push_back(1e9 * t_test / n);
    force_ns.push_back(1e9 * t_force / n);
    slot_ns.push_back(1e9 * t_slot / n);
    wall_ns.push_back(1e9 * (t_wall_test + t_wall) / n);
    drive_ns.push_back(1e9 * t_drive / n);
    const int steps = std::max(period, int(2e7 / n));
    const double t0 = cpu_now();
    for (int i = 0; i < steps; ++i) sim::step(s, sim::Integrator::verlet, dt);
    ours.push_back(double(n) * steps / (cpu_now() - t0));
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const double lim = median(limit), got = median(ours), pairs_lim = median(pairs_limit);
  // Flops per particle-step (the drive's sincos not counted); bytes that
  // grainflow's loops load and store (sim/contact.cpp, the touching lanes
  // only: 8 B of indices and 32 B of positions per listed pair; per touching
  // pair 24 B of slots and differences picked, 16 B read and 16 B written
  // by the springs, 8 + 16 B of picked slots and springs, 32 B of
  // velocities and 32 B of a_i, a_j read, and 32 B written by the scatter;
  // the slot passes 224 B, with the end kick's loads of v_i and a_i that
  // the wall pass makes; the wall tests 16 B of positions per slot, and
  // the store of a_i per wall contact, 16 B, an upper bound: the wall pass
  // stores a block of 4 or 8 slots once for all its contacts).
  const double flops = 5 * L + 21 * T + 22 + 2 + 11 * C, bytes = 40 * L + 176 * T + 224 + 16 + 16 * C;
  std::printf(" %7.1f %7.0f %7.2f %7.2f %7.2f %7.2f %7.2f %11.3g %11.3g %11.3g %7.2f %7.2f %11.3g\n", flops, bytes,
              median(test_ns), median(force_ns), median(slot_ns), median(wall_ns), median(drive_ns), pairs_lim, lim,
              got, pairs_lim / got, lim / got, lim * flops);
  std::fflush(stdout);
}

std::vector<int> int_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');) v.push_back(std::stoi(item));
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> ns = {100, 10000};
  int rounds = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--n") ns = int_list(argv[i + 1]);
    else if (a == "--rounds") rounds = std::stoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: compute_limit [--n 100,10000] [--rounds 3]\n");
      return 2;
    }
  }
  std::printf(
      "# L, T: listed and touching pairs per particle-step, C: wall contacts; limit: particle-steps/s of the\n"
      "# same arithmetic on contiguous arrays (ns-*: its parts per particle-step), pairs-lim: without the\n"
      "# walls and the drive; grainflow: its steps in the same process, per CPU second; median of %d rounds\n",
      rounds);
  std::printf("%7s %6s %6s %6s %6s %7s %7s %7s %7s %7s %7s %7s %11s %11s %11s %7s %7s %11s\n", "N", "isa", "L", "T",
              "C", "flops", "bytes", "ns-test", "ns-force", "ns-slot", "ns-wall", "ns-drive", "pairs-lim", "limit",
              "grainflow", "ratio-p", "ratio", "flop/s@lim");
  for (int n : ns) one(n, rounds);
}
