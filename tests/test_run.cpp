// Whole runs: the settled bed, determinism, the neighbor list against all
// pairs, the run's control hooks, and a short physics check.

#include "sim/contact.hpp"
#include "sim/integrator.hpp"
#include "sim/run.hpp"

#include <doctest/doctest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <thread>
#include <random>

using namespace grainflow::sim;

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

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

}  // namespace

TEST_CASE("100 settled particles overlap by less than 2% of d and all lie inside the vessel") {
  const Params prm;
  const Derived d = derive(prm);
  System s = initial_system(prm, d);
  const Settling st = settle(s, prm, d);
  CHECK(st.converged);
  const double dmm = prm.diameter, r = dmm / 2, yb = s.vessel.bottom_y(0);
  double worst = 0;
  for (int i = 0; i < s.p.size(); ++i) {
    CHECK(s.p.x[i] > 0);
    CHECK(s.p.x[i] < prm.width);
    CHECK(s.p.y[i] > yb);
    worst = std::max({worst, r - s.p.x[i], r - (prm.width - s.p.x[i]), r - (s.p.y[i] - yb)});
    for (int j = i + 1; j < s.p.size(); ++j)
      worst = std::max(worst, dmm - std::hypot(s.p.x[i] - s.p.x[j], s.p.y[i] - s.p.y[j]));
  }
  MESSAGE("largest overlap / d = " << worst / dmm << ", settled after t = " << st.time);
  CHECK(worst < 0.02 * dmm);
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

TEST_CASE("another seed gives another run") {
  CHECK(run(short_run(1.44, 1)).J != run(short_run(1.44, 2)).J);
}

TEST_CASE("the neighbor list gives the forces of a plain all-pairs loop to 1e-12") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(0, 40), vel(-1, 1);
  const ContactLaw law{494.0, 1.05, 2.0};
  for (int trial = 0; trial < 5; ++trial) {
    Particles p(400);  // dense enough for many overlaps
    for (int i = 0; i < p.size(); ++i) {
      p.x[i] = pos(rng);
      p.y[i] = pos(rng);
      p.vx[i] = vel(rng);
      p.vy[i] = vel(rng);
    }
    NeighborList nl(2.0, 0.4);
    nl.update(p);  // sorts the slots by cell; the reference sees the same slots
    Particles ref = p;
    p.ax.setZero();
    p.ay.setZero();
    ref.ax.setZero();
    ref.ay.setZero();
    add_contact_forces(law, nl, p);
    add_contact_forces_all_pairs(law, ref);
    const double scale = ref.ax.abs().maxCoeff() + ref.ay.abs().maxCoeff();
    CHECK(scale > 0);
    CHECK((p.ax - ref.ax).abs().maxCoeff() <= 1e-12 * scale);
    CHECK((p.ay - ref.ay).abs().maxCoeff() <= 1e-12 * scale);
  }
}

TEST_CASE("samples fall on the phase where the bottom is at y = 0") {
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
    CHECK(snaps[k].time == doctest::Approx(0.75 * T + snaps[k].period * T));
    CHECK(std::abs(snaps[k].bottom_y) < 1e-12);
    CHECK(snaps[k].x.size() == 100);
  }
}

TEST_CASE("progress is reported after every period and ends at 1") {
  const Params prm = short_run(1.44);
  std::vector<Progress> seen;
  run(prm, {[&](const Progress& p) { seen.push_back(p); }, nullptr, nullptr});
  REQUIRE(seen.size() == 1 + 16);  // after settling, then samples 0..15
  CHECK(seen.back().fraction == 1.0);
  CHECK(seen.back().periods_done == 15);
  CHECK(seen.back().periods_total == 15);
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
