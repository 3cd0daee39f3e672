"""Closed-loop runs on the linearised Poincare map, dx(k+1) = A dx(k) + B du(k) (paper eq. 24).

The same start, settling and divergence rules as :func:`~hybridkit.control.closed_loop.
run_closed_loop`, but each step is the controller's own linear model instead of the hybrid
simulation: what the paper's designs promise, against which a full-model run shows how far
the map's nonlinearity carries the gait (docs/results/table3_search.md).
"""

from __future__ import annotations

import numpy as np

from ..results import RunStatus
from .closed_loop import RunResult, finished_run, step_entry

__all__ = ["run_linear_model"]


def run_linear_model(controller, perturb, steps: int) -> RunResult:
    """Run ``steps`` steps of x(k+1) = x* + A (x(k) - x*) + B (u(k) - u*) from x* (1 +
    perturb) under ``controller`` (designed: its ``x_star``, ``u_star``, ``A``, ``B``); a
    :class:`RunResult` without step records (nothing is simulated, nothing can fall)."""
    x_star, u_star = controller.x_star, controller.u_star
    A, B = controller.A, controller.B
    x = x_star * (1.0 + np.asarray(perturb, dtype=float))
    controller.reset()
    e0 = float(np.linalg.norm(x - x_star))
    entries, status = [], None
    for k in range(steps + 1):
        entry, diverged = step_entry(k, x, x_star, e0)
        entries.append(entry)
        if diverged:
            status = RunStatus.DIVERGED
            break
        if k == steps:
            break
        u = np.asarray(controller(k, x), dtype=float)
        entry["u"] = [float(a) for a in u]
        x = x_star + A @ (x - x_star) + B @ (u - u_star)
    return finished_run(entries, status)
