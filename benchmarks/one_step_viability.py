"""Can any control complete the first step from a perturbed start, and how close to x* can it end?

Usage: python benchmarks/one_step_viability.py [GAIT.json] [--perturb 0.1] [--iterations 120]
       [--horizon 2] [--then controllers/step_mpc.yaml [--candidates 20]]
       [--coordinate dhip_1=0.2 ...]

Differential evolution (SciPy) over one step's controls within the URDF's effort limits, on
the full model: the score of a control is ||P(x0, u) - x*|| when the step completes, else
1000 minus how long the step ran before it failed. It answers whether a start is outside the
gait's one-step viable set (no control completes the step) and what the best one-step
correction achieves, which bounds what any step-to-step controller can do on its first step.
``--horizon H`` searches the controls of H steps at once (score ||x_H - x*||; a failure in
step j scores 1000 (H - j) minus how long it ran): whether a plan over H steps that accepts a
worse first step exists at all. ``--then SPEC`` runs that controller (50 steps) from where
the best control ends: whether a step that does not reduce the error can still start a
recovery; with ``--candidates N`` from each of the N searched controls that complete the
steps with the least error (distinct end states), so that a recovery that starts with a worse
first step is found too.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from hybridkit.controllers import load_controller
from scipy.optimize import differential_evolution

from hybridkit import PoincareMap, design_controller, load_gait, run_closed_loop
from hybridkit.model.section import section_names

ROOT = Path(__file__).resolve().parent.parent


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("--perturb", type=float, default=0.1, help="x0 = x* (1 + p)")
    parser.add_argument("--coordinate", action="append", default=[], metavar="NAME=P",
                        help="perturb only these section coordinates, x0_i = x*_i (1 + P) "
                             "(a basin map's cell); repeatable")
    parser.add_argument("--iterations", type=int, default=120, help="generations")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--horizon", type=int, default=1, help="steps searched at once")
    parser.add_argument("--then", help="a controller spec to run from the best first step's end")
    parser.add_argument("--candidates", type=int, default=1,
                        help="with --then: run it from this many of the best completed searches")
    parser.add_argument("--steps", type=int, default=50, help="with --then: steps of each run")
    args = parser.parse_args(argv)
    gait = load_gait(args.gait)
    pmap = PoincareMap(gait.system)
    effort = gait.system.control_efforts()
    if args.coordinate:
        relative = np.zeros(gait.x.size)
        names = section_names(gait.system)
        for item in args.coordinate:
            name, _, value = item.partition("=")
            if name not in names:
                parser.error(f"--coordinate {item}: expected NAME=P with NAME one of {', '.join(names)}")
            relative[names.index(name)] = float(value)
        start = ", ".join(args.coordinate)
    else:
        relative, start = np.full(gait.x.size, args.perturb), f"{args.perturb:+.0%}"
    x0 = gait.x * (1.0 + relative)
    completed = []
    m = effort.size

    def score(controls):
        x = x0
        for j in range(args.horizon):
            r = pmap(x, controls[j * m:(j + 1) * m])
            if not r.ok:
                return 1e3 * (args.horizon - j) - sum(r.durations.values())
            x = r.x_next
        error = float(np.linalg.norm(x - gait.x))
        completed.append((error, x))
        return error

    started = time.perf_counter()
    bounds = list(zip(-effort, effort)) * args.horizon
    res = differential_evolution(score, bounds, maxiter=args.iterations,
                                 popsize=12, seed=args.seed, polish=False, tol=0)
    print(f"{Path(args.gait).name} from {start}: start error "
          f"{np.linalg.norm(x0 - gait.x):.3f}; {len(completed)} of {res.nfev} controls complete "
          f"{args.horizon} step(s); the best ends at error {res.fun:.3f} with u = {np.round(res.x, 1)} "
          f"({time.perf_counter() - started:.0f} s)")
    if args.then and completed:
        controller, _ = load_controller(args.then)
        design_controller(controller, gait, pmap)
        ends = []
        for error, x in sorted(completed, key=lambda c: c[0]):
            if all(np.linalg.norm(x - other) > 1e-3 for other in ends):
                ends.append(x)
            if len(ends) == args.candidates:
                break
        settled = 0
        for x1 in ends:
            run = run_closed_loop(gait, controller, 0.0, args.steps, offset=x1 - gait.x, pmap=pmap)
            settled += run.settled
            errors = " ".join(f"{s['error']:.2g}" for s in run.steps[:12])
            print(f"then {Path(args.then).name} from error {np.linalg.norm(x1 - gait.x):.3f}: "
                  f"{run.status.value}{f' at {run.settled_at}' if run.settled else ''}; "
                  f"errors {errors}", flush=True)
        print(f"{settled} of {len(ends)} runs settle")


if __name__ == "__main__":
    main(sys.argv[1:])
