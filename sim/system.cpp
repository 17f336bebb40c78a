#include "sim/system.hpp"

#include "sim/dispatch.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace grainflow::sim {

namespace {

// max_i vx_i^2 + vy_i^2, for the adaptive step. The AVX variants take the
// maximum of the bits read as integers (the same order for doubles >= 0),
// which GCC vectorises, a maximum of doubles it does not without
// -ffinite-math-only; baseline x86-64 has no 64-bit integer compare, and
// takes Eigen's SSE2 maximum of doubles instead. A maximum is exact in any
// order: the variants agree to the bit.
[[gnu::always_inline]] inline double max_speed2_body(const double* __restrict vx, const double* __restrict vy, int n) {
  std::int64_t m = 0;
  for (int i = 0; i < n; ++i) m = std::max(m, std::bit_cast<std::int64_t>(vx[i] * vx[i] + vy[i] * vy[i]));
  return std::bit_cast<double>(m);
}

namespace max_speed2_variants {
double baseline(const Particles& p) { return p.size() ? (p.vx.square() + p.vy.square()).maxCoeff() : 0.0; }
[[gnu::target("avx2")]] double avx2(const Particles& p) { return max_speed2_body(p.vx.data(), p.vy.data(), p.size()); }
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] double avx512(const Particles& p) {
  return max_speed2_body(p.vx.data(), p.vy.data(), p.size());
}
}  // namespace max_speed2_variants

// a_i = (ax0, ay0) before the forces are added, in one vectorised pass
// instead of Eigen's setZero (a call to memset) and setConstant (SSE2 in
// the portable build): ~300 instructions a step at N = 100. ax0 is a
// parameter, not the literal 0, so that GCC does not turn the loop back
// into memset.
[[gnu::always_inline]] inline void start_accelerations_body(double* __restrict ax, double* __restrict ay, double ax0,
                                                            double ay0, int lo, int hi) {
  for (int i = lo; i < hi; ++i) {
    ax[i] = ax0;
    ay[i] = ay0;
  }
}

GRAINFLOW_VARIANTS(void, start_accelerations, start_accelerations_body,
                   (double* __restrict ax, double* __restrict ay, double ax0, double ay0, int lo, int hi),
                   (ax, ay, ax0, ay0, lo, hi))

}  // namespace

System::System(Particles particles, ContactLaw contact_law, Vessel v, WallLaw w, double g, bool walls_on)
    : p(std::move(particles)),
      contact(contact_law),
      vessel(v),
      walls(w),
      gravity(g),
      has_walls(walls_on),
      neighbors(contact_law.sized && p.size() > 0 ? 2 * p.radius.maxCoeff() : contact_law.d,
                neighbor_skin_per_diameter * contact_law.d) {}

Vessel::Bottom System::begin_forces(std::optional<bool> beyond) {
  neighbors.update(p, pool.get(), beyond);
  return vessel.bottom(t);
}

// With unit masses the sums start from -g and are the accelerations; else
// they are the forces, divided by m_i once all are in.
void System::part_forces(int part, int lo, int hi, const Vessel::Bottom& bottom) {
  const bool unit_mass = mass_diameter == 0;
  start_accelerations(p.ax.data(), p.ay.data(), 0.0, unit_mass ? -gravity : 0.0, lo, hi);
  add_straddling_forces(contact, neighbors, part, p);
  if (pool) pool->arrive();
  add_contact_forces(contact, neighbors, part, p);
  if (has_walls) add_wall_forces(vessel, walls, bottom.y, bottom.v, lo, hi, p);
  if (!unit_mass)
    for (int i = lo; i < hi; ++i) {
      const double s = mass_diameter / (2 * p.radius[i]);
      const double inverse_mass = s * s;  // 1/m_i = (mass_diameter / d_i)^2
      p.ax[i] *= inverse_mass;
      p.ay[i] = p.ay[i] * inverse_mass - gravity;
    }
}

void System::set_threads(int n) {
  neighbors.set_parts(n);
  pool = n > 1 ? std::make_unique<ThreadPool>(n) : nullptr;
}

double System::max_speed() const {
  return std::sqrt(pick(&max_speed2_variants::baseline, &max_speed2_variants::avx2, &max_speed2_variants::avx512)(p));
}

Eigen::ArrayXd System::masses() const {
  if (mass_diameter == 0) return Eigen::ArrayXd::Ones(p.size());
  return (2 * p.radius / mass_diameter).square();
}

double System::kinetic_energy() const {
  if (mass_diameter == 0) return 0.5 * (p.vx.square() + p.vy.square()).sum();
  return 0.5 * (masses() * (p.vx.square() + p.vy.square())).sum();
}

double System::potential_energy() const {
  double u = gravity * (mass_diameter == 0 ? p.y.sum() : (masses() * p.y).sum()) + contact_potential_energy(contact, p);
  if (has_walls) u += wall_potential_energy(vessel, walls, t, p);
  return u;
}

}  // namespace grainflow::sim
