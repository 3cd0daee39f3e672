"""The hybrid system: modes, their guards and resets, the Poincare section and the controls.

A :class:`HybridSystem` is immutable data built from a robot (URDF) and a mode graph (YAML, see
:mod:`hybridkit.model.spec`). It knows nothing about a particular robot: names come from the files.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..events.base import Guard, Reset
from ..laws.base import ControlLaw
from .robot import Robot
from .terrain import Terrain

__all__ = ["Transition", "Mode", "ControlPhase", "Section", "GaitDefaults", "HybridSystem"]

@dataclass(frozen=True)
class Transition:
    """Edge of the mode graph: guard, resets in order, target mode (:mod:`hybridkit.events`).

    ``require_height`` maps frames to the least height above the terrain they must have when
    the guard fires (e.g. the swing foot at take-off), else the step fails.
    """

    guard: Guard
    resets: tuple[Reset, ...]
    target: str
    require_height: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Mode:
    """A continuous phase: contact set, spring stiffness schedule, failure limits, exits.

    ``contact`` is the frame pinned where it is at mode entry (or None for flight);
    ``stiffness`` has one entry per robot spring (N m/rad); ``min_height`` maps frames to the
    least height (m) above terrain they may reach; ``max_duration`` in s. ``locked`` holds
    joints rigid at a value: (joint, value, side), side +1 for a stop at the joint's upper
    limit (it can only push the joint down), -1 at its lower limit, 0 for a weld. ``law``
    is the mode's control law (:class:`~hybridkit.laws.base.ControlLaw`), None for the
    step-to-step torques alone.
    """

    name: str
    contact: str | None
    stiffness: np.ndarray
    max_duration: float
    min_height: tuple[tuple[str, float], ...]
    transitions: tuple[Transition, ...]
    locked: tuple[tuple[str, float, int], ...] = ()
    law: "ControlLaw | None" = None


@dataclass(frozen=True)
class ControlPhase:
    """Piecewise-constant torques in one mode visit: ``intervals`` of ``dt`` seconds each.

    Intervals count from the mode's start; when the mode outlasts them the last one holds.
    ``dt`` is None when ``intervals == 1`` (constant torque over the phase).
    """

    mode: str
    intervals: int
    dt: float | None


@dataclass(frozen=True)
class Section:
    """Poincare section: entry of ``mode`` (after the resets that lead into it).

    Section coordinates are x = [q_c, v_c] for the joints ``coordinates``; the joints of
    ``fixed`` are at rest at their values there (a joint every step returns locked, e.g. a
    walker's straight knees); the remaining coordinates follow from pinning the frame
    ``anchor`` at the origin at rest.
    """

    mode: str
    coordinates: tuple[str, ...]
    anchor: str
    fixed: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class GaitDefaults:
    """Graph-level defaults of the gait solve: the speed constraint at the section (m/s,
    None for none), the clearance margin (m), the friction coefficient bound (None: free),
    the landing foot's least normal impulse (N s; a robot's scale: 1 N s suits the 80 kg
    biped, not a 1.6 kg walker). The declared gait problem (None or empty: not declared):
    ``joint_bounds`` ((mode, joint, lo, hi) in rad or m), ``stop_margin`` (rad or m), the
    step length (m) and duration (s) bounds, the ``objective`` (cot, torque, weighted), its
    ``objective_weights`` (COT_W, TORQUE_W) and ``regularise`` W (see
    :class:`~hybridkit.gait.shooting.GaitConstraints`)."""

    speed: float | None = None
    clearance: float = 0.02
    friction: float | None = None
    touchdown_impulse: float = 1.0
    joint_bounds: tuple[tuple[str, str, float, float], ...] = ()
    stop_margin: float | None = None
    min_step_length: float | None = None
    max_step_length: float | None = None
    min_step_duration: float | None = None
    max_step_duration: float | None = None
    objective: str = "cot"
    objective_weights: tuple[float, float] | None = None
    regularise: float | None = None


@dataclass(frozen=True)
class HybridSystem:
    """Robot + mode graph + terrain + control parametrisation (paper eq. 17 and 22)."""

    path: Path
    robot: Robot
    terrain: Terrain
    modes: dict[str, Mode]
    section: Section
    motors: tuple[str, ...]
    phases: tuple[ControlPhase, ...]
    gravity: float = 9.81
    name: str = ""
    gait: "GaitDefaults" = field(default_factory=lambda: GaitDefaults())

    @property
    def n_controls(self) -> int:
        """Number of controls of one step, len(u): the torques of eq. 22, then the law
        parameters declared as controls (:attr:`law_parameters`)."""
        return self.n_torque_controls + len(self.law_parameters)

    @property
    def n_torque_controls(self) -> int:
        """The torque controls of one step (eq. 22), the first entries of u."""
        return len(self.motors) * sum(p.intervals for p in self.phases)

    @property
    def law_parameters(self) -> tuple[tuple[str, str], ...]:
        """(mode, parameter) of each law parameter a mode's law declares as a step-to-step
        control (its ``controls:``, an event-based update: issue 30), in the order of u after
        the torques."""
        return tuple((name, parameter) for name, mode in self.modes.items()
                     if mode.law is not None for parameter in mode.law.parameters)

    def law_slice(self, mode: str) -> slice:
        """The slice of u holding ``mode``'s law parameters (empty without): a mode's are
        consecutive in :attr:`law_parameters`."""
        owners = [name for name, _ in self.law_parameters]
        start = self.n_torque_controls + (owners.index(mode) if mode in owners else len(owners))
        return slice(start, start + owners.count(mode))

    @property
    def n_state(self) -> int:
        """Dimension of the section state x."""
        return 2 * len(self.section.coordinates)

    def phase(self, mode: str) -> tuple[ControlPhase | None, slice]:
        """Control phase of ``mode`` and the slice of u holding its torques."""
        start = 0
        for phase in self.phases:
            width = phase.intervals * len(self.motors)
            if phase.mode == mode:
                return phase, slice(start, start + width)
            start += width
        return None, slice(0, 0)

    def phase_torques(self, mode: str, u: np.ndarray) -> tuple[np.ndarray, float | None]:
        """(torques, dt) of ``mode`` in one step's controls u: one row of motor torques per
        interval, and the interval duration (None: one interval for the whole phase); a mode
        without a control phase gets one row of zeros."""
        phase, sl = self.phase(mode)
        if phase is None:
            return np.zeros((1, len(self.motors))), None
        return u[sl].reshape(phase.intervals, len(self.motors)), phase.dt

    def transition(self, source: str, target: str) -> Transition:
        """The edge of mode ``source`` that leads to ``target`` (as a recorded switch names it)."""
        return next(t for t in self.modes[source].transitions if t.target == target)

    def step_cycle(self) -> tuple[str, ...]:
        """Modes visited in one step, from the section mode back to it (first transitions)."""
        cycle = [self.section.mode]
        while True:
            nxt = self.modes[cycle[-1]].transitions[0].target
            if nxt == self.section.mode or nxt in cycle:
                return tuple(cycle)
            cycle.append(nxt)

    def with_slope(self, slope_deg: float) -> "HybridSystem":
        """The same system on terrain of another slope (signed degrees)."""
        return replace(self, terrain=Terrain(float(slope_deg)))

    def with_phases(self, phases: tuple[ControlPhase, ...]) -> "HybridSystem":
        """The same system with another control parametrisation."""
        return replace(self, phases=tuple(phases))

    def control_efforts(self, max_torque: float | None = None, *,
                        motor_max_torques: tuple[tuple[str, str, float], ...] = ()) -> np.ndarray:
        """Each control's motor effort limit from the URDF, in the order of u (N m or N;
        inf for a motor without one, and for a law parameter), at most ``max_torque`` when given; an entry
        (phase mode, motor, N m) of ``motor_max_torques`` bounds that motor in that phase's
        intervals instead of ``max_torque``. ValueError for an unknown phase or motor, a
        bound that is not positive or above the URDF effort, or a pair given twice."""
        apart = {}
        phase_modes = [phase.mode for phase in self.phases]
        for mode, motor, limit in motor_max_torques:
            if mode not in phase_modes:
                raise ValueError(f"unknown control phase {mode!r}; expected one of "
                                 f"{', '.join(phase_modes)}")
            if motor not in self.motors:
                raise ValueError(f"{mode}:{motor}: unknown motor {motor!r}; expected one of "
                                 f"{', '.join(self.motors)}")
            effort = self.robot.motor(motor).effort or np.inf
            if not 0.0 < limit <= effort:
                raise ValueError(f"{mode}:{motor}: expected a positive torque of at most the "
                                 f"URDF effort {effort:g}, got {limit!r}")
            if (mode, motor) in apart:
                raise ValueError(f"{mode}:{motor} given twice")
            apart[(mode, motor)] = float(limit)
        bound = np.inf if max_torque is None else float(max_torque)
        torques = [min(self.robot.motor(name).effort or np.inf, apart.get((phase.mode, name), bound))
                   for phase in self.phases for _ in range(phase.intervals) for name in self.motors]
        return np.array(torques + [np.inf] * len(self.law_parameters), dtype=float)

    def joint_stops_in(self, mode: str) -> tuple[tuple[str, int, int, float], ...]:
        """The URDF stops (joint, index in q, side, limit) that a joint of ``mode`` must not
        reach (:meth:`Robot.joint_stops`): all but those of the joints the mode locks and
        those a ``joint_limit`` guard of the mode ends it on (a knee striking its stop)."""
        return tuple(stop for stop, guard_time in self._stops_in(mode) if guard_time is None)

    def guarded_stops_in(self, mode: str) -> tuple[tuple[str, int, int, float, float], ...]:
        """The stops a ``joint_limit`` guard ends ``mode`` on, which the joint must not pass
        before the guard counts crossings: (joint, index in q, side, limit, the guard's
        ``min_time`` in s), for guards with a positive ``min_time``."""
        return tuple(stop + (guard_time,) for stop, guard_time in self._stops_in(mode)
                     if guard_time)

    def _stops_in(self, mode: str) -> list:
        """(stop, the min_time of the joint_limit guard that ends ``mode`` on it, or None) for
        each URDF stop of a joint the mode does not lock."""
        spec = self.modes[mode]
        guard_times = {(tr.guard.joint, tr.guard.side, tr.guard.limit): tr.guard.min_time
                       for tr in spec.transitions if tr.guard.kind == "joint_limit"}
        locked = {joint for joint, _, _ in spec.locked}
        return [(stop, guard_times.get((stop[0], stop[2], stop[3])))
                for stop in self.robot.joint_stops() if stop[0] not in locked]

    def motor_matrix(self) -> np.ndarray:
        """B (nv x n_motors): generalised force of each motor in the order of ``motors``."""
        return np.column_stack([self.robot.motor(m).coefficients for m in self.motors]) \
            if self.motors else np.zeros((self.robot.nv, 0))
