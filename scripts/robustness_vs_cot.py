"""COT against the largest perturbed start a controller brings back (issue 4's trade-off).

Usage: python scripts/robustness_vs_cot.py [GAIT.json ...] [--controller SPEC.yaml ...]
       [--perturbations 0.0025,0.005,...] [--steps 40] [-o docs/results/robustness_vs_cot.csv]

For each gait and controller, closed-loop runs on the full nonlinear model start from
x* (1 + p) and x* (1 - p) (DESIGN.md section 2) for p on the grid, smallest first; the
gait's "largest p survived" is the last p before the first at which either run fails to
settle (||x(k) - x*|| <= 0.01, eq. 36) within the steps. Default gaits: the shipped
running gaits; default controllers: pole placement (poles in [0, 0.2]) and DLQR.
"""

import argparse
import csv
import sys
from pathlib import Path

from hybridkit.controllers import load_controller

from hybridkit import SpecError, atomic_open, design_controller, load_gait, run_closed_loop

ROOT = Path(__file__).resolve().parent.parent
CONTROLLERS = ["pole_placement.yaml", "pole_placement_robust.yaml", "dlqr.yaml"]


def largest_survived(gait, controller, perturbations, steps):
    """(largest p of the grid whose +-p runs both settle, [(p, steps+, steps-) or status])."""
    best, trail = 0.0, []
    for p in perturbations:
        runs = [run_closed_loop(gait, controller, sign * p, steps) for sign in (1.0, -1.0)]
        trail.append((p, [r.settled_at if r.settled else r.status.value for r in runs]))
        if not all(r.settled for r in runs):
            break
        best = p
    return best, trail


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="*",
                        default=[str(p) for p in sorted((ROOT / "gaits").glob("running_*.json"))])
    parser.add_argument("--controller", action="append",
                        help="controller spec (repeatable; default pole placement with "
                             "both eigenvector rules, and DLQR)")
    parser.add_argument("--perturbations", default="0.0025,0.005,0.01,0.02,0.03,0.05,0.075,0.1")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "results" /
                                                       "robustness_vs_cot.csv"))
    args = parser.parse_args()
    grid = sorted(float(p) for p in args.perturbations.split(","))
    specs = args.controller or [str(ROOT / "controllers" / c) for c in CONTROLLERS]
    rows = []
    for path in args.gaits:
        gait = load_gait(path)
        cot = gait.data["metrics"]["cot"]
        for spec in specs:
            controller, _ = load_controller(spec)
            design_controller(controller, gait)
            best, trail = largest_survived(gait, controller, grid, args.steps)
            rows.append({"gait": Path(path).name, "cot": f"{cot:.4f}",
                         "controller": Path(spec).stem, "largest_perturbation": best,
                         "runs": "; ".join(f"{p:g}: {a} / {b}" for p, (a, b) in trail)})
            print(f"{Path(path).name:32s} COT {cot:6.3f}  {Path(spec).stem:15s} largest +-p "
                  f"settled: {best:g}   ({rows[-1]['runs']})", file=sys.stderr, flush=True)
    out = Path(args.output)
    with atomic_open(out, newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {out} ({len(rows)} rows)")


if __name__ == "__main__":
    try:
        main()
    except SpecError as exc:                 # a missing or malformed gait or spec file
        sys.exit(f"robustness_vs_cot: {exc}")
