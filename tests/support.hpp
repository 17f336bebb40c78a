#pragma once
// Small builders shared by the physics tests.

#include "sim/params.hpp"
#include "sim/system.hpp"

namespace grainflow::test {

// Particles in free space: no gravity and no walls (MODEL.md's checks).
inline sim::System free_space(sim::Particles p, const sim::Derived& d, double gravity = 0) {
  return sim::System(std::move(p), sim::ContactLaw{d.k, d.eta, 2.0}, sim::Vessel{1e9, 0, 0, false},
                     sim::WallLaw{d.k, 1.0, 0, 0}, gravity, /*has_walls=*/false);
}

}  // namespace grainflow::test
