#include "sim/contact.hpp"

#include "sim/dispatch.hpp"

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
  return c.pair(rx, ry, d_ij).force(p.vx[i] - p.vx[j], p.vy[i] - p.vy[j]);
}

// F_ij added to i and subtracted from j, for the all-pairs reference.
inline void add_pair(const ContactLaw& c, Particles& p, int i, int j, double& fxi, double& fyi) {
  const std::optional<ContactForce> f = pair_force(c, p, i, j);
  if (!f) return;
  fxi += f->fx;
  fyi += f->fy;
  p.ax[j] -= f->fx;
  p.ay[j] -= f->fy;
}

// The particles' arrays (sim/particles.hpp) and the pair list's slots
// (i, j) of each pair.
struct PairArrays : ParticleArrays {
  const std::int32_t* __restrict pi;
  const std::int32_t* __restrict pj;
};

// For each 4-bit mask of touching lanes, the byte shuffle (_mm_shuffle_epi8)
// that moves the 32-bit lanes whose bit is set to the front, in order.
struct CompressTable {
  alignas(16) std::uint8_t shuffle[16][16];
};
constexpr CompressTable compress_table() {
  CompressTable t{};
  for (int mask = 0; mask < 16; ++mask) {
    int to = 0;
    for (int lane = 0; lane < 4; ++lane)
      if (mask >> lane & 1) {
        for (int b = 0; b < 4; ++b) t.shuffle[mask][4 * to + b] = std::uint8_t(4 * lane + b);
        ++to;
      }
    for (int b = 4 * to; b < 16; ++b) t.shuffle[mask][b] = 0x80;
  }
  return t;
}
constexpr CompressTable compress = compress_table();

// x_i - x_j, y_i - y_j and d_ij of the pairs b, b + 1, ..., b + W - 1, by
// scalar loads (gathers cost more than they save on this AMD core,
// docs/performance.md). The empty asm makes each pair's differences before
// the next pair's slot numbers are loaded: GCC otherwise loads all 2W slot
// numbers first, runs out of general registers at W = 8 and spills them.
template <int W, bool sized>
struct Lanes {
  double rx[W], ry[W], d_ij[W];
  [[gnu::always_inline]] void load(const PairArrays& a, std::size_t b) {
    for (int l = 0; l < W; ++l) {
      const std::int32_t i = a.pi[b + std::size_t(l)], j = a.pj[b + std::size_t(l)];
      rx[l] = a.x[i] - a.x[j];
      ry[l] = a.y[i] - a.y[j];
      if constexpr (sized) d_ij[l] = a.radius[i] + a.radius[j];
      asm volatile("" : "+v"(rx[l]), "+v"(ry[l])::"memory");
    }
  }
};

// A vector of the W values v[0, W).
[[gnu::target("avx2"), gnu::always_inline]] inline __m256d lanes4(const double* v) {
  return _mm256_setr_pd(v[0], v[1], v[2], v[3]);
}
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline __m512d lanes8(const double* v) {
  return _mm512_setr_pd(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
}

// The touching pairs among pairs [0, n - n % 4), picked 4 at a time: r^2 <
// d_ij^2 as in ContactLaw::touching, with the same operations lane by lane
// (the same bits), and the numbers of the touching ones stored in order
// from touch[0]. Returns their number m; the scalar loop picks the rest
// after them. Each store writes 4 numbers, those past the touching ones
// overwritten later or beyond m, and all below n.
template <bool sized>
[[gnu::target("avx2")]] std::size_t pick_touching_avx2(const ContactLaw& c, const PairArrays& a, std::size_t n,
                                                       std::int32_t* __restrict touch) {
  const __m256d d = _mm256_set1_pd(c.d);
  __m128i k = _mm_setr_epi32(0, 1, 2, 3);
  const __m128i four = _mm_set1_epi32(4);
  std::size_t m = 0;
  for (std::size_t b = 0; b + 4 <= n; b += 4) {
    Lanes<4, sized> l;
    l.load(a, b);
    const __m256d rx = lanes4(l.rx), ry = lanes4(l.ry), d_ij = sized ? lanes4(l.d_ij) : d;
    const __m256d r2 = _mm256_add_pd(_mm256_mul_pd(rx, rx), _mm256_mul_pd(ry, ry));
    const int mask = _mm256_movemask_pd(_mm256_cmp_pd(r2, _mm256_mul_pd(d_ij, d_ij), _CMP_LT_OQ));
    const __m128i picked =
        _mm_shuffle_epi8(k, _mm_load_si128(reinterpret_cast<const __m128i*>(compress.shuffle[mask])));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(touch + m), picked);
    m += std::size_t(_mm_popcnt_u32(unsigned(mask)));
    k = _mm_add_epi32(k, four);
  }
  return m;
}

// Which of the pairs b, ..., b + 7 touch, as bits, for pick_touching_avx512.
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512), gnu::always_inline]] inline __mmask8 touching8(const PairArrays& a,
                                                                                       std::size_t b, __m512d d) {
  Lanes<8, sized> l;
  l.load(a, b);
  const __m512d rx = lanes8(l.rx), ry = lanes8(l.ry), d_ij = sized ? lanes8(l.d_ij) : d;
  const __m512d r2 = _mm512_add_pd(_mm512_mul_pd(rx, rx), _mm512_mul_pd(ry, ry));
  return _mm512_cmp_pd_mask(r2, _mm512_mul_pd(d_ij, d_ij), _CMP_LT_OQ);
}

// The same for pairs [0, n - n % 16), 16 at a time: two vectors of 8 pairs
// tested, the numbers of the touching ones among the 16 compressed in one
// register and stored whole (a compressing store to memory is slow on AMD's
// cores; 16 rather than 8 a turn was 2-3% faster, docs/performance.md).
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] std::size_t pick_touching_avx512(const ContactLaw& c, const PairArrays& a,
                                                                          std::size_t n,
                                                                          std::int32_t* __restrict touch) {
  const __m512d d = _mm512_set1_pd(c.d);
  __m512i k = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i sixteen = _mm512_set1_epi32(16);
  std::size_t m = 0;
  for (std::size_t b = 0; b + 16 <= n; b += 16) {
    const __mmask16 mask = __mmask16(touching8<sized>(a, b, d) | unsigned(touching8<sized>(a, b + 8, d)) << 8);
    _mm512_storeu_si512(touch + m, _mm512_maskz_compress_epi32(mask, k));
    m += std::size_t(_mm_popcnt_u32(mask));
    k = _mm512_add_epi32(k, sixteen);
  }
  return m;
}

// The forces of the pairs of `pairs` that touch: first a loop without
// branches that picks the touching pairs out (about a quarter of the listed
// ones; a branch on it would be mispredicted at random), 4 or 16 pairs at a
// time in the AVX2 and AVX-512 variants, then a scalar loop over those only
// (in vectors it was slower, docs/performance.md). `sized`: the contact
// distance r_i + r_j of each pair, else the law's d; a separate instance,
// so that the monodisperse loop reads no radii.
template <bool sized, Isa variant>
[[gnu::always_inline]] inline void pair_forces(const ContactLaw& law, const NeighborList::Pairs& pairs,
                                               std::vector<std::int32_t>& touching, Particles& p) {
  const ContactLaw c = law;  // a local copy: no store to a can change it
  const PairArrays a{arrays_of(p), pairs.i.data(), pairs.j.data()};
  const auto distance = [&](std::int32_t i, std::int32_t j) {
    if constexpr (sized) return a.radius[i] + a.radius[j];
    else return c.d;
  };
  std::int32_t* __restrict touch = touching.data();
  const std::size_t n = pairs.size();
  std::size_t m = 0, k = 0;
  if constexpr (variant == Isa::avx2) {
    m = pick_touching_avx2<sized>(c, a, n, touch);
    k = n - n % 4;
  }
  if constexpr (variant == Isa::avx512) {
    m = pick_touching_avx512<sized>(c, a, n, touch);
    k = n - n % 16;
  }
  for (; k < n; ++k) {
    const std::int32_t i = a.pi[k], j = a.pj[k];
    const double rx = a.x[i] - a.x[j], ry = a.y[i] - a.y[j];
    touch[m] = std::int32_t(k);
    m += ContactLaw::touching(rx * rx + ry * ry, distance(i, j));
  }
  for (std::size_t q = 0; q < m; ++q) {
    const std::int32_t i = a.pi[touch[q]], j = a.pj[touch[q]];
    const ContactForce f =
        c.pair(a.x[i] - a.x[j], a.y[i] - a.y[j], distance(i, j)).force(a.vx[i] - a.vx[j], a.vy[i] - a.vy[j]);
    a.ax[i] += f.fx;
    a.ay[i] += f.fy;
    a.ax[j] -= f.fx;
    a.ay[j] -= f.fy;
  }
}

// The three variants of pair_forces (sim/dispatch.hpp), written out rather
// than with GRAINFLOW_VARIANTS because the body calls a function of its own
// per variant: intrinsics cannot sit in a body compiled for baseline x86-64.
template <bool sized>
void pair_forces_baseline(const ContactLaw& c, const NeighborList::Pairs& pairs, std::vector<std::int32_t>& touching,
                          Particles& p) {
  pair_forces<sized, Isa::baseline>(c, pairs, touching, p);
}
template <bool sized>
[[gnu::target("avx2")]] void pair_forces_avx2(const ContactLaw& c, const NeighborList::Pairs& pairs,
                                              std::vector<std::int32_t>& touching, Particles& p) {
  pair_forces<sized, Isa::avx2>(c, pairs, touching, p);
}
template <bool sized>
[[gnu::target(GRAINFLOW_TARGET_AVX512)]] void pair_forces_avx512(const ContactLaw& c, const NeighborList::Pairs& pairs,
                                                                 std::vector<std::int32_t>& touching, Particles& p) {
  pair_forces<sized, Isa::avx512>(c, pairs, touching, p);
}

void add_pair_forces(const ContactLaw& c, const NeighborList::Pairs& pairs, std::vector<std::int32_t>& touching,
                     Particles& p) {
  if (c.sized)
    pick(&pair_forces_baseline<true>, &pair_forces_avx2<true>, &pair_forces_avx512<true>)(c, pairs, touching, p);
  else pick(&pair_forces_baseline<false>, &pair_forces_avx2<false>, &pair_forces_avx512<false>)(c, pairs, touching, p);
}

}  // namespace

void add_contact_forces(const ContactLaw& c, const NeighborList& nl, int t, Particles& p) {
  add_pair_forces(c, nl.part(t).pairs, nl.part(t).touching, p);
}

// A part's straddling pairs are a strip's boundary (tens of pairs at
// N = 100,000): the plain form.
void add_straddling_forces(const ContactLaw& c, const NeighborList& nl, int t, Straddling side, Particles& p) {
  const NeighborList::Part& own = nl.part(t);
  if (side == Straddling::to_later_parts) {
    for (std::size_t k = 0; k < own.straddling.size(); ++k) {
      const std::int32_t i = own.straddling.i[k];
      if (const std::optional<ContactForce> f = pair_force(c, p, i, own.straddling.j[k])) {
        p.ax[i] += f->fx;
        p.ay[i] += f->fy;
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
        p.ax[j] -= f->fx;
        p.ay[j] -= f->fy;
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
    p.ax[i] += fxi;
    p.ay[i] += fyi;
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
