"""Speed of the hot path: one P(x, u), exact (A, B), finite-difference (A, B), one cold solve.

Usage: python benchmarks/bench_poincare.py [GAIT.json] [--no-solve]

Times are the median of repeated runs on this machine (wall clock, one process).
"""

import sys
import time
from pathlib import Path

import numpy as np

from hybridkit.gait_file import load_gait
from hybridkit.gait_solve import solve_gait
from hybridkit.linearize import linearize
from hybridkit.poincare import PoincareMap
from hybridkit.shooting import GaitConstraints

ROOT = Path(__file__).resolve().parent.parent


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    gait = load_gait(args[0] if args else ROOT / "gaits" / "running_level.json")
    pmap = PoincareMap(gait.system)
    x, u = gait.x, gait.u
    t_p = median_time(lambda: pmap(x, u), 30)
    t_exact = median_time(lambda: linearize(pmap, x, u), 10)
    t_fd = median_time(lambda: pmap.jacobian_fd(x, u), 3)
    print(f"gait {gait.path.name}: {len(x)} states, {len(u)} controls")
    print(f"P(x, u)            {t_p * 1e3:8.2f} ms")
    print(f"exact (A, B)       {t_exact * 1e3:8.2f} ms  ({t_exact / t_p:.1f} x P)")
    print(f"central-FD (A, B)  {t_fd * 1e3:8.2f} ms  ({t_fd / t_p:.1f} x P)")
    if "--no-solve" not in argv:
        system = gait.system
        t0 = time.perf_counter()
        fp = solve_gait(system, GaitConstraints(speed=system.gait.speed,
                                                clearance=system.gait.clearance),
                        starts=1, seed=0, progress=lambda m: None)
        print(f"cold gait solve    {time.perf_counter() - t0:8.2f} s   (1 random start: "
              f"{fp.message}, residual {fp.residual:.1e})")


if __name__ == "__main__":
    main(sys.argv[1:])
