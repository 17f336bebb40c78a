#!/usr/bin/env python3
"""A sweep of 24 default jobs (8 Gamma x 3 seeds) on two workers, timed from
submission to the sweep's end, against (sum of the runs' own wall_seconds) / 2.

    bench/sweep_nodes.py GRAINFLOW sqlite      one serve --workers 2 on a SQLite file
    bench/sweep_nodes.py GRAINFLOW postgres    serve --workers 0 + 2 x worker --workers 1
                                               (under pg_virtualenv; bench/sweep_nodes.sh)
    bench/sweep_nodes.py GRAINFLOW sqlite paper
                                               the paper's 48-run sweep instead (the 16
                                               Gamma of bench/reproduce.py x 3 seeds), as
                                               issue 14 times it: run two builds' binaries
                                               in turn to compare them
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

SWEEP = {"gamma": [1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.3], "seeds": 3}
PAPER = {"gamma": [0.3, 0.5, 0.7, 0.9, 1.0, 1.1, 1.2, 1.3, 1.44, 1.6, 1.8, 2.0, 2.2, 2.4, 2.71, 3.0], "seeds": 3}


def start(cmd, log):
    out = open(log, "ab")
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE)
    url = None
    while True:
        line = proc.stderr.readline().decode()
        if not line:
            sys.exit(f"sweep_nodes: {cmd[1]} exited at start-up")
        out.write(line.encode())
        m = re.search(r"serving on (http://[^ ]+)", line)
        if m or "grainflow worker with" in line:
            url = m.group(1) if m else None
            break
    threading.Thread(target=lambda: [out.write(l) for l in proc.stderr], daemon=True).start()
    return proc, url


def call(url, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url + path, data=data, method="POST" if data else "GET")
    if data:
        req.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(req, timeout=60) as r:
        return json.loads(r.read())


def main():
    binary, mode = os.path.abspath(sys.argv[1]), sys.argv[2]
    spec = PAPER if sys.argv[3:] == ["paper"] else SWEEP
    with tempfile.TemporaryDirectory() as tmp:
        procs = []
        if mode == "sqlite":
            p, url = start([binary, "serve", "--port", "0", "--db", os.path.join(tmp, "g.db"), "--workers", "2"],
                           os.path.join(tmp, "serve.log"))
            procs.append(p)
        else:
            p, url = start([binary, "serve", "--port", "0", "--db", "postgresql://", "--workers", "0"],
                           os.path.join(tmp, "api.log"))
            procs.append(p)
            for i in range(2):
                procs.append(start([binary, "worker", "--db", "postgresql://", "--workers", "1"],
                                   os.path.join(tmp, f"worker{i}.log"))[0])
        try:
            t0 = time.time()
            sweep = call(url, "/v1/sweeps", spec)
            while call(url, f"/v1/sweeps/{sweep['id']}")["state"] not in ("succeeded", "failed", "cancelled"):
                time.sleep(0.2)
            wall = time.time() - t0
            s = call(url, f"/v1/sweeps/{sweep['id']}")
            ids = [i for c in s["curves"] for p in c["points"] for i in p["jobs"]]
            own = sum(call(url, f"/v1/jobs/{i}/result")["wall_seconds"] for i in ids)
            label = "SQLite, one serve --workers 2" if mode == "sqlite" else "PostgreSQL, 2 worker processes"
            print(f"{label}: {len(ids)} jobs {s['state']}, wall {wall:.1f} s, sum of runs / 2 = {own / 2:.1f} s, "
                  f"overhead {wall / (own / 2):.3f}")
        finally:
            for p in procs:
                p.send_signal(signal.SIGTERM)
                p.wait(timeout=30)


if __name__ == "__main__":
    main()
