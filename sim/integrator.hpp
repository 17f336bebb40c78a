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
#include <functional>

namespace grainflow::sim {

double adaptive_dt(const System&, double dt_max, double alpha);

// One step of length dt.
void step(System&, Integrator, double dt);

// Steps until s.t == t_end exactly, or until `stop` (asked after every
// step) says so. Returns the number of steps taken.
std::int64_t advance_to(System&, Integrator, double dt_max, double alpha, double t_end,
                        const std::function<bool()>& stop = nullptr);

}  // namespace grainflow::sim
