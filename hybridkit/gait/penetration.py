"""Frames that pass below the terrain during a step, whatever the guards make of it.

A guard option can ignore a crossing on purpose (``ahead_of`` masks the compass gait's
mid-stance scuff), and a height limit allows 1e-6 m; neither makes the crossing go away.
``gait check`` reports every excursion of every frame of the robot below the terrain line
deeper than :data:`REPORT_DEPTH`: its frame, mode, depth and time of deepest point. The
points are the robot's link ends (the frames figures draw); the pinned contact of a contact
mode is at the terrain by construction and left out.

Excursions are found like the simulator's events (:mod:`hybridkit.simulation.simulate`): at the
recorded samples (the integrator's accepted steps) and, between two samples where a frame's
height rate turns from negative to positive close to the terrain, at the minimum located by
Brent's method on states integrated from the sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize_scalar

from ..model.robot import link_segments
from ..model.terrain import to_world
from ..simulation.dynamics import frame_heights_and_rates
from ..simulation.simulate import may_dip
from ..simulation.trajectory import Trajectory, states_at

__all__ = ["REPORT_DEPTH", "Excursion", "below_terrain"]

REPORT_DEPTH = 1e-9
"""Depths (m) below this are rounding of a frame at the terrain, not an excursion."""


@dataclass(frozen=True)
class Excursion:
    """``frame`` went ``depth`` m below the terrain (its deepest point at ``time`` s) in a
    visit of ``mode`` during step ``step``."""

    step: int
    mode: str
    frame: str
    depth: float
    time: float


def _watched_frames(system, contact: str | None) -> list[int]:
    """The robot's points (the ends of the links figures draw, :func:`link_segments`), a
    joint that carries a leaf link at its origin named by that link (a foot at a prismatic
    joint), but the mode's pinned contact frame."""
    model = system.robot.model
    names = {name for segment in link_segments(model) for name in segment}
    hung = {f.parentFrame for i, f in enumerate(model.frames) if i > 0}
    ids = []
    for name in sorted(names):
        fid = system.robot.frame_id(name)
        frame = model.frames[fid]
        if frame.type == pin.FrameType.JOINT:        # a leaf link at its joint: its name
            fid = next((i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY
                        and f.parentJoint == frame.parentJoint and i not in hung
                        and f.placement.isIdentity()), fid)
        if model.frames[fid].name != contact and name != contact:
            ids.append(fid)
    return ids


def below_terrain(traj: Trajectory, depth: float = REPORT_DEPTH) -> list[Excursion]:
    """Every excursion deeper than ``depth`` of a robot point below the terrain in ``traj``,
    one per stretch below it (its deepest point), in time order."""
    system = traj.system
    model = system.robot.model
    data = model.createData()
    normal = to_world(system.terrain.normal)
    out = []
    for step in traj.steps:
        for seg in step.segments:
            frames = _watched_frames(system, system.modes[seg.mode].contact)
            heights, rates = zip(*(frame_heights_and_rates(model, data, q, v, frames, normal)
                                   for q, v in zip(seg.q, seg.v)))
            heights, rates = np.array(heights), np.array(rates)
            for col, fid in enumerate(frames):
                h, r = heights[:, col], rates[:, col]
                lows = sorted(m for m in _minima(system, seg, h, r, fid, data, normal)
                              if m[1] < -depth)
                for t, low in _deepest_per_stretch(seg.t, h, lows):
                    out.append(Excursion(step.k, seg.mode, model.frames[fid].name, -low, t))
    return sorted(out, key=lambda e: (e.step, e.time))


def _deepest_per_stretch(times, heights, lows):
    """Of the (time, height) minima below the terrain, the deepest of each stretch: two
    belong to one stretch unless a sample between them is above the terrain."""
    stretch = []
    for t, low in lows:
        if stretch and np.any(heights[(times > stretch[-1][0]) & (times < t)] > 0.0):
            yield min(stretch, key=lambda m: m[1])
            stretch = []
        stretch.append((t, low))
    if stretch:
        yield min(stretch, key=lambda m: m[1])


def _minima(system, seg, h, r, fid, data, normal):
    """(time, height) of each sample below the terrain and of each minimum between samples
    close enough to it."""
    model = system.robot.model
    for i in np.flatnonzero(h < 0.0):
        yield float(seg.t[i]), float(h[i])
    for j in range(len(h) - 1):
        dt = seg.t[j + 1] - seg.t[j]
        if dt <= 0.0 or not may_dip(h[j], h[j + 1], r[j], r[j + 1], dt):
            continue

        def height(t, j=j):
            q, _ = states_at(system, seg, [t])
            pin.forwardKinematics(model, data, q[0])
            return float(pin.updateFramePlacement(model, data, fid).translation @ normal)
        best = minimize_scalar(height, bounds=(seg.t[j], seg.t[j + 1]), method="bounded",
                               options={"xatol": 1e-10})
        yield float(best.x), float(best.fun)
