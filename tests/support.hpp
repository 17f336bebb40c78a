#pragma once
// Small helpers shared by the tests.

#include "model_checks.hpp"

#include <doctest/doctest.h>

namespace grainflow::test {

// a == relative(x, eps) holds when |a - x| < eps * max(|a|, |x|): a relative
// tolerance of eps. doctest's own Approx(x).epsilon(eps) scales by
// (1 + max(|a|, |x|)), so near |x| = 0.1 it accepts eleven times eps. (The
// scale of 1e-300 rather than 0 lets 0 == relative(0, eps) hold: doctest
// compares with <.)
inline doctest::Approx relative(double x, double eps) { return doctest::Approx(x).epsilon(eps).scale(1e-300); }

}  // namespace grainflow::test
