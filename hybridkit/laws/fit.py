"""References from a gait (issue 30): the Bezier references of a ``virtual_constraints``
or ``pd`` law fitted by least squares to a gait's own step in one mode, in a configuration
phase variable, so that HZD control (or a servo toward a smooth reference) can start from any
gait the NLP found.

    law = fit_virtual_constraints(system, x, u, "stance", {"hip_1": 1.0, "knee_1": 0.5}, 5)

gives the ``law:`` mapping of that mode (``phase`` from the step's own start and end values of
theta = c . q, one Bezier per motor coordinate), with ``kp`` and ``kd`` to be added, and the
largest gap of the fit (rad) over the step's samples. With ``servo={MOTOR: JOINT}`` only those
motors get a reference, each of its joint's coordinate (a ``pd`` law's ``joint:``). The phase
variable must be strictly monotone over the mode (a stance leg's absolute angle is, while the
robot walks forward).
"""

from __future__ import annotations

import numpy as np

from ..errors import SimulationError
from .bezier import bernstein

__all__ = ["fit_virtual_constraints"]


def fit_virtual_constraints(system, x: np.ndarray, u: np.ndarray, mode: str,
                            phase_coordinates: dict[str, float], degree: int,
                            decimals: int = 6,
                            servo: dict[str, str] | None = None) -> tuple[dict, float]:
    """(the law's ``phase`` and ``outputs`` mappings, the fit's largest gap in rad) for the
    motors of ``system`` (or, with ``servo``, those motors toward those joints' coordinates)
    over the first visit of ``mode`` in the step from (x, u); coefficients rounded to
    ``decimals`` (the gap is that of the rounded fit)."""
    from ..simulation.simulate import simulate

    if degree < 1:
        raise ValueError(f"degree: expected at least 1, got {degree}")
    for what, names in (("phase coordinate", phase_coordinates),
                        ("servoed joint", (servo or {}).values())):
        unknown = [j for j in names if j not in system.robot.joint_names]
        if unknown:
            raise ValueError(f"{what} '{unknown[0]}': expected a joint of "
                             f"{system.robot.name} ({', '.join(system.robot.joint_names)})")
    unknown = [m for m in servo or {} if m not in system.motors]
    if unknown:
        raise ValueError(f"servoing motor '{unknown[0]}': expected a motor of "
                         f"{system.robot.name} ({', '.join(system.motors)})")
    run = simulate(system, x, u, steps=1)
    if not run.status.ok:
        raise SimulationError(f"the gait's step fails ({run.message}): nothing to fit")
    segment = next((s for s in run.segments if s.mode == mode), None)
    if segment is None:
        raise ValueError(f"mode '{mode}': the step has no such mode "
                         f"({', '.join(s.mode for s in run.segments)})")
    c = np.zeros(system.robot.nv)
    for joint, weight in phase_coordinates.items():
        c[system.robot.coordinate(joint)] += weight
    theta = segment.q @ c
    keep = np.concatenate(([True], np.diff(segment.t) > 0))      # repeated interval samples
    theta, q = theta[keep], segment.q[keep]
    steps = np.diff(theta)
    if not (np.all(steps > 0) or np.all(steps < 0)):
        raise ValueError(f"the phase variable {phase_coordinates} is not monotone over mode "
                         f"'{mode}' ({theta.min():.4g} to {theta.max():.4g}, turning back); "
                         "expected a quantity that only grows or only falls over the step")
    start, end = round(float(theta[0]), decimals), round(float(theta[-1]), decimals)
    if start == end:
        raise ValueError(f"the phase variable {phase_coordinates} moves less than "
                         f"1e-{decimals} over mode '{mode}'; expected one that sweeps the step")
    s = (theta - start) / (end - start)
    basis = np.array([bernstein(degree, si) for si in s])
    if servo:
        motors = list(servo)
        targets = q[:, [system.robot.coordinate(servo[m]) for m in motors]]
    else:
        motors, targets = list(system.motors), q @ system.motor_matrix()
    alpha = np.round(np.linalg.lstsq(basis, targets, rcond=None)[0].T, decimals)
    gap = float(np.abs(basis @ alpha.T - targets).max())
    phase = {"coordinates": {j: float(w) for j, w in phase_coordinates.items()},
             "start": start, "end": end}
    outputs = {motor: {"bezier": [float(a) for a in row]} for motor, row in zip(motors, alpha)}
    return {"phase": phase, "outputs": outputs}, gap
