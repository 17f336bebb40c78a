#!/usr/bin/env bash
# The size of one snapshot of N particles in each format, and compressed.
#   bench/format_sizes.sh build/grainflow [N]        (N = 100000 by default)
# One job: N particles in a vessel 400 d wide, settled for 2 time units
# only (the numbers, not the physics, set the sizes: every double has its
# 17 significant digits in the files), no vibrated periods; its settled
# snapshot (index 0) is fetched as JSON, CSV, LAMMPS dump and VTK, each
# plain, with gzip and with brotli.
set -euo pipefail
bin=$(realpath "$1")
n=${2:-100000}
dir=$(mktemp -d)
"$bin" serve --port 0 --db "$dir/jobs.db" --workers 1 2> "$dir/serve.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$dir"' EXIT
for _ in $(seq 100); do url=$(grep -o 'http://[^ ]*' "$dir/serve.log" | head -1) && [ -n "$url" ] && break; sleep 0.1; done
id=$(curl -s --json "{\"particles\": $n, \"width\": 400, \"settle_time_max\": 2, \"periods_transient\": 0,
                      \"periods_measure\": 1, \"snapshot_every\": 0}" "$url/v1/jobs" |
     python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])')
until curl -s "$url/v1/jobs/$id" | grep -q '"state":"\(succeeded\|failed\)"'; do sleep 1; done
base="$url/v1/jobs/$id/snapshots/0"
size() { curl -s -o /dev/null -w '%{size_download}' "$@"; }
printf '%-12s %12s %12s %12s  (bytes, %d particles)\n' format plain gzip brotli "$n"
for suffix in "" .csv .dump .vtk; do
  printf '%-12s %12s %12s %12s\n' "${suffix:-.json}" "$(size "$base$suffix")" \
    "$(size -H 'Accept-Encoding: gzip' "$base$suffix")" "$(size -H 'Accept-Encoding: br' "$base$suffix")"
done
