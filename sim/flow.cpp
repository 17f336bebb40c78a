#include "sim/flow.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace grainflow::sim {

Cell cell_of(double x, double y_in_vessel, double d, int columns) {
  const double X = std::floor(x / d), Y = std::floor(y_in_vessel / d);
  return {int(std::clamp(X, 0.0, double(columns - 1))), int(std::clamp(Y, 0.0, double(max_rows - 1)))};
}

namespace {

// To exactly the rows needed: resize alone would double the capacity, and a
// field is columns x rows doubles, at N = 100,000 megabytes each
// (docs/performance.md, memory).
void grow(FlowField& f, int rows) {
  if (rows <= f.rows) return;
  f.rows = rows;
  for (std::vector<double>* j : {&f.jx, &f.jy}) {
    j->reserve(std::size_t(f.rows * f.columns));
    j->resize(std::size_t(f.rows * f.columns), 0.0);
  }
}

void add(FlowField& f, const Cell& c, int dX, int dY) {
  grow(f, c.Y + 1);
  const std::size_t k = std::size_t(c.Y * f.columns + c.X);
  f.jx[k] += dX;
  f.jy[k] += dY;
}

void add(FlowField& to, const FlowField& from) {
  grow(to, from.rows);
  for (std::size_t k = 0; k < from.jx.size(); ++k) {
    to.jx[k] += from.jx[k];
    to.jy[k] += from.jy[k];
  }
}

}  // namespace

FlowAccumulator::FlowAccumulator(int columns) { sum_.columns = open_.columns = columns; }

void FlowAccumulator::add_interval(const CellSample& before, const CellSample& after) {
  for (std::size_t i = 0; i < before.size(); ++i) {
    const Cell a = before[i], b = after[i];
    if (a == b) continue;  // |n_i(t_n) - n_i(t_{n-1})| = 0 in every cell
    const int dX = b.X - a.X, dY = b.Y - a.Y;
    for (FlowField* f : {&sum_, &open_}) {
      add(*f, a, dX, dY);
      add(*f, b, dX, dY);
    }
  }
  ++intervals_;
  if (intervals_ - int(blocks_.size()) * block_periods_ < block_periods_) return;
  blocks_.push_back(std::move(open_));
  open_ = FlowField{sum_.columns, 0, {}, {}};
  if (int(blocks_.size()) < max_flow_blocks) return;
  for (std::size_t i = 0; i < blocks_.size() / 2; ++i) {
    if (i > 0) blocks_[i] = std::move(blocks_[2 * i]);  // no self-move at i = 0
    add(blocks_[i], blocks_[2 * i + 1]);
  }
  blocks_.resize(blocks_.size() / 2);
  block_periods_ *= 2;
}

void FlowAccumulator::restore(FlowField sum, int intervals, std::vector<FlowField> blocks, FlowField open_block,
                              int block_periods) {
  sum_ = std::move(sum);
  intervals_ = intervals;
  blocks_ = std::move(blocks);
  open_ = std::move(open_block);
  block_periods_ = block_periods;
}

FlowField FlowAccumulator::field() const {
  FlowField f = sum_;
  if (intervals_ > 0) {
    for (double& v : f.jx) v /= intervals_;
    for (double& v : f.jy) v /= intervals_;
  }
  return f;
}

FlowField measure_flow(const std::vector<CellSample>& samples, int columns) {
  FlowAccumulator acc(columns);
  for (std::size_t n = 1; n < samples.size(); ++n) acc.add_interval(samples[n - 1], samples[n]);
  return acc.field();
}

double total_flow(const FlowField& f) {
  double s = 0;
  for (std::size_t k = 0; k < f.jx.size(); ++k) s += f.jx[k] * f.jx[k] + f.jy[k] * f.jy[k];
  return std::sqrt(s);
}

std::vector<double> row_flow(const FlowField& f) {
  std::vector<double> rows(std::size_t(f.rows), 0.0);
  for (int Y = 0; Y < f.rows; ++Y) {
    double s = 0;
    for (int X = 0; X < f.columns; ++X) s += f.Jx(X, Y) * f.Jx(X, Y) + f.Jy(X, Y) * f.Jy(X, Y);
    rows[std::size_t(Y)] = std::sqrt(s);
  }
  return rows;
}

double convection_radius(const std::vector<double>& J_Y, int Ybar) {
  double w = 0, wY = 0;
  for (int Y = std::max(Ybar, 0); Y < int(J_Y.size()); ++Y) {
    w += J_Y[std::size_t(Y)];
    wY += J_Y[std::size_t(Y)] * Y;
  }
  if (w <= 0) return 0;
  const double mean = wY / w;
  double var = 0;
  for (int Y = std::max(Ybar, 0); Y < int(J_Y.size()); ++Y) var += J_Y[std::size_t(Y)] * (Y - mean) * (Y - mean);
  return std::sqrt(var / w);
}

}  // namespace grainflow::sim
