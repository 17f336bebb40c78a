#pragma once
// Error bars of a run's measurements (docs/statistics.md), as pure functions
// of the per-block sums of J(X,Y) that FlowAccumulator keeps.
//
// Blocking (Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989)): a series
// of n correlated values is averaged pairwise again and again; at level l
// there are n_l = floor(n / 2^l) blocks of B = 2^l values, and
// sigma_l^2 = s_l^2 / n_l (s_l^2 the sample variance of the block means)
// estimates the variance of the mean, with relative uncertainty
// 1 / sqrt(2 (n_l - 1)). sigma_l rises with l until the blocks are longer
// than the correlation time, then stays on a plateau.
//
// The plateau [choice]: the smallest level with B^3 > 2 n (sigma_l^2 /
// sigma_0^2)^2 (Lee, Kent, Needs, PRB 83, 064112 (2011), the rule of
// pyblock), among the levels with at least min_blocks blocks. With few
// blocks no level may satisfy it: then the level with the largest sigma
// among those with at least min_blocks blocks is taken (the conservative
// end), and plateau is false. A series of fewer than min_blocks values has
// no error bar (valid is false).

#include "sim/flow.hpp"

#include <vector>

namespace grainflow::sim {

inline constexpr int min_blocks = 16;
inline constexpr int noise_blocks = 16;

struct Blocking {
  bool valid = false;    // at least min_blocks values
  bool plateau = false;  // the level was chosen by the plateau rule
  double mean = 0;
  double sigma = 0;        // the standard error of the mean at the chosen level
  double sigma_error = 0;  // its own uncertainty, sigma / sqrt(2 (n_l - 1))
  int level = 0;
  int blocks = 0;  // n_l at the chosen level
};

// The level of the plateau from the variances of the mean at every level,
// var_of_mean[l] with blocks[l] blocks; n is blocks[0].
struct LevelChoice {
  int level = 0;
  bool plateau = false;
  bool valid = false;
};
LevelChoice choose_level(const std::vector<double>& var_of_mean, const std::vector<int>& blocks);

Blocking blocking(const std::vector<double>& series);

// What a run's block sums say about J, J(Y) and R. Quantities computed from
// the mean field (J, R) are given their standard errors by blocking the
// series of their linearisation, theta + grad theta . (f_b - f), over the
// block means f_b (the delta method). The noise correction subtracts the
// estimated variance of each cell's mean flow:
//
//   J2_corrected = J^2 - sum_{X,Y} (var jx(X,Y) + var jy(X,Y)),
//
// because E[J^2] = |true flow|^2 + that sum when the noise has zero mean.
// The per-cell variances are batch means at the deepest level with at least
// noise_blocks blocks (16-31 blocks, of 1/16-1/32 of the run), with the
// lag-1 covariance of neighbouring blocks added [choice]: crossings back and
// forth over a cell boundary make neighbouring blocks anti-correlated at any
// block length, which the plateau rule would read as noise (it overstates
// the noise sum by ~40% on a random walk, docs/statistics.md).
struct FlowStatistics {
  bool valid = false;     // enough blocks for error bars (see Blocking)
  int block_periods = 0;  // periods per block at level 0
  int blocks = 0;         // complete blocks at level 0
  double J_stderr = 0;
  bool J_plateau = false;
  double noise = 0;             // the sum of per-cell variances subtracted from J^2
  int noise_blocks = 0;         // the blocks behind those variances
  int noise_block_periods = 0;  // and their length
  double J2_corrected = 0;      // signed
  double J2_corrected_stderr = 0;
  double J_corrected = 0;         // sqrt(max(J2_corrected, 0))
  double J_corrected_stderr = 0;  // sqrt(max(J2_corrected, 0) + J2_corrected_stderr) - J_corrected
  double R_stderr = 0;
  bool R_plateau = false;
  double R_corrected = 0;                    // R with the weights row_flow_corrected
  std::vector<double> row_flow_corrected;    // J(Y)_corrected, clipped at 0
  std::vector<double> jx_stderr, jy_stderr;  // per cell, row-major as FlowField
};

// mean: J(X,Y); block_sums: the complete blocks' sums of J(X,Y), each of
// block_periods intervals (blocks may have fewer rows than mean; missing
// rows are zero); Ybar as for R.
FlowStatistics flow_statistics(const FlowField& mean, const std::vector<FlowField>& block_sums, int block_periods,
                               int Ybar);

// |J(X,Y)| is significant when |J|^2 > z^2 (stderr_x^2 + stderr_y^2) [choice: z = 2].
bool significant(double jx, double jy, double jx_stderr, double jy_stderr, double z = 2.0);

}  // namespace grainflow::sim
