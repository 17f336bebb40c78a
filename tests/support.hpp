#pragma once
// Small builders shared by the physics tests.

#include "sim/params.hpp"
#include "sim/system.hpp"

#include <doctest/doctest.h>

namespace grainflow::test {

// a == relative(x, eps) holds when |a - x| < eps * max(|a|, |x|): a relative
// tolerance of eps. doctest's own Approx(x).epsilon(eps) scales by
// (1 + max(|a|, |x|)), so near |x| = 0.1 it accepts eleven times eps. (The
// scale of 1e-300 rather than 0 lets 0 == relative(0, eps) hold: doctest
// compares with <.)
inline doctest::Approx relative(double x, double eps) { return doctest::Approx(x).epsilon(eps).scale(1e-300); }

// Particles in free space: no gravity and no walls (MODEL.md's checks).
inline sim::System free_space(sim::Particles p, const sim::Derived& d, double gravity = 0) {
  return sim::System(std::move(p), sim::ContactLaw{d.k, d.eta, 2.0}, sim::Vessel{1e9, 0, 0, false},
                     sim::WallLaw{d.k, 1.0, 0, 0}, gravity, /*has_walls=*/false);
}

}  // namespace grainflow::test
