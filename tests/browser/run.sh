#!/usr/bin/env bash
# The browser test of the web page (test.js): starts BINARY serve on a free
# loopback port with a fresh database, drives the page in Debian's headless
# Chromium through playwright-core, stops the server. Prints PASS or FAIL and
# exits non-zero on failure.
#
#   tests/browser/run.sh build/grainflow
#
# Needs /usr/bin/chromium (apt-get install chromium) and node; installs
# playwright-core from package-lock.json when node_modules is missing.
# BROWSER_TEST_SCREENSHOTS=DIR keeps a screenshot of each page in DIR.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
binary="${1:?usage: run.sh BINARY}"
binary="$(cd "$(dirname "$binary")" && pwd)/$(basename "$binary")"
[ -x "$binary" ] || { echo "FAIL: $binary is not an executable" >&2; exit 1; }
[ -x "${CHROMIUM:-/usr/bin/chromium}" ] || { echo "FAIL: no ${CHROMIUM:-/usr/bin/chromium} (apt-get install chromium)" >&2; exit 1; }
if [ ! -d "$here/node_modules/playwright-core" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --loglevel=error)
fi

tmp="$(mktemp -d)"
server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT

"$binary" serve --port 0 --db "$tmp/jobs.db" --workers 2 2>"$tmp/server.log" &
server_pid=$!
url=""
for _ in $(seq 100); do
  url="$(grep -o 'serving on http://[^ ]*' "$tmp/server.log" 2>/dev/null | head -1 | sed 's/^serving on //')" || true
  [ -n "$url" ] && break
  kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "FAIL: the server did not start:" >&2
  cat "$tmp/server.log" >&2
  exit 1
fi
echo "server at $url"

status=0
timeout 120 node "$here/test.js" "$url" || status=$?
if [ "$status" -ne 0 ]; then
  echo "--- server log" >&2
  tail -n 40 "$tmp/server.log" >&2
fi
exit "$status"
