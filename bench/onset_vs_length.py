#!/usr/bin/env python3
"""Does Gamma_c move with the run length? (issue 10; not a CI test)

    python3 bench/onset_vs_length.py [--url http://127.0.0.1:8080] [--seeds 3] [--other]

Submits the paper's sweep near the onset, Gamma 1.0-1.6 in steps of 0.1 with
3 seeds, at 200 + 400 periods and at 100 + 3,200 periods (paper parameters
otherwise), waits for both, and prints per point the seed means of J,
J_corrected and R with their standard errors (docs/statistics.md), and
Gamma_c by each method the sweep document reports, for both lengths. With
--other it also runs the e = 0.7, t_col = 0.05 sweep of docs/reproduction.md
near its onset (Gamma 1.4-2.6 in steps of 0.2, default periods) and prints
the same.

Sweeps are submitted with an Idempotency-Key made from their spec, so a
second call against the same server (and database) reads the finished
sweeps again instead of running them twice: the numbers a sweep document
gives are computed whenever it is read, so a server with newer estimator
code answers with the new estimates from the same runs.
"""
import argparse
import hashlib
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reproduce  # noqa: E402  (its call())

LENGTHS = [(200, 400), (100, 3200)]
GAMMAS = [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6]
OTHER_GAMMAS = [1.4, 1.6, 1.8, 2.0, 2.2, 2.4, 2.6]


def call(url, method="GET", body=None, token=None, key=None):
    return json.loads(reproduce.call(url, method, body, token, key))


def submit(url, spec, token):
    key = "onset-vs-length-" + hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:24]
    return call(url + "/v1/sweeps", "POST", spec, token, key)["id"]


def wait(url, sid, token):
    while True:
        s = call(f"{url}/v1/sweeps/{sid}", token=token)
        p = s["progress"]
        print(f"  {sid}: {s['state']}, {p['jobs_finished']}/{p['jobs_total']} runs", file=sys.stderr)
        if s["state"] in ("succeeded", "failed", "cancelled"):
            return s
        time.sleep(15)


def est(v, digits=3, fmt="f"):
    if not v or v.get("mean") is None:
        return "—"
    se = v.get("stderr")
    return f"{v['mean']:.{digits}{fmt}} ± {se:.{digits}{fmt}}" if se is not None else f"{v['mean']:.{digits}{fmt}}"


def gamma_c_text(gc):
    if not gc:
        return "not estimated"
    if not gc.get("found"):
        return "none found (" + gc.get("reason", "") + ")"
    text = f"{gc['value']:.3f}, band {gc['p16']:.3f}-{gc['p84']:.3f} (bootstrap sd {gc['std']:.3f})"
    if "first_significant_gamma" in gc:
        first = gc["first_significant_gamma"]
        text += "; J2_corrected > 2 stderr from Γ = " + (f"{first:.2f}" if first is not None else "nowhere")
    return text


def report(title, sweep):
    c = sweep["curves"][0]
    print(f"\n### {title} (sweep {sweep['id']}, {sweep['state']})\n")
    print("| Γ | J | J_corrected | J2_corrected | R | R_corrected | seeds |")
    print("|---|---|---|---|---|---|---|")
    for p in c["points"]:
        print(f"| {p['gamma']:.2f} | {est(p['J'])} | {est(p.get('J_corrected'))} | {est(p.get('J2_corrected'), 1, 'e')} "
              f"| {est(p['R'])} | {est(p.get('R_corrected'))} | {p['J']['count']} |")
    print()
    methods = c.get("gamma_c_methods") or {"hinge_J": c["gamma_c"]}
    for name, gc in methods.items():
        print(f"- Γc by {name}: {gamma_c_text(gc)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--token", default=os.environ.get("GRAINFLOW_TOKEN"))
    ap.add_argument("--other", action="store_true", help="also the e = 0.7, t_col = 0.05 sweep")
    ap.add_argument("--submit-only", action="store_true", help="submit and return")
    a = ap.parse_args()

    specs = [(f"{t} + {m} periods", {"gamma": GAMMAS, "seeds": a.seeds,
                                     "base": {"periods_transient": t, "periods_measure": m, "snapshot_every": 0}})
             for t, m in LENGTHS]
    if a.other:
        specs.append(("e = 0.7, t_col = 0.05, 200 + 400 periods",
                      {"gamma": OTHER_GAMMAS, "seeds": a.seeds, "restitution": [0.7], "collision_time": [0.05],
                       "base": {"snapshot_every": 0}}))
    ids = [(title, submit(a.url, spec, a.token)) for title, spec in specs]
    if a.submit_only:
        for title, sid in ids:
            print(title, sid)
        return
    started = time.time()
    sweeps = [(title, wait(a.url, sid, a.token)) for title, sid in ids]
    print(f"waited {time.time() - started:.0f} s", file=sys.stderr)
    for title, s in sweeps:
        report(title, s)


if __name__ == "__main__":
    main()
