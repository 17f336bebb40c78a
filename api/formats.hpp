#pragma once
// The file formats DEM users open directly (OVITO, ParaView, VMD, ASE,
// LAMMPS, pandas, gnuplot), one writer per format behind one interface, as
// LAMMPS's dump styles are. Writers are fed the run's typed data, never JSON.
//
// Frames and units, the same in every format:
// - lengths in particle diameters d' = d/d (the model's units: d, m = 1, g = 1);
// - particle id = index in the JSON arrays + 1 (LAMMPS atom ids start at 1);
// - LAMMPS dump and VTK positions are in the vessel frame: x from the left
//   wall, y - y_b(t) above the bottom; velocities are the lab-frame ones of
//   the JSON. At the samples t_n = 3T/4 + nT the bottom is at y_b = 0 (to
//   rounding), so only the settled frame (y_b = b) moves visibly.
// - CSV holds the JSON's own numbers (lab frame), so it reads back equal.
// - every particle format has each disk's radius d_i/2 and its |psi_6,i|
//   (sim/order.hpp) as a column "radius" and "psi6".
// Every double is printed with %.17g, which reads back to the same double.

#include "api/json_codec.hpp"
#include "sim/flow.hpp"
#include "sim/params.hpp"
#include "sim/run.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace grainflow::api {

// One frame of particles.
struct Frame {
  const sim::Params& params;      // W and d
  const sim::Snapshot& snapshot;  // by particle index
};

// The snapshot with what a writer draws filled in where it is missing: the
// radius d/2 of every disk, and psi6, psi6_global, psi6_local by
// sim::bond_order of x, y, radius.
sim::Snapshot with_sizes_and_order(sim::Snapshot, const sim::Params&);

// J(X,Y) per cell, the cells d wide.
struct FlowData {
  const sim::Params& params;
  const sim::FlowField& field;
  const FlowErrors* errors = nullptr;  // per-cell standard errors, when the run has them
};

// A table of rows, one column per name; an empty cell reads as NaN in pandas.
using Cell = std::variant<std::monostate, std::int64_t, double, std::string>;
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<Cell>> rows;
};

class Writer {
 public:
  virtual ~Writer() = default;
  virtual std::string_view suffix() const = 0;      // "dump": the path's file suffix
  virtual std::string_view media_type() const = 0;  // Content-Type
  // Which kinds of data the format holds. Each write appends to `out`; a
  // trajectory is particles() of every frame in order where
  // frames_concatenate() (one file per frame otherwise).
  virtual bool holds_particles() const { return false; }
  virtual bool holds_flow() const { return false; }
  virtual bool holds_tables() const { return false; }
  virtual bool frames_concatenate() const { return false; }
  // Throw std::logic_error unless the format holds that kind.
  virtual void particles(std::string& out, const Frame&) const;
  virtual void flow(std::string& out, const FlowData&) const;
  virtual void table(std::string& out, const Table&) const;
};

// "dump", "vtk", "csv"; nullptr for any other suffix.
const Writer* find_writer(std::string_view suffix);

// The cells as written: X, Y, then one column per per-cell array of the
// flow field (jx, jy), then the standard errors jx_stderr, jy_stderr where
// FlowData has them.
struct FlowColumn {
  const char* name;
  std::vector<double> sim::FlowField::*values;
};
const std::vector<FlowColumn>& flow_columns();

// %.17g: 17 significant digits, enough for strtod to read every double
// back to itself.
void append_number(std::string& out, double);
void append_number(std::string& out, std::int64_t);

}  // namespace grainflow::api
