#include "sim/vessel.hpp"

#include "sim/contact.hpp"

#include <cmath>

namespace grainflow::sim {

namespace {

// f(F) for the contact of a particle at (x, y) moving at (vx, vy) with each
// wall it touches, in a fixed order: left (n_w = (1, 0)), right (-1, 0),
// bottom (0, 1). The vessel moves at v_w = (0, vw).
template <class F>
inline void for_each_wall_contact(const WallLaw& w, double W, double yb, double vw, double x, double y, double vx,
                                  double vy, F&& f) {
  const double r = w.radius;
  if (x < r) f(contact_force(w.k, w.eta_side, r - x, 1, 0, 1, vx, vy - vw));
  if (W - x < r) f(contact_force(w.k, w.eta_side, r - (W - x), -1, 0, 1, vx, vy - vw));
  if (y - yb < r) f(contact_force(w.k, w.eta_bottom, r - (y - yb), 0, 1, 1, vx, vy - vw));
}

}  // namespace

double Vessel::bottom_y(double t) const { return bottom(t).y; }

Vessel::Bottom Vessel::bottom(double t) const {
  if (!vibrating) return {b, 0.0};
  const double phase = omega0 * t;
  return {b * std::cos(phase), -b * omega0 * std::sin(phase)};
}

void add_wall_forces(const Vessel& v, const WallLaw& w, double t, Particles& p) {
  const Vessel::Bottom bottom = v.bottom(t);
  add_wall_forces(v, w, bottom.y, bottom.v, 0, p.size(), p);
}

void add_wall_forces(const Vessel& v, const WallLaw& law, double yb, double vw, int lo, int hi, Particles& p) {
  const WallLaw w = law;  // a local copy: no store to a can change it
  const double W = v.W;
  double* __restrict ax = p.ax.data();
  double* __restrict ay = p.ay.data();
  const double* __restrict px = p.x.data();
  const double* __restrict py = p.y.data();
  const double* __restrict vx = p.vx.data();
  const double* __restrict vy = p.vy.data();
  // Plain branches: at any time few particles touch a wall, mostly the same
  // ones as in the step before, so the branches are well predicted.
  for (int i = lo; i < hi; ++i)
    for_each_wall_contact(w, W, yb, vw, px[i], py[i], vx[i], vy[i], [&](const ContactForce& f) {
      ax[i] += f.fx;
      ay[i] += f.fy;
    });
}

double wall_potential_energy(const Vessel& v, const WallLaw& w, double t, const Particles& p) {
  const Vessel::Bottom bottom = v.bottom(t);
  double u = 0;
  for (int i = 0; i < p.size(); ++i)
    for_each_wall_contact(w, v.W, bottom.y, bottom.v, p.x[i], p.y[i], p.vx[i], p.vy[i],
                          [&](const ContactForce& f) { u += f.energy; });
  return u;
}

}  // namespace grainflow::sim
