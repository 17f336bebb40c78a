#include "sim/integrator.hpp"

#include <algorithm>

namespace grainflow::sim {

double adaptive_dt(const System& s, double dt_max, double alpha) {
  const double v = s.max_speed();
  return v * dt_max > alpha ? alpha / v : dt_max;
}

namespace {

// Both steps end exactly at t_new, so that runs land on their sampling times
// free of rounding in a sum of steps.
void verlet_step(System& s, double t_new) {
  Particles& p = s.p;
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  const double h = 0.5 * dt;
  p.vx += h * p.ax;
  p.vy += h * p.ay;
  p.x += dt * p.vx;
  p.y += dt * p.vy;
  s.t = t_new;
  s.compute_forces();
  p.vx += h * p.ax;
  p.vy += h * p.ay;
}

void euler_step(System& s, double t_new) {
  Particles& p = s.p;
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  p.vx += dt * p.ax;
  p.vy += dt * p.ay;
  p.x += dt * p.vx;
  p.y += dt * p.vy;
  s.t = t_new;
  s.forces_current = false;
}

void step_to(System& s, Integrator integrator, double t_new) {
  if (integrator == Integrator::verlet) verlet_step(s, t_new);
  else euler_step(s, t_new);
  ++s.steps;
}

}  // namespace

void step(System& s, Integrator integrator, double dt) { step_to(s, integrator, s.t + dt); }

std::int64_t advance_to(System& s, Integrator integrator, double dt_max, double alpha, double t_end) {
  std::int64_t n = 0;
  while (s.t < t_end) {
    const double dt = adaptive_dt(s, dt_max, alpha);
    if (dt < dt_max) ++s.speed_limited_steps;
    step_to(s, integrator, s.t + dt >= t_end ? t_end : s.t + dt);
    ++n;
  }
  return n;
}

}  // namespace grainflow::sim
