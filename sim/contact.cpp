#include "sim/contact.hpp"

#include "sim/dispatch.hpp"

#include <vector>

namespace grainflow::sim {

namespace {

// F_ij for one pair, added to i and subtracted from j: the plain form, kept
// for the all-pairs reference.
inline void add_pair(const ContactLaw& c, Particles& p, int i, int j, double& fxi, double& fyi) {
  const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j], d_ij = c.distance(p, i, j);
  if (!ContactLaw::touching(rx * rx + ry * ry, d_ij)) return;
  const ContactForce f = c.pair(rx, ry, d_ij).force(p.vx[i] - p.vx[j], p.vy[i] - p.vy[j]);
  fxi += f.fx;
  fyi += f.fy;
  p.ax[j] -= f.fx;
  p.ay[j] -= f.fy;
}

// The forces of the pairs of `pairs` that touch: first a loop without
// branches that picks the touching pairs out (about half of the listed ones;
// a branch on it would be mispredicted at random), then one over those only.
// `sized`: the contact distance r_i + r_j of each pair, else the law's d;
// a separate instance, so that the monodisperse loop reads no radii.
template <bool sized>
[[gnu::always_inline]] inline void pair_forces(const ContactLaw& law, const NeighborList::Pairs& pairs,
                                               std::vector<std::int32_t>& touching, Particles& p) {
  const ContactLaw c = law;  // a local copy: no store to a can change it
  // Raw restrict pointers: the compiler may then keep the loads of x and v
  // apart from the stores to a, instead of reloading after every store.
  const double* __restrict x = p.x.data();
  const double* __restrict y = p.y.data();
  const double* __restrict vx = p.vx.data();
  const double* __restrict vy = p.vy.data();
  double* __restrict ax = p.ax.data();
  double* __restrict ay = p.ay.data();
  const double* __restrict radius = p.radius.data();
  const auto distance = [&](std::int32_t i, std::int32_t j) {
    if constexpr (sized) return radius[i] + radius[j];
    else return c.d;
  };
  const std::int32_t* __restrict pi = pairs.i.data();
  const std::int32_t* __restrict pj = pairs.j.data();
  std::int32_t* __restrict touch = touching.data();
  const std::size_t n = pairs.size();
  std::size_t m = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double rx = x[pi[k]] - x[pj[k]], ry = y[pi[k]] - y[pj[k]];
    touch[m] = std::int32_t(k);
    m += ContactLaw::touching(rx * rx + ry * ry, distance(pi[k], pj[k]));
  }
  for (std::size_t q = 0; q < m; ++q) {
    const std::int32_t i = pi[touch[q]], j = pj[touch[q]];
    const ContactForce f = c.pair(x[i] - x[j], y[i] - y[j], distance(i, j)).force(vx[i] - vx[j], vy[i] - vy[j]);
    ax[i] += f.fx;
    ay[i] += f.fy;
    ax[j] -= f.fx;
    ay[j] -= f.fy;
  }
}

GRAINFLOW_VARIANTS(void, add_mono_pair_forces, pair_forces<false>,
                   (const ContactLaw& law, const NeighborList::Pairs& pairs, std::vector<std::int32_t>& touching,
                    Particles& p),
                   (law, pairs, touching, p))
GRAINFLOW_VARIANTS(void, add_sized_pair_forces, pair_forces<true>,
                   (const ContactLaw& law, const NeighborList::Pairs& pairs, std::vector<std::int32_t>& touching,
                    Particles& p),
                   (law, pairs, touching, p))

void add_pair_forces(const ContactLaw& c, const NeighborList::Pairs& pairs, std::vector<std::int32_t>& touching,
                     Particles& p) {
  if (c.sized) add_sized_pair_forces(c, pairs, touching, p);
  else add_mono_pair_forces(c, pairs, touching, p);
}

}  // namespace

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, int t, Particles& p) {
  add_pair_forces(c, nl.part(t).pairs, nl.part(t).touching, p);
}

void add_straddling_forces(const ContactLaw& c, const NeighborList& nl, Particles& p) {
  for (int t = 0; t < nl.parts(); ++t) add_pair_forces(c, nl.part(t).straddling, nl.part(t).touching, p);
}

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, Particles& p) {
  for (int t = 0; t < nl.parts(); ++t) add_contact_forces(c, nl, t, p);
  add_straddling_forces(c, nl, p);
}

void add_contact_forces_all_pairs(const ContactLaw& c, Particles& p) {
  for (int i = 0; i < p.size(); ++i) {
    double fxi = 0, fyi = 0;
    for (int j = i + 1; j < p.size(); ++j) add_pair(c, p, i, j, fxi, fyi);
    p.ax[i] += fxi;
    p.ay[i] += fyi;
  }
}

double contact_potential_energy(const ContactLaw& c, const Particles& p) {
  double u = 0;
  for (int i = 0; i < p.size(); ++i)
    for (int j = i + 1; j < p.size(); ++j) {
      const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j], d_ij = c.distance(p, i, j);
      if (ContactLaw::touching(rx * rx + ry * ry, d_ij)) u += c.pair(rx, ry, d_ij).energy();
    }
  return u;
}

}  // namespace grainflow::sim
