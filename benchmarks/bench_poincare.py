"""Speed of the hot path: one P(x, u), exact (A, B), finite-difference (A, B), cold solves.

Usage: python benchmarks/bench_poincare.py [GAIT.json] [--no-solve] [--seeds 0,1,2,3,4]

Times are the median of repeated runs on this machine (wall clock, one process). A cold solve
is one random start (``gait solve --starts 1 --seed S``) for each seed: its time, outcome and
COT, then the median time of the successful ones.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hybridkit import GaitConstraints, PoincareMap, linearize, load_gait, solve_gait

ROOT = Path(__file__).resolve().parent.parent


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("--no-solve", action="store_true", help="skip the cold solves")
    parser.add_argument("--seeds", default="0,1,2,3,4", help="seeds of the cold solves")
    args = parser.parse_args(argv)
    gait = load_gait(args.gait)
    pmap = PoincareMap(gait.system)
    x, u = gait.x, gait.u
    t_p = median_time(lambda: pmap(x, u), 30)
    t_exact = median_time(lambda: linearize(pmap, x, u), 10)
    t_fd = median_time(lambda: pmap.jacobian_fd(x, u), 3)
    print(f"gait {gait.path.name}: {len(x)} states, {len(u)} controls")
    print(f"P(x, u)            {t_p * 1e3:8.2f} ms")
    print(f"exact (A, B)       {t_exact * 1e3:8.2f} ms  ({t_exact / t_p:.1f} x P)")
    print(f"central-FD (A, B)  {t_fd * 1e3:8.2f} ms  ({t_fd / t_p:.1f} x P)")
    if not args.no_solve:
        seeds = [int(v) for v in args.seeds.split(",")]
        system = gait.system
        times = []
        for seed in seeds:
            t0 = time.perf_counter()
            fp = solve_gait(system, GaitConstraints(speed=system.gait.speed,
                                                    clearance=system.gait.clearance),
                            starts=1, seed=seed, progress=lambda m: None)
            elapsed = time.perf_counter() - t0
            if fp.success:
                times.append(elapsed)
            print(f"cold solve seed {seed} {elapsed:8.2f} s   " + (
                f"COT {fp.cot:.4f}, residual {fp.residual:.1e}" if fp.success else
                f"failed: {fp.message}"))
        if times:
            print(f"cold solves        {np.median(times):8.2f} s median of the {len(times)} of "
                  f"{len(seeds)} seeds that found a gait")

if __name__ == "__main__":
    main(sys.argv[1:])
