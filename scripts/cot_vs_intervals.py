"""COT versus torque-interval size (paper Figure 6d): CSV and plot, each point a solved gait.

Usage: python scripts/cot_vs_intervals.py [GAIT.json] [-o OUTDIR] [--counts 1,2,4,6,8]

Continuation in the number of intervals: n = 1 is the constant-torque gait (default
gaits/running_level.json, re-solved for minimum COT), and each n > 1 warm-starts
``hybridkit gait solve`` from the previous point's gait with n stance intervals of
0.08 / n s and n flight intervals of 0.16 / n s (n = 4 and 8 are the paper's section 3.3
cases). Every point's gait file (with its command in the provenance) goes to
OUTDIR/intervals/, the table to OUTDIR/cot_vs_intervals.csv, the plot beside it.
With --tabulate nothing is solved: the table and plot are rebuilt from the gait files
already in OUTDIR/intervals/ (their stored metrics; refresh those after a metric change
with ``hybridkit gait check --update``).
"""

import argparse
import csv
import json
import sys
from pathlib import Path

from hybridkit import atomic_open
from hybridkit.cli import main as hybridkit
from hybridkit.figures import cot_intervals_plot, save_figure

ROOT = Path(__file__).resolve().parent.parent
STANCE_SPAN_S = 0.08
"""Stance time covered by the intervals (the paper's 4 x 0.02 s and 8 x 0.01 s)."""
FLIGHT_SPAN_S = 0.16
"""Flight time covered by the intervals (4 x 0.04 s and 8 x 0.02 s)."""
COLUMNS = ("interval_s", "stance_intervals", "flight_intervals", "flight_dt", "cot",
           "stance_time", "flight_time", "residual", "max_friction_ratio", "gait")


def solve_point(graph: Path, warm: Path, n: int, out: Path, max_iter: int) -> dict | None:
    """Solve the n-interval gait from ``warm``; its metrics, or None if no gait was found."""
    args = ["gait", "solve", str(graph), "--warm-start", str(warm), "--max-iter", str(max_iter),
            "-o", str(out), "--json"]
    if n > 1:
        args += ["--stance-intervals", str(n), "--stance-dt", f"{STANCE_SPAN_S / n:.6g}",
                 "--flight-intervals", str(n), "--flight-dt", f"{FLIGHT_SPAN_S / n:.6g}"]
    print(f"n = {n}: hybridkit {' '.join(args)}", file=sys.stderr, flush=True)
    if hybridkit(args) != 0:
        return None
    return json.loads(out.read_text())["metrics"]


def point_row(n: int, metrics: dict | None, gait_path: Path, out: Path) -> dict:
    """The table row of the n-interval point; its gait columns are blank if not solved."""
    row = {"stance_intervals": n, "flight_intervals": n,
           "interval_s": metrics["stance_time"] if n == 1 and metrics else STANCE_SPAN_S / n,
           "flight_dt": "" if n == 1 else FLIGHT_SPAN_S / n}
    if metrics is not None:
        row |= {k: metrics[k] for k in ("cot", "stance_time", "flight_time", "residual",
                                        "max_friction_ratio")}
        row["gait"] = str(gait_path.relative_to(out))
    return row


def write_csv(path: Path, rows: list[dict]) -> None:
    """Atomically write the sweep table."""
    with atomic_open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?",
                        default=str(ROOT / "gaits" / "running_level.json"))
    parser.add_argument("-o", "--output", default=str(ROOT / "report"))
    parser.add_argument("--counts", default="1,2,4,6,8", help="interval counts per phase")
    parser.add_argument("--max-iter", type=int, default=2000, help="IPOPT iterations per stage")
    parser.add_argument("--tabulate", action="store_true",
                        help="solve nothing: rebuild the table from OUTDIR/intervals/*.json")
    args = parser.parse_args()
    out = Path(args.output)
    graph = ROOT / "gaits" / "running.yaml"
    warm, rows = Path(args.gait), []
    for n in (int(c) for c in args.counts.split(",")):
        gait_path = out / "intervals" / f"intervals_{n}.json"
        if args.tabulate:
            m = json.loads(gait_path.read_text())["metrics"] if gait_path.exists() else None
        else:
            gait_path.parent.mkdir(parents=True, exist_ok=True)
            m = solve_point(graph, warm, n, gait_path, args.max_iter)
            warm = gait_path if m is not None else warm
        rows.append(point_row(n, m, gait_path, out))
        write_csv(out / "cot_vs_intervals.csv", rows)
    save_figure(cot_intervals_plot(out / "cot_vs_intervals.csv").figure, out / "cot_vs_intervals")
    solved = sum(1 for r in rows if r.get("cot") not in (None, ""))
    print(f"wrote {out / 'cot_vs_intervals.csv'} and cot_vs_intervals.png/svg "
          f"({solved}/{len(rows)} {'gait files found' if args.tabulate else 'solved'})")


if __name__ == "__main__":
    main()
