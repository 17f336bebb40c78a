#pragma once
// The bond-orientational order parameter psi_6 (docs/model.md, "The order
// parameter"), a pure function of positions and radii. For particle i with
// the n_i neighbours j,
//
//   psi_6,i = (1/n_i) sum_j exp(6 i theta_ij),
//
// theta_ij the angle of x_j - x_i. Neighbours by distance [choice]: j is a
// neighbour of i while |x_j - x_i| < psi6_cutoff (d_i + d_j) / 2. 1.3 lies
// between a triangular lattice's first shell (1) and its second (sqrt 3),
// and below a square lattice's diagonal (sqrt 2), with room for the
// overlaps (< 2%) and the loose contacts of a settled bed. A particle with
// no neighbour has psi_6,i = 0 and counts in the means [choice]: a disk
// flying alone is not ordered. Every bond of a perfect triangular lattice
// has exp(6 i theta) = 1, so |psi_6,i| = 1 there, also at its edges and
// against a flat wall.

#include <span>
#include <vector>

namespace grainflow::sim {

inline constexpr double psi6_cutoff = 1.3;

struct BondOrder {
  // The mean of |psi_6,i| over the particles: 1 for a triangular lattice;
  // for an ideal gas the neighbours' angles are independent, and
  // E |psi_6,i|^2 = 1 / n_i, so it stays well above 0.
  double psi6 = 0;
  // |mean of psi_6,i|: the order of one crystal orientation across the bed;
  // ~ 1/sqrt(N) for an ideal gas or for randomly oriented domains.
  double psi6_global = 0;
  std::vector<double> local;    // |psi_6,i|, in the order of the input
  std::vector<int> neighbours;  // n_i
};

// x, y, radius of the same length.
BondOrder bond_order(std::span<const double> x, std::span<const double> y, std::span<const double> radius,
                     double cutoff = psi6_cutoff);

}  // namespace grainflow::sim
