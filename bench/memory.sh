#!/bin/sh
# Bytes per particle at large N, two ways:
#   core: the DEM state and its neighbour list, the peak resident set of a
#         grainflow_bench child (settling, warm-up, one period of fixed-dt
#         steps) over the child's resident set before it made the bed;
#   run:  a service job's sim::run (grainflow_bench --run N PERIODS: the
#         settling, then PERIODS measured periods, no snapshots or
#         checkpoints), its whole peak resident set (/usr/bin/time) less
#         that of the same run at N = 100 (the process: libraries, stacks).
# The run adds the flow accumulators: J(X,Y) on W/d x rows cells, for the
# sum, the open block and each complete block (up to 64, sim/flow.hpp).
#
#   usage: sh bench/memory.sh [BENCH]   (default build/grainflow_bench)
#   env:   NS (default "100000"), PERIODS (default 1)
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
BENCH=${1:-$root/build/grainflow_bench}
NS=${NS:-100000}
PERIODS=${PERIODS:-1}
peak_kb() { /usr/bin/time -f %M "$@" 2>&1 >/dev/null | tail -n 1; }
base=$(peak_kb "$BENCH" --run 100 "$PERIODS")
echo "| N | core bytes/particle | run peak (kB) | run bytes/particle over the process ($base kB) |"
echo "|---|---|---|---|"
for N in $NS; do
  core=$("$BENCH" --child "$N" 1 2746 1 | awk '{ print $NF }')
  run=$(peak_kb "$BENCH" --run "$N" "$PERIODS")
  echo "$N $core $run $base" | awk '{ printf "| %d | %.1f | %d | %.1f |\n", $1, $2 / $1, $3, ($3 - $4) * 1024 / $1 }'
done
