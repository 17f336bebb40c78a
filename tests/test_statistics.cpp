// Error bars and the noise-corrected flow (sim/statistics.hpp) on synthetic
// series whose answers are known.

#include "sim/flow.hpp"
#include "sim/statistics.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <random>

using namespace grainflow::sim;

namespace {

// x_t = phi x_{t-1} + eps_t, eps ~ N(0, 1), started in its stationary law.
std::vector<double> ar1(double phi, int n, std::mt19937_64& rng) {
  std::normal_distribution<double> eps(0, 1);
  std::vector<double> x(static_cast<std::size_t>(n));
  double v = eps(rng) / std::sqrt(1 - phi * phi);
  for (double& xi : x) xi = v = phi * v + eps(rng);
  return x;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

double sd_of(const std::vector<double>& v) {
  const double m = mean_of(v);
  double ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / double(v.size() - 1));
}

// Particles random-walking on a columns x rows grid of cells: each period
// each one stays (probability 1/2) or tries a step to one of its four
// neighbours, and stays where the step would leave the grid. The walk is
// symmetric and the start uniform, so the true mean flow is zero in every
// cell; what J measures is noise.
FlowAccumulator random_crossings(int columns, int rows, int particles, int periods, std::mt19937_64& rng) {
  CellSample cells(static_cast<std::size_t>(particles));
  for (Cell& c : cells) c = {int(rng() % unsigned(columns)), int(rng() % unsigned(rows))};
  FlowAccumulator acc(columns);
  for (int n = 0; n < periods; ++n) {
    CellSample next = cells;
    for (Cell& c : next) {
      const unsigned r = unsigned(rng() % 8);
      const int dX = r == 0 ? 1 : r == 1 ? -1 : 0, dY = r == 2 ? 1 : r == 3 ? -1 : 0;
      if (c.X + dX >= 0 && c.X + dX < columns && c.Y + dY >= 0 && c.Y + dY < rows) c = {c.X + dX, c.Y + dY};
    }
    acc.add_interval(cells, next);
    cells = std::move(next);
  }
  return acc;
}

}  // namespace

TEST_CASE("blocking gives the standard error of the mean of an AR(1) series") {
  // phi = 0.9: integrated correlation time (1 + phi) / (2 (1 - phi)) = 9.5
  // samples, so the naive error 1/sqrt(n) sigma_x is 4.4x too small. The
  // exact standard error of the mean is sigma_eps / ((1 - phi) sqrt(n)) up
  // to O(1/n): 0.0781 at n = 2^14.
  const double phi = 0.9;
  const int n = 1 << 14, runs = 100;
  const double exact = 1 / ((1 - phi) * std::sqrt(double(n)));
  std::mt19937_64 rng(11);
  std::vector<double> sigmas;
  int covered = 0, within_2 = 0;
  for (int r = 0; r < runs; ++r) {
    const Blocking b = blocking(ar1(phi, n, rng));
    REQUIRE(b.valid);
    CHECK(b.plateau);
    // Each estimate within 4 of its own error bars (sigma / sqrt(2 (n_l - 1)),
    // ~9% at 64 blocks), and 95% of them within 2 (at least 90 of 100).
    CHECK(std::abs(b.sigma - exact) < 4 * b.sigma_error);
    within_2 += std::abs(b.sigma - exact) < 2 * b.sigma_error;
    sigmas.push_back(b.sigma);
    covered += std::abs(b.mean) < b.sigma;
  }
  CHECK(within_2 >= 90);
  // The average of 100 estimates: ~1% statistical spread, and the plateau's
  // blocks of 256 values underestimate by ~2% (finite-block bias 2 phi /
  // (B (1 - phi)^2) of 2 tau_int).
  CHECK(mean_of(sigmas) == doctest::Approx(exact).epsilon(0.05));
  // One-sigma bars hold the true mean 0 in 68% of runs (binomial sd 4.7 of 100).
  CHECK(covered >= 54);
  CHECK(covered <= 82);
}

TEST_CASE("blocking of an uncorrelated series gives sigma / sqrt(n)") {
  std::mt19937_64 rng(5);
  const Blocking b = blocking(ar1(0.0, 4096, rng));
  REQUIRE(b.valid);
  CHECK(b.sigma == doctest::Approx(1 / 64.0).epsilon(3 * b.sigma_error * 64));
}

TEST_CASE("a series shorter than min_blocks has no error bar") {
  const Blocking b = blocking({1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15});
  CHECK_FALSE(b.valid);
  CHECK(b.sigma == 0);
}

TEST_CASE("too few blocks for a plateau: the largest error among the levels, flagged") {
  // 32 values with a correlation time of ~100: sigma_l still rises at the
  // last level with min_blocks = 16 blocks, and the rule's B^3 > 2 n (ratio)^2 fails.
  std::mt19937_64 rng(3);
  const std::vector<double> x = ar1(0.99, 32, rng);
  const Blocking b = blocking(x);
  REQUIRE(b.valid);
  CHECK_FALSE(b.plateau);
  CHECK(b.blocks >= min_blocks);
}

TEST_CASE("the flow accumulator keeps between 32 and 64 blocks whose sums add up to the whole") {
  std::mt19937_64 rng(7);
  for (int periods : {10, 64, 65, 400, 1000}) {
    CAPTURE(periods);
    const FlowAccumulator acc = random_crossings(4, 3, 20, periods, rng);
    const int complete = int(acc.blocks().size());
    CHECK(complete * acc.block_periods() <= periods);
    CHECK(periods - complete * acc.block_periods() < acc.block_periods());
    if (periods >= 32) {
      CHECK(complete >= max_flow_blocks / 2);
      CHECK(complete < max_flow_blocks);
    }
    FlowField total = acc.open_block();
    for (const FlowField& b : acc.blocks()) {
      total.rows = std::max(total.rows, b.rows);
      total.jx.resize(std::size_t(total.rows * total.columns));
      total.jy.resize(total.jx.size());
      for (std::size_t k = 0; k < b.jx.size(); ++k) total.jx[k] += b.jx[k], total.jy[k] += b.jy[k];
    }
    total.jx.resize(acc.sum().jx.size());
    total.jy.resize(acc.sum().jy.size());
    CHECK(total.jx == acc.sum().jx);
    CHECK(total.jy == acc.sum().jy);
  }
}

TEST_CASE("the corrected J of pure noise averages to zero over many runs; the raw J does not") {
  // 6 x 6 cells, 50 walkers, 400 periods; 300 runs. Raw J^2 is the noise
  // sum itself (~0.05 here), so its mean is many standard errors above 0.
  // J2_corrected subtracts the estimated sum; it must average to 0 within 3
  // standard errors of the mean over runs or within 5% of the raw J^2 (the
  // estimator's own bias: the lag-1 term misses correlations beyond one
  // block, -2% to +5% of the noise on such walks at 200-1000 periods).
  std::mt19937_64 rng(2026);
  std::vector<double> J2, J2c, z;
  for (int r = 0; r < 300; ++r) {
    const FlowAccumulator acc = random_crossings(6, 6, 50, 400, rng);
    const FlowField f = acc.field();
    const FlowStatistics s = flow_statistics(f, acc.blocks(), acc.block_periods(), 0);
    REQUIRE(s.valid);
    J2.push_back(total_flow(f) * total_flow(f));
    J2c.push_back(s.J2_corrected);
    z.push_back(s.J2_corrected / s.J2_corrected_stderr);
  }
  const double se_raw = sd_of(J2) / std::sqrt(300.0), se_c = sd_of(J2c) / std::sqrt(300.0);
  CHECK(mean_of(J2) > 20 * se_raw);
  CHECK(std::abs(mean_of(J2c)) < std::max(3 * se_c, 0.05 * mean_of(J2)));
  MESSAGE("pure noise: mean J^2 ", mean_of(J2), ", mean J2_corrected ", mean_of(J2c), " +- ", se_c);
  // The error bar is honest or conservative: |J2_corrected| within 2 of its
  // stated standard errors in at least 90% of pure-noise runs.
  int within = 0;
  for (double x : z) within += std::abs(x) < 2;
  CHECK(within >= 270);
}

TEST_CASE("a steady flow plus noise: the corrected J recovers the flow, the raw J overshoots") {
  // 50 cells with a known field of |J| = 0.5 in total, plus N(0, 1) per
  // period and component; 512 periods in 64 blocks of 8. The noise adds
  // 100/512 = 0.195 to E[J^2]: raw J ~ 0.67 against the true 0.5.
  const int K = 50, blocks = 64, L = 8;
  std::vector<double> ux(K), uy(K);
  for (int k = 0; k < K; ++k) ux[std::size_t(k)] = std::cos(0.3 * k), uy[std::size_t(k)] = std::sin(0.3 * k);
  double norm = 0;
  for (int k = 0; k < K; ++k) norm += ux[std::size_t(k)] * ux[std::size_t(k)] + uy[std::size_t(k)] * uy[std::size_t(k)];
  for (int k = 0; k < K; ++k) ux[std::size_t(k)] *= 0.5 / std::sqrt(norm), uy[std::size_t(k)] *= 0.5 / std::sqrt(norm);

  std::mt19937_64 rng(99);
  std::normal_distribution<double> noise(0, std::sqrt(double(L)));  // a block sum of L periods
  std::vector<double> Jc, Jc_err, J;
  int within_2 = 0;
  for (int r = 0; r < 100; ++r) {
    std::vector<FlowField> sums(blocks, FlowField{K, 1, std::vector<double>(K), std::vector<double>(K)});
    FlowField mean{K, 1, std::vector<double>(K, 0.0), std::vector<double>(K, 0.0)};
    for (FlowField& b : sums)
      for (std::size_t k = 0; k < std::size_t(K); ++k) {
        b.jx[k] = L * ux[k] + noise(rng);
        b.jy[k] = L * uy[k] + noise(rng);
        mean.jx[k] += b.jx[k] / (blocks * L);
        mean.jy[k] += b.jy[k] / (blocks * L);
      }
    const FlowStatistics s = flow_statistics(mean, sums, L, 0);
    REQUIRE(s.valid);
    // The stated error comes from 32-64 blocks here (+-9-13%): 2 of them
    // hold the truth in ~94% of runs, 5 in all.
    CHECK(std::abs(s.J_corrected - 0.5) < 5 * s.J_corrected_stderr);
    within_2 += std::abs(s.J_corrected - 0.5) < 2 * s.J_corrected_stderr;
    Jc.push_back(s.J_corrected);
    Jc_err.push_back(s.J_corrected_stderr);
    J.push_back(total_flow(mean));
    // The per-cell errors: 1/sqrt(512) = 0.044 each, to the ~10% of 64 blocks.
    CHECK(s.jx_stderr[7] == doctest::Approx(1 / std::sqrt(512.0)).epsilon(0.35));
  }
  MESSAGE("steady: sd of J_corrected ", sd_of(Jc), ", mean stated ", mean_of(Jc_err), ", within 2: ", within_2);
  CHECK(within_2 >= 85);
  CHECK(mean_of(J) > 0.63);
  CHECK(mean_of(Jc) == doctest::Approx(0.5).epsilon(0.03));
  // The stated error agrees with the spread over runs (to ~15%, the spread's own uncertainty being 7%).
  CHECK(mean_of(Jc_err) == doctest::Approx(sd_of(Jc)).epsilon(0.25));
}

TEST_CASE("R's error and the corrected row flow of a flow confined to the top rows") {
  // Flow only in rows 2 and 3 (Ybar = 1), rows 0-1 noise only. The noise
  // adds 10 * 0.25 / 256 = 0.0098 to J(1)^2 (raw J(1) ~ 0.1); corrected, what
  // is left is its fluctuation, sd sqrt(2 * 10) * 0.25 / 256 = 0.0044 in
  // J(1)^2, so J(1)_corrected < 3 sqrt(0.0044) = 0.2 and below the raw J(1).
  // R of rows 2-3 alone is 0.5; a weight of 0.1 on row 1 makes it 0.54.
  const int columns = 5, rows = 4, blocks = 64, L = 4;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> noise(0, std::sqrt(double(L)) * 0.5);
  std::vector<FlowField> sums;
  FlowField mean{columns, rows, std::vector<double>(columns * rows, 0.0), std::vector<double>(columns * rows, 0.0)};
  for (int b = 0; b < blocks; ++b) {
    FlowField s{columns, rows, std::vector<double>(columns * rows), std::vector<double>(columns * rows)};
    for (int k = 0; k < columns * rows; ++k) {
      const double u = k >= 2 * columns ? 1.0 : 0.0;
      s.jx[std::size_t(k)] = L * u + noise(rng);
      s.jy[std::size_t(k)] = noise(rng);
      mean.jx[std::size_t(k)] += s.jx[std::size_t(k)] / (blocks * L);
      mean.jy[std::size_t(k)] += s.jy[std::size_t(k)] / (blocks * L);
    }
    sums.push_back(std::move(s));
  }
  const FlowStatistics s = flow_statistics(mean, sums, L, 1);
  REQUIRE(s.valid);
  const std::vector<double> raw = row_flow(mean);
  CHECK(raw[1] > 0.07);
  CHECK(s.row_flow_corrected[1] < raw[1]);
  CHECK(s.row_flow_corrected[1] < 0.2);
  CHECK(s.row_flow_corrected[2] == doctest::Approx(std::sqrt(5.0)).epsilon(0.02));
  CHECK(s.R_corrected >= 0.5);
  CHECK(s.R_corrected < convection_radius(raw, 1));
  CHECK(s.R_stderr > 0);
  CHECK(s.R_stderr < 0.05);
}
