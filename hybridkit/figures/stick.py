"""Stick diagram of one running step (paper Figures 2 and 9a).

Snapshots of the legs every 10 ms from the section (just after touchdown) to the next
touchdown, the centre-of-mass path (red in flight) and the terrain line at the gait's slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from ..terrain import to_plane
from ..trajectory import Trajectory, dense_samples, states_at, trajectory_of
from .output import new_axes

__all__ = ["STICK_FRAMES", "StickData", "stick_data", "stick_diagram"]

STICK_FRAMES = ("foot_1", "knee_1", "hip", "knee_2", "foot_2")
"""Frames of the paper's points A (stance foot), B, H (hip), C, D (swing foot) in a step."""

COM_SAMPLE = 0.001
"""Spacing (s) of the centre-of-mass path samples."""


@dataclass(frozen=True)
class StickData:
    """What a stick diagram shows (paper X, Y in m; times in s).

    ``points[i]`` (5, 2) are A, B, H, C, D at ``times[i]``; ``modes[i]`` the mode then.
    ``com`` (m, 2) is the centre-of-mass path at ``com_times``; ``com_airborne`` is True where
    no foot is in contact (an event instant appears once in each of the two modes).
    """

    k: int
    times: np.ndarray
    modes: tuple[str, ...]
    points: np.ndarray
    com_times: np.ndarray
    com: np.ndarray
    com_airborne: np.ndarray
    slope_deg: float


def stick_data(source, *, step: int = 0, interval: float = 0.01) -> StickData:
    """Snapshots of step ``step`` of a gait (re-simulated from x*) or a run, every ``interval`` s.

    Raises ValueError for a negative ``step``, :class:`~hybridkit.errors.SimulationError`
    when the simulation ends before step ``step`` has samples (a run with fewer steps, a
    step that fails at once).
    """
    if step < 0:
        raise ValueError(f"step: expected a non-negative step number, got {step}")
    traj = trajectory_of(source, steps=None if isinstance(source, Trajectory) else step + 1)
    if step >= len(traj.steps):
        raise SimulationError(f"step {step}: the trajectory has steps 0..{len(traj.steps) - 1}"
                              + (f" ({traj.message})" if traj.message else ""))
    st = traj.steps[step]
    if not st.segments:
        raise SimulationError(f"step {step} failed before it started: {st.message}")
    system = traj.system
    robot = system.robot
    data = robot.model.createData()
    ids = [robot.frame_id(f) for f in STICK_FRAMES]

    def geometry(q):
        pin.framesForwardKinematics(robot.model, data, q)
        return ([to_plane(data.oMf[i].translation) for i in ids],
                to_plane(pin.centerOfMass(robot.model, data, q)))

    times = st.t0 + interval * np.arange(int(np.floor((st.t_end - st.t0) / interval + 1e-9)) + 1)
    owner = np.array([next(j for j, seg in enumerate(st.segments) if t <= seg.t[-1] + 1e-12)
                      for t in times])                 # an event instant goes to the earlier mode
    modes, points, com_times, com, com_airborne = [], [], [], [], []
    for j, seg in enumerate(st.segments):
        if np.any(owner == j):
            for q in states_at(system, seg, times[owner == j])[0]:
                points.append(geometry(q)[0])
                modes.append(seg.mode)
        t, qs, _ = dense_samples(system, seg, COM_SAMPLE)
        com_times.append(t)
        com += [geometry(q)[1] for q in qs]
        com_airborne += [system.modes[seg.mode].contact is None] * len(t)
    return StickData(st.k, times, tuple(modes), np.array(points), np.concatenate(com_times),
                     np.array(com), np.array(com_airborne), system.terrain.slope_deg)


def stick_diagram(source, ax=None, *, step: int = 0, interval: float = 0.01):
    """Draw :func:`stick_data` on ``ax`` (new figure if None); returns the axes.

    Lines carry gids: ``stance-leg`` (A-B-H), ``swing-leg`` (H-C-D), ``com-stance``,
    ``com-flight`` and ``terrain``.
    """
    d = source if isinstance(source, StickData) else stick_data(source, step=step,
                                                                   interval=interval)
    ax = new_axes(ax, figsize=(8.0, 3.6))
    for i, pts in enumerate(d.points):
        ax.plot(pts[:3, 0], pts[:3, 1], "-", color="black", lw=1.0, gid="stance-leg",
                marker="o", ms=2.0, label="stance leg A-B-H" if i == 0 else None)
        ax.plot(pts[2:, 0], pts[2:, 1], "-", color="tab:blue", lw=1.0, gid="swing-leg",
                label="swing leg H-C-D" if i == 0 else None)
    edges = np.flatnonzero(np.diff(d.com_airborne.astype(int))) + 1
    for run in np.split(np.arange(len(d.com)), edges):
        airborne = bool(d.com_airborne[run[0]])
        gid = "com-flight" if airborne else "com-stance"
        ax.plot(d.com[run, 0], d.com[run, 1], color="red" if airborne else "tab:green", lw=1.5,
                gid=gid, label=None if gid in {ln.get_gid() for ln in ax.lines} else
                f"centre of mass ({'flight' if airborne else 'stance'})")
    xs = np.concatenate((d.points[..., 0].ravel(), d.com[:, 0]))
    x_line = np.array([xs.min() - 0.15, xs.max() + 0.15])
    ax.plot(x_line, x_line * np.tan(np.deg2rad(d.slope_deg)), color="saddlebrown", lw=2.0,
            gid="terrain", label=f"terrain ({d.slope_deg:g} deg)")
    ax.set_aspect("equal")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    spacing = np.diff(d.times).mean() * 1e3 if len(d.times) > 1 else 0.0
    ax.set_title(f"Step {d.k}: {len(d.times)} snapshots {spacing:.0f} ms apart")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize="x-small", ncols=5)
    return ax
