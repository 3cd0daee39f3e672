"""Whether a gait meets the constraints its file records (issue 28: a written gait meets
every constraint it records).

The gait (x, u) is re-simulated by the event-driven simulator; the durations, phase starts
and work of that simulation make a point of the gait's own NLP
(:class:`~hybridkit.gait.shooting.MultipleShooting` under the recorded
:class:`~hybridkit.gait.shooting.GaitConstraints`), whose every row and bound is then read
in its own units: phase durations (s), torques (N m), clearances (m), normal forces and
impulses, impact speeds, lift-off accelerations, the speed at the section, the COT bound.
Between the samples: the friction ratio (DESIGN.md section 2) and, with ``urdf_velocity``,
each joint's largest speed. The URDF stops are the simulator's: a step that passes one fails.
The robustness branches (``robust_perturb``) are the robust rounds' own check, not this one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationError
from ..laws.nominal import only_nominal_laws, without_laws
from ..map.poincare import PoincareMap
from ..simulation.trajectory import law_torques_along, simulate_steps
from .joint_speeds import fastest_joints
from .metrics import friction_ratios
from .shooting import GaitConstraints, MultipleShooting, law_torque_bounds

__all__ = ["newton_reason", "solved_by_newton", "Violation", "constraint_violations",
           "bound_violations", "between_samples_violations", "ROW_TOLERANCE",
           "PERIODIC_RESIDUAL"]

ROW_TOLERANCE = 1e-6
"""How far (in a row's own units: s, N m, m, N, ...) a confirmed gait may be beyond a
constraint; IPOPT holds them to 1e-10 and Newton's polish moves a gait by about 1e-8."""
PERIODIC_RESIDUAL = 1e-8
"""||P(x, u) - x|| of a gait (DESIGN.md section 3: shipped gaits re-simulate within it)."""
FRICTION_TOLERANCE = 1e-3
"""The friction ratio between path samples may exceed the bound by this much (the NLP holds
the cone at its samples; hybridkit.gait.solve uses the same)."""
TORQUE_TOLERANCE = 1e-3
"""N m: a torque the motors apply under a law may exceed its bound by this much between the
NLP's samples (it holds the bound there and at the deepest point of a 512-point grid)."""


@dataclass(frozen=True)
class Violation:
    """One constraint a gait does not meet: what (with its units) and by how much."""

    constraint: str
    amount: float

    def __str__(self) -> str:
        return f"{self.constraint}: beyond by {self.amount:.3g}"


def newton_reason(period: int, newton: bool = False) -> str | None:
    """Why ``gait solve`` finds a gait by Newton's method on the map, which holds the
    periodicity and the speed only, rather than by the NLP: ``--period P`` > 1, or
    ``--newton`` asked (a law's own orbit); None when the NLP solves it (a law on the orbit
    included: :class:`~hybridkit.gait.shooting.MultipleShooting` integrates it)."""
    if period > 1:
        return f"--period {period}"
    return "--newton" if newton else None


def solved_by_newton(gait) -> bool:
    """Whether a gait file was found by Newton's method on the map (its provenance's solver):
    it records, and is checked for, its periodicity and speed only."""
    return str(gait.data.get("provenance", {}).get("solver", "")).startswith("Newton's method")


def constraint_violations(pmap: PoincareMap, x, u, constraints: GaitConstraints,
                          period: int = 1, newton: bool = False) -> list[Violation]:
    """The constraints of ``constraints`` that the gait (x, u) does not meet, worst first
    (an empty list: it meets them all). Newton's method's gaits (:func:`newton_reason`:
    ``period`` > 1 or ``newton``) record and are checked for their periodicity and speed
    only."""
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    if newton_reason(period, newton):
        return _periodic_violations(pmap, x, u, constraints.speed, period)
    result = pmap(x, u)
    if not result.ok:
        return [Violation(f"the step re-simulates ({result.message})", np.inf)]
    found = []
    residual = float(np.linalg.norm(result.x_next - x))
    if residual > PERIODIC_RESIDUAL:
        found.append(Violation(f"periodicity ||P(x, u) - x|| at most {PERIODIC_RESIDUAL:g}",
                               residual - PERIODIC_RESIDUAL))
    nominal = replace(constraints, robust_perturb=0.0)
    # the NLP's rows on the step as simulated; laws toward the nominal step add nothing on
    # it (its periodicity under them is checked above), so the rows are the law-free NLP's
    shooting = MultipleShooting(_orbit_map(pmap), nominal)
    try:
        z = shooting.initial_guess(x, u)
        e = shooting.evaluate(z)
    except SimulationError as exc:
        return [Violation(f"the step re-simulates ({exc})", np.inf)]
    found += bound_violations(shooting, z)
    found += [Violation(label, abs(g)) for label, g in zip(e["in_labels"], e["g_in"])
              if not g >= -ROW_TOLERANCE]
    found += [Violation(label, abs(g)) for label, g in zip(e["eq_labels"], e["g_eq"])
              if not abs(g) <= ROW_TOLERANCE and not label.startswith("periodicity")]
    found += between_samples_violations(pmap, x, u, constraints)
    return sorted(found, key=lambda v: -v.amount)


def _orbit_map(pmap: PoincareMap) -> PoincareMap:
    """``pmap``, or the law-free map of its system when every law follows the nominal step."""
    if only_nominal_laws(pmap.system):
        return PoincareMap(without_laws(pmap.system), pmap.simulator.tolerances)
    return pmap


def between_samples_violations(pmap: PoincareMap, x, u,
                               constraints: GaitConstraints) -> list[Violation]:
    """What the NLP holds at its samples only, checked on the re-simulated step between
    them: the friction ratio (to FRICTION_TOLERANCE), under a control law the torques the
    motors apply against a ``max_torque`` (or ``motor_max_torques``) below the URDF effort
    (to TORQUE_TOLERANCE, on a 1 ms grid), and, with ``urdf_velocity``, each joint's largest
    speed against its URDF limit."""
    system = pmap.system
    bounds = law_torque_bounds(system, system.control_efforts(
        constraints.max_torque, motor_max_torques=constraints.motor_max_torques))
    steps = (simulate_steps(system, x, [u]) if bounds or constraints.urdf_velocity
             else None)                                 # one re-simulation for both checks
    found = _law_torque_violations(system, steps, bounds) if bounds else []
    if constraints.friction is not None:
        ratio = friction_ratios(pmap, x, u)[0]
        if ratio > constraints.friction + FRICTION_TOLERANCE:
            found.append(Violation(f"friction ratio |T|/N at most {constraints.friction:g}",
                                   ratio - constraints.friction))
    if constraints.urdf_velocity:
        for s in fastest_joints(steps):
            if s.beyond:
                found.append(Violation(f"speed of {s.joint} within its URDF velocity limit "
                                       f"{s.limit:g} (rad/s or m/s)", s.speed - s.limit))
    return found


def _law_torque_violations(system, steps, bounds) -> list[Violation]:
    """Each law mode's largest applied torque beyond its bound (:func:`law_torque_bounds`),
    per motor, on the re-simulated ``steps``
    (:func:`~hybridkit.simulation.trajectory.law_torques_along`)."""
    found = []
    for step in steps.steps:
        for segment in step.segments:
            if segment.mode not in bounds:
                continue
            bound = bounds[segment.mode].min(axis=0)
            excess = np.abs(law_torques_along(system, segment)[1]).max(axis=0) - bound
            for m in np.flatnonzero(np.isfinite(bound) & (excess > TORQUE_TOLERANCE)):
                found.append(Violation(f"torque of {system.motors[m]} under the law of "
                                       f"{segment.mode} within +-{bound[m]:g} N m",
                                       float(excess[m])))
    return found


def bound_violations(shooting: MultipleShooting, z: np.ndarray) -> list[Violation]:
    """The NLP's bounds that z is outside, worst first: phase durations (s) and torques (N m)."""
    lb, ub = shooting.bounds()
    names = ([f"duration of {mode} (s)" for mode in shooting.cycle], shooting.it)
    torques = ([f"torque of {name} (N m)" for name in shooting.control_names], shooting.iu)
    found = []
    for labels, index in (names, torques):
        for label, i in zip(labels, index):
            low, high = lb[i] - ROW_TOLERANCE, ub[i] + ROW_TOLERANCE
            if not low <= z[i] <= high:
                side, bound = ("at least", lb[i]) if z[i] < low else ("at most", ub[i])
                found.append(Violation(f"{label} {side} {bound:g}, is {z[i]:.6g}",
                                       abs(z[i] - bound)))
    return sorted(found, key=lambda v: -v.amount)


def _periodic_violations(pmap, x, u, speed, period) -> list[Violation]:
    """Periodicity of the ``period``-step map and the section speed."""
    from ..map.periodic import step_controls

    found, x_end = [], x
    for k, row in enumerate(step_controls(pmap, u, period)):
        r = pmap(x_end, row)
        if not r.ok:
            return [Violation(f"step {k + 1} of the period re-simulates ({r.message})", np.inf)]
        x_end = r.x_next
    residual = float(np.linalg.norm(x_end - x))
    if residual > PERIODIC_RESIDUAL:
        found.append(Violation(f"periodicity of the {period}-step map at most "
                               f"{PERIODIC_RESIDUAL:g}", residual - PERIODIC_RESIDUAL))
    if speed is not None:
        actual = pmap.speed(x)
        if abs(actual - speed) > ROW_TOLERANCE:
            found.append(Violation(f"speed at the section {speed:g} m/s, is {actual:.6g}",
                                   abs(actual - speed)))
    return found
