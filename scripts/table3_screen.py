"""Screen a candidate Table 3 gait on issue 18's must-show runs before its full table.

Usage: python scripts/table3_screen.py GAIT.json [...] [--json]

For each gait, on the full model: `place` pole placement (controllers/pole_placement_robust.yaml)
from +5 % and -5 % (15 steps), linear OGY at r = 0.2 (median-gain manifold of nine) from
+5 % (30 steps), the table's state feedback (``PolePlacement(radius=0.3)``, eigenvectors
decided on the full model) from +10 % (30 steps), and the gait's COT, times and max |eig A|.
Each run reports the step it settled at, or its status. Before the runs, `place`'s first
correction from +-5 %, max |K x* 0.05| (N m), and its largest |u* +- K x* 0.05| / effort: on
the gaits searched for issue 18 a correction beyond the motors foretold the fall
(docs/results/table3_search.md). Then how far the linear model carries `place`'s first step
from +-5 %: the open map's growth of the start error, ||A x*|| / ||x*||, and the first
closed-loop step's error on the full model against the linear model's ||(A - B K) x* 0.05||
(the linear step cancels A dx with B K dx; where that cancellation is large, the map's
second-order terms decide the step). And how far the map is linear in the controls: the
relative error ||P(x*, u* + du) - x* - B du|| / ||B du|| of one step under random
corrections du of 50, 100 and 200 N m (largest entry; five draws each, seed 0), its median
and the number of draws whose step fails. About 10-30 s per gait.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def first_correction(gait, controller, perturb: float) -> tuple[float, float]:
    """(max |u - u*| (N m), max |u| / effort) of a state feedback's first step from
    x* (1 +- perturb): u = u* -+ K x* perturb (eq. 26), the worse sign per motor."""
    correction = np.abs(controller.K @ (perturb * gait.x))
    asked = np.abs(gait.u) + correction
    return float(correction.max()), float(np.max(asked / gait.system.control_efforts()))


def first_step_errors(gait, pmap, controller, perturb: float) -> tuple[float, float]:
    """(full model, linear model) error ||x(1) - x*|| after a state feedback's first step from
    x(0) = x* (1 + perturb), u(0) = u* - K dx (eq. 26), the linear model the controller was
    designed on (its A, B); the full model's is NaN if the step fails."""
    dx = perturb * gait.x
    linear = float(np.linalg.norm((controller.A - controller.B @ controller.K) @ dx))
    step = pmap(gait.x + dx, gait.u - controller.K @ dx)
    full = float(np.linalg.norm(step.x_next - gait.x)) if step.ok else float("nan")
    return full, linear


def u_linearity(gait, pmap, B, size_N_m: float, rng, draws: int = 5) -> tuple[float, int]:
    """(median relative error ||P(x*, u* + du) - x* - B du|| / ||B du|| over the draws whose
    step completes (NaN if none), number of failed steps) for ``draws`` random corrections du
    (standard normal, scaled so max |du| = ``size_N_m``) from the fixed point."""
    gaps, failed = [], 0
    for _ in range(draws):
        du = rng.standard_normal(len(gait.u))
        du *= size_N_m / np.abs(du).max()
        step = pmap(gait.x, gait.u + du)
        if not step.ok:
            failed += 1
            continue
        predicted = B @ du
        gaps.append(np.linalg.norm(step.x_next - gait.x - predicted) / np.linalg.norm(predicted))
    return (float(np.median(gaps)) if gaps else float("nan")), failed


U_SIZES_N_M = (50.0, 100.0, 200.0)


def screen(path) -> dict:
    """{metric: value, run name: settled step or status} for one gait file."""
    from hybridkit.controllers import LinearOGY, PolePlacement, load_controller

    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.gait.file import load_gait
    from hybridkit.map.poincare import PoincareMap

    gait = load_gait(path)
    pmap = PoincareMap(gait.system)
    m = gait.data["metrics"]
    out = {"cot": m["cot"], "stance": m["stance_time"], "flight": m["flight_time"],
           "step": m["step_length"], "max_eig": m["max_abs_eigenvalue"],
           "friction": m.get("max_friction_ratio")}

    def outcome(run):
        return run.settled_at if run.settled else run.status.value

    place, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(place, gait, pmap)
    out["place_du_5%_N_m"], out["place_u_5%_over_effort"] = first_correction(gait, place, 0.05)
    out["open_loop_growth"] = float(np.linalg.norm(place.A @ gait.x) / np.linalg.norm(gait.x))
    for p in (0.05, -0.05):
        out[f"place_step1_{p:+.0%}_full"], out[f"place_step1_{p:+.0%}_linear"] = (
            first_step_errors(gait, pmap, place, p))
    rng = np.random.default_rng(0)
    for size in U_SIZES_N_M:
        out[f"u_gap_{size:g}_N_m"], out[f"u_failed_{size:g}_N_m"] = u_linearity(
            gait, pmap, place.B, size, rng)
    for p in (0.05, -0.05):
        out[f"place_{p:+.0%}"] = outcome(run_closed_loop(gait, place, p, 15, pmap=pmap))
    ogy = design_controller(LinearOGY(radius=0.2, candidates=9, select="median_gain"),
                            gait, pmap)
    out["ogy_r0.2_+5%"] = outcome(run_closed_loop(gait, ogy, 0.05, 30, pmap=pmap))
    sf = design_controller(PolePlacement(radius=0.3), gait, pmap)
    out["sf_r0.3_rule"] = sf.describe().get("eigenvectors")
    out["sf_r0.3_+10%"] = outcome(run_closed_loop(gait, sf, 0.10, 30, pmap=pmap))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gaits", nargs="+", help="gait files (JSON)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    results = {}
    for path in args.gaits:
        results[path] = screen(path)
        if not args.json:
            print(path + ": " + ", ".join(
                f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                for k, v in results[path].items()), flush=True)
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
