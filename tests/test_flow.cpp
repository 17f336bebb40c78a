// The flow measurement on hand-made sequences of cells (docs/model.md,
// "Measurement"), computed by hand.

#include "sim/flow.hpp"
#include "sim/particles.hpp"
#include "sim/surface.hpp"

#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace grainflow::sim;
namespace test = grainflow::test;

TEST_CASE("a particle crossing one cell boundary adds its displacement to both cells") {
  const FlowField f = measure_flow({{{0, 0}}, {{1, 0}}}, 3);  // one interval, M = 1
  CHECK(f.Jx(0, 0) == 1);
  CHECK(f.Jx(1, 0) == 1);
  CHECK(f.Jx(2, 0) == 0);
  CHECK(f.Jy(0, 0) == 0);
  CHECK(total_flow(f) == test::relative(std::sqrt(2.0), 1e-15));  // exact sums, one sqrt
  CHECK(row_flow(f) == std::vector<double>{std::sqrt(2.0)});
}

TEST_CASE("a particle standing still makes no flow") {
  const FlowField f = measure_flow({{{1, 2}}, {{1, 2}}, {{1, 2}}}, 3);
  CHECK(total_flow(f) == 0);
}

TEST_CASE("a particle that returns to its cell makes no net flow") {
  const FlowField f = measure_flow({{{0, 0}}, {{1, 0}}, {{0, 0}}}, 2);
  CHECK(f.Jx(0, 0) == 0);
  CHECK(f.Jx(1, 0) == 0);
  CHECK(total_flow(f) == 0);
}

TEST_CASE("the flow is averaged over the M intervals") {
  // 0 -> 1 -> 2 along a row: (1,0) into cells 0 and 1, then into 1 and 2; M = 2.
  const FlowField f = measure_flow({{{0, 0}}, {{1, 0}}, {{2, 0}}}, 3);
  CHECK(f.Jx(0, 0) == 0.5);
  CHECK(f.Jx(1, 0) == 1.0);
  CHECK(f.Jx(2, 0) == 0.5);
  CHECK(total_flow(f) == test::relative(std::sqrt(1.5), 1e-15));  // sums of halves are exact; one sqrt
}

TEST_CASE("a jump across a corner counts both displacement components in both cells") {
  const FlowField f = measure_flow({{{0, 0}}, {{1, 1}}}, 2);
  CHECK(f.Jx(0, 0) == 1);
  CHECK(f.Jy(0, 0) == 1);
  CHECK(f.Jx(1, 1) == 1);
  CHECK(f.Jy(1, 1) == 1);
  CHECK(f.Jx(1, 0) == 0);
  CHECK(f.Jx(0, 1) == 0);
}

TEST_CASE("row flow and the vertical radius of two moving particles, by hand") {
  // Particle 0 moves up (0,1) -> (0,2): (0,1) into rows 1 and 2.
  // Particle 1 moves right (1,3) -> (2,3): (1,0) into cells (1,3) and (2,3).
  const FlowField f = measure_flow({{{0, 1}, {1, 3}}, {{0, 2}, {2, 3}}}, 3);
  const auto JY = row_flow(f);
  REQUIRE(JY.size() == 4);
  CHECK(JY[0] == 0);
  CHECK(JY[1] == 1);
  CHECK(JY[2] == 1);
  CHECK(JY[3] == test::relative(std::sqrt(2.0), 1e-15));  // exact sums, one sqrt
  CHECK(total_flow(f) == test::relative(2.0, 1e-15));     // sqrt(1 + 1 + 1 + 1), exact
  // Ybar = 2: weights 1 (Y = 2) and sqrt 2 (Y = 3), a two-point distribution
  // with p = sqrt2 / (1 + sqrt2) at Y = 3, so R^2 = p (1 - p).
  const double p = std::sqrt(2.0) / (1 + std::sqrt(2.0));
  CHECK(convection_radius(JY, 2) ==
        test::relative(std::sqrt(p * (1 - p)), 1e-14));  // a few roundings in the weighted sums
  // Ybar = 3: one row, no spread.
  CHECK(convection_radius(JY, 3) == 0);
}

TEST_CASE("the vertical radius is 0 where the rows above the surface carry no flow") {
  CHECK(convection_radius({1.0, 2.0, 0.0, 0.0}, 2) == 0);
  CHECK(convection_radius({}, 0) == 0);
}

TEST_CASE("the vertical radius of uniform flow over three rows is sqrt(2/3)") {
  CHECK(convection_radius({5.0, 1.0, 1.0, 1.0}, 1) ==
        test::relative(std::sqrt(2.0 / 3.0), 1e-14));  // weighted sums of three rows
}

TEST_CASE("cells are d x d in vessel coordinates and clamped to the grid") {
  CHECK(cell_of(3.0, 5.0, 2.0, 13) == Cell{1, 2});
  CHECK(cell_of(-0.01, -0.3, 2.0, 13) == Cell{0, 0});  // overlapping a wall or the bottom
  CHECK(cell_of(25.99, 0.0, 2.0, 13) == Cell{12, 0});
  CHECK(cell_of(26.5, 0.0, 2.0, 13) == Cell{12, 0});
  CHECK(cell_of(1.0, 1e9, 2.0, 13).Y == max_rows - 1);
}

TEST_CASE("the static surface is the mean of the columns' highest tops") {
  // d = 2, two columns. Column 0: tops at 2 and 4 above the bottom at y = 1;
  // column 1: top at 2. h_s = (4 + 2) / 2 = 3, Ybar = floor(3/2) = 1.
  Particles p(3, 1.0);
  p.x << 1, 1, 3;
  p.y << 2, 4, 2;
  const double h = surface_height(p, 1.0, 2.0, 2);
  CHECK(h == test::relative(3.0, 1e-14));  // a mean of two column tops
  CHECK(surface_row(h, 2.0) == 1);
}

TEST_CASE("an empty column counts as height 0 in the static surface") {
  Particles p(1, 1.0);
  p.x << 1;
  p.y << 1;  // top at 2 above the bottom at 0
  // a mean of two column tops
  CHECK(surface_height(p, 0.0, 2.0, 2) == test::relative(1.0, 1e-14));
}
