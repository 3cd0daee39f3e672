"""A gait guess from a nominal posture, a step length and a step duration (issue 29 item 2):
a start for ``gait solve --warm-start`` where random draws rarely complete a step (walkers).

The section posture is the nominal one (given joints; the others at
:func:`~hybridkit.map.starts.rest_posture`), its free joints adjusted (least change,
Gauss-Newton) so that the frames the step leaves on the ground
(:func:`~hybridkit.map.section_surface.grounded_frames`) are on it, ``step_length`` behind the
anchor along the terrain. A symmetric step ends in the relabelled posture, so the section
rates are the straight line to it over ``step_duration``, with the grounded foot leaving the
ground (:func:`~hybridkit.map.section_surface.onto_section_surface`), scaled to the asked
speed. Each
torque interval of a contact mode holds the posture the line passes at its middle against
gravity (least squares of G(q) = S tau + J_c^T lambda, the contact force free), clipped to the
motors' efforts; intervals of a mode without contact get no torque.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import SpecError
from ..map.poincare import PoincareMap
from ..map.section_surface import grounded_frames, onto_section_surface, relabelled
from ..map.starts import at_speed, rest_posture
from ..model.graph import HybridSystem
from ..model.terrain import PLANE_AXES

__all__ = ["posture_guess", "completing_guess", "TORQUE_SCALES", "RATE_SCALES"]

TORQUE_SCALES = (1.0, 1.2, 0.8, 1.4)
"""Scalings of the holding torques :func:`completing_guess` tries, in order."""
RATE_SCALES = (1.0, 0.7, 1.4)
"""Scalings of the section rates it tries, in order."""


def posture_guess(system: HybridSystem, posture: dict[str, float], step_duration: float, *,
                  step_length: float | None = None, speed: float | None = None):
    """(x, u) of a guess (see the module); ``posture`` maps section joints to angles (rad or
    m), ``step_duration`` (s) and ``step_length`` (m; for a graph whose step leaves a foot on
    the ground) shape it, ``speed`` (m/s, default the graph's) scales its rates."""
    pmap = PoincareMap(system)
    names = list(system.section.coordinates)
    unknown = [j for j in posture if j not in names]
    if unknown:
        raise SpecError(system.path, "--posture", f"{unknown[0]} is not a section coordinate; "
                        f"expected one of {', '.join(names)}")
    if not step_duration > 0:
        raise SpecError(system.path, "--step-duration", f"expected a duration > 0 s, got "
                        f"{step_duration:g}")
    k = len(names)
    q_sec = rest_posture(system)
    for joint, angle in posture.items():
        q_sec[names.index(joint)] = angle
    frames = grounded_frames(system)
    if step_length is not None:
        if not frames:
            raise SpecError(system.path, "--step-length", "this graph's step leaves no foot on "
                            "the ground at the section (a runner lands from flight); expected "
                            "no --step-length")
        free = [i for i, j in enumerate(names) if j not in posture]
        q_sec = _placed(pmap, q_sec, frames, step_length, free)
    x = np.concatenate((q_sec, np.zeros(k)))
    end = relabelled(pmap, x)                       # where a symmetric step ends
    x[k:] = (end[:k] - q_sec) / step_duration
    speed = system.gait.speed if speed is None else speed
    x = at_speed(pmap, x, speed)
    if frames:                      # the swing foot leaving the ground, then the speed again
        x = at_speed(pmap, onto_section_surface(pmap, x, frames).x, speed)
    return x, _holding_torques(pmap, x, end[:k], step_duration)


def _placed(pmap, q_sec, frames, step_length, free, iterations: int = 30) -> np.ndarray:
    """The section angles with the grounded frames on the ground, ``step_length`` behind the
    anchor, by least changes of the ``free`` ones."""
    section, kin = pmap.section_map, pmap.simulator.kinematics
    anchor = pmap.system.section.anchor
    k = len(q_sec)
    x = np.concatenate((q_sec, np.zeros(k)))
    if not free:
        raise SpecError(pmap.system.path, "--posture", "every section joint is given, so none "
                        "is left to place the feet a step length apart; leave some out")
    for _ in range(iterations):
        q, _ = section.to_full(x)
        dq_dx = section.tangent(x)[:len(q), :k]
        gaps, rows = [], []
        for frame in frames:
            h, dh = kin.height_gradient(frame, q)
            a, da = kin.ahead_gradient(anchor, frame, q)
            gaps += [h, a - step_length]
            rows += [dh @ dq_dx, da @ dq_dx]
        gaps = np.array(gaps)
        if np.max(np.abs(gaps)) <= 1e-12:
            break
        jac = np.array(rows)[:, free]
        x[free] -= np.linalg.lstsq(jac, gaps, rcond=None)[0]
    return x[:k]


def _holding_torques(pmap, x, q_end_sec, step_duration) -> np.ndarray:
    """Per control phase and interval, the least-squares torques that hold the posture at the
    interval's middle (along the straight line of the section angles) against gravity."""
    system, section = pmap.system, pmap.section_map
    model = system.robot.model
    data = model.createData()
    k = len(q_end_sec)
    motors = system.motor_matrix()                     # S, nv x n_motors
    efforts = system.control_efforts()
    u, start = [], 0.0
    for phase in system.phases:
        mode = system.modes[phase.mode]
        dt = step_duration if phase.dt is None else phase.dt
        for i in range(phase.intervals):
            if mode.contact is None:
                u.append(np.zeros(len(system.motors)))
                continue
            s = min((start + (i + 0.5) * dt) / step_duration, 1.0)
            q, _ = section.to_full(np.concatenate((x[:k] + s * (q_end_sec - x[:k]), np.zeros(k))))
            gravity = pin.computeGeneralizedGravity(model, data, q)
            frame = system.robot.frame_id(mode.contact)
            pin.computeJointJacobians(model, data, q)
            jac = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[list(PLANE_AXES)]
            unknowns = np.hstack((motors, jac.T))
            tau = np.linalg.lstsq(unknowns, gravity, rcond=None)[0][:len(system.motors)]
            u.append(tau)
        start += phase.intervals * dt if phase.dt is not None else step_duration
    u = np.concatenate(u + [np.zeros(len(system.law_parameters))])   # law offsets zero
    return np.clip(u, -efforts, efforts)


def completing_guess(system: HybridSystem, posture: dict[str, float], step_duration: float, *,
                     step_length: float | None = None, speed: float | None = None):
    """The first of :func:`posture_guess`'s guesses, its torques scaled by TORQUE_SCALES and
    its rates by RATE_SCALES (in that order), whose step completes: (x, u, the step's
    PoincareResult). ValueError listing why each failed when none does."""
    x0, u0 = posture_guess(system, posture, step_duration, step_length=step_length,
                           speed=speed)
    pmap = PoincareMap(system)
    k = len(x0) // 2
    efforts = system.control_efforts()
    failures = {}
    for rate in RATE_SCALES:
        for torque in TORQUE_SCALES:
            x = np.concatenate((x0[:k], rate * x0[k:]))
            u = np.clip(torque * u0, -efforts, efforts)
            result = pmap(x, u)
            if result.ok:
                return x, u, result
            failures[result.status.value] = failures.get(result.status.value, 0) + 1
    raise ValueError(f"no scaling of the guess completes a step ({len(RATE_SCALES)} rate x "
                     f"{len(TORQUE_SCALES)} torque scalings: " + ", ".join(
                         f"{s} {n}" for s, n in sorted(failures.items(), key=lambda kv: -kv[1]))
                     + "); change the posture, the step length or the step duration")
