// The run-time choice of instruction set (sim/dispatch.hpp): every variant
// this CPU supports is selected when asked for, and gives the same bits.

#include "sim/dispatch.hpp"
#include "sim/run.hpp"
#include "sim/system.hpp"
#include "sim/vessel.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace grainflow::sim;

namespace {

std::vector<Isa> supported_variants() {
  std::vector<Isa> v;
  for (Isa isa : {Isa::baseline, Isa::avx2, Isa::avx512})
    if (isa_supported(isa)) v.push_back(isa);
  return v;
}

// Puts the variant in use back at the end of a test.
struct KeepIsa {
  Isa saved = isa();
  ~KeepIsa() { set_isa(saved); }
};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// 200 disks at random, overlapping, in a vessel of width 20, and far above
// them 24 pairs of their own in rows of 4, by row: at coincident centres
// (r = 0), at exactly the contact distance 2 (not touching), just inside
// it. Enough of each that some fall in the vector blocks of the picking,
// not only in the scalar rest. Between the rows, rows of 5 lonely disks,
// out of every pair's reach: then the slots i of 8 pairs in a row span 16
// or more, which the AVX-512 picking's window of slots does not cover
// (it takes those by slot). Sized: diameters in [1, 3], and 2 for the
// hand-made and lonely disks.
constexpr int random_disks = 200, hand_made_pairs = 24, lonely_rows = 6, lonely_per_row = 5;
enum HandMade { coincident, at_contact_distance, just_inside };
HandMade kind(int pair) { return HandMade(pair / 4 % 3); }

System hand_made_bed(bool sized, int threads) {
  const Derived d = derive(Params{});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1), v(-1, 1);
  Particles p(random_disks + 2 * hand_made_pairs + lonely_rows * lonely_per_row, 1.0);
  for (int i = 0; i < random_disks; ++i) {
    p.x[i] = 20 * u(rng);
    p.y[i] = 30 * u(rng);
    p.vx()[i] = v(rng);
    p.vy()[i] = v(rng);
    if (sized) p.radius[i] = 0.5 + u(rng);
  }
  for (int h = 0; h < hand_made_pairs; ++h) {
    const int i = random_disks + 2 * h;
    p.x[i] = 1.5 + 5 * (h % 4);  // clear of the walls
    p.x[i + 1] = kind(h) == coincident ? p.x[i] : p.x[i] + 2;
    if (kind(h) == just_inside) p.x[i + 1] = std::nextafter(p.x[i + 1], 0.0);
    p.y[i] = p.y[i + 1] = 100 + 8 * (h / 4);
    p.vx()[i] = 0.5;
    p.vx()[i + 1] = -0.25;
  }
  for (int l = 0; l < lonely_rows * lonely_per_row; ++l) {
    const int i = random_disks + 2 * hand_made_pairs + l;
    p.x[i] = 1.5 + 3.5 * (l % lonely_per_row);  // farther apart than the list's cutoff, 3.4 sized
    p.y[i] = 104 + 8 * (l / lonely_per_row);
  }
  System s(std::move(p), ContactLaw{d.k, d.eta, 2.0, sized}, Vessel{20, 1.1, 1.14, true},
           WallLaw{d.k, 1.0, 20, d.eta, sized}, 1.0);
  s.set_threads(threads);
  return s;
}

int variant_0() { return 0; }
int variant_1() { return 1; }
int variant_2() { return 2; }

}  // namespace

TEST_CASE("every supported variant is selected when asked for, and calls go to it") {
  const KeepIsa keep;
  const int expected[] = {0, 1, 2};
  for (Isa v : supported_variants()) {
    const std::string variant = isa_name(v);
    CAPTURE(variant);
    REQUIRE(set_isa(v));
    CHECK(isa() == v);
    CHECK(pick(&variant_0, &variant_1, &variant_2)() == expected[int(v)]);
  }
  MESSAGE("variants on this CPU: " << supported_variants().size() << " of 3");
}

TEST_CASE("a variant the CPU lacks is refused and the one in use kept") {
  const KeepIsa keep;
  for (Isa v : {Isa::avx2, Isa::avx512})
    if (!isa_supported(v)) {
      const Isa before = isa();
      CHECK_FALSE(set_isa(v));
      CHECK(isa() == before);
    }
  CHECK(isa_supported(Isa::baseline));
}

TEST_CASE("GRAINFLOW_ISA picks a supported variant; unset, unknown or unsupported gives the widest") {
  const Isa widest = supported_variants().back();
  CHECK(choose_isa(nullptr).isa == widest);
  CHECK(choose_isa(nullptr).complaint == nullptr);
  CHECK(choose_isa("").isa == widest);
  CHECK(choose_isa("sse9").isa == widest);
  CHECK(choose_isa("sse9").complaint != nullptr);
  for (Isa v : {Isa::baseline, Isa::avx2, Isa::avx512}) {
    const IsaChoice c = choose_isa(isa_name(v));
    CHECK(c.isa == (isa_supported(v) ? v : widest));
    CHECK((c.complaint == nullptr) == isa_supported(v));
  }
}

TEST_CASE("the contact forces have the same bits under every variant, with and without sizes") {
  // The picking of the touching pairs runs 4 or 16 pairs at a time in the
  // vector variants: the pairs it picks, and so every force and sum, must
  // be the baseline's, at r = 0 and at the contact distance too.
  const KeepIsa keep;
  for (bool sized : {false, true})
    for (int threads : {1, 2}) {
      CAPTURE(sized);
      CAPTURE(threads);
      System s = hand_made_bed(sized, threads);
      REQUIRE(set_isa(Isa::baseline));
      s.compute_forces();
      const Particles base = s.p;
      // A force on every hand-made pair but those at the contact distance
      // (at r = 0 the damping's); by id, as the list's build sorted the slots.
      for (int h = 0; h < hand_made_pairs; ++h) {
        const auto slot = std::find(base.id.begin(), base.id.end(), random_disks + 2 * h) - base.id.begin();
        CHECK((base.ax()[slot] == 0) == (kind(h) == at_contact_distance));
      }
      for (Isa v : supported_variants()) {
        const std::string variant = isa_name(v);
        CAPTURE(variant);
        REQUIRE(set_isa(v));
        s.compute_forces();
        CHECK(std::memcmp(s.p.a.data(), base.a.data(), sizeof(double) * std::size_t(base.a.size())) == 0);
      }
    }
}

TEST_CASE("the wall forces have the same bits under every variant, at exactly r from a wall too") {
  // The vector variants test 4 or 8 slots at a time for x < r, W - x < r,
  // y - y_b < r: they must miss none of the baseline's particles, down to
  // one an ulp inside a wall; one at exactly r gets no force (its damping
  // would show). 37 slots: full blocks and a scalar rest; from
  // slot 0 and from slot 5, off the blocks' alignment. Sized: radii 0.5,
  // 0.75, 1.25, so that r + y_b and W - r are exact.
  const KeepIsa keep;
  const double W = 20, yb = 0.375, vw = -0.5, radii[] = {0.5, 0.75, 1.25};
  enum Kind { at_left, inside_left, at_right, inside_right, at_bottom, inside_bottom, corner, kinds };
  for (bool sized : {false, true})
    for (int lo : {0, 5}) {
      CAPTURE(sized);
      CAPTURE(lo);
      Particles p(37, 1.0);
      for (int s = 0; s < p.size(); ++s) {
        const double r = sized ? radii[s % 3] : 1.0;
        p.radius[s] = r;
        p.x[s] = W / 2;
        p.y[s] = 10;
        p.vx()[s] = 0.3 - 0.01 * s;
        p.vy()[s] = 0.2;
        switch (Kind(s % kinds)) {
          case at_left: p.x[s] = r; break;
          case inside_left: p.x[s] = std::nextafter(r, 0.0); break;
          case at_right: p.x[s] = W - r; break;
          case inside_right: p.x[s] = std::nextafter(W - r, W); break;
          case at_bottom: p.y[s] = yb + r; break;
          case inside_bottom: p.y[s] = std::nextafter(yb + r, 0.0); break;
          default: p.x[s] = r / 2, p.y[s] = yb + r / 2;
        }
      }
      const Vessel vessel{W, 1.1, 1.14, true};
      const WallLaw law{1e5, 1.0, 20, 30, sized};
      REQUIRE(set_isa(Isa::baseline));
      Particles base = p;
      add_wall_forces(vessel, law, yb, vw, lo, base.size(), base);
      for (int s = lo; s < base.size(); ++s) {
        CAPTURE(s);
        const Kind k = Kind(s % kinds);
        CHECK((base.ax()[s] == 0 && base.ay()[s] == 0) == (k == at_left || k == at_right || k == at_bottom));
      }
      for (Isa v : supported_variants()) {
        const std::string variant = isa_name(v);
        CAPTURE(variant);
        REQUIRE(set_isa(v));
        Particles q = p;
        add_wall_forces(vessel, law, yb, vw, lo, q.size(), q);
        CHECK(std::memcmp(q.a.data(), base.a.data(), sizeof(double) * std::size_t(q.a.size())) == 0);
      }
    }
}

TEST_CASE("the largest speed is NaN under every variant and thread count once a velocity is NaN of either sign") {
  // x86's default NaN (0 * inf, inf - inf) has its sign bit set: read as an
  // integer it is below every speed, and a maximum of the bits lost it.
  const KeepIsa keep;
  for (const double nan : {std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN()}) {
    for (int threads : {1, 2}) {
      for (Isa v : supported_variants()) {
        CAPTURE(std::signbit(nan));
        CAPTURE(threads);
        CAPTURE(isa_name(v));
        REQUIRE(set_isa(v));
        System s = hand_made_bed(false, threads);
        CHECK(std::isfinite(s.max_speed()));
        for (int slot : {0, s.p.size() - 1}) {
          System t = hand_made_bed(false, threads);
          t.p.vy()[slot] = nan;
          CHECK(std::isnan(t.max_speed()));
        }
      }
    }
  }
}

TEST_CASE("a run gives the same bits under every variant this CPU supports, with 1 and 2 threads") {
  const KeepIsa keep;
  // Settling with the adaptive step, then vibration with the walls and
  // rebuilds of the list: every dispatched loop runs. (A build that lets
  // the AVX-512 variant alone fuse multiply-adds fails here: the positions
  // and velocities differ from the baseline's.)
  Params prm;
  prm.particles = 300;
  prm.width = 78;
  prm.gamma = 2.0;
  prm.settle_time_max = 3;
  prm.periods_transient = 1;
  prm.periods_measure = 2;
  prm.snapshot_every = 1;
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    prm.threads = threads;
    auto run_under = [&](Isa v, std::vector<Snapshot>& shots) {
      REQUIRE(set_isa(v));
      return run(prm, {nullptr, [&](const Snapshot& s) { shots.push_back(s); }, nullptr});
    };
    std::vector<Snapshot> base;
    const RunResult rb = run_under(Isa::baseline, base);
    for (Isa v : supported_variants()) {
      const std::string variant = isa_name(v);
      CAPTURE(variant);
      std::vector<Snapshot> shots;
      const RunResult r = run_under(v, shots);
      CHECK(std::memcmp(&r.J, &rb.J, sizeof r.J) == 0);
      CHECK(std::memcmp(&r.R, &rb.R, sizeof r.R) == 0);
      CHECK(same_bits(r.flow.jx, rb.flow.jx));
      CHECK(same_bits(r.flow.jy, rb.flow.jy));
      CHECK(r.steps == rb.steps);
      CHECK(r.neighbor_builds == rb.neighbor_builds);
      REQUIRE(shots.size() == base.size());
      for (std::size_t k = 0; k < shots.size(); ++k) {
        CHECK(same_bits(shots[k].x, base[k].x));
        CHECK(same_bits(shots[k].y, base[k].y));
        CHECK(same_bits(shots[k].vx, base[k].vx));
        CHECK(same_bits(shots[k].vy, base[k].vy));
      }
    }
  }
}
