#!/usr/bin/env bash
# Runs every libFuzzer target for SECONDS (default 20) on a copy of its
# committed seed corpus and prints executions per second. Exits non-zero
# when a target finds a crash, a leak or a failed check; the input that
# did it is kept in build-fuzz/artifacts/ (reproduce: build-fuzz/TARGET FILE).
#
#   bash fuzz/run.sh [SECONDS] [TARGET...]
#
# Builds build-fuzz with clang (GRAINFLOW_FUZZ=ON) first, unless FUZZ_NO_BUILD=1.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_params fuzz_create fuzz_route)

if [ -z "${FUZZ_NO_BUILD:-}" ]; then  # FUZZ_NO_BUILD=1: run the binaries as they are
  if [ ! -f build-fuzz/CMakeCache.txt ]; then
    CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRAINFLOW_FUZZ=ON >/dev/null
  fi
  cmake --build build-fuzz -j2 --target "${targets[@]}" >/dev/null
fi

mkdir -p build-fuzz/artifacts
status=0
for target in "${targets[@]}"; do
  case "$target" in
    fuzz_route) dict=fuzz/route.dict ;;
    *) dict=fuzz/params.dict ;;
  esac
  work=$(mktemp -d)
  cp -r "fuzz/corpus/$target/." "$work/"
  log="build-fuzz/artifacts/$target.log"
  set +e
  # -close_fd_mask=1: the targets' stdout (none expected) stays quiet.
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1 \
    "build-fuzz/$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
      -dict="$dict" -print_final_stats=1 -artifact_prefix="build-fuzz/artifacts/$target-" \
      "$work" >"$log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  corpus=$(ls "$work" | wc -l)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
  if [ $rc -eq 0 ]; then
    printf '%-12s %6s s  %9s execs  %7s execs/s  %s  corpus %s\n' "$target" "$seconds" "${execs:-?}" "${rate:-?}" "$cov" "$corpus"
  else
    printf '%-12s FAILED (exit %s) after %s execs; log %s:\n' "$target" "$rc" "${execs:-?}" "$log"
    grep -E -A25 'ERROR|fuzz check failed|runtime error|Test unit written|deadly signal' "$log" | head -60
    status=1
  fi
  rm -rf "$work"
done
exit $status
