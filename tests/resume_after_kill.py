#!/usr/bin/env python3
"""A job killed with kill -9 resumes from its checkpoint after a restart and
ends bit-identical to the same job run without interruption; the same after
SIGTERM.

    tests/resume_after_kill.py path/to/grainflow      (ctest -R resume)

Real process, real database file. Compares J, R, the flow field, every
snapshot and the step count (JSON numbers are printed shortest-exact, so
equal text is equal bits).
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

PARAMS = {"periods_transient": 20, "periods_measure": 300, "snapshot_every": 25, "checkpoint_every": 10,
          "gamma": 2.0, "seed": 7}


class Server:
    def __init__(self, binary, db, log):
        self.log = open(log, "ab")
        # A short lease: after kill -9 the restarted server rescues the job within 4 s.
        self.proc = subprocess.Popen([binary, "serve", "--port", "0", "--db", db, "--workers", "1",
                                      "--lease-seconds", "4"],
                                     stdout=self.log, stderr=subprocess.PIPE)
        deadline = time.time() + 20
        while time.time() < deadline:
            line = self.proc.stderr.readline().decode()
            self.log.write(line.encode())
            m = re.search(r"serving on (http://[^ ]+)", line)
            if m:
                self.url = m.group(1)
                break
        else:
            sys.exit("resume: the server did not start")
        # Keep draining its log so that it never blocks on a full pipe.
        import threading
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self):
        for line in self.proc.stderr:
            self.log.write(line)
            self.log.flush()

    def call(self, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method="POST" if data else "GET")
        if data:
            req.add_header("Content-Type", "application/json")
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.loads(r.read())

    def wait(self, job, pred, seconds=300):
        deadline = time.time() + seconds
        while time.time() < deadline:
            j = self.call(f"/v1/jobs/{job}")
            if pred(j):
                return j
            time.sleep(0.05)
        sys.exit(f"resume: job {job} stuck in {j['state']} at {j['progress']}")

    def stop(self, sig):
        self.proc.send_signal(sig)
        self.proc.wait(timeout=20)


def outcome(server, job):
    result = server.call(f"/v1/jobs/{job}/result")
    flow = server.call(f"/v1/jobs/{job}/flow")
    snaps = [server.call(s["href"]) for s in server.call(f"/v1/jobs/{job}/snapshots")["snapshots"]]
    for s in snaps:
        s.pop("id")
    flow.pop("id")
    keep = ("J", "R", "Ybar", "surface_height", "steps", "speed_limited_steps", "neighbor_builds", "sim_time")
    return json.dumps({k: result[k] for k in keep}), json.dumps(flow), json.dumps(snaps)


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
                server = Server(binary, db, log)
                job = server.call("/v1/jobs", PARAMS)["id"]
                # Past several checkpoints, then the process goes.
                server.wait(job, lambda j: j["progress"]["periods_done"] >= 85)
                server.stop(sig)
                server = Server(binary, db, log)
                done = server.wait(job, lambda j: j["state"] in ("succeeded", "failed"))
                if done["state"] != "succeeded":
                    sys.exit(f"resume: {name}: the job {done['state']}: {done.get('error')}")
                interrupted = outcome(server, job)
                reference_job = server.call("/v1/jobs", PARAMS)["id"]
                server.wait(reference_job, lambda j: j["state"] == "succeeded")
                check(name, interrupted, outcome(server, reference_job))
                with open(log) as f:
                    m = re.findall(rf"job {job} succeeded after .* \(resumed from its checkpoint at period (\d+)\)", f.read())
                if not m or int(m[-1]) < 80:
                    sys.exit(f"resume: {name}: the job did not resume from a checkpoint at period 80 or later")
                print(f"resume: {name}: resumed from period {m[-1]}, attempt {done['attempts']}")
                server.stop(signal.SIGTERM)
        except SystemExit:
            with open(log) as f:
                sys.stderr.write(f.read()[-4000:])
            raise


if __name__ == "__main__":
    main()
