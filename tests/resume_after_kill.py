#!/usr/bin/env python3
"""A job killed with kill -9 resumes from its checkpoint after a restart and
ends bit-identical to the same job run without interruption; the same after
SIGTERM.

    tests/resume_after_kill.py path/to/grainflow      (ctest -R resume)

Real process, real database file. Compares J, R, the flow field, every
snapshot and the step count (JSON numbers are printed shortest-exact, so
equal text is equal bits).
"""
import os
import re
import signal
import sys
import tempfile

from grainflow_process import Node

PARAMS = {"periods_transient": 20, "periods_measure": 300, "snapshot_every": 25, "checkpoint_every": 10,
          "gamma": 2.0, "seed": 7}


def serve(binary, db, log):
    # A short lease: after kill -9 the restarted server rescues the job within 4 s.
    node = Node(binary, ["serve", "--port", "0", "--db", db, "--workers", "1", "--lease-seconds", "4"], log, "resume")
    return node, node.api()


def check(name, interrupted, reference):
    labels = ("J, R and counts", "flow field", "snapshots")
    bad = [label for label, a, b in zip(labels, interrupted, reference) if a != b]
    if bad:
        sys.exit(f"resume: {name}: differs from the uninterrupted run in {', '.join(bad)}:\n"
                 f"  {interrupted[0]}\n  {reference[0]}")
    print(f"resume: {name}: bit-identical to the uninterrupted run ({interrupted[0]})")


def main():
    binary = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        db, log = os.path.join(tmp, "g.db"), os.path.join(tmp, "server.log")
        try:
            for name, sig in (("kill -9", signal.SIGKILL), ("SIGTERM", signal.SIGTERM)):
                node, server = serve(binary, db, log)
                job = server.call("/v1/jobs", PARAMS)["id"]
                # Past several checkpoints, then the process goes.
                server.wait(job, lambda j: j["progress"]["periods_done"] >= 85, seconds=300)
                node.stop(sig)
                node, server = serve(binary, db, log)
                done = server.wait(job, lambda j: j["state"] in ("succeeded", "failed"), seconds=300)
                if done["state"] != "succeeded":
                    sys.exit(f"resume: {name}: the job {done['state']}: {done.get('error')}")
                interrupted = server.outcome(job)
                reference_job = server.call("/v1/jobs", PARAMS)["id"]
                server.wait(reference_job, lambda j: j["state"] == "succeeded", seconds=300)
                check(name, interrupted, server.outcome(reference_job))
                with open(log) as f:
                    m = re.findall(rf"job {job} succeeded after .* \(resumed from its checkpoint at period (\d+)\)", f.read())
                if not m or int(m[-1]) < 80:
                    sys.exit(f"resume: {name}: the job did not resume from a checkpoint at period 80 or later")
                print(f"resume: {name}: resumed from period {m[-1]}, attempt {done['attempts']}")
                node.stop()
        except SystemExit:
            with open(log) as f:
                sys.stderr.write(f.read()[-4000:])
            raise


if __name__ == "__main__":
    main()
