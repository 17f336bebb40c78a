// The bond-orientational order psi_6 (sim/order.hpp) on hand-made beds.

#include "sim/order.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

using namespace grainflow::sim;
namespace test = grainflow::test;

namespace {

struct Bed {
  std::vector<double> x, y, radius;
  void add(double px, double py, double r = 1) {
    x.push_back(px);
    y.push_back(py);
    radius.push_back(r);
  }
  BondOrder order() const { return bond_order(x, y, radius); }
};

}  // namespace

TEST_CASE("psi_6 is 1 for every disk of a perfect triangular lattice, its edges included") {
  // 10 x 10 disks of diameter 2 touching: every bond at a multiple of 60 degrees.
  Bed bed;
  for (int row = 0; row < 10; ++row)
    for (int col = 0; col < 10; ++col) bed.add(2.0 * col + (row % 2), std::sqrt(3.0) * row);
  const BondOrder o = bed.order();
  // Sums of 2-6 unit complex numbers of angle 6 theta = 360 k degrees,
  // rounded in the last bits: 1e-12.
  CHECK(o.psi6 == test::relative(1.0, 1e-12));
  CHECK(o.psi6_global == test::relative(1.0, 1e-12));
  for (double l : o.local) CHECK(l == test::relative(1.0, 1e-12));
  // An interior disk has the six neighbours of the first shell, not the
  // second at sqrt(3) d (beyond the cutoff 1.3 d).
  CHECK(o.neighbours[5 * 10 + 5] == 6);
}

TEST_CASE("psi_6 of a 3 x 3 square lattice is 4/27, computed by hand") {
  // Spacing 2 = d. Bonds at 0, 90, 180, 270 degrees give exp(6 i theta) =
  // 1, -1, 1, -1; the diagonals (2 sqrt 2 = 1.41 d) are beyond 1.3 d.
  // Corners: two bonds at 90 degrees, (1 - 1)/2 = 0. Centre: four, 0.
  // Edge middles: three bonds, |1 - 1 + 1| / 3 = 1/3 (+1/3 on the top and
  // bottom rows, -1/3 on the left and right). Mean |psi_6,i| = 4 (1/3) / 9
  // = 4/27; the mean psi_6,i is (2/3 - 2/3) / 9 = 0.
  Bed bed;
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) bed.add(2.0 * col, 2.0 * row);
  const BondOrder o = bed.order();
  CHECK(o.psi6 == test::relative(4.0 / 27, 1e-14));
  CHECK(o.psi6_global < 1e-15);
  CHECK(o.local[0] < 1e-15);                            // a corner
  CHECK(o.local[4] < 1e-15);                            // the centre
  CHECK(o.local[1] == test::relative(1.0 / 3, 1e-14));  // an edge middle
  CHECK(o.neighbours[4] == 4);
}

TEST_CASE("neighbours are the disks closer than 1.3 times the contact distance; a lone disk counts 0") {
  // Radii 1 and 0.5: contact distance 1.5, cutoff 1.95. One neighbour at
  // 45 degrees gives |exp(6 i pi/4)| = 1; a disk beyond the cutoff none.
  Bed bed;
  bed.add(0, 0, 1);
  bed.add(1.94 / std::sqrt(2.0), 1.94 / std::sqrt(2.0), 0.5);
  bed.add(100, 0, 1);
  bed.add(101.96, 0, 0.5);
  const BondOrder o = bed.order();
  CHECK(o.neighbours == std::vector<int>{1, 1, 0, 0});
  CHECK(o.local[0] == test::relative(1.0, 1e-14));
  CHECK(o.local[2] == 0);
  CHECK(o.psi6 == test::relative(0.5, 1e-14));  // (1 + 1 + 0 + 0) / 4
  // Both bonds of the pair are exp(6 i 45 deg) = exp(i 270 deg) = -i.
  CHECK(o.psi6_global == test::relative(0.5, 1e-14));
}

TEST_CASE("an ideal gas has no global order, and E |psi_6,i|^2 = 1 / n_i") {
  // 20,000 points uniform in a 200 x 200 square, radius 1: n_i is Poisson of
  // mean 0.5 pi 2.6^2 = 10.6, and the bond angles of an interior disk are
  // independent and uniform, so |sum_j exp(6 i theta_j)|^2 has mean n_i.
  // Over ~18,000 interior disks the mean of |psi_6,i|^2 - 1/n_i has a
  // spread of ~0.1/sqrt(18000) ~ 1e-3 (neighbouring disks share bonds,
  // which at most doubles it): bound 0.005. |mean psi_6,i| ~ sqrt(0.1/2e4)
  // = 0.002: bound 0.01. The mean |psi_6,i| is far from 0 (0.288 for seed 3).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 200);
  Bed bed;
  for (int i = 0; i < 20000; ++i) bed.add(u(rng), u(rng));
  const BondOrder o = bed.order();
  double excess = 0;
  int interior = 0;
  for (std::size_t i = 0; i < bed.x.size(); ++i) {
    const bool inside = bed.x[i] > 2.6 && bed.x[i] < 197.4 && bed.y[i] > 2.6 && bed.y[i] < 197.4;
    if (!inside || o.neighbours[i] == 0) continue;
    excess += o.local[i] * o.local[i] - 1.0 / o.neighbours[i];
    ++interior;
  }
  REQUIRE(interior > 15000);
  MESSAGE("mean |psi_6,i|: " << o.psi6 << ", |mean psi_6,i|: " << o.psi6_global);
  CHECK(std::abs(excess / interior) < 0.005);
  CHECK(o.psi6_global < 0.01);
  CHECK(o.psi6 < 0.5);
}
