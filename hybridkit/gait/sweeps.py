"""Parameter sweeps of gaits: COT versus slope (paper Figure 5) by continuation.

Each slope is solved warm-started from the gait of the neighbouring slope already solved
(first upward, then downward from the starting slope), halving the slope step when a solve
fails, so every point is a confirmed, optimised fixed point of the active Poincare map. The
two branches are independent: given an executor (hybridkit.executor), they run as two tasks.
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SimulationError
from ..files import atomic_open
from ..map.poincare import PoincareMap
from ..model.graph import HybridSystem
from ..results import FixedPoint
from .metrics import GaitMetrics, gait_metrics
from .shooting import GaitConstraints
from .solve import solve_gait

__all__ = ["SweepPoint", "slope_sweep", "write_sweep_csv"]


@dataclass(frozen=True)
class SweepPoint:
    """One solved point of a sweep: the parameter, the gait and its metrics (None if failed)."""

    slope_deg: float
    fixed_point: FixedPoint | None
    metrics: GaitMetrics | None
    message: str


def slope_sweep(system: HybridSystem, x0: np.ndarray, u0: np.ndarray, slopes_deg,
                constraints: GaitConstraints, start_slope: float | None = None,
                progress=None, executor=None) -> list[SweepPoint]:
    """Minimum-COT gaits at each slope by continuation from (x0, u0) at ``start_slope``.

    Without ``executor`` the branches run here, one after the other; with one, each branch is
    a task (its progress then goes to the worker's stderr, ``progress`` counts branches)."""
    progress = progress or _stderr
    slopes = sorted(float(s) for s in slopes_deg)
    start = system.terrain.slope_deg if start_slope is None else start_slope
    up = [s for s in slopes if s >= start]
    down = [s for s in reversed(slopes) if s < start]
    tasks = [(system, constraints, x0, u0, start, branch) for branch in (up, down) if branch]
    if executor is None:
        done = [_branch(task, progress) for task in tasks]
    else:
        done = executor.map(_branch, tasks, progress=progress, label="slope sweep branches")
    points = {p.slope_deg: p for branch in done for p in branch}
    return [points[s] for s in slopes]


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _branch(task, progress=_stderr) -> list[SweepPoint]:
    """One continuation branch: task = (system, constraints, x0, u0, start slope, slopes)."""
    system, constraints, x0, u0, start, branch = task
    points = []
    guess, at = (x0, u0), start
    for slope in branch:
        fp, message = _continue(system, constraints, guess, at, slope, halvings=3)
        if fp is not None:
            sloped = system.with_slope(slope)
            metrics = gait_metrics(PoincareMap(sloped), fp.x, fp.u)
            points.append(SweepPoint(slope, fp, metrics, fp.message))
            guess, at = (fp.x, fp.u), slope
            progress(f"slope {slope:+.2f} deg: COT {metrics.cot:.4f} ({fp.message})")
        else:
            points.append(SweepPoint(slope, None, None, message))
            progress(f"slope {slope:+.2f} deg: failed ({message})")
    return points


def _continue(system, constraints, guess, at: float, slope: float, halvings: int):
    """Solve at ``slope`` from the gait ``guess`` solved at ``at``; on failure, solve the
    midpoint first (up to ``halvings`` times). Returns (fixed point or None, message)."""
    try:
        fp = solve_gait(system.with_slope(slope), constraints, initial=guess,
                        progress=lambda m: None)
    except SimulationError as exc:
        fp, message = None, str(exc)
    if fp is not None and fp.success:
        return fp, fp.message
    message = fp.message if fp is not None else message
    if halvings == 0:
        return None, message
    mid = 0.5 * (at + slope)
    half, _ = _continue(system, constraints, guess, at, mid, halvings - 1)
    if half is None:
        return None, message
    return _continue(system, constraints, (half.x, half.u), mid, slope, halvings - 1)


def write_sweep_csv(path: str | Path, points: list[SweepPoint]) -> None:
    """slope_deg, cot, speed, stance_time, flight_time, step_length, froude, residual,
    max_friction_ratio, max_abs_eigenvalue (empty cells where the solve failed)."""
    keys = ("cot", "speed", "stance_time", "flight_time", "step_length", "froude", "residual",
            "max_friction_ratio", "max_abs_eigenvalue")
    with atomic_open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(("slope_deg",) + keys)
        for p in points:
            writer.writerow([p.slope_deg] + [("" if p.metrics is None else f"{getattr(p.metrics, k):.6g}")
                                             for k in keys])
