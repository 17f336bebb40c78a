#pragma once
// A Verlet neighbor list built from a cell list: every pair closer than
// d + skin, each pair once, rebuilt only when some particle has moved more
// than skin/2 since the last build (then no pair can have come into contact
// unseen). A rebuild also sorts the particle slots by cell, so that
// neighbours sit close in memory.

#include "sim/particles.hpp"

#include <cstdint>
#include <vector>

namespace grainflow::sim {

class NeighborList {
 public:
  NeighborList(double diameter, double skin);

  // Rebuilds when needed (always on the first call). Returns whether it did.
  bool update(Particles& p);

  // Slot i's neighbours j > i are neighbors()[begin(i) .. begin(i+1)).
  std::int32_t begin(int i) const { return start_[std::size_t(i)]; }
  const std::vector<std::int32_t>& neighbors() const { return list_; }
  std::int64_t builds() const { return builds_; }

 private:
  bool needs_rebuild(const Particles& p) const;
  void sort_by_cell(Particles& p);
  void build(const Particles& p);

  double diameter_, skin_;
  double cell_ = 0, x_lo_ = 0, y_lo_ = 0;
  int nx_ = 0, ny_ = 0;
  std::vector<std::int32_t> cell_start_, cell_of_, order_;
  std::vector<std::int32_t> start_, list_;
  Eigen::ArrayXd x_built_, y_built_;
  Eigen::ArrayXd scratch_;
  std::vector<std::int32_t> id_scratch_;
  std::int64_t builds_ = 0;
};

}  // namespace grainflow::sim
