"""Closed-loop runs on the full nonlinear hybrid model (paper section 4, DESIGN.md 6).

Start at x(0) = x* (1 + p) element by element; at each section the controller maps x(k) to
the controls of step k; the step is simulated event by event. ``settled_at`` is the first k
with ||x(k) - x*|| <= 0.01 (eq. 36) after which the error stays there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import SimulationError
from .gait_file import Gait
from .linearize import linearize
from .poincare import PoincareMap
from .simulate import StepRecord

__all__ = ["SETTLE_TOLERANCE", "RunResult", "run_closed_loop", "design_controller"]

SETTLE_TOLERANCE = 0.01
"""Settling criterion ||x(k) - x*|| <= 0.01 (paper eq. 36)."""
DIVERGENCE_FACTOR = 10.0
"""A run has diverged when the error exceeds this multiple of its start value."""


@dataclass
class RunResult:
    """A closed-loop run: ``steps[k]`` = {k, x, u, error, status} (DESIGN.md section 6)."""

    steps: list = field(default_factory=list)
    settled_at: int | None = None
    status: str = "not_settled"
    records: list = field(default_factory=list)

    def to_json(self, gait_path: str, controller: dict, perturb: float) -> dict:
        return {"format": "hybridkit.run/1", "gait": gait_path, "controller": controller,
                "perturb": perturb, "steps": self.steps, "settled_at": self.settled_at,
                "status": self.status}


def design_controller(controller, gait: Gait, pmap: PoincareMap | None = None):
    """Attach ``controller`` to the exact linearisation at the gait's fixed point."""
    pmap = pmap or PoincareMap(gait.system)
    lin = linearize(pmap, gait.x, gait.u)
    return controller.attach(gait.x, gait.u, lin.A, lin.B)


def run_closed_loop(gait: Gait, controller, perturb: float, steps: int, *,
                    pmap: PoincareMap | None = None, record: bool = False) -> RunResult:
    """Run ``steps`` steps from x* (1 + perturb) under ``controller`` (already designed)."""
    pmap = pmap or PoincareMap(gait.system)
    sim = pmap.simulator
    x_star = gait.x
    x = x_star * (1.0 + perturb)
    controller.reset()
    out = RunResult()
    e0 = float(np.linalg.norm(x - x_star))
    q, v = pmap.section_map.to_full(x)
    t = 0.0
    for k in range(steps + 1):
        error = float(np.linalg.norm(x - x_star))
        entry = {"k": k, "x": [float(a) for a in x], "u": None, "error": error, "status": "ok"}
        out.steps.append(entry)
        if not np.all(np.isfinite(x)) or error > DIVERGENCE_FACTOR * max(e0, SETTLE_TOLERANCE):
            out.status = "diverged"
            break
        if k == steps:
            break
        u = controller(k, x)
        entry["u"] = [float(a) for a in u]
        rec = StepRecord()
        segments = [] if record else None
        try:
            status, message, q, v, t = sim.step(q, v, u, t, rec, segments)
        except (SimulationError, ValueError, np.linalg.LinAlgError) as exc:
            status, message = None, str(exc)
        out.records.append((rec, segments))
        if status is None or not status.ok:
            entry["status"] = status.value if status is not None else "integration_failed"
            entry["message"] = message
            out.status = "fell"
            break
        x = pmap.section_map.from_full(q, v)
    errors = [s["error"] for s in out.steps]
    if out.status not in ("fell", "diverged"):
        out.settled_at = _settled(errors)
        out.status = "settled" if out.settled_at is not None else "not_settled"
    return out


def _settled(errors: list[float]) -> int | None:
    """First k with error <= tolerance after which it stays there, or None."""
    settled = None
    for k, e in enumerate(errors):
        if e <= SETTLE_TOLERANCE:
            settled = k if settled is None else settled
        else:
            settled = None
    return settled
