"""Stick diagram of one running step (paper Figures 2 and 9a).

Snapshots of the robot's links (:func:`~hybridkit.model.robot.link_segments`) every 10 ms from the
section (just after touchdown) to the next touchdown, the stance leg (the chain from the
section's anchor to the root) in black, the centre-of-mass path (red in flight) and the
terrain line at the gait's slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import SimulationError
from ..model.robot import link_segments, segments_on_chain
from ..model.terrain import to_plane
from ..simulation.trajectory import Trajectory, dense_samples, states_at, trajectory_of
from .output import new_axes

__all__ = ["StickData", "stick_data", "stick_diagram"]

COM_SAMPLE = 0.001
"""Spacing (s) of the centre-of-mass path samples."""


@dataclass(frozen=True)
class StickData:
    """What a stick diagram shows (paper X, Y in m; times in s).

    ``points[i]`` (len(frames), 2) are the positions of the frames ``frames`` at ``times[i]``;
    ``modes[i]`` the mode then. ``segments`` are the links drawn, index pairs into ``frames``;
    ``stance[s]`` is True for those on the chain from the section's anchor (the stance foot)
    to the root. For the kneed biped the frames are the paper's H (hip), B, A (stance foot),
    C, D (swing foot). ``com`` (m, 2) is the centre-of-mass path at ``com_times``;
    ``com_airborne`` is True where no foot is in contact (an event instant appears once in
    each of the two modes).
    """

    k: int
    times: np.ndarray
    modes: tuple[str, ...]
    frames: tuple[str, ...]
    segments: tuple[tuple[int, int], ...]
    stance: tuple[bool, ...]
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
    named = link_segments(robot.model)
    frames = tuple(dict.fromkeys(name for pair in named for name in pair))
    ids = [robot.frame_id(f) for f in frames]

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
    return StickData(st.k, times, tuple(modes), frames,
                     tuple((frames.index(a), frames.index(b)) for a, b in named),
                     segments_on_chain(robot.model, named, system.section.anchor),
                     np.array(points).reshape(len(times), len(frames), 2),
                     np.concatenate(com_times), np.array(com), np.array(com_airborne),
                     system.terrain.slope_deg)


def stick_diagram(source, ax=None, *, step: int = 0, interval: float = 0.01):
    """Draw :func:`stick_data` on ``ax`` (new figure if None); returns the axes.

    Each chain of consecutive links is one line per snapshot, with gid ``stance-leg`` (on
    the stance foot's chain, e.g. the biped's H-B-A) or ``swing-leg`` (the others, H-C-D);
    the other lines have gids ``com-stance``, ``com-flight`` and ``terrain``.
    """
    d = source if isinstance(source, StickData) else stick_data(source, step=step,
                                                                   interval=interval)
    ax = new_axes(ax, figsize=(8.0, 3.6))
    chains = _chains(d.segments, d.stance)
    for pts in d.points:
        for chain, stance in chains:
            gid = "stance-leg" if stance else "swing-leg"
            first = gid not in {ln.get_gid() for ln in ax.lines}
            ax.plot(pts[chain, 0], pts[chain, 1], "-", color="black" if stance else "tab:blue",
                    lw=1.0, marker="o" if stance else None, ms=2.0, gid=gid,
                    label=gid.replace("-", " ") if first else None)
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


def _chains(segments, stance) -> list[tuple[list[int], bool]]:
    """Runs of consecutive segments, each starting where the one before ended and all on the
    stance chain or all off it: (point indices, stance)."""
    chains = []
    for (a, b), on in zip(segments, stance):
        if chains and chains[-1][0][-1] == a and chains[-1][1] == on:
            chains[-1][0].append(b)
        else:
            chains.append(([a, b], on))
    return chains
