#pragma once
// A Verlet neighbor list built from a cell list: every pair closer than
// d + skin, each pair once, rebuilt only when the pairs' distances may have
// shrunk by more than the skin since the last build (then no pair can have
// come into contact unseen). A rebuild also sorts the particle slots by cell,
// along the longer side of the bed first, so that neighbours sit close in
// memory.
//
// The slots are split into `parts` contiguous ranges, one per thread. A pair
// whose slots lie in the same part is in that part's pairs; the few pairs
// that straddle two parts are kept apart and evaluated by both parts, so
// that a thread writes only the forces of its own part's slots
// (add_straddling_forces, sim/contact.hpp). The sums are the same for any
// parts: a run's bits do not depend on its number of threads.

#include "sim/particles.hpp"
#include "sim/thread_pool.hpp"

#include <bit>
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace grainflow::sim {

// limit_bits - the bits of dx^2 + dy^2, with limit_bits those of a limit
// >= 0: negative exactly when dx^2 + dy^2 > limit, since doubles >= 0 are
// ordered as their bits read as integers. An OR of these over the slots is
// then negative when any slot is beyond, exact in any order, and every
// variant vectorises it (GCC vectorises neither a maximum of doubles nor an
// OR of comparisons in baseline x86-64). A NaN, from a bed already blown
// up, reads as beyond.
[[gnu::always_inline]] inline std::int64_t beyond_bits(double dx, double dy, std::int64_t limit_bits) {
  return limit_bits - std::bit_cast<std::int64_t>(dx * dx + dy * dy);
}

class NeighborList {
 public:
  NeighborList(double diameter, double skin);

  // The number of parts; takes effect at the next rebuild, which it forces.
  void set_parts(int parts);
  int parts() const { return int(parts_.size()); }

  // Rebuilds when needed (always on the first call). Returns whether it did.
  // With a pool (of parts() threads) the work is shared among its threads.
  // `beyond`, if given, is the answer to the test's first stage for the
  // present positions, found by the caller's own pass over the slots (the
  // drift, sim/integrator.cpp) with drift_test's reference.
  bool update(Particles& p, ThreadPool* pool = nullptr, std::optional<bool> beyond = std::nullopt);

  // The first stage of the rebuild test, for a pass that moves the slots:
  // a slot at x, y is beyond when beyond_bits(x - x_built[i] - cx,
  // y - y_built[i] - cy, limit_bits) < 0. For slot 0 at (x0, y0) after the
  // pass. false when the next update rebuilds whatever the positions.
  struct DriftTest {
    const double *x_built, *y_built;
    double cx, cy;
    std::int64_t limit_bits;
  };
  bool drift_test(int n, double x0, double y0, DriftTest& out) const;

  // Puts the slots back in id order (slot i holds particle i) and forces the
  // next update to rebuild.
  void sort_by_id(Particles& p, ThreadPool* pool = nullptr);

  // Forces the next update to rebuild: the particles were replaced.
  void invalidate() { x_built_.resize(0); }

  // Part t: its slots [lo, hi), the listed pairs (i[k], j[k]), i < j, with
  // both slots in the part, by i; and the pairs with i in this part and j in
  // a later one. Flat pair arrays rather than a list per slot: the force loop
  // is then one loop without an inner loop of two or three turns.
  struct Pairs {
    std::vector<std::int32_t> i, j;
    std::size_t size() const { return i.size(); }
  };
  // [unshared_lo, unshared_hi): the part's slots that no other part reads
  // (none of them in a straddling pair), between those that the earlier
  // parts read and those that the later ones do: a thread may change their
  // v before the others are done with the straddling pairs.
  struct Part {
    int lo = 0, hi = 0;
    Pairs pairs, straddling;
    int unshared_lo = 0, unshared_hi = 0;
  };
  const Part& part(int t) const { return parts_[std::size_t(t)]; }
  std::int64_t builds() const { return builds_; }

 private:
  bool needs_rebuild(const Particles& p, ThreadPool* pool, std::optional<bool> beyond_first);
  // Whether |D_i - c|^2 > limit for any slot, D_i = the displacement since the build.
  bool beyond(const Particles& p, ThreadPool* pool, double cx, double cy, double limit);
  void sort_by_cell(Particles& p, ThreadPool* pool);
  // Slot s takes what slot order_[s] held, in every array and the ids.
  void permute(Particles& p, ThreadPool* pool);
  void build(const Particles& p, int t);
  void find_unshared();
  int cell(int cx, int cy) const { return x_major_ ? cx * ny_ + cy : cy * nx_ + cx; }

  double diameter_, skin_;
  std::vector<Part> parts_;
  double cell_ = 0, x_lo_ = 0, y_lo_ = 0;
  int nx_ = 0, ny_ = 0;
  bool x_major_ = false;  // cells numbered column by column (the bed is wider than high)
  std::vector<std::int32_t> cell_start_, cell_of_, order_;
  Eigen::ArrayXd x_built_, y_built_;
  double shift_x_ = 0, shift_y_ = 0;  // of the reference motion from D_0
  struct Box {
    double x_lo, x_hi, y_lo, y_hi;
  };
  // The box around the parts' boxes box_[0 .. parts).
  Box all_boxes() const;
  std::vector<Box> box_;      // by part: of the D_i (needs_rebuild), or of the x_i (sort_by_cell)
  std::vector<char> beyond_;  // by part
  std::int64_t builds_ = 0;
};

}  // namespace grainflow::sim
