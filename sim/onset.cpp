#include "sim/onset.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <stdexcept>

namespace grainflow::sim {

PointStats aggregate(const SweepPoint& p) {
  PointStats s{p.gamma, 0, 0, int(p.values.size())};
  if (s.count == 0) return s;
  double sum = 0;
  for (double v : p.values) sum += v;
  s.mean = sum / s.count;
  if (s.count > 1) {
    double ss = 0;
    for (double v : p.values) ss += (v - s.mean) * (v - s.mean);
    s.std = std::sqrt(ss / (s.count - 1));
  }
  return s;
}

SeedMean seed_mean(const std::vector<double>& values, const std::vector<double>& errors) {
  SeedMean m;
  m.count = int(values.size());
  if (values.empty()) return m;
  const PointStats s = aggregate(SweepPoint{0, values});
  m.mean = s.mean;
  m.between = s.std / std::sqrt(double(s.count));
  double e2 = 0;
  for (double e : errors) e2 += e * e;
  m.within = std::sqrt(e2) / double(m.count);
  m.stderr_of_mean = std::max(m.between, m.within);
  return m;
}

std::vector<PointStats> aggregate(const std::vector<SweepPoint>& points) {
  std::vector<PointStats> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back(aggregate(p));
  return out;
}

namespace {

// The hinge column h_i = max(0, gamma_i - gamma_c), centred, with its
// sum of squares: what both the fit and the standard error of A need.
struct HingeColumn {
  double h_mean = 0;
  double Shh = 0;  // sum (h_i - h_mean)^2
};

// Weights w_i (1 each when w is empty; multiplying by 1 is exact, so the
// unweighted fit is the same to the bit as before weights existed).
double weight(const std::vector<double>& w, std::size_t i) { return w.empty() ? 1.0 : w[i]; }

HingeColumn hinge_column(const std::vector<double>& gamma, double gamma_c, const std::vector<double>& w) {
  double W = 0;
  HingeColumn c;
  for (std::size_t i = 0; i < gamma.size(); ++i) {
    c.h_mean += weight(w, i) * std::max(0.0, gamma[i] - gamma_c);
    W += weight(w, i);
  }
  c.h_mean /= W;
  for (std::size_t i = 0; i < gamma.size(); ++i) {
    const double dh = std::max(0.0, gamma[i] - gamma_c) - c.h_mean;
    c.Shh += weight(w, i) * dh * dh;
  }
  return c;
}

// The closed-form (weighted) least squares for (J0, A) at a fixed gamma_c,
// with A >= 0.
HingeFit fit_at(const std::vector<double>& gamma, const std::vector<double>& J, double gamma_c,
                const std::vector<double>& w) {
  const std::size_t n = gamma.size();
  double J_mean = 0, W = 0;
  for (std::size_t i = 0; i < n; ++i) {
    J_mean += weight(w, i) * J[i];
    W += weight(w, i);
  }
  J_mean /= W;

  const HingeColumn c = hinge_column(gamma, gamma_c, w);
  double ShJ = 0;
  for (std::size_t i = 0; i < n; ++i)
    ShJ += weight(w, i) * (std::max(0.0, gamma[i] - gamma_c) - c.h_mean) * (J[i] - J_mean);

  HingeFit f{gamma_c, J_mean, 0, 0};
  // Shh = 0 when gamma_c is at or above every gamma: the hinge is flat there.
  // A negative A is outside the constraint; the constrained optimum is then
  // on the boundary A = 0, where J0 is the mean.
  if (c.Shh > 0 && ShJ > 0) {
    f.slope = ShJ / c.Shh;
    f.j0 = J_mean - f.slope * c.h_mean;
  }
  // Summed directly rather than as Sjj - A ShJ, which cancels badly near a
  // perfect fit.
  for (std::size_t i = 0; i < n; ++i) {
    const double r = J[i] - f.j0 - f.slope * std::max(0.0, gamma[i] - gamma_c);
    f.rss += weight(w, i) * r * r;
  }
  return f;
}

// Golden-section search for the smallest rss in [lo, hi].
HingeFit golden(const std::vector<double>& gamma, const std::vector<double>& J, double lo, double hi,
                const std::vector<double>& w) {
  const double inv_phi = (std::sqrt(5.0) - 1) / 2;
  double a = lo, b = hi;
  double c = b - inv_phi * (b - a), d = a + inv_phi * (b - a);
  HingeFit fc = fit_at(gamma, J, c, w), fd = fit_at(gamma, J, d, w);
  // 0.618^60 ~ 3e-13 of the bracket: far below any Gamma resolution.
  for (int it = 0; it < 60; ++it) {
    if (fc.rss <= fd.rss) {
      b = d, d = c, fd = fc;
      c = b - inv_phi * (b - a);
      fc = fit_at(gamma, J, c, w);
    } else {
      a = c, c = d, fc = fd;
      d = a + inv_phi * (b - a);
      fd = fit_at(gamma, J, d, w);
    }
  }
  return fc.rss <= fd.rss ? fc : fd;
}

// std::uniform_int_distribution's algorithm differs between standard
// libraries; this draw is the same everywhere, and so is a sweep's
// bootstrap. Rejecting the incomplete top block keeps it unbiased.
std::size_t draw_index(std::mt19937_64& rng, std::size_t n) {
  const std::uint64_t max = std::numeric_limits<std::uint64_t>::max();
  const std::uint64_t limit = max - max % n;  // a multiple of n
  std::uint64_t r;
  do r = rng();
  while (r >= limit);
  return std::size_t(r % n);
}

double sample_std(const std::vector<double>& v) {
  if (v.size() < 2) return 0;
  double mean = 0;
  for (double x : v) mean += x;
  mean /= double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return std::sqrt(ss / double(v.size() - 1));
}

}  // namespace

double percentile(const std::vector<double>& sorted, double p) {
  const double h = p * double(sorted.size() - 1);
  const std::size_t lo = std::size_t(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - double(lo)) * (sorted[lo + 1] - sorted[lo]);
}

HingeFit fit_hinge(const std::vector<double>& gamma, const std::vector<double>& J, int grid_points,
                   const std::vector<double>& w) {
  if (gamma.empty() || gamma.size() != J.size() || (!w.empty() && w.size() != J.size()))
    throw std::invalid_argument("fit_hinge: need as many J (and weights) as Gamma, at least one");
  const auto [min_it, max_it] = std::minmax_element(gamma.begin(), gamma.end());
  const double lo = *min_it, hi = *max_it;
  const int grid = std::max(grid_points, 2);
  const double step = (hi - lo) / (grid - 1);
  if (step == 0) return fit_at(gamma, J, lo, w);

  int best_k = 0;
  HingeFit best = fit_at(gamma, J, lo, w);
  for (int k = 1; k < grid; ++k) {
    const HingeFit f = fit_at(gamma, J, lo + k * step, w);
    if (f.rss < best.rss) best = f, best_k = k;  // strict: ties keep the smaller Gamma_c
  }
  // The minimum lies within one grid step of the best candidate.
  const HingeFit refined =
      golden(gamma, J, lo + std::max(best_k - 1, 0) * step, lo + std::min(best_k + 1, grid - 1) * step, w);
  return refined.rss < best.rss ? refined : best;
}

namespace {

// The band from the Gamma_c of the resamples that rise; both ends at the
// fit's Gamma_c when none does.
void set_band(OnsetEstimate& est, std::vector<double> gamma_cs) {
  est.resamples_with_rise = int(gamma_cs.size());
  if (gamma_cs.empty()) {
    est.gamma_c_p16 = est.gamma_c_p84 = est.fit.gamma_c;
  } else {
    est.gamma_c_std = sample_std(gamma_cs);
    std::sort(gamma_cs.begin(), gamma_cs.end());
    est.gamma_c_p16 = percentile(gamma_cs, 0.16);
    est.gamma_c_p84 = percentile(gamma_cs, 0.84);
  }
  est.gamma_c_samples = std::move(gamma_cs);
}

// Steps 1-3 of the hinge method (the top of onset.hpp) on the points' means,
// with weights w (empty: unweighted) and resample(rng, out) drawing one
// bootstrap resample of the means. known_errors: the weights are 1 / sigma^2,
// so the fit's standard error of A needs no residual variance unless the
// residuals exceed those sigmas (reduced chi^2 > 1).
void fit_and_bootstrap(OnsetEstimate& est, const std::vector<double>& gamma, const std::vector<double>& means,
                       const std::vector<double>& w, const OnsetOptions& opt, bool known_errors,
                       const std::function<void(std::mt19937_64&, std::vector<double>&)>& resample) {
  const double span = *std::max_element(gamma.begin(), gamma.end()) - *std::min_element(gamma.begin(), gamma.end());
  double scale = 0;
  for (double m : means) scale = std::max(scale, std::abs(m));
  // A rise this small relative to the data is rounding in the fit, not flow:
  // least squares over tens of points loses ~1e-14 relative.
  auto rises = [&](const HingeFit& f) { return f.slope * span > 1e-9 * scale; };

  est.fit = fit_hinge(gamma, means, opt.grid_points, w);

  std::mt19937_64 rng(opt.seed);
  std::vector<double> slopes, gamma_cs, resampled(means.size());
  for (int r = 0; r < opt.resamples; ++r) {
    resample(rng, resampled);
    const HingeFit f = fit_hinge(gamma, resampled, opt.grid_points, w);
    slopes.push_back(rises(f) ? f.slope : 0);
    if (rises(f)) gamma_cs.push_back(f.gamma_c);
  }

  set_band(est, std::move(gamma_cs));

  // The least-squares standard error of A at the fitted Gamma_c, with three
  // fitted parameters (J0, A, Gamma_c).
  double se_fit = 0;
  const std::size_t n = means.size();
  const HingeColumn c = hinge_column(gamma, est.fit.gamma_c, w);
  if (n > 3 && c.Shh > 0) {
    const double residual = est.fit.rss / double(n - 3);
    se_fit = known_errors ? std::sqrt(std::max(1.0, residual) / c.Shh) : std::sqrt(residual / c.Shh);
  }
  est.slope_sigma = std::max(sample_std(slopes), se_fit);

  if (!rises(est.fit)) {
    est.reason = "no rise: the best hinge is flat";
  } else if (est.fit.slope <= opt.z * est.slope_sigma) {
    est.reason = "rise not significant: A <= z sigma_A";
  } else {
    est.found = true;
  }
}

// A hinge has three parameters: it needs three distinct Gammas.
bool enough_gammas(const std::vector<double>& gamma) {
  return std::set<double>(gamma.begin(), gamma.end()).size() >= 3;
}

bool too_few_gammas(const std::vector<double>& gamma, OnsetEstimate& est) {
  if (enough_gammas(gamma)) return false;
  est.reason = "fewer than 3 Gamma values with data";
  return true;
}

// A standard normal draw by Box-Muller from 53-bit uniforms, the same on
// every platform (std::normal_distribution is not).
double normal(std::mt19937_64& rng) {
  const double u1 = (double(rng() >> 11) + 1) * 0x1.0p-53, u2 = double(rng() >> 11) * 0x1.0p-53;
  return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

}  // namespace

OnsetEstimate estimate_onset(const std::vector<SweepPoint>& points, const OnsetOptions& opt) {
  std::vector<const SweepPoint*> used;
  std::vector<double> gamma, means;
  for (const auto& p : points) {
    if (p.values.empty()) continue;
    used.push_back(&p);
    gamma.push_back(p.gamma);
    means.push_back(aggregate(p).mean);
  }
  OnsetEstimate est;
  if (too_few_gammas(gamma, est)) return est;
  fit_and_bootstrap(est, gamma, means, {}, opt, false, [&](std::mt19937_64& rng, std::vector<double>& out) {
    for (std::size_t i = 0; i < used.size(); ++i) {
      const auto& v = used[i]->values;
      double sum = 0;
      for (std::size_t s = 0; s < v.size(); ++s) sum += v[draw_index(rng, v.size())];
      out[i] = sum / double(v.size());
    }
  });
  return est;
}

namespace {

// The seed means of J2_corrected with their standard errors and weights
// (1 / stderr^2, a stderr of 0 counting as the sweep's smallest positive
// one), in the order of the points with data.
struct CorrectedMeans {
  std::vector<double> gamma, means, errors, w;
};

CorrectedMeans corrected_means(const std::vector<CorrectedPoint>& points) {
  CorrectedMeans c;
  for (const auto& p : points) {
    if (p.J2.empty()) continue;
    const SeedMean m = seed_mean(p.J2, p.J2_stderr);
    c.gamma.push_back(p.gamma);
    c.means.push_back(m.mean);
    c.errors.push_back(m.stderr_of_mean);
  }
  double floor = 0;
  for (double e : c.errors)
    if (e > 0 && (floor == 0 || e < floor)) floor = e;
  if (floor == 0) floor = 1;
  for (double e : c.errors) c.w.push_back(1 / std::pow(std::max(e, floor), 2));
  return c;
}

// The index of the lowest point from which every point's mean is above z
// of its standard errors; the number of points when the top one is not.
std::size_t significant_from(const CorrectedMeans& c, double z) {
  std::size_t from = c.means.size();
  while (from > 0 && c.means[from - 1] > z * c.errors[from - 1]) --from;
  return from;
}

void first_significant(const CorrectedMeans& c, CorrectedOnsetEstimate& est) {
  const std::size_t from = significant_from(c, 2);
  est.has_first_significant = from < c.gamma.size();
  if (est.has_first_significant) est.first_significant = c.gamma[from];
}

// The weighted hinge and its parametric bootstrap: every resample draws each
// point's mean from N(mean, stderr^2).
void corrected_fit(OnsetEstimate& est, const CorrectedMeans& c, const OnsetOptions& opt) {
  fit_and_bootstrap(est, c.gamma, c.means, c.w, opt, true, [&](std::mt19937_64& rng, std::vector<double>& out) {
    for (std::size_t i = 0; i < c.means.size(); ++i) out[i] = c.means[i] + c.errors[i] * normal(rng);
  });
}

// The points with Gamma <= upper.
CorrectedMeans up_to(const CorrectedMeans& c, double upper) {
  CorrectedMeans s;
  for (std::size_t i = 0; i < c.gamma.size(); ++i)
    if (c.gamma[i] <= upper) {
      s.gamma.push_back(c.gamma[i]);
      s.means.push_back(c.means[i]);
      s.errors.push_back(c.errors[i]);
      s.w.push_back(c.w[i]);
    }
  return s;
}

// The hinge's misfit test and the model-free band that replaces the
// bootstrap's when it fails (the top of onset.hpp). `fitted`: the points of
// the fit in est.fit; `all`: every point, for the bracket.
void bracket_if_misfit(CorrectedOnsetEstimate& est, const CorrectedMeans& fitted, const CorrectedMeans& all, double z) {
  est.dof = int(fitted.gamma.size()) - 3;
  est.chi2 = est.fit.rss;
  if (!est.found || est.dof < 1) return;
  // dof + 3 sqrt(2 dof): three standard deviations of the chi^2
  // distribution above its mean, exceeded by chance 1-2% of the time for 1
  // to 10 degrees of freedom.
  if (est.chi2 <= est.dof + 3 * std::sqrt(2.0 * est.dof)) return;
  // The bracket's top: the lowest Gamma from which every point is above z
  // standard errors, the rise's own significance (first_significant's 2
  // would put it below the onset in ~2% of the points placed just under it).
  const std::size_t top = significant_from(all, z);
  if (top == 0 || top == all.gamma.size()) return;
  const double from = all.gamma[top - 1], to = all.gamma[top];
  est.misfit = true;
  est.bracket_from = from;
  est.bracket_to = to;
  est.fit = fit_at(fitted.gamma, fitted.means, (from + to) / 2, fitted.w);
  est.gamma_c_p16 = from;
  est.gamma_c_p84 = to;
  est.gamma_c_std = (to - from) / std::sqrt(12.0);
}

}  // namespace

CorrectedOnsetEstimate estimate_onset_corrected(const std::vector<CorrectedPoint>& points, const OnsetOptions& opt) {
  const CorrectedMeans c = corrected_means(points);
  CorrectedOnsetEstimate est;
  if (too_few_gammas(c.gamma, est)) return est;
  first_significant(c, est);
  corrected_fit(est, c, opt);
  bracket_if_misfit(est, c, c, opt.z);
  return est;
}

CorrectedOnsetEstimate estimate_onset_windowed(const std::vector<CorrectedPoint>& points, const OnsetOptions& opt) {
  const CorrectedMeans c = corrected_means(points);
  CorrectedOnsetEstimate est;
  if (too_few_gammas(c.gamma, est)) return est;
  first_significant(c, est);

  // Each candidate cut-off's fit and bootstrap, from its own stream, with
  // all the resamples: fewer would make the verdict on the rise (A > z
  // sigma_A, sigma_A from them) noisier than hinge_J2_corrected's on the
  // same points. A cut-off counts when its fit finds a significant rise seen
  // at min_above Gammas or more above the kink.
  const std::set<double> distinct(c.gamma.begin(), c.gamma.end());
  const int k_max = std::max(1, opt.cutoffs);
  OnsetOptions each = opt;
  std::vector<OnsetEstimate> fits;
  for (double upper : distinct) {
    if (int(fits.size()) >= k_max) break;
    const CorrectedMeans s = up_to(c, upper);
    if (!enough_gammas(s.gamma)) continue;
    // The kink of the fit to the means (the bootstrap's fit too) first: a
    // cut-off with too few points above it needs no bootstrap.
    const double kink = fit_hinge(s.gamma, s.means, opt.grid_points, s.w).gamma_c;
    const auto above =
        std::count_if(distinct.begin(), distinct.end(), [&](double g) { return g > kink && g <= upper; });
    if (above < opt.min_above) continue;
    OnsetEstimate f;
    each.seed = opt.seed + std::uint64_t(est.cutoffs.size());
    corrected_fit(f, s, each);
    if (!f.found) continue;
    est.cutoffs.push_back(upper);
    fits.push_back(std::move(f));
  }
  if (fits.empty()) {
    OnsetEstimate f;
    corrected_fit(f, c, opt);
    est.cutoffs.push_back(*distinct.rbegin());
    fits.push_back(std::move(f));
  }
  const int k = int(fits.size());
  std::vector<double> pooled;
  for (const OnsetEstimate& f : fits) {
    est.cutoff_gamma_c.push_back(f.fit.gamma_c);
    pooled.insert(pooled.end(), f.gamma_c_samples.begin(), f.gamma_c_samples.end());
  }
  // The median cut-off by its Gamma_c (the lower middle of an even count).
  std::vector<int> order(static_cast<std::size_t>(k));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return est.cutoff_gamma_c[a] < est.cutoff_gamma_c[b]; });
  const int m = order[(k - 1) / 2];
  const OnsetEstimate& median = fits[std::size_t(m)];
  est.fit = median.fit;
  est.found = median.found;
  est.reason = median.reason;
  est.slope_sigma = median.slope_sigma;

  set_band(est, std::move(pooled));
  bracket_if_misfit(est, up_to(c, est.cutoffs[std::size_t(m)]), c, opt.z);
  return est;
}

}  // namespace grainflow::sim
