#pragma once
// The particles' state as structure-of-arrays. Slots are reordered by the
// neighbor list for memory locality; id[s] is the particle in slot s.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace grainflow::sim {

struct Particles {
  Eigen::ArrayXd x, y;    // lab-frame position
  Eigen::ArrayXd vx, vy;  // velocity
  Eigen::ArrayXd ax, ay;  // acceleration = force, as m = 1
  std::vector<std::int32_t> id;

  explicit Particles(int n = 0)
      : x(Eigen::ArrayXd::Zero(n)), y(x), vx(x), vy(x), ax(x), ay(x), id(std::size_t(n)) {
    for (int i = 0; i < n; ++i) id[std::size_t(i)] = i;
  }
  int size() const { return int(x.size()); }
};

// f(name, p.a, q.a, ...) for every per-slot array a of the particles p, q,
// ..., in this order: the one list of them. Code that must carry every array
// (the slot permutation, and so the cell sort; checkpoints; snapshots) goes
// through it, so that an array added to Particles and here cannot be left
// out of one of them and silently scrambled. The ids come last.
template <class F, class... P>
void for_each_array(F&& f, P&... p) {
  f("x", p.x...);
  f("y", p.y...);
  f("vx", p.vx...);
  f("vy", p.vy...);
  f("ax", p.ax...);
  f("ay", p.ay...);
  f("id", p.id...);
}

// A member added to Particles but not to for_each_array trips this.
static_assert(sizeof(Particles) == 6 * sizeof(Eigen::ArrayXd) + sizeof(std::vector<std::int32_t>),
              "every per-slot array of Particles must be listed in for_each_array");

}  // namespace grainflow::sim
