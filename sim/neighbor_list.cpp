#include "sim/neighbor_list.hpp"

#include "sim/dispatch.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <tuple>
#include <type_traits>

namespace grainflow::sim {

namespace {

// The entries of part q's slots (of a const array, or to be written).
template <class Array>
auto slots(Array& a, const NeighborList::Part& q) {
  return a.segment(q.lo, q.hi - q.lo);
}

// Whether |D_i - c|^2 > limit for a slot i in [lo, hi), D_i = (x_i - xb_i,
// y_i - yb_i): an OR of beyond_bits.
[[gnu::always_inline]] inline bool any_beyond_body(const double* __restrict x, const double* __restrict xb,
                                                   const double* __restrict y, const double* __restrict yb, double cx,
                                                   double cy, double limit, int lo, int hi) {
  const std::int64_t limit_bits = std::bit_cast<std::int64_t>(limit);
  std::int64_t beyond = 0;
  for (int i = lo; i < hi; ++i) beyond |= beyond_bits(x[i] - xb[i] - cx, y[i] - yb[i] - cy, limit_bits);
  return beyond < 0;
}

GRAINFLOW_VARIANTS(bool, any_beyond, any_beyond_body,
                   (const double* __restrict x, const double* __restrict xb, const double* __restrict y,
                    const double* __restrict yb, double cx, double cy, double limit, int lo, int hi),
                   (x, xb, y, yb, cx, cy, limit, lo, hi))

}  // namespace

NeighborList::NeighborList(double diameter, double skin) : diameter_(diameter), skin_(skin), parts_(1) {}

void NeighborList::set_parts(int parts) {
  parts_.assign(std::size_t(parts), Part{});
  invalidate();
}

// Since the last build each slot has moved by D_i. A pair's distance has then
// changed by at most |D_i - D_j| <= |D_i - c| + |D_j - c| for any c, so no
// pair farther apart than d + skin at the build can be in contact while every
// |D_i - c| <= skin/2. Every step tests c = D_0 + shift: the motion of slot 0
// follows the bed as it moves along with the vessel or flies, one vectorised
// maximum per part. Only when that fails is the best c sought: the centre of
// the box of all D_i. If it passes, the list is kept, and its offset from
// D_0 becomes the shift of the next steps' tests.
bool NeighborList::needs_rebuild(const Particles& p, ThreadPool* pool, std::optional<bool> beyond_first) {
  if (x_built_.size() != p.x.size()) return true;
  const double limit = 0.25 * skin_ * skin_;
  const double d0x = p.x[0] - x_built_[0], d0y = p.y[0] - y_built_[0];
  if (!(beyond_first ? *beyond_first : beyond(p, pool, d0x + shift_x_, d0y + shift_y_, limit))) return false;
  box_.resize(parts_.size());
  run_parts(pool, parts(), [&](int t) {
    const Part& q = parts_[std::size_t(t)];
    const auto dx = slots(p.x, q) - slots(x_built_, q), dy = slots(p.y, q) - slots(y_built_, q);
    box_[std::size_t(t)] = {dx.minCoeff(), dx.maxCoeff(), dy.minCoeff(), dy.maxCoeff()};
  });
  const Box all = all_boxes();
  const double cx = 0.5 * (all.x_lo + all.x_hi), cy = 0.5 * (all.y_lo + all.y_hi);
  if (beyond(p, pool, cx, cy, limit)) return true;
  shift_x_ = cx - d0x;
  shift_y_ = cy - d0y;
  return false;
}

NeighborList::Box NeighborList::all_boxes() const {
  Box all = box_[0];
  for (const Box& b : box_)
    all = {std::min(all.x_lo, b.x_lo), std::max(all.x_hi, b.x_hi), std::min(all.y_lo, b.y_lo),
           std::max(all.y_hi, b.y_hi)};
  return all;
}

bool NeighborList::beyond(const Particles& p, ThreadPool* pool, double cx, double cy, double limit) {
  if (!pool) {  // one thread: the parts in turn, done at the first beyond
    for (const Part& q : parts_)
      if (any_beyond(p.x.data(), x_built_.data(), p.y.data(), y_built_.data(), cx, cy, limit, q.lo, q.hi)) return true;
    return false;
  }
  beyond_.resize(parts_.size());
  run_parts(pool, parts(), [&](int t) {
    const Part& q = parts_[std::size_t(t)];
    beyond_[std::size_t(t)] =
        any_beyond(p.x.data(), x_built_.data(), p.y.data(), y_built_.data(), cx, cy, limit, q.lo, q.hi);
  });
  return std::find(beyond_.begin(), beyond_.end(), 1) != beyond_.end();
}

bool NeighborList::drift_test(int n, double x0, double y0, DriftTest& out) const {
  if (n == 0 || x_built_.size() != n) return false;
  // As needs_rebuild forms c from slot 0's displacement, to the bit.
  const double d0x = x0 - x_built_[0], d0y = y0 - y_built_[0];
  out = {x_built_.data(), y_built_.data(), d0x + shift_x_, d0y + shift_y_,
         std::bit_cast<std::int64_t>(0.25 * skin_ * skin_)};
  return true;
}

bool NeighborList::update(Particles& p, ThreadPool* pool, std::optional<bool> beyond_first) {
  if (!needs_rebuild(p, pool, beyond_first)) return false;
  sort_by_cell(p, pool);
  // Each part copies its own slots' positions at the build. Copied on the
  // calling thread, the other parts read theirs from that thread's cache in
  // every step's rebuild test: the 2-thread rate at N = 100,000 was 3.24e8
  // instead of 3.35e8 (docs/performance.md, tenth round).
  x_built_.resize(p.size());
  y_built_.resize(p.size());
  run_parts(pool, parts(), [&](int t) {
    build(p, t);
    const Part& q = parts_[std::size_t(t)];
    slots(x_built_, q) = slots(p.x, q);
    slots(y_built_, q) = slots(p.y, q);
  });
  find_unshared();
  shift_x_ = shift_y_ = 0;
  ++builds_;
  return true;
}

// Slots are numbered cell by cell along the strips, so a part's slots in
// straddling pairs sit at its two ends (tens of pairs at N = 100,000): those
// that earlier parts read from its start, those that later ones read to its
// end. Without an unshared slot between them (parts of a few cells) the
// range is empty, at lo.
void NeighborList::find_unshared() {
  for (int t = 0; t < parts(); ++t) {
    Part& own = parts_[std::size_t(t)];
    int first = own.lo, last = own.hi;
    for (int s = 0; s < t; ++s)
      for (const std::int32_t j : parts_[std::size_t(s)].straddling.j)
        if (j < own.hi) first = std::max(first, j + 1);
    for (const std::int32_t i : own.straddling.i) last = std::min(last, int(i));
    if (first >= last) first = last = own.lo;
    own.unshared_lo = first;
    own.unshared_hi = last;
  }
}

void NeighborList::sort_by_cell(Particles& p, ThreadPool* pool) {
  // The bounds and each slot's cell on the threads, each its own part (at
  // N = 100,000 on 2 threads the serial sort had been 2% of a run's time);
  // the counting sort itself stays on the calling thread.
  const int n = p.size();
  box_.resize(parts_.size());
  run_parts(pool, parts(), [&](int t) {
    const auto [lo, hi] = part_range(n, parts(), t);
    const auto x = p.x.segment(lo, hi - lo), y = p.y.segment(lo, hi - lo);
    // A part without slots (fewer slots than threads) takes slot 0's point,
    // which lies inside the bounds.
    box_[std::size_t(t)] =
        hi > lo ? Box{x.minCoeff(), x.maxCoeff(), y.minCoeff(), y.maxCoeff()} : Box{p.x[0], p.x[0], p.y[0], p.y[0]};
  });
  const Box all = all_boxes();
  x_lo_ = all.x_lo;
  y_lo_ = all.y_lo;
  const double x_span = all.x_hi - x_lo_, y_span = all.y_hi - y_lo_;
  // Cells no smaller than the cutoff; grown when a few far-flung particles
  // would make the grid much larger than the particle count.
  cell_ = diameter_ + skin_;
  const double max_cells = 2.0 * n + 64;
  const double cells = (x_span / cell_ + 1) * (y_span / cell_ + 1);
  if (cells > max_cells) cell_ *= std::sqrt(cells / max_cells);
  nx_ = int(x_span / cell_) + 1;
  ny_ = int(y_span / cell_) + 1;
  // Along the longer side first: the cells around a slot then hold slots
  // close to it in memory, and the parts are strips across the short side,
  // which few pairs straddle.
  x_major_ = nx_ > ny_;

  cell_of_.resize(std::size_t(n));
  run_parts(pool, parts(), [&](int t) {
    const auto [lo, hi] = part_range(n, parts(), t);
    for (int i = lo; i < hi; ++i) {
      const int cx = std::min(int((p.x[i] - x_lo_) / cell_), nx_ - 1);
      const int cy = std::min(int((p.y[i] - y_lo_) / cell_), ny_ - 1);
      cell_of_[std::size_t(i)] = cell(cx, cy);
    }
  });
  cell_start_.assign(std::size_t(nx_) * std::size_t(ny_) + 1, 0);
  for (int i = 0; i < n; ++i) ++cell_start_[std::size_t(cell_of_[std::size_t(i)]) + 1];
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];

  // A stable counting sort: the new order depends on the positions alone.
  // cell_start_[c] is cell c's fill pointer, which leaves it at the start of
  // cell c + 1; shifted back after, rather than filled from a copy.
  order_.resize(std::size_t(n));
  for (int i = 0; i < n; ++i) order_[std::size_t(cell_start_[std::size_t(cell_of_[std::size_t(i)])]++)] = i;
  std::copy_backward(cell_start_.begin(), cell_start_.end() - 2, cell_start_.end() - 1);
  cell_start_[0] = 0;

  permute(p, pool);
}

void NeighborList::sort_by_id(Particles& p, ThreadPool* pool) {
  order_.resize(p.id.size());
  for (std::size_t s = 0; s < p.id.size(); ++s) order_[std::size_t(p.id[s])] = std::int32_t(s);
  permute(p, pool);
  invalidate();
}

// Each thread permutes its own part of the new slots, so that little of a
// rebuild is left on one thread at large N. The scratch arrays are ones
// whose content is dead here: x_built_ (set anew after the sort, or
// invalidated by sort_by_id) and cell_of_ (read only before the
// permutation), not arrays of their own: 12 bytes per particle less. An
// array is swapped with its permuted scratch; a component of v or a (a
// view into the interleaved array) takes its values back from it, once
// every part has been permuted.
void NeighborList::permute(Particles& p, ThreadPool* pool) {
  const int n = p.size();
  for (int t = 0; t < parts(); ++t)
    std::tie(parts_[std::size_t(t)].lo, parts_[std::size_t(t)].hi) = part_range(n, parts(), t);
  const auto scratches = std::tie(x_built_, cell_of_);
  for_each_array(
      [&](const char*, auto&& a) {
        using A = std::decay_t<decltype(a)>;
        constexpr bool component = std::is_same_v<A, Particles::Component>;
        auto& scratch = std::get<std::conditional_t<component, Eigen::ArrayXd, A>&>(scratches);
        scratch.resize(n);
        const auto each_part = [&](auto&& f) {
          run_parts(pool, parts(), [&](int t) {
            for (int s = parts_[std::size_t(t)].lo; s < parts_[std::size_t(t)].hi; ++s) f(s);
          });
        };
        each_part([&](int s) { scratch[s] = a[order_[std::size_t(s)]]; });
        if constexpr (component) each_part([&](int s) { a[s] = scratch[s]; });
        else a.swap(scratch);
      },
      p);
}

void NeighborList::build(const Particles& p, int t) {
  Part& part = parts_[std::size_t(t)];
  const double cutoff2 = (diameter_ + skin_) * (diameter_ + skin_);
  const double *x = p.x.data(), *y = p.y.data();
  // The pairs are written without a branch on the distance: about a third
  // of the candidates are listed, at random, and a branch on it was
  // mispredicted (docs/performance.md). Each candidate is written at the
  // fill count, which the test then advances; the arrays are kept a little
  // longer than the count and cut to it at the end. A little: grown `slack`
  // pairs past what a candidate range needs, not to their capacity, whose
  // pages would then all be touched (9 bytes per particle more at
  // N = 100,000, bench/memory.sh).
  struct Filling {
    Pairs& q;
    std::size_t m = 0;  // pairs listed
  };
  constexpr std::size_t slack = 256;
  Filling own{part.pairs}, straddling{part.straddling};
  for (Filling* f : {&own, &straddling}) {
    f->q.i.clear();
    f->q.j.clear();
  }
  const auto append = [&](Filling& f, int i, int j0, int j1) {
    if (j0 >= j1) return;
    const std::size_t room = f.m + std::size_t(j1 - j0);
    if (room > f.q.size()) {
      f.q.i.resize(room + slack);
      f.q.j.resize(room + slack);
    }
    std::int32_t *qi = f.q.i.data(), *qj = f.q.j.data();
    std::size_t m = f.m;
    for (int j = j0; j < j1; ++j) {
      const double rx = x[i] - x[j], ry = y[i] - y[j];
      qi[m] = i;
      qj[m] = j;
      // Not <: a NaN distance is listed, so that a blown-up bed's NaN
      // reaches the forces instead of its pairs vanishing.
      m += !(rx * rx + ry * ry >= cutoff2);
    }
    f.m = m;
  };
  // Slots are sorted by cell, so j > i keeps each pair once, and the cells
  // numbered below i's hold no j > i: only i's cell and the four after it in
  // the numbering are scanned, in the order of their numbers, so that each
  // i's pairs are listed by increasing j. That order makes the force sums
  // the same for any parts (sim/contact.hpp). The build follows the sort
  // (update), so cell c's slots are [cell_start_[c], cell_start_[c + 1]):
  // the part is taken cell by cell, and each cell's neighbours are found
  // once for its slots. A cell's slots are contiguous, and those from
  // part.hi on straddle.
  using Offsets = std::array<std::pair<int, int>, 5>;
  static constexpr Offsets ahead_x_major = {{{0, 0}, {0, 1}, {1, -1}, {1, 0}, {1, 1}}};
  static constexpr Offsets ahead_y_major = {{{0, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}}};
  const Offsets& ahead = x_major_ ? ahead_x_major : ahead_y_major;
  if (part.lo < part.hi) {
    const int cells = nx_ * ny_;
    const auto first = std::upper_bound(cell_start_.begin(), cell_start_.end(), part.lo) - 1;
    for (int c = int(first - cell_start_.begin()); c < cells && cell_start_[std::size_t(c)] < part.hi; ++c) {
      const int cx = x_major_ ? c / ny_ : c % nx_, cy = x_major_ ? c % ny_ : c / nx_;
      std::array<std::pair<int, int>, 5> around;  // the slots of the cells scanned
      int scanned = 0;
      for (const auto& [dx, dy] : ahead) {
        const int cx2 = cx + dx, cy2 = cy + dy;
        if (cx2 < 0 || cx2 >= nx_ || cy2 < 0 || cy2 >= ny_) continue;
        const std::size_t c2 = std::size_t(cell(cx2, cy2));
        around[std::size_t(scanned++)] = {cell_start_[c2], cell_start_[c2 + 1]};
      }
      const int i_end = std::min(cell_start_[std::size_t(c) + 1], part.hi);
      for (int i = std::max(cell_start_[std::size_t(c)], part.lo); i < i_end; ++i)
        for (int k = 0; k < scanned; ++k) {
          const int j0 = std::max(around[std::size_t(k)].first, i + 1), j1 = around[std::size_t(k)].second;
          append(own, i, j0, std::min(j1, part.hi));
          append(straddling, i, std::max(j0, part.hi), j1);
        }
    }
  }
  for (Filling* f : {&own, &straddling}) {
    f->q.i.resize(f->m);
    f->q.j.resize(f->m);
  }
}

}  // namespace grainflow::sim
