#include "sim/vessel.hpp"

#include <cmath>

namespace grainflow::sim {

double Vessel::bottom_y(double t) const { return vibrating ? b * std::cos(omega0 * t) : b; }

double Vessel::velocity(double t) const {
  return vibrating ? -b * omega0 * std::sin(omega0 * t) : 0.0;
}

void add_wall_forces(const Vessel& v, const WallLaw& w, double t, Particles& p) {
  const double yb = v.bottom_y(t), vw = v.velocity(t);
  const double r = w.radius, W = v.W;
  for (int i = 0; i < p.size(); ++i) {
    const double x = p.x[i], y = p.y[i];
    // The damping acts on the full velocity relative to the wall.
    if (x < r) {
      p.ax[i] += w.k * (r - x) - w.eta_side * p.vx[i];
      p.ay[i] -= w.eta_side * (p.vy[i] - vw);
    }
    if (W - x < r) {
      p.ax[i] -= w.k * (r - (W - x)) + w.eta_side * p.vx[i];
      p.ay[i] -= w.eta_side * (p.vy[i] - vw);
    }
    if (y - yb < r) {
      p.ax[i] -= w.eta_bottom * p.vx[i];
      p.ay[i] += w.k * (r - (y - yb)) - w.eta_bottom * (p.vy[i] - vw);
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
