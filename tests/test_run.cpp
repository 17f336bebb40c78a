// Whole runs: the settled bed, determinism, the neighbor list against all
// pairs, the run's control hooks, and a short physics check.

#include "sim/contact.hpp"
#include "sim/integrator.hpp"
#include "sim/run.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <thread>
#include <random>
#include <type_traits>

using namespace grainflow::sim;
namespace test = grainflow::test;

namespace {

Params short_run(double gamma, std::uint64_t seed = 1) {
  Params p;
  p.gamma = gamma;
  p.seed = seed;
  p.periods_transient = 5;
  p.periods_measure = 10;
  p.snapshot_every = 5;
  return p;
}

using test::same_bits;

}  // namespace

TEST_CASE("100 settled particles overlap by less than 2% of d and all lie inside the vessel") {
  const Params prm;
  const Derived d = derive(prm);
  System s = initial_system(prm, d);
  const Settling st = settle(s, prm, d);
  CHECK(st.converged);
  const double yb = s.vessel.bottom_y(0);
  for (int i = 0; i < s.p.size(); ++i) {
    CHECK(s.p.x[i] > 0);
    CHECK(s.p.x[i] < prm.width);
    CHECK(s.p.y[i] > yb);
  }
  const double worst = grainflow::test::largest_overlap(s, prm.diameter);
  MESSAGE("largest overlap / d = " << worst << ", settled after t = " << st.time);
  CHECK(worst < 0.02);
}

TEST_CASE("the same parameters and seed give bit-identical J, R, flow and snapshots") {
  const Params prm = short_run(1.44, 3);
  std::vector<Snapshot> a, b;
  const RunResult ra = run(prm, {nullptr, [&](const Snapshot& s) { a.push_back(s); }, nullptr});
  const RunResult rb = run(prm, {nullptr, [&](const Snapshot& s) { b.push_back(s); }, nullptr});
  CHECK(std::memcmp(&ra.J, &rb.J, sizeof ra.J) == 0);
  CHECK(std::memcmp(&ra.R, &rb.R, sizeof ra.R) == 0);
  CHECK(same_bits(ra.flow.jx, rb.flow.jx));
  CHECK(same_bits(ra.flow.jy, rb.flow.jy));
  CHECK(ra.steps == rb.steps);
  REQUIRE(a.size() == b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    CHECK(same_bits(a[k].x, b[k].x));
    CHECK(same_bits(a[k].vy, b[k].vy));
  }
}

TEST_CASE("snapshot_count predicts the snapshots a run takes") {
  for (int every : {0, 1, 3, 10}) {
    Params prm = short_run(1.44, 1);
    prm.snapshot_every = every;
    int taken = 0;
    run(prm, {nullptr, [&](const Snapshot&) { ++taken; }, nullptr});
    CHECK(taken == snapshot_count(prm));
  }
}

TEST_CASE("another seed gives another run") { CHECK(run(short_run(1.44, 1)).J != run(short_run(1.44, 2)).J); }

TEST_CASE("the neighbor list gives the forces of a plain all-pairs loop to 1e-12") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(0, 40), vel(-1, 1);
  const ContactLaw law{494.0, 1.05, 2.0};
  for (int trial = 0; trial < 5; ++trial) {
    Particles p(400);  // dense enough for many overlaps
    for (int i = 0; i < p.size(); ++i) {
      p.x[i] = pos(rng);
      p.y[i] = pos(rng);
      p.vx()[i] = vel(rng);
      p.vy()[i] = vel(rng);
    }
    NeighborList nl(2.0, 0.4);
    nl.update(p);  // sorts the slots by cell; the reference sees the same slots
    Particles ref = p;
    p.ax().setZero();
    p.ay().setZero();
    ref.ax().setZero();
    ref.ay().setZero();
    add_contact_forces(law, nl, p);
    add_contact_forces_all_pairs(law, ref);
    const double scale = ref.ax().abs().maxCoeff() + ref.ay().abs().maxCoeff();
    CHECK(scale > 0);
    CHECK((p.ax() - ref.ax()).abs().maxCoeff() <= 1e-12 * scale);
    CHECK((p.ay() - ref.ay()).abs().maxCoeff() <= 1e-12 * scale);
  }
}

TEST_CASE("the cell sort and sort_by_id carry every per-particle array with its particle") {
  // Every array of slot s holds a value made from the particle id[s] and the
  // array's place in for_each_array: an array the permutation left out would
  // keep values of another particle. 300 particles at random in a 60 x 60
  // box: the cell sort moves nearly all of them.
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> pos(0, 60);
  Particles p(300);
  int a = 0;
  for_each_array(
      [&](const char*, auto&& v) {
        if constexpr (!std::is_same_v<std::decay_t<decltype(v)>, std::vector<std::int32_t>>)
          for (int s = 0; s < p.size(); ++s) v[s] = a < 2 ? pos(rng) : 1000.0 * a + s;
        ++a;
      },
      p);
  const Particles before = p;
  const auto carried = [&](const Particles& q) {
    bool all = true;
    for_each_array(
        [&](const char*, const auto& now, const auto& then) {
          for (int s = 0; s < q.size(); ++s) all = all && now[s] == then[q.id[std::size_t(s)]];
        },
        q, before);
    return all;
  };
  NeighborList nl(2.0, 0.4);
  nl.update(p);
  int moved = 0;
  for (int s = 0; s < p.size(); ++s) moved += p.id[std::size_t(s)] != s;
  CHECK(moved > 250);
  CHECK(carried(p));
  nl.sort_by_id(p);
  for (int s = 0; s < p.size(); ++s) REQUIRE(p.id[std::size_t(s)] == s);
  CHECK(carried(p));
}

TEST_CASE("samples fall on the phase where the bottom is at y = 0, moving up") {
  const Params prm = short_run(1.44);
  std::vector<Snapshot> snaps;
  run(prm, {nullptr, [&](const Snapshot& s) { snaps.push_back(s); }, nullptr});
  // the settled state, then samples n = 0, 5, 10, 15
  REQUIRE(snaps.size() == 5);
  CHECK(snaps[0].period == -1);
  CHECK(snaps[0].bottom_y == prm.amplitude);
  const double T = derive(prm).T;
  for (std::size_t k = 1; k < snaps.size(); ++k) {
    CHECK(snaps[k].period == int(5 * (k - 1)));
    CHECK(snaps[k].time == test::relative(0.75 * T + snaps[k].period * T, 1e-14));  // computed so
    CHECK(std::abs(snaps[k].bottom_y) < 1e-12);
    // y_b = 0 also at T/4 + nT, moving down: the velocity tells them apart.
    const Vessel vessel{prm.width, derive(prm).b, derive(prm).omega0, true};
    CHECK(vessel.bottom(snaps[k].time).v > 0);
    CHECK(snaps[k].x.size() == 100);
  }
}

TEST_CASE("at the sampling phase a bed riding the bottom moves up with it at b omega0") {
  // At Gamma = 0.5 < 1 the bed never leaves the bottom: every particle moves
  // with the vessel, v_w(3T/4) = -b omega0 sin(3 pi / 2) = +b omega0 = 0.742.
  // Sampled at T/4 the mean would be -0.742, at T/2 or T 0. Measured: 0.763
  // at all four samples, 2.9% more: the bed is a column of springs whose
  // compression follows the bottom's acceleration, and at 3T/4 that
  // compression is being released (the acceleration grows from 0 towards
  // -b omega0^2), adding to the bed's upward speed. 5% allows for it.
  const Params prm = short_run(0.5);
  const Derived d = derive(prm);
  const std::vector<Snapshot> snaps = test::snapshots_of(prm);
  REQUIRE(snaps.size() == 5);
  for (std::size_t k = 1; k < snaps.size(); ++k) {
    const double mean_vy = test::mean(snaps[k].vy);
    MESSAGE("sample " << snaps[k].period << ": mean vy " << mean_vy << ", b omega0 " << d.b * d.omega0);
    CHECK(mean_vy == test::relative(d.b * d.omega0, 0.05));
  }
}

TEST_CASE("the wall law run builds takes side and bottom damping and the radius d/2 from the parameters") {
  // initial_system is the System run() steps. Three particles far apart, one
  // at each wall, with the vessel vibrating at T/4 (y_b = 0, v_w = -b omega0):
  // each feels k delta n_w - eta_w (v - v_w) of its own wall (docs/model.md).
  Params prm;
  prm.particles = 3;
  prm.diameter = 2.4;  // radius 1.2, not the default 1
  prm.lattice_spacing = 3;
  prm.side_damping = 7;
  prm.bottom_damping = 3;
  const Derived d = derive(prm);
  System s = initial_system(prm, d);
  CHECK(s.walls.radius == 1.2);
  CHECK(s.walls.eta_side == 7);
  CHECK(s.walls.eta_bottom == 3);
  CHECK(s.walls.k == d.k);
  s.vessel.vibrating = true;
  s.t = d.T / 4;
  const double vw = -d.b * d.omega0, W = prm.width, k = d.k;
  REQUIRE(std::abs(s.vessel.bottom_y(s.t)) < 1e-12);
  struct Case {
    double x, y, vx, vy, ax, ay;
  };
  const Case cases[3] = {
      // the left wall, 0.2 inside its reach
      {1.0, 12, -1, 0.5, k * 0.2 + 7 * 1, -7 * (0.5 - vw) - 1},
      // the right wall, 0.1 inside
      {W - 1.1, 20, 2, 0, -(k * 0.1 + 7 * 2), -7 * (0 - vw) - 1},
      // the bottom, 0.3 inside
      {13, 0.9, 0.4, -1, -3 * 0.4, k * 0.3 - 3 * (-1 - vw) - 1},
  };
  for (int i = 0; i < 3; ++i) {
    const int slot = int(std::find(s.p.id.begin(), s.p.id.end(), i) - s.p.id.begin());
    s.p.x[slot] = cases[i].x;
    s.p.y[slot] = cases[i].y;
    s.p.vx()[slot] = cases[i].vx;
    s.p.vy()[slot] = cases[i].vy;
  }
  s.neighbors.invalidate();
  s.compute_forces();
  for (int i = 0; i < 3; ++i) {
    const int slot = int(std::find(s.p.id.begin(), s.p.id.end(), i) - s.p.id.begin());
    CAPTURE(i);
    // A handful of operations on numbers of order k: a few ulps.
    CHECK(s.p.ax()[slot] == test::relative(cases[i].ax, 1e-12));
    CHECK(s.p.ay()[slot] == test::relative(cases[i].ay, 1e-12));
  }
}

TEST_CASE("the flow is averaged over exactly periods_measure intervals, those after the transient") {
  // Every sample is a snapshot and every period a checkpoint: J(X,Y) is
  // recomputed from the snapshots n = periods_transient .. total alone, and
  // the checkpoints count the intervals summed so far.
  Params prm = short_run(2.0);
  prm.snapshot_every = 1;
  prm.checkpoint_every = 1;
  const Derived d = derive(prm);
  std::vector<CellSample> measured;
  std::vector<std::pair<int, int>> intervals;  // (period, intervals summed)
  const RunResult r = run(prm, {.on_snapshot =
                                    [&](const Snapshot& s) {
                                      if (s.period < prm.periods_transient) return;
                                      CellSample c(s.x.size());
                                      for (std::size_t i = 0; i < s.x.size(); ++i)
                                        c[i] = cell_of(s.x[i], s.y[i] - s.bottom_y, prm.diameter, d.columns);
                                      measured.push_back(c);
                                    },
                                .on_checkpoint =
                                    [&](const Checkpoint& c) {
                                      intervals.push_back({c.period, c.flow_intervals});
                                    }});
  REQUIRE(measured.size() == std::size_t(prm.periods_measure + 1));
  const FlowField expected = measure_flow(measured, d.columns);
  REQUIRE(total_flow(expected) > 0);  // Gamma = 2: particles change cells
  CHECK(r.flow == expected);
  CHECK(r.J == total_flow(expected));
  REQUIRE(intervals.size() == std::size_t(prm.periods_transient + prm.periods_measure));
  for (const auto& [period, count] : intervals) {
    CAPTURE(period);
    CHECK(count == std::max(0, period - prm.periods_transient));
  }
}

TEST_CASE("verlet and euler differ in a run by Euler's g dt^2 / 2 per step of free fall") {
  // One particle, no settling, falling from rest far above the bottom until
  // the first sample at t = 3T/4 = 4.12. Verlet is exact for the constant
  // force; semi-implicit Euler (v += a dt, x += v dt) falls g dt^2 / 2
  // further in every step: g t dt_max / 2 in all, less by at most
  // dt_max^2 / 2 for the one step shortened to land on t (5e-4 relative).
  // The speed stays below alpha / dt_max = 5, so every other step is dt_max.
  const Params prm = test::free_fall_run(Integrator::verlet);
  const Derived d = derive(prm);
  auto first_sample = [&](Integrator integrator) {
    const std::vector<Snapshot> snaps = test::snapshots_of(test::free_fall_run(integrator));
    REQUIRE(snaps.size() == 3);
    REQUIRE(snaps[1].period == 0);
    return snaps[1];
  };
  const Snapshot v = first_sample(Integrator::verlet), e = first_sample(Integrator::euler);
  const double t = 0.75 * d.T, y0 = d.b + 1 + 18;
  REQUIRE(y0 - t * t / 2 > d.b + 1);  // still in the air
  MESSAGE("verlet y " << v.y[0] << ", euler y " << e.y[0] << ", difference " << v.y[0] - e.y[0]);
  // Rounding only: about an ulp of y per step over 2,060 steps.
  CHECK(v.y[0] == test::relative(y0 - t * t / 2, 1e-12));
  CHECK(v.vy[0] == test::relative(-t, 1e-12));
  CHECK(e.vy[0] == test::relative(-t, 1e-12));
  CHECK(v.y[0] - e.y[0] == test::relative(prm.gravity * t * d.dt_max / 2, 1e-3));
}

TEST_CASE("rolls at Gamma = 2.71 go up in the centre and down along the walls, whatever the seed") {
  // Sum of J_y over the central columns 5-7 and over the wall columns 0 and
  // 12 (test::rolls). Measured at 20 + 40 periods, seeds 1-8 (doc_figures
  // seeds --gamma 2.71 --periods 20,40):
  // centre +2.5 to +5.8, walls -7.1 to -10.0; at the default 200 + 400
  // periods +3.0 to +4.7 and -8.2 to -9.4. 60 periods already give the
  // sign with a margin of more than 2 in the centre and 7 at the walls.
  for (std::uint64_t seed : {1, 2, 3}) {
    Params prm = short_run(2.71, seed);
    prm.periods_transient = 20;
    prm.periods_measure = 40;
    prm.snapshot_every = 0;
    const auto [centre, walls] = test::rolls(run(prm).flow);
    MESSAGE("seed " << seed << ": centre " << centre << ", walls " << walls);
    CHECK(centre > 1);
    CHECK(walls < -3);
  }
}

TEST_CASE("J and R of a default run at Gamma = 2.71 lie where docs/reproduction.md puts them") {
  // docs/reproduction.md, default periods: J = 2.940 +- 0.059, R = 1.775 +-
  // 0.093 over 3 seeds. Over seeds 1-8 (bench/doc_figures seeds): J
  // 2.68-3.15 (sd 0.14), R 1.65-1.86 (sd 0.08). The windows are those means
  // +- 0.5 and +- 0.35, more than 3.5 seed standard deviations; a factor 2
  // in J (a displacement counted once, or M doubled), or rolls that do not
  // reach the surface rows, fall outside.
  Params prm;
  prm.gamma = 2.71;
  prm.snapshot_every = 0;
  const RunResult r = run(prm);
  MESSAGE("J " << r.J << ", R " << r.R);
  CHECK(r.J > 2.44);
  CHECK(r.J < 3.44);
  CHECK(r.R > 1.42);
  CHECK(r.R < 2.13);
}

TEST_CASE("progress is reported after every period and ends at 1") {
  const Params prm = short_run(1.44);
  std::vector<Progress> seen;
  const RunResult r = run(prm, {[&](const Progress& p) { seen.push_back(p); }, nullptr, nullptr});
  REQUIRE(seen.size() == 1 + 16);  // after settling, then samples 0..15
  CHECK(seen.back().fraction == 1.0);
  CHECK(seen.back().periods_done == 15);
  CHECK(seen.back().periods_total == 15);
  // The step count, settling included, grows with every period to the run's total.
  CHECK(seen.front().steps == r.settling.steps);
  for (std::size_t i = 2; i < seen.size(); ++i) CHECK(seen[i].steps > seen[i - 1].steps);
  CHECK(seen.back().steps == r.steps);
}

TEST_CASE("a cancelled run stops within a period") {
  const Params prm = short_run(1.44);
  std::atomic<bool> cancel{false};
  int reports = 0;
  const RunResult r = run(prm, {[&](const Progress& p) {
                                  ++reports;
                                  if (p.periods_done == 3) cancel = true;
                                },
                                nullptr, &cancel});
  CHECK(r.status == RunStatus::cancelled);
  CHECK(reports == 5);  // settling, samples 0..3
}

TEST_CASE("invalid parameters are refused before anything runs") {
  Params p;
  p.particles = 0;
  CHECK_THROWS_AS(run(p), std::invalid_argument);
}

TEST_CASE("a short run: J at Gamma = 0.5 is far below J at Gamma = 2.0") {
  Params low = short_run(0.5), high = short_run(2.0);
  low.periods_transient = high.periods_transient = 10;
  low.periods_measure = high.periods_measure = 30;
  const double J_low = run(low).J, J_high = run(high).J;
  MESSAGE("J(0.5) = " << J_low << ", J(2.0) = " << J_high);
  CHECK(J_low < 0.2 * J_high);
}

namespace {

// A run of one particle whose every step is 1e-12 long: a period would take
// about 5e12 steps, hours of running.
Params endless_run(double settle_time_max) {
  Params p;
  p.particles = 1;
  p.dt_max = 1e-12;
  p.settle_time_max = settle_time_max;
  p.periods_transient = 1;
  p.periods_measure = 1;
  return p;
}

// Runs prm on a thread, sets its cancel flag after 300 ms and says whether
// the run returned within 5 s of that (it would otherwise take hours).
bool stops_after_cancel(const Params& prm, int& ticks) {
  std::atomic<bool> cancel{false};
  RunControl control;
  control.cancel = &cancel;
  control.on_tick = [&] { ++ticks; };
  auto result = std::async(std::launch::async, [&] { return run(prm, control); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  cancel = true;
  const bool returned = result.wait_for(std::chrono::seconds(5)) == std::future_status::ready;
  if (!returned) {  // the run cannot be stopped, and the future would wait for it for hours
    std::fprintf(stderr, "the run did not stop within 5 s of its cancel\n");
    std::abort();
  }
  return result.get().status == RunStatus::cancelled;
}

}  // namespace

TEST_CASE("a cancel stops a run within its settling, however small its time step") {
  int ticks = 0;
  CHECK(stops_after_cancel(endless_run(300), ticks));
  CHECK(ticks >= 2);  // every 100 ms of the 300 ms before the cancel
}

TEST_CASE("a cancel stops a run within a period, however small its time step") {
  int ticks = 0;
  CHECK(stops_after_cancel(endless_run(0), ticks));
  CHECK(ticks >= 2);
}
