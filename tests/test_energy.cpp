// docs/model.md checks: with eta = 0, no gravity and no walls the total energy
// drifts < 1e-4 (relative) over 1e5 verlet steps; a single particle in free
// fall follows y0 - t^2/2.

#include "sim/integrator.hpp"
#include "sim/params.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>

using namespace grainflow;

namespace {

sim::Params elastic() {
  sim::Params prm;
  prm.restitution = 1.0;  // eta = 0
  return prm;
}

}  // namespace

TEST_CASE("elastic particles in free space keep their energy to 1e-4 over 1e5 verlet steps") {
  REQUIRE(sim::derive(elastic()).eta == 0);
  // test::elastic_lattice_drift: a 6 x 6 lattice (spacing 2.2, gaps of 0.2)
  // with random velocities: the particles collide many times, elastically,
  // before they fly apart. The error is made at the kinks of the force where
  // contacts begin and end, and it scales as dt^2: measured 5.75e-5 at
  // dt = t_col/50 (bench/doc_figures checks). (A start with overlapping
  // particles is no fair test: 60 contacts released at once give 1.3e-4 at
  // spacing 1.96, 5e-4 at 1.99.)
  CHECK(test::elastic_lattice_drift(100'000) < 1e-4);
}

TEST_CASE("elastic particles bouncing in a resting vessel with elastic walls keep their energy to 1e-3") {
  // A stronger version of the check: gravity and walls keep 100 particles in
  // contact for all 1e5 steps. Everything conservative: eta = eta_w = 0.
  // Each contact begins at a kink of the force, which Verlet does not
  // integrate exactly; the errors add up as a random walk. Measured: |dE/E|
  // of 0.9e-4 to 2.5e-4 over these 1e5 steps, with fixed and adaptive dt.
  sim::Params prm = elastic();
  prm.side_damping = 0;
  prm.bottom_damping = 0;
  const sim::Derived d = sim::derive(prm);
  sim::System s(sim::Particles(100), sim::ContactLaw{d.k, 0, 2}, sim::Vessel{26, 0, 0, false},
                sim::WallLaw{d.k, 1, 0, 0}, 1.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 100; ++i) {
    s.p.x[i] = 2 + 2.2 * (i % 11);
    s.p.y[i] = 1.5 + 2.2 * (i / 11);
    s.p.vx()[i] = u(rng);
    s.p.vy()[i] = u(rng);
  }
  CHECK(test::energy_drift(s, prm, 100'000) < 1e-3);
}

TEST_CASE("a single particle in free fall follows y0 - t^2/2 exactly with verlet") {
  const sim::Derived d = sim::derive(sim::Params{});
  sim::Particles p(1);
  p.y << 100;
  sim::System s = test::free_space(std::move(p), d, /*gravity=*/1);
  for (double t : {1.0, 5.0, 10.0}) {
    sim::advance_to(s, sim::Integrator::verlet, d.dt_max, 0.01, t);
    // Verlet is exact for a constant force; only rounding remains, about
    // one ulp per step over up to 5,000 steps: below 1e-12 relative.
    CHECK(s.p.y[0] == test::relative(100 - t * t / 2, 1e-12));
    CHECK(s.p.vy()[0] == test::relative(-t, 1e-12));
  }
}

TEST_CASE("a single particle in free fall follows y0 - t^2/2 with euler to first order in dt") {
  const sim::Derived d = sim::derive(sim::Params{});
  sim::Particles p(1);
  p.y << 100;
  sim::System s = test::free_space(std::move(p), d, /*gravity=*/1);
  const double t = 10;
  sim::advance_to(s, sim::Integrator::euler, d.dt_max, 0.01, t);
  // Semi-implicit Euler falls ahead by t dt / 2 for steps of length dt; the
  // adaptive step (alpha / |v| once |v| > 5) only makes them shorter.
  CHECK(std::abs(s.p.y[0] - (100 - t * t / 2)) <= t * d.dt_max / 2 + 1e-9);
  CHECK(s.p.vy()[0] == test::relative(-t, 1e-12));  // exact for a constant force, to rounding
}
