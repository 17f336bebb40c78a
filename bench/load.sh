#!/usr/bin/env bash
# Load test of the running service (issue 6): `grainflow serve --workers 2`
# on a temporary database on loopback, two long runs keeping both workers
# simulating, then wrk for SECONDS with mostly status polls and a few small
# job submissions. Prints requests/s, latency percentiles and errors, then
# checks that every job acknowledged with 201 is in the service.
#
#   bash bench/load.sh [SECONDS=20] [CONNECTIONS=16]
#
# Environment: GRAINFLOW_BIN (default build/grainflow, built if missing),
# POST_EVERY (one POST per this many requests, default 200),
# CONNECTION_THREADS (the server's, default CONNECTIONS: each keep-alive
# connection holds one of its threads), LONG_RUNS (runs kept simulating,
# default 2; 0 measures the HTTP side alone). Also prints the server's CPU
# time per request and the machine's load average: other processes on the
# machine take CPU from the server and the workers alike. Target: >= 5000 polls/s, p99 < 10 ms,
# no errors, no lost jobs.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
connections=${2:-16}
post_every=${POST_EVERY:-200}
connection_threads=${CONNECTION_THREADS:-$connections}
bin=${GRAINFLOW_BIN:-build/grainflow}

if ! command -v wrk >/dev/null; then
  echo "installing wrk" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq --no-install-recommends wrk >/dev/null
fi
if [ ! -x "$bin" ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build -j2 --target grainflow >/dev/null
fi

tmp=$(mktemp -d)
server_pid=
cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

"$bin" serve --workers 2 --port 0 --db "$tmp/jobs.db" --connection-threads "$connection_threads" \
  2>"$tmp/server.log" &
server_pid=$!
port=
for _ in $(seq 100); do
  port=$(sed -n 's|.*serving on http://127.0.0.1:\([0-9]*\).*|\1|p' "$tmp/server.log")
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "the server did not start:" >&2; cat "$tmp/server.log" >&2; exit 1; }
base="http://127.0.0.1:$port"

post() { curl -sf -H 'Content-Type: application/json' -d "$1" "$base/v1/jobs"; }
field() { python3 -c "import json,sys; d=json.load(sys.stdin); print(d$1)"; }

# Two runs of about 100 s each (20000 periods at N = 100): both workers busy.
long='{"periods_transient": 10, "periods_measure": 20000, "snapshot_every": 0}'
long_runs=${LONG_RUNS:-2}
ids=()
for _ in $(seq "$long_runs"); do ids+=("$(post "$long" | field "['id']")"); done
running=0
for _ in $(seq 100); do
  running=$(curl -sf "$base/v1/jobs?state=running" | field "['jobs'].__len__()")
  [ "$running" = "$long_runs" ] && break
  sleep 0.1
done
[ "$running" = "$long_runs" ] || { echo "the long runs did not start" >&2; exit 1; }
if [ "$long_runs" = 0 ]; then
  # Nothing simulating: poll a short job that has finished.
  ids+=("$(post '{"particles": 10, "periods_transient": 1, "periods_measure": 1}' | field "['id']")")
  sleep 2
fi
long1=${ids[0]}
done_before=$(curl -sf "$base/v1/jobs/$long1" | field "['progress']['periods_done']")
cpu() { awk '{print $14 + $15}' "/proc/$server_pid/stat"; }
cpu_before=$(cpu)

echo "grainflow serve --workers 2 --connection-threads $connection_threads on $base; $running runs simulating;" \
     "load average $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) cores"
echo "wrk -t2 -c$connections -d${seconds}s: GET /v1/jobs/{id} polls, one POST /v1/jobs per $post_every requests"
GF_POLL_IDS=$(IFS=,; echo "${ids[*]}") GF_POST_EVERY="$post_every" GF_OUT="$tmp/acked.txt" \
  wrk -t2 -c"$connections" -d"${seconds}s" --latency -s bench/load.lua "$base" | tee "$tmp/wrk.txt"

cpu_after=$(cpu)
requests=$(sed -n 's/^requests \([0-9]*\) in.*/\1/p' "$tmp/wrk.txt")
ticks=$(getconf CLK_TCK)
awk -v t="$((cpu_after - cpu_before))" -v hz="$ticks" -v n="${requests:-0}" -v runs="$running" 'BEGIN {
  printf "server CPU during the load: %.1f s (%s), %.0f us per request\n", t / hz,
         (runs > 0 ? "workers included" : "HTTP only"), (n > 0 ? t / hz * 1e6 / n : 0) }'

# The runs were simulating all along, and still are.
states=$(curl -sf "$base/v1/jobs?state=running" | field "['jobs'].__len__()")
done_after=$(curl -sf "$base/v1/jobs/$long1" | field "['progress']['periods_done']")
if [ "$long_runs" -gt 0 ]; then
  echo "runs still simulating after the load: $states of $long_runs (the first went from period $done_before to $done_after)"
fi

# Every acknowledged job is there, and the totals agree: at least the
# acknowledged ones, at most every POST sent (wrk stops with some requests in
# flight whose jobs were made but whose answers it never read).
python3 - "$base" "$tmp/acked.txt" "${#ids[@]}" "$(cat "$tmp/acked.txt.posts")" <<'PY'
import http.client, json, sys, urllib.parse
base, acked_file, extra, posts = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
ids = [l.strip() for l in open(acked_file) if l.strip()]
u = urllib.parse.urlparse(base)
c = http.client.HTTPConnection(u.hostname, u.port, timeout=10)
missing = []
for i in ids:
    c.request("GET", "/v1/jobs/" + i)
    r = c.getresponse(); r.read()
    if r.status != 200: missing.append(i)
c.request("GET", "/metrics"); text = c.getresponse().read().decode()
total = sum(int(float(l.split()[-1])) for l in text.splitlines() if l.startswith("grainflow_jobs{"))
ok = not missing and len(ids) + extra <= total <= posts + extra
print(f"acknowledged jobs: {len(ids)}, missing: {len(missing)}; jobs in the service: {total} "
      f"(expected {len(ids) + extra} to {posts + extra}: the {extra} started before, the acknowledged "
      f"ones and at most every POST sent) {'OK' if ok else 'FAILED'}")
sys.exit(0 if ok else 1)
PY
