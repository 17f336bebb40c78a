#!/bin/sh
# Instructions per particle-step of grainflow_bench's timed steps, counted by
# cachegrind (no hardware counters on this VM, and counts do not move with
# the load of other processes as wall time does). Two child runs of the same
# N, one with P1 periods and one with P2 periods; the difference of their
# instruction counts over the difference of their particle-steps leaves out
# the setup, the settling and the warm-up period.
#
#   usage: sh bench/instructions.sh [BENCH]   (default build/grainflow_bench)
#   env:   NS (default "100 10000"), P1, P2 (periods, default 1 and 3),
#          GRAINFLOW_ISA (the variant to count, sim/dispatch.hpp),
#          MODE (step: grainflow_bench's timed steps, sim::step with a fixed
#          dt; run: a service job's sim::run, adaptive dt, sample times,
#          cancel checks and progress reports; default step)
#
# valgrind 3.19 knows no AVX-512: under it the dispatch sees a CPU without
# it and takes the AVX2 variant at most, and a -march=native build for an
# AVX-512 machine cannot be counted.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
BENCH=${1:-$root/build/grainflow_bench}
NS=${NS:-"100 10000"}
P1=${P1:-1}
P2=${P2:-3}
per=2746  # steps per period of the bench case, dt = 0.002
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
MODE=${MODE:-step}
count() {  # N periods -> instructions of the whole child process
  if [ "$MODE" = run ]; then set -- --run "$1" "$2"; else set -- --child "$1" 1 $(($2 * per)) 1; fi
  valgrind --tool=cachegrind --cache-sim=no --cachegrind-out-file="$work/out" "$BENCH" "$@" > /dev/null 2> "$work/log"
  awk '/^summary:/ { print $2 }' "$work/out"
}
echo "| N | instructions per particle-step |"
echo "|---|---|"
for N in $NS; do
  a=$(count "$N" "$P1")
  b=$(count "$N" "$P2")
  echo "$N $a $b" | awk -v per="$per" -v p1="$P1" -v p2="$P2" \
    '{ printf "| %d | %.1f |\n", $1, ($3 - $2) / ($1 * per * (p2 - p1)) }'
done
