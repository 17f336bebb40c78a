#pragma once
// The flow picture's arrows checked against api/svg.hpp's promise, from the
// cells alone: one arrow per non-zero cell, in the cells' order, centred on
// its cell, along (jx, jy) with SVG's y pointing down, the largest |J(X,Y)|
// 0.9 of a cell long. The grid is located from the static-surface line,
// which spans the plot from X = 0 to max(columns, W/d) at Y = Ybar.

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <regex>
#include <string>
#include <vector>

namespace grainflow::test {

struct SvgLine {
  double x1, y1, x2, y2;
};

// The <line> elements whose class matches the pattern `cls`, as api/svg.cpp writes them (x1, y1, x2,
// y2, then the class).
inline std::vector<SvgLine> svg_lines(const std::string& svg, const std::string& cls) {
  const std::regex re("<line x1=\"([-0-9.]+)\" y1=\"([-0-9.]+)\" x2=\"([-0-9.]+)\" y2=\"([-0-9.]+)\" class=\"" + cls +
                      "\"");
  std::vector<SvgLine> out;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back({std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3]), std::stod((*it)[4])});
  return out;
}

struct ArrowCell {
  int X, Y;
  double jx, jy;
};

// `cells` are the non-zero cells in the order given to the picture; the
// plot spans max(columns, wall_in_cells) cells across.
inline void check_flow_arrows(const std::string& svg, const std::vector<ArrowCell>& cells, int columns,
                              double wall_in_cells, int Ybar) {
  const std::vector<SvgLine> surface = svg_lines(svg, "surface"),
                             arrows = svg_lines(svg, "arrow(?: faint)?");  // faint: not significant
  REQUIRE(surface.size() == 1);
  REQUIRE(arrows.size() == cells.size());
  const double cell_px = (surface[0].x2 - surface[0].x1) / std::max(double(columns), wall_in_cells);
  const double x0 = surface[0].x1, y_Ybar = surface[0].y1;
  double J_max = 0;
  for (const ArrowCell& c : cells) J_max = std::max(J_max, std::hypot(c.jx, c.jy));
  // Coordinates are written with 2 decimals: each end within 0.005 px.
  const double tol = 0.011;
  for (std::size_t k = 0; k < cells.size(); ++k) {
    const ArrowCell& c = cells[k];
    const SvgLine& a = arrows[k];
    CAPTURE(c.X);
    CAPTURE(c.Y);
    CHECK(std::abs((a.x1 + a.x2) / 2 - (x0 + (c.X + 0.5) * cell_px)) < tol);
    CHECK(std::abs((a.y1 + a.y2) / 2 - (y_Ybar - (c.Y + 0.5 - Ybar) * cell_px)) < tol);
    const double per_J = 0.9 * cell_px / J_max;
    CHECK(std::abs((a.x2 - a.x1) - c.jx * per_J) < tol);
    CHECK(std::abs((a.y2 - a.y1) + c.jy * per_J) < tol);  // y down in SVG
  }
}

}  // namespace grainflow::test
