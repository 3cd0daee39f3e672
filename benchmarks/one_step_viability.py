"""Can any control complete the first step from a perturbed start, and how close to x* can it end?

Usage: python benchmarks/one_step_viability.py [GAIT.json] [--perturb 0.1] [--iterations 120]

Differential evolution (SciPy) over one step's controls within the URDF's effort limits, on
the full model: the score of a control is ||P(x0, u) - x*|| when the step completes, else
1000 minus how long the step ran before it failed. It answers whether a start is outside the
gait's one-step viable set (no control completes the step) and what the best one-step
correction achieves, which bounds what any step-to-step controller can do on its first step.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from hybridkit import PoincareMap, load_gait

ROOT = Path(__file__).resolve().parent.parent


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("--perturb", type=float, default=0.1, help="x0 = x* (1 + p)")
    parser.add_argument("--iterations", type=int, default=120, help="generations")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    gait = load_gait(args.gait)
    pmap = PoincareMap(gait.system)
    phases = sum(p.intervals for p in gait.system.phases)
    effort = np.array([gait.system.robot.motor(m).effort for m in gait.system.motors] * phases)
    x0 = gait.x * (1.0 + args.perturb)
    completed = []

    def score(u):
        r = pmap(x0, u)
        if r.ok:
            completed.append(1)
            return float(np.linalg.norm(r.x_next - gait.x))
        return 1e3 - sum(r.durations.values())

    started = time.perf_counter()
    res = differential_evolution(score, list(zip(-effort, effort)), maxiter=args.iterations,
                                 popsize=12, seed=args.seed, polish=False, tol=0)
    print(f"{Path(args.gait).name} from {args.perturb:+.0%}: start error "
          f"{np.linalg.norm(x0 - gait.x):.3f}; {len(completed)} of {res.nfev} controls complete "
          f"the step; the best ends at error {res.fun:.3f} with u = {np.round(res.x, 1)} "
          f"({time.perf_counter() - started:.0f} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
