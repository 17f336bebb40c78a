#!/usr/bin/env bash
# Claims + finishes per second of the job store with 8 worker threads and empty
# jobs: a SQLite file on this machine, then a throw-away PostgreSQL 15 server
# (tools/with_postgres.sh). docs/scale-out.md turns the figures into a capacity
# estimate.   bench/queue_throughput.sh [build-dir] [threads] [jobs]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
threads=${2:-8}
jobs=${3:-4000}
cmake --build "$build" -j2 --target queue_throughput >/dev/null
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/queue_throughput" "$tmp/queue.db" "$threads" "$jobs"
# Durable commits on both: the server keeps its default fsync=on and synchronous_commit=on
# (tools/with_postgres.sh turns fsync off for the tests).
temporary=()
[[ $(id -u) == 0 ]] && temporary=(-t)
pg_virtualenv "${temporary[@]}" -o max_connections=200 \
  "$build/queue_throughput" postgresql:// "$threads" "$jobs" 2>&1 | grep -v '^Dropping cluster'
