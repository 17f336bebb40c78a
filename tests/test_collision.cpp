// MODEL.md check: a head-on collision of two particles (no gravity, no
// walls) has a restitution within 1% of e and a duration within 2% of t_col.

#include "sim/integrator.hpp"
#include "sim/params.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace grainflow;

namespace {

struct Collision {
  double restitution, duration;
};

// Contact start and end are interpolated linearly between steps, so that the
// duration is resolved better than one step (2% of t_col at dt = t_col/50).
Collision head_on(sim::Integrator integrator, const sim::Params& prm) {
  const sim::Derived d = sim::derive(prm);
  sim::Particles p(2);
  p.x << 10, 12.5;
  p.y << 10, 10;
  p.vx << 0.5, -0.5;
  sim::System s = test::free_space(std::move(p), d);
  const double v_before = 1.0;
  auto gap = [&] { return std::hypot(s.p.x[1] - s.p.x[0], s.p.y[1] - s.p.y[0]) - prm.diameter; };
  double t_in = -1, t_out = -1, g_prev = gap(), t_prev = 0;
  while (s.t < 5 && t_out < 0) {
    sim::step(s, integrator, sim::adaptive_dt(s, d.dt_max, prm.alpha));
    const double g = gap();
    if (t_in < 0 && g < 0) t_in = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    if (t_in >= 0 && g >= 0) t_out = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    g_prev = g;
    t_prev = s.t;
  }
  REQUIRE(t_out > 0);
  // The particles are apart but may still be sorted in either slot order.
  const double v_after = std::abs(s.p.vx[1] - s.p.vx[0]);
  return {v_after / v_before, t_out - t_in};
}

}  // namespace

TEST_CASE("head-on collision with verlet: restitution within 1% of e, duration within 2% of t_col") {
  const sim::Params prm;
  const Collision c = head_on(sim::Integrator::verlet, prm);
  CHECK(c.restitution == doctest::Approx(0.9).epsilon(0.01));
  CHECK(c.duration == doctest::Approx(0.1).epsilon(0.02));
}

TEST_CASE("head-on collision with euler: restitution within 1% of e, duration within 2% of t_col") {
  const sim::Params prm;
  const Collision c = head_on(sim::Integrator::euler, prm);
  CHECK(c.restitution == doctest::Approx(0.9).epsilon(0.01));
  CHECK(c.duration == doctest::Approx(0.1).epsilon(0.02));
}

TEST_CASE("head-on collision converges to e and t_col as dt shrinks") {
  sim::Params prm;
  prm.dt_max = 1e-5;
  const Collision c = head_on(sim::Integrator::verlet, prm);
  // The error of velocity Verlet is O(dt^2): 1e-5 leaves < 1e-6.
  CHECK(c.restitution == doctest::Approx(0.9).epsilon(1e-5));
  CHECK(c.duration == doctest::Approx(0.1).epsilon(1e-5));
}

TEST_CASE("other restitution and collision time are reproduced too") {
  sim::Params prm;
  prm.restitution = 0.7;
  prm.collision_time = 0.05;
  const Collision c = head_on(sim::Integrator::verlet, prm);
  CHECK(c.restitution == doctest::Approx(0.7).epsilon(0.01));
  CHECK(c.duration == doctest::Approx(0.05).epsilon(0.02));
}
