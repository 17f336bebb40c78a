#!/usr/bin/env bash
# grainflow workers as Slurm pilot jobs, for real, on a single-node Slurm from
# Debian (slurm-wlm, munge) that this script starts on loopback and stops at
# the end, with a throw-away PostgreSQL (tools/with_postgres.sh):
#   an API node (serve --workers 0) takes a 12-job sweep; an array of pilots
#   (sbatch --array=1-6%2, two at a time, each allocation 1 minute with
#   --signal=B:TERM@40) drains it. Each pilot gets SIGTERM while it runs a job,
#   hands the job back with a checkpoint, and the next pilot resumes it.
# Prints what each pilot ran and whether every job succeeded. Run as root.
#   bench/slurm_pilots.sh [build-dir]
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(realpath "${1:-build}")
if [[ -z ${PG_CLUSTER:-} ]]; then
  export DEBIAN_FRONTEND=noninteractive
  for p in slurm-wlm munge; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
      apt-get install -y -qq --no-install-recommends slurm-wlm munge >/dev/null
  done
  exec bash tools/with_postgres.sh bash "$0" "$build"
fi

tmp=$(mktemp -d /tmp/grainflow-slurm.XXXXXX)
chmod 755 "$tmp"
host=$(hostname -s)
pids=()
cleanup() {
  scancel --quiet --full -u root 2>/dev/null || true
  for f in "$tmp/slurmd.pid" "$tmp/slurmctld.pid"; do [[ -f $f ]] && kill "$(cat "$f")" 2>/dev/null || true; done
  [[ -S $tmp/munge/munge.sock ]] && runuser -u munge -- munged --stop --socket="$tmp/munge/munge.sock" 2>/dev/null || true
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  sleep 1
  rm -rf "$tmp"
}
trap cleanup EXIT

# munge: the key Debian's package made, our own socket and pid file.
[[ -f /etc/munge/munge.key ]] || { mungekey -c 2>/dev/null || dd if=/dev/urandom of=/etc/munge/munge.key bs=1 count=128 2>/dev/null; }
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
mkdir -p "$tmp/munge"
chown munge:munge "$tmp/munge"
runuser -u munge -- munged --socket="$tmp/munge/munge.sock" --pid-file="$tmp/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/seed"

mkdir -p "$tmp/spool" "$tmp/state" "$tmp/out"
cat >"$tmp/slurm.conf" <<EOF
ClusterName=grainflow
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.sock
CredType=cred/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SlurmUser=root
SlurmdUser=root
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmdSpoolDir=$tmp/spool
StateSaveLocation=$tmp/state
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF"
for _ in $(seq 50); do sinfo -h -o %t 2>/dev/null | grep -q idle && break; sleep 0.2; done
sinfo -h -o "slurm_pilots: node %N %t, %c CPUs" || { cat "$tmp/slurmctld.log"; exit 1; }

# The API node, on the database the pilots share.
db="postgresql://$PGUSER:$PGPASSWORD@$PGHOST:$PGPORT/$PGDATABASE"
"$build/grainflow" serve --workers 0 --port 0 --db "$db" --lease-seconds 10 2>"$tmp/api.log" &
pids+=($!)
for _ in $(seq 50); do grep -q "serving on" "$tmp/api.log" && break; sleep 0.2; done
url=$(sed -n 's|.*serving on \(http://[^ ]*\).*|\1|p' "$tmp/api.log")
sweep=$(curl -s --json '{"base": {"particles": 100, "periods_transient": 20, "periods_measure": 900,
  "checkpoint_every": 20, "snapshot_every": 0}, "gamma": [1.5, 2.0, 2.5, 3.0], "seeds": 3}' "$url/v1/sweeps" |
  python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
echo "slurm_pilots: sweep $sweep of 12 jobs queued at $url"

# The pilot: exec, so that Slurm's SIGTERM reaches grainflow.
cat >"$tmp/pilot.sbatch" <<EOF
#!/bin/bash
#SBATCH --job-name=grainflow-pilot
#SBATCH --array=1-6%2
#SBATCH --cpus-per-task=1
#SBATCH --time=1
#SBATCH --signal=B:TERM@40
#SBATCH --output=$tmp/out/pilot-%a.log
exec "$build/grainflow" worker --db "$db" --workers 1 --lease-seconds 10 --max-seconds 50
EOF
sbatch --chdir="$tmp" "$tmp/pilot.sbatch"
start=$SECONDS
state=running
while ((SECONDS - start < 420)); do
  state=$(curl -s "$url/v1/sweeps/$sweep" | python3 -c 'import json,sys; print(json.load(sys.stdin)["state"])')
  [[ $state == succeeded || $state == failed ]] && break
  sleep 2
done
echo "slurm_pilots: sweep $state after $((SECONDS - start)) s"
for f in "$tmp"/out/pilot-*.log; do
  [[ -f $f ]] || continue
  name=$(basename "$f" .log)
  ran=$(grep -c " running on " "$f" || true)
  done_=$(grep -c " succeeded after " "$f" || true)
  back=$(grep -c "queued again" "$f" || true)
  why=$(grep -o "SIGTERM: stopping\|--max-seconds reached" "$f" | head -1 || true)
  echo "slurm_pilots: $name ran $ran attempts, finished $done_, handed back $back (${why:-ran out of work})"
done
grep -h "resumed from its checkpoint" "$tmp"/out/pilot-*.log | sed 's/^/slurm_pilots:   /' | head -5 || true
curl -s "$url/v1/jobs?limit=100" | python3 -c '
import json, sys
jobs = json.load(sys.stdin)["jobs"]
bad = [j["id"] for j in jobs if j["state"] != "succeeded"]
attempts = sorted(j["attempts"] for j in jobs)
print(f"slurm_pilots: {len(jobs)} jobs, {len(jobs) - len(bad)} succeeded, attempts {attempts}")
sys.exit(1 if bad or len(jobs) != 12 else 0)'
