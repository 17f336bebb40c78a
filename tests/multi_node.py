#!/usr/bin/env python3
"""Several nodes on one PostgreSQL: every job finished exactly once, through
crashes, a paused worker and a database outage.

    tools/with_postgres.sh tests/multi_node.py path/to/grainflow   (ctest -R multi_node)

Separate processes stand in for machines: one API-only node (serve --workers 0)
and three worker processes (one thread each), all on the throw-away server of
tools/with_postgres.sh (PGHOST etc. in the environment; PG_CLUSTER names it for
pg_ctlcluster). A sweep of 12 short jobs and 3 longer ones are submitted; then
  - the worker running the first long job is killed with kill -9;
  - the worker running the second long job is stopped (SIGSTOP) past its lease
    and woken (SIGCONT) after another worker took the job over;
  - PostgreSQL is stopped for 10 s and started again.
Checked: every job succeeded, and by exactly one attempt (one "succeeded" line
over all logs); both interrupted long jobs resumed from a checkpoint and are
bit-identical (J, R, counts, flow, snapshots) to the same job run without
interruption; the woken worker's writes were refused; the API answered 503
while the database was away; the sweep's table is complete.
"""
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

from grainflow_process import Node

LEASE = 4
SHORT = {"particles": 30, "periods_transient": 2, "periods_measure": 8, "snapshot_every": 0}
LONG = {"particles": 60, "periods_transient": 5, "periods_measure": 900, "snapshot_every": 150,
        "checkpoint_every": 50}
DB = "postgresql://"  # everything else from PGHOST, PGPORT, PGUSER, PGPASSWORD, PGDATABASE
T0 = time.time()


def say(text):
    print(f"multi_node: [{time.time() - T0:5.1f}s] {text}", flush=True)


def node(binary, name, args, tmp):
    return Node(binary, args + ["--db", DB, "--lease-seconds", str(LEASE), "--max-attempts", "10"],
                os.path.join(tmp, name + ".log"), name)


def runner_of(workers, job):
    """The worker whose log says it claimed the job last, and that claim's attempt."""
    latest, who = -1, None
    for w in workers:
        for m in re.finditer(rf"job {job} running on \S+ \(attempt (\d+)\)", w.text()):
            if int(m.group(1)) > latest:
                latest, who = int(m.group(1)), w
    return who, latest


def main():
    binary = os.path.abspath(sys.argv[1])
    cluster = os.environ["PG_CLUSTER"].split("/")
    with tempfile.TemporaryDirectory() as tmp:
        api_node = node(binary, "api", ["serve", "--workers", "0", "--port", "0"], tmp)
        api = api_node.api()
        workers = [node(binary, f"worker-{i}", ["worker", "--workers", "1"], tmp) for i in (1, 2, 3)]
        nodes = [api_node] + workers
        try:
            say(f"one API node (serve --workers 0, {api.url}), three worker processes, lease {LEASE} s")
            longs = [api.call("/v1/jobs", dict(LONG, seed=s))["id"] for s in (11, 12, 13)]
            sweep = api.call("/v1/sweeps", {"base": SHORT, "gamma": [1.5, 2.0, 2.5, 3.0], "seeds": 3})
            say(f"submitted 3 long jobs and sweep {sweep['id']} of {sweep['progress']['jobs_total']} short jobs")

            # 1. kill -9 the worker of the first long job, past a few checkpoints.
            api.wait(longs[0], lambda j: j["progress"]["periods_done"] >= 160, seconds=240)
            killed, _ = runner_of(workers, longs[0])
            killed.proc.send_signal(signal.SIGKILL)
            killed.proc.wait()
            say(f"kill -9 {killed.name} (pid {killed.proc.pid}) running long job {longs[0]}")

            # 2. SIGSTOP the worker of the second long job past its lease.
            api.wait(longs[1], lambda j: j["state"] == "running" and j["progress"]["periods_done"] >= 100, seconds=240)
            paused, attempt = runner_of(workers, longs[1])
            if paused is killed:
                sys.exit("multi_node: one worker held both long jobs")
            paused.proc.send_signal(signal.SIGSTOP)
            say(f"SIGSTOP {paused.name} running long job {longs[1]} (attempt {attempt})")
            # Rescued once the lease ends: queued again, or already claimed by a free worker.
            deadline = time.time() + 120
            while runner_of(workers, longs[1])[1] == attempt and api.call(f"/v1/jobs/{longs[1]}")["state"] == "running":
                if time.time() > deadline:
                    sys.exit(f"multi_node: long job {longs[1]} was not rescued while {paused.name} slept")
                time.sleep(0.1)
            say(f"long job {longs[1]} rescued after its {LEASE} s lease ran out "
                f"({api.call('/v1/jobs/' + longs[1])['state']})")
            paused.proc.send_signal(signal.SIGCONT)
            deadline = time.time() + 30
            while f"job {longs[1]} attempt {attempt}: write refused" not in paused.text():
                if time.time() > deadline:
                    sys.exit(f"multi_node: {paused.name} did not report its refused write after SIGCONT")
                time.sleep(0.1)
            refused = re.search(rf".*job {longs[1]} attempt {attempt}: write refused.*", paused.text()).group(0)
            say(f"SIGCONT {paused.name}: its late write for attempt {attempt} was refused; it logged\n    {refused}")

            # 3. PostgreSQL away for 10 s while jobs run.
            remaining = api.call("/v1/jobs?state=queued&limit=100")["jobs"] + \
                api.call("/v1/jobs?state=running&limit=100")["jobs"]
            subprocess.run(["pg_ctlcluster", cluster[0], cluster[1], "stop", "-m", "fast"], check=True)
            say(f"PostgreSQL stopped with {len(remaining)} jobs queued or running")
            statuses = set()
            until = time.time() + 10
            while time.time() < until:
                statuses.add(api.status(f"/v1/jobs/{longs[2]}"))
                time.sleep(0.5)
            subprocess.run(["pg_ctlcluster", cluster[0], cluster[1], "start"], check=True)
            say(f"PostgreSQL started again after 10 s; the API answered {sorted(statuses)} meanwhile")
            if statuses != {503}:
                sys.exit(f"multi_node: the API answered {statuses} while the database was away, not 503 only")

            # Everything finishes.
            for job in longs:
                api.wait(job, lambda j: j["state"] in ("succeeded", "failed", "cancelled"), seconds=240)
            deadline = time.time() + 240
            while True:
                s = api.call(f"/v1/sweeps/{sweep['id']}")
                if s["state"] in ("succeeded", "failed", "cancelled"):
                    break
                if time.time() > deadline:
                    sys.exit(f"multi_node: the sweep is stuck: {s['progress']}")
                time.sleep(0.2)
            if s["state"] != "succeeded":
                sys.exit(f"multi_node: the sweep ended {s['state']}: {s['progress']}")
            jobs = api.call("/v1/jobs?limit=100")["jobs"]
            logs = "".join(n.text() for n in nodes)
            if len(jobs) != 15:
                sys.exit(f"multi_node: {len(jobs)} jobs in the database, 15 submitted")
            for j in jobs:
                finished = re.findall(rf"job {j['id']} succeeded after", logs)
                if j["state"] != "succeeded" or len(finished) != 1:
                    sys.exit(f"multi_node: job {j['id']}: {j['state']}, finished {len(finished)} times")
            say(f"all 15 jobs succeeded, each finished by exactly one attempt; sweep {s['state']}, "
                f"{s['progress']['jobs_finished']}/{s['progress']['jobs_total']} children, "
                f"{len(s['curves'][0]['points'])} Gamma points")

            for job in longs[:2]:
                resumed = re.findall(rf"job {job} succeeded after .* \(resumed from its checkpoint at period (\d+)\)",
                                     logs)
                if not resumed:
                    sys.exit(f"multi_node: the interrupted long job {job} did not resume from a checkpoint")
                reference = api.call("/v1/jobs", dict(LONG, seed=11 + longs.index(job)))["id"]
                api.wait(reference, lambda j: j["state"] == "succeeded", seconds=240)
                a, b = api.outcome(job), api.outcome(reference)
                bad = [label for label, x, y in zip(("J, R and counts", "flow", "snapshots"), a, b) if x != y]
                if bad:
                    sys.exit(f"multi_node: long job {job} differs from its uninterrupted run in {bad}")
                say(f"long job {job}: resumed from period {resumed[-1]} (attempt {runner_of(workers, job)[1]}), "
                    f"bit-identical to "
                    f"the uninterrupted run {reference}")
            for n in nodes:
                runs = re.findall(r"job (\S+) running on", n.text())
                if runs:
                    say(f"{n.name} ran {len(runs)} attempts")
            metrics = urllib.request.urlopen(api.url + "/metrics", timeout=10).read().decode()
            rescues = re.search(r"^grainflow_rescues_total (\d+)", metrics, re.M).group(1)
            say(f"the API node rescued {rescues} jobs itself (grainflow_rescues_total); passed")
        except SystemExit:
            for n in nodes:
                sys.stderr.write(f"----- {n.name} -----\n" + n.text()[-2500:])
            raise
        finally:
            for n in nodes:
                if n.proc.poll() is None:
                    n.proc.send_signal(signal.SIGCONT)
                    n.proc.send_signal(signal.SIGTERM)
                    try:
                        n.proc.wait(timeout=20)
                    except subprocess.TimeoutExpired:
                        n.proc.kill()


if __name__ == "__main__":
    main()
