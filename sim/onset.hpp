#pragma once
// The critical Gamma_c for the onset of convection, estimated from a Gamma
// sweep: the total flow J measured for several seeds at each Gamma.
//
// Method (docs/pictures.md, "Gamma_c"):
//
// 1. Hinge fit. J = J0 + A max(0, Gamma - Gamma_c), fitted by unweighted
//    least squares to the seed means of J. For a fixed Gamma_c the model is
//    linear in (J0, A) and solved in closed form; A < 0 is replaced by the
//    constrained optimum A = 0, J0 = mean. The residual sum of squares,
//    profiled over (J0, A), is minimised over Gamma_c in [smallest Gamma,
//    largest Gamma] by a grid of grid_points candidates followed by a
//    golden-section search in the grid cell on each side of the best
//    candidate. Ties go to the smaller Gamma_c, so the result is
//    deterministic.
// 2. Bootstrap over seeds. Each resample replaces the seeds of every point
//    by as many drawn with replacement from that point's own seeds
//    (std::mt19937_64 with a fixed seed), and is fitted as in 1. The spread
//    of Gamma_c is its standard deviation and its 16th and 84th percentiles
//    over the resamples that show a rise (A > 0); in the others Gamma_c is
//    undefined.
// 3. Onset found when there are at least 3 distinct Gamma values and the
//    rise is significant: A > z * sigma_A, with sigma_A the larger of the
//    bootstrap standard deviation of A and the least-squares standard error
//    of A at the fitted Gamma_c (residual variance RSS / (n - 3), only when
//    n > 3). The larger of the two, because either can vanish on its own:
//    the bootstrap with one seed per point, the residuals when the hinge
//    fits the means exactly while the seeds scatter. A rise
//    A (Gamma_max - Gamma_min) at the level of rounding relative to the
//    largest |mean J| counts as no rise.
//
// The hinge assumes a linear rise; a curved one biases Gamma_c (early for a
// square-root rise, late for a quadratic one; numbers in docs/pictures.md).
// And J itself carries the noise of a finite run (docs/statistics.md), so
// this hinge's Gamma_c moves with the run length: it is kept as the method
// "hinge_J" so that results stay comparable.
//
// The method "hinge_J2_corrected" (estimate_onset_corrected, docs/statistics.md)
// fits the same hinge to the seed means of J2_corrected, the noise-corrected
// J^2, weighted by 1 / stderr^2 of each point (seed_mean). J2_corrected is an
// unbiased estimate of the squared flow, whatever the run length, and near a
// supercritical onset the squared amplitude rises linearly (J^2 ~
// Gamma - Gamma_c), which is the hinge's shape. Longer runs shrink the band,
// not move the answer. The band: a parametric bootstrap, each resample
// drawing every point's mean from N(mean, stderr^2) and fitting again;
// 16th-84th percentiles over the resamples that rise.
//
// The method "hinge_J2_window" (estimate_onset_windowed, docs/statistics.md,
// "Model error") is hinge_J2_corrected fitted only to the points up to an
// upper cut-off U near the onset, with the band pooled over several cut-offs.
// J2_corrected rises faster than linearly above the onset, so points far
// above it pull a straight hinge's kink upwards, and by how much depends on
// where the points are: a statistical band alone then misstates Gamma_c's
// uncertainty. The cut-offs are the `cutoffs` smallest measured Gammas U for
// which the fit on the points Gamma <= U has at least `min_above` distinct
// Gammas above its kink (fewer than that and the rise is a line through one
// point); below the onset the hinge's flat part is the model, so no lower
// cut-off. Gamma_c is the median of the cut-offs' fits (the lower middle of
// an even count); the band pools the parametric-bootstrap resamples of every
// cut-off (all of them each), so it holds the spread over the fit range (the
// model error) as well as the points' noise.
//
// A hinge that does not fit (both J2 methods) [choice]. Where J2_corrected
// jumps between two measured Gammas, as in a polydisperse bed, no straight
// hinge fits: the line through the points above meets zero below the last
// flat point, and the least-squares kink is a compromise that sits on or
// near that point (or below it). The flat points' means are ~0 with small
// errors, so every resample keeps the kink there and the bootstrap band
// shrinks to nothing: a statement about the hinge, not about the onset. So
// the fit's weighted chi^2 (its rss, the weights being 1 / stderr^2) is
// tested against its n - 3 degrees of freedom: above dof + 3 sqrt(2 dof)
// the hinge is a misfit, and the band is the model-free bracket instead:
// from the last measured Gamma without significant flow to the lowest from
// which every point has it, significant meaning above z standard errors as
// for the rise (first_significant's 2 would put it below the onset in ~2%
// of the points placed just under it), with Gamma_c its midpoint (fit: the
// hinge with its kink there) and std the bracket's width / sqrt(12), a
// uniform's. An adaptive study then divides that bracket.

#include <cstdint>
#include <string>
#include <vector>

namespace grainflow::sim {

// One point of a sweep: the parameter and the value of each seed run there.
struct SweepPoint {
  double gamma = 0;
  std::vector<double> values;
};

// A point's values over seeds. std is the sample standard deviation
// (divisor count - 1); it is 0 for a single value. mean and std are 0 when
// count is 0.
struct PointStats {
  double gamma = 0;
  double mean = 0;
  double std = 0;
  int count = 0;
};

PointStats aggregate(const SweepPoint&);
std::vector<PointStats> aggregate(const std::vector<SweepPoint>&);

// The mean over seeds of a quantity each run reports with a standard error.
// stderr is the larger of the between-seed estimate s / sqrt(n) and the
// within-run one sqrt(sum stderr_i^2) / n [choice]: the seeds' scatter
// already holds each run's noise and the physics' seed-to-seed variation,
// so s^2 / n is the right variance of the mean, but from 3 seeds (2 degrees
// of freedom) it is itself uncertain by a factor of ~2 and can come out
// near 0 by chance; the within-run part, known from blocking, is a floor
// the mean's error cannot fall below. With one seed, within alone.
struct SeedMean {
  double mean = 0;
  double stderr_of_mean = 0;
  double between = 0;  // s / sqrt(n), 0 for n < 2
  double within = 0;   // sqrt(sum stderr_i^2) / n
  int count = 0;
};
// errors[i] is the standard error of values[i]; both the same length.
SeedMean seed_mean(const std::vector<double>& values, const std::vector<double>& errors);

// The p-quantile of sorted, non-empty values: linear interpolation between
// order statistics (Hyndman-Fan type 7, the default of R and numpy).
double percentile(const std::vector<double>& sorted, double p);

// J = j0 + slope * max(0, Gamma - gamma_c), with its residual sum of squares.
struct HingeFit {
  double gamma_c = 0;
  double j0 = 0;
  double slope = 0;  // A >= 0
  double rss = 0;
};

// The least-squares hinge through (gamma[i], J[i]), step 1 above. Needs at
// least one point; gamma and J have the same length.
// With weights w (empty: all 1), the weighted least squares
// sum w_i (J_i - model_i)^2, rss being that weighted sum.
HingeFit fit_hinge(const std::vector<double>& gamma, const std::vector<double>& J, int grid_points = 400,
                   const std::vector<double>& w = {});

struct OnsetOptions {
  int resamples = 200;            // bootstrap resamples
  std::uint64_t seed = 20260101;  // of the bootstrap's std::mt19937_64
  double z = 3.0;                 // significance of the rise, in sigma_A
  int grid_points = 400;          // Gamma_c candidates before the golden-section search
  // hinge_J2_window only: how many upper cut-offs, and the distinct Gammas
  // each fit needs above its kink.
  int cutoffs = 3;
  int min_above = 2;
};

struct OnsetEstimate {
  bool found = false;
  std::string reason;      // why no onset was found; empty when found
  HingeFit fit;            // on the seed means; fit.gamma_c is meaningful when found
  double gamma_c_std = 0;  // bootstrap standard deviation of Gamma_c
  // Bootstrap 16th and 84th percentiles of Gamma_c; both fit.gamma_c when
  // no resample rises.
  double gamma_c_p16 = 0;
  double gamma_c_p84 = 0;
  double slope_sigma = 0;       // sigma_A of step 3
  int resamples_with_rise = 0;  // the resamples behind the spread of Gamma_c
  // Their Gamma_c values, sorted: the bootstrap distribution the adaptive
  // onset study (sim/onset_study.hpp) places its next points from.
  std::vector<double> gamma_c_samples;
};

// Points without values are ignored. Deterministic: the same points and
// options give the same estimate.
OnsetEstimate estimate_onset(const std::vector<SweepPoint>&, const OnsetOptions& = {});

// A sweep point for hinge_J2_corrected: each seed's J2_corrected and its
// standard error. The estimators take them in increasing Gamma, one per
// Gamma (first_significant and the bracket read them from the top).
struct CorrectedPoint {
  double gamma = 0;
  std::vector<double> J2, J2_stderr;
  // The adaptive onset study's: its longest run's measured periods, in
  // multiples of the study's base (the estimators do not use it).
  int longest = 1;
};

struct CorrectedOnsetEstimate : OnsetEstimate {
  // The lowest Gamma from which every point's mean J2_corrected exceeds
  // 2 of its standard errors; absent when the highest point does not.
  bool has_first_significant = false;
  double first_significant = 0;
  // hinge_J2_window only (empty for hinge_J2_corrected): the upper cut-offs
  // U of the fits pooled in the band, in increasing order, and the Gamma_c
  // fitted to the points up to each.
  std::vector<double> cutoffs, cutoff_gamma_c;
  // The weighted chi^2 of the fit in `fit` (before a misfit's refit) and
  // its degrees of freedom, n - 3; whether the hinge failed the misfit test
  // (the top of this file), and then the bracket that is the band.
  double chi2 = 0;
  int dof = 0;
  bool misfit = false;
  double bracket_from = 0, bracket_to = 0;
};

// hinge_J2_corrected (see the top of this file). The weights are
// 1 / stderr^2, a stderr of 0 (every seed without a crossing, J = 0
// exactly) counting as the smallest positive stderr of the sweep. Onset
// found as in estimate_onset step 3, with sigma_A the larger of the
// bootstrap's and the weighted least squares' (scaled by the reduced
// chi^2 when it exceeds 1).
CorrectedOnsetEstimate estimate_onset_corrected(const std::vector<CorrectedPoint>&, const OnsetOptions& = {});

// hinge_J2_window (see the top of this file). fit, found, reason and
// slope_sigma are those of the median cut-off's fit; the band, std,
// resamples_with_rise and gamma_c_samples pool all cut-offs. When no
// cut-off has min_above Gammas above its kink, the one cut-off is the
// largest Gamma (every point: hinge_J2_corrected with its resamples).
CorrectedOnsetEstimate estimate_onset_windowed(const std::vector<CorrectedPoint>&, const OnsetOptions& = {});

}  // namespace grainflow::sim
