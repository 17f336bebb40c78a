#include "sim/order.hpp"

#include <algorithm>
#include <cmath>
#include <complex>

namespace grainflow::sim {

BondOrder bond_order(std::span<const double> x, std::span<const double> y, std::span<const double> radius,
                     double cutoff) {
  const std::size_t n = x.size();
  BondOrder out;
  out.local.assign(n, 0.0);
  out.neighbours.assign(n, 0);
  if (n == 0) return out;
  std::vector<std::complex<double>> sum(n);

  // Cells no smaller than the largest neighbour distance, grown when a few
  // far-flung particles would make the grid much larger than the count.
  const double r_max = *std::max_element(radius.begin(), radius.end());
  const auto x_range = std::minmax_element(x.begin(), x.end());
  const auto y_range = std::minmax_element(y.begin(), y.end());
  // Plain values, not structured bindings: clang 14 cannot capture those.
  const double x_lo = *x_range.first, y_lo = *y_range.first;
  double cell = std::max(2 * cutoff * r_max, 1e-300);
  const double x_span = *x_range.second - x_lo, y_span = *y_range.second - y_lo;
  const double max_cells = 2.0 * double(n) + 64;
  const double cells = (x_span / cell + 1) * (y_span / cell + 1);
  if (cells > max_cells) cell *= std::sqrt(cells / max_cells);
  const int nx = int(x_span / cell) + 1, ny = int(y_span / cell) + 1;
  const auto cell_of = [&](std::size_t i) {
    return std::pair{std::min(int((x[i] - x_lo) / cell), nx - 1), std::min(int((y[i] - y_lo) / cell), ny - 1)};
  };
  std::vector<int> start(std::size_t(nx) * std::size_t(ny) + 1, 0), members(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto [cx, cy] = cell_of(i);
    ++start[std::size_t(cy) * std::size_t(nx) + std::size_t(cx) + 1];
  }
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    const auto [cx, cy] = cell_of(i);
    members[std::size_t(fill[std::size_t(cy) * std::size_t(nx) + std::size_t(cx)]++)] = int(i);
  }

  for (std::size_t i = 0; i < n; ++i) {
    const auto [cx, cy] = cell_of(i);
    for (int gy = std::max(cy - 1, 0); gy <= std::min(cy + 1, ny - 1); ++gy)
      for (int gx = std::max(cx - 1, 0); gx <= std::min(cx + 1, nx - 1); ++gx) {
        const std::size_t c = std::size_t(gy) * std::size_t(nx) + std::size_t(gx);
        for (int m = start[c]; m < start[c + 1]; ++m) {
          const std::size_t j = std::size_t(members[std::size_t(m)]);
          if (j == i) continue;
          const double dx = x[j] - x[i], dy = y[j] - y[i], r = std::hypot(dx, dy);
          const double reach = cutoff * (radius[i] + radius[j]);
          if (!(r < reach) || r == 0) continue;
          // exp(6 i theta) = (e^{i theta})^6, without an angle.
          const std::complex<double> z(dx / r, dy / r), z2 = z * z;
          sum[i] += z2 * z2 * z2;
          ++out.neighbours[i];
        }
      }
  }

  std::complex<double> total = 0;
  double local_sum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (out.neighbours[i] == 0) continue;
    const std::complex<double> psi = sum[i] / double(out.neighbours[i]);
    // |psi_6,i| of six neighbours at exactly 60 degrees can round to
    // 1 + 2^-52; the order parameter is bounded by 1.
    out.local[i] = std::min(1.0, std::abs(psi));
    local_sum += out.local[i];
    total += psi;
  }
  out.psi6 = local_sum / double(n);
  out.psi6_global = std::abs(total) / double(n);
  return out;
}

}  // namespace grainflow::sim
