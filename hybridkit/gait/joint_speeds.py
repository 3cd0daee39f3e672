"""The joints' largest speeds over a gait's steps, against the URDF's velocity limits.

hybridkit's motors are ideal torque sources, as the paper's are: nothing holds a joint to its
URDF ``velocity``. ``gait check`` reports each joint's largest |dq| over the gait's steps and
flags those beyond that limit, so that a gait does not pass for one the URDF's robot could
run. The largest is taken at the recorded samples (the integrator's accepted steps) and
refined between the samples on either side of it (Brent's method on states integrated from
the sample, :func:`~hybridkit.simulation.trajectory.states_at`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..simulation.trajectory import Trajectory, states_at

__all__ = ["JointSpeed", "fastest_joints"]


@dataclass(frozen=True)
class JointSpeed:
    """``joint`` reached ``speed`` (rad/s or m/s) at ``time`` s in ``mode`` of step ``step``;
    ``limit`` is its URDF velocity limit (:meth:`Robot.velocity_limit`, inf: none)."""

    joint: str
    speed: float
    limit: float
    time: float
    mode: str
    step: int

    @property
    def beyond(self) -> bool:
        return self.speed > self.limit


def fastest_joints(traj: Trajectory) -> list[JointSpeed]:
    """Each joint's largest speed over ``traj``, in the robot's joint order."""
    system = traj.system
    robot = system.robot
    out = []
    for joint in robot.joint_names:
        index = robot.coordinate(joint)
        best = None                                   # (speed, step, segment, sample)
        for step in traj.steps:
            for seg in step.segments:
                speeds = np.abs(seg.v[:, index])
                i = int(np.argmax(speeds))
                if best is None or speeds[i] > best[0]:
                    best = (float(speeds[i]), step.k, seg, i)
        speed, k, seg, i = best
        time = float(seg.t[i])
        lo, hi = seg.t[max(i - 1, 0)], seg.t[min(i + 1, len(seg.t) - 1)]
        if hi > lo:
            def minus_speed(t):
                return -abs(float(states_at(system, seg, [t])[1][0][index]))
            refined = minimize_scalar(minus_speed, bounds=(lo, hi), method="bounded",
                                      options={"xatol": 1e-10})
            if -refined.fun > speed:
                speed, time = -float(refined.fun), float(refined.x)
        out.append(JointSpeed(joint, speed, robot.velocity_limit(joint), time, seg.mode, k))
    return out
