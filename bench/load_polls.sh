#!/usr/bin/env bash
# Status-poll latency while both workers simulate and another client submits
# jobs (issue 6's target: >= 5000 polls/s, p99 < 10 ms). Unlike bench/load.sh,
# whose wrk latency mixes polls with submissions (each a durable commit),
# wrk here measures the polls alone; a curl loop submits beside it.
#
#   bash bench/load_polls.sh [SECONDS=20] [CONNECTIONS=4]
set -euo pipefail
seconds=${1:-20}
connections=${2:-4}
bin=${GRAINFLOW_BIN:-build/grainflow}
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk >/dev/null; }
tmp=$(mktemp -d)
"$bin" serve --port 0 --db "$tmp/l.db" --workers 2 --connection-threads 8 --max-queued 100000 2> "$tmp/server.log" &
pid=$!
trap 'kill $pid 2>/dev/null; wait $pid 2>/dev/null; rm -rf "$tmp"' EXIT
for _ in $(seq 100); do grep -q "serving on" "$tmp/server.log" && break; sleep 0.1; done
url=$(grep -o 'http://[0-9.:]*' "$tmp/server.log" | head -1)
for _ in 1 2; do curl -s --json '{"periods_measure": 20000, "snapshot_every": 0}' "$url/v1/jobs" >/dev/null; done
id=$(curl -s "$url/v1/jobs?limit=1" | python3 -c 'import json,sys;print(json.load(sys.stdin)["jobs"][0]["id"])')
sleep 2
(end=$((SECONDS + seconds)); while [ $SECONDS -lt $end ]; do
   curl -s -o /dev/null -w '%{http_code}\n' \
     --json '{"periods_transient": 1, "periods_measure": 1, "snapshot_every": 0, "particles": 10}' "$url/v1/jobs"
   sleep 0.02
 done > "$tmp/posts") &
poster=$!
wrk -t2 -c"$connections" -d"${seconds}s" --latency "$url/v1/jobs/$id" | grep -E "Requests/sec|50%|90%|99%|Non-2xx|Socket errors"
wait $poster
acked=$(grep -c '^201$' "$tmp/posts" || true)
stored=$(curl -s "$url/metrics" | awk '/^grainflow_jobs\{/ {s += $2} END {print s}')
echo "submissions beside the polls: $(wc -l < "$tmp/posts") sent, $acked acknowledged; jobs stored: $stored (expected $((acked + 2)))"
echo "$(curl -s "$url/metrics" | grep '^grainflow_workers_busy') (both workers simulating throughout)"
