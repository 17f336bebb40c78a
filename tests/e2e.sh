#!/usr/bin/env bash
# End-to-end test of `grainflow serve` over real HTTP with curl: a run from
# submit to result, a graceful restart, recovery after kill -9, SIGTERM during
# a run, and a rejected request.
#
#   tests/e2e.sh path/to/grainflow        (ctest -R e2e runs it too)
#
# Needs bash, curl (7.82+ for --json) and python3. Takes 15 to 50 s, most of
# it the run interrupted by kill -9 running again to its end. E2E_KEEP=1
# keeps the temporary folder with the database and the server logs.
set -euo pipefail

bin=${1:?usage: tests/e2e.sh path/to/grainflow}
[[ -x $bin ]] || { echo "e2e: $bin is not an executable" >&2; exit 2; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
for tool in curl python3; do
  command -v "$tool" >/dev/null || { echo "e2e: $tool is needed" >&2; exit 2; }
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/grainflow-e2e.XXXXXX")
db=$tmp/g.db
pid=""      # the running server, if any
log=""      # its log
port=""
base=""
runs=0      # servers started, each with its own log
t0=$SECONDS

cleanup() {
  if [[ -n $pid ]] && kill -0 "$pid" 2>/dev/null; then
    kill -9 "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  fi
  if [[ -n ${E2E_KEEP:-} ]]; then echo "e2e: kept $tmp" >&2; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

problems=()  # failed checks the test carried on after
soft_fail() {
  echo "e2e: FAIL (carrying on): $*" >&2
  problems+=("$*")
}

step() { printf 'e2e: [%3ds] %s\n' "$((SECONDS - t0))" "$*"; }

fail() {
  echo "e2e: FAIL: $*" >&2
  for f in "$tmp"/server.*.log; do
    [[ -e $f ]] || continue
    echo "----- $(basename "$f") -----" >&2
    tail -n 60 "$f" >&2
  done
  if [[ -s $tmp/body ]]; then
    echo "----- last response body -----" >&2
    head -c 2000 "$tmp/body" >&2
    echo >&2
  fi
  exit 1
}

# True while the process lives (a reaped or zombie process is gone).
alive() {
  kill -0 "$1" 2>/dev/null || return 1
  [[ -r /proc/$1/stat ]] || return 0
  local state
  state=$(awk '{print $3}' "/proc/$1/stat" 2>/dev/null) || return 1
  [[ $state != Z ]]
}

# Waits up to $2 seconds for process $1 to end; sets `rc` to its exit status.
wait_exit() {
  local p=$1 timeout=$2 deadline=$((SECONDS + $2))
  while alive "$p"; do
    ((SECONDS < deadline)) || return 1
    sleep 0.05
  done
  rc=0
  wait "$p" 2>/dev/null || rc=$?
  return 0
}

# http METHOD PATH [JSON]: status in $status, body in $tmp/body, headers in
# $tmp/headers. Without JSON no body is sent (no Content-Length either, as
# `curl -X POST URL` does); JSON '' sends an empty one (Content-Length: 0).
http() {
  local method=$1 path=$2 args=(-sS --max-time 15 -o "$tmp/body" -D "$tmp/headers" -w '%{http_code}')
  if (($# > 2)); then args+=(--json "$3"); fi
  : >"$tmp/body"
  status=$(curl "${args[@]}" -X "$method" "$base$path") || fail "curl $method $path failed (curl exit $?)"
}

header() { # the value of response header $1
  tr -d '\r' <"$tmp/headers" | awk -v h="$(tr '[:upper:]' '[:lower:]' <<<"$1")" '
    { split($0, kv, ": "); if (tolower(kv[1]) == h) { sub(/^[^:]*: /, ""); v = $0 } } END { print v }'
}

# One python3 for all JSON checks (its start-up costs seconds on a loaded
# machine): `json EXPR [FILE]` prints the python expression EXPR evaluated on
# the last response body (or FILE) as `j`, load(PATH) reading another; lists,
# dicts and booleans come back as JSON.
coproc PY {
  exec python3 -u -c '
import json, sys
env = {"len": len, "all": all, "any": any, "isinstance": isinstance, "load": lambda p: json.load(open(p))}
for line in sys.stdin:
    path, expr = line.rstrip("\n").split("\t", 1)
    try:
        v = eval(expr, dict(env, j=json.load(open(path))))
        out = json.dumps(v) if isinstance(v, (dict, list, bool)) or v is None else str(v)
    except Exception as e:
        out = "error: %s: %s" % (type(e).__name__, e)
    print(out.replace("\n", " "))
'
}
py_in=${PY[1]} py_out=${PY[0]}
json() {
  printf '%s\t%s\n' "${2:-$tmp/body}" "$1" >&"$py_in"
  local out
  IFS= read -r -t 60 -u "$py_out" out || fail "python3 did not answer for: $1"
  [[ $out != error:* ]] || fail "cannot evaluate $1 on the response: $out"
  printf '%s\n' "$out"
}

expect_status() { # expect_status CODE what
  [[ $status == "$1" ]] || fail "$2: expected HTTP $1, got $status"
}

expect() { # expect PYTHON-CONDITION message
  local v
  v=$(json "$1")
  [[ $v == true ]] || fail "$2 (failed: $1)"
}

start_server() {
  runs=$((runs + 1))
  log=$tmp/server.$runs.log
  # A 4 s lease: a job whose server was killed is rescued 4 s after the kill.
  "$bin" serve --db "$db" --workers 2 --port 0 --lease-seconds 4 2>"$log" &
  pid=$!
  local deadline=$((SECONDS + 10))
  port=""
  while [[ -z $port ]]; do
    alive "$pid" || fail "the server exited at start-up"
    ((SECONDS < deadline)) || fail "the server did not log 'serving on http://HOST:PORT' within 10 s"
    port=$(sed -n 's|.*serving on http://[^ ]*:\([0-9][0-9]*\).*|\1|p' "$log" | head -n 1)
    [[ -n $port ]] || sleep 0.05
  done
  base=http://127.0.0.1:$port
  until curl -sf --max-time 2 -o /dev/null "$base/healthz"; do
    ((SECONDS < deadline)) || fail "GET /healthz did not answer 200 within 10 s"
    alive "$pid" || fail "the server exited before /healthz answered"
    sleep 0.05
  done
}

stop_server() { # SIGTERM; the server must exit 0 within 10 s
  kill -TERM "$pid"
  wait_exit "$pid" 10 || fail "the server was still running 10 s after SIGTERM"
  pid=""
  ((rc == 0)) || fail "the server exited $rc after SIGTERM, not 0"
  grep -q 'SIGTERM: stopping' "$log" || fail "the log does not say the server is stopping on SIGTERM"
  grep -q 'stopped$' "$log" || fail "the log does not say 'stopped'"
}

crash_server() { # kill -9
  kill -KILL "$pid"
  wait_exit "$pid" 5 || fail "the server survived kill -9 for 5 s"
  pid=""
}

submit() { # submit JSON: sets `id`
  http POST /v1/jobs "$1"
  expect_status 201 "POST /v1/jobs $1"
  id=$(json 'j["id"]')
  [[ $(header Location) == "/v1/jobs/$id" ]] || fail "Location is '$(header Location)', not /v1/jobs/$id"
}

# wait_for ID TIMEOUT CONDITION: polls GET /v1/jobs/ID until the python
# condition on the job `j` holds; fails at once if the job ends otherwise.
wait_for() {
  local job=$1 timeout=$2 cond=$3 deadline=$((SECONDS + $2)) v state
  while :; do
    http GET "/v1/jobs/$job"
    expect_status 200 "GET /v1/jobs/$job"
    v=$(json "[j['state'], bool($cond)]")
    state=$(sed 's/^\["\([a-z]*\)".*/\1/' <<<"$v")
    [[ $v == *true\] ]] && return 0
    case $state in failed | cancelled | succeeded)
      fail "job $job ended $state while waiting for: $cond" ;;
    esac
    ((SECONDS < deadline)) || fail "job $job: '$cond' did not hold within $timeout s (state $state)"
    alive "$pid" || fail "the server died while waiting for job $job"
    sleep 0.1
  done
}

# Long enough to be caught running on a loaded machine; the one interrupted
# by kill -9 then runs to the end (about 5 s on an idle core).
medium_run='{"periods_transient": 2, "periods_measure": 1000, "snapshot_every": 0}'
# Cancelled after its interruption: never runs to the end.
long_run='{"periods_transient": 2, "periods_measure": 3000, "snapshot_every": 0}'

# 1. start
start_server
step "1 started on port $port, /healthz answers"

# 2. a short run from submit to result
submit '{"periods_transient": 2, "periods_measure": 6, "snapshot_every": 2}'
short=$id
expect 'j["state"] in ("queued", "running") and j["progress"]["periods_total"] == 8' "a new job is queued with 8 periods"
wait_for "$short" 60 "j['state'] == 'succeeded'"
expect 'j["attempts"] == 1 and j["progress"]["fraction"] == 1 and j["finished_at"] is not None' "a succeeded job shows attempts 1, progress 1, finished_at"
http GET "/v1/jobs/$short/result"
expect_status 200 "GET /result"
expect 'all(isinstance(j.get(k), (int, float)) for k in ("J", "R")) and j["id"] == "'"$short"'"' "the result has numbers J and R"
cp "$tmp/body" "$tmp/result.short"
nsnap=$(json 'j["snapshots"]')
http GET "/v1/jobs/$short/flow"
expect_status 200 "GET /flow"
expect 'j["columns"] > 0 and j["rows"] > 0 and len(j["cells"]) == j["columns"] * j["rows"]' "flow has columns*rows cells"
cells=$(json 'len(j["cells"])')
http GET "/v1/jobs/$short/snapshots"
expect_status 200 "GET /snapshots"
expect 'len(j["snapshots"]) == '"$nsnap"' and len(j["snapshots"]) >= 2' "the snapshot list has the result's $nsnap snapshots"
http GET "/v1/jobs/$short/snapshots/1"
expect_status 200 "GET /snapshots/1"
expect 'j["index"] == 1 and j["particles"] > 0 and all(len(j[k]) == j["particles"] for k in ("x", "y", "vx", "vy"))' "snapshot 1 has x, y, vx, vy per particle"
step "2 short run $short succeeded: $(json '"J=%.4g R=%.4g" % (j["J"], j["R"])' "$tmp/result.short"), flow $cells cells, $nsnap snapshots"

# 3. graceful stop and restart: the finished job is kept
stop_server
start_server
http GET "/v1/jobs/$short"
expect_status 200 "GET the finished job after a restart"
expect 'j["state"] == "succeeded"' "the finished job is still succeeded after a restart"
http GET "/v1/jobs/$short/result"
expect_status 200 "GET /result after a restart"
expect 'j == load("'"$tmp/result.short"'")' "the result is the same after the restart"
step "3 SIGTERM: exit 0; restarted on port $port, job $short and its result unchanged"

# 4. kill -9 during a run: recovered at start-up, run again, succeeds
submit "$medium_run"
crashed=$id
wait_for "$crashed" 30 "j['state'] == 'running' and j['progress']['fraction'] > 0"
done_at_kill=$(json 'j["progress"]["periods_done"]')
crash_server
start_server
deadline=$((SECONDS + 20))
until grep -q '1 interrupted jobs queued again' "$log"; do
  ((SECONDS < deadline)) || fail "the restart after kill -9 did not log '1 interrupted jobs queued again' within 20 s"
  sleep 0.2
done
http GET "/v1/jobs/$crashed"
expect_status 200 "GET the crashed job"
expect 'j["state"] in ("queued", "running")' "after kill -9 and restart the job is queued or running"
wait_for "$crashed" 15 "j['state'] == 'running' and j['attempts'] == 2"
step "4 kill -9 at period $done_at_kill; the restart requeued job $crashed, running again (attempt 2)"
wait_for "$crashed" 120 "j['state'] == 'succeeded'"
expect 'j["attempts"] == 2' "the recovered job succeeded at attempt 2"
http GET "/v1/jobs/$crashed/result"
expect_status 200 "GET /result of the recovered job"
expect 'all(isinstance(j.get(k), (int, float)) for k in ("J", "R"))' "the recovered job has J and R"
http GET "/v1/jobs/$crashed/flow"
expect_status 200 "GET /flow of the recovered job"
expect 'len(j["cells"]) == j["columns"] * j["rows"]' "the recovered job has its flow field"
step "4 job $crashed succeeded after the crash: $(json '"J=%.4g" % j["J"]'), flow field served"

# 5. SIGTERM during a run: the job goes back to the queue
submit "$long_run"
released=$id
wait_for "$released" 30 "j['state'] == 'running' and j['progress']['fraction'] > 0"
stop_server
grep -q "job $released queued again: the service is stopping" "$log" ||
  fail "the log does not say job $released went back to the queue"
start_server
! grep -q 'interrupted jobs queued again' "$log" ||
  fail "after a graceful stop the restart found interrupted jobs: they were not released"
http GET "/v1/jobs/$released"
expect_status 200 "GET the released job"
expect 'j["state"] in ("queued", "running")' "after SIGTERM and restart the job is queued or running"
# A release does not count as an attempt: the claim after the restart is attempt 1.
wait_for "$released" 15 "j['state'] == 'running' and j['attempts'] == 1"
# The documented request (openapi.yaml): curl -X POST, no body, no Content-Length.
started=$SECONDS
http POST "/v1/jobs/$released:cancel"
if [[ $status != 200 ]]; then
  soft_fail "POST /v1/jobs/{id}:cancel without a body (curl -X POST, as openapi.yaml shows) answered" \
    "$status after $((SECONDS - started)) s, not 200: $(head -c 300 "$tmp/body")"
  http POST "/v1/jobs/$released:cancel" ''  # with Content-Length: 0
fi
expect_status 200 "POST :cancel on a running job"
expect 'j["cancel_requested"] == True' "cancel is requested"
wait_for "$released" 10 "j['state'] == 'cancelled'"
http GET "/v1/jobs/$released/result"
expect_status 409 "GET /result of a cancelled job"
step "5 SIGTERM during job $released: exit 0, released to the queue, claimed again (attempt 1), cancelled"

# 6. a bad request
http POST /v1/jobs '{"gamma": -1}'
expect_status 400 "POST {\"gamma\": -1}"
[[ $(header Content-Type) == application/problem+json* ]] || fail "Content-Type is '$(header Content-Type)', not application/problem+json"
expect 'j["status"] == 400 and "gamma" in j["detail"] and any(e["field"] == "gamma" for e in j["errors"])' "the problem names gamma"
step "6 {\"gamma\": -1}: 400 application/problem+json: $(json 'j["detail"]')"

stop_server
if ((${#problems[@]})); then
  echo "e2e: FAIL: ${#problems[@]} check(s) failed:" >&2
  printf '  - %s\n' "${problems[@]}" >&2
  fail "see above"
fi
step "passed in $((SECONDS - t0)) s"
