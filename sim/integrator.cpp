#include "sim/integrator.hpp"

#include "sim/dispatch.hpp"

#include <algorithm>
#include <atomic>
#include <immintrin.h>
#include <optional>

namespace grainflow::sim {

double adaptive_dt(const System& s, double dt_max, double alpha) {
  const double v = s.max_speed();
  return v * dt_max > alpha ? alpha / v : dt_max;
}

namespace {

// One pass over the slots [lo, hi) per kick and drift, v and a interleaved
// (Particles). Restrict parameters let the compiler vectorise: no store to
// x or v changes a. The drifts then set a_i to its start (a0x, a0y;
// System::start_ay) for the forces at the drifted positions, which need no
// pass of their own over the slots for it.
[[gnu::always_inline]] inline void kick_body(double* __restrict v, const double* __restrict a, double h, int lo,
                                             int hi) {
  for (int k = 2 * lo; k < 2 * hi; ++k) v[k] += h * a[k];
}

// Slot i's kick, drift and start of a_i, for the two passes below.
[[gnu::always_inline]] inline void kick_drift_slot(double* __restrict x, double* __restrict y, double* __restrict v,
                                                   double* __restrict a, double h, double dt, double a0x, double a0y,
                                                   int i) {
  const double vx = v[2 * i] + h * a[2 * i], vy = v[2 * i + 1] + h * a[2 * i + 1];
  v[2 * i] = vx;
  v[2 * i + 1] = vy;
  x[i] += dt * vx;
  y[i] += dt * vy;
  a[2 * i] = a0x;
  a[2 * i + 1] = a0y;
}

[[gnu::always_inline]] inline void kick_drift_body(double* __restrict x, double* __restrict y, double* __restrict v,
                                                   double* __restrict a, double h, double dt, double a0x, double a0y,
                                                   int lo, int hi) {
  for (int i = lo; i < hi; ++i) kick_drift_slot(x, y, v, a, h, dt, a0x, a0y, i);
}

// The kick and drift, and the first stage of the neighbour list's rebuild
// test on the drifted positions in the same pass (NeighborList::drift_test):
// whether a slot is beyond.
[[gnu::always_inline]] inline bool kick_drift_test_body(double* __restrict x, double* __restrict y,
                                                        double* __restrict v, double* __restrict a, double h, double dt,
                                                        double a0x, double a0y, const NeighborList::DriftTest& test,
                                                        int lo, int hi) {
  const double* __restrict xb = test.x_built;
  const double* __restrict yb = test.y_built;
  const double cx = test.cx, cy = test.cy;
  const std::int64_t limit_bits = test.limit_bits;
  std::int64_t beyond = 0;
  for (int i = lo; i < hi; ++i) {
    kick_drift_slot(x, y, v, a, h, dt, a0x, a0y, i);
    beyond |= beyond_bits(x[i] - xb[i] - cx, y[i] - yb[i] - cy, limit_bits);
  }
  return beyond < 0;
}

// The same for AVX-512 by hand, 8 slots a turn: GCC's vectorisation of
// kick_drift_slot forms v + h a twice, once interleaved for the store and
// once by component for the drift. Here the kick runs on the interleaved
// vectors and its result is split into vx, vy by two permutations: the same
// operations on every value (the same bits), 8 fewer a turn.
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] bool kick_drift_test_avx512(double* __restrict x, double* __restrict y,
                                                                     double* __restrict v, double* __restrict a,
                                                                     double h, double dt, double a0x, double a0y,
                                                                     const NeighborList::DriftTest& test, int lo,
                                                                     int hi) {
  const __m512d hv = _mm512_set1_pd(h), dtv = _mm512_set1_pd(dt), cx = _mm512_set1_pd(test.cx),
                cy = _mm512_set1_pd(test.cy), a0 = _mm512_setr_pd(a0x, a0y, a0x, a0y, a0x, a0y, a0x, a0y);
  const __m512i even = _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14), odd = _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15),
                limit = _mm512_set1_epi64(test.limit_bits);
  __m512i beyond = _mm512_setzero_si512();
  int i = lo;
  for (; i + 8 <= hi; i += 8) {
    const __m512d v_lo = _mm512_add_pd(_mm512_loadu_pd(v + 2 * i), _mm512_mul_pd(hv, _mm512_loadu_pd(a + 2 * i)));
    const __m512d v_hi =
        _mm512_add_pd(_mm512_loadu_pd(v + 2 * i + 8), _mm512_mul_pd(hv, _mm512_loadu_pd(a + 2 * i + 8)));
    _mm512_storeu_pd(v + 2 * i, v_lo);
    _mm512_storeu_pd(v + 2 * i + 8, v_hi);
    _mm512_storeu_pd(a + 2 * i, a0);
    _mm512_storeu_pd(a + 2 * i + 8, a0);
    const __m512d vx = _mm512_permutex2var_pd(v_lo, even, v_hi), vy = _mm512_permutex2var_pd(v_lo, odd, v_hi);
    const __m512d xi = _mm512_add_pd(_mm512_loadu_pd(x + i), _mm512_mul_pd(dtv, vx));
    const __m512d yi = _mm512_add_pd(_mm512_loadu_pd(y + i), _mm512_mul_pd(dtv, vy));
    _mm512_storeu_pd(x + i, xi);
    _mm512_storeu_pd(y + i, yi);
    const __m512d dx = _mm512_sub_pd(_mm512_sub_pd(xi, _mm512_loadu_pd(test.x_built + i)), cx);
    const __m512d dy = _mm512_sub_pd(_mm512_sub_pd(yi, _mm512_loadu_pd(test.y_built + i)), cy);
    const __m512d d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
    beyond = _mm512_or_si512(beyond, _mm512_sub_epi64(limit, _mm512_castpd_si512(d2)));
  }
  std::int64_t rest = 0;
  for (; i < hi; ++i) {
    kick_drift_slot(x, y, v, a, h, dt, a0x, a0y, i);
    rest |= beyond_bits(x[i] - test.x_built[i] - test.cx, y[i] - test.y_built[i] - test.cy, test.limit_bits);
  }
  return _mm512_movepi64_mask(beyond) != 0 || rest < 0;  // a sign bit set
}

// The other two variants (sim/dispatch.hpp), from the plain body.
bool kick_drift_test_baseline(double* __restrict x, double* __restrict y, double* __restrict v, double* __restrict a,
                              double h, double dt, double a0x, double a0y, const NeighborList::DriftTest& test, int lo,
                              int hi) {
  return kick_drift_test_body(x, y, v, a, h, dt, a0x, a0y, test, lo, hi);
}
[[gnu::target("avx2")]] bool kick_drift_test_avx2(double* __restrict x, double* __restrict y, double* __restrict v,
                                                  double* __restrict a, double h, double dt, double a0x, double a0y,
                                                  const NeighborList::DriftTest& test, int lo, int hi) {
  return kick_drift_test_body(x, y, v, a, h, dt, a0x, a0y, test, lo, hi);
}
bool kick_drift_test_range(double* __restrict x, double* __restrict y, double* __restrict v, double* __restrict a,
                           double h, double dt, double a0x, double a0y, const NeighborList::DriftTest& test, int lo,
                           int hi) {
  return pick(&kick_drift_test_baseline, &kick_drift_test_avx2, &kick_drift_test_avx512)(x, y, v, a, h, dt, a0x, a0y,
                                                                                         test, lo, hi);
}

GRAINFLOW_VARIANTS(void, kick_range, kick_body,
                   (double* __restrict v, const double* __restrict a, double h, int lo, int hi), (v, a, h, lo, hi))
GRAINFLOW_VARIANTS(void, kick_drift_range, kick_drift_body,
                   (double* __restrict x, double* __restrict y, double* __restrict v, double* __restrict a, double h,
                    double dt, double a0x, double a0y, int lo, int hi),
                   (x, y, v, a, h, dt, a0x, a0y, lo, hi))

void kick_drift(System& s, double h, double dt) {
  Particles& p = s.p;
  s.for_parts([&](int lo, int hi) {
    kick_drift_range(p.x.data(), p.y.data(), p.v.data(), p.a.data(), h, dt, 0.0, s.start_ay(), lo, hi);
  });
}

// kick_drift, and the neighbour list's first rebuild test on the drifted
// positions (nullopt when the list rebuilds anyway): the test then costs no
// pass of its own over the slots. Slot 0's drifted position, from which
// the test's reference is formed, is computed ahead by the operations the
// pass applies to it (no contraction: the same bits).
std::optional<bool> kick_drift_tested(System& s, double h, double dt) {
  Particles& p = s.p;
  NeighborList::DriftTest test;
  const bool tested = p.size() > 0 && s.neighbors.drift_test(p.size(), p.x[0] + dt * (p.v[0] + h * p.a[0]),
                                                             p.y[0] + dt * (p.v[1] + h * p.a[1]), test);
  if (!tested) {
    kick_drift(s, h, dt);
    return std::nullopt;
  }
  std::atomic<bool> beyond{false};
  s.for_parts([&](int lo, int hi) {
    if (kick_drift_test_range(p.x.data(), p.y.data(), p.v.data(), p.a.data(), h, dt, 0.0, s.start_ay(), test, lo, hi))
      beyond.store(true, std::memory_order_relaxed);
  });
  return beyond.load(std::memory_order_relaxed);
}

// Both steps end exactly at t_new, so that runs land on their sampling times
// free of rounding in a sum of steps.
void verlet_step(System& s, double t_new) {
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  const double h = 0.5 * dt;
  const std::optional<bool> beyond = kick_drift_tested(s, h, dt);
  s.t = t_new;
  s.compute_forces({.beyond = beyond, .started = true, .kick = h});
}

void euler_step(System& s, double t_new) {
  const double dt = t_new - s.t;
  if (!s.forces_current) s.compute_forces();
  kick_drift(s, dt, dt);
  s.t = t_new;
  s.forces_current = false;
}

void step_to(System& s, Integrator integrator, double t_new) {
  if (integrator == Integrator::verlet) verlet_step(s, t_new);
  else euler_step(s, t_new);
  ++s.steps;
}

}  // namespace

void kick(Particles& p, double h, int lo, int hi) { kick_range(p.v.data(), p.a.data(), h, lo, hi); }

void step(System& s, Integrator integrator, double dt) { step_to(s, integrator, s.t + dt); }

void adaptive_step(System& s, Integrator integrator, double dt_max, double alpha, double t_end) {
  const double dt = adaptive_dt(s, dt_max, alpha);
  if (dt < dt_max) ++s.speed_limited_steps;
  step_to(s, integrator, s.t + dt >= t_end ? t_end : s.t + dt);
}

}  // namespace grainflow::sim
