#include "sim/system.hpp"

#include <cmath>

namespace grainflow::sim {

System::System(Particles particles, ContactLaw contact_law, Vessel v, WallLaw w, double g,
               bool walls_on)
    : p(std::move(particles)),
      contact(contact_law),
      vessel(v),
      walls(w),
      gravity(g),
      has_walls(walls_on),
      neighbors(contact_law.d, neighbor_skin_per_diameter * contact_law.d) {}

void System::compute_forces() {
  neighbors.update(p, pool.get());
  const Vessel::Bottom bottom = vessel.bottom(t);
  // Each thread writes the forces of its own slots only; the pairs between
  // two threads' slots follow, in a fixed order.
  run_parts(pool.get(), threads(), [&](int t) {
    const auto [lo, hi] = part_range(p.size(), threads(), t);
    p.ax.segment(lo, hi - lo).setZero();
    p.ay.segment(lo, hi - lo).setConstant(-gravity);
    add_contact_forces(contact, neighbors, t, p);
    if (has_walls) add_wall_forces(vessel, walls, bottom.y, bottom.v, lo, hi, p);
  });
  add_straddling_forces(contact, neighbors, p);
  forces_current = true;
}

void System::set_threads(int n) {
  neighbors.set_parts(n);
  pool = n > 1 ? std::make_unique<ThreadPool>(n) : nullptr;
}

double System::max_speed() const { return std::sqrt((p.vx.square() + p.vy.square()).maxCoeff()); }

double System::kinetic_energy() const { return 0.5 * (p.vx.square() + p.vy.square()).sum(); }

double System::potential_energy() const {
  double u = gravity * p.y.sum() + contact_potential_energy(contact, p);
  if (has_walls) u += wall_potential_energy(vessel, walls, t, p);
  return u;
}

}  // namespace grainflow::sim
