"""COT versus slope (paper Figure 5): CSV and plot, each point a solved gait.

Usage: python scripts/cot_vs_slope.py [GAIT.json] [-o OUTDIR] [--workers N] [--scheduler ADDRESS]

Continuation from the gait file (default gaits/running_level_mincot.json, the lowest-COT
branch; the robust default gait's branch stops short of 10 deg) over slopes -5..10 deg; the
upward and downward branches run in parallel (local processes, or a Dask scheduler; an
unreachable one exits 1 with a one-line message).
The figure alone, from an existing CSV: hybridkit plot cot-slope OUTDIR/cot_vs_slope.csv -o
OUTDIR/cot_vs_slope.
"""

import argparse
import sys
from pathlib import Path

from hybridkit import GaitConstraints, load_gait
from hybridkit.executor import SchedulerError, make_executor
from hybridkit.figures import cot_slope_plot, save_figure
from hybridkit.gait.sweeps import slope_sweep, write_sweep_csv

ROOT = Path(__file__).resolve().parent.parent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "running_level_mincot.json"))
    parser.add_argument("-o", "--output", default=str(ROOT / "report"))
    parser.add_argument("--slopes", default="-5,-2.5,0,2.5,5,7.5,10")
    parser.add_argument("--workers", type=int, help="local processes (default: all cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler tcp://host:port")
    args = parser.parse_args()
    gait = load_gait(args.gait)
    system = gait.system
    slopes = [float(s) for s in args.slopes.split(",")]
    constraints = GaitConstraints(speed=system.gait.speed, clearance=system.gait.clearance,
                                  friction=gait.data.get("provenance", {}).get(
                                      "constraints", {}).get("friction"))
    try:
        with make_executor(args.scheduler, args.workers) as executor:
            points = slope_sweep(system, gait.x, gait.u, slopes, constraints, executor=executor)
    except SchedulerError as exc:
        sys.exit(f"cot_vs_slope: {exc}")
    out = Path(args.output)
    write_sweep_csv(out / "cot_vs_slope.csv", points)
    ok = [p for p in points if p.metrics is not None]
    save_figure(cot_slope_plot(out / "cot_vs_slope.csv").figure, out / "cot_vs_slope")
    print(f"wrote {out / 'cot_vs_slope.csv'} and cot_vs_slope.png/svg ({len(ok)}/{len(points)} solved)")


if __name__ == "__main__":
    main()
