"""Figure inputs: gait and run files, and their re-simulation into recorded steps.

A *source* is a gait file (DESIGN.md section 3) or a run file (section 6); a run file's
``gait`` is found relative to the working directory, then to the run file, then among the
shipped gaits (by file name). A gait is
re-simulated open loop from x* with u* for as many steps as a figure needs; a run is replayed
from its x(0) with the controls ``steps[k].u`` it recorded, which reproduces the run because
the simulator is deterministic (:attr:`Trajectory.replay_error` measures how well).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import DOP853

from ..data import data_path
from ..dynamics import ModeDynamics, frame_position
from ..errors import SpecError
from ..gait_file import Gait, load_gait
from ..graph import HybridSystem
from ..results import Segment, Status, TransitionRecord
from ..simulate import Simulator, StepRecord, Tolerances

__all__ = [
    "RUN_FORMAT",
    "Source",
    "StepTrajectory",
    "Trajectory",
    "as_source",
    "dense_samples",
    "load_source",
    "simulate_steps",
    "states_at",
    "trajectory_of",
]

RUN_FORMAT = "hybridkit.run/1"
TOLERANCES = Tolerances()
"""Integration tolerances of :func:`states_at`: the simulator's shipped ones."""
REPLAY_TOLERANCE = 1e-6
"""Largest ||x(k) replayed - x(k) recorded|| before a run's replay is reported as not matching."""


@dataclass(frozen=True)
class Source:
    """A figure's input: the gait, and for a run file the run's JSON data (else None)."""

    path: Path
    gait: Gait
    run: dict | None = None

    @property
    def is_run(self) -> bool:
        return self.run is not None


@dataclass(frozen=True)
class StepTrajectory:
    """One simulated step ``k``: its controls, mode segments, transitions and outcome."""

    k: int
    u: np.ndarray
    segments: tuple[Segment, ...]
    transitions: tuple[TransitionRecord, ...]
    status: Status
    message: str = ""

    @property
    def t0(self) -> float:
        return float(self.segments[0].t[0])

    @property
    def t_end(self) -> float:
        return float(self.segments[-1].t[-1])


@dataclass(frozen=True)
class Trajectory:
    """Consecutive steps of one system.

    ``replay_error`` is max_k ||x(k) replayed - x(k) recorded|| for a run file (0 for a gait).
    """

    system: HybridSystem
    steps: tuple[StepTrajectory, ...]
    replay_error: float = 0.0


def load_source(path: str | Path) -> Source:
    """Read a gait or run file (told apart by ``format``); errors name the file and the key."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(path, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(path, "", f"cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise SpecError(path, "", f"not valid JSON ({exc.msg})", exc.lineno) from None
    fmt = data.get("format") if isinstance(data, dict) else None
    if fmt != RUN_FORMAT:
        if fmt is None and not isinstance(data, dict):
            raise SpecError(path, "", "expected a JSON object (a gait or run file)")
        if fmt != "hybridkit.gait/1":
            raise SpecError(path, "format", f"expected 'hybridkit.gait/1' (gait file) or "
                            f"'{RUN_FORMAT}' (run file), got {fmt!r}")
        return Source(path, load_gait(path))
    gait_ref = data.get("gait")
    if not isinstance(gait_ref, str):
        raise SpecError(path, "gait", "expected the gait file's path (a string)")
    candidates = [Path(gait_ref)] if Path(gait_ref).is_absolute() else \
        [Path(gait_ref), path.parent / gait_ref]
    gait_path = next((c for c in candidates if c.is_file()), None)
    if gait_path is None:
        try:
            gait_path = data_path("gaits", Path(gait_ref).name)
        except FileNotFoundError:
            raise SpecError(path, "gait", f"gait file '{gait_ref}' not found (looked relative to "
                            f"the working directory, to the run file and among the shipped "
                            f"gaits)") from None
    gait = load_gait(gait_path)
    _check_run(path, data, gait.system)
    return Source(path, gait, data)


def _check_run(path: Path, data: dict, system: HybridSystem) -> None:
    steps = data.get("steps")
    if not isinstance(steps, list) or not steps:
        raise SpecError(path, "steps", "expected a non-empty list of step entries")
    sizes = {"x": system.n_state, "u": system.n_controls}
    for k, entry in enumerate(steps):
        if not isinstance(entry, dict):
            raise SpecError(path, f"steps[{k}]", "expected an object with x, u, status")
        for key, n in sizes.items():
            value = entry.get(key)
            if key == "u" and value is None:
                continue
            if not isinstance(value, list) or len(value) != n or not all(
                    isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
                    for a in value):
                raise SpecError(path, f"steps[{k}].{key}", f"expected a list of {n} finite "
                                f"numbers{' or null' if key == 'u' else ''}")


def as_source(obj) -> Source:
    """A :class:`Source` from a path, a :class:`Gait` or a Source."""
    if isinstance(obj, Source):
        return obj
    if isinstance(obj, Gait):
        return Source(obj.path, obj)
    if isinstance(obj, (str, Path)):
        return load_source(obj)
    raise TypeError(f"expected a gait/run file path, a Gait or a Source, got {type(obj).__name__}")


def simulate_steps(system: HybridSystem, x0: np.ndarray, controls) -> Trajectory:
    """Simulate one step per row of ``controls`` from section state ``x0``, recording all."""
    sim = Simulator(system)
    q, v = sim.section_map.to_full(np.asarray(x0, dtype=float))
    t = 0.0
    steps = []
    for k, u in enumerate(controls):
        rec, segments = StepRecord(), []
        status, message, q, v, t = sim.step(q, v, np.asarray(u, dtype=float), t, rec, segments)
        steps.append(StepTrajectory(k, np.asarray(u, dtype=float), tuple(segments),
                                    tuple(rec.transitions), status, message))
        if not status.ok:
            break
    return Trajectory(system, tuple(steps))


def trajectory_of(obj, steps: int | None = None) -> Trajectory:
    """Re-simulate a source: a gait for ``steps`` steps (default 1) from x*, a run's steps.

    A :class:`Trajectory` is returned as it is.
    """
    if isinstance(obj, Trajectory):
        return obj
    src = as_source(obj)
    gait = src.gait
    if not src.is_run:
        u = gait.u.reshape(gait.period, -1)
        n = 1 if steps is None else steps
        return simulate_steps(gait.system, gait.x, [u[k % gait.period] for k in range(n)])
    entries = src.run["steps"]
    controls = [e["u"] for e in entries if e["u"] is not None]
    if steps is not None:
        controls = controls[:steps]
    traj = simulate_steps(gait.system, entries[0]["x"], controls)
    section_map = Simulator(gait.system).section_map
    error = 0.0
    for step, entry in zip(traj.steps, entries[1:]):
        if step.status.ok:
            tr = step.transitions[-1]
            x = section_map.from_full(tr.q_after, tr.v_after)
            error = max(error, float(np.linalg.norm(x - np.asarray(entry["x"]))))
    if error > REPLAY_TOLERANCE:
        warnings.warn(f"{src.path}: the replayed section states differ from the recorded ones "
                      f"by up to {error:.3g} (more than {REPLAY_TOLERANCE:g})", stacklevel=2)
    return Trajectory(gait.system, traj.steps, error)


def states_at(system: HybridSystem, segment: Segment, times) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) at ``times`` inside ``segment``, integrated from the preceding recorded sample.

    The recorded samples are the simulator's accepted steps; integrating the mode's flow from
    the last sample at or before each time (with that sample's torque) gives the state to the
    simulator's own tolerance, not an interpolation.
    """
    times = np.asarray(times, dtype=float)
    dyn = ModeDynamics(system, segment.mode)
    model = system.robot.model
    nq = model.nq
    if dyn.contact_frame is not None:
        dyn.set_anchor(frame_position(model, model.createData(),
                                      system.robot.frame_id(dyn.contact_frame), segment.q[0]))
    qs, vs = np.empty((len(times), nq)), np.empty((len(times), model.nv))
    for n, t in enumerate(times):
        if not segment.t[0] - 1e-12 <= t <= segment.t[-1] + 1e-12:
            raise ValueError(f"time {t} s outside the segment [{segment.t[0]}, {segment.t[-1]}]")
        i = int(np.searchsorted(segment.t, t, side="right")) - 1
        i = min(max(i, 0), len(segment.t) - 1)
        y = np.concatenate((segment.q[i], segment.v[i]))
        if t > segment.t[i]:
            tau = dyn.motor_matrix @ segment.motor_torque[i]
            solver = DOP853(dyn.flow(tau), segment.t[i], y, t, rtol=TOLERANCES.rtol,
                            atol=TOLERANCES.atol)
            while solver.status == "running":
                solver.step()
            y = solver.y
        qs[n], vs[n] = y[:nq], y[nq:]
    return qs, vs


def dense_samples(system: HybridSystem, segment: Segment, spacing: float = 0.001):
    """(t, q, v) of ``segment`` at its recorded samples plus a grid ``spacing`` s apart."""
    grid = np.arange(segment.t[0], segment.t[-1], spacing)
    t = np.union1d(segment.t, grid)
    q, v = states_at(system, segment, t)
    return t, q, v
