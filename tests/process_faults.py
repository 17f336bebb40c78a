#!/usr/bin/env python3
"""The real binary under signals and resource limits (docs/reliability.md).

    tests/process_faults.py path/to/grainflow      (ctest -R process_faults)

- SIGTERM with a runaway job (a period of hours: dt_max = 1e-12 behind raised
  step limits) exits at once, status 0, and the job is queued again.
- Under a file-size limit (prlimit --fsize) the server lives on: writes
  past it are 503, reads 200, and every job acknowledged with 201 is there
  after a restart without the limit.
- A stop that cannot finish gracefully (a run going on to a checkpoint that is
  about 1.7 s away, past --stop-deadline 1) is ended at the deadline: status 1,
  the job queued again without that checkpoint. Tried up to three times, when
  the run's speed moves too far for the scenario before the stop.
"""
import os
import sqlite3
import sys
import tempfile
import time

from grainflow_process import Node


def serve(binary, db, log, *args, prefix=()):
    return Node(binary, ["serve", "--port", "0", "--db", db, "--workers", "1", *args], log, "process_faults",
                prefix=prefix)


def job_state(db, job):
    with sqlite3.connect(db) as c:
        return c.execute("SELECT state FROM jobs WHERE id = ?", (job,)).fetchone()[0]


def runaway_job_stops_at_once(binary, tmp, log):
    db = os.path.join(tmp, "runaway.db")
    server = serve(binary, db, log, "--max-steps", "1e300", "--max-particle-steps", "1e300")
    api = server.api()
    job = api.call("/v1/jobs", {"particles": 1, "dt_max": 1e-12, "settle_time_max": 0,
                                   "periods_transient": 1, "periods_measure": 1})["id"]
    api.wait(job, lambda j: j["state"] == "running")
    time.sleep(0.5)
    status, seconds = server.stop()
    if status != 0:
        sys.exit(f"process_faults: SIGTERM with a runaway job: exit status {status}")
    if job_state(db, job) != "queued":
        sys.exit(f"process_faults: the runaway job is {job_state(db, job)} after SIGTERM, not queued")
    print(f"process_faults: SIGTERM with a runaway job: exit 0 after {seconds:.2f} s, the job queued again")


def stop_deadline_ends_a_slow_stop(binary, tmp, log):
    # The scenario needs the run's speed to stay within 1.7x of its
    # measurement until the stop (below). On this VM a process's speed has
    # moved by more (2026-12-23: the same job took 2.05-3.10 s from process
    # to process, and a CI run failed here twice that evening, once with the
    # machine otherwise idle): the run then reaches its checkpoint before the
    # deadline, or expects it past 3 s and stops at once. The stop ends with
    # 0 before the deadline, which says nothing of the deadline; such an
    # attempt is made again, up to three. Any other outcome fails at once.
    for attempt in range(1, 4):
        missed = slow_stop(binary, os.path.join(tmp, f"deadline-{attempt}.db"), log)
        if missed is None:
            return
        print(f"process_faults: attempt {attempt} at a stop past its deadline: {missed}; again")
    sys.exit("process_faults: a stop past its deadline: three attempts, none at the speed the scenario needs")


def checkpoint_period(db, job):
    with sqlite3.connect(db) as c:
        saved = c.execute("SELECT period FROM job_checkpoints WHERE job_id = ?", (job,)).fetchone()
        return saved[0] if saved else None


# None when the stop ended at the deadline as it should; a reason when the
# run's speed moved too far for the scenario (stop_deadline_ends_a_slow_stop).
def slow_stop(binary, db, log):
    server = serve(binary, db, log, "--stop-deadline", "1")
    api = server.api()
    # One checkpoint, at period `at`: a graceful stop runs on to it when it
    # expects to get there within 3 s (api/job_runner.cpp). `at` is chosen
    # from a first run's speed (about 3 ms a period in a release build on an
    # idle machine, 5-10 times that under a sanitizer), so that the
    # checkpoint is some 8 s of running away: more than 1.7 s away once the
    # speed has been measured again below, and reached well within the waits.
    probe = api.call("/v1/jobs", {"settle_time_max": 1, "periods_transient": 100, "periods_measure": 100,
                                     "snapshot_every": 0})["id"]
    api.wait(probe, lambda j: j["state"] == "succeeded", seconds=120)
    wall = api.call(f"/v1/jobs/{probe}/result")["wall_seconds"]
    at = max(200, int(8 / (wall / 200)))
    job = api.call("/v1/jobs", {"settle_time_max": 1, "periods_transient": at, "periods_measure": at,
                                   "checkpoint_every": at, "snapshot_every": 0})["id"]
    first = api.wait(job, lambda j: j["progress"]["periods_done"] >= 20)
    t0, p0 = time.time(), first["progress"]["periods_done"]
    time.sleep(2)  # progress is written every 250 ms: 2 s measure the speed to about 10%
    now = api.call(f"/v1/jobs/{job}")["progress"]["periods_done"]
    period = (time.time() - t0) / max(1, now - p0)
    # SIGTERM when the checkpoint is about 1.7 s of running away: the run goes
    # on to a checkpoint it expects within 3 s, and must not reach it within
    # the 1 s deadline, so 1.7 s leaves the same factor (1.7) for the speed to
    # change either way between this measurement and the stop.
    target = at - int(1.7 / period)
    if now >= target:
        sys.exit(f"process_faults: periods take {period * 1e3:.1f} ms; the checkpoint is too near to test the deadline")
    api.wait(job, lambda j: j["progress"]["periods_done"] >= target, seconds=120)
    status, seconds = server.stop()
    deadline_passed = any("stop deadline passed" in line for line in server.lines)
    if status == 0 and not deadline_passed and job_state(db, job) == "queued":
        saved = checkpoint_period(db, job)
        if saved is not None and saved >= at and seconds <= 1.1:
            return f"the run reached its checkpoint within the deadline, {seconds:.2f} s after SIGTERM"
        if (saved is None or saved < at) and seconds < 1.0:
            return f"the run stopped at once, {seconds:.2f} s after SIGTERM: it expected its checkpoint past 3 s"
    if status != 1:
        sys.exit(f"process_faults: a stop past its deadline: exit status {status} after {seconds:.2f} s, expected 1")
    if not any("stop deadline passed: exiting, 1 running jobs released" in line for line in server.lines):
        sys.exit("process_faults: the log does not say the deadline released the job")
    if job_state(db, job) != "queued":
        sys.exit(f"process_faults: the job is {job_state(db, job)} after the deadline, not queued")
    saved = checkpoint_period(db, job)
    if saved is not None and saved >= at:  # period 0 is a checkpoint too
        sys.exit(f"process_faults: the job has its checkpoint at {at}: the run reached it before the deadline")
    print(f"process_faults: a stop past --stop-deadline 1 ended after {seconds:.2f} s (period {period * 1e3:.1f} ms), "
          "exit 1, the job queued again")
    return None


def file_size_limit_is_503(binary, tmp, log):
    db = os.path.join(tmp, "fsize.db")
    server = serve(binary, db, log, prefix=("prlimit", "--fsize=262144", "--"))
    api = server.api()
    acknowledged, refused = [], 0
    for i in range(300):
        status, body = api.answer("/v1/jobs", {"seed": 1000 + i, "periods_transient": 1, "periods_measure": 1,
                                                  "snapshot_every": 0, "settle_time_max": 1})
        if status == 201:
            acknowledged.append(body["id"])
        elif status == 503:
            refused += 1
            if "request_id" not in body or "SQL" in body["detail"]:
                sys.exit(f"process_faults: the 503 under a file-size limit is not generic: {body}")
            if refused >= 5:
                break
        else:
            sys.exit(f"process_faults: a POST under a file-size limit got {status}: {body}")
        if server.proc.poll() is not None:
            sys.exit(f"process_faults: the server died under a file-size limit (status {server.proc.returncode})")
    if refused == 0:
        sys.exit("process_faults: 300 POSTs fitted under a 256 KiB file-size limit; the test did not reach it")
    status, _ = api.answer("/healthz")
    if status not in (200, 503) or server.proc.poll() is not None:
        sys.exit(f"process_faults: /healthz under the file-size limit: {status}")
    server.stop()
    server = serve(binary, db, log)
    api = server.api()
    missing = [j for j in acknowledged if api.answer(f"/v1/jobs/{j}")[0] != 200]
    server.stop()
    if missing:
        sys.exit(f"process_faults: {len(missing)} of {len(acknowledged)} acknowledged jobs are gone: {missing[:3]}")
    print(f"process_faults: under prlimit --fsize=262144: {len(acknowledged)} jobs acknowledged, then 503 "
          f"(x{refused}); the server lived on and every acknowledged job is there after a restart")


def main():
    binary = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "server.log")
        try:
            runaway_job_stops_at_once(binary, tmp, log)
            file_size_limit_is_503(binary, tmp, log)
            stop_deadline_ends_a_slow_stop(binary, tmp, log)
        except SystemExit:
            with open(log) as f:
                sys.stderr.write(f.read()[-4000:])
            raise


if __name__ == "__main__":
    main()
