#!/usr/bin/env python3
"""Why the paper's onset is lower: Gamma_c against size dispersity and the start (issue 17; not a CI test)

    python3 bench/dispersity_study.py [--url http://127.0.0.1:8080] [--seeds 2] [--max-runs 120]

One adaptive onset study (POST /v1/onsets, as bench/onset_adaptive.py) per
case, on the paper's parameters otherwise: uniform size_dispersity 0, 0.05,
0.1, 0.2; bidisperse 1:1.2, half and half; the monodisperse bed from a
random start (initial_state random). Prints per case Gamma_c with its band
(16th-84th percentiles of the study's estimator) and the psi_6 of the
settled bed (psi6_settled, the mean |psi_6,i|; sim/order.hpp), averaged over
the study's runs with its standard deviation, and psi6_mean, the mean over
the measured samples. Runs are at most --max-runs per case; long enough
that the bands are narrower than the differences is the point of the study
(docs/reproduction.md): widen --max-runs or lower --tolerance if they are not.

Requests carry an Idempotency-Key made from their spec, so a second call
against the same server reads the finished studies again.
"""
import argparse
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from onset_adaptive import band, call, key_of, wait  # noqa: E402

# The lattice start's spacing is 1.1 times the largest diameter in every
# case, the default 2.2 = 1.1 d of the monodisperse bed (lattice_spacing
# must be at least the largest diameter).
D = 2.0
CASES = [
    ("uniform 0 (mono, lattice)", {"size_distribution": "uniform", "size_dispersity": 0.0}),
    ("uniform 0.05", {"size_distribution": "uniform", "size_dispersity": 0.05, "lattice_spacing": 1.1 * D * 1.05}),
    ("uniform 0.1", {"size_distribution": "uniform", "size_dispersity": 0.1, "lattice_spacing": 1.1 * D * 1.1}),
    ("uniform 0.2", {"size_distribution": "uniform", "size_dispersity": 0.2, "lattice_spacing": 1.1 * D * 1.2}),
    ("bidisperse 1:1.2, half and half", {"size_distribution": "bidisperse", "size_ratio": 1.2, "small_fraction": 0.5,
                                         "lattice_spacing": 1.1 * D * 1.2 / (0.5 + 0.5 * 1.2)}),
    ("mono, random start", {"initial_state": "random"}),
]


def mean_sd(values):
    if not values:
        return "n/a (the result carries no psi6 fields)"
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.3f} ± {sd:.3f} ({len(values)} runs)"


def bracket(study):
    """The model-free interval of the onset: the largest measured Gamma below
    the first one from which J2_corrected is above 2 standard errors, and
    that one. It holds the onset whatever the shape of the rise; the hinge's
    band, which assumes a straight rise, may be narrower or lie partly
    below it (a weak rise below 2 sigma)."""
    g = study["gamma_c"] or {}
    first = g.get("first_significant_gamma")
    if first is None:
        return "none significant"
    below = [p["gamma"] for p in study["points"] if p["gamma"] < first]
    return f"{max(below):.3f}-{first:.3f}" if below else f"below {first:.3f}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--url", default="http://127.0.0.1:8080")
    ap.add_argument("--token", default=os.environ.get("GRAINFLOW_TOKEN"))
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--tolerance", type=float, default=0.03, help="width of the Gamma_c band to stop at")
    ap.add_argument("--max-runs", type=int, default=120, help="budget of runs per case")
    a = ap.parse_args()

    # All studies at once, so that the workers stay busy while a study waits
    # for the last runs of its round.
    created = []
    for name, base in CASES:
        spec = {
            "base": base,
            "gamma": {"from": 0.8, "to": 2.0, "points": 7},
            "seeds": a.seeds,
            "tolerance": a.tolerance,
            "budget": {"max_runs": a.max_runs},
        }
        print(f"{name}: POST /v1/onsets", file=sys.stderr)
        created.append(call(a.url + "/v1/onsets", "POST", spec, a.token, key_of("dispersity-study-", spec))["id"])
    rows = []
    for (name, _), sid in zip(CASES, created):
        study = wait(f"{a.url}/v1/onsets/{sid}", a.token,
                     lambda d: f"round {d['progress']['rounds']}, "
                               f"{d['progress']['runs_finished']}/{d['progress']['runs_total']} runs")
        settled, sampled = [], []
        for p in study["points"]:
            for jid in p["jobs"]:
                result = call(f"{a.url}/v1/jobs/{jid}/result", token=a.token)
                if "psi6_settled" in result:
                    settled.append(result["psi6_settled"])
                if result.get("psi6_mean") is not None:
                    sampled.append(result["psi6_mean"])
        runs = sum(len(p["jobs"]) for p in study["points"])
        rows.append((name, study["id"], runs, band(study["gamma_c"]), bracket(study), mean_sd(settled),
                     mean_sd(sampled)))

    print("| case | study | runs | Γc, band (16-84%) | bracket | ψ6 settled | ψ6 over the measured samples |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(str(x) for x in row) + " |")


if __name__ == "__main__":
    main()
