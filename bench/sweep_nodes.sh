#!/usr/bin/env bash
# The 24-job sweep on two workers: one serve --workers 2 on SQLite, then an
# API node and two worker processes on a throw-away PostgreSQL server.
#   bench/sweep_nodes.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
python3 bench/sweep_nodes.py "$build/grainflow" sqlite
bash tools/with_postgres.sh python3 bench/sweep_nodes.py "$build/grainflow" postgres 2>&1 | grep -v '^Dropping cluster'
