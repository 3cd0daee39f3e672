"""Result records of simulations: frozen dataclasses with a human-readable status."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .map.poincare import PoincareResult

__all__ = ["Status", "RunStatus", "StepOutcome", "Segment", "LawReplay", "TransitionRecord",
           "HybridTrajectory", "FixedPoint", "RobustRound"]


class Status(str, Enum):
    """Outcome of a step; the value is the code written to run files."""

    OK = "ok"
    HEIGHT_LIMIT = "height_limit"            # a frame went below its least height (fall, scuff)
    NO_CONTACT_FORCE = "no_contact_force"    # normal force not positive at the start of a contact mode
    NEGATIVE_IMPULSE = "negative_impulse"    # the ground would pull on the touching foot
    CLEARANCE = "clearance"                  # a frame not above the terrain when a guard fired
    TIMEOUT = "timeout"                      # a mode lasted longer than its max_duration
    INTEGRATION = "integration_failed"       # the integrator could not proceed (non-finite state)
    LOCK_RELEASED = "lock_released"          # a joint stop would have to pull to hold a locked joint
    OFF_SECTION = "off_section"              # a joint the section fixes is not at its value at the step's end
    JOINT_RANGE = "joint_range"              # a joint reached a URDF position limit that nothing holds

    @property
    def ok(self) -> bool:
        return self is Status.OK


class RunStatus(str, Enum):
    """Outcome of a closed-loop run (DESIGN.md section 6); the value is written to run files."""

    SETTLED = "settled"                      # error <= 0.01 from settled_at to the end (eq. 36)
    NOT_SETTLED = "not_settled"              # all steps done without settling
    DIVERGED = "diverged"                    # error above 10 times its start value
    FELL = "fell"                            # a step failed (its entry's status says how)

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class StepOutcome:
    """Where one step of :meth:`~hybridkit.simulation.simulate.Simulator.step` ended: the full state
    (q, v) at time t at the next section, or where it failed (``status``, ``message``)."""

    status: Status
    message: str
    q: np.ndarray
    v: np.ndarray
    t: float

    @property
    def ok(self) -> bool:
        return self.status.ok


@dataclass(frozen=True)
class Segment:
    """Samples of one mode visit at the integrator's accepted steps (and events).

    ``t`` (n,), ``q`` (n, nq), ``v`` (n, nv), ``motor_torque`` (n, n_motors) in N m (the
    applied torques: under a control law, the law's), ``spring_torque`` (n, nv) generalised
    spring forces, ``contact_force`` (n, 2) ground reaction in paper (X, Y) components (N),
    or None in a mode without contact. In a mode with a control law, ``law`` holds what its
    flow between the samples needs (:class:`LawReplay`); None otherwise.
    """

    mode: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    motor_torque: np.ndarray
    spring_torque: np.ndarray
    contact_force: np.ndarray | None
    law: "LawReplay | None" = None


@dataclass(frozen=True)
class LawReplay:
    """A mode visit's control law as the step applied it: ``step_torque`` (n, n_motors) the
    active interval's step-to-step torques at each sample (N m, before the law's), the
    step's ``offsets`` of the law's parameters declared as controls, and ``start`` the
    mode's entry time (s), from which the law's time runs."""

    step_torque: np.ndarray
    offsets: np.ndarray
    start: float


@dataclass(frozen=True)
class TransitionRecord:
    """One mode switch: time, the state just before and just after the resets, the impulse.

    ``impulse`` is the ground's impulse on the touching frame (paper X, Y, N s), None when the
    transition has no impact. ``at_switch`` is True when a torque switch, not a guard
    crossing, caused it (take-off when the new torque leaves no positive normal force).
    """

    time: float
    source: str
    target: str
    q_before: np.ndarray
    v_before: np.ndarray
    q_after: np.ndarray
    v_after: np.ndarray
    impulse: np.ndarray | None = None
    at_switch: bool = False


@dataclass(frozen=True)
class HybridTrajectory:
    """A simulated run: segments, transitions, the section states reached, the status.

    ``sections[k]`` is the section state x(k) (``sections[0]`` the start); a failed step ends
    the run with ``status`` and ``message`` saying why.
    """

    segments: tuple[Segment, ...]
    transitions: tuple[TransitionRecord, ...]
    sections: tuple[np.ndarray, ...]
    status: Status
    message: str = ""
    step_records: tuple = field(default=())

    @property
    def ok(self) -> bool:
        return self.status.ok

    @property
    def t(self) -> np.ndarray:
        return np.concatenate([s.t for s in self.segments]) if self.segments else np.zeros(0)

    @property
    def q(self) -> np.ndarray:
        return np.concatenate([s.q for s in self.segments])

    @property
    def v(self) -> np.ndarray:
        return np.concatenate([s.v for s in self.segments])

    @property
    def mode(self) -> np.ndarray:
        """Mode name of each sample."""
        return np.concatenate([np.full(len(s.t), s.mode, dtype=object) for s in self.segments])


@dataclass(frozen=True)
class RobustRound:
    """One robust round of a gait solve (:func:`hybridkit.gait.solve.solve_gait`): whether its
    NLP, closed-loop branches included, ``solved`` to a confirmed gait, whether the
    robustness controller then ``accepted`` it (None: not checked), what it said, its COT."""

    round: int
    solved: bool
    accepted: bool | None
    message: str
    cot: float | None

    def to_json(self) -> dict:
        return {"round": self.round, "solved": self.solved, "accepted": self.accepted,
                "message": self.message, "cot": self.cot}


@dataclass(frozen=True)
class FixedPoint:
    """A solved gait. ``result`` is the event-driven re-simulation of (x, u).

    With robust rounds, ``rounds`` records each of them (:class:`RobustRound`). A robust solve
    that did not reach a gait the controller accepts keeps, as ``kept``, the last periodic gait
    it found within the nominal constraints (``kept_round``: the round that made it, 0 the
    nominal solve before the rounds), so that no gait a long solve found is lost."""

    x: np.ndarray
    u: np.ndarray
    residual: float
    result: PoincareResult
    success: bool
    message: str
    iterations: int = 0
    seconds: float = 0.0
    starts: int = 0
    history: tuple = field(default=())
    rounds: tuple = field(default=())
    kept: "FixedPoint | None" = None
    kept_round: int | None = None

    @property
    def cot(self) -> float:
        return self.result.cot
