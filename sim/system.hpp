#pragma once
// Everything the integrator advances: the particles, the laws that act on
// them, and the clock.

#include "sim/contact.hpp"
#include "sim/neighbor_list.hpp"
#include "sim/particles.hpp"
#include "sim/thread_pool.hpp"
#include "sim/vessel.hpp"

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

namespace grainflow::sim {

// 0.2 d: rebuilds every few dozen steps at the paper's speeds. It changes the
// order in which forces are summed, never which pairs interact.
inline constexpr double neighbor_skin_per_diameter = 0.2;

// What a step folds into System::compute_forces' passes over the slots.
struct Folded {
  // The neighbour list's first rebuild test, if the drift answered it
  // (NeighborList::update).
  std::optional<bool> beyond;
  // Whether the drift's pass has set a_i to their start already
  // (start_accelerations).
  bool started = false;
  // h of the velocity Verlet end kick v_i += h a_i, run on each thread as
  // soon as its part's a_i are complete, in the same fork-join (a join of
  // the threads less per step), and in the wall pass where it can be: that
  // pass is the last to write a_i. The slots that other parts read in
  // their straddling pairs wait until every part has read them
  // (NeighborList::Part's unshared range goes first).
  std::optional<double> kick;
};

struct System {
  System(Particles particles, ContactLaw contact, Vessel vessel, WallLaw walls, double gravity, bool has_walls = true);

  Particles p;
  ContactLaw contact;
  Vessel vessel;
  WallLaw walls;
  double gravity;
  bool has_walls;          // false only in tests of particles in free space
  NeighborList neighbors;  // for the largest contact distance: d, or twice the largest radius when sized
  // The mass rule (Params::mass): 0 for m_i = 1; else m_i = (d_i / mass_diameter)^2,
  // d_i = 2 Particles::radius (mass: area, mass_diameter = d).
  double mass_diameter = 0;
  double t = 0;
  std::int64_t steps = 0;
  std::int64_t speed_limited_steps = 0;  // steps shortened by alpha / max|v|
  bool forces_current = false;           // whether p.a belongs to the present x, v, t
  std::unique_ptr<ThreadPool> pool;      // none for one thread

  // dv_i/dt = (sum_j F_ij + F_walls,i) / m_i - g e_y (docs/model.md), at the
  // present state.
  void compute_forces(const Folded& folded = {});
  // The y of a_i before any force is added (x: 0): -g with unit masses,
  // whose sums are the accelerations; else 0, the sums being the forces,
  // divided by m_i once all are in.
  double start_ay() const { return mass_diameter == 0 ? -gravity : 0.0; }
  // m_i by slot.
  Eigen::ArrayXd masses() const;

  // The threads that step the system, 1 by default. Each thread owns one
  // contiguous part of the slots (NeighborList); the forces are summed in the
  // same order for any count (sim/contact.hpp).
  void set_threads(int threads);
  int threads() const { return neighbors.parts(); }

  // f(lo, hi) for every thread's part [lo, hi) of the slots, in parallel.
  template <class F>
  void for_parts(F&& f) const {
    const int n = p.size(), parts = threads();
    run_parts(pool.get(), parts, [&](int t) {
      const auto [lo, hi] = part_range(n, parts, t);
      f(lo, hi);
    });
  }

  // These two run on the pool's threads, as a step does: not to be called
  // from inside a job, nor from two threads at once.
  double max_speed() const;
  double kinetic_energy() const;  // sum m_i v_i^2 / 2, the same bits for any threads
  // Gravity plus the contact and wall springs.
  double potential_energy() const;

 private:
  // compute_forces' pieces: the list's update and the bottom's y_b, v_b
  // (once), and the a_i of one part's slots, which
  // arrive()s at the pool once it has read the other parts' slots. (More
  // parts than one always have a pool: set_threads.)
  Vessel::Bottom begin_forces(std::optional<bool> beyond);
  void part_forces(int part, const Vessel::Bottom& bottom, const Folded& folded);
  // kinetic_energy's block sums, kept so that the settling's call every
  // step allocates nothing.
  mutable std::vector<double> block_sums_;
};

}  // namespace grainflow::sim
