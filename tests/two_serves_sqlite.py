#!/usr/bin/env python3
"""Two `grainflow serve` processes on one SQLite file run every job once.

    tests/two_serves_sqlite.py path/to/grainflow      (ctest -R two_serves)

Before leases, the second process's start-up recovery queued the first one's
running jobs again: they ran twice and either run's result could overwrite the
other's. Now: both serve the same queue, each job is claimed by one worker,
runs once (attempt 1) and is finished by that attempt; and when one process is
killed with kill -9 mid-job, the other rescues the job once its lease ends and
finishes it from its checkpoint (attempt 2), while nothing else runs twice.
"""
import os
import re
import signal
import sys
import tempfile

from grainflow_process import Node

SHORT = {"particles": 40, "periods_transient": 2, "periods_measure": 6, "snapshot_every": 0, "seed": 1}
LONG = {"particles": 60, "periods_transient": 5, "periods_measure": 1000, "snapshot_every": 100,
        "checkpoint_every": 50, "seed": 3}


def serve(binary, db, log):
    return Node(binary, ["serve", "--port", "0", "--db", db, "--workers", "1", "--lease-seconds", "4"], log,
                "two_serves")


def main():
    binary = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        db = os.path.join(tmp, "shared.db")
        a = serve(binary, db, os.path.join(tmp, "a.log"))
        b = serve(binary, db, os.path.join(tmp, "b.log"))
        try:
            # Submitted to both nodes; either node's worker may run any of them.
            jobs = [(a if i % 2 else b).api().call("/v1/jobs", dict(SHORT, seed=i + 1))["id"] for i in range(8)]
            done = [a.api().wait(j, lambda j: j["state"] in ("succeeded", "failed")) for j in jobs]
            logs = a.text() + b.text()
            for j, d in zip(jobs, done):
                runs = re.findall(rf"job {j} running on (\S+)", logs)
                if d["state"] != "succeeded" or len(runs) != 1 or d["attempts"] != 1:
                    sys.exit(f"two_serves: job {j}: {d['state']}, attempts {d['attempts']}, runs {runs}")
            ran_a = sum(len(re.findall(rf"job {j} running", a.text())) for j in jobs)
            print(f"two_serves: 8 short jobs, each run once (node a ran {ran_a}, node b ran {8 - ran_a})")

            # kill -9 the node running the long job: the other rescues it after the lease.
            long_job = a.api().call("/v1/jobs", LONG)["id"]
            a.api().wait(long_job, lambda j: j["progress"]["periods_done"] >= 200)
            holder = a if f"job {long_job} running" in a.text() else b
            other = b if holder is a else a
            holder.proc.send_signal(signal.SIGKILL)
            holder.proc.wait()
            d = other.api().wait(long_job, lambda j: j["state"] in ("succeeded", "failed"))
            text = other.text()
            m = re.search(rf"job {long_job} succeeded after .* \(resumed from its checkpoint at period (\d+)\)", text)
            if d["state"] != "succeeded" or d["attempts"] != 2 or not m or "1 interrupted jobs queued again" not in text:
                sys.exit(f"two_serves: the long job after kill -9: {d['state']}, attempts {d['attempts']}")
            print(f"two_serves: kill -9 of the node running the long job: the other node rescued it and resumed "
                  f"from period {m.group(1)} (attempt {d['attempts']})")
            for j in jobs:
                if other.api().call(f"/v1/jobs/{j}")["attempts"] != 1:
                    sys.exit(f"two_serves: job {j} ran again after the rescue")
        except SystemExit:
            for s in (a, b):
                sys.stderr.write(s.text()[-3000:])
            raise
        finally:
            for s in (a, b):
                if s.proc.poll() is None:
                    s.stop()


if __name__ == "__main__":
    main()
