#pragma once
// The particles' state as arrays by slot: positions by component, velocity
// and acceleration with their two components side by side. Slots are
// reordered by the neighbor list for memory locality; id[s] is the particle
// in slot s.

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

// CMakeLists.txt sets it for every target that links the core: a
// translation unit with Eigen's default would free the arrays by another
// rule than the one that allocated them.
static_assert(EIGEN_MAX_ALIGN_BYTES == 64, "build with EIGEN_MAX_ALIGN_BYTES=64 (CMakeLists.txt)");

namespace grainflow::sim {

struct Particles {
  Eigen::ArrayXd x, y;  // lab-frame position
  // Velocity and acceleration (the force divided by the mass), interleaved:
  // (vx_0, vy_0, vx_1, vy_1, ...), 2 n values. The contact pass's scatter
  // then loads v_i and adds to a_i in one 16-byte access each, which took
  // it from 2.12 to 1.23 ns a touching pair (docs/performance.md, ninth
  // round); vx() ... ay() view one component.
  Eigen::ArrayXd v, a;
  // d_i / 2. The mass follows from it and the mass rule (System), so it is
  // not carried. Read where the sizes differ (ContactLaw::sized,
  // WallLaw::sized); a monodisperse system uses its one d instead, and then
  // this array holds d/2 for snapshots and checkpoints only.
  Eigen::ArrayXd radius;
  std::vector<std::int32_t> id;

  explicit Particles(int n = 0, double r = 0)
      : x(Eigen::ArrayXd::Zero(n)),
        y(x),
        v(Eigen::ArrayXd::Zero(2 * Eigen::Index(n))),
        a(v),
        radius(Eigen::ArrayXd::Constant(n, r)),
        id(std::size_t(n)) {
    for (int i = 0; i < n; ++i) id[std::size_t(i)] = i;
  }
  int size() const { return int(x.size()); }

  // One component of v or a, by slot.
  using Component = Eigen::Map<Eigen::ArrayXd, 0, Eigen::InnerStride<2>>;
  using ConstComponent = Eigen::Map<const Eigen::ArrayXd, 0, Eigen::InnerStride<2>>;
  Component vx() { return {v.data(), size()}; }
  Component vy() { return {v.data() + 1, size()}; }
  Component ax() { return {a.data(), size()}; }
  Component ay() { return {a.data() + 1, size()}; }
  ConstComponent vx() const { return {v.data(), size()}; }
  ConstComponent vy() const { return {v.data() + 1, size()}; }
  ConstComponent ax() const { return {a.data(), size()}; }
  ConstComponent ay() const { return {a.data() + 1, size()}; }
};

// The arrays a force pass reads and writes, as raw restrict pointers: the
// compiler may then keep the loads of x and v apart from the stores to a,
// instead of reloading after every store (sim/contact.cpp, sim/vessel.cpp).
struct ParticleArrays {
  const double* __restrict x;
  const double* __restrict y;
  const double* __restrict v;  // interleaved, as Particles::v
  const double* __restrict radius;
  double* __restrict a;  // interleaved, as Particles::a
};
// An aggregate, filled here: with a constructor instead, the contact pass's
// PairArrays (derived from it) took 101.0 instead of 92.2 instructions per
// particle-step (AVX2, N = 100, bench/instructions.sh).
inline ParticleArrays arrays_of(Particles& p) {
  return {p.x.data(), p.y.data(), p.v.data(), p.radius.data(), p.a.data()};
}

// f(name, p.a, q.a, ...) for every per-slot array a of the particles p, q,
// ..., in this order: the one list of them. v and a come as their
// components (vx(), ...: views, passed as temporaries, so f takes them by
// auto&& or const auto&). Code that must carry every array
// (the slot permutation, and so the cell sort; checkpoints; snapshots) goes
// through it, so that an array added to Particles and here cannot be left
// out of one of them and silently scrambled. The ids come last. The
// checkpoint format (sim/checkpoint.cpp) stores the double arrays in this
// order: adding one is a new version of that format.
template <class F, class... P>
void for_each_array(F&& f, P&... p) {
  f("x", p.x...);
  f("y", p.y...);
  f("vx", p.vx()...);
  f("vy", p.vy()...);
  f("ax", p.ax()...);
  f("ay", p.ay()...);
  f("radius", p.radius...);
  f("id", p.id...);
}

// A member added to Particles but not to for_each_array trips this.
static_assert(sizeof(Particles) == 5 * sizeof(Eigen::ArrayXd) + sizeof(std::vector<std::int32_t>),
              "every per-slot array of Particles must be listed in for_each_array");

// Every array equal, value by value (as == on doubles: 0.0 == -0.0).
inline bool operator==(const Particles& a, const Particles& b) {
  bool equal = true;
  for_each_array([&](const char*, const auto& u,
                     const auto& v) { equal = equal && std::equal(u.begin(), u.end(), v.begin(), v.end()); },
                 a, b);
  return equal;
}

// The particles with slot s holding particle s: the order of snapshots and
// checkpoints, independent of the slot order of the run.
inline Particles by_id(const Particles& p) {
  Particles out(p.size());
  for_each_array(
      [&](const char*, auto&& to, const auto& from) {
        using Index = decltype(to.size());
        for (std::size_t s = 0; s < p.id.size(); ++s) to[Index(p.id[s])] = from[Index(s)];
      },
      out, p);
  return out;
}

}  // namespace grainflow::sim
