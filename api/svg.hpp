#pragma once
// Pictures in the style of Taguchi's figures, as SVG text
// (docs/pictures.md): a snapshot of the bed (Fig. 2), the flow field as
// arrows (Fig. 3), and a quantity against Gamma with error bars and Gamma_c
// (Figs. 4 and 5b).
//
// Pure functions of small input structs, so that the HTTP layer can fill
// them from the store and the tests from hand. Every text given is XML
// escaped. Elements that a client or test may look for carry a class:
// particle, colorbar, wall, bottom, cell, arrow, legend-arrow, grid, surface, point,
// errorbar, fit, gamma-c, gamma-c-band, title, axis-label, tick.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace grainflow::api {

struct Range {
  double lo = 0, hi = 0;
};

// Members have defaults, so that designated initializers may leave any out.

// Fig. 2: the particles in the vessel at one moment, in the lab frame
// (length units, y up, the bottom's rest position at y = 0).
struct SnapshotPicture {
  double width = 26;             // W, between the inner faces of the side walls
  double diameter = 2;           // d
  double bottom_y = 0;           // y_b at that moment
  std::vector<double> x{}, y{};  // particle centres, same length
  // Each disk's radius d_i / 2, same length as x; empty: d/2 for every disk.
  std::vector<double> radius{};
  // |psi_6,i| in [0, 1] per disk (sim/order.hpp), same length as x: fills
  // the disks by it, with a colour bar; empty: the disks plain.
  std::vector<double> psi6{};
  std::string title{};
  // The vertical extent drawn. A snapshot player passes the same range for
  // every frame so that the frames line up; without it the range is fitted
  // to the bottom and the particles.
  std::optional<Range> y_range{};
};

// One particle per <circle class="particle"> of its own radius, the walls and
// the bottom where it was, the d x d measurement cells (vessel frame, from
// the bottom) faint, and x and y axes in length units ticked every d. With
// psi6, each disk filled by psi6_color and a <rect class="colorbar"> with
// its ticks 0, 0.5, 1. Throws std::invalid_argument unless width and
// diameter are positive, or if radius or psi6 is given with another length
// than x.
// The fill of a disk of |psi_6,i| = q (clamped to [0, 1]) as "#rrggbb": pale
// yellow at 0 (disorder), teal at 0.5, dark blue at 1 (a perfect triangular
// neighbourhood), each channel falling as q grows, so darker is more ordered
// also in grey print.
std::string psi6_color(double q);
std::string snapshot_svg(const SnapshotPicture&);

// J(X,Y) of one cell, in cells per sampling interval (one period).
struct FlowCell {
  int X = 0, Y = 0;
  double jx = 0, jy = 0;
  bool significant = true;  // |J(X,Y)| above 2 standard errors (sim::significant)
};

// Fig. 3: the flow field on the cell grid (vessel frame).
struct FlowPicture {
  int columns = 13, rows = 0;
  double cell_size = 2;           // d, in length units
  std::vector<FlowCell> cells{};  // cells with zero flow may be left out
  int Ybar = 0;                   // floor(h_s / d), the row of the static surface
  double width = 26;              // W, where the right wall is drawn
  std::string title{};
};

// One <line class="arrow"> per cell with non-zero flow (class "arrow faint",
// drawn at 30% opacity, where the flow is not significant), centred on the cell
// and scaled so that the largest |J(X,Y)| spans 0.9 of a cell; the legend
// states that largest |J(X,Y)|. A dashed line marks Y = Ybar; axes X and Y
// count cells. Throws std::invalid_argument unless columns, cell_size and
// width are positive.
std::string flow_svg(const FlowPicture&);

// A value over seeds at one parameter value.
struct CurvePoint {
  double x = 0;
  double mean = 0, std = 0;  // std: sample standard deviation over seeds
  int count = 0;             // seeds; points with 0 are not drawn
};

struct XY {
  double x = 0, y = 0;
};

// An estimate of Gamma_c with its band (e.g. bootstrap 16th-84th percentiles).
struct Critical {
  double value = 0, low = 0, high = 0;
};

// Figs. 4 and 5b: the seed means with +-1 standard deviation error bars.
struct CurvePicture {
  std::string x_label{};  // e.g. "Γ = bω₀²/g"
  std::string y_label{};  // e.g. "J (cells per period)"
  std::vector<CurvePoint> points{};
  // true: a point's std is the standard error of its mean, drawn for every
  // point (one seed included) and so labelled.
  bool stderr_bars = false;
  // A second quantity on the same axes (e.g. J_corrected), open circles.
  std::vector<CurvePoint> second{};
  std::string second_label{};
  std::optional<Critical> gamma_c{};
  std::string gamma_c_label{};  // the method, shown beside the value
  std::vector<XY> fit{};        // an optional model curve, e.g. the hinge fit
  std::string title{};
};

// One <circle class="point"> per drawn point (class "point second" for the
// second series), one <path class="errorbar"> per point with at least 2
// seeds (with stderr_bars, per point with a non-zero error), a <line class="gamma-c"> with its value
// in text and a <rect class="gamma-c-band"> when gamma_c is given, a
// <polyline class="fit"> when fit is, ticked axes. The y axis starts at 0
// unless a value is negative.
std::string curve_svg(const CurvePicture&);

// Text for XML content and attribute values: & < > " ' as entities, and the
// control characters XML 1.0 forbids dropped.
std::string xml_escape(std::string_view);

}  // namespace grainflow::api
