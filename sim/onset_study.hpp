#pragma once
// The adaptive onset study's decision (docs/statistics.md, "The adaptive
// onset study"): from the points measured so far, where to run next, or
// why to stop. A pure function, so tests feed it hand-made points.
//
// Gamma_c and its band come from hinge_J2_corrected (sim/onset.hpp), the
// sweeps' estimator: a weighted hinge in J2_corrected with a parametric
// bootstrap of the point means. The next points sample that bootstrap
// distribution of Gamma_c [choice]: k = runs_per_round / seeds targets at
// its quantiles (i + 1/2) / k, i = 0 .. k-1 (for k = 3 the 17th, 50th and
// 83rd percentiles: the band's edges and its middle). Where Gamma_c is
// likely is where a point moves the hinge's kink most; a target that lands
// on a measured Gamma (within half the resolution, tolerance / 2) adds
// seeds there instead of a new point, so the study adds seeds where the
// noise, not the spacing, limits the band. Others snap to the grid
// gamma_from + n * tolerance / 2.
//
// Stop, in this order:
//  - tolerance: an onset is found, the band (16th-84th percentiles) is at
//    most `tolerance` wide, and measured points lie within `tolerance` of
//    Gamma_c on both sides (so the hinge's straight lines are checked near
//    the kink, not extrapolated from far points); while they do not, the
//    first targets are Gamma_c - tolerance / 2 and / or + tolerance / 2,
//    for the side that lacks one;
//  - budget: no run is left;
//  - no_onset: no bootstrap resample rises, so there is no distribution to
//    sample: the flow is not seen anywhere in the range at this run length.

#include "sim/onset.hpp"

#include <string>
#include <vector>

namespace grainflow::sim {

struct StudySettings {
  double gamma_from = 0, gamma_to = 0;  // the range Gamma_c is looked for in
  double tolerance = 0.02;              // on the band's width
  int seeds = 2;                        // runs at a new point, and added at a measured one
  int runs_per_round = 6;
};

// `runs` more runs at `gamma` (new seeds at a measured one).
struct Placement {
  double gamma = 0;
  int runs = 0;
  friend bool operator==(const Placement&, const Placement&) = default;
};

enum class StudyStop { none, tolerance, budget, no_onset };
const char* to_string(StudyStop);

struct StudyDecision {
  CorrectedOnsetEstimate estimate;
  double band_width = 0;   // p84 - p16, when found
  bool bracketed = false;  // measured points within tolerance of Gamma_c on both sides
  StudyStop stop = StudyStop::none;
  std::string reason;           // why it stops, or what the next round is for
  std::vector<Placement> next;  // empty when it stops
};

// Gamma from gamma_from to gamma_to in `points` equal steps' ends (points >= 2).
std::vector<double> coarse_grid(double gamma_from, double gamma_to, int points);

// runs_left: the runs the budget still allows (the caller converts a
// particle-step budget into runs). The placements never exceed it.
StudyDecision plan_next_round(const std::vector<CorrectedPoint>& points, const StudySettings&, int runs_left,
                              const OnsetOptions& = {});

}  // namespace grainflow::sim
