// The Gamma_c estimator (sim/onset.hpp) on synthetic sweeps with a known
// onset, on flat ones without, and the per-point aggregation by hand.

#include "sim/onset.hpp"

#include "support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <random>

using namespace grainflow::sim;
namespace test = grainflow::test;

namespace {

// A sweep over the paper's range, Gamma = 0.3, 0.4, ..., 3.0 (28 points):
// J = J0 + A max(0, Gamma - Gamma_c) plus Gaussian noise per seed.
struct Curve {
  double gamma_c = 1.1, A = 1.0, J0 = 0.05, noise = 0.05;
  int seeds = 5;
};

std::vector<SweepPoint> sweep(const Curve& c, std::uint64_t noise_seed) {
  std::mt19937_64 rng(noise_seed);
  std::normal_distribution<double> noise(0, c.noise);
  std::vector<SweepPoint> points;
  for (int k = 0; k < 28; ++k) {
    SweepPoint p{0.3 + 0.1 * k, {}};
    for (int s = 0; s < c.seeds; ++s) p.values.push_back(c.J0 + c.A * std::max(0.0, p.gamma - c.gamma_c) + noise(rng));
    points.push_back(p);
  }
  return points;
}

}  // namespace

TEST_CASE("aggregate gives the mean, the sample standard deviation and the count") {
  const PointStats s = aggregate(SweepPoint{1.2, {1, 2, 3, 4}});
  CHECK(s.gamma == 1.2);
  CHECK(s.count == 4);
  CHECK(s.mean == 2.5);
  // sum of squared deviations 2.25 + 0.25 + 0.25 + 2.25 = 5, divisor 4 - 1
  CHECK(s.std == test::relative(std::sqrt(5.0 / 3.0), 1e-14));  // four terms, one sqrt

  const auto all = aggregate(std::vector<SweepPoint>{{0.5, {7}}, {0.6, {}}});
  REQUIRE(all.size() == 2);
  CHECK(all[0].mean == 7);
  CHECK(all[0].std == 0);  // one value: no spread
  CHECK(all[0].count == 1);
  CHECK(all[1].count == 0);
  CHECK(all[1].mean == 0);
}

TEST_CASE("a noise-free hinge is fitted exactly, also between the grid candidates") {
  // 1.137 is neither a data point nor one of the 400 grid candidates; the
  // golden-section search reaches ~1e-13 of a grid step, and with an exact
  // hinge the fit is limited only by rounding.
  std::vector<double> gamma, J;
  for (int k = 0; k < 28; ++k) {
    gamma.push_back(0.3 + 0.1 * k);
    J.push_back(0.2 + 0.8 * std::max(0.0, gamma.back() - 1.137));
  }
  const HingeFit f = fit_hinge(gamma, J);
  CHECK(f.gamma_c == test::relative(1.137, 1e-9));
  CHECK(f.j0 == test::relative(0.2, 1e-9));
  CHECK(f.slope == test::relative(0.8, 1e-9));
  CHECK(f.rss < 1e-20);
}

TEST_CASE("a noisy onset at Gamma_c = 1.1 is recovered within its bootstrap spread") {
  // Noise 0.05 per seed, 5 seeds: the mean at each point scatters by 0.022.
  // Over 200 such sweeps the rms error of Gamma_c was 0.013 and the mean
  // bootstrap standard deviation 0.011, so 0.05 is about 4 rms errors.
  const OnsetEstimate e = estimate_onset(sweep(Curve{}, 7));
  REQUIRE(e.found);
  CHECK(e.reason.empty());
  CHECK(std::abs(e.fit.gamma_c - 1.1) < 0.05);
  CHECK(std::abs(e.fit.gamma_c - 1.1) < 4 * e.gamma_c_std);
  CHECK(e.fit.slope == test::relative(1.0, 0.05));  // sigma_A ~ 0.007: 5% is 7 of them
  CHECK(e.gamma_c_p16 < e.fit.gamma_c);
  CHECK(e.fit.gamma_c < e.gamma_c_p84);
  CHECK(e.resamples_with_rise == 200);
}

TEST_CASE("the 16-84 percentile band covers the true Gamma_c in about 68% of sweeps") {
  // A bootstrap over 5 seeds underestimates the spread by about
  // sqrt(4/5): over 200 sweeps the band covered 1.1 in 62% of them. With 60
  // sweeps the fraction scatters by sqrt(0.62 * 0.38 / 60) = 0.063, so
  // [0.40, 0.85] is wider than 3.5 of those either way.
  const int sweeps = 60;
  int covered = 0;
  for (int r = 0; r < sweeps; ++r) {
    const OnsetEstimate e = estimate_onset(sweep(Curve{}, 1000 + r), {.resamples = 100});
    REQUIRE(e.found);
    covered += e.gamma_c_p16 <= 1.1 && 1.1 <= e.gamma_c_p84;
  }
  const double fraction = double(covered) / sweeps;
  CHECK(fraction > 0.40);
  CHECK(fraction < 0.85);
}

TEST_CASE("a flat noisy curve has no onset") {
  // With z = 3, 0 of 400 flat sweeps with 5 seeds (and 2 of 400 with one
  // seed) gave a false onset; this one is a fixed draw of them.
  const OnsetEstimate e = estimate_onset(sweep(Curve{.A = 0}, 3));
  CHECK_FALSE(e.found);
  CHECK(e.reason.find("not significant") != std::string::npos);
}

TEST_CASE("a flat curve with one seed per point has no onset: the residuals bound A") {
  // One seed: every bootstrap resample is the data itself, so only the
  // least-squares standard error can tell the scatter from a rise.
  const OnsetEstimate e = estimate_onset(sweep(Curve{.A = 0, .seeds = 1}, 3));
  CHECK_FALSE(e.found);
  CHECK(e.slope_sigma > 0);
}

TEST_CASE("an exactly constant curve has no rise") {
  std::vector<SweepPoint> points;
  for (int k = 0; k < 10; ++k) points.push_back({0.3 + 0.1 * k, {0.1, 0.1, 0.1}});
  const OnsetEstimate e = estimate_onset(points);
  CHECK_FALSE(e.found);
  CHECK(e.reason == "no rise: the best hinge is flat");
  CHECK(e.fit.j0 == test::relative(0.1, 1e-12));  // the mean of equal values, to rounding
}

TEST_CASE("a falling curve has no onset: A is constrained to be >= 0") {
  const OnsetEstimate e = estimate_onset(sweep(Curve{.A = -1.0}, 5));
  CHECK_FALSE(e.found);
  CHECK(e.fit.slope == 0);
}

TEST_CASE("fewer than 3 Gamma values with data give no onset") {
  const OnsetEstimate e = estimate_onset({{1.0, {0.1, 0.2}}, {2.0, {1.0, 1.1}}, {3.0, {}}, {2.0, {1.2}}});
  CHECK_FALSE(e.found);
  CHECK(e.reason == "fewer than 3 Gamma values with data");
}

TEST_CASE("a noise-free onset with one seed per point is found, with no spread") {
  const OnsetEstimate e = estimate_onset(sweep(Curve{.noise = 0, .seeds = 1}, 1));
  REQUIRE(e.found);
  CHECK(e.fit.gamma_c == test::relative(1.1, 1e-9));  // exact data: the search's resolution
  CHECK(e.gamma_c_std < 1e-12);  // 200 equal values; only rounding in their standard deviation
}

TEST_CASE("the estimate is deterministic and its bootstrap seed changes only the spread") {
  const auto points = sweep(Curve{}, 11);
  const OnsetEstimate a = estimate_onset(points), b = estimate_onset(points);
  CHECK(a.fit.gamma_c == b.fit.gamma_c);
  CHECK(a.gamma_c_std == b.gamma_c_std);
  CHECK(a.gamma_c_p16 == b.gamma_c_p16);
  CHECK(a.gamma_c_p84 == b.gamma_c_p84);
  CHECK(a.slope_sigma == b.slope_sigma);

  const OnsetEstimate c = estimate_onset(points, {.seed = 5});
  CHECK(c.fit.gamma_c == a.fit.gamma_c);
  CHECK(c.gamma_c_std != a.gamma_c_std);
}

TEST_CASE("a curved rise biases Gamma_c as docs/pictures.md states") {
  // Noise-free J = 0.05 + max(0, Gamma - 1.1)^p: the hinge is the wrong model
  // for p != 1. The numbers are the ones in the documentation, to 0.5%.
  auto gamma_c_of = [](double power) {
    std::vector<SweepPoint> points;
    for (int k = 0; k < 28; ++k) {
      const double g = 0.3 + 0.1 * k;
      points.push_back({g, {0.05 + std::pow(std::max(0.0, g - 1.1), power)}});
    }
    const OnsetEstimate e = estimate_onset(points);
    REQUIRE(e.found);
    return e.fit.gamma_c;
  };
  // The documentation gives two decimals: 0.5% is about one unit of the last.
  CHECK(gamma_c_of(0.5) == test::relative(0.72, 0.005));
  CHECK(gamma_c_of(1.0) == test::relative(1.10, 1e-9));
  CHECK(gamma_c_of(2.0) == test::relative(1.68, 0.005));
}
