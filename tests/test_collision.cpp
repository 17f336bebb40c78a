// docs/model.md check: a head-on collision of two particles (no gravity, no
// walls) has a restitution within 1% of e and a duration within 2% of t_col;
// and the order in dt of the integrators' error in both (docs/model.md,
// "The dashpot and the order of the integrators").

#include "sim/integrator.hpp"
#include "sim/params.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace grainflow;

namespace {

using test::Collision;
using test::head_on;

sim::Params with_dt(double restitution, double collision_time, double dt_per_collision) {
  sim::Params prm;
  prm.restitution = restitution;
  prm.collision_time = collision_time;
  prm.dt_max = collision_time / dt_per_collision;
  return prm;
}

}  // namespace

TEST_CASE("head-on collision with verlet: restitution within 1% of e, duration within 2% of t_col") {
  const sim::Params prm;
  const Collision c = head_on(sim::Integrator::verlet, prm);
  MESSAGE("restitution " << c.restitution << ", duration " << c.duration);
  // docs/model.md's bounds, relative. Measured at dt = t_col/50: -0.04% and -0.12%.
  CHECK(c.restitution == test::relative(0.9, 0.01));
  CHECK(c.duration == test::relative(0.1, 0.02));
}

TEST_CASE("head-on collision with euler: restitution within 1% of e, duration within 2% of t_col") {
  const sim::Params prm;
  const Collision c = head_on(sim::Integrator::euler, prm);
  CHECK(c.restitution == test::relative(0.9, 0.01));
  CHECK(c.duration == test::relative(0.1, 0.02));
}

TEST_CASE("from a start without force, verlet and euler give the same collision") {
  // Verlet's positions are Euler's, with Verlet's half-kicked velocity in the
  // role of Euler's velocity; the two start alike when the first force is
  // zero, and the dashpot sees the same velocity in both (docs/model.md).
  // Only the rounding of two half kicks against one whole kick differs.
  const sim::Params prm;
  const Collision v = head_on(sim::Integrator::verlet, prm), e = head_on(sim::Integrator::euler, prm);
  CHECK(v.restitution == test::relative(e.restitution, 1e-12));
  CHECK(v.duration == test::relative(e.duration, 1e-12));
}

TEST_CASE("the head-on collision's restitution and duration errors are first order in dt") {
  // The dashpot sees the velocity half a step behind (docs/model.md), so both
  // errors shrink as dt: ten times smaller for a ten times smaller step
  // (second order would give 100). Measured at dt = t_col/500 and
  // t_col/5000: restitution -3.40e-5 and -3.34e-6 (ratio 10.2), duration
  // -1.07e-4 and -1.05e-5 (ratio 10.1); the O(dt^2) remainder moves the
  // ratios by 2%, within the +-10% allowed.
  const Collision coarse = head_on(sim::Integrator::verlet, with_dt(0.9, 0.1, 500));
  const Collision fine = head_on(sim::Integrator::verlet, with_dt(0.9, 0.1, 5000));
  const double e_coarse = coarse.restitution / 0.9 - 1, e_fine = fine.restitution / 0.9 - 1;
  const double t_coarse = coarse.duration / 0.1 - 1, t_fine = fine.duration / 0.1 - 1;
  MESSAGE("restitution errors " << e_coarse << ", " << e_fine << "; duration errors " << t_coarse << ", " << t_fine);
  CHECK(e_coarse / e_fine == test::relative(10, 0.1));
  CHECK(t_coarse / t_fine == test::relative(10, 0.1));
  // The errors themselves are about -0.017 and -0.053 times dt / t_col.
  CHECK(std::abs(e_fine) < 1e-5);
  CHECK(std::abs(t_fine) < 2e-5);
}

TEST_CASE("other restitution and collision time are reproduced too") {
  sim::Params prm;
  prm.restitution = 0.7;
  prm.collision_time = 0.05;
  const Collision c = head_on(sim::Integrator::verlet, prm);
  MESSAGE("restitution " << c.restitution << ", duration " << c.duration);
  // docs/model.md's bounds, relative. Measured at dt = t_col/50: -0.41% and -0.37%.
  CHECK(c.restitution == test::relative(0.7, 0.01));
  CHECK(c.duration == test::relative(0.05, 0.02));
}
