// Disks of their own sizes and masses, and the random start (docs/model.md,
// "Sizes, masses, the start and the order parameter"): the defaults stay
// the specification's run to the bit, the sized forces agree with a plain
// all-pairs loop, a collision of unequal disks has the e and t_col its mass
// rule implies, and the sizes and starts are what their parameters say.

#include "model_checks.hpp"
#include "sim/integrator.hpp"
#include "sim/run.hpp"
#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

using namespace grainflow;
using namespace grainflow::sim;

namespace {

Params short_run(double gamma = 2.71, std::uint64_t seed = 7) {
  Params p;
  p.gamma = gamma;
  p.seed = seed;
  p.periods_transient = 10;
  p.periods_measure = 40;
  p.snapshot_every = 5;
  return p;
}

using test::record;
using test::Recorded;
using test::same_bits;

// n disks of diameters in [1, 3] at random in a vessel of width W, many of
// them overlapping each other or a wall, the vessel vibrating at t = 1.3.
System random_sized_bed(int n, double W, std::uint64_t seed, int threads, bool area_mass) {
  const Derived d = derive(Params{});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1), v(-1, 1);
  const double height = 2.0 * n * 1.9 / W;
  Particles p(n);
  for (int i = 0; i < n; ++i) {
    p.x[i] = -0.3 + (W + 0.6) * u(rng);
    p.y[i] = -0.3 + height * u(rng);
    p.vx()[i] = v(rng);
    p.vy()[i] = v(rng);
    p.radius[i] = 0.5 + u(rng);
  }
  System s(std::move(p), ContactLaw{d.k, d.eta, 2.0, true}, Vessel{W, 1.1, 1.14, true},
           WallLaw{d.k, 1.0, 20, d.eta, true}, 1.0);
  if (area_mass) s.mass_diameter = 2.0;
  s.t = 1.3;
  s.set_threads(threads);
  return s;
}

// Disks of diameters d_i and d_j head-on at relative speed 1, no gravity,
// no walls, the contact beginning 0.3 of a step after a step (as
// test::head_on): the restitution and the contact duration, interpolated
// between steps.
test::Collision unequal_head_on(double d_i, double d_j, bool area_mass) {
  const Params prm;
  const Derived d = derive(prm);
  const double reach = (d_i + d_j) / 2;
  Particles p(2);
  p.x << 10, 10 + reach + 0.5 + 0.3 * d.dt_max;
  p.y << 10, 10;
  // Zero total momentum: v_i m_i + v_j m_j = 0, v_i - v_j = 1.
  const double m_i = area_mass ? std::pow(d_i / 2, 2) : 1, m_j = area_mass ? std::pow(d_j / 2, 2) : 1;
  p.vx() << m_j / (m_i + m_j), -m_i / (m_i + m_j);
  p.radius << d_i / 2, d_j / 2;
  System s(std::move(p), ContactLaw{d.k, d.eta, 2.0, true}, Vessel{1e9, 0, 0, false}, WallLaw{d.k, 1.0, 0, 0, true},
           0.0, /*has_walls=*/false);
  if (area_mass) s.mass_diameter = 2.0;
  auto gap = [&] { return std::hypot(s.p.x[1] - s.p.x[0], s.p.y[1] - s.p.y[0]) - reach; };
  double t_in = -1, t_out = -1, g_prev = gap(), t_prev = 0;
  while (s.t < 5 && t_out < 0) {
    step(s, Integrator::verlet, adaptive_dt(s, d.dt_max, prm.alpha));
    const double g = gap();
    if (t_in < 0 && g < 0) t_in = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    if (t_in >= 0 && g >= 0) t_out = t_prev + (s.t - t_prev) * g_prev / (g_prev - g);
    g_prev = g;
    t_prev = s.t;
  }
  REQUIRE(t_out > 0);
  return {std::abs(s.p.vx()[1] - s.p.vx()[0]), t_out - t_in};
}

// The largest overlap of two disks, or of a disk with a wall or the bottom,
// relative to their contact distance (d_ij, or d_i for a wall).
double largest_relative_overlap(const System& s) {
  const Particles& p = s.p;
  const double yb = s.vessel.bottom_y(s.t), W = s.vessel.W;
  double worst = 0;
  for (int i = 0; i < p.size(); ++i) {
    const double r = p.radius[i];
    worst = std::max({worst, (r - p.x[i]) / (2 * r), (r - (W - p.x[i])) / (2 * r), (r - (p.y[i] - yb)) / (2 * r)});
    for (int j = i + 1; j < p.size(); ++j) {
      const double d_ij = r + p.radius[j];
      worst = std::max(worst, (d_ij - std::hypot(p.x[i] - p.x[j], p.y[i] - p.y[j])) / d_ij);
    }
  }
  return worst;
}

}  // namespace

// The bits of a default run, printed in hexfloat: those of the build before
// sizes existed (main at f13debb) until the pair list was ordered by
// increasing j so that the force sums are the same for any threads
// (issue 14, docs/performance.md); pinned anew then. A change here changes
// every run's bits and is made on purpose only. A build for its machine
// (-DGRAINFLOW_NATIVE=ON) may differ in the last bits (docs/model.md, "start"),
// so the portable build alone is held to them.
TEST_CASE("a default run gives the bits pinned here, with or without sizes in the code") {
#if defined(__AVX__)
  MESSAGE("a build for this machine's vector width: the portable build's bits do not apply");
#else
  const RunResult r = run(short_run());
  CHECK(same_bits(r.J, 0x1.9e91e1a5d5462p+1));
  CHECK(same_bits(r.R, 0x1.ee81aca29d4b9p+0));
  CHECK(r.steps == 120952);
  CHECK(r.neighbor_builds == 2998);
  CHECK(r.settling.steps == 19220);
  CHECK(same_bits(r.surface_height, 0x1.cac7082c5bbd7p+3));
#endif
}

TEST_CASE("uniform sizes of dispersity 0 give the monodisperse run to the bit") {
  // The sized loops then add d/2 + d/2 = d exactly: the same contacts, forces
  // and steps, though through other instances of the loops.
  Params sized = short_run(1.44, 3);
  sized.size_distribution = SizeDistribution::uniform;
  const Recorded a = record(short_run(1.44, 3)), b = record(sized);
  CHECK(same_bits(a.result.J, b.result.J));
  CHECK(same_bits(a.result.R, b.result.R));
  CHECK(same_bits(a.result.flow.jx, b.result.flow.jx));
  CHECK(same_bits(a.result.flow.jy, b.result.flow.jy));
  CHECK(a.result.steps == b.result.steps);
  REQUIRE(a.snapshots.size() == b.snapshots.size());
  for (std::size_t k = 0; k < a.snapshots.size(); ++k) {
    CHECK(same_bits(a.snapshots[k].x, b.snapshots[k].x));
    CHECK(same_bits(a.snapshots[k].vy, b.snapshots[k].vy));
  }
}

TEST_CASE("the sized forces equal a plain all-pairs loop to 1e-12, walls and masses included") {
  for (bool area_mass : {false, true})
    for (int threads : {1, 2})
      for (int n : {7, 100, 1000}) {
        CAPTURE(area_mass);
        CAPTURE(threads);
        CAPTURE(n);
        System s = random_sized_bed(n, std::max(4.0, 0.26 * n), std::uint64_t(n + threads), threads, area_mass);
        s.compute_forces();
        Eigen::ArrayXd ax, ay;
        test::reference_accelerations(s, ax, ay);
        // Relative to the largest acceleration: the sums differ in order only.
        const double scale = std::max({ax.abs().maxCoeff(), ay.abs().maxCoeff(), DBL_MIN});
        CHECK(std::max((s.p.ax() - ax).abs().maxCoeff(), (s.p.ay() - ay).abs().maxCoeff()) / scale <= 1e-12);
      }
}

TEST_CASE("the neighbour list of sized disks misses no contact while the bed moves") {
  System s = random_sized_bed(300, 78, 11, 1, false);
  s.walls.eta_side = 0;
  for (int n = 0; n < 400; ++n) {
    step(s, Integrator::verlet, 0.002);
    if (n % 40 != 0) continue;
    Eigen::ArrayXd ax, ay;
    s.compute_forces();
    test::reference_accelerations(s, ax, ay);
    const double scale = std::max({ax.abs().maxCoeff(), ay.abs().maxCoeff(), DBL_MIN});
    CHECK(std::max((s.p.ax() - ax).abs().maxCoeff(), (s.p.ay() - ay).abs().maxCoeff()) / scale <= 1e-12);
  }
}

TEST_CASE("unequal disks of unit mass collide with the e and t_col of the parameters") {
  // mu = 1/2 for every pair: e = 0.9, t_col = 0.1 whatever the sizes; the
  // specification's bounds (1%, 2%); equal disks measure -0.04% and -0.12%.
  const test::Collision c = unequal_head_on(1.5, 2.5, false);
  CHECK(c.restitution == test::relative(0.9, 0.01));
  CHECK(c.duration == test::relative(0.1, 0.02));
}

TEST_CASE("unequal disks of area masses collide with the e and t_col of their reduced mass") {
  // m = (d_i/d)^2 = 0.5625 and 1.5625, mu = 0.41360; with k, eta of e = 0.9,
  // t_col = 0.1: omega = sqrt(k/mu - eta^2/(4 mu^2)), t_col = pi/omega,
  // e = exp(-eta pi / (2 mu omega)) (docs/model.md): t_col = 0.090962,
  // e = 0.89060. The same bounds as the specification's check.
  const Derived d = derive(Params{});
  const double m_i = 0.5625, m_j = 1.5625, mu = m_i * m_j / (m_i + m_j);
  const double omega = std::sqrt(d.k / mu - d.eta * d.eta / (4 * mu * mu));
  const double t_col = std::numbers::pi / omega, e = std::exp(-d.eta * std::numbers::pi / (2 * mu * omega));
  REQUIRE(t_col == test::relative(0.090962, 1e-5));
  REQUIRE(e == test::relative(0.89060, 1e-5));
  const test::Collision c = unequal_head_on(1.5, 2.5, true);
  CHECK(c.restitution == test::relative(e, 0.01));
  CHECK(c.duration == test::relative(t_col, 0.02));
  // Disks of d under the area rule are the specification's pair.
  const test::Collision equal = unequal_head_on(2, 2, true);
  CHECK(equal.restitution == test::relative(0.9, 0.01));
}

TEST_CASE("the diameters drawn for a seed are reproducible, within their bounds, and other seeds draw others") {
  Params p;
  p.particles = 10000;
  p.size_distribution = SizeDistribution::uniform;
  p.size_dispersity = 0.2;
  const std::vector<double> a = diameters(p), b = diameters(p);
  CHECK(same_bits(a, b));
  CHECK(*std::min_element(a.begin(), a.end()) >= 2 * 0.8);
  CHECK(*std::max_element(a.begin(), a.end()) < 2 * 1.2);
  // The mean of 10^4 uniform draws of sd 0.4 / sqrt(3) = 0.23: within
  // 0.0023 of d = 2 per sigma; 5 sigma.
  double mean = 0;
  for (double x : a) mean += x / double(a.size());
  CHECK(std::abs(mean - 2) < 0.012);
  p.seed = 2;
  CHECK_FALSE(same_bits(diameters(p), a));
}

TEST_CASE("a bidisperse bed has round(f N) small disks of d_s and the rest of size_ratio d_s, shuffled") {
  Params p;
  p.size_distribution = SizeDistribution::bidisperse;
  p.small_fraction = 0.3;
  p.size_ratio = 1.4;
  const std::vector<double> a = diameters(p);
  const double d_s = small_diameter(p);
  const auto small = std::count(a.begin(), a.end(), d_s);
  CHECK(small == 30);
  CHECK(std::count(a.begin(), a.end(), 1.4 * d_s) == 70);
  // Shuffled: not the first 30 ids (a chance of 1 / C(100, 30) ~ 3e-26).
  CHECK(std::count(a.begin(), a.begin() + 30, d_s) < 30);
  CHECK(same_bits(a, diameters(p)));
}

TEST_CASE("the velocities of a start do not change when only its sizes or its start do") {
  Params mono;
  Params sized = mono;
  sized.size_distribution = SizeDistribution::uniform;
  sized.size_dispersity = 0.1;
  sized.lattice_spacing = 2.4;
  sized.initial_state = InitialState::random;
  const Derived d = derive(mono);
  const System a = initial_system(mono, d), b = initial_system(sized, derive(sized));
  CHECK((a.p.vx() == b.p.vx()).all());
  CHECK((a.p.vy() == b.p.vy()).all());
  CHECK_FALSE((a.p.radius == b.p.radius).all());
}

TEST_CASE("random starts settle with no overlap above 2% of the contact distance and none outside the vessel") {
  // The specification's check of a settled bed (docs/model.md: below 2% of d
  // and inside), for deposited beds of equal and of bidisperse disks; the
  // lattice start measures 1.45%.
  for (SizeDistribution sizes : {SizeDistribution::mono, SizeDistribution::bidisperse}) {
    CAPTURE(int(sizes));
    Params prm;
    prm.initial_state = InitialState::random;
    prm.size_distribution = sizes;
    const Derived d = derive(prm);
    System s = initial_system(prm, d);
    // Deposited: no two disks overlap before settling.
    CHECK(largest_relative_overlap(s) <= 1e-12);
    const Settling settled = settle(s, prm, d);
    CHECK(settled.converged);
    const double overlap = largest_relative_overlap(s);
    MESSAGE("largest overlap after settling: " << overlap);
    CHECK(overlap < 0.02);
    for (int i = 0; i < s.p.size(); ++i) {
      CHECK(s.p.x[i] > 0);
      CHECK(s.p.x[i] < prm.width);
      CHECK(s.p.y[i] > s.vessel.bottom_y(0));
    }
  }
}
