#pragma once
// The adaptive onset study's decision (docs/statistics.md, "The adaptive
// onset study"): from the points measured so far, where to run next, or
// why to stop. A pure function, so tests feed it hand-made points.
//
// Gamma_c and its band come from hinge_J2_window (sim/onset.hpp), the
// sweeps' default estimator: a weighted hinge in J2_corrected fitted up to
// cut-offs near the onset, with a parametric bootstrap of the point means
// pooled over the cut-offs (or from hinge_J2_corrected, every point, when
// the settings ask for it). The next points sample that bootstrap
// distribution of Gamma_c [choice]: k = runs_per_round / seeds targets at
// its quantiles (i + 1/2) / k, i = 0 .. k-1 (for k = 3 the 17th, 50th and
// 83rd percentiles: the band's edges and its middle). Where Gamma_c is
// likely is where a point moves the hinge's kink most; a target that lands
// on a measured Gamma (within half the resolution, tolerance / 2) adds
// seeds there instead of a new point, so the study adds seeds where the
// noise, not the spacing, limits the band. Others snap to the grid
// gamma_from + n * tolerance / 2. Where no hinge fits the points
// (CorrectedOnsetEstimate::misfit), the band is the model-free bracket of
// the onset: the k targets then divide it evenly (for k = 1 they bisect
// it), until it is within the tolerance.
//
// Seeds or longer runs: where new runs go to a measured Gamma and the
// point's error is the runs' own (the within-run error from blocking at
// least the between-seed one, sim::seed_mean), they measure twice the
// periods of the point's longest run, up to max_length times the base's
// [choice]: both halve the within-run variance of the mean for the same
// measured periods, but a longer run pays the transient once (at 200 + 400
// periods, two seeds cost 1,200 periods, one run of 800 measured 1,000).
// Where the seeds scatter more than their own errors say, the
// seed-to-seed variation dominates, which only more seeds reduce: base
// length.
//
// Stop, in this order:
//  - tolerance: an onset is found, the band (16th-84th percentiles) is at
//    most `tolerance` wide, measured points lie within `tolerance` of
//    Gamma_c on both sides (so the hinge's straight lines are checked near
//    the kink, not extrapolated from far points), the one above with a
//    significant J2_corrected (above z standard errors: a point at the kink,
//    where it sits on the last flat point, checks nothing of the rise), and
//    Gamma_c is stable: it
//    moved by at most tolerance / 2 since the previous round's estimate,
//    which an onset must have found [choice: half the tolerated width is one
//    standard deviation when the band just meets the tolerance; a larger
//    move means the new points disagreed with what the old ones said, as a
//    placement-dependent model error would make them]. While the bracket
//    lacks a side, the first targets are Gamma_c - tolerance / 2 and / or
//    the points dividing the gap from Gamma_c to the lowest point above it
//    with a significant J2_corrected (to Gamma_c + tolerance if none);
//  - budget: no run is left;
//  - no_onset: no bootstrap resample rises, so there is no distribution to
//    sample: the flow is not seen anywhere in the range at this run length.

#include "sim/onset.hpp"

#include <optional>
#include <string>
#include <vector>

namespace grainflow::sim {

struct StudySettings {
  double gamma_from = 0, gamma_to = 0;  // the range Gamma_c is looked for in
  double tolerance = 0.02;              // on the band's width
  int seeds = 2;                        // runs at a new point, and added at a measured one
  int runs_per_round = 6;
  int max_length = 4;  // the longest run, in multiples of the base's measured periods; 1: never longer
  bool window = true;  // hinge_J2_window; false: hinge_J2_corrected (studies from before it)
};

// `runs` more runs at `gamma` (new seeds at a measured one), each measuring
// `length` times the base's periods.
struct Placement {
  double gamma = 0;
  int runs = 0;
  int length = 1;
  friend bool operator==(const Placement&, const Placement&) = default;
};

enum class StudyStop { none, tolerance, budget, no_onset };
const char* to_string(StudyStop);

struct StudyDecision {
  CorrectedOnsetEstimate estimate;
  double band_width = 0;  // p84 - p16, when found
  // A measured point within tolerance below Gamma_c (or at it), and one
  // within tolerance above it whose J2_corrected is above z standard errors.
  bool bracketed = false;
  bool stable = false;  // Gamma_c within tolerance / 2 of the previous round's
  StudyStop stop = StudyStop::none;
  std::string reason;           // why it stops, or what the next round is for
  std::vector<Placement> next;  // empty when it stops
};

// Gamma from gamma_from to gamma_to in `points` equal steps' ends (points >= 2).
std::vector<double> coarse_grid(double gamma_from, double gamma_to, int points);

// The estimate the settings' method gives for these points.
CorrectedOnsetEstimate study_estimate(const std::vector<CorrectedPoint>& points, const StudySettings&,
                                      const OnsetOptions& = {});

// runs_left: the runs the budget still allows (the caller converts a
// particle-step budget into runs). The placements never exceed it.
// previous_gamma_c: the previous round's Gamma_c, when it found an onset.
StudyDecision plan_next_round(const std::vector<CorrectedPoint>& points, const StudySettings&, int runs_left,
                              std::optional<double> previous_gamma_c, const OnsetOptions& = {});

}  // namespace grainflow::sim
