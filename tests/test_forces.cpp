// The optimised force computation (neighbor list, parts per thread, walls
// without branches) against a plain loop over all pairs written straight
// from docs/model.md, and the determinism of runs: the same bits when
// repeated, and for any number of threads.

#include "sim/integrator.hpp"
#include "sim/run.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

using namespace grainflow;

namespace {

// The largest difference from the reference, relative to the largest force.
double force_error(sim::System& s) {
  s.compute_forces();
  Eigen::ArrayXd ax, ay;
  test::reference_accelerations(s, ax, ay);
  const double scale = std::max({ax.abs().maxCoeff(), ay.abs().maxCoeff(), DBL_MIN});
  return std::max((s.p.ax() - ax).abs().maxCoeff(), (s.p.ay() - ay).abs().maxCoeff()) / scale;
}

// n disks at random in a vessel of width W, about `layers` deep, many of
// them overlapping each other or a wall; the vessel is vibrating at time t.
sim::System random_bed(int n, double W, std::uint64_t seed, int threads, double t = 1.3) {
  const sim::Derived d = sim::derive(sim::Params{});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1), v(-1, 1);
  const double height = 2.0 * n * 1.9 / W;  // slightly denser than touching
  sim::Particles p(n);
  for (int i = 0; i < n; ++i) {
    p.x[i] = -0.3 + (W + 0.6) * u(rng);
    p.y[i] = -0.3 + height * u(rng);
    p.vx()[i] = v(rng);
    p.vy()[i] = v(rng);
  }
  sim::System s(std::move(p), sim::ContactLaw{d.k, d.eta, 2.0}, sim::Vessel{W, 1.1, 1.14, true},
                sim::WallLaw{d.k, 1.0, 20, d.eta}, 1.0);
  s.t = t;
  s.set_threads(threads);
  return s;
}

using test::record;
using test::Recorded;
using test::same_bits;

// random_bed(600, ...) after 1500 Verlet steps of 0.002.
sim::System stepped_bed(int threads) {
  sim::System s = random_bed(600, 156, 9, threads);
  for (int n = 0; n < 1500; ++n) sim::step(s, sim::Integrator::verlet, 0.002);
  return s;
}

void check_same_state(const sim::System& a, const sim::System& b) {
  CHECK(a.p.id == b.p.id);
  CHECK(same_bits(a.p.x, b.p.x));
  CHECK(same_bits(a.p.y, b.p.y));
  CHECK(same_bits(a.p.vx(), b.p.vx()));
  CHECK(same_bits(a.p.vy(), b.p.vy()));
}

// 400 disks, a short settling, two periods with a snapshot after each.
sim::Params short_run(int threads) {
  sim::Params prm;
  prm.threads = threads;
  prm.particles = 400;
  prm.width = 104;
  prm.settle_time_max = 3;
  prm.periods_transient = 1;
  prm.periods_measure = 1;
  prm.snapshot_every = 1;
  return prm;
}

void check_same_bits(const Recorded& a, const Recorded& b) {
  CHECK(std::memcmp(&a.result.J, &b.result.J, sizeof a.result.J) == 0);
  CHECK(std::memcmp(&a.result.R, &b.result.R, sizeof a.result.R) == 0);
  CHECK(a.result.steps == b.result.steps);
  CHECK(a.result.settling.steps == b.result.settling.steps);
  REQUIRE(a.snapshots.size() == b.snapshots.size());
  for (std::size_t k = 0; k < a.snapshots.size(); ++k) {
    CHECK(same_bits(a.snapshots[k].x, b.snapshots[k].x));
    CHECK(same_bits(a.snapshots[k].vy, b.snapshots[k].vy));
  }
}

}  // namespace

TEST_CASE("the optimised forces equal a plain all-pairs loop to 1e-12, walls included") {
  for (int threads : {1, 2, 3}) {
    for (int n : {1, 7, 100, 1000}) {
      CAPTURE(threads);
      CAPTURE(n);
      sim::System s = random_bed(n, std::max(4.0, 0.26 * n), std::uint64_t(n + threads), threads);
      CHECK(force_error(s) <= 1e-12);
    }
  }
}

TEST_CASE("the parts of two threads have pairs between them, and they are counted once") {
  sim::System s = random_bed(1000, 260, 5, 2);
  s.compute_forces();
  CHECK(s.neighbors.part(0).straddling.size() > 0);
  CHECK(force_error(s) <= 1e-12);
}

TEST_CASE("no part's unshared slots are in a straddling pair, and most of a wide bed's slots are unshared") {
  // A thread kicks its unshared slots before the others are done with
  // their straddling pairs (System::compute_forces): none of those pairs may
  // read them. In a bed 260 wide the straddling pairs are those of a strip
  // boundary, a few dozen slots of a part's hundreds.
  for (int threads : {2, 3}) {
    CAPTURE(threads);
    sim::System s = random_bed(1000, 260, 5, threads);
    s.compute_forces();
    for (int t = 0; t < threads; ++t) {
      CAPTURE(t);
      const sim::NeighborList::Part& own = s.neighbors.part(t);
      CHECK(own.lo <= own.unshared_lo);
      CHECK(own.unshared_lo <= own.unshared_hi);
      CHECK(own.unshared_hi <= own.hi);
      CHECK(own.unshared_hi - own.unshared_lo > 0.8 * (own.hi - own.lo));
      for (int u = 0; u < threads; ++u) {
        const sim::NeighborList::Pairs& q = s.neighbors.part(u).straddling;
        for (std::size_t k = 0; k < q.size(); ++k)
          for (const std::int32_t slot : {q.i[k], q.j[k]})
            CHECK_FALSE((slot >= own.unshared_lo && slot < own.unshared_hi));
      }
    }
  }
}

TEST_CASE("the forces stay exact while the list is reused, also when the whole bed moves") {
  // A bed drifting as a whole (as it does with the vessel) keeps its list
  // long; the pairs moving against each other force rebuilds. The forces
  // must match all pairs on every step either way.
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    // A loose lattice (gaps of 0.2) drifting at (3, -2), with relative
    // velocities of up to 0.2 per component: the particles collide gently.
    sim::Particles p(200);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> v(-1, 1);
    for (int i = 0; i < p.size(); ++i) {
      p.x[i] = 2.2 * (i % 20);
      p.y[i] = 2.2 * (i / 20);
      p.vx()[i] = 3 + 0.2 * v(rng);
      p.vy()[i] = -2 + 0.2 * v(rng);
    }
    sim::System s = test::free_space(std::move(p), sim::derive(sim::Params{}));
    s.set_threads(threads);
    double worst = 0;
    for (int n = 0; n < 400; ++n) {
      sim::step(s, sim::Integrator::verlet, 0.002);
      worst = std::max(worst, force_error(s));
    }
    CHECK(worst <= 1e-12);
    MESSAGE("threads " << threads << ": " << s.neighbors.builds() << " builds in 400 steps");
    // Every slot moves by 0.2 = skin/2 in 28 steps: the usual test alone
    // would rebuild at least 14 times.
    CHECK(s.neighbors.builds() <= 5);
  }
}

TEST_CASE("stepping is bit-identical across repeated runs for a fixed thread count") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    check_same_state(stepped_bed(threads), stepped_bed(threads));
  }
}

TEST_CASE("stepping gives the same bits for 1, 2 and 3 threads") {
  const sim::System one = stepped_bed(1);
  for (int threads : {2, 3}) {
    CAPTURE(threads);
    const sim::System s = stepped_bed(threads);
    CHECK(s.neighbors.part(0).straddling.size() > 0);
    check_same_state(s, one);
  }
}

TEST_CASE("a run with two threads gives bit-identical J, R and snapshots when repeated") {
  const sim::Params prm = short_run(2);
  check_same_bits(record(prm), record(prm));
}

// 10,000 slots are 3 of kinetic_energy's blocks of 4,096, shared unevenly
// by 2 and 3 threads; 2 slots leave a third thread a part without any.
TEST_CASE("the kinetic energy and the largest speed are the same bits for 1, 2 and 3 threads") {
  for (int n : {10'000, 2}) {
    CAPTURE(n);
    auto measure = [&](int threads) {
      const sim::System s = random_bed(n, n / 4.0 + 4, 11, threads);
      return std::pair{s.kinetic_energy(), s.max_speed()};
    };
    const auto [e1, v1] = measure(1);
    for (int threads : {2, 3}) {
      CAPTURE(threads);
      const auto [e, v] = measure(threads);
      CHECK(std::memcmp(&e, &e1, sizeof e) == 0);
      CHECK(std::memcmp(&v, &v1, sizeof v) == 0);
    }
  }
}

TEST_CASE("a run gives the same J, R and snapshots with 1 and 2 threads") {
  check_same_bits(record(short_run(1)), record(short_run(2)));
}

TEST_CASE("threads is a parameter from 1 to 64") {
  sim::Params p;
  CHECK(p.threads == 1);
  CHECK(sim::find_param("threads") != nullptr);
  for (int bad : {0, 65}) {
    p.threads = bad;
    CHECK(!sim::validate(p).empty());
  }
  p.threads = 64;
  CHECK(sim::validate(p).empty());
}
