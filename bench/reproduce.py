#!/usr/bin/env python3
"""Reproduces the paper's Figs. 2, 3, 4 and 5b with a running grainflow server.

    python3 bench/reproduce.py [--url http://127.0.0.1:8080] [--out docs] [--seeds 3]

Submits a Gamma sweep at the paper's parameters (N = 100, W = 26, d = 2,
e = 0.9, t_col = 0.1, b = 1.1, default periods) and one at another e and
t_col, waits for them, and writes into OUT/figures/: the J and R curves of
both sweeps, the flow fields at Gamma = 1.44 and 2.71 (seed 1) and a
snapshot at Gamma = 1.44, plus OUT/figures/reproduction.json with the
sweeps' tables. Prints the table, Gamma_c, the roll directions and the time
the sweeps took against the sum of their runs' own wall seconds.
"""
import argparse
import json
import os
import sys
import time
import urllib.request

GAMMAS = [0.3, 0.5, 0.7, 0.9, 1.0, 1.1, 1.2, 1.3, 1.44, 1.6, 1.8, 2.0, 2.2, 2.4, 2.71, 3.0]


def call(url, method="GET", body=None, token=None, key=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(url, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", "Bearer " + token)
    if key:
        req.add_header("Idempotency-Key", key)
    with urllib.request.urlopen(req, timeout=60) as r:
        return r.read()


def get_json(url, token):
    return json.loads(call(url, token=token))


def wait(url, token):
    while True:
        s = get_json(url, token)
        p = s["progress"]
        print(f"  {s['id']}: {s['state']}, {p['jobs_finished']}/{p['jobs_total']} runs", file=sys.stderr)
        if s["state"] in ("succeeded", "failed", "cancelled"):
            return s
        time.sleep(5)


def roll_direction(flow):
    """Sum of J_y over the central columns and over the wall columns."""
    c = flow["columns"]
    centre = {c // 2 - 1, c // 2, c // 2 + 1}
    walls = {0, c - 1}
    up = sum(cell["jy"] for cell in flow["cells"] if cell["X"] in centre)
    down = sum(cell["jy"] for cell in flow["cells"] if cell["X"] in walls)
    return up, down


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--token", default=os.environ.get("GRAINFLOW_TOKEN"))
    ap.add_argument("--other", default="0.7,0.05", help="restitution,collision_time of the second sweep")
    a = ap.parse_args()
    fig = os.path.join(a.out, "figures")
    os.makedirs(fig, exist_ok=True)
    e2, t2 = (float(x) for x in a.other.split(","))

    started = time.time()
    paper = json.loads(call(a.url + "/v1/sweeps", "POST", {"gamma": GAMMAS, "seeds": a.seeds}, a.token))
    paper = wait(a.url + "/v1/sweeps/" + paper["id"], a.token)
    paper_seconds = time.time() - started
    started = time.time()
    other = json.loads(call(a.url + "/v1/sweeps", "POST",
                            {"gamma": GAMMAS, "seeds": a.seeds, "restitution": [e2], "collision_time": [t2]}, a.token))
    other = wait(a.url + "/v1/sweeps/" + other["id"], a.token)
    other_seconds = time.time() - started

    out = {"paper": paper, "other": other, "wall_seconds": {"paper": paper_seconds, "other": other_seconds}}
    for name, s in (("paper", paper), ("other", other)):
        for q in ("J", "R"):
            with open(os.path.join(fig, f"{name}-{q}.svg"), "wb") as f:
                f.write(call(a.url + f"/v1/sweeps/{s['id']}/{q}.svg", token=a.token))

    # The runs' own wall seconds: the service's overhead is the rest.
    run_seconds = 0.0
    for s in (paper,):
        for p in s["curves"][0]["points"]:
            for job in p["jobs"]:
                run_seconds += get_json(a.url + f"/v1/jobs/{job}/result", a.token)["wall_seconds"]
    out["paper_run_seconds"] = run_seconds

    points = {p["gamma"]: p for p in paper["curves"][0]["points"]}
    rolls = {}
    for g in (1.44, 2.71):
        job = points[g]["jobs"][0]
        flow = get_json(a.url + f"/v1/jobs/{job}/flow", a.token)
        rolls[g] = roll_direction(flow)
        with open(os.path.join(fig, f"flow-{g}.svg"), "wb") as f:
            f.write(call(a.url + f"/v1/jobs/{job}/flow.svg", token=a.token))
    snaps = get_json(a.url + f"/v1/jobs/{points[1.44]['jobs'][0]}/snapshots", a.token)["snapshots"]
    with open(os.path.join(fig, "snapshot-1.44.svg"), "wb") as f:
        f.write(call(a.url + snaps[-1]["href"] + ".svg", token=a.token))
    out["rolls"] = {str(g): {"centre_jy": u, "wall_jy": d} for g, (u, d) in rolls.items()}
    with open(os.path.join(fig, "reproduction.json"), "w") as f:
        json.dump(out, f, indent=1)

    for name, s in (("paper (e = 0.9, t_col = 0.1)", paper), (f"other (e = {e2}, t_col = {t2})", other)):
        c = s["curves"][0]
        print(f"\n{name}: sweep {s['id']}, {s['state']}")
        print("Gamma   J mean   J sd    R mean   R sd")
        for p in c["points"]:
            print(f"{p['gamma']:5.2f}  {p['J']['mean']:7.3f}  {p['J']['std']:6.3f}  {p['R']['mean']:7.3f}  {p['R']['std']:6.3f}")
        gc = c["gamma_c"]
        if gc and gc.get("found"):
            print(f"Gamma_c = {gc['value']:.3f} +- {gc['std']:.3f} (16-84%: {gc['p16']:.3f}-{gc['p84']:.3f})")
        else:
            print("Gamma_c: none found", gc and gc.get("reason"))
    for g, (u, d) in rolls.items():
        print(f"Gamma {g}: sum J_y centre columns {u:+.3f}, wall columns {d:+.3f}")
    workers = 2
    print(f"\npaper sweep: {len(GAMMAS) * a.seeds} runs, {paper_seconds:.1f} s wall; runs' own wall seconds "
          f"{run_seconds:.1f}; ratio to sum/{workers}: {paper_seconds / (run_seconds / workers):.3f}")
    print(f"other sweep: {other_seconds:.1f} s wall")


if __name__ == "__main__":
    main()
