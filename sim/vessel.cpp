#include "sim/vessel.hpp"

#include "sim/contact.hpp"
#include "sim/dispatch.hpp"

#include <cmath>

namespace grainflow::sim {

namespace {

// f(contact) for each wall that a particle of radius r at (x, y) touches,
// in a fixed order: left (n_w = (1, 0)), right (-1, 0), bottom (0, 1).
template <class F>
inline void for_each_wall_contact(const WallLaw& w, double r, double W, double yb, double x, double y, F&& f) {
  const double left = x, right = W - x, bottom = y - yb;
  // Most particles touch no wall, and take this one well-predicted branch.
  if (!(left < r || right < r || bottom < r)) return;
  if (left < r) f(Contact(w.k, w.eta_side, r - left, 1, 0, 1));
  if (right < r) f(Contact(w.k, w.eta_side, r - right, -1, 0, 1));
  if (bottom < r) f(Contact(w.k, w.eta_bottom, r - bottom, 0, 1, 1));
}

}  // namespace

double Vessel::bottom_y(double t) const { return bottom(t).y; }

Vessel::Bottom Vessel::bottom(double t) const {
  if (!vibrating) return {b, 0.0};
  const double phase = omega0 * t;
  return {b * std::cos(phase), -b * omega0 * std::sin(phase)};
}

namespace {

// `sized`: each disk's own radius, else the law's (a separate instance, so
// that the monodisperse loop reads no radii).
template <bool sized>
[[gnu::always_inline]] inline void wall_forces(const Vessel& v, const WallLaw& law, double yb, double vw, int lo,
                                               int hi, Particles& p) {
  const WallLaw w = law;  // a local copy: no store to a can change it
  const double W = v.W;
  double* __restrict ax = p.ax.data();
  double* __restrict ay = p.ay.data();
  const double* __restrict px = p.x.data();
  const double* __restrict py = p.y.data();
  const double* __restrict vx = p.vx.data();
  const double* __restrict vy = p.vy.data();
  const double* __restrict radius = p.radius.data();
  // Plain branches: at any time few particles touch a wall, mostly the same
  // ones as in the step before, so the branches are well predicted. The
  // vessel moves at v_w = (0, vw).
  for (int i = lo; i < hi; ++i)
    for_each_wall_contact(w, sized ? radius[i] : w.radius, W, yb, px[i], py[i], [&](const Contact& c) {
      const ContactForce f = c.force(vx[i], vy[i] - vw);
      ax[i] += f.fx;
      ay[i] += f.fy;
    });
}

}  // namespace

namespace {

GRAINFLOW_VARIANTS(void, add_mono_wall_forces, wall_forces<false>,
                   (const Vessel& v, const WallLaw& law, double yb, double vw, int lo, int hi, Particles& p),
                   (v, law, yb, vw, lo, hi, p))
GRAINFLOW_VARIANTS(void, add_sized_wall_forces, wall_forces<true>,
                   (const Vessel& v, const WallLaw& law, double yb, double vw, int lo, int hi, Particles& p),
                   (v, law, yb, vw, lo, hi, p))

}  // namespace

void add_wall_forces(const Vessel& v, const WallLaw& w, double yb, double vw, int lo, int hi, Particles& p) {
  if (w.sized) add_sized_wall_forces(v, w, yb, vw, lo, hi, p);
  else add_mono_wall_forces(v, w, yb, vw, lo, hi, p);
}

double wall_potential_energy(const Vessel& v, const WallLaw& w, double t, const Particles& p) {
  const double yb = v.bottom_y(t);
  double u = 0;
  for (int i = 0; i < p.size(); ++i)
    for_each_wall_contact(w, w.sized ? p.radius[i] : w.radius, v.W, yb, p.x[i], p.y[i],
                          [&](const Contact& c) { u += c.energy(); });
  return u;
}

}  // namespace grainflow::sim
