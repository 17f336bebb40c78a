#include "sim/surface.hpp"

#include "sim/flow.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace grainflow::sim {

double surface_height(const Particles& p, double bottom_y, double d, int columns) {
  std::vector<double> top(std::size_t(columns), 0.0);
  for (int i = 0; i < p.size(); ++i) {
    const double h = p.y[i] - bottom_y;
    const Cell c = cell_of(p.x[i], h, d, columns);
    top[std::size_t(c.X)] = std::max(top[std::size_t(c.X)], h + p.radius[i]);
  }
  double s = 0;
  for (double h : top) s += h;
  return s / columns;
}

int surface_row(double h_s, double d) { return int(std::floor(h_s / d)); }

}  // namespace grainflow::sim
