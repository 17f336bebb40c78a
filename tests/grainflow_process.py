"""The real `grainflow` binary as a separate process, for the tests that
start, kill, pause and restart it (resume_after_kill, two_serves_sqlite,
process_faults, multi_node).

Node starts `grainflow serve` or `grainflow worker`, waits until it says it
serves (or works), and keeps draining its stderr into a log file so that it
never blocks on a full pipe. Api talks JSON to a serving node. A process a
test leaves running, also when it fails, is killed when Python exits.
"""
import atexit
import json
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

_running = []


@atexit.register
def _kill_leftovers():
    for proc in _running:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


class Node:
    def __init__(self, binary, args, log_path, name="grainflow", prefix=()):
        self.name = name
        self.log_path = log_path
        self.log = open(log_path, "ab")
        self.lines = []
        self.proc = subprocess.Popen([*prefix, binary, *args], stdout=self.log, stderr=subprocess.PIPE)
        _running.append(self.proc)
        self.url = None
        deadline = time.time() + 20
        while time.time() < deadline:
            line = self.proc.stderr.readline().decode()
            self.log.write(line.encode())
            m = re.search(r"serving on (http://[^ ]+)", line)
            if m:
                self.url = m.group(1)
            if m or "grainflow worker with" in line:
                break
        else:
            sys.exit(f"{name}: did not start")
        threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self):
        for line in self.proc.stderr:
            self.lines.append(line.decode())
            self.log.write(line)
            self.log.flush()

    def text(self):
        with open(self.log_path) as f:
            return f.read()

    def api(self):
        return Api(self.url, self.name)

    def stop(self, sig=signal.SIGTERM, timeout=30):
        """Sends sig; returns (exit status, seconds until the process ended)."""
        start = time.time()
        self.proc.send_signal(sig)
        status = self.proc.wait(timeout=timeout)
        return status, time.time() - start


class Api:
    def __init__(self, url, name="grainflow"):
        self.url = url
        self.name = name

    def answer(self, path, body=None):
        """(status, body) of a request, also for an error status."""
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request(self.url + path, data=data, method="POST" if data else "GET")
        if data:
            req.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(req, timeout=30) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def call(self, path, body=None):
        """The body of a request that must succeed."""
        status, reply = self.answer(path, body)
        if status >= 300:
            raise urllib.error.HTTPError(self.url + path, status, reply.get("detail", ""), None, None)
        return reply

    def status(self, path):
        return self.answer(path)[0]

    def wait(self, job, pred, seconds=120):
        """The job once pred holds; a 5xx (the database away, say) is waited out."""
        deadline = time.time() + seconds
        j = {}
        while time.time() < deadline:
            status, reply = self.answer(f"/v1/jobs/{job}")
            if status == 200:
                j = reply
                if pred(j):
                    return j
            elif status < 500:
                sys.exit(f"{self.name}: GET /v1/jobs/{job} answered {status}: {reply}")
            time.sleep(0.05)
        sys.exit(f"{self.name}: job {job} stuck in {j.get('state')} at {j.get('progress')}")

    def outcome(self, job):
        """What must be bit-identical between two runs of the same job: J, R and the counts,
        the flow field and every snapshot (JSON numbers are printed shortest-exact, so equal
        text is equal bits)."""
        result = self.call(f"/v1/jobs/{job}/result")
        flow = self.call(f"/v1/jobs/{job}/flow")
        snaps = [self.call(s["href"]) for s in self.call(f"/v1/jobs/{job}/snapshots")["snapshots"]]
        for s in snaps:
            s.pop("id")
        flow.pop("id")
        keep = ("J", "R", "Ybar", "surface_height", "steps", "speed_limited_steps", "neighbor_builds", "sim_time")
        return json.dumps({k: result[k] for k in keep}), json.dumps(flow), json.dumps(snaps)
