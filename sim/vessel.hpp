#pragma once
// The vessel and its walls (docs/model.md, "The vessel"): side walls at x = 0 and
// x = W, a bottom at y_b(t) = b cos(omega0 t), all moving with
// v_w(t) = (0, -b omega0 sin(omega0 t)). Open to the top.

#include "sim/particles.hpp"

#include <optional>

namespace grainflow::sim {

struct Vessel {
  double W;        // width
  double b;        // amplitude
  double omega0;   // angular frequency
  bool vibrating;  // false while settling: at rest with the bottom at y = b

  double bottom_y(double t) const;
  // y_b and the y component of v_w (the x component is 0) at t, from one
  // sincos: the forces need both every step.
  struct Bottom {
    double y, v;
  };
  Bottom bottom(double t) const;
};

struct WallLaw {
  double k;           // same stiffness as between particles (paper)
  double radius;      // d/2: a wall is touched while the centre is closer [choice]
  double eta_side;    // side walls
  double eta_bottom;  // bottom
  // Whether the disks have sizes of their own: then disk i touches a wall
  // within its own d_i/2 (Particles::radius) instead of `radius`.
  bool sized = false;
};

// Adds the contact force (sim/contact.hpp, with eta_w and v_w) of every wall
// that a particle in the slots [lo, hi) touches, with the bottom at y_b
// moving at v_w (Vessel::bottom, evaluated once for all parts). Given
// `kick` = h, then kicks each slot, v_i += h a_i: the velocity Verlet
// step's end kick (sim/integrator.hpp), folded into this pass, the last to
// write the a_i, instead of a pass of its own over the slots.
void add_wall_forces(const Vessel&, const WallLaw&, double y_b, double v_w, int lo, int hi, Particles&,
                     std::optional<double> kick = std::nullopt);

// The walls' spring energy (sim/contact.hpp), for energy checks.
double wall_potential_energy(const Vessel&, const WallLaw&, double t, const Particles&);

}  // namespace grainflow::sim
