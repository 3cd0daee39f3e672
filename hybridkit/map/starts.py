"""Random starts of a gait search: touchdown states and torques for which a step completes.

A cold ``gait solve`` (and the period-p Newton solve) begins from such a start; for a
passive walker the start is first followed along the map until it settles.
"""

from __future__ import annotations

import numpy as np

from ..errors import SimulationError
from ..model.graph import HybridSystem
from .poincare import PoincareMap

__all__ = ["SETTLED", "random_start"]

SETTLED = 1e-4
"""Relative distance to periodic, ||P(x) - x|| / ||x||, of a settled passive start."""
START_RATE = 12.0
"""Largest section rate of a random start (rad/s or m/s), unless the URDF's limit is lower."""
START_TORQUE = 60.0
"""Largest torque of a random start (N m or N), unless the motor's effort is lower."""


def random_start(pmap: PoincareMap, rng: np.random.Generator, speed: float | None,
                 tries: int = 4000, pool: int = 24, settle: int = 0):
    """A random touchdown state and torques for which one simulated step completes.

    Angles are drawn within 1 rad (or m) of :func:`rest_posture`, rates within START_RATE and
    torques within START_TORQUE, each capped by the robot's own limits (its URDF velocity
    limits and motor efforts): a small robot's draws stay within what it can do.

    Of the first ``pool`` such candidates (with the section speed within 60 % of the target)
    the one closest to periodic is returned: least ||P(x, u) - x|| / ||x|| plus the relative
    speed gap, a cheap screen that makes the first IPOPT stage start nearer a gait. With
    ``settle`` > 0 each candidate is first followed for up to that many steps of the map (a
    passive walker settles on its attracting cycle); one within ``SETTLED`` of periodic is
    returned at once.
    """
    system = pmap.system
    n = system.n_state
    k = n // 2
    rate = np.minimum(START_RATE, [system.robot.velocity_limit(joint)   # rad/s or m/s
                                   for joint in system.section.coordinates])
    torque = np.minimum(START_TORQUE, system.control_efforts())           # N m or N
    best, found = None, 0
    for _ in range(tries):
        x = np.concatenate((rng.uniform(-1.0, 1.0, k) + rest_posture(system),
                            rng.uniform(-rate, rate)))
        u = rng.uniform(-torque, torque)
        if speed is not None and abs(pmap.speed(x) - speed) > 0.6 * abs(speed):
            continue
        r = pmap(x, u)
        if not (r.ok and min(r.min_margin.values(), default=1.0) > 0.0):
            continue
        for _ in range(settle):
            r_next = pmap(r.x_next, u)
            if not (r_next.ok and min(r_next.min_margin.values(), default=1.0) > 0.0):
                break
            x, r = r.x_next, r_next
        score = np.linalg.norm(r.x_next - x) / np.linalg.norm(x)
        if speed is not None:
            score += abs(r.speed - speed) / abs(speed)
        if best is None or score < best[0]:
            best = (score, x, u)
        if settle and score <= SETTLED:
            break
        found += 1
        if found >= pool:
            break
    if best is None:
        raise SimulationError(f"{system.path}: no random start completed a step in {tries} tries")
    return best[1], best[2]


def rest_posture(system: HybridSystem) -> np.ndarray:
    """Mid-range joint angles: the rest angles of single-joint springs, else zero."""
    robot = system.robot
    posture = np.zeros(len(system.section.coordinates))
    for i, joint in enumerate(system.section.coordinates):
        j = robot.coordinate(joint)
        for spring in robot.springs:
            if np.count_nonzero(spring.coefficients) == 1 and spring.coefficients[j] != 0:
                posture[i] = spring.rest / spring.coefficients[j]
    return posture
