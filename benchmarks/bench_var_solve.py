"""Speed of piecewise-constant torque solves (issue: warm-started 56-unknown solve < 2 min).

Usage: python benchmarks/bench_var_solve.py [GAIT.json] [--intervals 8] [--max-iter 2000]

Warm-starts ``solve_gait`` from a constant-torque gait (default gaits/running_level.json)
with n stance intervals of 0.08 / n s and n flight intervals of 0.16 / n s (n = 8: the
paper's 48 controls, 8 + 48 = 56 unknowns of the single-shooting view) and prints the wall
time, IPOPT's iteration count, the evaluations of the NLP, the COT and the residual; also the
time of one exact (A, B) with its 8 x 3(n + n) B.
"""

import argparse
import time
from pathlib import Path

from hybridkit import GaitConstraints, PoincareMap, linearize, load_gait, solve_gait
from hybridkit.gait.warm_start import resample_controls
from hybridkit.model.graph import ControlPhase

ROOT = Path(__file__).resolve().parent.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("--intervals", type=int, default=8)
    parser.add_argument("--max-iter", type=int, default=2000)
    args = parser.parse_args()
    gait = load_gait(args.gait)
    n = args.intervals
    phases = tuple(ControlPhase(p.mode, n, (0.08 if p.mode == "stance" else 0.16) / n)
                   for p in gait.system.phases)
    system = gait.system.with_phases(phases)
    u0 = resample_controls(gait, system)
    pmap = PoincareMap(system)
    t0 = time.perf_counter()
    lin = linearize(pmap, gait.x, u0)
    t_lin = time.perf_counter() - t0
    print(f"{n} + {n} intervals: {system.n_controls} controls, {len(gait.x) + system.n_controls} "
          f"unknowns (x, u); exact (A, B) with B {lin.B.shape[0]} x {lin.B.shape[1]}: "
          f"{t_lin * 1e3:.1f} ms")
    t0 = time.perf_counter()
    fp = solve_gait(system, GaitConstraints(speed=system.gait.speed,
                                            clearance=system.gait.clearance),
                    initial=(gait.x, u0), max_iter=args.max_iter, progress=lambda m: None)
    print(f"warm-started solve  {time.perf_counter() - t0:8.1f} s, {fp.iterations} IPOPT "
          f"iterations: {fp.message}; COT {fp.cot:.4f}, residual {fp.residual:.1e}")


if __name__ == "__main__":
    main()
