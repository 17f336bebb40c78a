#include "api/formats.hpp"

#include "sim/order.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace grainflow::api {

void append_number(std::string& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  out.append(buf, std::size_t(n));
}

void append_number(std::string& out, std::int64_t v) { out += std::to_string(v); }

const std::vector<FlowColumn>& flow_columns() {
  static const std::vector<FlowColumn> columns = {
      {"jx", &sim::FlowField::jx},
      {"jy", &sim::FlowField::jy},
  };
  return columns;
}

sim::Snapshot with_sizes_and_order(sim::Snapshot s, const sim::Params& params) {
  const std::size_t n = s.x.size();
  if (s.radius.size() != n) s.radius.assign(n, params.diameter / 2);
  if (s.psi6_local.size() != n) {
    sim::BondOrder order = sim::bond_order(s.x, s.y, s.radius);
    s.psi6 = order.psi6;
    s.psi6_global = order.psi6_global;
    s.psi6_local = std::move(order.local);
  }
  return s;
}

void Writer::particles(std::string&, const Frame&) const {
  throw std::logic_error(std::string(suffix()) + " does not hold particles");
}
void Writer::flow(std::string&, const FlowData&) const {
  throw std::logic_error(std::string(suffix()) + " does not hold a flow field");
}
void Writer::table(std::string&, const Table&) const {
  throw std::logic_error(std::string(suffix()) + " does not hold tables");
}

namespace {

// Appends the numbers separated by single spaces and ends the line.
template <typename... T>
void line(std::string& out, T... values) {
  bool first = true;
  ((out += first ? "" : " ", first = false, append_number(out, values)), ...);
  out += '\n';
}

// LAMMPS `dump custom ... id type x y z vx vy vz radius psi6`, frame after
// frame: the header lines exactly as LAMMPS writes them, so read_dump,
// OVITO, VMD and ASE read it; psi6 is |psi_6,i| (sim/order.hpp), a per-atom
// column as a compute's c_ value would be. z = vz = 0 are written because
// ASE 3.22 (Debian's) takes positions and velocities only as three columns
// each. TIMESTEP is the snapshot index n of /snapshots/{n} (0: the settled
// bed); each frame's period and time are in /snapshots. Bounds: the walls
// 0..W in x (ff), the bottom 0 to the highest particle's top in y (ff),
// each widened to every particle's edge, and the largest radius around
// z = 0 (pp) so that a 2D LAMMPS deck accepts it.
class LammpsDump final : public Writer {
 public:
  std::string_view suffix() const override { return "dump"; }
  std::string_view media_type() const override { return "text/plain; charset=utf-8"; }
  bool holds_particles() const override { return true; }
  bool frames_concatenate() const override { return true; }

  void particles(std::string& out, const Frame& f) const override {
    const sim::Snapshot s = with_sizes_and_order(f.snapshot, f.params);
    const std::size_t n = s.x.size();
    const double r_max = n ? *std::max_element(s.radius.begin(), s.radius.end()) : f.params.diameter / 2;
    double xlo = 0, xhi = f.params.width, ylo = 0, yhi = r_max;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = s.radius[i];
      xlo = std::min(xlo, s.x[i] - r);
      xhi = std::max(xhi, s.x[i] + r);
      ylo = std::min(ylo, s.y[i] - s.bottom_y - r);
      yhi = std::max(yhi, s.y[i] - s.bottom_y + r);
    }
    out += "ITEM: TIMESTEP\n";
    line(out, std::int64_t(s.index));
    out += "ITEM: NUMBER OF ATOMS\n";
    line(out, std::int64_t(n));
    out += "ITEM: BOX BOUNDS ff ff pp\n";
    line(out, xlo, xhi);
    line(out, ylo, yhi);
    line(out, -r_max, r_max);
    out += "ITEM: ATOMS id type x y z vx vy vz radius psi6\n";
    for (std::size_t i = 0; i < n; ++i) {
      append_number(out, std::int64_t(i + 1));
      out += " 1 ";
      line(out, s.x[i], s.y[i] - s.bottom_y, 0.0, s.vx[i], s.vy[i], 0.0, s.radius[i], s.psi6_local[i]);
    }
  }
};

// Legacy VTK (ASCII, version 3.0), which ParaView, VisIt and OVITO read: the
// particles as POLYDATA vertices with radius (SCALARS), |psi_6,i| (a FIELD
// array psi6) and velocity point data; the flow field as STRUCTURED_POINTS at the cell centres, spacing d,
// with J as VECTORS (ParaView's Glyph filter draws the arrows of the paper's
// Fig. 3).
class LegacyVtk final : public Writer {
 public:
  std::string_view suffix() const override { return "vtk"; }
  std::string_view media_type() const override { return "text/plain; charset=utf-8"; }
  bool holds_particles() const override { return true; }
  bool holds_flow() const override { return true; }

  void particles(std::string& out, const Frame& f) const override {
    const sim::Snapshot s = with_sizes_and_order(f.snapshot, f.params);
    const std::int64_t n = std::int64_t(s.x.size());
    header(out, "grainflow snapshot " + std::to_string(s.index) + ", period " + std::to_string(s.period) +
                    ", t = " + number(s.time) + ", y above the bottom y_b = " + number(s.bottom_y));
    out += "DATASET POLYDATA\nPOINTS " + std::to_string(n) + " double\n";
    for (std::int64_t i = 0; i < n; ++i) line(out, s.x[std::size_t(i)], s.y[std::size_t(i)] - s.bottom_y, 0.0);
    out += "VERTICES " + std::to_string(n) + " " + std::to_string(2 * n) + "\n";
    for (std::int64_t i = 0; i < n; ++i) line(out, std::int64_t(1), i);
    out += "POINT_DATA " + std::to_string(n) + "\nSCALARS radius double 1\nLOOKUP_TABLE default\n";
    for (double r : s.radius) line(out, r);
    // A second SCALARS is skipped by readers unless asked to read all
    // (vtkDataReader::ReadAllScalarsOn); a FIELD array is read by every one.
    out += "FIELD FieldData 1\npsi6 1 " + std::to_string(n) + " double\n";
    for (double q : s.psi6_local) line(out, q);
    out += "VECTORS velocity double\n";
    for (std::int64_t i = 0; i < n; ++i) line(out, s.vx[std::size_t(i)], s.vy[std::size_t(i)], 0.0);
  }

  void flow(std::string& out, const FlowData& f) const override {
    const double d = f.params.diameter;
    const sim::FlowField& J = f.field;
    header(out, "grainflow flow field J(X,Y) in cells per period, cells of size d = " + number(d) +
                    " from the left wall and the bottom");
    out += "DATASET STRUCTURED_POINTS\n";
    out += "DIMENSIONS " + std::to_string(J.columns) + " " + std::to_string(J.rows) + " 1\n";
    out += "ORIGIN ";
    line(out, d / 2, d / 2, 0.0);
    out += "SPACING ";
    line(out, d, d, d);
    out += "POINT_DATA " + std::to_string(std::int64_t(J.columns) * J.rows) + "\nVECTORS J double\n";
    for (int Y = 0; Y < J.rows; ++Y)
      for (int X = 0; X < J.columns; ++X) line(out, J.Jx(X, Y), J.Jy(X, Y), 0.0);
  }

 private:
  static std::string number(double v) {
    std::string s;
    append_number(s, v);
    return s;
  }
  static void header(std::string& out, const std::string& title) {
    out += "# vtk DataFile Version 3.0\n";
    out += title.substr(0, 255);  // the format's limit
    out += "\nASCII\n";
  }
};

// RFC 4180 CSV with a header row and no index column.
class Csv final : public Writer {
 public:
  std::string_view suffix() const override { return "csv"; }
  std::string_view media_type() const override { return "text/csv; charset=utf-8"; }
  bool holds_particles() const override { return true; }
  bool holds_flow() const override { return true; }
  bool holds_tables() const override { return true; }

  void particles(std::string& out, const Frame& f) const override {
    const sim::Snapshot s = with_sizes_and_order(f.snapshot, f.params);
    out += "id,x,y,vx,vy,radius,psi6\n";
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      append_number(out, std::int64_t(i + 1));
      for (double v : {s.x[i], s.y[i], s.vx[i], s.vy[i], s.radius[i], s.psi6_local[i]}) {
        out += ',';
        append_number(out, v);
      }
      out += '\n';
    }
  }

  void flow(std::string& out, const FlowData& f) const override {
    const sim::FlowField& J = f.field;
    const bool with_errors =
        f.errors && f.errors->jx_stderr.size() == J.jx.size() && f.errors->jy_stderr.size() == J.jy.size();
    out += "X,Y";
    for (const FlowColumn& c : flow_columns()) out += std::string(",") + c.name;
    if (with_errors) out += ",jx_stderr,jy_stderr";
    out += '\n';
    for (int Y = 0; Y < J.rows; ++Y)
      for (int X = 0; X < J.columns; ++X) {
        out += std::to_string(X) + ',' + std::to_string(Y);
        const std::size_t cell = std::size_t(Y) * std::size_t(J.columns) + std::size_t(X);
        for (const FlowColumn& c : flow_columns()) {
          out += ',';
          append_number(out, (J.*c.values)[cell]);
        }
        if (with_errors)
          for (const std::vector<double>* e : {&f.errors->jx_stderr, &f.errors->jy_stderr}) {
            out += ',';
            append_number(out, (*e)[cell]);
          }
        out += '\n';
      }
  }

  void table(std::string& out, const Table& t) const override {
    for (std::size_t i = 0; i < t.columns.size(); ++i) {
      if (i) out += ',';
      text(out, t.columns[i]);
    }
    out += '\n';
    for (const std::vector<Cell>& row : t.rows) {
      for (std::size_t i = 0; i < row.size(); ++i) {
        if (i) out += ',';
        std::visit(
            [&](const auto& v) {
              using T = std::decay_t<decltype(v)>;
              if constexpr (std::is_same_v<T, std::string>) text(out, v);
              else if constexpr (!std::is_same_v<T, std::monostate>) append_number(out, v);
            },
            row[i]);
      }
      out += '\n';
    }
  }

 private:
  static void text(std::string& out, const std::string& s) {
    if (s.find_first_of(",\"\r\n") == std::string::npos) {
      out += s;
      return;
    }
    out += '"';
    for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
    out += '"';
  }
};

}  // namespace

const Writer* find_writer(std::string_view suffix) {
  static const LammpsDump dump;
  static const LegacyVtk vtk;
  static const Csv csv;
  for (const Writer* w : std::initializer_list<const Writer*>{&dump, &vtk, &csv})
    if (w->suffix() == suffix) return w;
  return nullptr;
}

}  // namespace grainflow::api
