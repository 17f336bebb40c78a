#include "sim/neighbor_list.hpp"

#include <algorithm>
#include <cmath>

namespace grainflow::sim {

NeighborList::NeighborList(double diameter, double skin) : diameter_(diameter), skin_(skin) {}

bool NeighborList::needs_rebuild(const Particles& p) const {
  if (x_built_.size() != p.x.size()) return true;
  const double limit = 0.25 * skin_ * skin_;  // (skin/2)^2
  return ((p.x - x_built_).square() + (p.y - y_built_).square()).maxCoeff() > limit;
}

bool NeighborList::update(Particles& p) {
  if (!needs_rebuild(p)) return false;
  sort_by_cell(p);
  build(p);
  x_built_ = p.x;
  y_built_ = p.y;
  ++builds_;
  return true;
}

void NeighborList::sort_by_cell(Particles& p) {
  const int n = p.size();
  x_lo_ = p.x.minCoeff();
  y_lo_ = p.y.minCoeff();
  const double x_span = p.x.maxCoeff() - x_lo_, y_span = p.y.maxCoeff() - y_lo_;
  // Cells no smaller than the cutoff; grown when a few far-flung particles
  // would make the grid much larger than the particle count.
  cell_ = diameter_ + skin_;
  const double max_cells = 2.0 * n + 64;
  const double cells = (x_span / cell_ + 1) * (y_span / cell_ + 1);
  if (cells > max_cells) cell_ *= std::sqrt(cells / max_cells);
  nx_ = int(x_span / cell_) + 1;
  ny_ = int(y_span / cell_) + 1;

  cell_of_.resize(std::size_t(n));
  cell_start_.assign(std::size_t(nx_) * std::size_t(ny_) + 1, 0);
  for (int i = 0; i < n; ++i) {
    const int cx = std::min(int((p.x[i] - x_lo_) / cell_), nx_ - 1);
    const int cy = std::min(int((p.y[i] - y_lo_) / cell_), ny_ - 1);
    cell_of_[std::size_t(i)] = cy * nx_ + cx;
    ++cell_start_[std::size_t(cell_of_[std::size_t(i)]) + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];

  // A stable counting sort: the new order depends on the positions alone.
  order_.resize(std::size_t(n));
  std::vector<std::int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (int i = 0; i < n; ++i) order_[std::size_t(fill[std::size_t(cell_of_[std::size_t(i)])]++)] = i;

  scratch_.resize(n);
  for (Eigen::ArrayXd* a : {&p.x, &p.y, &p.vx, &p.vy, &p.ax, &p.ay}) {
    for (int s = 0; s < n; ++s) scratch_[s] = (*a)[order_[std::size_t(s)]];
    a->swap(scratch_);
  }
  id_scratch_.resize(std::size_t(n));
  for (int s = 0; s < n; ++s) id_scratch_[std::size_t(s)] = p.id[std::size_t(order_[std::size_t(s)])];
  p.id.swap(id_scratch_);
}

void NeighborList::build(const Particles& p) {
  const int n = p.size();
  const double cutoff2 = (diameter_ + skin_) * (diameter_ + skin_);
  start_.resize(std::size_t(n) + 1);
  list_.clear();
  for (int i = 0; i < n; ++i) {
    start_[std::size_t(i)] = std::int32_t(list_.size());
    const int cx = std::min(int((p.x[i] - x_lo_) / cell_), nx_ - 1);
    const int cy = std::min(int((p.y[i] - y_lo_) / cell_), ny_ - 1);
    for (int dy = -1; dy <= 1; ++dy) {
      const int y = cy + dy;
      if (y < 0 || y >= ny_) continue;
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cx + dx;
        if (x < 0 || x >= nx_) continue;
        const std::size_t c = std::size_t(y * nx_ + x);
        // Slots are sorted by cell, so j > i keeps each pair once.
        for (int j = std::max(cell_start_[c], i + 1); j < cell_start_[c + 1]; ++j) {
          const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j];
          if (rx * rx + ry * ry < cutoff2) list_.push_back(j);
        }
      }
    }
  }
  start_[std::size_t(n)] = std::int32_t(list_.size());
}

}  // namespace grainflow::sim
