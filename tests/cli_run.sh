#!/usr/bin/env bash
# `grainflow run`: progress on stderr only, stdout pure JSON, --quiet, --out.
#   tests/cli_run.sh path/to/grainflow      (ctest -R cli_run)
# A tiny run (30 particles, 10 periods, well under a second).
set -euo pipefail
bin=$(realpath "$1")
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
run=("$bin" run --particles 30 --periods-transient 2 --periods-measure 8 --snapshot-every 4)
failed=0
check() {  # check "what" command...
  local what=$1; shift
  if "$@"; then echo "ok   $what"; else echo "FAIL $what"; failed=1; fi
}
is_json() { python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$1"; }

# A pseudo-terminal on stderr (script runs the command on one; stdout goes to a file).
script -q -e -c "$(printf '%q ' "${run[@]}") > $dir/tty.json" "$dir/tty.log" > /dev/null
check "on a terminal the bar is redrawn in place with phase, periods, speed and time left" \
  grep -q $'\r''measuring \[#*\.*\] 10/10 periods, [0-9.e+]* particle-steps/s, [0-9:]* left' "$dir/tty.log"
check "on a terminal the bar starts with the settling phase" grep -q 'settling' "$dir/tty.log"
check "on a terminal stdout is still the JSON alone" is_json "$dir/tty.json"

"${run[@]}" > "$dir/plain.json" 2> "$dir/plain.err"
check "without a terminal stdout is the JSON alone" is_json "$dir/plain.json"
check "the flow field is under flow, and the same under its old name field for this release" python3 -c '
import json, sys
j = json.load(open(sys.argv[1]))
sys.exit(not (j["flow"]["cells"] and j["flow"] == j["field"]))' "$dir/plain.json"
check "without a terminal stderr has a line per 10% of the periods" \
  test "$(grep -c '^grainflow run: \(transient\|measuring\) *[0-9]*0%: [0-9]*/10 periods, .* left$' "$dir/plain.err")" = 10
check "without a terminal no line is redrawn" bash -c "! grep -q $'\r' '$dir/plain.err'"

"${run[@]}" --quiet > "$dir/quiet.json" 2> "$dir/quiet.err"
check "--quiet leaves stderr empty" test ! -s "$dir/quiet.err"
check "--quiet keeps the JSON" is_json "$dir/quiet.json"

"${run[@]}" --quiet --out "$dir/files" > "$dir/out.json"
check "--out writes result.json equal to stdout" cmp -s "$dir/out.json" "$dir/files/result.json"
check "--out writes the flow field as CSV and VTK" \
  bash -c "head -1 '$dir/files/flow.csv' | grep -qx 'X,Y,jx,jy' && grep -q '^VECTORS J double$' '$dir/files/flow.vtk'"
# Snapshots: the settled bed and periods 0, 4, 8.
check "--out writes every snapshot into trajectory.dump" test "$(grep -c '^ITEM: TIMESTEP$' "$dir/files/trajectory.dump")" = 4
check "--out writes a VTK file per snapshot" \
  bash -c "for n in 0 1 2 3; do grep -q '^DATASET POLYDATA$' '$dir/files/snapshot-'\$n'.vtk' || exit 1; done"
exit $failed
