#pragma once
// The bench case of grainflow_bench and compute_limit, that of the LAMMPS
// peer (../shared/peers/lammps/bench.sh): Gamma = 1.44, b = 1.1,
// W = 26 N / 100 (about 8 layers), fixed dt = 0.002, velocity Verlet, the
// bed started on a lattice of spacing 2.1.

#include "sim/integrator.hpp"
#include "sim/params.hpp"
#include "sim/run.hpp"

#include <cmath>

namespace grainflow::bench {

inline constexpr double dt = 0.002;
inline constexpr double gamma_bench = 1.44;

inline sim::Params bench_params(int n, int threads) {
  sim::Params p;
  p.particles = n;
  p.width = 26.0 * n / 100;
  p.gamma = gamma_bench;
  p.dt_max = dt;
  p.lattice_spacing = 2.1;
  p.threads = threads;
  return p;
}

inline int steps_per_period() {
  const sim::Derived d = sim::derive(bench_params(100, 1));
  return int(std::lround(d.T / dt));
}

// The bed settled for 10 time units with the vessel at rest, then vibrated
// for warm_periods periods (warm-up).
inline sim::System settled_bed(int n, int threads, int warm_periods = 1) {
  const sim::Params prm = bench_params(n, threads);
  sim::System s = sim::initial_system(prm, sim::derive(prm));
  s.vessel.vibrating = false;
  for (int i = 0; i < int(std::lround(10 / dt)); ++i) sim::step(s, sim::Integrator::verlet, dt);
  s.t = 0;
  s.vessel.vibrating = true;
  s.forces_current = false;
  for (int i = 0; i < warm_periods * steps_per_period(); ++i) sim::step(s, sim::Integrator::verlet, dt);
  return s;
}

}  // namespace grainflow::bench
