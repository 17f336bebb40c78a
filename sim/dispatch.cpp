#include "sim/dispatch.hpp"

#include <cstdio>
#include <cstdlib>

namespace grainflow::sim {

namespace {

Isa widest_supported() {
  if (isa_supported(Isa::avx512)) return Isa::avx512;
  if (isa_supported(Isa::avx2)) return Isa::avx2;
  return Isa::baseline;
}

Isa initial_isa() {
  const char* env = std::getenv("GRAINFLOW_ISA");
  const IsaChoice c = choose_isa(env);
  if (c.complaint)
    std::fprintf(stderr, "grainflow: GRAINFLOW_ISA=%s %s; using %s\n", env, c.complaint, isa_name(c.isa));
  return c.isa;
}

}  // namespace

std::atomic<Isa> detail::current_isa{initial_isa()};

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::avx512: return "avx512";
    case Isa::avx2: return "avx2";
    default: return "baseline";
  }
}

std::optional<Isa> parse_isa(std::string_view s) {
  for (Isa isa : {Isa::baseline, Isa::avx2, Isa::avx512})
    if (s == isa_name(isa)) return isa;
  return std::nullopt;
}

bool isa_supported(Isa isa) {
  // __builtin_cpu_supports checks the CPU's flags and that the OS saves
  // the registers (XCR0); the init makes it safe before constructors too.
  __builtin_cpu_init();
  switch (isa) {
    case Isa::avx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512cd") &&
             __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512bw");
    case Isa::avx2: return __builtin_cpu_supports("avx2");
    default: return true;
  }
}

IsaChoice choose_isa(const char* requested) {
  const Isa widest = widest_supported();
  if (!requested || !*requested) return {widest, nullptr};
  const std::optional<Isa> want = parse_isa(requested);
  if (!want) return {widest, "is not one of baseline, avx2, avx512"};
  if (!isa_supported(*want)) return {widest, "is not supported by this CPU"};
  return {*want, nullptr};
}

bool set_isa(Isa isa) {
  if (!isa_supported(isa)) return false;
  detail::current_isa.store(isa, std::memory_order_relaxed);
  return true;
}

}  // namespace grainflow::sim
