#!/usr/bin/env python3
"""The adaptive onset study against a plain grid sweep (issue 10; not a CI test)

    python3 bench/onset_adaptive.py [--url http://127.0.0.1:8080] [--grid-steps 0.05]

On the paper's parameters (the defaults, 200 + 400 periods): POST /v1/onsets
over Gamma 1.0-2.0 from a coarse grid of 6 points, 2 seeds, tolerance 0.03
on the width of the Gamma_c band (16th-84th percentiles), and a budget of
120 runs; then, for each --grid-steps value, a plain sweep over the same
range with the same 2 seeds and run lengths. Prints per round of the study
its runs, particle-steps, Gamma_c and band, and for each the totals: runs,
particle-steps (steps x particles of every run), Gamma_c and band, and wall
time. Both use the same estimator (hinge_J2_window, the default), so the
comparison is the cost of reaching a band; for the grids it also prints the
other methods the sweep document reports (hinge_J2_corrected: every point).

Requests carry an Idempotency-Key made from their spec, so a second call
against the same server reads the finished study and sweeps again.
"""
import argparse
import hashlib
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reproduce  # noqa: E402  (its call())

SEEDS = 2
STUDY = {
    "base": {},
    "gamma": {"from": 1.0, "to": 2.0, "points": 6},
    "seeds": SEEDS,
    "tolerance": 0.03,
    "budget": {"max_runs": 120},
}


def call(url, method="GET", body=None, token=None, key=None):
    return json.loads(reproduce.call(url, method, body, token, key))


def key_of(prefix, spec):
    return prefix + hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:24]


def wait(url, token, done_of):
    while True:
        doc = call(url, token=token)
        print(f"  {doc['id']}: {doc['state']}, {done_of(doc)}", file=sys.stderr)
        if doc["state"] in ("succeeded", "failed", "cancelled"):
            return doc
        time.sleep(10)


def seconds_between(a, b):
    from datetime import datetime
    f = "%Y-%m-%dT%H:%M:%S.%fZ"
    return (datetime.strptime(b, f) - datetime.strptime(a, f)).total_seconds()


def run_cost(url, token, job_ids):
    """Particle-steps and the span of wall time of these runs."""
    steps, first, last = 0.0, None, None
    for jid in job_ids:
        job = call(f"{url}/v1/jobs/{jid}", token=token)
        result = call(f"{url}/v1/jobs/{jid}/result", token=token)
        steps += result["steps"] * job["params"]["particles"]
        first = job["started_at"] if first is None or job["started_at"] < first else first
        last = job["finished_at"] if last is None or job["finished_at"] > last else last
    return steps, seconds_between(first, last)


def band(g):
    if not g or not g.get("found"):
        return "none found" + (f" ({g['reason']})" if g and g.get("reason") else "")
    text = f"{g['value']:.3f}, band {g['p16']:.3f}-{g['p84']:.3f} (width {g['p84'] - g['p16']:.3f})"
    # A hinge that does not fit: the band is the model-free bracket (docs/statistics.md).
    return text + (f"; misfit, chi2 {g['chi2']:.0f} on {g['dof']}" if g.get("misfit") else "")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--token", default=os.environ.get("GRAINFLOW_TOKEN"))
    ap.add_argument("--grid-steps", default="0.05", help="comma-separated steps of the plain grid sweeps")
    a = ap.parse_args()

    created = call(a.url + "/v1/onsets", "POST", STUDY, a.token, key_of("onset-adaptive-", STUDY))
    study = wait(f"{a.url}/v1/onsets/{created['id']}", a.token,
                 lambda d: f"round {d['progress']['rounds']}, {d['progress']['runs_finished']}/{d['progress']['runs_total']} runs")
    jobs = [j for p in study["points"] for j in p["jobs"]]
    study_steps, study_wall = run_cost(a.url, a.token, jobs)

    print(f"## Adaptive onset study {study['id']} ({study['state']}; stop: {study['outcome']['stop']})\n")
    print("| round | runs so far | particle-steps so far | Γc | band (16-84%) | width | stable | next points (Γ × runs) |")
    print("|---|---|---|---|---|---|---|---|")
    for h in study["history"]:
        g = h.get("gamma_c") or {}
        found = g.get("found")
        nxt = ", ".join(f"{p['gamma']:.3f}×{p['runs']}" + (f" (×{p['length']} periods)" if p.get("length", 1) > 1 else "")
                        for p in h.get("next", [])) or "—"
        print(f"| {h['round']} | {h['runs']} | {h['particle_steps']:.3e} | "
              + (f"{g['value']:.3f} | {g['p16']:.3f}-{g['p84']:.3f} | {g['width']:.3f}" if found else "— | — | —")
              + f" | {'yes' if g.get('stable') else 'no'} | {nxt} |")
    print("\nPoints (Γ: seeds, J2_corrected mean ± stderr):\n")
    for p in study["points"]:
        j2 = p["J2_corrected"]
        print(f"- {p['gamma']:.3f}: {len(p['seeds'])} seeds, {j2['mean']:.2e} ± {j2.get('stderr', 0):.2e}")

    rows = [("adaptive study", len(jobs), study_steps, band(study["gamma_c"]), study_wall)]
    for step in [float(s) for s in a.grid_steps.split(",") if s]:
        spec = {"gamma": {"from": 1.0, "to": 2.0, "step": step}, "seeds": SEEDS}
        sid = call(a.url + "/v1/sweeps", "POST", spec, a.token, key_of("onset-adaptive-grid-", spec))["id"]
        sweep = wait(f"{a.url}/v1/sweeps/{sid}", a.token,
                     lambda d: f"{d['progress']['jobs_finished']}/{d['progress']['jobs_total']} runs")
        curve = sweep["curves"][0]
        grid_jobs = [j for p in curve["points"] for j in p["jobs"]]
        steps, wall = run_cost(a.url, a.token, grid_jobs)
        rows.append((f"grid sweep {sid}, step {step}", len(grid_jobs), steps, band(curve["gamma_c"]), wall))
        for name, g in (curve.get("gamma_c_methods") or {}).items():
            cut = f", cut-offs {g['cutoffs']} → {[round(x, 3) for x in g['cutoff_gamma_c']]}" if "cutoffs" in g else ""
            print(f"  step {step}, {name}: {band(g)}{cut}")

    print(f"\nStudy's cut-offs: {study['gamma_c'].get('cutoffs')} → {study['gamma_c'].get('cutoff_gamma_c')}")
    print("\n| | runs | particle-steps | Γc (hinge_J2_window) | wall s (first start to last finish) |")
    print("|---|---|---|---|---|")
    for name, runs, steps, b, wall in rows:
        print(f"| {name} | {runs} | {steps:.3e} | {b} | {wall:.0f} |")


if __name__ == "__main__":
    main()
