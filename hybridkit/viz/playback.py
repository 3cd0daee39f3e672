"""Playback of re-simulated trajectories: run files and gait files -> frames at a fixed rate.

The re-simulation is :mod:`hybridkit.simulation.trajectory`'s: a run file (DESIGN.md section 6) is replayed
from its x(0) with its recorded controls, and :attr:`Playback.deviation` says how far the
replayed x(k) are from the stored ones; a gait file is played for a few periods of its own
controls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import SimulationError, SpecError
from ..model.graph import HybridSystem
from ..results import Segment, TransitionRecord
from ..simulation.trajectory import Trajectory, load_source, trajectory_of
from .defaults import DEFAULT_GAIT_STEPS

__all__ = [
    "DEFAULT_GAIT_STEPS",
    "Event",
    "Frames",
    "Playback",
    "from_trajectory",
    "load_playback",
    "playback_from_records",
]


@dataclass(frozen=True)
class Event:
    """A contact event: ``kind`` "take-off" or "touchdown", time (s), foot position p_WF (3,)."""

    kind: str
    time: float
    p_WF: np.ndarray


@dataclass(frozen=True)
class Frames:
    """Samples at ``fps`` frames per second of simulated time.

    ``t`` (n,) s, ``q`` (n, nq) configurations, ``mode`` (n,) mode names, ``p_WC`` (n, 3)
    centre of mass in the URDF world frame.
    """

    fps: float
    t: np.ndarray
    q: np.ndarray
    mode: tuple[str, ...]
    p_WC: np.ndarray


@dataclass(frozen=True)
class Playback:
    """A re-simulated trajectory: its system, mode segments, mode switches, how it ended.

    ``steps`` counts the steps completed; ``status`` is "ok" or the failure code of the last
    step (``message`` says why); ``deviation`` is max_k ||x_resim(k) - x_file(k)|| for a
    replayed run file, None for a gait (0 for a run just made, :func:`playback_from_records`).
    """

    source: Path
    system: HybridSystem
    segments: tuple[Segment, ...]
    transitions: tuple[TransitionRecord, ...]
    steps: int
    status: str
    message: str = ""
    deviation: float | None = None

    @property
    def duration(self) -> float:
        """Simulated time covered, s."""
        return float(self.segments[-1].t[-1] - self.segments[0].t[0]) if self.segments else 0.0

    def frames(self, fps: float) -> Frames:
        """Configurations at ``fps`` frames per second, interpolated on the configuration
        manifold within each mode visit (jumps at the resets are kept)."""
        if not self.segments:
            raise SimulationError(f"{self.source}: nothing to play (the first step recorded no samples)")
        model = self.system.robot.model
        data = model.createData()
        t = np.concatenate([s.t for s in self.segments])
        q = np.concatenate([s.q for s in self.segments])
        seg = np.concatenate([np.full(len(s.t), i) for i, s in enumerate(self.segments)])
        times = self.segments[0].t[0] + np.arange(math.floor(self.duration * fps + 1e-9) + 1) / fps
        out_q = np.empty((len(times), model.nq))
        modes = []
        for n, tau in enumerate(times):
            i = min(int(np.searchsorted(t, tau, side="right")) - 1, len(t) - 1)
            if i + 1 < len(t) and seg[i + 1] == seg[i] and t[i + 1] > t[i]:
                alpha = (tau - t[i]) / (t[i + 1] - t[i])
                out_q[n] = pin.interpolate(model, q[i], q[i + 1], float(np.clip(alpha, 0.0, 1.0)))
            else:
                out_q[n] = q[i]
            modes.append(self.segments[seg[i]].mode)
        return Frames(fps, times, out_q, tuple(modes), center_of_mass(model, data, out_q))

    def com_paths(self) -> list[tuple[str, np.ndarray]]:
        """Centre-of-mass path of each mode visit at the integrator's samples: (mode, (n, 3))."""
        model = self.system.robot.model
        data = model.createData()
        return [(s.mode, center_of_mass(model, data, s.q)) for s in self.segments]

    def events(self) -> list[Event]:
        """Touchdowns (into a contact mode; the new contact frame after the resets) and
        take-offs (out of one; the released frame), with the foot positions."""
        robot = self.system.robot
        model, data = robot.model, robot.model.createData()
        modes = self.system.modes
        out = []
        for tr in self.transitions:
            landing, leaving = modes[tr.target].contact, modes[tr.source].contact
            if landing is not None:
                kind, frame, q = "touchdown", landing, tr.q_after
            elif leaving is not None:
                kind, frame, q = "take-off", leaving, tr.q_before
            else:
                continue
            pin.framesForwardKinematics(model, data, q)
            out.append(Event(kind, tr.time, data.oMf[robot.frame_id(frame)].translation.copy()))
        return out


def center_of_mass(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """p_WC (n, 3) of configurations ``q`` (n, nq)."""
    return np.array([pin.centerOfMass(model, data, qi) for qi in q])


def load_playback(path: str | Path, *, steps: int | None = None) -> Playback:
    """Re-simulate a run file, or ``steps`` periods of a gait file (default
    :data:`DEFAULT_GAIT_STEPS`); the file's ``format`` tells which. A run file plays its own
    steps (``steps`` is then an error)."""
    src = load_source(path)
    if src.is_run:
        if steps is not None:
            raise SpecError(src.path, "steps", "a run file plays the steps it stores; a number "
                            "of steps (--steps) applies to gait files only")
        return from_trajectory(src.path, trajectory_of(src))
    if steps is None:
        steps = DEFAULT_GAIT_STEPS
    return from_trajectory(src.path, trajectory_of(src, steps=steps * src.gait.period))


def from_trajectory(source: Path, traj: Trajectory) -> Playback:
    """The playback of a re-simulated :class:`~hybridkit.simulation.trajectory.Trajectory`."""
    return Playback(Path(source), traj.system, traj.segments, traj.transitions, traj.completed,
                    traj.status.value, traj.message, traj.deviation)


def playback_from_records(source: Path, system: HybridSystem, records: list, status: str,
                          message: str = "") -> Playback:
    """Playback of a run just made with ``run_closed_loop(..., record=True)`` (no replay, so
    ``deviation`` is 0)."""
    segments = tuple(s for _, segs in records for s in (segs or ()))
    transitions = tuple(tr for rec, _ in records for tr in rec.transitions)
    return Playback(Path(source), system, segments, transitions, len(records), status, message, 0.0)
