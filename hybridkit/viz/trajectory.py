"""Re-simulated trajectories for playback: run files and gait files -> frames at a fixed rate.

A run file (DESIGN.md section 6) stores only the section states x(k) and the controls u(k);
:func:`load_playback` re-simulates each step from x(0), carrying the full state (q, v) from
step to step as ``hybridkit run`` did, and reports how far the re-simulated x(k) are from the
stored ones. A gait file is played for a few periods of its own controls.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import SimulationError, SpecError
from ..gait_file import GAIT_FORMAT, Gait, load_gait
from ..graph import HybridSystem
from ..results import Segment, TransitionRecord
from ..simulate import Simulator, StepRecord

__all__ = [
    "DEFAULT_GAIT_STEPS",
    "RUN_FORMAT",
    "Event",
    "Frames",
    "Playback",
    "gait_playback",
    "load_playback",
    "playback_from_records",
    "run_playback",
]

RUN_FORMAT = "hybridkit.run/1"
DEFAULT_GAIT_STEPS = 4
"""Periods of a gait file that :func:`load_playback` simulates by default."""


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

    ``status`` is "ok" or the failure code of the last step (``message`` says why);
    ``deviation`` is max_k ||x_resim(k) - x_file(k)|| for run files, None for gaits.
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
    DEFAULT_GAIT_STEPS); the file's ``format`` tells which. A run file plays its own steps."""
    path = Path(path)
    data = _read_json(path)
    fmt = data.get("format")
    if fmt == GAIT_FORMAT:
        return gait_playback(load_gait(path), DEFAULT_GAIT_STEPS if steps is None else steps)
    if fmt == RUN_FORMAT:
        if steps is not None:
            raise SpecError(path, "steps", "a run file plays the steps it stores; a number of "
                            "steps (--steps) applies to gait files only")
        return run_playback(path, data)
    raise SpecError(path, "format", f"expected '{RUN_FORMAT}' (a run file) or '{GAIT_FORMAT}' "
                    f"(a gait file), got {fmt!r}")


def gait_playback(gait: Gait, steps: int) -> Playback:
    """``steps`` periods of the gait's controls from its fixed point x*."""
    if steps < 1:
        raise ValueError(f"steps: expected a positive number of periods, got {steps}")
    sim = Simulator(gait.system)
    u = np.tile(gait.u.reshape(gait.period, gait.system.n_controls), (steps, 1))
    traj = sim.run(gait.x, u, len(u))
    return Playback(gait.path, gait.system, traj.segments, traj.transitions,
                    len(traj.sections) - 1, traj.status.value, traj.message)


def run_playback(path: Path, data: dict) -> Playback:
    """Re-simulate the steps of a run file (already parsed as ``data``)."""
    gait = load_gait(_gait_path(path, data.get("gait")))
    system = gait.system
    steps = data.get("steps")
    if not isinstance(steps, list) or not steps:
        raise SpecError(path, "steps", "expected a non-empty list of step entries")
    xs, us = [], []
    for k, entry in enumerate(steps):
        if not isinstance(entry, dict):
            raise SpecError(path, f"steps[{k}]", f"expected an object, got {type(entry).__name__}")
        xs.append(_vector(path, f"steps[{k}].x", entry.get("x"), system.n_state))
        if entry.get("u") is not None:
            us.append(_vector(path, f"steps[{k}].u", entry["u"], system.n_controls))
        elif k < len(steps) - 1:
            raise SpecError(path, f"steps[{k}].u", "expected the controls of the step (only the "
                            "last entry has \"u\": null)")
    sim = Simulator(system)
    q, v = sim.section_map.to_full(xs[0])
    t, segments, transitions, deviation = 0.0, [], [], 0.0
    status, message, done = "ok", "", 0
    for k, u in enumerate(us):
        record = StepRecord()
        try:
            result, message, q, v, t = sim.step(q, v, u, t, record, segments)
            status = result.value
        except (SimulationError, ValueError, np.linalg.LinAlgError) as exc:
            status, message = "integration_failed", str(exc)
        transitions += record.transitions
        if status != "ok":
            message = f"step {k}: {message}"
            break
        done += 1
        if k + 1 < len(xs):
            deviation = max(deviation, float(np.linalg.norm(sim.section_map.from_full(q, v) - xs[k + 1])))
    return Playback(path, system, tuple(segments), tuple(transitions), done, status, message,
                    deviation)


def playback_from_records(source: Path, system: HybridSystem, records: list, status: str,
                          message: str = "") -> Playback:
    """Playback of a run just made with ``run_closed_loop(..., record=True)``."""
    segments = tuple(s for _, segs in records for s in (segs or ()))
    transitions = tuple(tr for rec, _ in records for tr in rec.transitions)
    return Playback(Path(source), system, segments, transitions, len(records), status, message, 0.0)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(path, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(path, "", f"cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise SpecError(path, "", f"not valid JSON ({exc.msg})", exc.lineno) from None
    if not isinstance(data, dict):
        raise SpecError(path, "", "expected a JSON object (a run or gait file)")
    return data


def _gait_path(path: Path, gait) -> Path:
    """The run's gait file: as written (relative to the working folder), else beside the run."""
    if not isinstance(gait, str):
        raise SpecError(path, "gait", f"expected the gait file's path (a string), got {gait!r}")
    for candidate in (Path(gait), path.parent / gait):
        if candidate.is_file():
            return candidate
    raise SpecError(path, "gait", f"gait file '{gait}' not found (looked in the working folder "
                    f"and in {path.parent})")


def _vector(path: Path, key: str, value, length: int) -> np.ndarray:
    if (not isinstance(value, list) or len(value) != length
            or any(isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a)
                   for a in value)):
        raise SpecError(path, key, f"expected a list of {length} finite numbers, got "
                        f"{repr(value)[:60]}")
    return np.array(value, dtype=float)
