#pragma once
// Small helpers shared by the tests.

#include "model_checks.hpp"

#include <doctest/doctest.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

namespace grainflow::test {

// a == relative(x, eps) holds when |a - x| < eps * max(|a|, |x|): a relative
// tolerance of eps. doctest's own Approx(x).epsilon(eps) scales by
// (1 + max(|a|, |x|)), so near |x| = 0.1 it accepts eleven times eps. (The
// scale of 1e-300 rather than 0 lets 0 == relative(0, eps) hold: doctest
// compares with <.)
inline doctest::Approx relative(double x, double eps) { return doctest::Approx(x).epsilon(eps).scale(1e-300); }

// Equal bit for bit (not as ==, for which 0.0 == -0.0 and NaN != NaN).
inline bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}
inline bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }
inline bool same_bits(const Eigen::ArrayXd& a, const Eigen::ArrayXd& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), std::size_t(a.size()) * sizeof(double)) == 0;
}

// A run's result and the snapshots it made.
struct Recorded {
  sim::RunResult result;
  std::vector<sim::Snapshot> snapshots;
};

inline Recorded record(const sim::Params& prm) {
  Recorded r;
  sim::RunControl control;
  control.on_snapshot = [&](const sim::Snapshot& s) { r.snapshots.push_back(s); };
  r.result = sim::run(prm, control);
  return r;
}

}  // namespace grainflow::test
