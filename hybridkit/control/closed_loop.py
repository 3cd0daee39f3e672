"""Closed-loop runs on the full nonlinear hybrid model (paper section 4, DESIGN.md 6).

Start at x(0) = x* (1 + p) element by element; at each section the controller maps x(k) to
the controls of step k; the step is simulated event by event. ``settled_at`` is the first k
with ||x(k) - x*|| <= 0.01 (eq. 36) after which the error stays there.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationError
from ..gait.file import Gait
from ..map.linearize import linearize
from ..map.poincare import PoincareMap
from ..map.section_surface import SectionStart, on_section_surface
from ..results import RunStatus, Status
from ..simulation.simulate import StepRecord

__all__ = ["SETTLE_TOLERANCE", "RunResult", "run_closed_loop", "design_controller"]

SETTLE_TOLERANCE = 0.01
"""Settling criterion ||x(k) - x*|| <= 0.01 (paper eq. 36)."""
DIVERGENCE_FACTOR = 10.0
"""A run has diverged when the error exceeds this multiple of its start value."""


@dataclass(frozen=True)
class RunResult:
    """A closed-loop run: ``steps[k]`` = {k, x, u, error, status, controller_seconds and
    what the controller reports} (DESIGN.md section 6),
    ``records[k]`` the (StepRecord, segments or None) of step k, the outcome ``status``."""

    steps: tuple
    settled_at: int | None
    status: RunStatus
    records: tuple = ()
    start: SectionStart | None = None

    @property
    def settled(self) -> bool:
        return self.status is RunStatus.SETTLED

    def to_json(self, gait_path: str, controller: dict, perturb: float,
                offset: dict | None = None) -> dict:
        """The run file (DESIGN.md section 6); ``offset`` (section coordinate: value, the
        absolute part of x(0)) is written when given."""
        data = {"format": "hybridkit.run/1", "gait": gait_path, "controller": controller,
                "perturb": perturb}
        if offset:
            data["offset"] = offset
        if self.start is not None and self.start.frames:   # x(0) put back on the section
            data["start_on_section"] = {"frames_on_ground": list(self.start.frames),
                                        "correction_rad": self.start.correction}
        return data | {"steps": list(self.steps), "settled_at": self.settled_at,
                       "status": self.status.value}


def design_controller(controller, gait: Gait, pmap: PoincareMap | None = None):
    """Attach ``controller`` to the exact linearisation at the gait's fixed point and to the
    Poincare map ``pmap`` (built from the gait when not given)."""
    pmap = pmap or PoincareMap(gait.system)
    lin = linearize(pmap, gait.x, gait.u)
    return controller.attach(gait.x, gait.u, lin.A, lin.B, pmap=pmap)


def _control(controller, k: int, x: np.ndarray, entry: dict) -> np.ndarray:
    """u(k) = controller(k, x); ``entry`` gets ``u``, ``controller_seconds`` (wall time of
    the call) and the keys of the controller's :meth:`step_report`."""
    started = time.perf_counter()
    u = controller(k, x)
    entry["controller_seconds"] = time.perf_counter() - started
    entry["u"] = [float(a) for a in u]
    entry.update(controller.step_report())
    return u


EFFORT_TOLERANCE = 1e-6
"""Relative excess over a motor's effort that counts as beyond it (a gait solved on the
limit sits there to IPOPT's bound tolerance)."""


def beyond_effort(system, u: np.ndarray) -> dict | None:
    """The control of u furthest beyond its motor's URDF effort limit (by more than
    ``EFFORT_TOLERANCE``), or None when all are within: {"motor", "control" (index in u),
    "torque", "effort"}. The simulator applies a
    controller's torques as they are (no saturation); a run reports what it asked beyond the
    motors."""
    efforts = system.control_efforts()
    if not len(u):
        return None
    ratio = np.abs(u) / efforts
    i = int(np.argmax(ratio))
    if not ratio[i] > 1.0 + EFFORT_TOLERANCE:
        return None
    return {"motor": system.motors[i % len(system.motors)], "control": i,
            "torque": float(u[i]), "effort": float(efforts[i])}


def settled_for_good(controller) -> float | None:
    """An error below which a run of ``controller`` stays within SETTLE_TOLERANCE to its end:
    its linear closed loop M = A - B K amplifies an error at most kappa = max_k ||M^k||_2
    times, so from SETTLE_TOLERANCE / (10 kappa) on it cannot leave the tolerance, and there
    (at most LINEAR_RADIUS from x*) the map's second-order terms are ~1e-6 of the first.
    kappa is exact: once ||M^k|| <= 1 / max_{j<k} ||M^j||, every later power is bounded by
    that maximum (||M^(qk+j)|| <= ||M^k||^q ||M^j||). None for a law without a linear closed
    loop, or one whose powers do not reach that within TRANSIENT_STEPS."""
    closed = controller.closed_loop_matrix()
    if closed is None:
        return None
    kappa, power = 1.0, np.eye(len(closed))
    for _ in range(TRANSIENT_STEPS):
        power = closed @ power
        size = float(np.linalg.norm(power, 2))
        if not np.isfinite(size):
            return None
        if size * kappa <= 1.0:
            return min(SETTLE_TOLERANCE / (10.0 * kappa), LINEAR_RADIUS)
        kappa = max(kappa, size)
    return None


TRANSIENT_STEPS = 500
"""Powers of the closed loop within which ``settled_for_good`` must bound its amplification."""
LINEAR_RADIUS = 1e-6
"""Distance from x* (section units) within which ``settled_for_good`` trusts the linear map."""


def run_closed_loop(gait: Gait, controller, perturb, steps: int, *,
                    offset: np.ndarray | None = None, pmap: PoincareMap | None = None,
                    record: bool = False, stop_within: float | None = None) -> RunResult:
    """Run ``steps`` steps from x(0) = x* (1 + perturb) + offset under ``controller``
    (already designed); ``perturb`` relative (a number or one per coordinate), ``offset``
    absolute (section units, :func:`~hybridkit.model.section.section_offset`). x(0) is kept
    on the section's surface (:func:`~hybridkit.map.section_surface.on_section_surface`: a
    walker's swing foot, on the ground at x*, is put back on it; ``start`` says so). A step whose
    controls exceed a motor's URDF effort carries ``beyond_effort`` (:func:`beyond_effort`):
    they are applied unsaturated. With ``stop_within`` (e.g. :func:`settled_for_good`) the run
    ends at the first step whose error is at most that, and its steps end there (Table 3
    needs only when a run settled)."""
    pmap = pmap or PoincareMap(gait.system)
    sim = pmap.simulator
    x_star = gait.x
    x = x_star * (1.0 + perturb) + (0.0 if offset is None else np.asarray(offset, dtype=float))
    start = on_section_surface(pmap, x_star, x)
    x = start.x
    controller.reset()
    entries, records = [], []
    status = None
    e0 = float(np.linalg.norm(x - x_star))
    q, v = pmap.section_map.to_full(x)
    t = 0.0
    for k in range(steps + 1):
        entry, diverged = step_entry(k, x, x_star, e0)
        entries.append(entry)
        if diverged:
            status = RunStatus.DIVERGED
            break
        if k == steps or (stop_within is not None and entry["error"] <= stop_within):
            break
        u = _control(controller, k, x, entry)
        over = beyond_effort(gait.system, u)
        if over is not None:
            entry["beyond_effort"] = over
        rec = StepRecord()
        segments = [] if record else None
        try:
            end = sim.step(q, v, u, t, rec, segments)
            step_status, message, q, v, t = end.status, end.message, end.q, end.v, end.t
        except (SimulationError, ValueError, np.linalg.LinAlgError) as exc:
            step_status, message = Status.INTEGRATION, str(exc)
        records.append((rec, segments))
        if not step_status.ok:
            entry["status"] = step_status.value
            entry["message"] = message
            status = RunStatus.FELL
            break
        x = pmap.section_map.from_full(q, v)
    return replace(finished_run(entries, status, records), start=start)


def finished_run(entries: list[dict], status: RunStatus | None, records=()) -> RunResult:
    """The RunResult of a run's ``entries``: ``status`` if the run ended on one (diverged,
    fell), else settled at :func:`settled_step` of its errors or not settled."""
    settled_at = None
    if status is None:
        settled_at = settled_step([s["error"] for s in entries])
        status = RunStatus.SETTLED if settled_at is not None else RunStatus.NOT_SETTLED
    return RunResult(tuple(entries), settled_at, status, tuple(records))


def step_entry(k: int, x: np.ndarray, x_star: np.ndarray, e0: float) -> tuple[dict, bool]:
    """(the run file entry of step k at x, whether the run has diverged there: x not finite,
    or its error above DIVERGENCE_FACTOR times the start's e0)."""
    error = float(np.linalg.norm(x - x_star))
    entry = {"k": k, "x": [float(a) for a in x], "u": None, "error": error, "status": "ok"}
    return entry, not np.all(np.isfinite(x)) or error > DIVERGENCE_FACTOR * max(
        e0, SETTLE_TOLERANCE)


def settled_step(errors: list[float]) -> int | None:
    """First k with error <= tolerance after which it stays there, or None."""
    settled = None
    for k, e in enumerate(errors):
        if e <= SETTLE_TOLERANCE:
            settled = k if settled is None else settled
        else:
            settled = None
    return settled
