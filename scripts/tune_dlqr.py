"""Grid search of DLQR weights on the full model (issue 18 item 3; controllers/dlqr_running.yaml).

Usage: python scripts/tune_dlqr.py [GAIT.json ...] [--rate-weights 1,0.1,0.01]
       [--r-weights 1e-2,1e-4,1e-6,1e-7,1e-8] [--perturbations 0.05,0.1] [--steps 50]
       [-o docs/results/dlqr_tuning.csv]

Q = diag(1, ..., 1, q, ..., q) (1 on the section's angles in rad, q on its rates in rad/s;
the biped's 4 + 4, a five-link walker's 5 + 5), R = rho I (N m). For each
(q, rho) on the grid and each gait, DLQR is designed on the exact linearisation and run on
the full nonlinear model from x* (1 + p) and x* (1 - p) for each p. The score of a pair is
(runs that settle, over all gaits and starts; then the sum of their steps to settle, fewer
is better); the best pair is printed, and every row is written to the CSV.
"""

import argparse
import csv
import sys
from pathlib import Path

from hybridkit.controllers import DLQR, DesignError

from hybridkit import atomic_open, design_controller, load_gait, run_closed_loop

ROOT = Path(__file__).resolve().parent.parent
GAITS = ["running_level_basin10.json", "running_level.json"]


def _floats(text):
    return [float(v) for v in text.split(",")]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="*", default=[str(ROOT / "gaits" / g) for g in GAITS])
    parser.add_argument("--rate-weights", default="1,0.1,0.01")
    parser.add_argument("--r-weights", default="1e-2,1e-4,1e-6,1e-7,1e-8")
    parser.add_argument("--perturbations", default="0.05,0.1")
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "results" /
                                                       "dlqr_tuning.csv"))
    args = parser.parse_args(argv)
    gaits = [(Path(g).name, load_gait(g)) for g in args.gaits]
    starts = [s * p for p in _floats(args.perturbations) for s in (1.0, -1.0)]
    rows, scores = [], {}
    for q in _floats(args.rate_weights):
        for rho in _floats(args.r_weights):
            settled = total = 0
            for name, gait in gaits:
                half = gait.system.n_state // 2
                cells = []
                try:
                    controller = design_controller(DLQR(Q=[1.0] * half + [q] * half, R=rho), gait)
                except DesignError as exc:
                    cells = [f"design failed: {exc}"] * len(starts)
                else:
                    for p in starts:
                        run = run_closed_loop(gait, controller, p, args.steps)
                        cells.append(run.settled_at if run.settled else run.status.value)
                for p, c in zip(starts, cells):
                    rows.append({"gait": name, "rate_weight": q, "R": rho, "perturb": p,
                                 "settled_at": c})
                    if isinstance(c, int):
                        settled += 1
                        total += c
                print(f"q {q:g}, R {rho:g}, {name}: " + ", ".join(
                    f"{p:+.0%} {c}" for p, c in zip(starts, cells)), file=sys.stderr)
            scores[(q, rho)] = (settled, -total)
    best = max(scores, key=scores.get)
    with atomic_open(args.output, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["gait", "rate_weight", "R", "perturb", "settled_at"])
        w.writeheader()
        w.writerows(rows)
    settled, total = scores[best]
    print(f"best: Q = diag(1 on the angles, {best[0]:g} on the rates), R = {best[1]:g}: {settled} of "
          f"{len(gaits) * len(starts)} runs settle, {-total} steps in all; written {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
