// The SVG pictures (api/svg.hpp): well-formed XML with the expected
// elements, checked by a minimal XML reader below.

#include "api/svg.hpp"
#include "support.hpp"
#include "svg_arrows.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <array>

#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

using namespace grainflow::api;
namespace test = grainflow::test;

namespace {

struct Element {
  std::string name;
  std::map<std::string, std::string> attrs;  // values as written, entities unresolved
};

// Enough of XML 1.0 for generated SVG: a prolog, comments, elements with
// quoted attributes, text. Throws std::runtime_error on unbalanced or
// mismatched tags, a raw '<' or '&' in text or attributes, an unknown
// entity, a duplicate attribute, or anything but a single root element.
std::vector<Element> parse_xml(const std::string& s) {
  std::vector<Element> elements;
  std::vector<std::string> open;
  int roots = 0;
  std::size_t i = 0;
  auto fail = [&](const std::string& why) { throw std::runtime_error(why + " at offset " + std::to_string(i)); };
  auto check_text = [&](std::size_t from, std::size_t to) {
    for (std::size_t k = from; k < to; ++k) {
      if (s[k] == '<') fail("raw '<'");
      if (s[k] != '&') continue;
      const std::size_t semi = s.find(';', k);
      if (semi == std::string::npos || semi > to) fail("unterminated entity");
      const std::string ent = s.substr(k + 1, semi - k - 1);
      const bool known = ent == "amp" || ent == "lt" || ent == "gt" || ent == "quot" || ent == "apos" ||
                         (ent.size() > 1 && ent[0] == '#');
      if (!known) fail("unknown entity &" + ent + ";");
    }
  };
  auto is_name = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == ':' || c == '.';
  };

  if (s.rfind("<?xml", 0) == 0) i = s.find("?>") + 2;
  while (i < s.size()) {
    const std::size_t lt = s.find('<', i);
    const std::size_t text_end = lt == std::string::npos ? s.size() : lt;
    check_text(i, text_end);
    if (open.empty() && s.find_first_not_of(" \t\r\n", i) < text_end) fail("text outside the root");
    if (lt == std::string::npos) break;
    i = lt;
    if (s.compare(i, 4, "<!--") == 0) {
      i = s.find("-->", i);
      if (i == std::string::npos) fail("unterminated comment");
      i += 3;
      continue;
    }
    if (s.compare(i, 2, "</") == 0) {
      std::size_t k = i + 2;
      while (k < s.size() && is_name(s[k])) ++k;
      const std::string name = s.substr(i + 2, k - i - 2);
      if (open.empty() || open.back() != name) fail("mismatched </" + name + ">");
      open.pop_back();
      if (k >= s.size() || s[k] != '>') fail("bad end tag");
      i = k + 1;
      continue;
    }
    std::size_t k = i + 1;
    while (k < s.size() && is_name(s[k])) ++k;
    Element e{s.substr(i + 1, k - i - 1), {}};
    if (e.name.empty()) fail("empty tag name");
    if (open.empty() && ++roots > 1) fail("second root");
    for (;;) {
      while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
      if (k >= s.size()) fail("unterminated tag");
      if (s[k] == '>' || s.compare(k, 2, "/>") == 0) break;
      const std::size_t name_start = k;
      while (k < s.size() && is_name(s[k])) ++k;
      const std::string attr = s.substr(name_start, k - name_start);
      if (attr.empty() || k + 1 >= s.size() || s[k] != '=' || (s[k + 1] != '"' && s[k + 1] != '\''))
        fail("bad attribute");
      const std::size_t close = s.find(s[k + 1], k + 2);
      if (close == std::string::npos) fail("unterminated attribute");
      check_text(k + 2, close);
      if (!e.attrs.emplace(attr, s.substr(k + 2, close - k - 2)).second) fail("duplicate attribute " + attr);
      k = close + 1;
    }
    const bool self_closing = s[k] == '/';
    i = k + (self_closing ? 2 : 1);
    if (!self_closing) open.push_back(e.name);
    elements.push_back(std::move(e));
  }
  if (!open.empty()) fail("unclosed <" + open.back() + ">");
  if (roots != 1) fail("no root");
  return elements;
}

int count(const std::vector<Element>& elements, const std::string& name, const std::string& cls) {
  int n = 0;
  for (const Element& e : elements) {
    const auto it = e.attrs.find("class");
    n += e.name == name && it != e.attrs.end() && it->second == cls;
  }
  return n;
}

int count_class(const std::vector<Element>& elements, const std::string& cls) {
  int n = 0;
  for (const Element& e : elements) {
    const auto it = e.attrs.find("class");
    n += it != e.attrs.end() && it->second == cls;
  }
  return n;
}

}  // namespace

TEST_CASE("the XML checker rejects what is not well-formed") {
  CHECK_NOTHROW(parse_xml("<?xml version=\"1.0\"?>\n<a x=\"1\"><b/><!-- c --><c>t &amp; u</c></a>\n"));
  CHECK_THROWS(parse_xml("<a><b></a></b>"));
  CHECK_THROWS(parse_xml("<a><b></a>"));
  CHECK_THROWS(parse_xml("<a>x < y</a>"));
  CHECK_THROWS(parse_xml("<a>R&D</a>"));
  CHECK_THROWS(parse_xml("<a t=\"<\"/>"));
  CHECK_THROWS(parse_xml("<a x=\"1\" x=\"2\"/>"));
  CHECK_THROWS(parse_xml("<a/><b/>"));
}

TEST_CASE("xml_escape turns markup into entities and drops forbidden control characters") {
  CHECK(xml_escape("a<b & \"c\" 'd'>") == "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;");
  CHECK(xml_escape(std::string("x\x01y\tz")) == "xy\tz");
  CHECK(xml_escape("Γ") == "Γ");  // UTF-8 passes through
}

TEST_CASE("a snapshot has one circle per particle, the walls and the bottom, and an escaped title") {
  SnapshotPicture p{.width = 26, .diameter = 2, .bottom_y = 0.55, .x = {}, .y = {}, .title = "Γ = 1.44 <&> t"};
  for (int i = 0; i < 100; ++i) {  // 13 columns of 2 on a lattice, like a settled bed
    p.x.push_back(1 + 2 * (i % 13));
    p.y.push_back(p.bottom_y + 1 + 2 * (i / 13));
  }
  const std::string svg = snapshot_svg(p);
  const auto el = parse_xml(svg);
  CHECK(el.front().name == "svg");
  CHECK(count(el, "circle", "particle") == 100);
  CHECK(count(el, "rect", "wall") == 2);
  CHECK(count(el, "rect", "bottom") == 1);
  CHECK(count(el, "path", "cell") == 1);
  CHECK(svg.find("Γ = 1.44 &lt;&amp;&gt; t") != std::string::npos);
  CHECK(svg.find("<&>") == std::string::npos);
}

TEST_CASE("a snapshot with a fixed y range and no particles is still a picture") {
  const auto el = parse_xml(snapshot_svg(
      {.width = 26, .diameter = 2, .bottom_y = -1.1, .x = {}, .y = {}, .title = "", .y_range = Range{-3, 30}}));
  CHECK(count_class(el, "particle") == 0);
  CHECK(count(el, "rect", "bottom") == 1);
}

TEST_CASE("a flow picture has exactly one arrow per non-zero cell, the surface and the scale") {
  FlowPicture p{.columns = 13, .rows = 8, .cell_size = 2, .cells = {}, .Ybar = 5, .width = 26, .title = "Γ = 1.44"};
  int non_zero = 0;
  for (int Y = 0; Y < 8; ++Y)
    for (int X = 0; X < 13; ++X) {
      // Two rolls, up in the centre, down at the walls; every third cell still.
      const bool still = (X + Y) % 3 == 0;
      const double jy = still ? 0 : (X == 0 || X == 12 ? -0.2 : 0.1 * (6 - std::abs(X - 6)) / 6);
      const double jx = still ? 0 : 0.01 * (X - 6);
      non_zero += jx != 0 || jy != 0;
      p.cells.push_back({X, Y, jx, jy});
    }
  REQUIRE(non_zero > 0);
  const std::string svg = flow_svg(p);
  const auto el = parse_xml(svg);
  CHECK(count_class(el, "arrow") == non_zero);
  std::vector<test::ArrowCell> drawn;
  for (const FlowCell& c : p.cells)
    if (c.jx != 0 || c.jy != 0) drawn.push_back({c.X, c.Y, c.jx, c.jy});
  test::check_flow_arrows(svg, drawn, 13, 13, 5);
  CHECK(count(el, "line", "surface") == 1);
  CHECK(count(el, "line", "legend-arrow") == 1);
  CHECK(count(el, "path", "grid") == 1);
  // The largest |J| is the walls' 0.2 with jx = -0.06 or 0.06: hypot = 0.209.
  CHECK(svg.find("|J(X,Y)| = 0.209 cells per period") != std::string::npos);
  CHECK(svg.find("Ybar = 5") != std::string::npos);
}

TEST_CASE("a flow picture draws the arrows that are not significant faint, and counts them") {
  const std::string svg = flow_svg({.columns = 3,
                                    .rows = 1,
                                    .cell_size = 2,
                                    .cells = {{0, 0, 0.5, 0, true}, {1, 0, 0.01, 0, false}, {2, 0, 0, 0.02, false}},
                                    .Ybar = 0,
                                    .width = 6,
                                    .title = ""});
  const auto el = parse_xml(svg);
  CHECK(count(el, "line", "arrow") == 1);
  CHECK(count(el, "line", "arrow faint") == 2);
  CHECK(svg.find("faint: 2 cells whose flow is within 2 standard errors of 0") != std::string::npos);
}

TEST_CASE("a flow picture without flow has no arrows and says so") {
  const std::string svg = flow_svg(
      {.columns = 13, .rows = 6, .cell_size = 2, .cells = {{0, 0, 0, 0}}, .Ybar = 4, .width = 26, .title = ""});
  const auto el = parse_xml(svg);
  CHECK(count_class(el, "arrow") == 0);
  CHECK(count_class(el, "legend-arrow") == 0);
  CHECK(svg.find("no flow") != std::string::npos);
}

TEST_CASE("a curve has one point per data point, error bars where there is a spread, and Gamma_c") {
  CurvePicture p{.x_label = "Γ = bω₀²/g",
                 .y_label = "J (cells per period)",
                 .points = {},
                 .gamma_c = Critical{1.1, 1.05, 1.16},
                 .fit = {{0.3, 0.05}, {1.1, 0.05}, {3.0, 1.95}},
                 .title = "J against Γ: a < b & c"};
  for (int k = 0; k < 28; ++k) {
    const double g = 0.3 + 0.1 * k;
    p.points.push_back({g, 0.05 + std::max(0.0, g - 1.1), 0.02, k == 0 ? 1 : 5});  // the first has one seed
  }
  p.points.push_back({3.1, 0, 0, 0});  // no data: not drawn
  const std::string svg = curve_svg(p);
  const auto el = parse_xml(svg);
  CHECK(count(el, "circle", "point") == 28);
  CHECK(count(el, "path", "errorbar") == 27);
  CHECK(count(el, "line", "gamma-c") == 1);
  CHECK(count(el, "rect", "gamma-c-band") == 1);
  CHECK(count(el, "polyline", "fit") == 1);
  CHECK(svg.find("Γc = 1.1 (1.05–1.16)") != std::string::npos);
  CHECK(svg.find("J against Γ: a &lt; b &amp; c") != std::string::npos);
  CHECK(count(el, "line", "tick") > 5);
}

TEST_CASE("a curve without Gamma_c has no Gamma_c marks") {
  const auto el = parse_xml(curve_svg({.x_label = "Γ",
                                       .y_label = "R",
                                       .points = {{1, 0.5, 0.1, 3}, {2, 1.5, 0.2, 3}},
                                       .gamma_c = std::nullopt,
                                       .fit = {},
                                       .title = ""}));
  CHECK(count(el, "circle", "point") == 2);
  CHECK(count_class(el, "gamma-c") == 0);
  CHECK(count_class(el, "gamma-c-band") == 0);
  CHECK(count_class(el, "fit") == 0);
}

TEST_CASE("a flow arrow starts behind its cell's centre and points along (jx, jy), y up") {
  // jx = 0.3 right, jy = -0.4 down in cell (3, 1); a smaller arrow up and
  // left in (10, 6). In SVG y grows downwards: the first arrow's y2 > y1.
  const std::vector<FlowCell> cells = {{3, 1, 0.3, -0.4}, {10, 6, -0.05, 0.1}};
  const std::string svg =
      flow_svg({.columns = 13, .rows = 8, .cell_size = 2, .cells = cells, .Ybar = 5, .width = 26, .title = ""});
  const auto arrows = test::svg_lines(svg, "arrow");
  REQUIRE(arrows.size() == 2);
  CHECK(arrows[0].x2 > arrows[0].x1);
  CHECK(arrows[0].y2 > arrows[0].y1);
  CHECK(arrows[1].x2 < arrows[1].x1);
  CHECK(arrows[1].y2 < arrows[1].y1);
  // Lengths in the ratio of |J|: 0.5 against 0.112.
  const double l0 = std::hypot(arrows[0].x2 - arrows[0].x1, arrows[0].y2 - arrows[0].y1);
  const double l1 = std::hypot(arrows[1].x2 - arrows[1].x1, arrows[1].y2 - arrows[1].y1);
  // Coordinates have 2 decimals: 0.014 px of the 8 px arrow, 2e-3 of its length.
  CHECK(l1 / l0 == test::relative(std::hypot(0.05, 0.1) / 0.5, 3e-3));
  // The second is right of and above the first: column 10 against 3, row 6 against 1.
  CHECK((arrows[1].x1 + arrows[1].x2) / 2 > (arrows[0].x1 + arrows[0].x2) / 2);
  CHECK((arrows[1].y1 + arrows[1].y2) / 2 < (arrows[0].y1 + arrows[0].y2) / 2);
  test::check_flow_arrows(svg, {{3, 1, 0.3, -0.4}, {10, 6, -0.05, 0.1}}, 13, 13, 5);
}

TEST_CASE("a snapshot draws each particle where it is, with radius d/2, between the walls and above the bottom") {
  // The picture's scale and origin from its own walls: the left wall is the
  // d/2 wide rect ending at x = 0, the bottom the rect whose top edge is y_b.
  const SnapshotPicture s{
      .width = 26, .diameter = 2, .bottom_y = 0.5, .x = {1, 25, 13}, .y = {1.5, 6, 20}, .title = ""};
  const auto el = parse_xml(snapshot_svg(s));
  auto attr = [](const Element& e, const char* name) { return std::stod(e.attrs.at(name)); };
  const Element* left_wall = nullptr;
  const Element* bottom = nullptr;
  std::vector<const Element*> circles;
  for (const Element& e : el) {
    const auto cls = e.attrs.find("class");
    if (cls == e.attrs.end()) continue;
    if (cls->second == "wall" && !left_wall) left_wall = &e;
    if (cls->second == "bottom") bottom = &e;
    if (cls->second == "particle") circles.push_back(&e);
  }
  REQUIRE(left_wall);
  REQUIRE(bottom);
  REQUIRE(circles.size() == 3);
  const double scale = attr(*left_wall, "width") / 1.0;  // px per unit of length; the wall is d/2 = 1 wide
  const double x0 = attr(*left_wall, "x") + attr(*left_wall, "width"), y_bottom = attr(*bottom, "y");
  for (std::size_t i = 0; i < 3; ++i) {
    CAPTURE(i);
    // 2-decimal coordinates, and the scale read from a 2-decimal width:
    // 0.005 px per unit of length, over at most 26 units.
    const double tol = 0.01 + 0.005 * 26;
    CHECK(std::abs(attr(*circles[i], "cx") - (x0 + scale * s.x[i])) < tol);
    CHECK(std::abs(attr(*circles[i], "cy") - (y_bottom - scale * (s.y[i] - s.bottom_y))) < tol);
    CHECK(std::abs(attr(*circles[i], "r") - scale * 1.0) < 0.011);
  }
}

TEST_CASE("a snapshot draws each disk with its own radius") {
  const SnapshotPicture s{.width = 26, .diameter = 2, .x = {3, 10, 18}, .y = {1, 1.5, 2}, .radius = {0.8, 1, 1.3}};
  const auto el = parse_xml(snapshot_svg(s));
  std::vector<double> r;
  double wall_px = 0;  // the left wall, d/2 = 1 wide
  for (const Element& e : el) {
    const auto cls = e.attrs.find("class");
    if (cls == e.attrs.end()) continue;
    if (cls->second == "particle") r.push_back(std::stod(e.attrs.at("r")));
    if (cls->second == "wall" && wall_px == 0) wall_px = std::stod(e.attrs.at("width"));
  }
  REQUIRE(r.size() == 3);
  CHECK(count_class(el, "colorbar") == 0);  // no psi6, no colour bar
  for (std::size_t i = 0; i < 3; ++i) {
    CAPTURE(i);
    // 2-decimal radius and wall width: 0.005 px each, the wall's times 1.3.
    CHECK(std::abs(r[i] - wall_px * s.radius[i]) < 0.005 + 0.005 * 1.3 + 1e-9);
  }
}

TEST_CASE("a snapshot coloured by psi6 fills darker the more ordered a disk is, with a colour bar") {
  const std::vector<double> q = {0.9, 0, 0.5, 1, 0.25};
  const SnapshotPicture s{
      .width = 26, .diameter = 2, .x = {2, 6, 10, 14, 18}, .y = {1, 1, 1, 1, 1}, .psi6 = q, .title = "order"};
  const auto el = parse_xml(snapshot_svg(s));
  const auto channels = [](const std::string& hex) {
    REQUIRE(hex.size() == 7);
    return std::array<int, 3>{std::stoi(hex.substr(1, 2), nullptr, 16), std::stoi(hex.substr(3, 2), nullptr, 16),
                              std::stoi(hex.substr(5, 2), nullptr, 16)};
  };
  std::vector<std::pair<double, std::array<int, 3>>> fills;
  std::size_t i = 0;
  for (const Element& e : el)
    if (e.attrs.count("class") && e.attrs.at("class") == "particle")
      fills.push_back({q.at(i++), channels(e.attrs.at("fill"))});
  REQUIRE(fills.size() == q.size());
  std::sort(fills.begin(), fills.end());
  // Every channel falls strictly as |psi_6,i| grows (the stops fall by >= 0x15 per half).
  for (std::size_t k = 1; k < fills.size(); ++k)
    for (int c = 0; c < 3; ++c) CHECK(fills[k].second[c] < fills[k - 1].second[c]);
  CHECK(psi6_color(0) == "#ffffd9");
  CHECK(psi6_color(1) == "#081d58");
  CHECK(psi6_color(2) == psi6_color(1));  // clamped
  CHECK(count_class(el, "colorbar") == 20);
  CHECK_THROWS_AS(snapshot_svg({.x = {1, 2}, .y = {1, 1}, .psi6 = {0.5}}), std::invalid_argument);
  CHECK_THROWS_AS(snapshot_svg({.x = {1, 2}, .y = {1, 1}, .radius = {0.5}}), std::invalid_argument);
}

TEST_CASE("a vessel or a grid without size is refused rather than drawn") {
  CHECK_THROWS_AS(snapshot_svg({.width = 26, .diameter = 0}), std::invalid_argument);
  CHECK_THROWS_AS(flow_svg({.columns = 0}), std::invalid_argument);
  CHECK_THROWS_AS(flow_svg({.columns = 13, .cell_size = -2}), std::invalid_argument);
}
