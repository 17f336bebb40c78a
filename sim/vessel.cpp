#include "sim/vessel.hpp"

#include <cmath>

namespace grainflow::sim {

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
  const double r = w.radius, W = v.W;
  double* __restrict ax = p.ax.data();
  double* __restrict ay = p.ay.data();
  const double* __restrict px = p.x.data();
  const double* __restrict py = p.y.data();
  const double* __restrict vx = p.vx.data();
  const double* __restrict vy = p.vy.data();
  // Plain branches: at any time few particles touch a wall, mostly the same
  // ones as in the step before, so the branches are well predicted, and most
  // particles take the first one only. The damping acts on the full velocity
  // relative to the wall.
  for (int i = lo; i < hi; ++i) {
    const double x = px[i], y = py[i];
    if (!(x < r || W - x < r || y - yb < r)) continue;
    if (x < r) {
      ax[i] += w.k * (r - x) - w.eta_side * vx[i];
      ay[i] -= w.eta_side * (vy[i] - vw);
    }
    if (W - x < r) {
      ax[i] -= w.k * (r - (W - x)) + w.eta_side * vx[i];
      ay[i] -= w.eta_side * (vy[i] - vw);
    }
    if (y - yb < r) {
      ax[i] -= w.eta_bottom * vx[i];
      ay[i] += w.k * (r - (y - yb)) - w.eta_bottom * (vy[i] - vw);
    }
  }
}

double wall_potential_energy(const Vessel& v, const WallLaw& w, double t, const Particles& p) {
  const double yb = v.bottom_y(t), r = w.radius;
  double u = 0;
  for (int i = 0; i < p.size(); ++i) {
    for (double gap : {p.x[i], v.W - p.x[i], p.y[i] - yb})
      if (gap < r) u += 0.5 * w.k * (r - gap) * (r - gap);
  }
  return u;
}

}  // namespace grainflow::sim
