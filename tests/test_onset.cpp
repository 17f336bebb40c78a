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
  CHECK(e.gamma_c_std < 1e-12);                       // 200 equal values; only rounding in their standard deviation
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

TEST_CASE("a seed mean's standard error is the larger of the between-seed and the within-run estimate") {
  // Seeds 1, 2, 3: s = 1, between = 1/sqrt(3) = 0.577.
  const SeedMean scattered = seed_mean({1, 2, 3}, {0.1, 0.1, 0.1});
  CHECK(scattered.mean == doctest::Approx(2));
  CHECK(scattered.between == doctest::Approx(1 / std::sqrt(3.0)));
  CHECK(scattered.within == doctest::Approx(std::sqrt(0.03) / 3));
  CHECK(scattered.stderr_of_mean == doctest::Approx(scattered.between));
  // Seeds that agree by chance: the runs' own errors are the floor.
  const SeedMean agreeing = seed_mean({2, 2, 2}, {0.3, 0.4, 1.2});
  CHECK(agreeing.between == 0);
  CHECK(agreeing.stderr_of_mean == doctest::Approx(1.3 / 3));
  // One seed: its own error.
  CHECK(seed_mean({5}, {0.2}).stderr_of_mean == doctest::Approx(0.2));
}

TEST_CASE("the hinge with unit weights is the unweighted hinge, to the bit") {
  const std::vector<double> gamma{1.0, 1.1, 1.2, 1.3, 1.4, 1.5}, J{0.01, 0.02, 0.015, 0.2, 0.41, 0.58};
  const HingeFit a = fit_hinge(gamma, J), b = fit_hinge(gamma, J, 400, std::vector<double>(6, 1.0));
  CHECK(a.gamma_c == b.gamma_c);
  CHECK(a.slope == b.slope);
  CHECK(a.rss == b.rss);
}

namespace {

// The squared flow of a supercritical onset, J^2 = 2 max(0, Gamma - 1.25),
// as runs of M periods would report it at Gamma = 1.0, 1.1, ..., 1.6 with 3
// seeds: J2_corrected scatters about the truth by sigma = 0.08 sqrt(400 / M)
// per seed (the error it states), and the raw J has the noise sum
// 0.6 * 400 / M added to its square.
struct Lengths {
  std::vector<CorrectedPoint> corrected;
  std::vector<SweepPoint> raw;
};

Lengths onset_at_length(int M, std::uint64_t noise_seed) {
  std::mt19937_64 rng(noise_seed);
  const double sigma = 0.08 * std::sqrt(400.0 / M), noise_sum = 0.6 * 400.0 / M;
  std::normal_distribution<double> noise(0, sigma);
  Lengths out;
  for (int k = 0; k <= 6; ++k) {
    const double gamma = 1.0 + 0.1 * k, truth = 2 * std::max(0.0, gamma - 1.25);
    CorrectedPoint c{gamma, {}, {}};
    SweepPoint r{gamma, {}};
    for (int s = 0; s < 3; ++s) {
      const double J2c = truth + noise(rng);
      c.J2.push_back(J2c);
      c.J2_stderr.push_back(sigma);
      r.values.push_back(std::sqrt(std::max(0.0, J2c + noise_sum)));
    }
    out.corrected.push_back(c);
    out.raw.push_back(r);
  }
  return out;
}

}  // namespace

TEST_CASE(
    "hinge_J2_corrected finds the same Gamma_c at 400 and 3200 periods; the raw J's floor falls with the length") {
  const Lengths short_runs = onset_at_length(400, 1), long_runs = onset_at_length(3200, 2);
  const CorrectedOnsetEstimate s = estimate_onset_corrected(short_runs.corrected),
                               l = estimate_onset_corrected(long_runs.corrected);
  REQUIRE(s.found);
  REQUIRE(l.found);
  // Both within 3 bootstrap standard deviations of the truth, and of each other.
  CHECK(std::abs(s.fit.gamma_c - 1.25) < 3 * s.gamma_c_std);
  CHECK(std::abs(l.fit.gamma_c - 1.25) < 3 * l.gamma_c_std);
  CHECK(std::abs(s.fit.gamma_c - l.fit.gamma_c) < 3 * std::hypot(s.gamma_c_std, l.gamma_c_std));
  // Eight times the periods: the band narrows by about sqrt(8).
  CHECK(l.gamma_c_p84 - l.gamma_c_p16 < 0.6 * (s.gamma_c_p84 - s.gamma_c_p16));
  // The raw J has the floor sqrt(noise sum) below the onset: sqrt(0.6) =
  // 0.77 at 400 periods, sqrt(0.075) = 0.27 at 3200; the hinge on J fits it
  // as J0, a property of the run length, not of the flow.
  const OnsetEstimate hs = estimate_onset(short_runs.raw), hl = estimate_onset(long_runs.raw);
  CHECK(hs.fit.j0 == doctest::Approx(std::sqrt(0.6)).epsilon(0.1));
  CHECK(hl.fit.j0 == doctest::Approx(std::sqrt(0.075)).epsilon(0.15));
}

TEST_CASE("the first significant Gamma is the lowest from which every point is above 2 standard errors") {
  std::vector<CorrectedPoint> points;
  const double means[] = {0.0, 0.05, -0.02, 0.3, 0.5, 0.9};
  for (int k = 0; k < 6; ++k) points.push_back({1.0 + 0.1 * k, {means[k]}, {0.1}});
  const CorrectedOnsetEstimate e = estimate_onset_corrected(points);
  REQUIRE(e.has_first_significant);
  CHECK(e.first_significant == doctest::Approx(1.3));
  points.back().J2 = {0.1};  // the top point falls within 2 errors of 0
  CHECK_FALSE(estimate_onset_corrected(points).has_first_significant);
}

TEST_CASE("hinge_J2_corrected of pure noise finds no onset") {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<CorrectedPoint> points;
  for (int k = 0; k <= 6; ++k) {
    CorrectedPoint p{1.0 + 0.1 * k, {}, {}};
    for (int s = 0; s < 3; ++s) p.J2.push_back(noise(rng)), p.J2_stderr.push_back(0.05);
    points.push_back(p);
  }
  CHECK_FALSE(estimate_onset_corrected(points).found);
}

namespace {

// J2 = 3 h + 3 h^2, h = max(0, Gamma - 1.43): a hinge with curvature above
// the onset, like the simulation's J2_corrected at the paper's parameters
// (0.56 at Gamma = 1.6, 1.5 at 1.8, 2.8 at 2.0; docs/statistics.md). Each
// seed scatters about it by sigma = 0.002 + 0.08 sqrt(J2) (0.04 at 1.5, 0.06
// at 1.6: the 2-seed runs of 200 + 400 periods), which it states as its error.
std::vector<CorrectedPoint> curved_onset(const std::vector<double>& gammas, int seeds, std::uint64_t noise_seed) {
  std::mt19937_64 rng(noise_seed);
  std::normal_distribution<double> unit(0, 1);
  std::vector<CorrectedPoint> out;
  for (double g : gammas) {
    const double h = std::max(0.0, g - 1.43), truth = 3 * h + 3 * h * h, sigma = 0.002 + 0.08 * std::sqrt(truth);
    CorrectedPoint p{g, {}, {}};
    for (int s = 0; s < seeds; ++s) p.J2.push_back(truth + sigma * unit(rng)), p.J2_stderr.push_back(sigma);
    out.push_back(p);
  }
  return out;
}

std::vector<double> grid(double from, double to, double step) {
  std::vector<double> g;
  for (int k = 0; from + k * step <= to + 1e-9; ++k) g.push_back(std::round((from + k * step) * 1e9) / 1e9);
  return g;
}

double half_band(const OnsetEstimate& e) { return (e.gamma_c_p84 - e.gamma_c_p16) / 2; }

// Over 60 noise draws of the curved onset on three placements (grids of 0.1
// and 0.05 over 1.0-2.0, and an adaptive study's points clustered at the
// kink), how often the truth lies within 2 half-bands of the estimate, and
// how often each placement's estimate lies within 2 combined half-bands of
// the next one's.
struct PlacementAgreement {
  int truth_within[3] = {0, 0, 0}, agree_with_next[3] = {0, 0, 0};
};

template <class Estimator>
PlacementAgreement placement_agreement(Estimator estimate) {
  const std::vector<double> placements[3] = {
      grid(1.0, 2.0, 0.1), grid(1.0, 2.0, 0.05), {1.0, 1.2, 1.4, 1.41, 1.435, 1.45, 1.48, 1.51, 1.6, 1.8, 2.0}};
  PlacementAgreement out;
  for (std::uint64_t draw = 1; draw <= 60; ++draw) {
    CorrectedOnsetEstimate e[3];
    for (int p = 0; p < 3; ++p) {
      e[p] = estimate(curved_onset(placements[p], 2, draw * 10 + std::uint64_t(p)));
      REQUIRE(e[p].found);
      out.truth_within[p] += std::abs(e[p].fit.gamma_c - 1.43) < 2 * half_band(e[p]);
    }
    for (int p = 0; p < 3; ++p) {
      const int q = (p + 1) % 3;
      out.agree_with_next[p] +=
          std::abs(e[p].fit.gamma_c - e[q].fit.gamma_c) < 2 * std::hypot(half_band(e[p]), half_band(e[q]));
    }
  }
  return out;
}

}  // namespace

TEST_CASE("hinge_J2_window on a curved rise: the estimate does not move with the placement beyond its band") {
  // Measured: the truth within 2 half-bands in 55, 56, 59 of 60 draws and
  // the placements agreeing in 59, 59, 54 (a 2-sigma band holds ~95%, 57 of
  // 60); 50 leaves room for the bootstrap's own noise.
  const PlacementAgreement w =
      placement_agreement([](const std::vector<CorrectedPoint>& p) { return estimate_onset_windowed(p); });
  for (int p = 0; p < 3; ++p) {
    CHECK(w.truth_within[p] >= 50);
    CHECK(w.agree_with_next[p] >= 50);
  }
}

TEST_CASE("hinge_J2_corrected on a curved rise moves with the placement beyond its band") {
  // What hinge_J2_window is for: fitted to every point, the far-above
  // curvature puts the kink late by 0.031 on the 0.1 grid (the truth within
  // 2 half-bands in 15 of 60 draws, 1 before the misfit test, whose bracket
  // takes over in the draws where the curvature shows in chi^2), by 0.010
  // on the clustered points, and the clustered and 0.1-grid estimates agree
  // in 35 of 60 (19 before); a 2-sigma band would hold ~57.
  const PlacementAgreement h =
      placement_agreement([](const std::vector<CorrectedPoint>& p) { return estimate_onset_corrected(p); });
  CHECK(h.truth_within[0] < 30);
  CHECK(h.agree_with_next[2] < 45);
}

TEST_CASE("hinge_J2_window fits up to the smallest cut-offs with a significant rise seen at 2 Gammas above the kink") {
  // A straight hinge, J2 = 3 (Gamma - 1.43)+, on the 0.1 grid: up to 1.5
  // only one point is above the kink, which a line through it cannot place
  // (every kink in [1.4, 1.5) fits); 1.6, 1.7 and 1.8 are the cut-offs, and
  // each finds 1.43.
  std::vector<CorrectedPoint> points;
  for (double g : grid(1.0, 2.0, 0.1)) points.push_back({g, {3 * std::max(0.0, g - 1.43)}, {0.001}});
  const CorrectedOnsetEstimate e = estimate_onset_windowed(points);
  REQUIRE(e.found);
  REQUIRE(e.cutoffs.size() == 3);
  CHECK(e.cutoffs[0] == doctest::Approx(1.6));
  CHECK(e.cutoffs[2] == doctest::Approx(1.8));
  for (double gc : e.cutoff_gamma_c) CHECK(gc == doctest::Approx(1.43).epsilon(1e-6));
  CHECK(e.fit.gamma_c == doctest::Approx(1.43).epsilon(1e-6));
  // The noise (0.001 on a slope of 3) moves the kink by ~3e-4.
  CHECK(e.gamma_c_p84 - e.gamma_c_p16 < 0.002);
}

TEST_CASE("hinge_J2_window with no cut-off short of the top fits every point, as hinge_J2_corrected") {
  // Only the top point is above the onset: no cut-off has 2 above its kink.
  std::vector<CorrectedPoint> points;
  for (double g : {1.0, 1.1, 1.2, 1.3, 1.4}) points.push_back({g, {g > 1.35 ? 0.5 : 0.0, 0.01}, {0.01, 0.01}});
  const CorrectedOnsetEstimate w = estimate_onset_windowed(points), h = estimate_onset_corrected(points);
  REQUIRE(w.cutoffs == std::vector<double>{1.4});
  CHECK(w.fit.gamma_c == h.fit.gamma_c);
  CHECK(w.found == h.found);
}

TEST_CASE("a jump between two measured Gammas fails the misfit test; the band is the bracket between them") {
  // J2 = 0 up to 1.31 (errors 0.001), then 0.5 + 0.5 (Gamma - 1.40)
  // (errors 0.01): a line through the points above meets zero at 0.40, so
  // the least-squares kink is a compromise at ~1.309, kept there by every
  // resample: the bootstrap band is ~0.001 wide, and chi^2 is ~1e3 on 5 or
  // fewer degrees of freedom.
  std::vector<CorrectedPoint> points;
  for (double g : {1.0, 1.1, 1.2, 1.31}) points.push_back({g, {0.0, 0.0}, {0.001, 0.001}});
  for (double g : {1.40, 1.50, 1.60, 1.70}) points.push_back({g, {0.5 + 0.5 * (g - 1.40)}, {0.01}});
  for (const CorrectedOnsetEstimate& e : {estimate_onset_windowed(points), estimate_onset_corrected(points)}) {
    REQUIRE(e.found);
    CHECK(e.misfit);
    CHECK(e.chi2 > e.dof + 3 * std::sqrt(2.0 * e.dof));
    CHECK(e.bracket_from == 1.31);
    CHECK(e.bracket_to == 1.40);
    CHECK(e.gamma_c_p16 == 1.31);
    CHECK(e.gamma_c_p84 == 1.40);
    CHECK(e.fit.gamma_c == doctest::Approx(1.355));
  }
}

TEST_CASE("a straight hinge with noise at its errors passes the misfit test and keeps its bootstrap band") {
  // J2 = 3 (Gamma - 1.43)+ plus noise of its stated error 0.02 (2 seeds) on
  // the 0.05 grid: chi^2 ~ dof, so 10 noise draws give at most one misfit
  // (the test's false-alarm rate is 1-2%).
  int misfits = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0, 0.02);
    std::vector<CorrectedPoint> points;
    for (double g : grid(1.0, 2.0, 0.05)) {
      CorrectedPoint p{g, {}, {}};
      for (int s = 0; s < 2; ++s) p.J2.push_back(3 * std::max(0.0, g - 1.43) + noise(rng)), p.J2_stderr.push_back(0.02);
      points.push_back(p);
    }
    const CorrectedOnsetEstimate e = estimate_onset_windowed(points);
    REQUIRE(e.found);
    misfits += e.misfit;
  }
  CHECK(misfits <= 1);
}

TEST_CASE("hinge_J2_window of pure noise finds no onset") {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0, 0.05);
  std::vector<CorrectedPoint> points;
  for (int k = 0; k <= 10; ++k) {
    CorrectedPoint p{1.0 + 0.1 * k, {}, {}};
    for (int s = 0; s < 3; ++s) p.J2.push_back(noise(rng)), p.J2_stderr.push_back(0.05);
    points.push_back(p);
  }
  CHECK_FALSE(estimate_onset_windowed(points).found);
}

TEST_CASE("hinge_J2_window finds the same Gamma_c at 400 and 3200 periods") {
  const Lengths short_runs = onset_at_length(400, 1), long_runs = onset_at_length(3200, 2);
  const CorrectedOnsetEstimate s = estimate_onset_windowed(short_runs.corrected),
                               l = estimate_onset_windowed(long_runs.corrected);
  REQUIRE(s.found);
  REQUIRE(l.found);
  CHECK(std::abs(s.fit.gamma_c - 1.25) < 3 * s.gamma_c_std);
  CHECK(std::abs(l.fit.gamma_c - 1.25) < 3 * l.gamma_c_std);
  CHECK(std::abs(s.fit.gamma_c - l.fit.gamma_c) < 3 * std::hypot(s.gamma_c_std, l.gamma_c_std));
}
