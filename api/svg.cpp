#include "api/svg.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace grainflow::api {

std::string xml_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default:
        // A control character, even as a character reference, makes an XML
        // 1.0 document ill-formed; tab, newline and carriage return are allowed.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r') break;
        out += c;
    }
  }
  return out;
}

namespace {

// Fixed notation without trailing zeros. std::to_chars, unlike printf, does
// not follow the locale, so a picture is the same in every environment.
std::string num(double v, int decimals = 2) {
  char buf[400];  // the longest fixed double, 309 digits, and the decimals
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
  std::string s(buf, res.ptr);
  if (s.find('.') != std::string::npos) {
    s.erase(s.find_last_not_of('0') + 1);
    if (s.back() == '.') s.pop_back();
  }
  return s == "-0" ? "0" : s;
}

// Three significant digits, for values of any size (the legend's |J|).
std::string sig(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 3);
  return std::string(buf, res.ptr);
}

// The plot area in pixels and the data range it shows.
struct Frame {
  double left, top, width, height;
  Range x, y;
  double px(double v) const { return left + (v - x.lo) / (x.hi - x.lo) * width; }
  double py(double v) const { return top + height - (v - y.lo) / (y.hi - y.lo) * height; }
  double right() const { return left + width; }
  double bottom() const { return top + height; }
};

struct Tick {
  double at;
  std::string label;  // empty for a tick without a label
};

// 1, 2 or 5 times a power of ten, near span / target: ticks people read.
double nice_step(double span, int target) {
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  return (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
}

std::vector<Tick> nice_ticks(Range r, int target) {
  const double step = nice_step(r.hi - r.lo, target);
  const int decimals = std::max(0, -int(std::floor(std::log10(step) + 1e-9)));
  std::vector<Tick> ticks;
  // Multiples of the step rather than a running sum, which drifts.
  for (double k = std::ceil(r.lo / step - 1e-9); k * step <= r.hi + 1e-9 * step; ++k)
    ticks.push_back({k * step, num(k * step, decimals)});
  return ticks;
}

// The smallest of 1, 2, 5, 10, 20, ... times unit whose ticks lie at least
// min_px apart at px_per_unit pixels per data unit.
double label_every(double unit, double px_per_unit, double min_px) {
  for (double m = 1;; m *= 10)
    for (double f : {1.0, 2.0, 5.0})
      if (f * m * unit * px_per_unit >= min_px) return f * m * unit;
}

// The d attribute of a <path>, built by appending: GCC 12 warns falsely
// (-Wrestrict) about "literal" + std::string temporaries.
class PathData {
 public:
  PathData& M(double x, double y) { return add('M', x).add(',', y); }
  PathData& H(double x) { return add('H', x); }
  PathData& V(double y) { return add('V', y); }
  const std::string& str() const { return d_; }

 private:
  PathData& add(char c, double v) {
    d_ += c;
    d_ += num(v);
    return *this;
  }
  std::string d_;
};

class Svg {
 public:
  Svg(double width, double height) {
    out_ += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    out_ += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(width) + "\" height=\"" + num(height) +
            "\" viewBox=\"0 0 " + num(width) + " " + num(height) + "\" font-family=\"sans-serif\" font-size=\"13\">\n";
    out_ +=
        "<style>"
        ".background{fill:#fff}.axis{stroke:#000;fill:none}.tick{stroke:#000}.grid{stroke:#e4e4e4;fill:none}"
        ".cell{stroke:#dde4ee;fill:none}.wall,.bottom{fill:#9a9a9a;stroke:#444}.wall-line{stroke:#444;stroke-width:3}"
        ".particle{fill:#e8e8e8;stroke:#222;stroke-width:0.8}.arrow,.legend-arrow{stroke:#000;stroke-width:1.4}.faint{opacity:0.3}"
        ".surface{stroke:#c0392b;stroke-dasharray:6 4;stroke-width:1.4}.point{fill:#000}.point.second{fill:#fff;stroke:#1f5fa8;stroke-width:1.4}.errorbar{stroke:#000;fill:none}"
        ".fit{stroke:#2c6fbb;fill:none;stroke-width:1.2}.gamma-c{stroke:#c0392b;stroke-width:1.4}"
        ".gamma-c-band{fill:#c0392b;fill-opacity:0.15}.title{font-size:15px;font-weight:bold}"
        ".note{font-size:11px;fill:#444}"
        "</style>\n";
    out_ += "<rect class=\"background\" width=\"" + num(width) + "\" height=\"" + num(height) + "\"/>\n";
  }

  void raw(const std::string& s) { out_ += s; }

  void path(const PathData& d, const std::string& cls) {
    out_ += "<path class=\"" + cls + "\" d=\"";
    out_ += d.str();
    out_ += "\"/>\n";
  }

  // Text content is escaped; attrs are the caller's literal attributes.
  void text(double x, double y, std::string_view content, const std::string& attrs = "") {
    out_ += "<text x=\"" + num(x) + "\" y=\"" + num(y) + "\"" + (attrs.empty() ? "" : " " + attrs) + ">" +
            xml_escape(content) + "</text>\n";
  }

  void line(double x1, double y1, double x2, double y2, const std::string& attrs) {
    out_ += "<line x1=\"" + num(x1) + "\" y1=\"" + num(y1) + "\" x2=\"" + num(x2) + "\" y2=\"" + num(y2) + "\" " +
            attrs + "/>\n";
  }

  void rect(double x, double y, double w, double h, const std::string& attrs) {
    out_ += "<rect x=\"" + num(x) + "\" y=\"" + num(y) + "\" width=\"" + num(std::max(w, 0.0)) + "\" height=\"" +
            num(std::max(h, 0.0)) + "\" " + attrs + "/>\n";
  }

  // Everything drawn until end_clip stays inside the plot area, so a
  // particle or a point off the range cannot cover the axes. The 5 px
  // margin keeps a point that sits on an axis whole.
  void begin_clip(const Frame& f) {
    out_ += "<clipPath id=\"plot-area\"><rect x=\"" + num(f.left - 5) + "\" y=\"" + num(f.top - 5) + "\" width=\"" +
            num(f.width + 10) + "\" height=\"" + num(f.height + 10) +
            "\"/></clipPath>\n<g clip-path=\"url(#plot-area)\">\n";
  }
  void end_clip() { out_ += "</g>\n"; }

  void title(double width, std::string_view t) {
    if (!t.empty()) text(width / 2, 22, t, "class=\"title\" text-anchor=\"middle\"");
  }

  std::string finish() { return out_ + "</svg>\n"; }

 private:
  std::string out_;
};

void x_axis(Svg& svg, const Frame& f, const std::vector<Tick>& ticks, std::string_view label) {
  svg.line(f.left, f.bottom(), f.right(), f.bottom(), "class=\"axis\"");
  for (const Tick& t : ticks) {
    const double x = f.px(t.at);
    svg.line(x, f.bottom(), x, f.bottom() + (t.label.empty() ? 3 : 6), "class=\"tick\"");
    if (!t.label.empty()) svg.text(x, f.bottom() + 19, t.label, "text-anchor=\"middle\"");
  }
  svg.text(f.left + f.width / 2, f.bottom() + 38, label, "class=\"axis-label\" text-anchor=\"middle\"");
}

void y_axis(Svg& svg, const Frame& f, const std::vector<Tick>& ticks, std::string_view label) {
  svg.line(f.left, f.top, f.left, f.bottom(), "class=\"axis\"");
  for (const Tick& t : ticks) {
    const double y = f.py(t.at);
    svg.line(f.left - (t.label.empty() ? 3 : 6), y, f.left, y, "class=\"tick\"");
    if (!t.label.empty()) svg.text(f.left - 9, y + 4, t.label, "text-anchor=\"end\"");
  }
  const double x = f.left - 48, y = f.top + f.height / 2;
  svg.text(x, y, label,
           "class=\"axis-label\" text-anchor=\"middle\" transform=\"rotate(-90 " + num(x) + " " + num(y) + ")\"");
}

// Ticks at every multiple of unit in r, labelled at every `every`.
std::vector<Tick> unit_ticks(Range r, double unit, double every) {
  std::vector<Tick> ticks;
  const int labelled = int(std::lround(every / unit));
  for (long k = long(std::ceil(r.lo / unit - 1e-9)); k * unit <= r.hi + 1e-9 * unit; ++k)
    ticks.push_back({k * unit, k % labelled == 0 ? num(k * unit) : ""});
  return ticks;
}

// YlGnBu's ends and middle (ColorBrewer): every channel falls from stop to stop.
constexpr double psi6_stops[3][3] = {{0xff, 0xff, 0xd9}, {0x41, 0xb6, 0xc4}, {0x08, 0x1d, 0x58}};

}  // namespace

std::string psi6_color(double q) {
  q = std::isfinite(q) ? std::clamp(q, 0.0, 1.0) : 0.0;
  const int k = q < 0.5 ? 0 : 1;
  const double t = (q - 0.5 * k) / 0.5;
  static const char* hex = "0123456789abcdef";
  std::string out = "#";
  for (int c = 0; c < 3; ++c) {
    const int v = int(std::lround(psi6_stops[k][c] + t * (psi6_stops[k + 1][c] - psi6_stops[k][c])));
    out += hex[v / 16];
    out += hex[v % 16];
  }
  return out;
}

std::string snapshot_svg(const SnapshotPicture& p) {
  if (!(p.width > 0 && p.diameter > 0 && std::isfinite(p.width) && std::isfinite(p.diameter)))
    throw std::invalid_argument("snapshot_svg: width and diameter must be positive");
  const std::size_t n = std::min(p.x.size(), p.y.size());
  if ((!p.radius.empty() && p.radius.size() != n) || (!p.psi6.empty() && p.psi6.size() != n))
    throw std::invalid_argument("snapshot_svg: radius and psi6 must have one value per particle");
  const double d = p.diameter, r = d / 2, W = p.width;
  const auto radius = [&](std::size_t i) { return p.radius.empty() ? r : p.radius[i]; };
  Range yr;
  if (p.y_range) {
    yr = *p.y_range;
  } else {
    // Room below the bottom for its slab and above the highest particle.
    double top = p.bottom_y + 4 * d;
    for (std::size_t i = 0; i < n; ++i) top = std::max(top, p.y[i] + radius(i) + d);
    yr = {std::min(p.bottom_y, 0.0) - d, top};
  }
  if (!(yr.hi > yr.lo)) yr.hi = yr.lo + d;

  const Range xr{-d, W + d};
  const double scale = 520 / (xr.hi - xr.lo);  // pixels per unit of length
  const Frame f{70, 40, 520, scale * (yr.hi - yr.lo), xr, yr};
  const bool coloured = !p.psi6.empty();
  const double width = f.right() + (coloured ? 90 : 20);  // the colour bar and its ticks on the right
  Svg svg(width, f.bottom() + 70);
  svg.title(width, p.title);
  svg.begin_clip(f);

  // The measurement cells, d x d in the vessel frame: columns from the left
  // wall, rows from the bottom where it is now.
  PathData cells;
  for (int X = 0; X * d <= W + 1e-9 * d; ++X) cells.M(f.px(X * d), f.py(p.bottom_y)).V(f.top);
  for (int Y = 1; p.bottom_y + Y * d < yr.hi; ++Y) cells.M(f.px(0), f.py(p.bottom_y + Y * d)).H(f.px(W));
  svg.path(cells, "cell");

  // Walls d/2 thick outside the inner faces x = 0 and x = W, moving with the bottom.
  svg.rect(f.px(-r), f.top, scale * r, f.py(p.bottom_y - r) - f.top, "class=\"wall\"");
  svg.rect(f.px(W), f.top, scale * r, f.py(p.bottom_y - r) - f.top, "class=\"wall\"");
  svg.rect(f.px(-r), f.py(p.bottom_y), scale * (W + d), scale * r, "class=\"bottom\"");

  for (std::size_t i = 0; i < n; ++i)
    svg.raw("<circle class=\"particle\" cx=\"" + num(f.px(p.x[i])) + "\" cy=\"" + num(f.py(p.y[i])) + "\" r=\"" +
            num(scale * radius(i)) + "\"" + (coloured ? " fill=\"" + psi6_color(p.psi6[i]) + "\"" : "") + "/>\n");
  svg.end_clip();

  if (coloured) {
    // Bands of a twentieth each, bottom 0 to top 1, beside the plot.
    const double bar_x = f.right() + 14, bar_w = 16, bar_h = std::min(f.height, 240.0), bar_top = f.top;
    for (int k = 0; k < 20; ++k)
      svg.rect(bar_x, bar_top + bar_h * (19 - k) / 20, bar_w, bar_h / 20 + 0.5,
               "class=\"colorbar\" fill=\"" + psi6_color((k + 0.5) / 20) + "\"");
    for (double q : {0.0, 0.5, 1.0}) {
      const double y = bar_top + bar_h * (1 - q);
      svg.line(bar_x + bar_w, y, bar_x + bar_w + 4, y, "class=\"tick\"");
      svg.text(bar_x + bar_w + 7, y + 4, num(q, 1), "");
    }
    svg.text(bar_x, bar_top + bar_h + 18, "|ψ₆,i|", "class=\"axis-label\"");
  }

  const double every = label_every(d, scale, 28);
  x_axis(svg, f, unit_ticks({0, W}, d, every), "x (units of length; cells of d = " + num(d) + " marked)");
  y_axis(svg, f, unit_ticks(yr, d, every), "y (units of length)");
  svg.text(f.right(), f.bottom() + 58, std::to_string(n) + " particles, bottom at y_b = " + num(p.bottom_y, 3),
           "class=\"note\" text-anchor=\"end\"");
  return svg.finish();
}

std::string flow_svg(const FlowPicture& p) {
  if (p.columns < 1 || !(p.cell_size > 0 && p.width > 0 && std::isfinite(p.cell_size) && std::isfinite(p.width)))
    throw std::invalid_argument("flow_svg: columns, cell_size and width must be positive");
  int rows = std::max({p.rows, p.Ybar + 1, 1});
  double J_max = 0;
  for (const FlowCell& c : p.cells) {
    rows = std::max(rows, c.Y + 1);
    J_max = std::max(J_max, std::hypot(c.jx, c.jy));
  }
  const double wall_x = p.width / p.cell_size;  // the right wall, in cells
  const Range xr{0, std::max(double(p.columns), wall_x)}, yr{0, double(rows)};
  const double cell_px = std::clamp(std::min(520 / xr.hi, 560 / yr.hi), 6.0, 60.0);
  const Frame f{70, 40, cell_px * xr.hi, cell_px * yr.hi, xr, yr};
  const double width = f.right() + 130;  // the surface's label on the right
  Svg svg(width, f.bottom() + 105);
  svg.title(width, p.title);

  PathData grid;
  for (int X = 0; X <= p.columns; ++X) grid.M(f.px(X), f.top).V(f.bottom());
  for (int Y = 0; Y <= rows; ++Y) grid.M(f.left, f.py(Y)).H(f.px(p.columns));
  svg.path(grid, "grid");
  svg.line(f.px(0), f.top, f.px(0), f.bottom(), "class=\"wall-line\"");
  svg.line(f.px(wall_x), f.top, f.px(wall_x), f.bottom(), "class=\"wall-line\"");

  // orient="auto" turns the head along each line; the head scales with the
  // stroke, so every arrow has the same head.
  svg.raw(
      "<defs><marker id=\"head\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"5\" markerHeight=\"5\" "
      "orient=\"auto\"><path d=\"M0,0L10,5L0,10z\"/></marker></defs>\n");
  // The largest |J(X,Y)| spans 0.9 of a cell, so arrows never reach into a
  // neighbour; each is centred on its cell.
  const double per_J = J_max > 0 ? 0.9 / J_max : 0;
  int faint = 0;
  for (const FlowCell& c : p.cells) {
    if (c.jx == 0 && c.jy == 0) continue;
    const double cx = c.X + 0.5, cy = c.Y + 0.5, hx = c.jx * per_J / 2, hy = c.jy * per_J / 2;
    svg.line(f.px(cx - hx), f.py(cy - hy), f.px(cx + hx), f.py(cy + hy),
             c.significant ? "class=\"arrow\" marker-end=\"url(#head)\""
                           : "class=\"arrow faint\" marker-end=\"url(#head)\"");
    faint += !c.significant;
  }

  svg.line(f.left, f.py(p.Ybar), f.right(), f.py(p.Ybar), "class=\"surface\"");
  svg.text(f.right() + 8, f.py(p.Ybar) + 4, "static surface", "class=\"note\"");
  svg.text(f.right() + 8, f.py(p.Ybar) + 18, "Ybar = " + std::to_string(p.Ybar), "class=\"note\"");

  // Cell numbers at the centres of the cells.
  std::vector<Tick> xt, yt;
  const double every = label_every(1, cell_px, 18);
  for (int X = 0; X < p.columns; ++X) xt.push_back({X + 0.5, X % int(every) == 0 ? std::to_string(X) : ""});
  for (int Y = 0; Y < rows; ++Y) yt.push_back({Y + 0.5, Y % int(every) == 0 ? std::to_string(Y) : ""});
  x_axis(svg, f, xt, "X (cells of " + num(p.cell_size) + " units of length)");
  y_axis(svg, f, yt, "Y (cells above the bottom)");

  const double ly = f.bottom() + 68;
  if (J_max > 0) {
    svg.line(f.left, ly, f.left + 0.9 * cell_px, ly, "class=\"legend-arrow\" marker-end=\"url(#head)\"");
    svg.text(f.left + 0.9 * cell_px + 8, ly + 4, "|J(X,Y)| = " + sig(J_max) + " cells per period (the largest)",
             "class=\"note\"");
    if (faint > 0)
      svg.text(f.left, ly + 20,
               "faint: " + std::to_string(faint) + " cells whose flow is within 2 standard errors of 0",
               "class=\"note\"");
  } else {
    svg.text(f.left, ly + 4, "no flow: J(X,Y) = 0 in every cell", "class=\"note\"");
  }
  return svg.finish();
}

std::string curve_svg(const CurvePicture& p) {
  std::vector<CurvePoint> pts, second;
  for (const CurvePoint& c : p.points)
    if (c.count > 0) pts.push_back(c);
  for (const CurvePoint& c : p.second)
    if (c.count > 0) second.push_back(c);

  // The range holds every point with its error bar, the band and the fit.
  Range xr{INFINITY, -INFINITY}, yr{0, -INFINITY};
  auto take_x = [&](double x) { xr = {std::min(xr.lo, x), std::max(xr.hi, x)}; };
  auto take_y = [&](double y) { yr = {std::min(yr.lo, y), std::max(yr.hi, y)}; };
  for (const auto* series : {&pts, &second})
    for (const CurvePoint& c : *series) take_x(c.x), take_y(c.mean - c.std), take_y(c.mean + c.std);
  for (const XY& q : p.fit) take_x(q.x), take_y(q.y);
  if (p.gamma_c) take_x(p.gamma_c->low), take_x(p.gamma_c->high), take_x(p.gamma_c->value);
  if (!(xr.hi > xr.lo)) xr = std::isfinite(xr.lo) ? Range{xr.lo - 0.5, xr.lo + 0.5} : Range{0, 1};
  if (!(yr.hi > yr.lo)) yr.hi = yr.lo + 1;
  const double pad = 0.04 * (xr.hi - xr.lo);
  xr = {xr.lo - pad, xr.hi + pad};
  yr.hi += 0.06 * (yr.hi - yr.lo);  // room for the Gamma_c label

  const Frame f{80, 40, 520, 340, xr, yr};
  Svg svg(f.right() + 25, f.bottom() + 80);
  svg.title(f.right() + 25, p.title);

  const std::vector<Tick> xt = nice_ticks(xr, 8), yt = nice_ticks(yr, 6);
  PathData grid;
  for (const Tick& t : yt) grid.M(f.left, f.py(t.at)).H(f.right());
  svg.path(grid, "grid");

  svg.begin_clip(f);
  if (p.gamma_c)
    svg.rect(f.px(p.gamma_c->low), f.top, f.px(p.gamma_c->high) - f.px(p.gamma_c->low), f.height,
             "class=\"gamma-c-band\"");
  if (!p.fit.empty()) {
    std::string points;
    for (const XY& q : p.fit) {
      if (!points.empty()) points += ' ';
      points += num(f.px(q.x));
      points += ',';
      points += num(f.py(q.y));
    }
    svg.raw("<polyline class=\"fit\" points=\"" + points + "\"/>\n");
  }
  if (p.gamma_c) svg.line(f.px(p.gamma_c->value), f.top, f.px(p.gamma_c->value), f.bottom(), "class=\"gamma-c\"");
  for (const auto* series : {&pts, &second}) {
    const bool first = series == &pts;
    // The second series sits a little to the right, so both bars show.
    const double shift = first ? 0 : 4;
    for (const CurvePoint& c : *series) {
      const double x = f.px(c.x) + shift;
      if (p.stderr_bars ? c.std > 0 : c.count >= 2) {
        const double lo = f.py(c.mean - c.std), hi = f.py(c.mean + c.std);
        svg.path(PathData().M(x, lo).V(hi).M(x - 3, lo).H(x + 3).M(x - 3, hi).H(x + 3), "errorbar");
      }
      // The <title> shows the numbers when the pointer rests on the point.
      svg.raw(std::string("<circle class=\"") + (first ? "point" : "point second") + "\" cx=\"" + num(x) + "\" cy=\"" +
              num(f.py(c.mean)) + "\" r=\"3.5\"><title>" +
              xml_escape((first ? "" : p.second_label + " ") + num(c.x, 4) + ": " + sig(c.mean) + " ± " + sig(c.std) +
                         " (" + std::to_string(c.count) + (c.count == 1 ? " seed)" : " seeds)")) +
              "</title></circle>\n");
    }
  }
  svg.end_clip();

  if (p.gamma_c) {
    const Critical& g = *p.gamma_c;
    svg.text(f.px(g.value) + 5, f.top + 14,
             "Γc = " + num(g.value, 3) + " (" + num(g.low, 3) + "–" + num(g.high, 3) + ")" +
                 (p.gamma_c_label.empty() ? "" : ", " + p.gamma_c_label),
             "class=\"note\"");
  }
  x_axis(svg, f, xt, p.x_label);
  y_axis(svg, f, yt, p.y_label);
  svg.text(f.right(), f.bottom() + 62,
           std::string(p.stderr_bars ? "error bars: ±1 standard error of the seed mean"
                                     : "error bars: ±1 standard deviation over seeds") +
               (second.empty() ? "" : "; open: " + p.second_label) + (p.gamma_c ? "; band: 16–84% of Γc" : ""),
           "class=\"note\" text-anchor=\"end\"");
  return svg.finish();
}

}  // namespace grainflow::api
