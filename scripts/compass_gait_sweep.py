"""Compass-gait walker versus slope: the period-one gait, its period doubling, the period-two gait.

Usage: python scripts/compass_gait_sweep.py [-o OUTDIR] [--lo 0.02] [--hi 0.09] [--step 0.0025]

Continuation in the downhill slope (rad) from gaits/compass_gait.json: the period-one fixed
point at each slope by Newton's method from its neighbour; the slope where an eigenvalue of
the map passes through -1 (period doubling), by the secant method; beyond it the period-two
gait (the map followed from the period-one gait kicked along the flipping eigenvector, then
Newton's method on the two-step map), continued upward. Writes OUTDIR/compass_gait_sweep.csv
(one row per step of each gait: step period, inter-leg angle, step length, max |eigenvalue|
of its map), .json (the bifurcation slope) and .png/.svg.
"""

import argparse
import csv
import io
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from hybridkit import (
    PoincareMap,
    follow,
    linearize_period,
    load_gait,
    solve_periodic,
    write_json_atomic,
)
from hybridkit.figures import save_figure

ROOT = Path(__file__).resolve().parent.parent
KICK = 0.02
"""Size of the kick along the flipping eigenvector (relative to ||x||) that leaves the unstable
period-one gait for the period-two gait."""
FOLLOW = 200
"""Steps the kicked start follows the map before Newton's method on the two-step map."""
FIELDS = ("slope_rad", "slope_deg", "period", "step", "step_period_s", "interleg_angle_rad",
          "step_length_m", "speed_m_s", "max_abs_eigenvalue", "min_real_eigenvalue", "residual")


def gait_at(system, slope_rad, x, u, period):
    """The period-p gait at a downhill slope by Newton's method from (x, u), and its map."""
    pmap = PoincareMap(system.with_slope(-np.rad2deg(slope_rad)))
    fp = solve_periodic(pmap, x, u, period)
    if not fp.success:
        return None
    return fp, pmap, linearize_period(pmap, fp.x, fp.u, period)


def rows_of(slope_rad, fp, lin):
    eig = lin.eigenvalues
    real = eig[np.abs(eig.imag) <= 1e-9].real
    rows = []
    for k, r in enumerate(lin.results):
        rows.append({"slope_rad": slope_rad, "slope_deg": -np.rad2deg(slope_rad),
                     "period": len(lin.results), "step": k + 1,
                     "step_period_s": r.durations["stance"],
                     "interleg_angle_rad": r.x[0] - r.x[1], "step_length_m": r.step_length,
                     "speed_m_s": r.speed, "max_abs_eigenvalue": float(np.abs(eig).max()),
                     "min_real_eigenvalue": float(real.min()) if real.size else float("nan"),
                     "residual": fp.residual})
    return rows


def continue_branch(system, slopes, x, u, period, progress):
    """{slope: (fp, pmap, lin)} of the period-p gait along ``slopes`` in order, each solved
    from its neighbour's x; stops at the first slope without a gait."""
    branch = {}
    for slope in slopes:
        found = gait_at(system, slope, x, u, period)
        if found is None:
            progress(f"period {period}: no gait at {slope:.4f} rad; continuation stops")
            break
        branch[slope] = found
        x = found[0].x
        progress(f"period {period} at {slope:.4f} rad: step"
                 + (f" {found[0].result.durations['stance']:.4f}" if period == 1 else
                    "s " + ", ".join(f"{r.durations['stance']:.4f}" for r in found[2].results))
                 + f" s, max |eig| {np.abs(found[2].eigenvalues).max():.3f}")
    return branch


def period_one_branch(gait, slopes, progress):
    """{slope: (fp, pmap, lin)} by continuation from the gait's slope both ways."""
    start = -gait.system.terrain.slope_rad
    branch = {}
    for direction in (slopes[slopes >= start], slopes[slopes < start][::-1]):
        branch |= continue_branch(gait.system, direction, gait.x, gait.u, 1, progress)
    return dict(sorted(branch.items()))


def flip_slope(gait, branch):
    """Slope where the least real eigenvalue of the period-one map crosses -1 (Brent's method
    between the grid points that bracket it), or None if it does not in the sweep."""
    def least(found):
        eig = found[2].eigenvalues
        return eig[np.abs(eig.imag) <= 1e-9].real.min()

    slopes = list(branch)
    for lo, hi in zip(slopes, slopes[1:]):
        if least(branch[lo]) > -1.0 >= least(branch[hi]):
            x = branch[lo][0].x
            return float(brentq(lambda s: least(gait_at(gait.system, s, x, gait.u, 1)) + 1.0,
                                lo, hi, xtol=1e-8))
    return None


def period_two_branch(gait, slopes, branch, flip, progress):
    """{slope: (fp, pmap, lin)} of the period-two gait above the flip, by continuation from
    the first slope where the period-one gait, kicked along its flipping direction, follows
    the map to a start."""
    above = slopes[slopes > flip]
    for i, slope in enumerate(above):
        fp1, pmap, lin = branch[slope]
        eig, vec = np.linalg.eig(lin.A)
        v = np.real(vec[:, np.argmin(eig.real)])
        start = follow(pmap, fp1.x + KICK * np.linalg.norm(fp1.x) * v, fp1.u, FOLLOW)
        if start is not None:
            return continue_branch(gait.system, above[i:], start, np.zeros(2 * gait.u.size), 2,
                                   progress)
    return {}


def plot(rows, flip, stem):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6.4, 6.0))
    one = [r for r in rows if r["period"] == 1]
    s1 = np.array([r["slope_rad"] for r in one])
    stable = np.array([r["max_abs_eigenvalue"] < 1.0 for r in one])
    t1 = np.array([r["step_period_s"] for r in one])
    e1 = np.array([r["max_abs_eigenvalue"] for r in one])
    top.plot(s1[stable], t1[stable], "k-", label="period one, stable")
    top.plot(s1[~stable], t1[~stable], "k--", label="period one, unstable")
    bottom.plot(s1, e1, "k.-", label="period one")
    two = [r for r in rows if r["period"] == 2]
    if two:
        for step, marker in ((1, "o"), (2, "s")):
            pts = [r for r in two if r["step"] == step]
            top.plot([r["slope_rad"] for r in pts], [r["step_period_s"] for r in pts],
                     f"C3{marker}-", ms=3, label=f"period two, step {step}")
        pts = [r for r in two if r["step"] == 1]
        bottom.plot([r["slope_rad"] for r in pts], [r["max_abs_eigenvalue"] for r in pts],
                    "C3o-", ms=3, label="period two (two-step map)")
    bottom.axhline(1.0, color="0.5", lw=0.8)
    for ax in (top, bottom):
        if flip is not None:
            ax.axvline(flip, color="0.5", ls=":", lw=0.8)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    top.set_ylabel("step period (s)")
    bottom.set_ylabel("max |eigenvalue|")
    bottom.set_xlabel("downhill slope (rad)")
    top.set_title("Passive compass gait: period doubling"
                  + (f" at {flip:.4f} rad" if flip is not None else ""))
    fig.tight_layout()
    save_figure(fig, stem)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(ROOT / "gaits" / "compass_gait.json"))
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "results"))
    parser.add_argument("--lo", type=float, default=0.02, help="least slope, rad (default 0.02)")
    parser.add_argument("--hi", type=float, default=0.09, help="largest slope, rad (default 0.09)")
    parser.add_argument("--step", type=float, default=0.0025, help="slope step, rad (default 0.0025)")
    args = parser.parse_args(argv)

    def progress(msg):
        print(msg, file=sys.stderr, flush=True)

    gait = load_gait(args.gait)
    slopes = np.round(np.arange(args.lo, args.hi + 1e-9, args.step), 10)
    branch = period_one_branch(gait, slopes, progress)
    flip = flip_slope(gait, branch)
    progress(f"period doubling at {flip} rad")
    doubled = period_two_branch(gait, slopes, branch, flip, progress) if flip is not None else {}
    rows = [row for found in (branch, doubled) for slope, (fp, _, lin) in found.items()
            for row in rows_of(slope, fp, lin)]
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=FIELDS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})
    tmp = out / ".compass_gait_sweep.csv.tmp"
    tmp.write_text(text.getvalue())
    tmp.replace(out / "compass_gait_sweep.csv")
    summary = {"flip_slope_rad": flip, "flip_slope_deg": None if flip is None else -np.rad2deg(flip),
               "period_one_slopes_rad": [float(s) for s in branch],
               "period_two_slopes_rad": [float(s) for s in doubled],
               "command": "python scripts/compass_gait_sweep.py " + " ".join(argv or sys.argv[1:])}
    write_json_atomic(out / "compass_gait_sweep.json", summary)
    plot(rows, flip, out / "compass_gait_sweep")
    print(f"period doubling at {flip:.5f} rad; {len(branch)} period-one and {len(doubled)} "
          f"period-two gaits; written to {out}/compass_gait_sweep.{{csv,json,png,svg}}"
          if flip is not None else f"no period doubling in the sweep; written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
