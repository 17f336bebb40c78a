#include "sim/contact.hpp"

#include "sim/dispatch.hpp"

#include <algorithm>
#include <cstdint>
#include <immintrin.h>
#include <optional>
#include <vector>

namespace grainflow::sim {

namespace {

// F_ij of the slots i and j, if they touch: the plain form, one pair at a
// time, with the operations of the vector passes (the same bits).
inline std::optional<ContactForce> pair_force(const ContactLaw& c, const Particles& p, int i, int j) {
  const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j], d_ij = c.distance(p, i, j);
  if (!ContactLaw::touching(rx * rx + ry * ry, d_ij)) return std::nullopt;
  return c.pair(rx, ry, d_ij).force(p.v[2 * i] - p.v[2 * j], p.v[2 * i + 1] - p.v[2 * j + 1]);
}

// F_ij added to i and subtracted from j, for the all-pairs reference.
inline void add_pair(const ContactLaw& c, Particles& p, int i, int j, double& fxi, double& fyi) {
  const std::optional<ContactForce> f = pair_force(c, p, i, j);
  if (!f) return;
  fxi += f->fx;
  fyi += f->fy;
  p.a[2 * j] -= f->fx;
  p.a[2 * j + 1] -= f->fy;
}

// The particles' arrays (sim/particles.hpp) and the pair list's slots
// (i, j) of each pair.
struct PairArrays : ParticleArrays {
  const std::int32_t* __restrict pi;
  const std::int32_t* __restrict pj;
  std::int32_t slots;  // the particles' arrays' length
};

// d_ij of the slots i and j, as ContactLaw::distance, with `sized` known at
// compile time: the monodisperse passes read no radii.
template <bool sized>
[[gnu::always_inline]] inline double distance(const ContactLaw& c, const PairArrays& a, std::int32_t i,
                                              std::int32_t j) {
  if constexpr (sized) return a.radius[i] + a.radius[j];
  else return c.d;
}

// For each 4-bit mask of touching lanes, what moves the lanes whose bit is
// set to the front, in order: for 32-bit lanes (slots) the byte shuffle of
// _mm_shuffle_epi8 (0x80 clears the rest), for 64-bit lanes (differences)
// the 32-bit permutation of _mm256_permutevar8x32_epi32.
struct CompressTables {
  alignas(16) std::uint8_t bytes[16][16];
  alignas(32) std::int32_t dwords[16][8];
};
constexpr CompressTables compress_tables() {
  CompressTables t{};
  for (int mask = 0; mask < 16; ++mask) {
    int to = 0;
    for (int lane = 0; lane < 4; ++lane)
      if (mask >> lane & 1) {
        for (int b = 0; b < 4; ++b) t.bytes[mask][4 * to + b] = std::uint8_t(4 * lane + b);
        for (int w = 0; w < 2; ++w) t.dwords[mask][2 * to + w] = 2 * lane + w;
        ++to;
      }
    for (int b = 4 * to; b < 16; ++b) t.bytes[mask][b] = 0x80;
  }
  return t;
}
constexpr CompressTables compress = compress_tables();

// A block of listed pairs in turn: the touching ones among them picked
// out, in pair order, with their x_i - x_j, y_i - y_j (and d_ij, sized),
// so that the spring and the scatter that follow read them in order
// instead of loading the positions by slot again. Fixed-size scratch on
// the stack (in L1: 6.4 KB, 8.5 KB sized), and so no per-pair array in the
// list. The whole-vector stores past the touching ones stay inside the
// block: a turn of 4, 8 or 16 pairs starts with at most as many pairs
// picked as tested, and the block is a whole number of turns.
template <bool sized>
struct Picked {
  static constexpr std::size_t block = 256;  // listed pairs
  static_assert(block % 16 == 0, "a block is a whole number of the widest picking's turns");
  std::size_t m = 0;                            // touching pairs picked
  alignas(64) std::int32_t i[block], j[block];  // their slots
  alignas(64) double fx[block], fy[block];      // x_i - x_j, y_i - y_j; then the spring's s (x_i - x_j), s (y_i - y_j)
  alignas(64) double d_ij[sized ? block : 1];   // their contact distances
};

// x_i - x_j, y_i - y_j and d_ij of pair b, by scalar loads, for the AVX2
// picking (gathers cost more than they save on this AMD core,
// docs/performance.md). The empty asm has each pair's differences formed
// in vector registers there; without it GCC loaded all the slot numbers of
// a turn first, which at 8 pairs a turn ran out of general registers and
// spilled. It does not order the loads itself: GCC 12 emits each pair's
// loads in turn (the disassembly).
template <bool sized>
[[gnu::always_inline]] inline void lane(const PairArrays& a, std::size_t b, double& rx, double& ry, double& d_ij) {
  const std::int32_t i = a.pi[b], j = a.pj[b];
  rx = a.x[i] - a.x[j];
  ry = a.y[i] - a.y[j];
  d_ij = sized ? a.radius[i] + a.radius[j] : 0.0;
  asm volatile("" : "+v"(rx), "+v"(ry));
}

// The same for the pairs b, ..., b + 3, as vectors, put together from
// scalars: from arrays of lanes instead, GCC kept the arrays on the stack
// and read each back as a whole vector, a failed store forwarding per
// vector (docs/performance.md).
struct Lanes4 {
  __m256d rx, ry, d_ij;
};
template <bool sized>
[[gnu::target("avx2"), gnu::always_inline]] inline Lanes4 lanes4(const PairArrays& a, std::size_t b) {
  double x0, y0, d0, x1, y1, d1, x2, y2, d2, x3, y3, d3;
  lane<sized>(a, b, x0, y0, d0);
  lane<sized>(a, b + 1, x1, y1, d1);
  lane<sized>(a, b + 2, x2, y2, d2);
  lane<sized>(a, b + 3, x3, y3, d3);
  return {_mm256_setr_pd(x0, x1, x2, x3), _mm256_setr_pd(y0, y1, y2, y3), _mm256_setr_pd(d0, d1, d2, d3)};
}

// v[j_0], ..., v[j_7] as a vector, by scalar loads, two to an xmm register.
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline __m512d gather8(const double* v,
                                                                                    const std::int32_t* j) {
  const __m128d v01 = _mm_loadh_pd(_mm_load_sd(v + j[0]), v + j[1]),
                v23 = _mm_loadh_pd(_mm_load_sd(v + j[2]), v + j[3]),
                v45 = _mm_loadh_pd(_mm_load_sd(v + j[4]), v + j[5]),
                v67 = _mm_loadh_pd(_mm_load_sd(v + j[6]), v + j[7]);
  const __m256d v03 = _mm256_insertf128_pd(_mm256_castpd128_pd256(v01), v23, 1),
                v47 = _mm256_insertf128_pd(_mm256_castpd128_pd256(v45), v67, 1);
  return _mm512_insertf64x4(_mm512_castpd256_pd512(v03), v47, 1);
}

// v[0, 16), masked by lo and hi, in two registers; at(k) is v[k_0], ...,
// v[k_7] for k_l < 16.
struct Window {
  __m512d lo, hi;
  [[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] __m512d at(__m512i k) const {
    return _mm512_permutex2var_pd(lo, k, hi);
  }
};
// The upper half's address is formed as an integer: near the arrays' end
// v + 8 would lie past them, which C++ leaves undefined even unread (its
// mask is then 0, and a masked-off lane neither reads nor faults).
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline Window window(const double* v, __mmask8 lo,
                                                                                  __mmask8 hi) {
  const auto upper = reinterpret_cast<const double*>(reinterpret_cast<std::uintptr_t>(v) + 8 * sizeof(double));
  return {_mm512_maskz_loadu_pd(lo, v), _mm512_maskz_loadu_pd(hi, upper)};
}

// x_i - x_j, y_i - y_j and d_ij of the pairs b, ..., b + 7, as vectors,
// from a window of the 16 slots from the first pair's i on: the list is by
// i, about 2.3 pairs to an i, so their i nearly always span fewer than 16
// slots; and in a bed wider than high, whose cells are numbered column by
// column with a few cells to a column, their j (> i) nearly always lie
// inside the window too (98-99% of the 8-pair groups in the bench's beds
// of width 26 N / 100, N = 100 to 100,000). x_i, y_i (r_i) are then two
// vector loads of the window and a permutation each, and x_j, y_j (r_j)
// the same where the window holds them, else loaded by slot (gather8), as
// are the i where they span 16 or more. The window's loads are masked to
// the arrays' length, as near the last slots the 16 run past it; every i
// and j is below it, so no masked-off lane is ever picked. The
// differences are those of the scalar form, lane by lane: the same bits.
struct Lanes8 {
  __m512d rx, ry, d_ij;
};
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline Lanes8 lanes8(const PairArrays& a, std::size_t b) {
  const std::int32_t *i = a.pi + b, *j = a.pj + b, first = i[0];
  if (i[7] - first >= 16)
    return {_mm512_sub_pd(gather8(a.x, i), gather8(a.x, j)), _mm512_sub_pd(gather8(a.y, i), gather8(a.y, j)),
            sized ? _mm512_add_pd(gather8(a.radius, i), gather8(a.radius, j)) : _mm512_setzero_pd()};
  const __m256i from = _mm256_set1_epi32(first);
  const __m256i i_at = _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(i)), from),
                j_at = _mm256_sub_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(j)), from);
  const bool j_inside = _mm256_movemask_epi8(_mm256_cmpgt_epi32(j_at, _mm256_set1_epi32(15))) == 0;
  const __m512i i8 = _mm512_cvtepi32_epi64(i_at), j8 = _mm512_cvtepi32_epi64(j_at);
  const unsigned in = (1u << std::min(16, a.slots - first)) - 1;
  const __mmask8 lo = __mmask8(in), hi = __mmask8(in >> 8);
  const Window x = window(a.x + first, lo, hi), y = window(a.y + first, lo, hi);
  Lanes8 l{_mm512_sub_pd(x.at(i8), j_inside ? x.at(j8) : gather8(a.x, j)),
           _mm512_sub_pd(y.at(i8), j_inside ? y.at(j8) : gather8(a.y, j)), _mm512_setzero_pd()};
  if constexpr (sized) {
    const Window r = window(a.radius + first, lo, hi);
    l.d_ij = _mm512_add_pd(r.at(i8), j_inside ? r.at(j8) : gather8(a.radius, j));
  }
  return l;
}

// The slots of from[0, 4) that `shuffle` (a row of compress.bytes) picks, stored from `to`.
[[gnu::target("avx2"), gnu::always_inline]] inline void store_compressed4(std::int32_t* to, const std::int32_t* from,
                                                                          __m128i shuffle) {
  _mm_storeu_si128(reinterpret_cast<__m128i*>(to),
                   _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(from)), shuffle));
}
// The lanes of v that `lanes` (a row of compress.dwords) picks, stored from `to`.
[[gnu::target("avx2"), gnu::always_inline]] inline void store_compressed4(double* to, __m256d v, __m256i lanes) {
  _mm256_storeu_pd(to, _mm256_castsi256_pd(_mm256_permutevar8x32_epi32(_mm256_castpd_si256(v), lanes)));
}

// The touching pairs among the block's pairs [b, e - (e - b) % 4), picked
// 4 at a time: r^2 < d_ij^2 as in ContactLaw::touching, with the same
// operations lane by lane (the same bits), their slots and differences
// stored in order from out.m. Returns the first pair not tested; the
// scalar loop picks the rest after them. Each store writes 4 lanes, those
// past the touching ones overwritten later or beyond m.
template <bool sized>
[[gnu::target("avx2")]] std::size_t pick_touching_avx2(const ContactLaw& c, const PairArrays& a, std::size_t b,
                                                       std::size_t e, Picked<sized>& out) {
  const __m256d d = _mm256_set1_pd(c.d);
  std::size_t m = out.m;
  for (; b + 4 <= e; b += 4) {
    const Lanes4 l = lanes4<sized>(a, b);
    const __m256d rx = l.rx, ry = l.ry, d_ij = sized ? l.d_ij : d;
    const __m256d r2 = _mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry));
    const int mask = _mm256_movemask_pd(_mm256_cmp_pd(r2, _mm256_mul_pd(d_ij, d_ij), _CMP_LT_OQ));
    const __m128i slots = _mm_load_si128(reinterpret_cast<const __m128i*>(compress.bytes[mask]));
    store_compressed4(out.i + m, a.pi + b, slots);
    store_compressed4(out.j + m, a.pj + b, slots);
    const __m256i lanes = _mm256_load_si256(reinterpret_cast<const __m256i*>(compress.dwords[mask]));
    store_compressed4(out.fx + m, rx, lanes);
    store_compressed4(out.fy + m, ry, lanes);
    if constexpr (sized) store_compressed4(out.d_ij + m, d_ij, lanes);
    m += std::size_t(_mm_popcnt_u32(unsigned(mask)));
  }
  out.m = m;
  return b;
}

// Which of the pairs b, ..., b + 7 touch, as bits; their differences (and
// d_ij) compressed to the front and stored from `at`, for
// pick_touching_avx512.
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline __mmask8 touching8(const PairArrays& a,
                                                                                       std::size_t b, __m512d d,
                                                                                       Picked<sized>& out,
                                                                                       std::size_t at) {
  const Lanes8 l = lanes8<sized>(a, b);
  const __m512d rx = l.rx, ry = l.ry, d_ij = sized ? l.d_ij : d;
  const __m512d r2 = _mm512_add_pd(_mm512_mul_pd(rx, rx), _mm512_mul_pd(ry, ry));
  const __mmask8 mask = _mm512_cmp_pd_mask(r2, _mm512_mul_pd(d_ij, d_ij), _CMP_LT_OQ);
  _mm512_storeu_pd(out.fx + at, _mm512_maskz_compress_pd(mask, rx));
  _mm512_storeu_pd(out.fy + at, _mm512_maskz_compress_pd(mask, ry));
  if constexpr (sized) _mm512_storeu_pd(out.d_ij + at, _mm512_maskz_compress_pd(mask, d_ij));
  return mask;
}

// The same for the pairs [b, e - (e - b) % 8), 16 at a time and a last 8:
// two vectors of 8 pairs tested, the slots of the touching ones among the 16
// compressed in one register and stored whole (a compressing store to
// memory is slow on AMD's cores; 16 rather than 8 a turn was 2-3% faster,
// docs/performance.md).
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] std::size_t pick_touching_avx512(const ContactLaw& c, const PairArrays& a,
                                                                          std::size_t b, std::size_t e,
                                                                          Picked<sized>& out) {
  const __m512d d = _mm512_set1_pd(c.d);
  std::size_t m = out.m;
  for (; b + 16 <= e; b += 16) {
    const __mmask8 lo = touching8<sized>(a, b, d, out, m);
    const __mmask8 hi = touching8<sized>(a, b + 8, d, out, m + std::size_t(_mm_popcnt_u32(lo)));
    const __mmask16 mask = __mmask16(lo | unsigned(hi) << 8);
    _mm512_storeu_si512(out.i + m, _mm512_maskz_compress_epi32(mask, _mm512_loadu_si512(a.pi + b)));
    _mm512_storeu_si512(out.j + m, _mm512_maskz_compress_epi32(mask, _mm512_loadu_si512(a.pj + b)));
    m += std::size_t(_mm_popcnt_u32(mask));
  }
  // 8 of the rest in one turn of 8, not the scalar loop: a list shorter
  // than a block (232 pairs at N = 100) has its 8 left over every step.
  if (b + 8 <= e) {
    const __mmask8 mask = touching8<sized>(a, b, d, out, m);
    const __m256i i = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a.pi + b)),
                  j = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a.pj + b));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.i + m), _mm256_maskz_compress_epi32(mask, i));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out.j + m), _mm256_maskz_compress_epi32(mask, j));
    m += std::size_t(_mm_popcnt_u32(mask));
    b += 8;
  }
  out.m = m;
  return b;
}

// The spring's part of F_ij, s (x_i - x_j, y_i - y_j) with s = k (d_ij - r)
// / r (0 at r = 0), for the picked pairs, in place of their differences:
// Contact's operations (ContactLaw::pair), lane by lane, 4 or 8 pairs at
// once (the same bits: IEEE sqrt and division are exact in any width). The
// lanes past m load zeros, and their results, stored past m inside the
// block, are never read.
template <bool sized>
[[gnu::target("avx2")]] void springs_avx2(const ContactLaw& c, Picked<sized>& t) {
  const __m256d k = _mm256_set1_pd(c.k), d = _mm256_set1_pd(c.d), zero = _mm256_setzero_pd();
  const __m256i lane = _mm256_setr_epi64x(0, 1, 2, 3);
  for (std::size_t q = 0; q < t.m; q += 4) {
    const __m256i in = _mm256_cmpgt_epi64(_mm256_set1_epi64x(std::int64_t(t.m - q)), lane);
    const __m256d rx = _mm256_maskload_pd(t.fx + q, in), ry = _mm256_maskload_pd(t.fy + q, in);
    const __m256d r = _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry)));
    const __m256d delta = _mm256_sub_pd(sized ? _mm256_maskload_pd(t.d_ij + q, in) : d, r);
    const __m256d s = _mm256_and_pd(_mm256_cmp_pd(r, zero, _CMP_GT_OQ), _mm256_div_pd(_mm256_mul_pd(k, delta), r));
    _mm256_store_pd(t.fx + q, _mm256_mul_pd(s, rx));
    _mm256_store_pd(t.fy + q, _mm256_mul_pd(s, ry));
  }
}

template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] void springs_avx512(const ContactLaw& c, Picked<sized>& t) {
  const __m512d k = _mm512_set1_pd(c.k), d = _mm512_set1_pd(c.d), zero = _mm512_setzero_pd();
  for (std::size_t q = 0; q < t.m; q += 8) {
    const __mmask8 in = t.m - q >= 8 ? __mmask8(0xff) : __mmask8((1u << (t.m - q)) - 1);
    const __m512d rx = _mm512_maskz_load_pd(in, t.fx + q), ry = _mm512_maskz_load_pd(in, t.fy + q);
    const __m512d r = _mm512_sqrt_pd(_mm512_add_pd(_mm512_mul_pd(rx, rx), _mm512_mul_pd(ry, ry)));
    const __m512d delta = _mm512_sub_pd(sized ? _mm512_maskz_load_pd(in, t.d_ij + q) : d, r);
    const __mmask8 positive = _mm512_cmp_pd_mask(r, zero, _CMP_GT_OQ);
    const __m512d s = _mm512_maskz_div_pd(positive, _mm512_mul_pd(k, delta), r);
    _mm512_store_pd(t.fx + q, _mm512_mul_pd(s, rx));
    _mm512_store_pd(t.fy + q, _mm512_mul_pd(s, ry));
  }
}

// The forces of the pairs of `pairs` that touch, a block at a time, in the
// vector variants: first a loop without a branch on the contact test that
// picks the touching pairs out (about a quarter of the listed ones; a
// branch on it would be mispredicted at random; lanes8's branches are on
// the list's layout, and predicted), 4 or 16 pairs at a time, then their
// springs in vectors, then the damping and the scatter of F_ij to a_i and
// -F_ij to a_j, scalar, in pair order. `sized`: the contact distance
// r_i + r_j of each pair, else the law's d; a separate instance, so that
// the monodisperse loop reads no radii.
template <bool sized, Isa variant>
[[gnu::always_inline]] inline void pair_forces(const ContactLaw& law, const NeighborList::Pairs& pairs, Particles& p) {
  static_assert(variant != Isa::baseline, "the baseline variant is pair_forces_baseline");
  const ContactLaw c = law;  // a local copy: no store to a can change it
  const PairArrays a{arrays_of(p), pairs.i.data(), pairs.j.data(), p.size()};
  Picked<sized> t;
  const std::size_t n = pairs.size();
  for (std::size_t b = 0; b < n; b += Picked<sized>::block) {
    const std::size_t e = std::min(n, b + Picked<sized>::block);
    t.m = 0;
    std::size_t k = b;
    if constexpr (variant == Isa::avx2) k = pick_touching_avx2<sized>(c, a, b, e, t);
    if constexpr (variant == Isa::avx512) k = pick_touching_avx512<sized>(c, a, b, e, t);
    for (; k < e; ++k) {
      const std::int32_t i = a.pi[k], j = a.pj[k];
      const double rx = a.x[i] - a.x[j], ry = a.y[i] - a.y[j];
      const double d_ij = distance<sized>(c, a, i, j);
      t.i[t.m] = i;
      t.j[t.m] = j;
      t.fx[t.m] = rx;
      t.fy[t.m] = ry;
      if constexpr (sized) t.d_ij[t.m] = d_ij;
      t.m += ContactLaw::touching(rx * rx + ry * ry, d_ij);
    }
    if constexpr (variant == Isa::avx2) springs_avx2<sized>(c, t);
    else springs_avx512<sized>(c, t);
    // F_ij = s (x_i - x_j) - eta (v_i - v_j), as Contact::force, both
    // components at once: v_i and a_i are one 16-byte vector each
    // (Particles), so that a pair takes 7 loads and 2 stores instead of 12
    // and 4 (docs/performance.md, ninth round).
    const __m128d eta = _mm_set1_pd(c.eta);
    for (std::size_t q = 0; q < t.m; ++q) {
      const std::int32_t i = t.i[q], j = t.j[q];
      const __m128d dv = _mm_sub_pd(_mm_load_pd(a.v + 2 * i), _mm_load_pd(a.v + 2 * j));
      const __m128d f = _mm_sub_pd(_mm_setr_pd(t.fx[q], t.fy[q]), _mm_mul_pd(eta, dv));
      _mm_store_pd(a.a + 2 * i, _mm_add_pd(_mm_load_pd(a.a + 2 * i), f));
      _mm_store_pd(a.a + 2 * j, _mm_sub_pd(_mm_load_pd(a.a + 2 * j), f));
    }
  }
}

// The three variants of the contact pass (sim/dispatch.hpp), written out
// rather than with GRAINFLOW_VARIANTS because each calls functions of its
// own: intrinsics cannot sit in a body compiled for baseline x86-64.
//
// Without vectors, the stores of every listed pair's differences and the
// separate springs pass cost more than they save (0.36 s against 0.28 s for
// 300,000 steps at N = 100, docs/performance.md): the baseline variant
// picks only the numbers of the touching pairs of a block, branch-free,
// then evaluates each of them through Contact from the positions.
template <bool sized>
void pair_forces_baseline(const ContactLaw& law, const NeighborList::Pairs& pairs, Particles& p) {
  const ContactLaw c = law;  // a local copy: no store to a can change it
  const PairArrays a{arrays_of(p), pairs.i.data(), pairs.j.data(), p.size()};
  constexpr std::size_t block = Picked<sized>::block;
  std::int32_t touching[block];  // pair numbers from the block's start
  const std::size_t n = pairs.size();
  for (std::size_t b = 0; b < n; b += block) {
    const std::size_t e = std::min(n, b + block);
    std::size_t m = 0;
    for (std::size_t k = b; k < e; ++k) {
      const std::int32_t i = a.pi[k], j = a.pj[k];
      const double rx = a.x[i] - a.x[j], ry = a.y[i] - a.y[j];
      touching[m] = std::int32_t(k - b);
      m += ContactLaw::touching(rx * rx + ry * ry, distance<sized>(c, a, i, j));
    }
    for (std::size_t q = 0; q < m; ++q) {
      const std::size_t k = b + std::size_t(touching[q]);
      const std::int32_t i = a.pi[k], j = a.pj[k];
      const ContactForce f = c.pair(a.x[i] - a.x[j], a.y[i] - a.y[j], distance<sized>(c, a, i, j))
                                 .force(a.v[2 * i] - a.v[2 * j], a.v[2 * i + 1] - a.v[2 * j + 1]);
      a.a[2 * i] += f.fx;
      a.a[2 * i + 1] += f.fy;
      a.a[2 * j] -= f.fx;
      a.a[2 * j + 1] -= f.fy;
    }
  }
}
template <bool sized>
[[gnu::target("avx2")]] void pair_forces_avx2(const ContactLaw& c, const NeighborList::Pairs& pairs, Particles& p) {
  pair_forces<sized, Isa::avx2>(c, pairs, p);
}
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] void pair_forces_avx512(const ContactLaw& c, const NeighborList::Pairs& pairs,
                                                                 Particles& p) {
  pair_forces<sized, Isa::avx512>(c, pairs, p);
}

void add_pair_forces(const ContactLaw& c, const NeighborList::Pairs& pairs, Particles& p) {
  if (c.sized) pick(&pair_forces_baseline<true>, &pair_forces_avx2<true>, &pair_forces_avx512<true>)(c, pairs, p);
  else pick(&pair_forces_baseline<false>, &pair_forces_avx2<false>, &pair_forces_avx512<false>)(c, pairs, p);
}

}  // namespace

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, int t, Particles& p) {
  add_pair_forces(c, nl.part(t).pairs, p);
}

// A part's straddling pairs are a strip's boundary (tens of pairs at
// N = 100,000): the plain form.
void add_straddling_forces(const ContactLaw& c, const NeighborList& nl, int t, Straddling side, Particles& p) {
  const NeighborList::Part& own = nl.part(t);
  if (side == Straddling::to_later_parts) {
    for (std::size_t k = 0; k < own.straddling.size(); ++k) {
      const std::int32_t i = own.straddling.i[k];
      if (const std::optional<ContactForce> f = pair_force(c, p, i, own.straddling.j[k])) {
        p.a[2 * i] += f->fx;
        p.a[2 * i + 1] += f->fy;
      }
    }
    return;
  }
  for (int s = 0; s < t; ++s) {
    const NeighborList::Pairs& q = nl.part(s).straddling;
    for (std::size_t k = 0; k < q.size(); ++k) {
      const std::int32_t j = q.j[k];
      if (j < own.lo || j >= own.hi) continue;
      if (const std::optional<ContactForce> f = pair_force(c, p, q.i[k], j)) {
        p.a[2 * j] -= f->fx;
        p.a[2 * j + 1] -= f->fy;
      }
    }
  }
}

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, Particles& p) {
  for (int t = 0; t < nl.parts(); ++t) {
    add_straddling_forces(c, nl, t, Straddling::from_earlier_parts, p);
    add_contact_forces(c, nl, t, p);
    add_straddling_forces(c, nl, t, Straddling::to_later_parts, p);
  }
}

void add_contact_forces_all_pairs(const ContactLaw& c, Particles& p) {
  for (int i = 0; i < p.size(); ++i) {
    double fxi = 0, fyi = 0;
    for (int j = i + 1; j < p.size(); ++j) add_pair(c, p, i, j, fxi, fyi);
    p.a[2 * i] += fxi;
    p.a[2 * i + 1] += fyi;
  }
}

double contact_potential_energy(const ContactLaw& c, const Particles& p) {
  double u = 0;
  for (int i = 0; i < p.size(); ++i)
    for (int j = i + 1; j < p.size(); ++j) {
      const double rx = p.x[i] - p.x[j], ry = p.y[i] - p.y[j], d_ij = c.distance(p, i, j);
      if (ContactLaw::touching(rx * rx + ry * ry, d_ij)) u += c.pair(rx, ry, d_ij).energy();
    }
  return u;
}

}  // namespace grainflow::sim
