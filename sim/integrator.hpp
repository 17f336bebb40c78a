#pragma once
// Time integration (docs/model.md, "Time integration"): an adaptive step
// dt = min(dt_max, alpha / max_i |v_i|), shortened to land exactly on the
// times the run must stop at, and two integrators:
//   verlet: velocity Verlet, kick-drift-kick. The velocity-dependent forces
//           at the new positions use the half-kicked velocity, as LAMMPS
//           does (the spec leaves this open) [choice].
//   euler:  semi-implicit Euler: v += a dt, then x += v dt.

#include "sim/params.hpp"
#include "sim/system.hpp"

#include <cstdint>

namespace grainflow::sim {

double adaptive_dt(const System&, double dt_max, double alpha);

// v_i += h a_i on the slots [lo, hi): the velocity Verlet step's end kick,
// where System::compute_forces cannot fold it into the wall pass.
void kick(Particles&, double h, int lo, int hi);

// One step of length dt.
void step(System&, Integrator, double dt);

// One step of the adaptive length, shortened to end at t_end if it would
// pass it.
void adaptive_step(System&, Integrator, double dt_max, double alpha, double t_end);

// Steps until s.t == t_end exactly, or until stop() (asked after every
// step) says so. Returns the number of steps taken. A template rather than
// a std::function, so that a cheap check (sim::run's counts to a stride)
// is inlined into the loop: at N = 100 a step is about a microsecond.
template <class Stop>
std::int64_t advance_to(System& s, Integrator integrator, double dt_max, double alpha, double t_end, Stop&& stop) {
  std::int64_t n = 0;
  while (s.t < t_end) {
    adaptive_step(s, integrator, dt_max, alpha, t_end);
    ++n;
    if (stop()) break;
  }
  return n;
}

inline std::int64_t advance_to(System& s, Integrator integrator, double dt_max, double alpha, double t_end) {
  return advance_to(s, integrator, dt_max, alpha, t_end, [] { return false; });
}

}  // namespace grainflow::sim
