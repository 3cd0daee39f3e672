"""Random starts of a gait search: touchdown states and torques for which a step completes.

A cold ``gait solve`` (and the period-p Newton solve) begins from such a start; for a
passive walker the start is first followed along the map until it settles.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..errors import SimulationError
from ..model.graph import HybridSystem
from .poincare import PoincareMap
from .section_surface import (behind_anchor, grounded_frames, onto_section_surface,
                              relabelled)

__all__ = ["SETTLED", "random_start", "at_speed"]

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
    limits and motor efforts): a small robot's draws stay within what it can do. Each draw is
    put on the section's surface (:func:`~hybridkit.map.section_surface.onto_section_surface`:
    a walker's swing foot on the ground, leaving it, its rates first scaled to the asked
    speed, which is linear in them). When no draw completes a step, the
    SimulationError breaks the failures down by status and says what to change.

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
    torque[system.n_torque_controls:] = 0.0       # law parameters start at the graph's values
    best, found = None, 0
    failures = Counter()
    frames = grounded_frames(system)
    for _ in range(tries):
        x = np.concatenate((rng.uniform(-1.0, 1.0, k) + rest_posture(system),
                            rng.uniform(-rate, rate)))
        u = rng.uniform(-torque, torque)
        if frames:                 # the rates scaled to the speed, then the foot leaving
            x = onto_section_surface(pmap, at_speed(pmap, x, speed, cap=10.0), frames).x
            if not behind_anchor(pmap, x, frames):   # the legs the other way round
                x = onto_section_surface(pmap, at_speed(pmap, relabelled(pmap, x), speed,
                                                        cap=10.0), frames).x
            if not behind_anchor(pmap, x, frames):
                failures["swing_foot_ahead"] += 1
                continue
        if speed is not None and abs(pmap.speed(x) - speed) > 0.6 * abs(speed):
            failures["speed"] += 1
            continue
        r = pmap(x, u)
        if not (r.ok and min(r.min_margin.values(), default=1.0) > 0.0):
            failures[r.status.value if not r.ok else "margin"] += 1
            if not r.ok:
                failures.update([f"{r.status.value}:{r.message}"])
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
        raise SimulationError(f"{system.path}: no random start completed a step in {tries} "
                              f"tries: {failure_breakdown(failures, tries)}")
    return best[1], best[2]


def at_speed(pmap: PoincareMap, x: np.ndarray, speed: float | None,
             cap: float | None = None) -> np.ndarray:
    """x with its rates scaled so that the section speed (linear in them) is ``speed``: by at
    most ``cap`` times up or down when given; unchanged without a speed or where x moves the
    other way."""
    if speed is None:
        return x
    now = pmap.speed(x)
    if not now * speed > 0:
        return x
    factor = speed / now
    if cap is not None:
        factor = min(max(factor, 1.0 / cap), cap)
    k = len(x) // 2
    return np.concatenate((x[:k], x[k:] * factor))


GUESS = "start from a guess (hybridkit.gait.guess.posture_guess)"
ADVICE = {
    "speed": "the draws' section speed is more than 60 % from the asked speed: change --speed "
             "(or the graph's gait.speed)",
    "joint_range": f"the draws pass a joint's URDF stop: {GUESS}, or widen the stop",
    "height_limit": f"a frame falls below its min_height (a fall or a scuff): lower the mode's "
                    f"min_height, or {GUESS}",
    "timeout": f"no guard fires within a mode's max_duration: raise it, or {GUESS}",
    "no_contact_force": f"the stance foot is not pressed on the ground at the section: {GUESS}",
    "swing_foot_ahead": f"the draws' grounded foot is ahead of the anchor, not behind it as the "
                        f"touchdown left it: {GUESS}",
    "margin": "steps complete but a frame touches its least height: lower min_height",
}
"""What to change when most random draws fail with this status."""


def failure_breakdown(failures: Counter, tries: int) -> str:
    """'joint_range 55 %, height_limit 39 %, ...; most: <message>; <advice>' of a failed draw."""
    statuses = {s: n for s, n in failures.items() if ":" not in s}
    parts = [f"{s} {100 * n / tries:.0f} %" for s, n in sorted(statuses.items(),
                                                              key=lambda kv: -kv[1])]
    if not statuses:
        return "no draw was simulated"
    top = max(statuses, key=statuses.get)
    examples = [(n, s.partition(":")[2]) for s, n in failures.items() if s.startswith(top + ":")]
    example = f" (most often: {max(examples)[1]})" if examples else ""
    return ", ".join(parts) + example + "; " + ADVICE.get(top, GUESS)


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
