#include "sim/onset_study.hpp"

#include <algorithm>
#include <cmath>

namespace grainflow::sim {

namespace {

// Grid values to nine decimals, so that 1.0 + 3 * 0.015 reads 1.045 and a
// point placed twice is the same Gamma both times.
double tidy(double x) { return std::round(x * 1e9) / 1e9; }

}  // namespace

const char* to_string(StudyStop s) {
  switch (s) {
    case StudyStop::none: return "none";
    case StudyStop::tolerance: return "tolerance";
    case StudyStop::budget: return "budget";
    case StudyStop::no_onset: return "no_onset";
  }
  return "none";
}

std::vector<double> coarse_grid(double gamma_from, double gamma_to, int points) {
  std::vector<double> g;
  for (int i = 0; i < points; ++i) g.push_back(tidy(gamma_from + (gamma_to - gamma_from) * i / (points - 1)));
  return g;
}

CorrectedOnsetEstimate study_estimate(const std::vector<CorrectedPoint>& points, const StudySettings& s,
                                      const OnsetOptions& opt) {
  return s.window ? estimate_onset_windowed(points, opt) : estimate_onset_corrected(points, opt);
}

StudyDecision plan_next_round(const std::vector<CorrectedPoint>& points, const StudySettings& s, int runs_left,
                              std::optional<double> previous_gamma_c, const OnsetOptions& opt) {
  StudyDecision d;
  d.estimate = study_estimate(points, s, opt);
  const CorrectedOnsetEstimate& e = d.estimate;
  const double tol = s.tolerance, gc = e.fit.gamma_c;
  std::vector<double> measured;
  for (const CorrectedPoint& p : points)
    if (!p.J2.empty()) measured.push_back(p.gamma);
  // The length of the runs added at a measured Gamma (the top of the header).
  const auto length_at = [&](double g) {
    for (const CorrectedPoint& p : points) {
      if (p.gamma != g || p.J2.empty()) continue;
      const SeedMean m = seed_mean(p.J2, p.J2_stderr);
      return m.within >= m.between ? std::min(2 * p.longest, std::max(1, s.max_length)) : 1;
    }
    return 1;
  };
  const auto near = [&](double lo, double hi) {
    return std::any_of(measured.begin(), measured.end(), [&](double g) { return g >= lo && g <= hi; });
  };
  // The lowest measured point in (lo, hi] that shows the rise, if any.
  // Above Gamma_c the bracket needs one: a measured point at the kink
  // itself (where the kink sits on the last flat point, as in the
  // polydisperse beds) checks nothing of the line above it. Showing the
  // rise: a seed mean above z standard errors, the rise's own significance
  // (2, as first_significant_gamma reads it, is passed by chance by 1 in 40
  // of the flat points a study places just under the onset).
  const auto rising = [&](double lo, double hi) -> std::optional<double> {
    for (const CorrectedPoint& p : points) {
      if (p.J2.empty() || p.gamma <= lo || p.gamma > hi) continue;
      const SeedMean m = seed_mean(p.J2, p.J2_stderr);
      if (m.mean > opt.z * m.stderr_of_mean) return p.gamma;
    }
    return std::nullopt;
  };
  const bool rising_above = e.found && rising(gc, gc + tol).has_value();
  if (e.found) {
    d.band_width = e.gamma_c_p84 - e.gamma_c_p16;
    d.bracketed = near(gc - tol, gc) && rising_above;
    d.stable = previous_gamma_c && std::abs(gc - *previous_gamma_c) <= tol / 2;
    if (d.band_width <= tol && d.bracketed && d.stable) {
      d.stop = StudyStop::tolerance;
      d.reason =
          "the band is within the tolerance, with points within it on both sides of Gamma_c (the one above "
          "showing the rise), which moved by at most half the tolerance since the previous round";
      return d;
    }
  }
  if (runs_left < 1) {
    d.stop = StudyStop::budget;
    d.reason = "the budget is spent";
    return d;
  }
  if (e.gamma_c_samples.empty()) {
    d.stop = StudyStop::no_onset;
    d.reason = "no bootstrap resample rises (" + e.reason +
               "): no flow these runs can see in the range; widen the range or lengthen the runs";
    return d;
  }

  // The missing sides of the bracket first, then the quantiles; k slots in all.
  const int k = std::max(1, s.runs_per_round / std::max(1, s.seeds));
  std::vector<double> targets;
  if (e.found && !d.bracketed) {
    if (!near(gc - tol, gc)) targets.push_back(gc - tol / 2);
    if (!rising_above) {
      // The rise is first seen further up (or nowhere): the onset lies
      // below that point, and the slots left divide the gap to it, so a
      // kink stuck on a flat point is bisected towards the rise, not walked
      // up by tolerance / 2 a round.
      const double top = rising(gc, s.gamma_to).value_or(gc + tol);
      const int slots = std::max(1, k - int(targets.size()));
      for (int i = 1; i <= slots; ++i) targets.push_back(gc + (top - gc) * i / (slots + 1));
    }
  }
  // A misfit hinge's resamples say where the misfit puts the kink, not the
  // onset: the band is then the bracket, which k points divide evenly.
  for (int i = 0; i < k; ++i)
    targets.push_back(e.misfit ? e.bracket_from + (e.bracket_to - e.bracket_from) * (i + 1) / (k + 1)
                               : percentile(e.gamma_c_samples, (i + 0.5) / k));
  targets.resize(std::size_t(k));

  const double resolution = tol / 2;
  int left = runs_left;
  for (double t : targets) {
    t = std::clamp(t, s.gamma_from, s.gamma_to);
    double g = tidy(s.gamma_from + std::round((t - s.gamma_from) / resolution) * resolution);
    g = std::clamp(g, s.gamma_from, s.gamma_to);
    // The nearest measured Gamma when it is within half the resolution: more
    // seeds there rather than a point beside it.
    double nearest = resolution / 2;
    for (double m : measured)
      if (std::abs(m - t) <= nearest) g = m, nearest = std::abs(m - t);
    const int runs = std::min(s.seeds, left);
    if (runs < 1) break;
    left -= runs;
    auto same = std::find_if(d.next.begin(), d.next.end(), [&](const Placement& p) { return p.gamma == g; });
    if (same != d.next.end()) same->runs += runs;
    else d.next.push_back({g, runs, length_at(g)});
  }
  d.reason = !e.found ? "no significant onset yet (" + e.reason + "): sampling where the rising resamples put Gamma_c"
             : !d.bracketed ? "placing points within the tolerance on both sides of Gamma_c, above it up to the "
                              "first that shows the rise"
             : e.misfit && d.band_width > tol
                 ? "no hinge fits the points (chi^2 too large): dividing the bracket between the last Gamma "
                   "without significant flow and the first with it"
             : d.band_width > tol ? "the band is wider than the tolerance: sampling its bootstrap distribution"
                                  : "Gamma_c moved by more than half the tolerance since the previous round (or has "
                                    "no previous estimate): sampling its bootstrap distribution to check it";
  return d;
}

}  // namespace grainflow::sim
