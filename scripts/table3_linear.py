"""Table 3 on the linearised Poincare map of a gait: what the paper's designs promise there.

Usage: python scripts/table3_linear.py GAIT.json [-o table3_linear.csv] [--radii 0.2,0.3]

The same cells as ``hybridkit table3`` (pole placement with poles evenly in [0, r]; linear
and nonlinear generalised OGY on the median-gain manifold of nine; starts x* (1 + 5 %) and
x* (1 + 10 %); settled when ||x - x*|| <= 0.01 to the end of 50 steps), but every step is
dx(k+1) = A dx(k) + B du(k) (:func:`hybridkit.control.linear_run.run_linear_model`). Pole
placement's free eigenvectors are decided as ``eigenvectors: auto`` decides them, but on
this linear model: both rules are designed and the one whose runs from x* (1 +- 5 %) settle
soonest is kept (``rule`` column). On the linear model the nonlinear OGY law's correction
rho is zero, so its column equals the linear law's. The CSV has Table 3's columns
(``scripts/table3_score.py`` scores it) plus the rule; beside it, the full model's table
(``hybridkit table3``) shows how far the map's nonlinearity carries each cell.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time

import numpy as np

from hybridkit import load_gait
from hybridkit.control.linear_run import run_linear_model
from hybridkit.control.table3 import (CANDIDATES, COLUMNS, D, PAPER_TABLE3, PERTURBATIONS, RADII,
                                      cell_matches)
from hybridkit.controllers import DesignError, LinearOGY, PolePlacement
from hybridkit.controllers.pole_placement import SCREEN_PERTURBATIONS, screen_score
from hybridkit.files import atomic_open
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap

STEPS = 50
RULES = ("least_effort", "robust")


def _settled(controller, perturb):
    run = run_linear_model(controller, perturb, STEPS)
    return run.settled_at if run.settled else D


def _state_feedback(gait, A, B, r):
    """(cells per perturbation, rule): pole placement in [0, r], the eigenvector rule whose
    linear runs from +-5 % settle soonest (least failed, then the slower of the two)."""
    if r == 0.0:
        c = PolePlacement(radius=0.0).attach(gait.x, gait.u, A, B)
        return [_settled(c, p) for p in PERTURBATIONS], "deadbeat"
    best = None
    for rule in RULES:
        try:
            c = PolePlacement(radius=r, eigenvectors=rule).attach(gait.x, gait.u, A, B)
        except DesignError:
            continue
        score = screen_score({p: _settled(c, p) for p in SCREEN_PERTURBATIONS})
        if best is None or score < best[0]:
            best = (score, c, rule)
    if best is None:
        return [D] * len(PERTURBATIONS), "design failed"
    return [_settled(best[1], p) for p in PERTURBATIONS], best[2]


def _ogy(gait, A, B, r):
    try:
        c = LinearOGY(radius=r, candidates=CANDIDATES, select="median_gain").attach(
            gait.x, gait.u, A, B)
    except DesignError:
        return [D] * len(PERTURBATIONS)
    return [_settled(c, p) for p in PERTURBATIONS]


def linear_table3(gait_path, radii=RADII, progress=print):
    """{r: (six cells in Table 3's column order, pole placement's rule)}."""
    gait = load_gait(gait_path)
    lin = linearize(PoincareMap(gait.system), gait.x, gait.u)
    rows = {}
    for r in radii:
        started = time.perf_counter()
        sf, rule = _state_feedback(gait, lin.A, lin.B, r)
        ogy = _ogy(gait, lin.A, lin.B, r)
        five, ten = (PERTURBATIONS.index(0.05), PERTURBATIONS.index(0.10))
        rows[r] = ([sf[five], ogy[five], ogy[five], sf[ten], ogy[ten], ogy[ten]], rule)
        progress(f"r = {r:g}: {rows[r][0]} (pole placement: {rule}; paper "
                 f"{list(PAPER_TABLE3[r])}), {time.perf_counter() - started:.1f} s")
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait")
    parser.add_argument("-o", "--output", help="CSV to write (atomically)")
    parser.add_argument("--radii", help="comma-separated radii (default: Table 3's ten)")
    args = parser.parse_args(argv)
    radii = RADII
    if args.radii:
        try:
            radii = tuple(round(float(v), 1) for v in args.radii.split(","))
        except ValueError:
            parser.error(f"--radii: expected comma-separated numbers, got {args.radii!r}")
        unknown = [r for r in radii if r not in PAPER_TABLE3]
        if unknown:
            parser.error(f"--radii: expected Table 3's radii (0, 0.1, ..., 0.9), got {unknown}")
    rows = linear_table3(args.gait, radii, progress=lambda m: print(m, file=sys.stderr))
    if args.output:
        with atomic_open(args.output, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(("r",) + COLUMNS + ("state_feedback_eigenvectors",))
            for r, (cells, rule) in rows.items():
                w.writerow([r] + cells + [rule])
    matched = sum(cell_matches(c, p) for r, (cells, _) in rows.items()
                  for c, p in zip(cells, PAPER_TABLE3[r]))
    print(f"{args.gait}: linear model, {matched} of {6 * len(rows)} cells within +-2 steps of "
          f"the paper's or Divergent in both")
    return 0


if __name__ == "__main__":
    sys.exit(main())
