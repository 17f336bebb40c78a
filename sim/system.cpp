#include "sim/system.hpp"

#include "sim/dispatch.hpp"
#include "sim/integrator.hpp"
#include "sim/params.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace grainflow::sim {

namespace {

// max_i vx_i^2 + vy_i^2, for the adaptive step. The AVX variants take the
// maximum of the bits read as integers (the same order for doubles >= 0),
// which GCC vectorises, a maximum of doubles it does not without
// -ffinite-math-only; baseline x86-64 has no 64-bit integer compare, and
// takes Eigen's maximum of doubles instead. A maximum is exact in any
// order: the variants agree to the bit. A NaN velocity (an unstable step,
// which run's check_stable reports at the next sample) gives NaN in every
// variant: the bits' sign is cleared, so that a NaN whose sign bit is set
// (x86's default NaN is one) stays above +inf instead of below 0, and the
// baseline's maximum propagates NaN.
constexpr std::int64_t magnitude = INT64_MAX;  // all bits but the sign
[[gnu::always_inline]] inline double max_speed2_body(const double* __restrict v, int lo, int hi) {
  std::int64_t m = 0;
  for (int i = lo; i < hi; ++i)
    m = std::max(m, std::bit_cast<std::int64_t>(v[2 * i] * v[2 * i] + v[2 * i + 1] * v[2 * i + 1]) & magnitude);
  return std::bit_cast<double>(m);
}

namespace max_speed2_variants {
double baseline(const Particles& p, int lo, int hi) {
  return hi > lo ? (p.vx().segment(lo, hi - lo).square() + p.vy().segment(lo, hi - lo).square())
                       .maxCoeff<Eigen::PropagateNaN>()
                 : 0.0;
}
[[gnu::target("avx2")]] double avx2(const Particles& p, int lo, int hi) { return max_speed2_body(p.v.data(), lo, hi); }
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] double avx512(const Particles& p, int lo, int hi) {
  return max_speed2_body(p.v.data(), lo, hi);
}
}  // namespace max_speed2_variants

// a_i = (ax0, ay0) before the forces are added (a interleaved), in one
// vectorised pass instead of Eigen's setConstant: ~300 instructions a step
// at N = 100. ax0 is a parameter, not the literal 0, so that GCC does not
// turn the loop into memset.
[[gnu::always_inline]] inline void start_accelerations_body(double* __restrict a, double ax0, double ay0, int lo,
                                                            int hi) {
  for (int i = lo; i < hi; ++i) {
    a[2 * i] = ax0;
    a[2 * i + 1] = ay0;
  }
}

GRAINFLOW_VARIANTS(void, start_accelerations, start_accelerations_body,
                   (double* __restrict a, double ax0, double ay0, int lo, int hi), (a, ax0, ay0, lo, hi))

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

void System::compute_forces(const Folded& folded) {
  const Vessel::Bottom bottom = begin_forces(folded.beyond);
  run_parts(pool.get(), threads(), [&](int part) { part_forces(part, bottom, folded); });
  forces_current = true;
}

void System::part_forces(int part, const Vessel::Bottom& bottom, const Folded& folded) {
  const NeighborList::Part& own = neighbors.part(part);
  const int lo = own.lo, hi = own.hi;
  const bool unit_mass = mass_diameter == 0;
  if (!folded.started) start_accelerations(p.a.data(), 0.0, start_ay(), lo, hi);
  add_straddling_forces(contact, neighbors, part, Straddling::from_earlier_parts, p);
  add_contact_forces(contact, neighbors, part, p);
  add_straddling_forces(contact, neighbors, part, Straddling::to_later_parts, p);
  if (pool) pool->arrive();
  // The walls, the division by m_i and the kick of the slots [from, to),
  // the kick folded into the wall pass where nothing comes between them.
  const bool kick_in_walls = folded.kick && has_walls && unit_mass;
  const auto finish = [&](int from, int to) {
    if (has_walls)
      add_wall_forces(vessel, walls, bottom.y, bottom.v, from, to, p, kick_in_walls ? folded.kick : std::nullopt);
    if (!unit_mass)
      for (int i = from; i < to; ++i) {
        const double s = mass_diameter / (2 * p.radius[i]);
        const double inverse_mass = s * s;  // 1/m_i = (mass_diameter / d_i)^2
        p.a[2 * i] *= inverse_mass;
        p.a[2 * i + 1] = p.a[2 * i + 1] * inverse_mass - gravity;
      }
    if (folded.kick && !kick_in_walls) kick(p, *folded.kick, from, to);
  };
  if (!pool || !folded.kick) return finish(lo, hi);
  // The slots no other part reads first, while the others may still be
  // reading this part's v_i in their straddling pairs; the rest once all
  // have.
  finish(own.unshared_lo, own.unshared_hi);
  pool->await_arrivals();
  finish(lo, own.unshared_lo);
  finish(own.unshared_hi, hi);
}

void System::set_threads(int n) {
  if (n < 1 || n > max_threads) throw std::invalid_argument("System::set_threads: threads outside [1, max_threads]");
  neighbors.set_parts(n);
  pool = n > 1 ? std::make_unique<ThreadPool>(n) : nullptr;
}

// With threads, each thread takes its own part: a pass over all v_i on the
// calling thread alone, every step, left the other waiting, and then pulled
// its part's v_i into the other core's cache (a 2-thread job at N = 100,000
// ran 1.3x one thread's speed, docs/performance.md).
double System::max_speed() const {
  const auto max_speed2 =
      pick(&max_speed2_variants::baseline, &max_speed2_variants::avx2, &max_speed2_variants::avx512);
  // A maximum is exact in any order, and doubles >= 0 are ordered as their
  // bits: the parts meet in an atomic maximum of the bits.
  std::atomic<std::int64_t> m{0};
  for_parts([&](int lo, int hi) {
    const std::int64_t v = std::bit_cast<std::int64_t>(max_speed2(p, lo, hi)) & magnitude;
    for (std::int64_t seen = m.load(std::memory_order_relaxed);
         seen < v && !m.compare_exchange_weak(seen, v, std::memory_order_relaxed);) {
    }
  });
  return std::sqrt(std::bit_cast<double>(m.load(std::memory_order_relaxed)));
}

Eigen::ArrayXd System::masses() const {
  if (mass_diameter == 0) return Eigen::ArrayXd::Ones(p.size());
  return (2 * p.radius / mass_diameter).square();
}

// Sums of blocks of a fixed size, added in the blocks' order: the same bits
// for any number of threads, which share the blocks out. Each block's
// v_i^2 are formed in an array of their own (one per thread, kept), so that
// Eigen sums them in vectors as it did the v_i of separate arrays: the
// same bits as before v was interleaved.
double System::kinetic_energy() const {
  constexpr int block = 4096;
  const int n = p.size(), blocks = std::max(1, (n + block - 1) / block);
  const auto block_sum = [&](int b) {
    const int lo = b * block, size = std::min(n, lo + block) - lo;
    thread_local Eigen::ArrayXd v2_of_block;
    v2_of_block.resize(size);
    v2_of_block = p.vx().segment(lo, size).square() + p.vy().segment(lo, size).square();
    const auto& v2 = v2_of_block;
    return 0.5 *
           (mass_diameter == 0 ? v2.sum() : ((2 * p.radius.segment(lo, size) / mass_diameter).square() * v2).sum());
  };
  if (blocks == 1) return block_sum(0);
  block_sums_.resize(std::size_t(blocks));
  run_parts(pool.get(), threads(), [&](int t) {
    const auto [first, last] = part_range(blocks, threads(), t);
    for (int b = first; b < last; ++b) block_sums_[std::size_t(b)] = block_sum(b);
  });
  double e = 0;
  for (const double sum : block_sums_) e += sum;
  return e;
}

double System::potential_energy() const {
  double u = gravity * (mass_diameter == 0 ? p.y.sum() : (masses() * p.y).sum()) + contact_potential_energy(contact, p);
  if (has_walls) u += wall_potential_energy(vessel, walls, t, p);
  return u;
}

}  // namespace grainflow::sim
