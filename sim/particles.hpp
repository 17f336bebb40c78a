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

}  // namespace grainflow::sim
