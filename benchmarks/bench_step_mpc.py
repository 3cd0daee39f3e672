"""StepMPC against DLQR and pole placement on gaits/running_level.json (issue 19).

Steps to settle (DESIGN.md's rule, 50 steps) from x* (1 + p), p = +-5, 10, 15, 20 %, for each
controller, and StepMPC's compute per step (median, worst; by part: linearisation, event
margins, QP, the full-model check of the first step). Writes one JSON object to stdout (or
``-o FILE``). Basin maps come from the command line (see the README)::

    python benchmarks/bench_step_mpc.py -o docs/results/step_mpc_bench.json
    hybridkit basin gaits/running_level.json --controller controllers/step_mpc.yaml \\
        --controller controllers/dlqr.yaml --controller controllers/pole_placement.yaml \\
        --range 0.2 --grid 5 -o docs/results/basin_step_mpc
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from hybridkit.controllers import load_controller

from hybridkit import PoincareMap, design_controller, load_gait, run_closed_loop

ROOT = Path(__file__).resolve().parent.parent
SPECS = ("step_mpc", "dlqr", "pole_placement")
PERTURBATIONS = (0.05, -0.05, 0.10, -0.10, 0.15, -0.15, 0.20, -0.20)


def run(gait, pmap, name: str, perturb: float, steps: int) -> dict:
    """One closed-loop run: its outcome and the controller's per-step seconds."""
    controller, _ = load_controller(ROOT / "controllers" / f"{name}.yaml")
    design_controller(controller, gait, pmap)
    result = run_closed_loop(gait, controller, perturb, steps, pmap=pmap)
    acted = [s for s in result.steps if s["u"] is not None]
    out = {"controller": name, "perturb": perturb, "status": result.status.value,
           "settled_at": result.settled_at, "steps_run": len(result.steps) - 1,
           "seconds": [s["controller_seconds"] for s in acted]}
    if name == "step_mpc":
        out["fallbacks"] = sum(s["fallback"] is not None for s in acted)
        out["iterations"] = [s["iterations"] for s in acted]
        out["parts"] = [s["seconds_by_part"] for s in acted]
    return out


def timing(runs: list[dict]) -> dict:
    """Median and worst seconds per step over the runs, and the median share of each part."""
    seconds = np.concatenate([r["seconds"] for r in runs])
    parts = [p for r in runs for p in r.get("parts", [])]
    names = sorted({k for p in parts for k in p})
    share = {k: float(np.median([p.get(k, 0.0) for p in parts])) for k in names}
    return {"steps": int(seconds.size), "median": float(np.median(seconds)),
            "worst": float(np.max(seconds)), "median_by_part": share}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gait", default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("-o", "--output", help="JSON file (default: stdout)")
    args = parser.parse_args(argv)
    gait = load_gait(args.gait)
    pmap = PoincareMap(gait.system)
    runs = []
    for name in SPECS:
        for p in PERTURBATIONS:
            runs.append(run(gait, pmap, name, p, args.steps))
            print(f"{name} {p:+.0%}: {runs[-1]['status']} at {runs[-1]['settled_at']}",
                  file=sys.stderr, flush=True)
    table = {name: {f"{p:+.2f}": next(r["settled_at"] if r["status"] == "settled" else r["status"]
                                      for r in runs if r["controller"] == name and r["perturb"] == p)
                    for p in PERTURBATIONS} for name in SPECS}
    report = {"gait": args.gait, "steps": args.steps, "steps_to_settle": table,
              "compute": {name: timing([r for r in runs if r["controller"] == name])
                          for name in SPECS},
              "step_mpc_fallbacks": sum(r.get("fallbacks", 0) for r in runs), "runs": runs}
    text = json.dumps(report, indent=1)
    if args.output:
        Path(args.output).write_text(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
