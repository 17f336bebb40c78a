#pragma once
// Everything the integrator advances: the particles, the laws that act on
// them, and the clock.

#include "sim/contact.hpp"
#include "sim/neighbor_list.hpp"
#include "sim/particles.hpp"
#include "sim/vessel.hpp"

#include <cstdint>

namespace grainflow::sim {

// 0.2 d: rebuilds every few dozen steps at the paper's speeds. It changes the
// order in which forces are summed, never which pairs interact.
inline constexpr double neighbor_skin_per_diameter = 0.2;

struct System {
  System(Particles particles, ContactLaw contact, Vessel vessel, WallLaw walls, double gravity,
         bool has_walls = true);

  Particles p;
  ContactLaw contact;
  Vessel vessel;
  WallLaw walls;
  double gravity;
  bool has_walls;  // false only in tests of particles in free space
  NeighborList neighbors;
  double t = 0;
  std::int64_t steps = 0;
  std::int64_t speed_limited_steps = 0;  // steps shortened by alpha / max|v|
  bool forces_current = false;  // whether p.ax, p.ay belong to the present x, v, t

  // dv_i/dt = sum_j F_ij + F_walls,i - g e_y (MODEL.md), at the present state.
  void compute_forces();

  double max_speed() const;
  double kinetic_energy() const;
  // Gravity plus the contact and wall springs.
  double potential_energy() const;
};

}  // namespace grainflow::sim
