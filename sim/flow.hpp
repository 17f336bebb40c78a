#pragma once
// The stroboscopic flow measurement (docs/model.md, "Measurement"), as pure
// functions of the cells the particles occupy at the sampling times.
//
// Cells are d x d squares in vessel coordinates: X = floor(x/d),
// Y = floor((y - y_b(t))/d). Cells are clamped to the grid [choice]: a
// particle overlapping a wall counts in the cell beside it, the last column
// absorbs the remainder when W is not a multiple of d, and a particle above
// max_rows counts in the top row.

#include <cstdint>
#include <vector>

namespace grainflow::sim {

inline constexpr int max_rows = 4096;

struct Cell {
  int X, Y;
  bool operator==(const Cell&) const = default;
};

// One sampling time: the cell of each particle, indexed by particle id.
using CellSample = std::vector<Cell>;

Cell cell_of(double x, double y_in_vessel, double d, int columns);

// J(X,Y) on a grid of columns x rows, row-major: index Y * columns + X.
struct FlowField {
  int columns = 0, rows = 0;
  std::vector<double> jx, jy;

  double Jx(int X, int Y) const { return jx[std::size_t(Y * columns + X)]; }
  double Jy(int X, int Y) const { return jy[std::size_t(Y * columns + X)]; }
  bool operator==(const FlowField&) const = default;
};

// Sums the cell-to-cell flow over measured intervals. A particle that moved
// from cell A to cell B adds its displacement in cells to both A and B:
//
//   J(X,Y) = (1/M) sum_n sum_i |n_i(X,Y;t_n) - n_i(X,Y;t_{n-1})|
//                  * (X_i(t_n) - X_i(t_{n-1}), Y_i(t_n) - Y_i(t_{n-1}))
//
// It also keeps the sums over consecutive blocks of intervals, for error
// bars (sim/statistics.hpp). Blocks start one period long; when
// max_flow_blocks of them are complete, neighbours are merged pairwise and
// the block length doubles [choice]. A run of M periods thus keeps between
// max_flow_blocks / 2 and max_flow_blocks complete blocks once M >= 32
// (blocks of 8 periods at M = 400, 64 at M = 3200), and memory stays
// bounded by 65 fields whatever M is.
inline constexpr int max_flow_blocks = 64;

class FlowAccumulator {
 public:
  explicit FlowAccumulator(int columns);
  void add_interval(const CellSample& before, const CellSample& after);
  int intervals() const { return intervals_; }
  // The sums so far, and a start from such sums: a run resumed from a
  // checkpoint goes on adding where it stopped.
  const FlowField& sum() const { return sum_; }
  const std::vector<FlowField>& blocks() const { return blocks_; }  // complete blocks' sums
  const FlowField& open_block() const { return open_; }             // the block being filled
  int block_periods() const { return block_periods_; }
  void restore(FlowField sum, int intervals, std::vector<FlowField> blocks, FlowField open_block, int block_periods);
  // The sum divided by the number of intervals M (zero when M = 0).
  FlowField field() const;

 private:
  FlowField sum_, open_;
  std::vector<FlowField> blocks_;
  int intervals_ = 0, block_periods_ = 1;
};

// J(X,Y) of consecutive samples: M = samples.size() - 1 intervals.
FlowField measure_flow(const std::vector<CellSample>& samples, int columns);

// J = sqrt(sum_{X,Y} |J(X,Y)|^2)
double total_flow(const FlowField&);

// J(Y) = sqrt(sum_X |J(X,Y)|^2), one entry per row.
std::vector<double> row_flow(const FlowField&);

// R^2 = <(Y - <Y>)^2> with weights J(Y) over the rows Y >= Ybar; 0 where the
// weights sum to zero.
double convection_radius(const std::vector<double>& row_flow, int Ybar);

}  // namespace grainflow::sim
