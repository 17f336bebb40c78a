#include "sim/contact.hpp"

#include <cmath>

namespace grainflow::sim {

namespace {

// F_ij for one pair, added to i and subtracted from j. Coincident centres
// (r = 0) have no normal; only the damping acts then.
inline void add_pair(const ContactLaw& c, Particles& p, int i, int j, double& fxi, double& fyi) {
  const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j];
  const double r2 = rx * rx + ry * ry;
  if (r2 >= c.d * c.d) return;
  const double r = std::sqrt(r2);
  const double s = r > 0 ? -c.k * (r - c.d) / r : 0.0;
  const double fx = s * rx - c.eta * (p.vx[i] - p.vx[j]);
  const double fy = s * ry - c.eta * (p.vy[i] - p.vy[j]);
  fxi += fx;
  fyi += fy;
  p.ax[j] -= fx;
  p.ay[j] -= fy;
}

}  // namespace

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, Particles& p) {
  const auto& list = nl.neighbors();
  for (int i = 0; i < p.size(); ++i) {
    double fxi = 0, fyi = 0;
    for (std::int32_t k = nl.begin(i); k < nl.begin(i + 1); ++k) add_pair(c, p, i, list[std::size_t(k)], fxi, fyi);
    p.ax[i] += fxi;
    p.ay[i] += fyi;
  }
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
      const double r = std::hypot(p.x[i] - p.x[j], p.y[i] - p.y[j]);
      if (r < c.d) u += 0.5 * c.k * (c.d - r) * (c.d - r);
    }
  return u;
}

}  // namespace grainflow::sim
