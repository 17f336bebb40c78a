#include "sim/vessel.hpp"

#include "sim/contact.hpp"
#include "sim/dispatch.hpp"

#include <cmath>
#include <immintrin.h>
#include <optional>

namespace grainflow::sim {

namespace {

// f(contact) for each wall that a particle of radius r at (x, y) touches,
// in a fixed order: left (n_w = (1, 0)), right (-1, 0), bottom (0, 1).
template <class F>
inline void for_each_wall_contact(const WallLaw& w, double r, double W, double yb, double x, double y, F&& f) {
  const double left = x, right = W - x, bottom = y - yb;
  // Most particles touch no wall, and take this one well-predicted branch.
  if (!(left < r || right < r || bottom < r)) return;
  if (left < r) f(Contact(w.k, w.eta_side, r - left, 1, 0, 1));
  if (right < r) f(Contact(w.k, w.eta_side, r - right, -1, 0, 1));
  if (bottom < r) f(Contact(w.k, w.eta_bottom, r - bottom, 0, 1, 1));
}

}  // namespace

double Vessel::bottom_y(double t) const { return bottom(t).y; }

Vessel::Bottom Vessel::bottom(double t) const {
  if (!vibrating) return {b, 0.0};
  const double phase = omega0 * t;
  return {b * std::cos(phase), -b * omega0 * std::sin(phase)};
}

namespace {

// The arrays of the wall pass, which with the end kick writes v as well as
// a (ParticleArrays reads v only); v and a interleaved, as Particles.
struct WallArrays {
  const double* __restrict x;
  const double* __restrict y;
  const double* __restrict radius;
  double* __restrict v;
  double* __restrict a;
};

// Slots i, ..., i + 3 of an interleaved array (Particles::v, a) as their x
// and y components, and back, for AVX2.
struct Pair4 {
  __m256d x, y;
};
[[gnu::target("avx2"), gnu::always_inline]] inline Pair4 load_pair4(const double* v, int i) {
  const __m256d lo = _mm256_loadu_pd(v + 2 * i), hi = _mm256_loadu_pd(v + 2 * i + 4);  // x0 y0 x1 y1, x2 y2 x3 y3
  return {_mm256_permute4x64_pd(_mm256_unpacklo_pd(lo, hi), 0xd8),
          _mm256_permute4x64_pd(_mm256_unpackhi_pd(lo, hi), 0xd8)};
}
[[gnu::target("avx2"), gnu::always_inline]] inline void store_pair4(double* v, int i, __m256d x, __m256d y) {
  const __m256d xs = _mm256_permute4x64_pd(x, 0xd8), ys = _mm256_permute4x64_pd(y, 0xd8);  // x0 x2 x1 x3, y0 y2 y1 y3
  _mm256_storeu_pd(v + 2 * i, _mm256_unpacklo_pd(xs, ys));
  _mm256_storeu_pd(v + 2 * i + 4, _mm256_unpackhi_pd(xs, ys));
}

// Bit l of `on` (slot l of 8) on bits 2l and 2l + 1: the lanes of slot l in
// an interleaved pair of vectors (lanes 0-7 the first, 8-15 the second).
inline unsigned doubled_bits(unsigned on) {
  unsigned m = on & 0xffu;
  m = (m | m << 4) & 0x0f0fu;
  m = (m | m << 2) & 0x3333u;
  m = (m | m << 1) & 0x5555u;
  return m | m << 1;
}

// One wall's contacts on the lanes of `on`, added to (ax, ay): Contact's
// force with len = 1 and the normal (nx, ny), lane by lane in its
// operations, with delta = r - dist (the same bits as
// for_each_wall_contact; its k delta / len is k delta, x / 1 being exact,
// and GCC drops the division there too). AVX2 has no masked add: a blend
// keeps the other lanes' a as they were (adding 0 would turn a -0 into +0).
[[gnu::target("avx2"), gnu::always_inline]] inline void add_wall_avx2(__m256d on, __m256d k, __m256d eta, __m256d ri,
                                                                      __m256d dist, double nx, double ny, __m256d dvx,
                                                                      __m256d dvy, __m256d& ax, __m256d& ay) {
  const __m256d s = _mm256_mul_pd(k, _mm256_sub_pd(ri, dist));
  const __m256d fx = _mm256_sub_pd(_mm256_mul_pd(s, _mm256_set1_pd(nx)), _mm256_mul_pd(eta, dvx));
  const __m256d fy = _mm256_sub_pd(_mm256_mul_pd(s, _mm256_set1_pd(ny)), _mm256_mul_pd(eta, dvy));
  ax = _mm256_blendv_pd(ax, _mm256_add_pd(ax, fx), on);
  ay = _mm256_blendv_pd(ay, _mm256_add_pd(ay, fy), on);
}
// AVX-512 adds the force to a as it lies in memory, interleaved (a_lo: slots
// 0-3, a_hi: 4-7): the force's components are interleaved instead, two
// permutations per wall touched rather than four for a's load and store.
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline void add_wall_avx512(
    __mmask8 on, __m512d k, __m512d eta, __m512d ri, __m512d dist, double nx, double ny, __m512d dvx, __m512d dvy,
    __m512d& a_lo, __m512d& a_hi) {
  const __m512d s = _mm512_mul_pd(k, _mm512_sub_pd(ri, dist));
  const __m512d fx = _mm512_sub_pd(_mm512_mul_pd(s, _mm512_set1_pd(nx)), _mm512_mul_pd(eta, dvx));
  const __m512d fy = _mm512_sub_pd(_mm512_mul_pd(s, _mm512_set1_pd(ny)), _mm512_mul_pd(eta, dvy));
  const unsigned lanes = doubled_bits(on);
  a_lo = _mm512_mask_add_pd(a_lo, __mmask8(lanes), a_lo,
                            _mm512_permutex2var_pd(fx, _mm512_setr_epi64(0, 8, 1, 9, 2, 10, 3, 11), fy));
  a_hi = _mm512_mask_add_pd(a_hi, __mmask8(lanes >> 8), a_hi,
                            _mm512_permutex2var_pd(fx, _mm512_setr_epi64(4, 12, 5, 13, 6, 14, 7, 15), fy));
}

// The wall pass 4 (AVX2) or 8 (AVX-512) slots at a time: the three walls'
// tests of for_each_wall_contact in vectors, with its operations lane by
// lane (the same particles), and each wall that any of the slots touches
// in vectors on the lanes that touch it, in for_each_wall_contact's order
// (left, right, bottom), so that each slot's sum is taken in the same
// order. The branches are per wall and block: the bottom's is nearly
// always taken, the sides' nearly never. With `kick`, each block's v is
// kicked once its a is in. Returns the first slot not done; the scalar
// loop does the rest. AVX2 takes v and a apart into components and puts
// them back (load_pair4, store_pair4); AVX-512 keeps them interleaved, and
// takes v apart only for the damping of a block that touches a wall.
template <bool sized>
[[gnu::target("avx2")]] int walls_avx2(const WallLaw& w, const WallArrays& a, double W, double yb, double vw,
                                       std::optional<double> kick, int lo, int hi) {
  const __m256d rv = _mm256_set1_pd(w.radius), Wv = _mm256_set1_pd(W), ybv = _mm256_set1_pd(yb),
                vwv = _mm256_set1_pd(vw), k = _mm256_set1_pd(w.k), eta_side = _mm256_set1_pd(w.eta_side),
                eta_bottom = _mm256_set1_pd(w.eta_bottom), h = _mm256_set1_pd(kick.value_or(0));
  int i = lo;
  for (; i + 4 <= hi; i += 4) {
    const __m256d x = _mm256_loadu_pd(a.x + i), y = _mm256_loadu_pd(a.y + i);
    const __m256d ri = sized ? _mm256_loadu_pd(a.radius + i) : rv;
    const __m256d left = x, right = _mm256_sub_pd(Wv, x), bottom = _mm256_sub_pd(y, ybv);
    const __m256d on_left = _mm256_cmp_pd(left, ri, _CMP_LT_OQ), on_right = _mm256_cmp_pd(right, ri, _CMP_LT_OQ),
                  on_bottom = _mm256_cmp_pd(bottom, ri, _CMP_LT_OQ);
    const int left_bits = _mm256_movemask_pd(on_left), right_bits = _mm256_movemask_pd(on_right),
              bottom_bits = _mm256_movemask_pd(on_bottom);
    const bool touching = (left_bits | right_bits | bottom_bits) != 0;
    if (!touching && !kick) continue;
    const auto [vx, vy] = load_pair4(a.v, i);
    const __m256d dvy = _mm256_sub_pd(vy, vwv);
    auto [ax, ay] = load_pair4(a.a, i);
    if (left_bits) add_wall_avx2(on_left, k, eta_side, ri, left, 1, 0, vx, dvy, ax, ay);
    if (right_bits) add_wall_avx2(on_right, k, eta_side, ri, right, -1, 0, vx, dvy, ax, ay);
    if (bottom_bits) add_wall_avx2(on_bottom, k, eta_bottom, ri, bottom, 0, 1, vx, dvy, ax, ay);
    if (touching) store_pair4(a.a, i, ax, ay);
    if (kick) store_pair4(a.v, i, _mm256_add_pd(vx, _mm256_mul_pd(h, ax)), _mm256_add_pd(vy, _mm256_mul_pd(h, ay)));
  }
  return i;
}

template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] int walls_avx512(const WallLaw& w, const WallArrays& a, double W, double yb,
                                                          double vw, std::optional<double> kick, int lo, int hi) {
  const __m512d rv = _mm512_set1_pd(w.radius), Wv = _mm512_set1_pd(W), ybv = _mm512_set1_pd(yb),
                vwv = _mm512_set1_pd(vw), k = _mm512_set1_pd(w.k), eta_side = _mm512_set1_pd(w.eta_side),
                eta_bottom = _mm512_set1_pd(w.eta_bottom), h = _mm512_set1_pd(kick.value_or(0));
  int i = lo;
  for (; i + 8 <= hi; i += 8) {
    const __m512d x = _mm512_loadu_pd(a.x + i), y = _mm512_loadu_pd(a.y + i);
    const __m512d ri = sized ? _mm512_loadu_pd(a.radius + i) : rv;
    const __m512d left = x, right = _mm512_sub_pd(Wv, x), bottom = _mm512_sub_pd(y, ybv);
    const __mmask8 on_left = _mm512_cmp_pd_mask(left, ri, _CMP_LT_OQ),
                   on_right = _mm512_cmp_pd_mask(right, ri, _CMP_LT_OQ),
                   on_bottom = _mm512_cmp_pd_mask(bottom, ri, _CMP_LT_OQ);
    const bool touching = (on_left | on_right | on_bottom) != 0;
    if (!touching && !kick) continue;
    const __m512d v_lo = _mm512_loadu_pd(a.v + 2 * i), v_hi = _mm512_loadu_pd(a.v + 2 * i + 8);
    __m512d a_lo = _mm512_loadu_pd(a.a + 2 * i), a_hi = _mm512_loadu_pd(a.a + 2 * i + 8);
    if (touching) {
      const __m512d vx = _mm512_permutex2var_pd(v_lo, _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14), v_hi);
      const __m512d vy = _mm512_permutex2var_pd(v_lo, _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15), v_hi);
      const __m512d dvy = _mm512_sub_pd(vy, vwv);
      if (on_left) add_wall_avx512(on_left, k, eta_side, ri, left, 1, 0, vx, dvy, a_lo, a_hi);
      if (on_right) add_wall_avx512(on_right, k, eta_side, ri, right, -1, 0, vx, dvy, a_lo, a_hi);
      if (on_bottom) add_wall_avx512(on_bottom, k, eta_bottom, ri, bottom, 0, 1, vx, dvy, a_lo, a_hi);
      _mm512_storeu_pd(a.a + 2 * i, a_lo);
      _mm512_storeu_pd(a.a + 2 * i + 8, a_hi);
    }
    if (kick) {
      _mm512_storeu_pd(a.v + 2 * i, _mm512_add_pd(v_lo, _mm512_mul_pd(h, a_lo)));
      _mm512_storeu_pd(a.v + 2 * i + 8, _mm512_add_pd(v_hi, _mm512_mul_pd(h, a_hi)));
    }
  }
  return i;
}

// `sized`: each disk's own radius, else the law's (a separate instance, so
// that the monodisperse loop reads no radii). The vessel moves at
// v_w = (0, vw). Each particle's wall forces are added to its own a in the
// same order in every variant, and the kick is v + h a in every one: the
// same bits.
template <bool sized, Isa variant>
[[gnu::always_inline]] inline void wall_forces(const Vessel& v, const WallLaw& law, double yb, double vw,
                                               std::optional<double> kick, int lo, int hi, Particles& p) {
  const WallLaw w = law;  // a local copy: no store to a or v can change it
  const double W = v.W;
  const WallArrays a{p.x.data(), p.y.data(), p.radius.data(), p.v.data(), p.a.data()};
  int i = lo;
  if constexpr (variant == Isa::avx2) i = walls_avx2<sized>(w, a, W, yb, vw, kick, lo, hi);
  if constexpr (variant == Isa::avx512) i = walls_avx512<sized>(w, a, W, yb, vw, kick, lo, hi);
  // Plain branches: few particles touch a wall, mostly the same ones as in
  // the step before, so the branches are well predicted.
  for (; i < hi; ++i) {
    for_each_wall_contact(w, sized ? a.radius[i] : w.radius, W, yb, a.x[i], a.y[i], [&](const Contact& c) {
      const ContactForce f = c.force(a.v[2 * i], a.v[2 * i + 1] - vw);
      a.a[2 * i] += f.fx;
      a.a[2 * i + 1] += f.fy;
    });
    if (kick) {
      a.v[2 * i] += *kick * a.a[2 * i];
      a.v[2 * i + 1] += *kick * a.a[2 * i + 1];
    }
  }
}

// The three variants (sim/dispatch.hpp), written out as the vector ones
// call intrinsics.
template <bool sized>
void wall_forces_baseline(const Vessel& v, const WallLaw& w, double yb, double vw, std::optional<double> kick, int lo,
                          int hi, Particles& p) {
  wall_forces<sized, Isa::baseline>(v, w, yb, vw, kick, lo, hi, p);
}
template <bool sized>
[[gnu::target("avx2")]] void wall_forces_avx2(const Vessel& v, const WallLaw& w, double yb, double vw,
                                              std::optional<double> kick, int lo, int hi, Particles& p) {
  wall_forces<sized, Isa::avx2>(v, w, yb, vw, kick, lo, hi, p);
}
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] void wall_forces_avx512(const Vessel& v, const WallLaw& w, double yb,
                                                                 double vw, std::optional<double> kick, int lo, int hi,
                                                                 Particles& p) {
  wall_forces<sized, Isa::avx512>(v, w, yb, vw, kick, lo, hi, p);
}

}  // namespace

void add_wall_forces(const Vessel& v, const WallLaw& w, double yb, double vw, int lo, int hi, Particles& p,
                     std::optional<double> kick) {
  if (w.sized)
    pick(&wall_forces_baseline<true>, &wall_forces_avx2<true>, &wall_forces_avx512<true>)(v, w, yb, vw, kick, lo, hi,
                                                                                          p);
  else
    pick(&wall_forces_baseline<false>, &wall_forces_avx2<false>, &wall_forces_avx512<false>)(v, w, yb, vw, kick, lo, hi,
                                                                                             p);
}

double wall_potential_energy(const Vessel& v, const WallLaw& w, double t, const Particles& p) {
  const double yb = v.bottom_y(t);
  double u = 0;
  for (int i = 0; i < p.size(); ++i)
    for_each_wall_contact(w, w.sized ? p.radius[i] : w.radius, v.W, yb, p.x[i], p.y[i],
                          [&](const Contact& c) { u += c.energy(); });
  return u;
}

}  // namespace grainflow::sim
