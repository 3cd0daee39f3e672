"""Multiple shooting across phases for fixed points of the active Poincare map (paper 3.2).

Unknowns z = [x, u, T_1..T_P, y_2..y_P, w]: the section state, the step's controls, each
phase's duration, the full state at the start of each later phase, and one work slack per
control (w >= |u V|, V the total variation of the motor's coordinate, so sum(w) = W of eq.
14 at the optimum without the kink of |.|), then with ``segments`` S > 1 the start state of
each later segment of each phase (each phase split into S of equal duration). Equalities:
each phase ends on its guard (zero normal force at take-off, zero foot height at touchdown),
consecutive phases join through their resets, consecutive segments join, the last reset
returns to x (periodicity), and the speed at the section is fixed. Inequalities: sampled
heights of the mode's limited frames (with a clearance margin), positive normal force during
stance (no early take-off), the friction cone if bounded.
Every derivative is exact (phase sensitivities, guard and reset Jacobians).

A mode with a control law on the orbit is integrated with the law in the loop
(:func:`~hybridkit.simulation.law_phase_flow.law_phase_flow`): every row that reads a torque
reads clip(u + tau_law) at its point, the law's declared parameters are unknowns among u
(scaled as LAW_PARAMETER_SCALE, within LAW_PARAMETER_BOUND), and its phase's work slacks
hold W = integral |tau theta_dot| dt (w >= W).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from ..events.base import NlpRows
from ..map.linearize import contact_continues, reset_jacobian
from ..map.poincare import PoincareMap
from ..laws.nominal import laws_on_the_orbit
from ..map.section_surface import grounded_frames
from ..model.terrain import PLANE_AXES, to_plane
from ..results import Status
from ..simulation.dynamics import FRICTION_FLOOR
from ..simulation.law_phase_flow import law_phase_flow, law_torque_gradient, law_torque_rate
from ..simulation.phase_flow import phase_flow
from .problem import (
    PROBLEM_SETTINGS,
    STEP_BOUNDS,
    _is_number,
    active_times,
    check_joint_bounds,
    check_problem_settings,
    check_stop_margin,
)

__all__ = ["GaitConstraints", "MultipleShooting", "check_law_modes", "law_torque_bounds"]

RAMP = 0.125
"""Fraction of a phase over which the clearance margin of a lifting/landing foot ramps."""
RELAX_WEIGHTS = 2.0
"""Body weights of tangential force the friction cone allows at N = 0 (see _friction_rows)."""
RATE_UNIT = 10.0
"""Velocity-valued constraints are expressed in units of this many rad/s (or m/s)."""
LAW_PARAMETER_SCALE = 0.1
"""Typical magnitude of a law parameter's offset (rad: a Bezier coefficient of an output); as
a torque's 100 N m it made IPOPT's steps in them 1000 times too long."""
LAW_PARAMETER_BOUND = 0.3
"""rad: how far the NLP moves a law's parameter (a Bezier coefficient) from the graph's value."""
GAIN_STEP = 1e-6
"""Relative forward-difference step of a redesigned gain's derivative: `place`'s K on
gaits/running_level_pp.json agrees to 0.1 % between steps of 1e-5 and 1e-6 (1e-7: 2-4 %)."""


@dataclass(frozen=True)
class GaitConstraints:
    """What a gait must satisfy beyond periodicity.

    ``speed`` (m/s) fixes the horizontal centre-of-mass velocity at the section (None: free).
    ``clearance`` (m) is added to each limited frame's least height at the sampled instants;
    for a foot that has just left the ground (or is about to land) the margin ramps from zero
    over the first (last) eighth of the phase, where extra samples are taken. ``friction``
    bounds |T| / N at the stance samples where N is at least 5 % of its sampled maximum, the
    ratio DESIGN.md section 2 reports (below that the cone relaxes smoothly: holding it down
    to N = 0 would ask the tangential force to vanish with N at take-off, which no shipped
    gait's does); it is also sampled where N falls through that floor (``refine_samples``).
    ``samples`` is the number of path samples per phase; ``min_normal_force`` (N) the least
    normal force at stance samples (take-off only at the guard); ``entry_force`` (body
    weights) the least normal force at the start of the section's contact mode. With
    ``robust_perturb`` p > 0 the perturbed starts x* (1 +- p) of the paper's controller
    experiments must complete their first step under the feedback u* - K (x - x*), K the
    ``robust_gains`` given to :class:`MultipleShooting` (frozen during a solve; none: open
    loop; several: every one of them): each is a further multiple-shooting branch with its own phase durations and
    phase starts, held to the guards, the feet above the terrain (no margin), a positive
    normal force in stance and, with ``lift_acceleration``, a lifted foot accelerating away
    at min(A, 1 g) (it would scuff between the samples otherwise), but not to periodicity.
    Each branch runs ``robust_steps`` closed-loop steps (the feedback acting on each step's
    start); with ``robust_contraction`` c they must also contract, ||x(s) - x*|| <= c
    ||x(0) - x*|| after the s steps (the nonlinear map under the
    feedback, where the linear model's prediction can be far off); with
    ``robust_within_effort`` the feedback's torques u* - K (x - x*) of every branch step must
    stay within the motors' efforts (those of :meth:`MultipleShooting.bounds`): the
    correction the gait relies on is one its motors can give. With ``robust_redesign`` the
    branches' K is not frozen but the robustness controller's gain designed at the iterate
    (x, u) (``redesigned_gain`` of :class:`MultipleShooting`): the branches then hold the
    controller a run at the solved gait uses, not one designed at an earlier gait.
    ``frame_clearances`` ((mode, frame, m), ...) sets a frame's margin in one mode apart.
    ``max_torque`` (N m) tightens the motors' effort limits of the URDF, and
    ``motor_max_torques`` ((phase mode, motor, N m), ...) bounds one motor in one control
    phase apart (e.g. the flight knees looser than the stance motors). At an impact the normal
    impulse is at least ``min_impulse`` (N s) and the foot arrives moving down at least at
    ``min_impact_speed`` (m/s), and with ``impulse_friction`` mu its tangential part is at most
    mu times its normal part (mu -> 0: the foot lands with the ground's speed, no scuffing
    impulse; the gaits that pole placement brings back from 5 % land so, at ratios 0.02-0.04,
    while an impulse ratio of 0.1-3 turns negative under corrections of ~100 N m); the normal
    force falls through zero at take-off at least at
    ``min_release_rate`` (N/s); every phase lasts at least ``min_duration`` (s), and the gait's
    phase of mode m at least s for each pair (m, s) of ``mode_min_durations`` (e.g. the
    paper's 0.056 s stance: a longer stance gives the stance torques more time to steer the
    take-off), and at most s for each pair of ``mode_max_durations`` (e.g. the paper's
    0.104 s flight). With
    ``lift_acceleration`` (m/s^2) the foot that has just left the ground starts the next mode
    accelerating away from it at least that fast: the torques switch at take-off, and a gait
    whose lifted foot starts at zero acceleration scuffs it under the smallest correction.
    ``switch_margin`` (s): a gait whose phase ends that close to a torque switch is re-solved
    with the phase's end kept inside its interval (see ``near_switch`` and ``bounds``).
    With ``urdf_velocity`` every joint is held within its URDF velocity limit (as a stop on
    its rate, :meth:`MultipleShooting.refine_samples`); the motors, ideal torque sources,
    hold none otherwise.
    ``max_cot`` bounds the cost of transport (eq. 15, on the work slacks, so the gait's own
    COT is at most that): a continuation that lowers it rung by rung trades COT against what
    the other rows hold (e.g. the robust branches), where minimising it would leave them.

    The gait problem a graph declares (its ``gait:`` block, issue 29), each held on the
    gait's own step (not the robust branches) and recorded only when used:
    ``joint_bounds`` ((mode, joint, lo, hi), ...) holds a joint within [lo, hi] (rad or m)
    at every path sample of that mode and at the phase's end (e.g. a torso pitch within
    +-0.2 rad, a stance knee within [-1.2, -0.05] rad). ``stop_margin`` (rad or m) holds
    every joint at least that far inside each of its URDF stops in every mode from the start
    (at every sample after a phase's start, where a joint may rest on a stop, and at each
    phase's end); without it a stop is held STOP_MARGIN inside once a sample nears it. The
    step length (m, the anchor-to-anchor distance along the terrain) lies within
    [``min_step_length``, ``max_step_length``] and the step duration (s, the sum of the phase
    durations) within [``min_step_duration``, ``max_step_duration``] (None: unbounded).
    ``objective`` is what the solve minimises (:data:`~hybridkit.gait.problem.OBJECTIVES`):
    ``cot`` the cost of transport (eq. 15), ``torque`` the integrated squared torque per
    distance, sum over the torque intervals of tau^2 times the time the interval is active in
    its phase (the last one holds until the phase ends) over the step length (N^2 m s),
    ``weighted`` COT_W * COT + TORQUE_W * that with ``objective_weights`` (COT_W, TORQUE_W);
    with ``regularise`` W, W ||u||^2 / n_u (u in N m, a law's parameters in rad) is added to
    any of them. The
    feasibility stage has no objective.

    ``segments`` S splits each phase of the gait's own step (not the robust branches) into
    S shooting segments of equal duration T / S, each with its own start state among the
    unknowns (:attr:`MultipleShooting.isegment`) joined to the previous one's end by
    continuity rows: an unstable stance (a walker's inverted pendulum, max |eig| 10-50)
    then integrates over T / S only. The path samples stay at their phase fractions, the
    torque intervals count from the phase's start, the guard holds at the last segment's
    end; 1 (the default) is the NLP of one shooting node per phase.
    """

    speed: float | None = None
    clearance: float = 0.02
    friction: float | None = None
    samples: int = 32
    min_normal_force: float = 1.0
    entry_force: float = 0.0
    robust_perturb: float = 0.0
    robust_contraction: float | None = None
    robust_steps: int = 1
    robust_within_effort: bool = False
    robust_redesign: bool = False
    max_torque: float | None = None
    min_impulse: float = 1.0
    min_impact_speed: float = 0.05
    impulse_friction: float | None = None
    min_release_rate: float = 100.0
    min_duration: float = 0.01
    mode_min_durations: tuple[tuple[str, float], ...] = ()
    mode_max_durations: tuple[tuple[str, float], ...] = ()
    lift_acceleration: float | None = None
    switch_margin: float | None = 0.001
    frame_clearances: tuple[tuple[str, str, float], ...] = ()
    max_cot: float | None = None
    motor_max_torques: tuple[tuple[str, str, float], ...] = ()
    urdf_velocity: bool = False
    joint_bounds: tuple[tuple[str, str, float, float], ...] = ()
    stop_margin: float | None = None
    min_step_length: float | None = None
    max_step_length: float | None = None
    min_step_duration: float | None = None
    max_step_duration: float | None = None
    objective: str = "cot"
    objective_weights: tuple[float, float] | None = None
    regularise: float | None = None
    segments: int = 1

    def __post_init__(self):
        check_problem_settings({name: getattr(self, name) for name in PROBLEM_SETTINGS},
                               "GaitConstraints.")
        _check_segments(self.segments, "GaitConstraints.segments")

    def clearance_of(self, mode: str, frame: str) -> float:
        """The clearance margin (m) of ``frame`` in ``mode``: its ``frame_clearances`` entry
        (mode, frame, m), e.g. the swing foot 0.2 m up in stance only, else ``clearance``."""
        return next((m for mo, fr, m in self.frame_clearances if (mo, fr) == (mode, frame)),
                    self.clearance)

    def to_record(self) -> dict:
        """``provenance.constraints`` of a gait file: the settings ``gait solve`` exposes, under
        their command-line names where these differ from the fields (RECORD_NAMES)."""
        names = {field: RECORD_NAMES.get(field, field) for field in RECORDED_FIELDS}
        record = {name: getattr(self, field) for field, name in names.items()}
        record["min_durations"] = dict(self.mode_min_durations)
        if self.mode_max_durations:                    # recorded when used (older files: none)
            record["max_durations"] = dict(self.mode_max_durations)
        if self.frame_clearances:                      # recorded when used (older files: none)
            record["clearances"] = {f"{mode}:{frame}": m for mode, frame, m in self.frame_clearances}
        if self.motor_max_torques:                     # likewise
            record["max_torques"] = {f"{mode}:{motor}": nm
                                     for mode, motor, nm in self.motor_max_torques}
        for flag in ("robust_within_effort", "robust_redesign", "urdf_velocity"):   # likewise
            if getattr(self, flag):
                record[flag] = True
        if self.max_cot is not None:                   # likewise
            record["max_cot"] = self.max_cot
        if self.joint_bounds:                          # the declared problem, likewise
            record["joint_bounds"] = {f"{mode}:{joint}": [lo, hi]
                                      for mode, joint, lo, hi in self.joint_bounds}
        for name in STEP_BOUNDS + ("stop_margin", "regularise"):
            if getattr(self, name) is not None:
                record[name] = getattr(self, name)
        if self.objective != "cot":
            record["objective"] = self.objective
        if self.objective_weights is not None:
            record["objective_weights"] = list(self.objective_weights)
        if self.segments != 1:                         # recorded when used
            record["segments"] = self.segments
        return record

    @classmethod
    def from_record(cls, record: dict) -> "GaitConstraints":
        """The constraints a gait file's ``provenance.constraints`` records (the inverse of
        :meth:`to_record`); keys this version does not know are left out."""
        if not isinstance(record, dict):
            raise ValueError(f"constraints: expected a mapping, got {type(record).__name__}")
        fields = {name: field for field, name in RECORD_NAMES.items()}
        values = {fields.get(k, k): v for k, v in record.items()}
        for field in (*RECORDED_FIELDS, "max_cot"):
            value = values.get(field)
            if field != "mode_min_durations" and value is not None and (
                    isinstance(value, bool) or not isinstance(value, (int, float))):
                raise ValueError(f"constraints.{RECORD_NAMES.get(field, field)}: expected a "
                                 f"number, got {value!r}")
        for flag in ("robust_within_effort", "robust_redesign", "urdf_velocity"):
            if flag in values and not isinstance(values[flag], bool):
                raise ValueError(f"constraints.{flag}: expected true or false, got "
                                 f"{values[flag]!r}")
        for field in ("mode_min_durations", "mode_max_durations"):
            if field in values:
                values[field] = tuple((mode, seconds) for mode, _, seconds in _mode_pairs(
                    values[field], RECORD_NAMES[field], "MODE", split=False))
        for name, field, form in (("clearances", "frame_clearances", "MODE:FRAME"),
                                  ("max_torques", "motor_max_torques", "PHASE:MOTOR")):
            if name in values:
                values[field] = _mode_pairs(values.pop(name), name, form)
        if "joint_bounds" in values:
            values["joint_bounds"] = _joint_ranges(values["joint_bounds"])
        if "segments" in values:
            _check_segments(values["segments"], "constraints.segments")
        if isinstance(values.get("objective_weights"), list):
            values["objective_weights"] = tuple(values["objective_weights"])
        check_problem_settings({name: values.get(name, GaitConstraints.__dataclass_fields__[
            name].default) for name in PROBLEM_SETTINGS}, "constraints.")
        return cls(**{k: v for k, v in values.items() if k in cls.__dataclass_fields__})


def _check_segments(value, name: str) -> None:
    """Shooting segments per phase: a whole number >= 1; ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name}: expected a whole number of shooting segments per phase "
                         f">= 1, got {value!r}")


def _joint_ranges(block) -> tuple:
    """(mode, joint, lo, hi) of a recorded {"MODE:JOINT": [lo, hi]} block; ValueError naming
    the block and the key otherwise."""
    if not isinstance(block, dict):
        raise ValueError(f"constraints.joint_bounds: expected a mapping of MODE:JOINT: [LO, HI], "
                         f"got {type(block).__name__}")
    quads = []
    for key, value in block.items():
        mode, sep, joint = str(key).partition(":")
        if not (sep and mode and joint):
            raise ValueError(f"constraints.joint_bounds: key {key!r}: expected MODE:JOINT")
        if not (isinstance(value, (list, tuple)) and len(value) == 2 and all(
                _is_number(v) for v in value)):
            raise ValueError(f"constraints.joint_bounds.{key}: expected [LO, HI], two numbers, "
                             f"got {value!r}")
        quads.append((mode, joint, float(value[0]), float(value[1])))
    return tuple(quads)


def _mode_pairs(block, name: str, form: str, split: bool = True) -> tuple:
    """(mode, name, value) triples of a recorded {"MODE:NAME": value} block (``split``; else
    {"MODE": value}, name None); ValueError naming the block and the key when the block is
    not a mapping, a key is not of that form or a value is not a number."""
    if not isinstance(block, dict):
        raise ValueError(f"constraints.{name}: expected a mapping of {form}: number, got "
                         f"{type(block).__name__}")
    triples = []
    for key, value in block.items():
        mode, sep, item = str(key).partition(":") if split else (str(key), ":", None)
        if not (sep and mode and (item or not split)):
            raise ValueError(f"constraints.{name}: key {key!r}: expected {form}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"constraints.{name}.{key}: expected a number, got {value!r}")
        triples.append((mode, item, float(value)))
    return tuple(triples)


RECORDED_FIELDS = ("speed", "clearance", "friction", "entry_force", "robust_perturb",
                   "robust_contraction", "robust_steps", "lift_acceleration", "min_impact_speed",
                   "min_impulse", "impulse_friction", "mode_min_durations", "max_torque")
"""The GaitConstraints fields a gait file's provenance records, in its order."""
RECORD_NAMES = {"min_impact_speed": "impact_speed", "min_impulse": "touchdown_impulse",
                "mode_min_durations": "min_durations", "mode_max_durations": "max_durations"}
"""Recorded under their command-line names (``--impact-speed``, ...), not the field names."""


def check_frame_clearances(system, triples) -> None:
    """Each (mode, frame, metres) names a mode of the step's cycle and a frame of the robot,
    once, with a non-negative margin; ValueError otherwise. A frame the mode holds (its
    ``min_height`` or its landing frame) gets this margin apart; any other frame (a walker's
    swing foot under a touchdown guard with ``ahead_of``, which lets mid-step crossings pass)
    is then held too, above the terrain by the margin (:meth:`MultipleShooting.held_frames`)."""
    cycle = system.step_cycle()
    frames = system.robot.frame_names
    seen = set()
    for mode, frame, metres in triples:
        if mode not in cycle:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(cycle)}")
        if frame not in frames:
            raise ValueError(f"{mode}:{frame}: unknown frame {frame!r}; expected a frame of "
                             f"the robot's URDF")
        if (mode, frame) in seen:
            raise ValueError(f"{mode}:{frame} given twice")
        seen.add((mode, frame))
        if not metres >= 0.0:
            raise ValueError(f"{mode}:{frame}={metres:g}: expected a margin >= 0 m")


def check_mode_max_durations(system, pairs, least=(), floor: float | None = None) -> None:
    """As :func:`check_mode_min_durations`, for the upper bounds; each must be above its
    mode's least duration: its ``least`` pair (mode, seconds) or every phase's ``floor``
    (GaitConstraints.min_duration)."""
    check_mode_min_durations(system, pairs)
    lower = dict(least)
    floor = GaitConstraints.min_duration if floor is None else floor
    for mode, seconds in pairs:
        if not seconds > max(lower.get(mode, floor), floor):
            raise ValueError(f"{mode}={seconds:g} s: expected more than its least duration "
                             f"({max(lower.get(mode, floor), floor):g} s)")


def check_mode_min_durations(system, pairs) -> None:
    """Each (mode, seconds) pair names a mode of the step's cycle once, with seconds above
    every phase's least duration and below the mode's max_duration; ValueError otherwise."""
    cycle = system.step_cycle()
    seen = set()
    for mode, seconds in pairs:
        if mode not in cycle:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(cycle)}")
        if mode in seen:
            raise ValueError(f"{mode} given twice")
        seen.add(mode)
        if not GaitConstraints.min_duration < seconds < system.modes[mode].max_duration:
            raise ValueError(f"{mode}={seconds:g} s: expected more than "
                             f"{GaitConstraints.min_duration:g} s (every phase's least) and "
                             f"less than the mode's max_duration "
                             f"({system.modes[mode].max_duration:g} s)")


STOP_MARGIN = 1e-3
"""How far inside a URDF joint stop (rad or m) the NLP holds a joint at its path samples: the
motion between two samples may bulge past a sampled bound by about this much, and the
event-driven re-simulation fails a step at the stop itself."""


SPEED_MARGIN = 1e-3
"""How far inside a URDF velocity limit, as a fraction of it, the NLP holds a joint's rate at
its path samples (with ``urdf_velocity``): a rate's peak between two samples bulges past them
by about this much (1 mrad/s did not do on a knee peaking at 30 rad/s)."""

def law_torque_bounds(system, efforts: np.ndarray) -> dict:
    """Per law mode with a control phase, (intervals, motors) bounds on the torques the
    motors apply, clip(u + tau_law): ``efforts`` (each control's bound, in u's order:
    :meth:`HybridSystem.control_efforts`) where it is below the URDF effort (which the
    law's clip already holds), inf elsewhere; modes with no such bound are left out. Under a
    law ``max_torque`` bounds the applied torque, not u alone."""
    urdf = system.control_efforts()
    bounds = {}
    for mode, spec in system.modes.items():
        phase, sl = system.phase(mode)
        if spec.law is None or phase is None:
            continue
        tight = np.where(efforts[sl] < urdf[sl], efforts[sl], np.inf)
        if np.isfinite(tight).any():
            bounds[mode] = tight.reshape(phase.intervals, len(system.motors))
    return bounds


def check_law_modes(system, law_modes, constraints) -> None:
    """What the NLP needs of the modes whose law it integrates: a control phase (its work
    goes to the phase's work slacks), one shooting segment, no robustness branches, and no
    law toward the nominal step beside them."""
    for mode in law_modes:
        if system.phase(mode)[0] is None:
            raise SimulationError(f"mode '{mode}' has a control law but no control phase: "
                                  f"the gait NLP counts a law's work in its phase's torque "
                                  f"controls; declare `controls: phases: [{{mode: {mode}, "
                                  f"intervals: 1}}]`")
    orbit = laws_on_the_orbit(system)
    nominal = [m for m in law_modes if m not in orbit]
    if nominal:                                  # its reference moves with the unknowns
        raise SimulationError(
            f"mode '{nominal[0]}' has a law toward the nominal step, which the NLP does not "
            f"integrate: " + (f"with mode '{orbit[0]}''s law shaping the orbit it cannot be "
                              f"set aside either" if orbit else
                              "solve the system without its laws (gait solve does)"))
    if law_modes and constraints.segments != 1:
        raise SimulationError(f"mode '{law_modes[0]}' has a control law: the gait NLP "
                              f"integrates a law's phase as one shooting segment (segments "
                              f"{constraints.segments} asked)")
    if law_modes and constraints.robust_perturb > 0:
        raise SimulationError(f"mode '{law_modes[0]}' has a control law: the gait NLP's "
                              f"robustness branches integrate piecewise-constant torques only")


class MultipleShooting:
    """The NLP of a gait: objective COT (or another, ``GaitConstraints.objective``),
    constraints as above, with exact Jacobians.

    ``robust_gains``: the branches' frozen gains K (n_u x n). ``redesigned_gain(x, u) -> K``
    (with ``constraints.robust_redesign``): the gain designed at the iterate, one pair of
    branches under it; its derivative is taken by forward differences in x and u (step
    GAIN_STEP relative), n + n_u + 1 designs per new iterate, around which the rows' own
    derivatives stay exact."""

    def __init__(self, pmap: PoincareMap, constraints: GaitConstraints,
                 robust_gains=(), redesigned_gain=None, held_stops=None):
        self.pmap = pmap
        self.sim = pmap.simulator
        self.kinematics = self.sim.kinematics
        self.system = pmap.system
        self.spec = constraints
        self.cycle = self.system.step_cycle()
        self.law_modes = tuple(m for m in self.cycle if self.system.modes[m].law is not None)
        """The modes whose law the NLP integrates (:func:`law_phase_flow`; issue 30)."""
        check_law_modes(self.system, self.law_modes, constraints)
        grounded = grounded_frames(self.system)
        self.lifting_at_section = grounded[0] if grounded else None
        """The foot the first phase lifts off the ground (a walker's swing foot, on it at the
        section): its clearance margin ramps up from the phase's start, as after a take-off."""
        try:
            check_mode_min_durations(self.system, constraints.mode_min_durations)
        except ValueError as exc:
            raise ValueError(f"GaitConstraints.mode_min_durations: {exc}") from None
        try:
            check_mode_max_durations(self.system, constraints.mode_max_durations,
                                     constraints.mode_min_durations, constraints.min_duration)
        except ValueError as exc:
            raise ValueError(f"GaitConstraints.mode_max_durations: {exc}") from None
        try:
            check_frame_clearances(self.system, constraints.frame_clearances)
        except ValueError as exc:
            raise ValueError(f"GaitConstraints.frame_clearances: {exc}") from None
        for name, check in (("joint_bounds", check_joint_bounds),
                            ("stop_margin", check_stop_margin)):
            try:
                check(self.system, getattr(constraints, name))
            except ValueError as exc:
                raise ValueError(f"GaitConstraints.{name}: {exc}") from None
        for previous, mode in zip(self.cycle, self.cycle[1:]):
            if self.system.modes[mode].contact is not None and not contact_continues(
                    self.system, previous, self.system.modes[previous].transitions[0]):
                raise SimulationError(f"mode '{mode}': multiple shooting supports contact modes "
                                      "at the section and those its contact continues into")
        robot = self.system.robot
        joints = robot.joint_names
        self._state_names = list(joints) + [f"d{j}" for j in joints]     # y = [q, v]
        units = ["m" if robot.is_prismatic(j) else "rad" for j in joints]
        self._state_units = units + [f"{RATE_UNIT:g} {unit}/s" for unit in units]
        self.control_names = [f"{motor} ({phase.mode} interval {k + 1})"
                               for phase in self.system.phases for k in range(phase.intervals)
                               for motor in self.system.motors]     # in the order of u
        try:                                                                 # N m per control
            self.effort = self.system.control_efforts(
                constraints.max_torque, motor_max_torques=constraints.motor_max_torques)
        except ValueError as exc:
            raise ValueError(f"GaitConstraints.motor_max_torques: {exc}") from None
        self.law_torque_bounds = law_torque_bounds(self.system, self.effort)
        self.n = self.system.n_state
        self.nu = self.system.n_controls
        self.ny = 2 * self.sim.nq
        n_phase = len(self.cycle)
        self.ix = np.arange(self.n)
        self.iu = self.n + np.arange(self.nu)
        self.it = self.n + self.nu + np.arange(n_phase)
        start = self.n + self.nu + n_phase
        self.iy = [start + k * self.ny + np.arange(self.ny) for k in range(n_phase - 1)]
        start += (n_phase - 1) * self.ny
        self.iw = start + np.arange(self.nu)
        start += self.nu
        # the gait's own step's segment starts (GaitConstraints.segments): segment j > 0 of
        # phase k starts at the full state z[isegment[k][j - 1]] (none with one segment)
        self.segments = constraints.segments
        self.isegment = []
        for _ in range(n_phase):
            self.isegment.append([start + j * self.ny + np.arange(self.ny)
                                  for j in range(self.segments - 1)])
            start += (self.segments - 1) * self.ny
        redesign = constraints.robust_redesign and constraints.robust_perturb > 0
        if redesign and (redesigned_gain is None or robust_gains):
            raise ValueError("GaitConstraints.robust_redesign: expected a redesigned_gain "
                             "and no frozen robust_gains")
        self._redesigned_gain = redesigned_gain if redesign else None
        self._redesign_key = self._redesign = None
        gains = ([None] if self._redesigned_gain is not None else
                 [np.asarray(k, dtype=float) for k in robust_gains] or [np.zeros((self.nu, self.n))])
        for k in gains:
            if k is not None and k.shape != (self.nu, self.n):
                raise ValueError(f"robust_gains: expected shape {(self.nu, self.n)}, got {k.shape}")
        self.branches = []       # (sign, gain or None: redesigned, [(durations, phase starts)
                                 # per step]) per start
        for gain in (gains if constraints.robust_perturb > 0 else ()):
            for sign in (1.0, -1.0):
                legs = []
                for _ in range(constraints.robust_steps):
                    it = start + np.arange(n_phase)
                    start += n_phase
                    iy = [start + k * self.ny + np.arange(self.ny) for k in range(n_phase - 1)]
                    start += (n_phase - 1) * self.ny
                    legs.append((it, iy))
                self.branches.append((sign, gain, legs))
        self.nz = start
        uniform = np.linspace(0.0, 1.0, constraints.samples + 1)[:-1]
        ends = [RAMP * f for f in (1 / 16, 1 / 8, 1 / 4, 1 / 2)]      # where feet lift or land
        self.fractions = tuple(sorted(set(uniform) | set(ends) | {1 - e for e in ends}))
        # URDF stops held at the samples: given (another NLP's), then added by refine_samples;
        # with stop_margin, every stop of every mode from the start
        self.held_stops = {mode: tuple((held_stops or {}).get(mode, ())) for mode in self.cycle}
        if constraints.stop_margin is not None:
            for mode in self.cycle:
                self.held_stops[mode] += tuple(
                    stop + (constraints.stop_margin,) for stop in self.system.joint_stops_in(mode)
                    if stop + (constraints.stop_margin,) not in self.held_stops[mode])
        self.joint_bounds = {mode: [] for mode in self.cycle}   # (joint, index in y, lo, hi)
        for mode, joint, lo, hi in constraints.joint_bounds:
            self.joint_bounds[mode].append((joint, robot.coordinate(joint), lo, hi))
        self._cache_key = None
        self._cache = None
        self.feasibility_only = False
        # whether the work slacks enter the objective or a row (the COT); else they are fixed
        # at zero, without rows (nothing would hold them from above)
        weights = constraints.objective_weights
        self.uses_work = (constraints.objective == "cot" or constraints.max_cot is not None
                          or (constraints.objective == "weighted" and weights[0] > 0))

    # -- layout -----------------------------------------------------------------------
    def pack(self, x, u, durations, phase_states, slack) -> np.ndarray:
        z = np.zeros(self.nz)
        z[self.ix], z[self.iu], z[self.it], z[self.iw] = x, u, durations, slack
        for idx, y in zip(self.iy, phase_states):
            z[idx] = y
        return z

    def unpack(self, z: np.ndarray):
        return z[self.ix], z[self.iu], z[self.it], [z[i] for i in self.iy], z[self.iw]

    def initial_guess(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """z from an event-driven simulation of one step (which must succeed). A step that
        only fails at a URDF joint stop is simulated through it, and the NLP holds the stops
        the guess passes or comes within their margin of from the start (:meth:`refine_samples`).
        With segments, each segment starts on its phase's flow from the phase's start."""
        pmap = self.pmap
        result = pmap(x, u)
        if result.status is Status.JOINT_RANGE:
            pmap = PoincareMap(self.system, self.sim.tolerances, joint_stops=False)
            result = pmap(x, u)
        if not result.ok:
            raise SimulationError(f"initial guess: the step fails ({result.message})")
        durations = [result.durations[m] for m in self.cycle]
        states = [np.concatenate((t.q_after, t.v_after)) for t in result.transitions[:-1]]
        z = self.pack(x, u, durations, states, np.zeros(self.nu))
        self._fill_segments(z)
        for sign, gain, legs in self.branches:  # the perturbed steps as simulated, if they run
            gain = self.redesigned(x, u)[0] if gain is None else gain
            xb = x * (1.0 + sign * self.spec.robust_perturb)
            for it, iy in legs:
                perturbed = pmap(xb, u - gain @ (xb - x))
                ok = perturbed.ok and tuple(t.source for t in perturbed.transitions) == self.cycle
                z[it] = [perturbed.durations[m] for m in self.cycle] if ok else durations
                starts = ([np.concatenate((t.q_after, t.v_after))
                           for t in perturbed.transitions[:-1]] if ok else states)
                for idx, y in zip(iy, starts):
                    z[idx] = y
                xb = perturbed.x_next if ok else x
        if pmap is not self.pmap or self.spec.urdf_velocity:
            self._hold_passed_stops(z)
        z[self.iw] = self.evaluate(z)["work"] + 1e-9 if self.uses_work else 0.0
        return z

    def _fill_segments(self, z: np.ndarray) -> None:
        """Set z's segment starts (:attr:`isegment`) on the flow of each phase from its start
        in z (that of the simulated step, for a guess)."""
        if self.segments == 1:
            return
        durations = z[self.it]
        for k, mode, y, dyn, torques, dt in self._phase_starts(z):
            starts = tuple(j / self.segments for j in range(1, self.segments))
            flow = phase_flow(dyn, y, torques, dt, durations[k], fractions=starts,
                              rtol=self.sim.tolerances.rtol, atol=self.sim.tolerances.atol)
            for idx, (ys, _) in zip(self.isegment[k], flow.samples):
                z[idx] = ys
        self._cache_key = None

    def scales(self) -> np.ndarray:
        """Typical magnitudes of the unknowns (rad, rad/s, N m, s, J) for variable scaling;
        a law's parameters (Bezier coefficients, rad) LAW_PARAMETER_SCALE."""
        scale = np.ones(self.nz)
        k = self.n // 2
        scale[self.ix[k:]] = 10.0
        scale[self.iu] = 100.0
        scale[self.iu[self.system.n_torque_controls:]] = LAW_PARAMETER_SCALE
        for it, iy in [(self.it, self.iy)] + [leg for b in self.branches for leg in b[2]]:
            scale[it] = 0.1
            for idx in iy:
                scale[idx[self.sim.nq:]] = 10.0
        for idx in (i for nodes in self.isegment for i in nodes):
            scale[idx[self.sim.nq:]] = 10.0
        scale[self.iw] = 10.0
        return scale

    # -- bounds -----------------------------------------------------------------------
    def bounds(self, z0: np.ndarray | None = None):
        """(lbz, ubz): angles within +-pi, rates within +-60 rad/s, motor efforts, durations.

        With ``z0`` (and ``switch_margin``), a phase whose duration at z0 ends inside its
        torque intervals keeps ending inside the same interval, ``switch_margin`` away from
        its switches (see :meth:`near_switch`)."""
        lb, ub = np.full(self.nz, -np.inf), np.full(self.nz, np.inf)
        k = self.n // 2
        lb[self.ix[:k]], ub[self.ix[:k]] = -np.pi, np.pi
        lb[self.ix[k:]], ub[self.ix[k:]] = -60.0, 60.0
        lb[self.iu], ub[self.iu] = -self.effort, self.effort
        law = self.iu[self.system.n_torque_controls:]
        lb[law], ub[law] = -LAW_PARAMETER_BOUND, LAW_PARAMETER_BOUND
        for it in [self.it] + [leg[0] for b in self.branches for leg in b[2]]:
            for j, mode in enumerate(self.cycle):
                lb[it[j]], ub[it[j]] = self.spec.min_duration, self.system.modes[mode].max_duration
        least, most = dict(self.spec.mode_min_durations), dict(self.spec.mode_max_durations)
        for j, mode in enumerate(self.cycle):          # the gait's own phases, not the branches'
            lb[self.it[j]] = max(lb[self.it[j]], least.get(mode, 0.0))
            ub[self.it[j]] = min(ub[self.it[j]], most.get(mode, np.inf))
        margin = self.spec.switch_margin
        for j, mode in enumerate(self.cycle if z0 is not None and margin is not None else ()):
            phase, _ = self.system.phase(mode)
            if phase is None or phase.dt is None or z0[self.it[j]] >= phase.intervals * phase.dt:
                continue
            k = min(int(np.floor(z0[self.it[j]] / phase.dt)), phase.intervals - 1)
            if mode in most:      # z0 past --max-duration's interval: end in that interval
                k = min(k, max(int(np.floor((most[mode] - margin) / phase.dt)), 0))
            low = max(lb[self.it[j]], k * phase.dt + margin) if k > 0 else lb[self.it[j]]
            high = (min(ub[self.it[j]], (k + 1) * phase.dt - margin)
                    if k < phase.intervals - 1 else ub[self.it[j]])
            if low < high:        # else the duration bounds leave no room off the switches
                lb[self.it[j]], ub[self.it[j]] = low, high
        lb[self.iw] = 0.0
        if not self.uses_work:
            ub[self.iw] = 0.0
        return lb, ub

    def near_switch(self, z: np.ndarray) -> bool:
        """Whether a phase of z ends within ``switch_margin`` of one of its torque switches:
        an event at a switch makes the map non-smooth (its exact Jacobian one-sided; 11 %
        from central differences at such an optimum), which a COT optimum seeks out."""
        margin = self.spec.switch_margin
        for j, mode in enumerate(self.cycle if margin is not None else ()):
            phase, _ = self.system.phase(mode)
            if phase is None or phase.dt is None:
                continue
            switches = phase.dt * np.arange(1, phase.intervals)
            if switches.size and np.min(np.abs(switches - z[self.it[j]])) < margin:
                return True
        return False

    # -- evaluation -------------------------------------------------------------------
    def evaluate(self, z: np.ndarray) -> dict:
        """f, df (nz,), g_eq, dg_eq, g_in (>= 0), dg_in at z (cached for the last z and
        stage: the feasibility stage's f is 0)."""
        key = (z.tobytes(), self.feasibility_only)
        if key == self._cache_key:
            return self._cache
        out = self._evaluate(np.asarray(z, dtype=float))
        self._cache_key, self._cache = key, out
        return out

    def _evaluate(self, z: np.ndarray) -> dict:
        spec, nz = self.spec, self.nz
        x, u, _, _, slack = self.unpack(z)
        rows = NlpRows()
        weight = self.system.robot.total_mass * self.system.gravity
        du = np.zeros((self.nu, nz))
        du[:, self.iu] = np.eye(self.nu)
        x_of_z = np.zeros((self.n, nz))
        x_of_z[:, self.ix] = np.eye(self.n)
        self.law_squares = (0.0, np.zeros(nz))         # the nominal step's law phases add
        works, y_plus, dy_plus = self._step(z, rows, x, x_of_z, u, du, self.it,
                                                 self.iy, nominal=True, context="",
                                                 segments=self.isegment)
        eq, deq, ineq, dineq = rows.eq, rows.deq, rows.ineq, rows.dineq
        nq = self.sim.nq
        independent = np.concatenate((self.pmap.section_map.independent,
                                      nq + self.pmap.section_map.independent))
        y_unit = np.concatenate((np.ones(nq), np.full(nq, RATE_UNIT)))[independent]
        for i, gap in zip(independent, (y_plus[independent] - x) / y_unit):
            rows.family = (f"periodicity of {self._state_names[i]}, x(1) - x(0) "
                           f"({self._state_units[i]})")
            eq.append(gap)                                # periodicity: back to x
        block = dy_plus[independent]
        block[:, self.ix] -= np.eye(self.n)
        deq.extend(block / y_unit[:, None])
        step, dstep = self._anchor(y_plus[:nq], dy_plus[:nq])
        xu = np.concatenate((self.ix, self.iu))
        for sign, gain, legs in self.branches:            # the perturbed starts, closed loop
            gain, dgain = (gain, None) if gain is not None else self.redesigned(x, u)
            p = sign * spec.robust_perturb
            xb, dxb = x * (1.0 + p), (1.0 + p) * x_of_z
            for s, (it, iy) in enumerate(legs):           # u(k) = u* - K (x(k) - x*)
                context = f"start x* (1 {p:+g}), step {s + 1}: "
                ub, dub = u - gain @ (xb - x), du - gain @ (dxb - x_of_z)
                if dgain is not None:                     # K = K(x*, u*)
                    dub[:, xu] -= np.einsum("ijk,j->ik", dgain, xb - x)
                if spec.robust_within_effort:
                    self._effort_rows(ub, dub, rows, context)
                _, yb, dyb = self._step(z, rows, xb, dxb, ub, dub, it, iy, nominal=False,
                                        context=context)
                xb, dxb = yb[independent], dyb[independent]
            if spec.robust_contraction is not None:
                # ||x(s) - x*||^2 <= c^2 ||x(0) - x*||^2 after the s steps, x(0) - x* = p x*
                err = xb - x
                derr = dxb - x_of_z
                scale = p * p * float(x @ x)
                ratio = float(err @ err) / scale
                dratio = 2.0 * err @ derr / scale
                dratio[self.ix] -= ratio * 2.0 * x / float(x @ x)
                rows.family = (f"start x* (1 {p:+g}): contraction after {len(legs)} step(s) "
                               f"(c^2 - error ratio^2)")
                ineq.append(spec.robust_contraction ** 2 - ratio)
                dineq.append(-dratio)
        if spec.speed is not None:
            speed, dspeed = self.kinematics.com_speed_gradient(self.pmap.section_map, x)
            rows.family = f"speed at the section (m/s minus {spec.speed:g})"
            eq.append(speed - spec.speed)
            row = np.zeros(nz)
            row[self.ix] = dspeed
            deq.append(row)
        length = float(np.linalg.norm(step))
        dlength = (step / length) @ dstep
        self._step_rows(z, length, dlength, rows)
        work = float(np.sum(slack))
        f = work / (weight * length)
        df = -work / (weight * length ** 2) * dlength
        df[self.iw] += 1.0 / (weight * length)
        if spec.max_cot is not None:
            rows.family = f"cost of transport (at most {spec.max_cot:g})"
            ineq.append(spec.max_cot - f)
            dineq.append(-df)
        if spec.objective != "cot" or spec.regularise is not None:
            f, df = self._objective(z, f, df, length, dlength)
        if self.feasibility_only:
            f, df = 0.0, np.zeros(nz)
        return {"f": f, "df": df, "g_eq": np.array(eq), "dg_eq": np.array(deq),
                "g_in": np.array(ineq), "dg_in": np.array(dineq).reshape(len(ineq), nz),
                "eq_labels": eq.labels, "in_labels": ineq.labels,
                "work": works, "step": step}

    def _step_rows(self, z, length, dlength, rows) -> None:
        """The step length (m) within [min_step_length, max_step_length] and the step
        duration (s, the phases' durations summed) within [min_step_duration,
        max_step_duration]: a row per bound given."""
        spec = self.spec
        dduration = np.zeros(self.nz)
        dduration[self.it] = 1.0
        for what, unit, value, dvalue, least, most in (
                ("step length", "m", length, dlength, spec.min_step_length, spec.max_step_length),
                ("step duration", "s", float(np.sum(z[self.it])), dduration,
                 spec.min_step_duration, spec.max_step_duration)):
            for side, bound in ((-1.0, least), (1.0, most)):
                if bound is None:
                    continue
                rows.family = f"{what} {'at most' if side > 0 else 'at least'} {bound:g} ({unit})"
                rows.ineq.append(side * (bound - value))
                rows.dineq.append(-side * dvalue)

    def _objective(self, z, cot, dcot, length, dlength):
        """(f, df) of ``objective`` (and ``regularise``) at z, given the COT (cot, dcot) and
        the step length (length, dlength); see :class:`GaitConstraints`."""
        spec = self.spec
        _, u, durations, _, _ = self.unpack(z)
        if spec.objective == "cot":
            f, df = cot, dcot.copy()
        else:
            value, dvalue_du, dvalue_dt = self.torque_integral(u, durations)
            law_value, dlaw_value = self.law_squares if self.law_modes else (0.0, None)
            f = (value + law_value) / length
            df = -f / length * dlength
            df[self.iu] += dvalue_du / length
            df[self.it] += dvalue_dt / length
            if dlaw_value is not None:
                df += dlaw_value / length
            if spec.objective == "weighted":
                cot_w, torque_w = spec.objective_weights
                f, df = cot_w * cot + torque_w * f, cot_w * dcot + torque_w * df
        if spec.regularise is not None and self.nu:
            f += spec.regularise * float(u @ u) / self.nu
            df[self.iu] += 2.0 * spec.regularise * u / self.nu
        return f, df

    def torque_integral(self, u, durations):
        """(sum over the torque intervals of |tau|^2 times the time each is active in its
        phase (N^2 m^2 s), its gradient in u, its gradient in the phase durations): interval
        i of a phase of duration T is active from i dt to min((i + 1) dt, T), the last one
        until T (it holds), none past T (:func:`active_times`). A mode with a law is left
        out: its integral of the applied torques is the flow's (:attr:`law_squares`)."""
        value, dvalue_du = 0.0, np.zeros(self.nu)
        dvalue_dt = np.zeros(len(self.cycle))
        n_motors = len(self.system.motors)
        for k, mode in enumerate(self.cycle):
            phase, sl = self.system.phase(mode)
            if phase is None or mode in self.law_modes:   # a law's: law_squares
                continue
            active, dactive = active_times(phase.intervals, phase.dt, durations[k])
            torques = u[sl].reshape(phase.intervals, n_motors)
            squares = np.sum(torques ** 2, axis=1)
            value += float(squares @ active)
            dvalue_du[sl] = (2.0 * torques * active[:, None]).ravel()
            dvalue_dt[k] = float(squares @ dactive)
        return value, dvalue_du, dvalue_dt

    def objective_value(self, result, u, x=None) -> float:
        """The objective of a re-simulated step ``result`` (a PoincareResult of (x, u)): its
        COT, durations and step length, outside the NLP (a confirmed gait's). Under a law
        (x needed) its torque integral comes from each law phase's flow."""
        z = np.zeros(self.nz)
        z[self.iu] = u
        z[self.it] = [result.durations[m] for m in self.cycle]
        zero = np.zeros(self.nz)
        if self.law_modes and self.spec.objective != "cot":
            if x is None:
                raise ValueError("objective_value: a law's torque integral needs the gait's "
                                 "section state x")
            self.law_squares = (self._law_squares_of(result, x, u), zero)
        return float(self._objective(z, result.cot, zero, result.step_length, zero)[0])

    def _law_squares_of(self, result, x, u) -> float:
        """The integral of the squared applied torques over the law modes of a simulated
        step (N^2 m^2 s)."""
        q, v = self.pmap.section_map.to_full(x)
        starts = [np.concatenate((q, v))] + [np.concatenate((t.q_after, t.v_after))
                                             for t in result.transitions[:-1]]
        total = 0.0
        for mode, y in zip(self.cycle, starts):
            if mode not in self.law_modes:
                continue
            dyn = self.sim.dynamics[mode]
            if dyn.contact_frame is not None:
                dyn.set_anchor(np.zeros(3))
            dyn.apply_law_controls(u)
            torques, dt = self.system.phase_torques(mode, u)
            total += float(law_phase_flow(dyn, y, torques, dt, result.durations[mode],
                                          rtol=self.sim.tolerances.rtol,
                                          atol=self.sim.tolerances.atol).torque_squares.sum())
        return total

    def redesigned(self, x: np.ndarray, u: np.ndarray):
        """(K, dK/d(x, u)) of ``redesigned_gain`` at (x, u), dK of shape (n_u, n, n + n_u) by
        forward differences; cached for the last (x, u)."""
        key = x.tobytes() + u.tobytes()
        if key != self._redesign_key:
            xu = np.concatenate((x, u))
            gain = self._gain_at(x, u)
            dgain = np.empty(gain.shape + (xu.size,))
            for j in range(xu.size):
                h = GAIN_STEP * max(1.0, abs(xu[j]))
                shifted = xu.copy()
                shifted[j] += h
                dgain[:, :, j] = (self._gain_at(shifted[:self.n], shifted[self.n:]) - gain) / h
            self._redesign_key, self._redesign = key, (gain, dgain)
        return self._redesign

    def _gain_at(self, x, u) -> np.ndarray:
        gain = self._redesigned_gain(x, u)
        if gain is None or np.shape(gain) != (self.nu, self.n):
            raise ValueError(f"redesigned_gain: expected a gain of shape {(self.nu, self.n)}, "
                             f"got {None if gain is None else np.shape(gain)}")
        return np.asarray(gain, dtype=float)

    def _effort_rows(self, u, du, rows, context: str) -> None:
        """|u_i| <= effort_i as two rows per control, in fractions of the effort."""
        effort = self.effort
        for i, name in enumerate(self.control_names):
            if not np.isfinite(effort[i]):
                continue
            rows.family = (f"{context}feedback torque of {name} within its effort "
                           f"(fraction of {effort[i]:g} N m)")
            for sign in (1.0, -1.0):
                rows.ineq.append(1.0 - sign * u[i] / effort[i])
                rows.dineq.append(-sign * du[i] / effort[i])

    def _step(self, z, rows, x0, dx0, u, du, it, iy, *, nominal: bool, context: str,
              segments=None):
        """Constraint rows of one step from section state x0 under controls u (phase
        durations z[it], later phase starts z[iy], with ``segments`` the starts of each
        phase's later segments, :attr:`isegment`); dx0 (n x nz) and du (n_u x nz) give x0's
        and u's derivatives. The nominal step also gets the work slacks, clearance margins and
        friction cone; it returns the work per control (|u| V, or a law's work W in its
        phase's controls) and the state after the last reset with its derivative. Rows are
        labelled ``context`` + mode + what they hold. In a mode with a law the torques at
        each point are the law's plus u (:func:`law_torque_gradient`), and the law's integrals
        go to :attr:`law_squares` (value, gradient)."""
        sim, system, spec = self.sim, self.system, self.spec
        eq, deq, ineq, dineq = rows.eq, rows.deq, rows.ineq, rows.dineq
        nz, ny, nq = self.nz, self.ny, sim.nq
        normal = system.terrain.normal
        weight = system.robot.total_mass * system.gravity
        y_unit = np.concatenate((np.ones(nq), np.full(nq, RATE_UNIT)))
        durations = z[it]
        q0, v0 = self.pmap.section_map.to_full(x0)
        y = np.concatenate((q0, v0))
        dy = np.zeros((ny, nz))
        dy[:] = self.pmap.section_map.tangent(x0) @ dx0
        n_motors = sim.n_motors
        works = np.zeros(self.nu)
        previous_contact = self.lifting_at_section
        for k, mode in enumerate(self.cycle):
            if k > 0:
                y = z[iy[k - 1]]
                dy = np.zeros((ny, nz))
                dy[:, iy[k - 1]] = np.eye(ny)
            dyn = sim.dynamics[mode]
            spec_mode = system.modes[mode]
            transition = spec_mode.transitions[0]
            if dyn.contact_frame is not None:
                dyn.set_anchor(np.zeros(3))
            phase, sl = system.phase(mode)
            if phase is None:
                torques, dt, du_phase = np.zeros((1, n_motors)), None, np.zeros((n_motors, nz))
            else:
                torques, dt, du_phase = u[sl].reshape(phase.intervals, n_motors), phase.dt, du[sl]
            where = f"{context}{mode} (phase {k + 1} of the step)"
            du_law = du[dyn.law_slice] if dyn.apply_law_controls(u) else None
            law = dyn.mode.law is not None

            def applied(interval, ys, dys, t, dt_dz, du_phase=du_phase, du_law=du_law,
                        torques=torques, dyn=dyn, law=law):
                """The motor torques at state ys, t s into the mode, and their derivative."""
                du_i = du_phase[interval * n_motors:(interval + 1) * n_motors]
                if not law:
                    return torques[interval], du_i
                return law_torque_gradient(dyn, torques[interval], ys, dys, t, du_i, du_law,
                                           dt_dz)
            nodes = [] if segments is None else segments[k]
            n_seg = len(nodes) + 1
            pieces = []       # (flow, chain, its phase fractions, its offset derivatives)
            for j in range(n_seg):
                if j > 0:
                    y_j = z[nodes[j - 1]]
                    dy_j = np.zeros((ny, nz))
                    dy_j[:, nodes[j - 1]] = np.eye(ny)
                else:
                    y_j, dy_j = y, dy
                fractions = self._segment_fractions(self.fractions, j, n_seg)
                try:
                    flow = law_phase_flow(dyn, y_j, torques, dt, durations[k],
                                          fractions=fractions, rtol=sim.tolerances.rtol,
                                          atol=sim.tolerances.atol) if law else phase_flow(
                                              dyn, y_j, torques, dt, durations[k] / n_seg,
                                      fractions=(fractions if n_seg == 1 else
                                                 tuple(s * n_seg - j for s in fractions)),
                                      rtol=sim.tolerances.rtol, atol=sim.tolerances.atol,
                                      offset=j * durations[k] / n_seg if j > 0 else None)
                except SimulationError as exc:
                    raise SimulationError(f"{where}: {exc}") from None

                def chain(d, d_offset=None, dy=dy_j, du_phase=du_phase, k=k, j=j, n_seg=n_seg):
                    """d/dz of a segment's output from d/d(y_j, u_phase, T / S) and, past the
                    first segment, d/d(its start time j T / S)."""
                    out = d[:, :ny] @ dy + d[:, ny:ny + len(du_phase)] @ du_phase
                    if du_law is not None:                # a law's parameters (law_phase_flow)
                        out += d[:, ny + len(du_phase):-1] @ du_law
                    if n_seg == 1:
                        out[:, it[k]] += d[:, -1]
                    else:
                        out[:, it[k]] += d[:, -1] / n_seg
                        if j > 0:
                            out[:, it[k]] += (j / n_seg) * d_offset
                    return out
                pieces.append((flow, chain, fractions))
            if n_seg == 1:
                flow, chain, _ = pieces[0]

            # work slacks: w >= +-u V per interval and motor (unless nothing uses the work:
            # the slacks are then fixed at zero, see bounds)
            if nominal and law:
                self._law_work_rows(z, flow, chain, sl, where, rows, works)
            elif nominal and phase is not None and not self.uses_work:
                works[sl] = np.abs(u[sl]) * (flow.variation.ravel() if n_seg == 1 else
                                             sum(p[0].variation.ravel() for p in pieces))
            elif nominal and phase is not None:
                rows.family = f"{where}: work slack w >= |u V| (J)"
                if n_seg == 1:
                    var = flow.variation.ravel()
                    dvar = chain(flow.dvariation.reshape(len(var), -1))
                else:             # the segments' variations of each interval add up
                    var = sum(f.variation.ravel() for f, _, _ in pieces)
                    dvar = sum(c(f.dvariation.reshape(len(var), -1),
                                 None if f.dvariation_offset is None
                                 else f.dvariation_offset.ravel())
                               for f, c, _ in pieces)
                works[sl] = np.abs(u[sl]) * var
                for j, (u_j, w_col) in enumerate(zip(u[sl], self.iw[sl])):
                    for sign in (1.0, -1.0):
                        row = -sign * (u_j * dvar[j] + var[j] * du_phase[j])
                        row[w_col] += 1.0
                        ineq.append(z[w_col] - sign * u_j * var[j])
                        dineq.append(row)
            # a foot that has just left the ground accelerates away from it (a perturbed
            # start's branch: at least at 1 g, so that it lifts between the path samples)
            if previous_contact is not None and spec.lift_acceleration is not None:
                lift = (spec.lift_acceleration if nominal
                        else min(spec.lift_acceleration, system.gravity))
                torque, dtorque = applied(0, y, dy, 0.0, None)
                acc, dacc_dy, dacc_du = self.kinematics.normal_acceleration_gradient(
                    dyn, previous_contact, y, torque)
                rows.family = (f"{where}: lift-off acceleration of {previous_contact} at its "
                               f"start (m/s^2 minus {lift:g}, in g)")
                ineq.append((acc - lift) / system.gravity)
                dineq.append((dacc_dy @ dy + dacc_du @ dtorque) / system.gravity)
            # path samples
            cone_samples = []
            path = ((s, sample, c, None if f.samples_offset is None else f.samples_offset[i])
                    for f, c, fractions in pieces
                    for i, (s, sample) in enumerate(zip(fractions, f.samples)))
            for s, (ys, dys), chain_s, dys_offset in path:
                dys = chain_s(dys, dys_offset)
                interval = 0 if dt is None else min(int(s * durations[k] / dt), len(torques) - 1)
                for frame, minimum in self.held_frames(spec_mode, transition, self.spec):
                    ramp = self._ramp(frame, s, transition, previous_contact)
                    if ramp <= 0.0:
                        continue
                    margin = spec.clearance_of(mode, frame) * ramp if nominal else 0.0
                    h, dh = self.kinematics.height_gradient(frame, ys[:nq])
                    rows.family = (f"{where}: height of {frame} at {s:.1%} of the phase (m "
                                   f"above {minimum + margin:.3g})")
                    ineq.append(h - minimum - margin)
                    dineq.append(np.concatenate((dh, np.zeros(nq))) @ dys)
                self._held_limit_rows(mode, ys, dys, rows, where, f"{s:.1%} of the phase",
                                      margins=s > 0.0,          # a phase may start on a stop
                                      nominal=nominal)
                if nominal and self.joint_bounds[mode]:
                    self._joint_bound_rows(mode, ys, dys, rows, where, f"{s:.1%} of the phase")
                bounded = mode in self.law_torque_bounds
                if dyn.contact_frame is not None or bounded:
                    torque, dtorque = applied(interval, ys, dys, s * durations[k],
                                              s * np.eye(nz)[it[k]])
                if bounded:
                    self._law_torque_rows(mode, interval, torque, dtorque, rows, where,
                                          f"{s:.1%} of the phase")
                if dyn.contact_frame is not None:
                    lam, dlam = self.kinematics.reaction(dyn, ys, torque, dys, dtorque)
                    least = spec.min_normal_force if s > 0.0 or not nominal else max(
                        spec.min_normal_force, spec.entry_force * weight)
                    rows.family = (f"{where}: normal force of {dyn.contact_frame} at {s:.1%} "
                                   f"of the phase (N minus {least:.3g}, body weights)")
                    ineq.append((normal @ lam - least) / weight)
                    dineq.append(normal @ dlam / weight)
                    if nominal and spec.friction is not None:
                        cone_samples.append((lam, dlam))
            if cone_samples:
                rows.family = f"{where}: friction cone |T| <= {spec.friction:g} N (body weights)"
                self._friction_rows(cone_samples, rows)
            for j, (f, c, _) in enumerate(pieces[:-1]):      # segments join end to start
                for name, unit, gap in zip(self._state_names, self._state_units,
                                           (z[nodes[j]] - f.y) / y_unit):
                    rows.family = (f"{where}: continuity of {name} into segment {j + 2} of "
                                   f"{n_seg} ({unit})")
                    eq.append(gap)
                block = -c(f.dy, f.dy_offset)
                block[:, nodes[j]] += np.eye(ny)
                deq.extend(block / y_unit[:, None])
            flow, chain, _ = pieces[-1]
            y_end, dy_end = flow.y, chain(flow.dy, flow.dy_offset)
            self._held_limit_rows(mode, y_end, dy_end, rows, where, "the phase's end",
                                  nominal=nominal)
            if nominal and self.joint_bounds[mode]:
                self._joint_bound_rows(mode, y_end, dy_end, rows, where, "the phase's end")
            last = len(torques) - 1 if dt is None else min(
                int(np.floor(durations[k] / dt - 1e-12)) if durations[k] > dt else 0, len(torques) - 1)
            dt_end = np.eye(nz)[it[k]]
            torque_rate = None
            if law and transition.guard.depends_on_torque:
                torque_rate = law_torque_rate(
                    dyn, torques[last], y_end, durations[k], dy_end,
                    du_phase[last * n_motors:(last + 1) * n_motors], u[dyn.law_slice],
                    du_law, dt_end)
            torque, dtorque = applied(last, y_end, dy_end, durations[k], dt_end)
            if mode in self.law_torque_bounds:
                self._law_torque_rows(mode, last, torque, dtorque, rows, where, "the phase's end")
            rows.family = f"{where} -> {transition.target}: "
            self._guard_rows(dyn, transition, y_end, dy_end, torque, dtorque, rows, nominal,
                             torque_rate)
            q_plus, v_plus, r_y = reset_jacobian(sim, transition, y_end[:nq], y_end[nq:])
            y_plus, dy_plus = np.concatenate((q_plus, v_plus)), r_y @ dy_end
            if k < len(self.cycle) - 1:                    # phases join through their resets
                for name, unit, gap in zip(self._state_names, self._state_units,
                                           (z[iy[k]] - y_plus) / y_unit):
                    rows.family = f"{where}: continuity of {name} into {transition.target} ({unit})"
                    eq.append(gap)
                block = -dy_plus
                block[:, iy[k]] += np.eye(ny)
                deq.extend(block / y_unit[:, None])
            previous_contact = self._released(k)
        return works, y_plus, dy_plus

    def _law_work_rows(self, z, flow, chain, sl, where: str, rows, works) -> None:
        """Under a law: w >= W per interval and motor (J), W the work of
        :func:`law_phase_flow`, and the torque integral added to :attr:`law_squares`."""
        work = flow.work.ravel()
        works[sl] = work
        if self.uses_work:
            rows.family = f"{where}: work slack w >= W, the work under the control law (J)"
            dwork = chain(flow.dwork.reshape(len(work), -1))
            for j, w_col in enumerate(self.iw[sl]):
                row = -dwork[j]
                row[w_col] += 1.0
                rows.ineq.append(z[w_col] - work[j])
                rows.dineq.append(row)
        value, gradient = self.law_squares            # reset by _evaluate
        squares = flow.torque_squares.ravel()
        self.law_squares = (value + float(squares.sum()),
                            gradient + chain(flow.dtorque_squares.reshape(len(squares), -1)).sum(0))

    def _friction_fractions(self, dyn, torques, dt, duration, grid, samples) -> set:
        """Fractions to sample the friction cone at, from a dense grid of one stance: where
        N falls through the floor (linear interpolation between grid points; |T|/N is
        steepest there) and where |T| > mu N most above the floor."""
        nq, normal = dyn.nq, self.system.terrain.normal
        tangent = self.system.terrain.tangent
        forces = []
        for s, (ys, _) in zip(grid, samples):
            interval = 0 if dt is None else min(int(s * duration / dt), len(torques) - 1)
            torque = (torques[interval] if dyn.mode.law is None else
                      dyn.law_torques(torques[interval], ys[:nq], ys[nq:], s * duration)[0])
            forces.append(dyn.contact_force(ys[:nq], ys[nq:], dyn.motor_matrix @ torque))
        forces = np.array(forces)
        n_force, t_force = forces @ normal, forces @ tangent
        floor = FRICTION_FLOOR * n_force.max()
        out = set()
        for i in np.flatnonzero((n_force[:-1] >= floor) & (n_force[1:] < floor)):
            w = (n_force[i] - floor) / (n_force[i] - n_force[i + 1])
            out.add(round(grid[i] + w * (grid[i + 1] - grid[i]), 6))
        excess = np.where(n_force >= floor, np.abs(t_force) - self.spec.friction * n_force, -np.inf)
        if excess.max() > 0.0:
            out.add(round(grid[int(np.argmax(excess))], 6))
        return out

    def _friction_rows(self, samples, rows) -> None:
        """Friction cone |T| <= mu N at a stance's samples (lam, dlam), where it counts: the
        ratio of DESIGN.md section 2 is taken while N >= FRICTION_FLOOR N_max, so below
        N_c = FRICTION_FLOOR N_max (N_max the largest sampled N) the cone is relaxed by
        RELAX_WEIGHTS body weights ((N_c - N) / N_c)^2, smoothly (C1) to nothing at N_c.
        A take-off, where N falls to zero while T need not, keeps the gait feasible."""
        ineq, dineq = rows.ineq, rows.dineq
        system, mu = self.system, self.spec.friction
        normal, tangent = system.terrain.normal, system.terrain.tangent
        weight = system.robot.total_mass * system.gravity
        forces = [normal @ lam for lam, _ in samples]
        top = int(np.argmax(forces))
        floor, dfloor = FRICTION_FLOOR * forces[top], FRICTION_FLOOR * (normal @ samples[top][1])
        for (lam, dlam), force in zip(samples, forces):
            gap = max(0.0, (floor - force) / floor)
            dgap = ((dfloor - normal @ dlam) * floor - (floor - force) * dfloor) / floor ** 2 \
                if gap > 0.0 else 0.0
            for sign in (1.0, -1.0):
                cone = mu * normal - sign * tangent
                ineq.append(cone @ lam / weight + RELAX_WEIGHTS * gap ** 2)
                dineq.append(cone @ dlam / weight + 2.0 * RELAX_WEIGHTS * gap * dgap)

    def _law_torque_rows(self, mode, interval, torque, dtorque, rows, where, at) -> None:
        """|tau_m| <= bound under the law (:func:`law_torque_bounds`) at one point of the
        phase: the applied torques ``torque`` and their derivative ``dtorque``."""
        bound = self.law_torque_bounds[mode][interval]
        for m in np.flatnonzero(np.isfinite(bound)):
            rows.family = (f"{where}: torque of {self.system.motors[m]} under the law at {at} "
                           f"(N m, within +-{bound[m]:g})")
            for sign in (1.0, -1.0):
                rows.ineq.append(bound[m] - sign * torque[m])
                rows.dineq.append(-sign * dtorque[m])

    def _guard_rows(self, dyn, transition, y_end, dy_end, torque, du, rows, nominal,
                    torque_rate=None) -> None:
        """A phase ends on its guard, crossing it the right way (the guard's rows, given the
        torques' rate under a law when it reads them), its ``require_height`` frames above
        their heights, then each reset's rows (an impact only pushes and, on the nominal
        step, within ``impulse_friction``)."""
        nq = self.sim.nq
        context = rows.family
        if torque_rate is None:
            transition.guard.nlp_rows(self, dyn, y_end, dy_end, torque, du, rows)
        else:
            transition.guard.nlp_rows(self, dyn, y_end, dy_end, torque, du, rows,
                                      torque_rate=torque_rate)
        for frame, minimum in transition.require_height:
            h, dh = self.kinematics.height_gradient(frame, y_end[:nq])
            rows.family = f"{context}height of {frame} when the guard fires (m above {minimum:g})"
            rows.ineq.append(h - minimum - 1e-6)
            rows.dineq.append(np.concatenate((dh, np.zeros(nq))) @ dy_end)
        for reset in transition.resets:
            rows.family = context
            reset.nlp_rows(self, y_end, dy_end, rows, nominal=nominal)

    def refine_samples(self, z: np.ndarray, grid: int = 512) -> int:
        """Add sample fractions where a dense check of z breaks a path constraint.

        The sampled constraints can miss a foot dipping between samples (the event-driven
        re-simulation then sees an early touchdown or a scuff). This checks each phase on a
        ``grid``-point grid and adds the fraction of the deepest violation of each limited
        frame (a semi-infinite-programming exchange step) and, with a friction bound, the
        fractions of ``_friction_fractions``. A URDF joint stop
        (:meth:`HybridSystem.joint_stops_in`) that z passes, or with ``urdf_velocity`` a
        velocity limit, is held from then on at every sample, with its deepest fraction added.
        Returns how many fractions and limits were added.
        """
        durations = z[self.it]
        dense = tuple(np.linspace(0.0, 1.0, grid + 1)[1:-1])
        added, stops = set(), 0
        previous_contact = self.lifting_at_section
        for k, mode, y, dyn, torques, dt in self._phase_starts(z):
            spec_mode = self.system.modes[mode]
            transition = spec_mode.transitions[0]
            samples, grid, y_end = self._phase_samples(z, k, y, dyn, torques, dt, dense)
            if dyn.contact_frame is not None and self.spec.friction is not None:
                added |= self._friction_fractions(dyn, torques, dt, durations[k], grid,
                                                  samples)
            for frame, minimum in self.held_frames(spec_mode, transition, self.spec):
                worst = None
                for s, (ys, _) in zip(grid, samples):
                    margin = (self.spec.clearance_of(mode, frame)
                              * self._ramp(frame, s, transition, previous_contact))
                    slack = self.kinematics.height(frame, ys[:self.sim.nq]) - minimum - margin
                    if slack < 0 and (worst is None or slack < worst[0]):
                        worst = (slack, s)
                if worst is not None:
                    added.add(round(worst[1], 6))
            if mode in self.law_torque_bounds:
                added |= self._law_torque_fractions(mode, dyn, torques, dt, durations[k], grid,
                                                    samples)
            deepest, new = self._passed_stops(mode, samples, grid, y_end)
            added |= set(deepest)
            stops += new
            previous_contact = self._released(k)
        new = added - set(self.fractions)
        self.fractions = tuple(sorted(set(self.fractions) | new))
        self._cache_key = None
        return len(new) + stops

    def _law_torque_fractions(self, mode, dyn, torques, dt, duration, grid, samples) -> set:
        """The fraction of the phase's ``samples`` (at ``grid``) where the law's applied
        torque is furthest beyond its bound (:func:`law_torque_bounds`), if it is anywhere."""
        nq, bound = self.sim.nq, self.law_torque_bounds[mode]
        worst = None
        for s, (ys, _) in zip(grid, samples):
            interval = 0 if dt is None else min(int(s * duration / dt), len(torques) - 1)
            applied = dyn.law_torques(torques[interval], ys[:nq], ys[nq:], s * duration)[0]
            excess = float(np.max(np.abs(applied) - bound[interval]))
            if excess > 0.0 and (worst is None or excess > worst[0]):
                worst = (excess, s)
        return set() if worst is None else {round(worst[1], 6)}

    def _held_limit_rows(self, mode: str, y, dy, rows, where: str, at: str, *,
                         margins: bool = True, nominal: bool = True) -> None:
        """Rows of the limits the NLP holds in ``mode`` (:attr:`held_stops`) at the state y
        (derivative dy), each its margin inside (none with ``margins`` False). A stop_margin
        is the gait's own: a robust branch (not ``nominal``) holds the stops STOP_MARGIN
        inside."""
        branch = not nominal and self.spec.stop_margin is not None
        for joint, index, side, limit, margin in self.held_stops[mode]:
            inside = margin if margins else 0.0
            if branch and index < self.sim.nq:
                inside = min(inside, STOP_MARGIN)
            rows.family = (f"{where}: {joint} {inside:g} inside its URDF "
                           f"{'upper' if side > 0 else 'lower'} limit {limit:g} at {at} "
                           f"(rad, m, or their rates)")
            rows.ineq.append(side * (limit - y[index]) - inside)
            rows.dineq.append(-side * dy[index])

    def _joint_bound_rows(self, mode: str, y, dy, rows, where: str, at: str) -> None:
        """Rows of ``joint_bounds`` in ``mode`` at the state y (derivative dy): y - LO >= 0
        and HI - y >= 0 (rad or m)."""
        robot = self.system.robot
        for joint, index, lo, hi in self.joint_bounds[mode]:
            unit = "m" if robot.is_prismatic(joint) else "rad"
            for side, bound in ((-1.0, lo), (1.0, hi)):
                rows.family = (f"{where}: {joint} {'at most' if side > 0 else 'at least'} "
                               f"{bound:g} (joint bound, {'upper' if side > 0 else 'lower'}) "
                               f"at {at} ({unit})")
                rows.ineq.append(side * (bound - y[index]))
                rows.dineq.append(-side * dy[index])

    def _passed_stops(self, mode: str, samples, fractions, y_end) -> tuple[list[float], int]:
        """Hold each limit of ``mode`` (:meth:`_limits_in`) that the phase's ``samples`` (at
        ``fractions``) or its end state ``y_end`` come within its margin of or pass: (the
        fractions of their deepest passes inside the phase, how many were not held before)."""
        deepest, new = [], 0
        for stop in self._limits_in(mode):
            _, index, side, limit, margin = stop
            gaps = [side * (limit - ys[index]) - margin for ys, _ in samples]
            end = side * (limit - y_end[index]) - margin
            if min(gaps + [end]) < 0.0:
                if min(gaps) < end:                    # the end has its own row
                    deepest.append(round(fractions[int(np.argmin(gaps))], 6))
                if stop not in self.held_stops[mode]:
                    self.held_stops[mode] += (stop,)
                    new += 1
        return deepest, new

    def _limits_in(self, mode: str) -> tuple:
        """(name, index in y = [q, v], side, limit, margin) of what the NLP holds, margin
        inside, when a sample nears or passes it: the mode's URDF stops
        (:meth:`HybridSystem.joint_stops_in`, STOP_MARGIN) and, with ``urdf_velocity``, every
        joint's URDF velocity limit (both signs, SPEED_MARGIN of it; dq named d<joint>)."""
        margin = STOP_MARGIN if self.spec.stop_margin is None else self.spec.stop_margin
        limits = tuple(stop + (margin,) for stop in self.system.joint_stops_in(mode))
        if not self.spec.urdf_velocity:
            return limits
        robot, nq = self.system.robot, self.sim.nq
        speeds = []
        for joint in robot.joint_names:
            index, top = robot.coordinate(joint), robot.velocity_limit(joint)
            if np.isfinite(top):
                speeds += [(f"d{joint}", nq + index, 1, top, SPEED_MARGIN * top),
                           (f"d{joint}", nq + index, -1, -top, SPEED_MARGIN * top)]
        return limits + tuple(speeds)

    def _phase_starts(self, z: np.ndarray):
        """Each phase of z as (k, mode, start state y = [q, v], its dynamics with the contact
        anchored at the origin, its torques and interval dt): the section's full state for the
        first phase, z's phase starts for the others."""
        x, u, _, states, _ = self.unpack(z)
        q0, v0 = self.pmap.section_map.to_full(x)
        for k, mode in enumerate(self.cycle):
            y = np.concatenate((q0, v0)) if k == 0 else states[k - 1]
            dyn = self.sim.dynamics[mode]
            if dyn.contact_frame is not None:
                dyn.set_anchor(np.zeros(3))
            torques, dt = self.system.phase_torques(mode, u)
            dyn.apply_law_controls(u)
            yield k, mode, y, dyn, torques, dt

    def _hold_passed_stops(self, z: np.ndarray) -> None:
        """Hold the limits that z's phases pass or come within their margin of at the NLP's own
        samples (a guess)."""
        for k, mode, y, dyn, torques, dt in self._phase_starts(z):
            samples, fractions, y_end = self._phase_samples(z, k, y, dyn, torques, dt,
                                                            self.fractions)
            self._passed_stops(mode, samples, fractions, y_end)
        self._cache_key = None

    # -- pieces -----------------------------------------------------------------------
    @staticmethod
    def _segment_fractions(fractions, j: int, n_seg: int) -> tuple:
        """The phase ``fractions`` segment j of ``n_seg`` samples (all with one segment):
        those in [j / n_seg, (j + 1) / n_seg), the last segment's up to 1."""
        if n_seg == 1:
            return tuple(fractions)
        return tuple(s for s in fractions
                     if j <= s * n_seg and (s * n_seg < j + 1 or j == n_seg - 1))

    def _phase_samples(self, z, k: int, y, dyn, torques, dt, fractions):
        """Phase k of z's own step from y, sampled at the phase ``fractions`` segment by
        segment (each from its start in z): (samples (y_s, dy_s), their fractions, the end
        state)."""
        duration = z[self.it[k]]
        nodes = self.isegment[k]
        if not nodes:
            flow = (law_phase_flow if dyn.mode.law is not None else phase_flow)(
                dyn, y, torques, dt, duration, fractions=fractions)
            return list(flow.samples), list(fractions), flow.y
        n_seg, samples, where = len(nodes) + 1, [], []
        for j in range(n_seg):
            part = self._segment_fractions(fractions, j, n_seg)
            flow = phase_flow(dyn, y if j == 0 else z[nodes[j - 1]], torques, dt,
                              duration / n_seg, fractions=tuple(s * n_seg - j for s in part),
                              offset=j * duration / n_seg if j > 0 else None)
            samples += list(flow.samples)
            where += list(part)
        return samples, where, flow.y

    @staticmethod
    def held_frames(spec_mode, transition, spec=None) -> tuple[tuple[str, float], ...]:
        """(frame, least height) pairs the NLP holds at a mode's path samples (above the
        least height by the frame's clearance margin): the mode's ``min_height``, the landing
        frame of a touchdown guard, which must stay above the terrain until the guard (else
        the event-driven simulation sees an earlier touchdown) unless the guard has
        ``ahead_of`` (crossings elsewhere, foot scuffing, do not fire it), and each frame
        ``spec`` (GaitConstraints) gives a clearance in this mode, above the terrain: a
        declared clearance holds a foot the guard would let scuff."""
        frames = tuple(spec_mode.min_height)
        declared = () if spec is None else tuple(
            (frame, 0.0) for mode, frame, _ in spec.frame_clearances if mode == spec_mode.name)
        for frame, minimum in transition.guard.kept_above() + declared:
            if frame not in {f for f, _ in frames}:
                frames += ((frame, minimum),)
        return frames

    def _released(self, k: int) -> str | None:
        """The contact frame that phase k's transition lets go (None where it continues)."""
        transition = self.system.modes[self.cycle[k]].transitions[0]
        if contact_continues(self.system, self.cycle[k], transition):
            return None
        return self.system.modes[self.cycle[k]].contact

    @staticmethod
    def _ramp(frame, s, transition, previous_contact) -> float:
        """Share of the clearance margin at phase fraction s: a foot that has just left the
        ground (or is about to land) gets a margin growing like (s / RAMP)^3 over the first
        (last) RAMP of the phase, as a foot lifting from rest with finite jerk does."""
        ramp = 1.0
        if frame == previous_contact:
            ramp = min(ramp, s / RAMP)
        if frame == transition.guard.watched_frame:
            ramp = min(ramp, (1.0 - s) / RAMP)
        return max(0.0, ramp) ** 3

    def _anchor(self, q: np.ndarray, dq: np.ndarray):
        """Anchor position after the step (paper X, Y) and its derivative."""
        model, data = self.sim.model, self.sim.data
        fid = self.system.robot.frame_id(self.system.section.anchor)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[list(PLANE_AXES)]
        return to_plane(data.oMf[fid].translation).copy(), jac @ dq
