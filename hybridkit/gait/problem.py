"""The gait problem a graph declares (issue 29 item 1): joint bounds per mode, a margin from
every URDF stop, step length and duration bounds, and the objective.

The settings are fields of :class:`~hybridkit.gait.shooting.GaitConstraints` (and of a
graph's ``gait:`` block, :class:`~hybridkit.model.graph.GaitDefaults`); this module holds
what they may be (:func:`check_problem_settings`, whatever the robot), how they are checked
against a robot and its step (:func:`check_joint_bounds`, :func:`check_stop_margin`), the
objectives (:data:`OBJECTIVES`) and the time each torque interval is active
(:func:`active_times`), which the integrated-torque objective weighs. NumPy only: the graph
reader checks a ``gait:`` block with it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OBJECTIVES", "PROBLEM_SETTINGS", "STEP_BOUNDS", "active_times",
           "check_joint_bounds", "check_problem_settings", "check_stop_margin",
           "declared_problem", "objective_label"]


def _is_number(value) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and bool(np.isfinite(value)))


OBJECTIVES = {"cot": "cost of transport (eq. 15)",
              "torque": "integrated squared torque per distance, sum tau^2 dt / step length "
                        "(N^2 m s)",
              "weighted": "COT_W * cost of transport + TORQUE_W * integrated squared torque "
                          "per distance"}
"""The objectives a gait solve minimises (``GaitConstraints.objective``), with their labels."""


STEP_BOUNDS = ("min_step_length", "max_step_length", "min_step_duration", "max_step_duration")
"""The step's length (m) and duration (s) bounds of GaitConstraints."""


PROBLEM_SETTINGS = STEP_BOUNDS + ("joint_bounds", "stop_margin", "objective",
                                  "objective_weights", "regularise")
"""The GaitConstraints fields of a declared gait problem (issue 29)."""


def check_problem_settings(values: dict, prefix: str) -> None:
    """The declared problem's settings (``values``: PROBLEM_SETTINGS -> value) as they must
    be, whatever the robot: ValueError naming ``prefix`` + the setting otherwise. Joint bounds
    are (mode, joint, LO, HI) with LO < HI (their modes and joints:
    :func:`check_joint_bounds`); a stop margin, step lengths and durations are positive, each
    least below its largest; the objective is one of OBJECTIVES, its two weights (COT_W,
    TORQUE_W) non-negative, not both zero, given with ``weighted`` only; ``regularise`` is
    positive."""
    for name in STEP_BOUNDS + ("stop_margin", "regularise"):
        value = values.get(name)
        if value is not None and not (_is_number(value) and value > 0):
            raise ValueError(f"{prefix}{name}: expected a positive number, got {value!r}")
    for least, most in (STEP_BOUNDS[:2], STEP_BOUNDS[2:]):
        low, high = values.get(least), values.get(most)
        if low is not None and high is not None and not low < high:
            raise ValueError(f"{prefix}{most}: expected more than {least} ({low:g}), got "
                             f"{high:g}")
    objective = values.get("objective", "cot")
    if not isinstance(objective, str) or objective not in OBJECTIVES:
        raise ValueError(f"{prefix}objective: expected one of {', '.join(OBJECTIVES)}, got "
                         f"{objective!r}")
    weights = values.get("objective_weights")
    if weights is not None:
        if not (isinstance(weights, (list, tuple)) and len(weights) == 2
                and all(_is_number(w) and w >= 0 for w in weights) and any(weights)):
            raise ValueError(f"{prefix}objective_weights: expected two non-negative numbers "
                             f"COT_W, TORQUE_W, not both zero, got {weights!r}")
        if objective != "weighted":
            raise ValueError(f"{prefix}objective_weights: they weigh the 'weighted' objective; "
                             f"expected the objective weighted with them, got {objective!r}")
    elif objective == "weighted":
        raise ValueError(f"{prefix}objective: 'weighted' needs its two weights COT_W, "
                         f"TORQUE_W (objective_weights, --objective-weights)")
    for entry in values.get("joint_bounds") or ():
        if not (isinstance(entry, (list, tuple)) and len(entry) == 4
                and all(isinstance(n, str) and n for n in entry[:2])
                and all(_is_number(v) for v in entry[2:])):
            raise ValueError(f"{prefix}joint_bounds: expected (mode, joint, LO, HI) entries, "
                             f"got {entry!r}")
        mode, joint, lo, hi = entry
        if not lo < hi:
            raise ValueError(f"{prefix}joint_bounds: {mode}:{joint}={lo:g},{hi:g}: expected "
                             f"LO < HI")


def check_joint_bounds(system, quads) -> None:
    """Each (mode, joint, lo, hi) names a mode of the step's cycle and a joint of the robot
    that the mode leaves free, once, with lo < hi within the joint's URDF stops; ValueError
    otherwise (the message names MODE:JOINT)."""
    cycle, robot = system.step_cycle(), system.robot
    seen = set()
    for mode, joint, lo, hi in quads:
        if mode not in cycle:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(cycle)}")
        if joint not in robot.joint_names:
            raise ValueError(f"{mode}:{joint}: unknown joint {joint!r}; expected one of "
                             f"{', '.join(robot.joint_names)}")
        unit = "m" if robot.is_prismatic(joint) else "rad"
        locked = {j: value for j, value, _ in system.modes[mode].locked}
        if joint in locked:
            raise ValueError(f"{mode}:{joint}: {mode} locks {joint} at {locked[joint]:g} {unit}; "
                             f"expected a joint the mode leaves free")
        if (mode, joint) in seen:
            raise ValueError(f"{mode}:{joint} given twice")
        seen.add((mode, joint))
        if not lo < hi:
            raise ValueError(f"{mode}:{joint}={lo:g},{hi:g}: expected LO < HI")
        stops = {side: limit for j, _, side, limit in robot.joint_stops() if j == joint}
        lower, upper = stops.get(-1, -np.inf), stops.get(1, np.inf)
        if not lower <= lo < hi <= upper:
            raise ValueError(f"{mode}:{joint}={lo:g},{hi:g}: expected a range within the URDF "
                             f"stops of {joint}, [{lower:g}, {upper:g}] {unit}")


def check_stop_margin(system, margin) -> None:
    """A ``stop_margin`` that leaves room between each joint's two URDF stops (the margin
    inside each: twice it below their distance); ValueError otherwise."""
    if margin is None:
        return
    robot = system.robot
    stops = {}
    for joint, _, side, limit in robot.joint_stops():
        stops.setdefault(joint, {})[side] = limit
    for joint, pair in stops.items():
        if len(pair) == 2 and not 2.0 * margin < pair[1] - pair[-1]:
            unit = "m" if robot.is_prismatic(joint) else "rad"
            raise ValueError(f"{margin:g} {unit}: expected less than half the distance between "
                             f"the URDF stops of {joint}, [{pair[-1]:g}, {pair[1]:g}] {unit}")


def active_times(intervals: int, dt: float | None, duration: float):
    """(time each torque interval of a phase of ``duration`` s is active, its derivative in
    the duration): interval i from i dt to (i + 1) dt, cut at the phase's end, the last one
    holding until it (one interval without dt: the whole phase)."""
    if dt is None:
        return np.array([duration]), np.ones(1)
    starts = dt * np.arange(intervals)
    ends = np.append(starts[1:], np.inf)
    active = np.clip(duration - starts, 0.0, ends - starts)
    dactive = ((duration > starts) & (duration < ends)).astype(float)
    return active, dactive



def objective_label(objective: str = "cot", weights=None, regularise=None) -> str:
    """The objective in words, as a gait file's provenance labels it, e.g. 'cost of transport
    (eq. 15) + 1e-06 ||u||^2 / n_u'."""
    label = OBJECTIVES[objective]
    if objective == "weighted":
        label = (f"{weights[0]:g} * cost of transport + {weights[1]:g} * integrated squared "
                 f"torque per distance")
    return label + (f" + {regularise:g} ||u||^2 / n_u" if regularise is not None else "")


def declared_problem(declared, **given) -> dict:
    """The problem's GaitConstraints fields (PROBLEM_SETTINGS) of a graph's ``gait:`` block
    ``declared`` (:class:`~hybridkit.model.graph.GaitDefaults`) with those ``given`` (by
    field; None or empty: not given) in their place, as ``gait solve``'s options do: a given
    joint bound replaces the graph's bound of that mode and joint (the others stay), the
    graph's objective weights are dropped with another objective than ``weighted``. Not
    checked (:func:`check_problem_settings`, :func:`check_joint_bounds`)."""
    unknown = set(given) - set(PROBLEM_SETTINGS)
    if unknown:
        raise TypeError(f"declared_problem: unknown settings {', '.join(sorted(unknown))}")
    out = {name: getattr(declared, name) for name in PROBLEM_SETTINGS}
    for name, value in given.items():
        if name != "joint_bounds" and value is not None:
            out[name] = value
    replaced = {(mode, joint) for mode, joint, _, _ in given.get("joint_bounds") or ()}
    out["joint_bounds"] = tuple(b for b in declared.joint_bounds if b[:2] not in replaced) \
        + tuple(given.get("joint_bounds") or ())
    if given.get("objective") is not None and given.get("objective_weights") is None \
            and out["objective"] != "weighted":
        out["objective_weights"] = None
    return out
