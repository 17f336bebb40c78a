#include "sim/vessel.hpp"

#include "sim/contact.hpp"
#include "sim/dispatch.hpp"

#include <cmath>
#include <immintrin.h>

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

// The wall test of for_each_wall_contact, x < r || W - x < r || y - y_b <
// r, for the slots lo, lo + 4, ... in blocks of 4 (AVX2) or 8 (AVX-512),
// with the scalar test's operations lane by lane (the same particles), and
// touch(i) for the slots that pass, in increasing order: bits of a mask
// one by one, as only about a third of the particles touch a wall. Returns
// the first slot not tested; the scalar loop does the rest.
template <bool sized, class F>
[[gnu::target("avx2")]] int touching_walls_avx2(const ParticleArrays& a, double r, double W, double yb, int lo, int hi,
                                                F&& touch) {
  const __m256d rv = _mm256_set1_pd(r), Wv = _mm256_set1_pd(W), ybv = _mm256_set1_pd(yb);
  int i = lo;
  for (; i + 4 <= hi; i += 4) {
    const __m256d x = _mm256_loadu_pd(a.x + i), y = _mm256_loadu_pd(a.y + i);
    const __m256d ri = sized ? _mm256_loadu_pd(a.radius + i) : rv;
    const __m256d any = _mm256_or_pd(
        _mm256_or_pd(_mm256_cmp_pd(x, ri, _CMP_LT_OQ), _mm256_cmp_pd(_mm256_sub_pd(Wv, x), ri, _CMP_LT_OQ)),
        _mm256_cmp_pd(_mm256_sub_pd(y, ybv), ri, _CMP_LT_OQ));
    for (unsigned mask = unsigned(_mm256_movemask_pd(any)); mask != 0; mask &= mask - 1)
      touch(i + int(__builtin_ctz(mask)));
  }
  return i;
}

template <bool sized, class F>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] int touching_walls_avx512(const ParticleArrays& a, double r, double W,
                                                                   double yb, int lo, int hi, F&& touch) {
  const __m512d rv = _mm512_set1_pd(r), Wv = _mm512_set1_pd(W), ybv = _mm512_set1_pd(yb);
  int i = lo;
  for (; i + 8 <= hi; i += 8) {
    const __m512d x = _mm512_loadu_pd(a.x + i), y = _mm512_loadu_pd(a.y + i);
    const __m512d ri = sized ? _mm512_loadu_pd(a.radius + i) : rv;
    const unsigned any = unsigned(_mm512_cmp_pd_mask(x, ri, _CMP_LT_OQ)) |
                         unsigned(_mm512_cmp_pd_mask(_mm512_sub_pd(Wv, x), ri, _CMP_LT_OQ)) |
                         unsigned(_mm512_cmp_pd_mask(_mm512_sub_pd(y, ybv), ri, _CMP_LT_OQ));
    for (unsigned mask = any; mask != 0; mask &= mask - 1) touch(i + int(__builtin_ctz(mask)));
  }
  return i;
}

// `sized`: each disk's own radius, else the law's (a separate instance, so
// that the monodisperse loop reads no radii). The vessel moves at
// v_w = (0, vw). Each particle's wall forces are added to its own a in the
// same order in every variant: the same bits.
template <bool sized, Isa variant>
[[gnu::always_inline]] inline void wall_forces(const Vessel& v, const WallLaw& law, double yb, double vw, int lo,
                                               int hi, Particles& p) {
  const WallLaw w = law;  // a local copy: no store to a can change it
  const double W = v.W;
  const ParticleArrays a = arrays_of(p);
  const auto touch = [&](int i) {
    for_each_wall_contact(w, sized ? a.radius[i] : w.radius, W, yb, a.x[i], a.y[i], [&](const Contact& c) {
      const ContactForce f = c.force(a.vx[i], a.vy[i] - vw);
      a.ax[i] += f.fx;
      a.ay[i] += f.fy;
    });
  };
  int i = lo;
  if constexpr (variant == Isa::avx2) i = touching_walls_avx2<sized>(a, w.radius, W, yb, lo, hi, touch);
  if constexpr (variant == Isa::avx512) i = touching_walls_avx512<sized>(a, w.radius, W, yb, lo, hi, touch);
  // Plain branches: few particles touch a wall, mostly the same ones as in
  // the step before, so the branches are well predicted.
  for (; i < hi; ++i) touch(i);
}

// The three variants (sim/dispatch.hpp), written out as the vector ones
// call intrinsics.
template <bool sized>
void wall_forces_baseline(const Vessel& v, const WallLaw& w, double yb, double vw, int lo, int hi, Particles& p) {
  wall_forces<sized, Isa::baseline>(v, w, yb, vw, lo, hi, p);
}
template <bool sized>
[[gnu::target("avx2")]] void wall_forces_avx2(const Vessel& v, const WallLaw& w, double yb, double vw, int lo, int hi,
                                              Particles& p) {
  wall_forces<sized, Isa::avx2>(v, w, yb, vw, lo, hi, p);
}
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] void wall_forces_avx512(const Vessel& v, const WallLaw& w, double yb,
                                                                 double vw, int lo, int hi, Particles& p) {
  wall_forces<sized, Isa::avx512>(v, w, yb, vw, lo, hi, p);
}

}  // namespace

void add_wall_forces(const Vessel& v, const WallLaw& w, double yb, double vw, int lo, int hi, Particles& p) {
  if (w.sized)
    pick(&wall_forces_baseline<true>, &wall_forces_avx2<true>, &wall_forces_avx512<true>)(v, w, yb, vw, lo, hi, p);
  else
    pick(&wall_forces_baseline<false>, &wall_forces_avx2<false>, &wall_forces_avx512<false>)(v, w, yb, vw, lo, hi, p);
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
