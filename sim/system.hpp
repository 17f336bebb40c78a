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
#include <type_traits>
#include <vector>

namespace grainflow::sim {

// 0.2 d: rebuilds every few dozen steps at the paper's speeds. It changes the
// order in which forces are summed, never which pairs interact.
inline constexpr double neighbor_skin_per_diameter = 0.2;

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
  bool forces_current = false;           // whether p.ax, p.ay belong to the present x, v, t
  std::unique_ptr<ThreadPool> pool;      // none for one thread

  // dv_i/dt = (sum_j F_ij + F_walls,i) / m_i - g e_y (docs/model.md), at the
  // present state. `beyond`: the neighbour list's first rebuild test, if the
  // drift answered it (NeighborList::update). then(lo, hi) runs on each
  // thread as soon as its part's a_i are complete, in the same fork-join:
  // a kick there saves a join of the threads per step.
  // then() may change the part's v_i: it waits until every part has read
  // the others' v_i (the straddling pairs).
  template <class Then>
  void compute_forces(std::optional<bool> beyond, Then&& then) {
    const Vessel::Bottom bottom = begin_forces(beyond);
    run_parts(pool.get(), threads(), [&](int t) {
      const NeighborList::Part& part = neighbors.part(t);
      part_forces(t, part.lo, part.hi, bottom);
      if constexpr (!std::is_same_v<std::decay_t<Then>, NoThen>) {
        if (pool) pool->await_arrivals();
        then(part.lo, part.hi);
      }
    });
    forces_current = true;
  }
  void compute_forces(std::optional<bool> beyond = std::nullopt) { compute_forces(beyond, NoThen{}); }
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
  struct NoThen {};
  // compute_forces' pieces: the list's update and the bottom's y_b, v_b
  // (once), and the a_i of the slots [lo, hi) of one part, which
  // arrive()s at the pool once it has read the other parts' slots. (More
  // parts than one always have a pool: set_threads.)
  Vessel::Bottom begin_forces(std::optional<bool> beyond);
  void part_forces(int part, int lo, int hi, const Vessel::Bottom& bottom);
  // kinetic_energy's block sums, kept so that the settling's call every
  // step allocates nothing.
  mutable std::vector<double> block_sums_;
};

}  // namespace grainflow::sim
