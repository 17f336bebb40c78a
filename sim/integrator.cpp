#include "sim/integrator.hpp"

#include "sim/dispatch.hpp"

#include <algorithm>

namespace grainflow::sim {

double adaptive_dt(const System& s, double dt_max, double alpha) {
  const double v = s.max_speed();
  return v * dt_max > alpha ? alpha / v : dt_max;
}

namespace {

// One pass over the slots [lo, hi) per kick and drift. Restrict parameters
// let the compiler vectorise: no store to x or v changes a.
[[gnu::always_inline]] inline void kick_body(double* __restrict vx, double* __restrict vy, const double* __restrict ax,
                                             const double* __restrict ay, double h, int lo, int hi) {
  for (int i = lo; i < hi; ++i) {
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
  }
}

[[gnu::always_inline]] inline void kick_drift_body(double* __restrict x, double* __restrict y, double* __restrict vx,
                                                   double* __restrict vy, const double* __restrict ax,
                                                   const double* __restrict ay, double h, double dt, int lo, int hi) {
  for (int i = lo; i < hi; ++i) {
    vx[i] += h * ax[i];
    vy[i] += h * ay[i];
    x[i] += dt * vx[i];
    y[i] += dt * vy[i];
  }
}

GRAINFLOW_VARIANTS(void, kick_range, kick_body,
                   (double* __restrict vx, double* __restrict vy, const double* __restrict ax,
                    const double* __restrict ay, double h, int lo, int hi),
                   (vx, vy, ax, ay, h, lo, hi))
GRAINFLOW_VARIANTS(void, kick_drift_range, kick_drift_body,
                   (double* __restrict x, double* __restrict y, double* __restrict vx, double* __restrict vy,
                    const double* __restrict ax, const double* __restrict ay, double h, double dt, int lo, int hi),
                   (x, y, vx, vy, ax, ay, h, dt, lo, hi))

// Each thread kicks and drifts its own part of the slots.
void kick(System& s, double h) {
  Particles& p = s.p;
  s.for_parts([&](int lo, int hi) { kick_range(p.vx.data(), p.vy.data(), p.ax.data(), p.ay.data(), h, lo, hi); });
}

void kick_drift(System& s, double h, double dt) {
  Particles& p = s.p;
  s.for_parts([&](int lo, int hi) {
    kick_drift_range(p.x.data(), p.y.data(), p.vx.data(), p.vy.data(), p.ax.data(), p.ay.data(), h, dt, lo, hi);
  });
}

// Both steps end exactly at t_new, so that runs land on their sampling times
// free of rounding in a sum of steps.
void verlet_step(System& s, double t_new) {
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  const double h = 0.5 * dt;
  kick_drift(s, h, dt);
  s.t = t_new;
  s.compute_forces();
  kick(s, h);
}

void euler_step(System& s, double t_new) {
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  kick_drift(s, dt, dt);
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

void adaptive_step(System& s, Integrator integrator, double dt_max, double alpha, double t_end) {
  const double dt = adaptive_dt(s, dt_max, alpha);
  if (dt < dt_max) ++s.speed_limited_steps;
  step_to(s, integrator, s.t + dt >= t_end ? t_end : s.t + dt);
}

}  // namespace grainflow::sim
