#!/bin/sh
# grainflow side by side with LAMMPS on the same model, the same N, W, dt and
# number of steps: the deck ../shared/peers/lammps/in.taguchi in bench mode
# (as its bench.sh runs it), then grainflow_bench, one after the other for
# each N. Prints a markdown table of particle-steps/s and their ratio, per
# second of wall time and per second of CPU time: on a shared machine the
# wall time includes the time a process waited for a core (LAMMPS reports
# its "CPU use" percentage; grainflow_bench measures its CPU time).
#
# Each timed run is a process of its own (settling, one period of warm-up,
# one timed run), LAMMPS and grainflow in turn, REPS rounds: on this VM a
# process runs at one of two speeds some 30% apart, kept for its lifetime,
# so the runs of one process are not independent. The table gives the
# median rate of each code and the median, lowest and highest ratio of the
# rounds.
#
#   usage: sh bench/vs_lammps.sh
#   env:   BUILD (build dir with grainflow_bench, default build), NS (default
#          "100 1000 10000 100000"), REPS (rounds per N; default 5),
#          DECK (default ../shared/peers/lammps/in.taguchi)
#
# Installs Debian's lammps (as root) if lmp is missing. Both codes run one
# thread: LAMMPS is the Open MPI build run as a single rank without mpirun.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${BUILD:-$root/build}
NS=${NS:-"100 1000 10000 100000"}
REPS=${REPS:-5}
DECK=${DECK:-$root/../shared/peers/lammps/in.taguchi}
export OMP_NUM_THREADS=1

if ! command -v lmp >/dev/null 2>&1; then
  echo "installing lammps" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps >/dev/null
fi
[ -x "$BUILD/grainflow_bench" ] || cmake --build "$BUILD" --target grainflow_bench

# shared/ may be read-only: LAMMPS runs in a scratch directory.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$DECK" "$work/in.taguchi"

median() { sort -g | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }

echo "| N | steps | grainflow | LAMMPS | ratio | ratio low-high | grainflow (cpu) | LAMMPS (cpu) | ratio (cpu) |"
echo "|---|---|---|---|---|---|---|---|---|"
for N in $NS; do
  W=$(awk "BEGIN { print 26 * $N / 100 }")
  # As bench.sh: about 1.4e8 particle-steps, rounded up to whole periods
  # (the cost of a step depends on the drive phase), at least one period.
  STEPS=$(awk "BEGIN { T = 2 * 3.141592653589793 / sqrt(1.44 / 1.1); p = int(T / 0.002 + 0.5);
                       k = int(1.4e8 / $N / p); if (k * p * $N < 1.4e8) k++; if (k < 1) k = 1; print k * p }")
  : > "$work/rounds"
  for r in $(seq "$REPS"); do
    (cd "$work" && lmp -in in.taguchi -var mode bench -var N "$N" -var W "$W" -var Gamma 1.44 \
        -var dt 0.002 -var a0 2.1 -var tsetb 10 -var skin 0.4 -var nsteps "$STEPS" -var nrep 1 \
        -log lammps.log -screen none)
    # "Loop time of T ..." then "C% CPU use ...": the rate per wall and per CPU second.
    lammps=$(sed -n '/TAGUCHI BENCH timed run/,$p' "$work/lammps.log" |
             awk -v n="$N" -v s="$STEPS" '/^Loop time/ { t = $4 }
               /% CPU use/ { sub("%", "", $1); printf "%.6g %.6g", n * s / t, n * s / (t * $1 / 100) }')
    ours=$("$BUILD/grainflow_bench" --n "$N" --threads 1 --steps "$STEPS" --reps 1 --rounds 1 |
           awk -v n="$N" '$1 == n { print $4, $8 }')
    echo "$ours $lammps" >> "$work/rounds"
  done
  g=$(awk '{ print $1 }' "$work/rounds" | median); l=$(awk '{ print $3 }' "$work/rounds" | median)
  gc=$(awk '{ print $2 }' "$work/rounds" | median); lc=$(awk '{ print $4 }' "$work/rounds" | median)
  r=$(awk '{ print $1 / $3 }' "$work/rounds" | median)
  rc=$(awk '{ print $2 / $4 }' "$work/rounds" | median)
  lo=$(awk '{ print $1 / $3 }' "$work/rounds" | sort -g | head -1)
  hi=$(awk '{ print $1 / $3 }' "$work/rounds" | sort -g | tail -1)
  echo "$N $STEPS $g $l $r $lo $hi $gc $lc $rc" |
    awk '{ printf "| %d | %d | %.3g | %.3g | %.2f | %.2f-%.2f | %.3g | %.3g | %.2f |\n", $1, $2, $3, $4, $5, $6, $7, $8, $9, $10 }'
done
