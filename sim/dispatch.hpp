#pragma once
// Run-time choice of the instruction set for the hot loops of a step (the
// contact pass, the rebuild test, the kicks and drift, the walls), so that
// one portable x86-64 binary uses the widest vectors of the CPU it runs on.
// Each such loop is compiled three times, for baseline x86-64 (SSE2), AVX2
// and AVX-512, from one body (GRAINFLOW_VARIANTS below), and a call goes to
// the variant in use. The variants give the same bits: the whole build has
// -ffp-contract=off (no fused multiply-add), and the loops add in the same
// order in every variant (elementwise, or a force per pair in pair order;
// the one reduction is an exact OR of comparisons).
//
// The variant in use is the widest the CPU supports, or the one that the
// environment variable GRAINFLOW_ISA (baseline, avx2, avx512) names when
// the process starts, if the CPU supports it (else the widest it does, with
// a line on stderr). set_isa switches it, for tests and benchmarks.

#include <atomic>
#include <optional>
#include <string_view>

namespace grainflow::sim {

enum class Isa { baseline, avx2, avx512 };

const char* isa_name(Isa);
std::optional<Isa> parse_isa(std::string_view);
// Whether this CPU (and the OS, for the registers) runs the variant.
bool isa_supported(Isa);
namespace detail {
// Set from GRAINFLOW_ISA at static initialisation (sim/dispatch.cpp); a
// read before that sees baseline, which gives the same results.
extern std::atomic<Isa> current_isa;
}  // namespace detail

// The variant the hot loops use now: read at every hot loop's call (a few
// per step), relaxed, as set_isa is meant for a process that is not
// stepping a system at that moment.
inline Isa isa() { return detail::current_isa.load(std::memory_order_relaxed); }
// Uses `isa` from now on; false (and no change) if the CPU lacks it.
bool set_isa(Isa);
// The variant a process starts with when GRAINFLOW_ISA is `requested`
// (null or empty: unset), and the complaint to print, if any.
struct IsaChoice {
  Isa isa;
  const char* complaint;  // null, or why `requested` was not taken
};
IsaChoice choose_isa(const char* requested);

// f(variant) for the variant in use: the dispatch of every hot loop.
template <class F>
F* pick(F* baseline, F* avx2, F* avx512) {
  switch (isa()) {
    case Isa::avx512: return avx512;
    case Isa::avx2: return avx2;
    default: return baseline;
  }
}

}  // namespace grainflow::sim

// The AVX-512 subsets that -march=x86-64-v4 has (F, CD, VL, DQ, BW).
#define GRAINFLOW_TARGET_AVX512 "avx512f,avx512cd,avx512vl,avx512dq,avx512bw"

// Defines name(PARAMS) that calls body(ARGS) in the variant in use: body is
// an inline function (marked always_inline) compiled into each of the three
// variants. PARAMS and ARGS are parenthesised lists. A body whose vector
// variants call intrinsics (sim/contact.cpp, sim/vessel.cpp) writes its three out instead:
// an intrinsic cannot be inlined into the baseline one.
#define GRAINFLOW_VARIANTS(ret, name, body, PARAMS, ARGS)                                                             \
  namespace name##_variants {                                                                                         \
    ret baseline PARAMS { return body ARGS; }                                                                         \
    [[gnu::target("avx2")]] ret avx2 PARAMS { return body ARGS; }                                                     \
    [[gnu::target(GRAINFLOW_TARGET_AVX512)]] ret avx512 PARAMS { return body ARGS; }                                  \
  }                                                                                                                   \
  ret name PARAMS {                                                                                                   \
    return ::grainflow::sim::pick(&name##_variants::baseline, &name##_variants::avx2, &name##_variants::avx512) ARGS; \
  }
