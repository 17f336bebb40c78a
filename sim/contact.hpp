#pragma once
// The particle-particle contact force (MODEL.md, "Particles and contacts"):
//
//   F_ij = -k (r - d) n_ij - eta (v_i - v_j),   n_ij = (x_i - x_j) / r,   r < d
//
// The damping acts on the full relative velocity, normal and tangential
// alike, with no Coulomb cap, and may make the force attractive at the end
// of a contact, as specified. No rotation.

#include "sim/neighbor_list.hpp"
#include "sim/particles.hpp"

namespace grainflow::sim {

struct ContactLaw {
  double k, eta, d;
};

// Adds F_ij to particle i and -F_ij to j for every touching pair in the list.
void add_contact_forces(const ContactLaw&, const NeighborList&, Particles&);

// The same in two steps, for threads: the pairs within part t, which touch
// only the forces of part t's slots; then, once all parts are done, the pairs
// that straddle two parts, in a fixed order.
void add_contact_forces(const ContactLaw&, const NeighborList&, int t, Particles&);
void add_straddling_forces(const ContactLaw&, const NeighborList&, Particles&);

// The same forces from a plain loop over all pairs: the reference the
// neighbor list is tested against.
void add_contact_forces_all_pairs(const ContactLaw&, Particles&);

// The contact springs' energy sum k (d - r)^2 / 2, for energy checks.
double contact_potential_energy(const ContactLaw&, const Particles&);

}  // namespace grainflow::sim
