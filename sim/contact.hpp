#pragma once
// The contact law (docs/model.md, "Particles and contacts" and "The vessel"), the
// one formula for a disk touching a disk and a disk touching a wall:
//
//   F = k delta n - eta (v_i - v_j),   U = k delta^2 / 2,
//
// the force on body i and the spring's energy, with delta > 0 the overlap
// along the unit normal n, which points to i. Two disks: n = n_ij =
// (x_i - x_j) / r and delta = d_ij - r, so that k delta n = -k (r - d_ij) n_ij,
// with the contact distance d_ij = d, or (d_i + d_j) / 2 where the disks
// have sizes of their own (docs/model.md, "Sizes, masses, the start and the
// order parameter"). A disk on a wall: n = n_w, the wall's inward normal,
// delta = d_i/2 - the distance of the centre from the wall, and v_j = v_w.
// With masses other than 1 the integrator's acceleration is F / m_i
// (System::compute_forces); the force is the same. The damping acts on
// the full relative velocity, normal and tangential alike, with no Coulomb
// cap, and may make the force attractive at the end of a contact, as
// specified. No rotation.

#include "sim/neighbor_list.hpp"
#include "sim/particles.hpp"

#include <cmath>

namespace grainflow::sim {

struct ContactForce {
  double fx, fy;
};

// A contact of stiffness k and damping eta, with the overlap delta along the
// normal n = (nx, ny) / len: the spring from the geometry first, force()
// then with the relative velocity. A pair passes x_i - x_j and r, a wall its
// unit normal and 1: the normal is then never formed, and F costs one
// division. len = 0 (coincident centres) has no normal; only the damping
// acts then. In two steps, so that a loop computes the relative velocity
// after the spring's one branch, not before it, where the compiler would
// keep it in registers across the branch. Inline, and in this order of
// operations, in every loop: the loops differ in the order they sum the
// forces in, never in a force's bits.
class Contact {
 public:
  Contact(double k, double eta, double delta, double nx, double ny, double len)
      : k_(k), eta_(eta), delta_(delta), nx_(nx), ny_(ny), s_(len > 0 ? k * delta / len : 0.0) {}

  // F on body i, with v_i - v_j = (dvx, dvy).
  ContactForce force(double dvx, double dvy) const { return {s_ * nx_ - eta_ * dvx, s_ * ny_ - eta_ * dvy}; }
  // U.
  double energy() const { return 0.5 * k_ * delta_ * delta_; }

 private:
  double k_, eta_, delta_, nx_, ny_;
  double s_;  // k delta / len
};

struct ContactLaw {
  double k, eta, d;
  // Whether the disks have sizes of their own: then a pair's contact
  // distance is d_ij = r_i + r_j (Particles::radius), else d. The same k and
  // eta for every pair.
  bool sized = false;

  // Whether two disks whose centres are sqrt(r2) apart touch: r < d_ij.
  static bool touching(double r2, double d_ij) { return r2 < d_ij * d_ij; }

  // The contact of two touching disks at x_i - x_j = (rx, ry): F_ij on i.
  Contact pair(double rx, double ry, double d_ij) const {
    const double r = std::sqrt(rx * rx + ry * ry);
    return Contact(k, eta, d_ij - r, rx, ry, r);
  }
  // d_ij of the disks in slots i and j.
  double distance(const Particles& p, int i, int j) const { return sized ? p.radius[i] + p.radius[j] : d; }
};

// Adds F_ij to particle i and -F_ij to j for every touching pair in the list.
void add_contact_forces(const ContactLaw&, const NeighborList&, Particles&);

// The same in pieces of part t's, for threads: the pairs within part t,
// which touch only part t's slots, and the pairs that straddle part t and
// another. Each of those is evaluated by both of the parts it joins, and
// each adds the force to its own slot only (F_ji is -F_ij, exactly). Slot
// k's sum is then, whatever the parts: its F_ik of the pairs (i, k), i < k,
// by increasing i, then its F_kj, j > k, by increasing j (the list's order,
// NeighborList): the straddling pairs from earlier parts first, then the
// part's own, then those to later parts. The same bits for any number of
// threads and any split of the slots among them.
enum class Straddling { from_earlier_parts, to_later_parts };
void add_contact_forces(const ContactLaw&, const NeighborList&, int t, Particles&);
void add_straddling_forces(const ContactLaw&, const NeighborList&, int t, Straddling, Particles&);

// The same forces from a plain loop over all pairs: the reference the
// neighbor list is tested against.
void add_contact_forces_all_pairs(const ContactLaw&, Particles&);

// The contact springs' energy sum k (d_ij - r)^2 / 2, for energy checks.
double contact_potential_energy(const ContactLaw&, const Particles&);

}  // namespace grainflow::sim
