"""The active Poincare map x(k+1) = P(x(k), u(k)) of a hybrid system (paper eq. 17, 23-24).

The section is the entry of the section mode (for running: just after touchdown, legs
relabelled, stance foot at the origin). One evaluation simulates one step and reports, beside
the next state, the step's metrics of DESIGN.md section 2: phase durations, step length,
speed, motor work W (eq. 14) and cost of transport (eq. 15).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..model.graph import HybridSystem
from ..results import Status
from ..simulation.simulate import Simulator, StepRecord, Tolerances

__all__ = ["PoincareResult", "PoincareMap"]


@dataclass(frozen=True)
class PoincareResult:
    """One evaluation of P(x, u).

    ``x_next`` is None when the step failed (``status`` says why). ``durations`` maps mode
    names to seconds; ``step_vector`` is the anchor's displacement over the step (paper X, Y,
    m); ``speed`` the horizontal centre-of-mass velocity at the section of ``x`` (m/s);
    ``work`` W of eq. 14 (J); ``cot`` eq. 15; ``min_margin`` the least height margin of each
    limited frame (m).
    """

    x: np.ndarray
    u: np.ndarray
    x_next: np.ndarray | None
    status: Status
    message: str
    durations: dict[str, float] = field(default_factory=dict)
    step_vector: np.ndarray = field(default_factory=lambda: np.zeros(2))
    speed: float = float("nan")
    leg_length: float = float("nan")
    work: float = float("nan")
    cot: float = float("nan")
    min_margin: dict[str, float] = field(default_factory=dict)
    transitions: tuple = ()

    @property
    def ok(self) -> bool:
        return self.status.ok

    @property
    def step_length(self) -> float:
        """Distance from this stance foot to the next, along the terrain (m)."""
        return float(np.linalg.norm(self.step_vector))

    def froude(self, gravity: float) -> float:
        """V^2 / (g L_leg), L_leg the hip-to-anchor distance at the section."""
        return self.speed ** 2 / (gravity * self.leg_length)


class PoincareMap:
    """P(x, u) of a :class:`HybridSystem`; call it, or ask for its finite-difference Jacobian."""

    def __init__(self, system: HybridSystem, tolerances: Tolerances = Tolerances(), *,
                 joint_stops: bool = True):
        self.system = system
        self.simulator = Simulator(system, tolerances, joint_stops=joint_stops)
        self.section_map = self.simulator.section_map
        self.model = system.robot.model
        self.anchor = system.section.anchor
        self.mass = system.robot.total_mass
        self.base_frame = self._base_frame()

    @property
    def n_state(self) -> int:
        return self.system.n_state

    @property
    def n_controls(self) -> int:
        return self.system.n_controls

    def speed(self, x: np.ndarray) -> float:
        """Horizontal velocity of the centre of mass at the section (m/s)."""
        return self.simulator.kinematics.com_speed(*self.section_map.to_full(x))

    def __call__(self, x: np.ndarray, u: np.ndarray) -> PoincareResult:
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        sim = self.simulator
        q0, v0 = self.section_map.to_full(x)
        record = StepRecord()
        end = sim.step(q0, v0, u, 0.0, record)
        status, message, q1, v1 = end.status, end.message, end.q, end.v
        speed = sim.kinematics.com_speed(q0, v0)
        leg_length = float(np.linalg.norm(sim.position(self.base_frame, q0)
                                           - sim.position(self.anchor, q0)))
        common = dict(durations=dict(record.durations), speed=speed, leg_length=leg_length,
                      work=record.work, min_margin=dict(record.min_margin),
                      transitions=tuple(record.transitions))
        if not status.ok:
            return PoincareResult(x, u, None, status, message, **common)
        step = sim.position(self.anchor, q1) - sim.position(self.anchor, q0)
        cot = record.work / (self.mass * self.system.gravity * np.linalg.norm(step))
        return PoincareResult(x, u, self.section_map.from_full(q1, v1), status, message,
                              step_vector=step, cot=float(cot), **common)

    def _base_frame(self) -> str:
        """The body frame carried by the last base (dependent) coordinate, e.g. the hip."""
        dependent = set(int(i) for i in self.section_map.dependent)
        joint = max(j for j in range(1, self.model.njoints) if self.model.joints[j].idx_q in dependent)
        return next(f.name for f in self.model.frames
                    if f.parentJoint == joint and f.type == pin.FrameType.BODY)

    def jacobian_fd(self, x: np.ndarray, u: np.ndarray, step: float = 1e-6,
                    step_u: float = 1e-4):
        """(A, B) = (dP/dx, dP/du) by central differences, relative steps ``step`` in x and
        ``step_u`` in u: a torque moves the state only ~1e-3 rad per N m, so its differences
        need the larger step to stand above the integrator's tolerance (with 1e-6 they carry
        relative errors of ~1e-6 at the piecewise-constant gaits; with 1e-4, ~1e-8)."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        z = np.concatenate((x, u))
        n = len(x)
        cols = []
        for i in range(len(z)):
            h = (step if i < n else step_u) * max(1.0, abs(z[i]))
            plus, minus = z.copy(), z.copy()
            plus[i] += h
            minus[i] -= h
            rp, rm = self(plus[:n], plus[n:]), self(minus[:n], minus[n:])
            if not (rp.ok and rm.ok):
                bad = rp if not rp.ok else rm
                raise RuntimeError(f"finite difference in entry {i} failed: {bad.message}")
            cols.append((rp.x_next - rm.x_next) / (2 * h))
        jac = np.column_stack(cols)
        return jac[:, :n], jac[:, n:]
