#include "sim/statistics.hpp"

#include <algorithm>
#include <cmath>

namespace grainflow::sim {

namespace {

// The sample variance (divisor n - 1) of v divided by n: the variance of
// the mean of n independent values; with lag1, the neighbours' covariance
// added twice, (gamma_0 + 2 gamma_1) / n. 0 for fewer than 2 values.
double variance_of_mean(const std::vector<double>& v, bool lag1 = false) {
  const std::size_t n = v.size();
  if (n < 2) return 0;
  double mean = 0;
  for (double x : v) mean += x;
  mean /= double(n);
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  if (lag1)
    for (std::size_t i = 0; i + 1 < n; ++i) ss += 2 * (v[i] - mean) * (v[i + 1] - mean);
  return ss / double(n - 1) / double(n);
}

// Pairwise block averages; an odd last value is dropped, as in FP.
std::vector<double> halve(const std::vector<double>& v) {
  std::vector<double> out(v.size() / 2);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = 0.5 * (v[2 * i] + v[2 * i + 1]);
  return out;
}

// The block means as one series per cell and component: index k for jx of
// cell k, K + k for jy.
std::vector<std::vector<double>> block_means(const std::vector<FlowField>& block_sums, int block_periods,
                                             std::size_t K) {
  std::vector<std::vector<double>> series(2 * K, std::vector<double>(block_sums.size(), 0.0));
  for (std::size_t b = 0; b < block_sums.size(); ++b) {
    const FlowField& f = block_sums[b];
    for (std::size_t k = 0; k < f.jx.size() && k < K; ++k) {
      series[k][b] = f.jx[k] / block_periods;
      series[K + k][b] = f.jy[k] / block_periods;
    }
  }
  return series;
}

// theta + grad . (f_b - f) for every block b, with grad indexed as the series.
std::vector<double> linearised(double theta, const std::vector<double>& grad, const std::vector<double>& f,
                               const std::vector<std::vector<double>>& series, std::size_t blocks) {
  std::vector<double> q(blocks, theta);
  for (std::size_t c = 0; c < series.size(); ++c) {
    if (grad[c] == 0) continue;
    for (std::size_t b = 0; b < blocks; ++b) q[b] += grad[c] * (series[c][b] - f[c]);
  }
  return q;
}

}  // namespace

LevelChoice choose_level(const std::vector<double>& var_of_mean, const std::vector<int>& blocks) {
  LevelChoice c;
  if (blocks.empty() || blocks[0] < min_blocks) return c;
  c.valid = true;
  const double n = blocks[0], v0 = var_of_mean[0];
  int largest = 0;
  for (std::size_t l = 0; l < var_of_mean.size() && blocks[l] >= min_blocks; ++l) {
    if (var_of_mean[l] > var_of_mean[std::size_t(largest)]) largest = int(l);
    const double B = std::ldexp(1.0, int(l));
    const double ratio = v0 > 0 ? var_of_mean[l] / v0 : 0;
    if (B * B * B > 2 * n * ratio * ratio) {
      c.level = int(l);
      c.plateau = true;
      return c;
    }
  }
  c.level = largest;
  return c;
}

Blocking blocking(const std::vector<double>& series) {
  Blocking out;
  if (series.empty()) return out;
  for (double x : series) out.mean += x;
  out.mean /= double(series.size());
  std::vector<double> var;
  std::vector<int> blocks;
  for (std::vector<double> level = series; level.size() >= 2; level = halve(level)) {
    var.push_back(variance_of_mean(level));
    blocks.push_back(int(level.size()));
  }
  const LevelChoice c = choose_level(var, blocks);
  out.valid = c.valid;
  if (!c.valid) return out;
  out.plateau = c.plateau;
  out.level = c.level;
  out.blocks = blocks[std::size_t(c.level)];
  out.sigma = std::sqrt(var[std::size_t(c.level)]);
  out.sigma_error = out.sigma / std::sqrt(2.0 * (out.blocks - 1));
  return out;
}

FlowStatistics flow_statistics(const FlowField& mean, const std::vector<FlowField>& block_sums, int block_periods,
                               int Ybar) {
  FlowStatistics s;
  s.block_periods = block_periods;
  s.blocks = int(block_sums.size());
  const std::size_t K = mean.jx.size(), nb = block_sums.size();
  s.jx_stderr.assign(K, 0.0);
  s.jy_stderr.assign(K, 0.0);
  const std::vector<double> J_Y = row_flow(mean);
  const double J = total_flow(mean), R = convection_radius(J_Y, Ybar);
  s.J2_corrected = J * J;
  s.J_corrected = J;
  s.row_flow_corrected = J_Y;
  s.R_corrected = R;
  if (nb < std::size_t(min_blocks) || block_periods < 1) return s;
  s.valid = true;

  std::vector<std::vector<double>> series = block_means(block_sums, block_periods, K);
  std::vector<double> f(2 * K);
  std::copy(mean.jx.begin(), mean.jx.end(), f.begin());
  std::copy(mean.jy.begin(), mean.jy.end(), f.begin() + std::ptrdiff_t(K));

  // dJ/df = f / J.
  std::vector<double> grad(2 * K, 0.0);
  if (J > 0)
    for (std::size_t c = 0; c < 2 * K; ++c) grad[c] = f[c] / J;
  const Blocking bJ = blocking(linearised(J, grad, f, series, nb));
  s.J_stderr = bJ.sigma;
  s.J_plateau = bJ.plateau;

  // R^2 = sum_Y w_Y (Y - mu)^2 / W over Y >= Ybar, w_Y = J(Y):
  // dR/dw_Y = ((Y - mu)^2 - R^2) / (2 R W), and dJ(Y)/df = f / J(Y).
  std::fill(grad.begin(), grad.end(), 0.0);
  if (R > 0) {
    double W = 0, WY = 0;
    for (int Y = std::max(Ybar, 0); Y < mean.rows; ++Y) W += J_Y[std::size_t(Y)], WY += J_Y[std::size_t(Y)] * Y;
    const double mu = WY / W;
    for (int Y = std::max(Ybar, 0); Y < mean.rows; ++Y) {
      const double w = J_Y[std::size_t(Y)];
      if (w <= 0) continue;
      const double dR_dw = ((Y - mu) * (Y - mu) - R * R) / (2 * R * W);
      for (int X = 0; X < mean.columns; ++X) {
        const std::size_t k = std::size_t(Y * mean.columns + X);
        grad[k] = dR_dw * f[k] / w;
        grad[K + k] = dR_dw * f[K + k] / w;
      }
    }
  }
  const Blocking bR = blocking(linearised(R, grad, f, series, nb));
  s.R_stderr = bR.sigma;
  s.R_plateau = bR.plateau;

  // The per-cell variances of the mean, at the deepest level with at least
  // noise_blocks blocks, with the lag-1 term: a particle that crosses a
  // boundary at the end of one block and back at the start of the next adds
  // opposite amounts to both, a covariance that does not fade as blocks grow
  // (docs/statistics.md measures the bias without it: +40% at 25-period blocks).
  std::size_t n_l = nb;
  for (; n_l / 2 >= std::size_t(noise_blocks); n_l /= 2)
    for (auto& x : series) x = halve(x);
  s.noise_blocks = int(n_l);
  s.noise_block_periods = block_periods * int(nb / n_l);
  double v2 = 0;
  for (std::size_t c = 0; c < 2 * K; ++c) {
    const double v = variance_of_mean(series[c], true);
    s.noise += v;
    // A cell's own error bar needs a positive variance: where the lag-1
    // estimate is not, the plain one (larger) stands in.
    const double v_cell = v > 0 ? v : variance_of_mean(series[c]);
    (c < K ? s.jx_stderr[c] : s.jy_stderr[c - K]) = std::sqrt(v_cell);
    v2 += v_cell * v_cell;
  }

  // The lag-1 terms can make the sum negative when few particles cross (a
  // noisy estimate of a small variance); a negative variance would add to
  // J^2, so the sum is clipped at 0.
  s.noise = std::max(s.noise, 0.0);
  s.J2_corrected = J * J - s.noise;
  // The spread of J^2 (delta method, 2 J sigma_J) and of the estimated
  // noise (each variance from n_l - 1 degrees of freedom: var v = 2 v^2 / (n_l - 1)).
  s.J2_corrected_stderr = std::sqrt(4 * J * J * s.J_stderr * s.J_stderr + 2 * v2 / double(n_l - 1));
  s.J_corrected = std::sqrt(std::max(s.J2_corrected, 0.0));
  s.J_corrected_stderr = std::sqrt(std::max(s.J2_corrected, 0.0) + s.J2_corrected_stderr) - s.J_corrected;

  // A row's noise: its cells' squared error bars, the conservative per-cell
  // values, since a row has too few cells for the signed lag-1 terms to average out.
  for (int Y = 0; Y < mean.rows; ++Y) {
    double noise_Y = 0;
    for (int X = 0; X < mean.columns; ++X) {
      const std::size_t k = std::size_t(Y * mean.columns + X);
      noise_Y += s.jx_stderr[k] * s.jx_stderr[k] + s.jy_stderr[k] * s.jy_stderr[k];
    }
    const double J2 = J_Y[std::size_t(Y)] * J_Y[std::size_t(Y)] - noise_Y;
    s.row_flow_corrected[std::size_t(Y)] = std::sqrt(std::max(J2, 0.0));
  }
  s.R_corrected = convection_radius(s.row_flow_corrected, Ybar);
  return s;
}

bool significant(double jx, double jy, double jx_stderr, double jy_stderr, double z) {
  return jx * jx + jy * jy > z * z * (jx_stderr * jx_stderr + jy_stderr * jy_stderr);
}

}  // namespace grainflow::sim
