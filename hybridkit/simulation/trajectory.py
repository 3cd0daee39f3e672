"""Gait and run files re-simulated into per-step mode segments (figures and playback use it).

A *source* is a gait file (DESIGN.md section 3) or a run file (section 6), told apart by its
``format``. A gait is simulated open loop from x* with its own controls (a period-p gait
cycles through its p rows of u) for as many steps as asked. A run file stores only the
section states x(k) and the controls u(k): it is replayed from its x(0) with the controls
``steps[k].u`` it recorded, carrying the full state (q, v) from step to step as
``hybridkit run`` did. The simulator is deterministic, so the replay reproduces the run;
:attr:`Trajectory.deviation` measures how well (max_k ||x(k) replayed - x(k) recorded||), and
a deviation above :data:`REPLAY_TOLERANCE` is reported as a :class:`ReplayWarning`.

A run file's ``gait`` is looked for as written (relative to the working directory), then
beside the run file, then among the shipped gaits (by file name): :func:`run_gait_path`.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.integrate import DOP853

from ..data import data_path
from ..errors import SimulationError, SpecError
from ..files import read_json_object
from ..gait.file import GAIT_FORMAT, Gait, load_gait
from ..model.graph import HybridSystem
from ..results import Segment, Status, TransitionRecord
from .dynamics import ModeDynamics, frame_position
from .simulate import Simulator, StepRecord, Tolerances

__all__ = [
    "REPLAY_TOLERANCE",
    "RUN_FORMAT",
    "ReplayWarning",
    "Source",
    "StepTrajectory",
    "Trajectory",
    "as_source",
    "dense_samples",
    "gait_trajectory",
    "law_torques_along",
    "load_source",
    "replay_warnings_to",
    "run_gait_path",
    "simulate_steps",
    "states_at",
    "trajectory_of",
]

RUN_FORMAT = "hybridkit.run/1"
REPLAY_TOLERANCE = 1e-6
"""Largest ||x(k) replayed - x(k) recorded|| before a run's replay is reported as not matching."""
TOLERANCES = Tolerances()
"""Integration tolerances of :func:`states_at`: the simulator's shipped ones."""


class ReplayWarning(UserWarning):
    """A run file whose replay does not reproduce its recorded section states."""


@dataclass(frozen=True)
class Source:
    """An input file: the gait, and for a run file the run's (validated) JSON data, else None."""

    path: Path
    gait: Gait
    run: dict | None = None

    @property
    def is_run(self) -> bool:
        return self.run is not None

    @property
    def run_controls(self) -> list[np.ndarray]:
        """The controls ``steps[k].u`` of a run, one array per step taken (empty for a gait)."""
        if self.run is None:
            return []
        return [np.asarray(e["u"], dtype=float) for e in self.run["steps"] if e["u"] is not None]


@dataclass(frozen=True)
class StepTrajectory:
    """One simulated step ``k``: its controls, mode segments, transitions and outcome.

    ``x_next`` is the section state the step reached (None when it failed).
    """

    k: int
    u: np.ndarray
    segments: tuple[Segment, ...]
    transitions: tuple[TransitionRecord, ...]
    status: Status
    message: str = ""
    x_next: np.ndarray | None = None

    @property
    def t0(self) -> float:
        return float(self.segments[0].t[0])

    @property
    def t_end(self) -> float:
        return float(self.segments[-1].t[-1])


@dataclass(frozen=True)
class Trajectory:
    """Consecutive steps of one system; a failed step is the last one.

    ``deviation`` is max_k ||x(k) replayed - x(k) recorded|| for a run file, None otherwise.
    """

    system: HybridSystem
    steps: tuple[StepTrajectory, ...]
    deviation: float | None = None

    @property
    def segments(self) -> tuple[Segment, ...]:
        return tuple(s for st in self.steps for s in st.segments)

    @property
    def transitions(self) -> tuple[TransitionRecord, ...]:
        return tuple(tr for st in self.steps for tr in st.transitions)

    @property
    def completed(self) -> int:
        """Steps that reached the next section."""
        return sum(st.status.ok for st in self.steps)

    @property
    def status(self) -> Status:
        return self.steps[-1].status if self.steps else Status.OK

    @property
    def message(self) -> str:
        """"step k: why" for a failed last step, else ""."""
        last = self.steps[-1] if self.steps else None
        return "" if last is None or last.status.ok else f"step {last.k}: {last.message}"


# -- reading files ------------------------------------------------------------------------
def load_source(path: str | Path) -> Source:
    """Read a gait or run file (told apart by ``format``); errors name the file and the key."""
    path = Path(path)
    data = read_json_object(path, "run or gait file")
    fmt = data.get("format")
    if fmt == GAIT_FORMAT:
        return Source(path, load_gait(path))
    if fmt != RUN_FORMAT:
        raise SpecError(path, "format", f"expected '{RUN_FORMAT}' (a run file) or "
                        f"'{GAIT_FORMAT}' (a gait file), got {fmt!r}")
    gait = load_gait(run_gait_path(path, data.get("gait")))
    _check_run(path, data, gait.system)
    return Source(path, gait, data)


def run_gait_path(path: Path, gait) -> Path:
    """The gait file of run file ``path`` (its ``gait`` value): as written (relative to the
    working directory), else beside the run file, else a shipped gait of that file name."""
    if not isinstance(gait, str):
        raise SpecError(path, "gait", f"expected the gait file's path (a string), got {gait!r}")
    ref = Path(gait)
    candidates = [ref] if ref.is_absolute() else [ref, Path(path).parent / ref]
    found = next((c for c in candidates if c.is_file()), None)
    if found is not None:
        return found
    try:
        return data_path("gaits", ref.name)
    except FileNotFoundError:
        raise SpecError(path, "gait", f"gait file '{gait}' not found (looked relative to the "
                        "working directory, to the run file and among the shipped gaits)") from None


def _check_run(path: Path, data: dict, system: HybridSystem) -> None:
    """Every entry has x (n_state numbers) and u (n_controls numbers; null only at the end)."""
    steps = data.get("steps")
    if not isinstance(steps, list) or not steps:
        raise SpecError(path, "steps", f"expected a non-empty list of step entries, got "
                        f"{repr(steps)[:60]}")
    for k, entry in enumerate(steps):
        if not isinstance(entry, dict):
            raise SpecError(path, f"steps[{k}]", f"expected an object with x and u, got "
                            f"{type(entry).__name__}")
        _check_vector(path, f"steps[{k}].x", entry.get("x"), system.n_state)
        if entry.get("u") is not None:
            _check_vector(path, f"steps[{k}].u", entry["u"], system.n_controls)
        elif k < len(steps) - 1:
            raise SpecError(path, f"steps[{k}].u", "expected the controls of the step (only the "
                            "last entry has \"u\": null), got null")


def _check_vector(path: Path, key: str, value, length: int) -> None:
    if (not isinstance(value, list) or len(value) != length
            or any(isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a)
                   for a in value)):
        raise SpecError(path, key, f"expected a list of {length} finite numbers, got "
                        f"{repr(value)[:60]}")


def as_source(obj) -> Source:
    """A :class:`Source` from a path, a :class:`~hybridkit.gait.file.Gait` or a Source."""
    if isinstance(obj, Source):
        return obj
    if isinstance(obj, Gait):
        return Source(obj.path, obj)
    if isinstance(obj, (str, Path)):
        return load_source(obj)
    raise TypeError(f"expected a gait/run file path, a Gait or a Source, got {type(obj).__name__}")


# -- re-simulation ------------------------------------------------------------------------
def simulate_steps(system: HybridSystem, x0: np.ndarray, controls) -> Trajectory:
    """Simulate one step per row of ``controls`` from section state ``x0``, recording all.

    The full state (q, v) and the time carry over from step to step. A step that fails ends
    the trajectory; one the integrator cannot carry out ends it with
    ``Status.INTEGRATION`` and the error's text.
    """
    sim = Simulator(system)
    q, v = sim.section_map.to_full(np.asarray(x0, dtype=float))
    t = 0.0
    steps = []
    for k, u in enumerate(controls):
        u = np.asarray(u, dtype=float)
        rec, segments = StepRecord(), []
        try:
            end = sim.step(q, v, u, t, rec, segments)
            status, message, q, v, t = end.status, end.message, end.q, end.v, end.t
        except (SimulationError, ValueError, np.linalg.LinAlgError) as exc:   # e.g. brentq
            status, message = Status.INTEGRATION, str(exc)
        x_next = sim.section_map.from_full(q, v) if status.ok else None
        steps.append(StepTrajectory(k, u, tuple(segments), tuple(rec.transitions), status,
                                    message, x_next))
        if not status.ok:
            break
    return Trajectory(system, tuple(steps))


def gait_trajectory(gait: Gait, steps: int) -> Trajectory:
    """``steps`` steps of a gait from x*, step k with the controls of row k mod period."""
    if steps < 1:
        raise ValueError(f"steps: expected a positive number of steps, got {steps}")
    rows = gait.u.reshape(gait.period, gait.system.n_controls)
    return simulate_steps(gait.system, gait.x, [rows[k % gait.period] for k in range(steps)])


def _replay(src: Source, steps: int | None) -> Trajectory:
    entries = src.run["steps"]
    controls = src.run_controls
    if steps is not None:
        controls = controls[:steps]
    traj = simulate_steps(src.gait.system, np.asarray(entries[0]["x"], dtype=float), controls)
    deviation = 0.0
    for st, entry in zip(traj.steps, entries[1:]):
        if st.x_next is not None:
            deviation = max(deviation, float(np.linalg.norm(st.x_next - np.asarray(entry["x"]))))
    if deviation > REPLAY_TOLERANCE:
        warnings.warn(ReplayWarning(
            f"{src.path}: warning: the re-simulated section states differ from the file's by "
            f"up to {deviation:.3g} (more than {REPLAY_TOLERANCE:g})"), stacklevel=3)
    return Trajectory(traj.system, traj.steps, deviation)


def trajectory_of(obj, steps: int | None = None) -> Trajectory:
    """Re-simulate a source: a gait for ``steps`` steps from x* (default 1), a run's first
    ``steps`` steps (default all of them). A :class:`Trajectory` is returned as it is."""
    if isinstance(obj, Trajectory):
        return obj
    src = as_source(obj)
    if src.is_run:
        return _replay(src, steps)
    return gait_trajectory(src.gait, 1 if steps is None else steps)


@contextlib.contextmanager
def replay_warnings_to(report):
    """Inside the block, a :class:`ReplayWarning` is passed to ``report(text)`` (the command
    line prints it as one line on stderr) instead of Python's warning output."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ReplayWarning)
        yield
    for w in caught:
        if issubclass(w.category, ReplayWarning):
            report(str(w.message))
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


# -- states between the recorded samples ----------------------------------------------------
def states_at(system: HybridSystem, segment: Segment, times) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) at ``times`` inside ``segment``, integrated from the preceding recorded sample.

    The recorded samples are the simulator's accepted steps; integrating the mode's flow from
    the last sample at or before each time (with that sample's torque, or under a control law
    the law's flow with the step's torques and parameters, ``segment.law``) gives the state
    to the simulator's own tolerance, not an interpolation.
    """
    times = np.asarray(times, dtype=float)
    dyn, law = _segment_dynamics(system, segment), segment.law
    model = system.robot.model
    nq = model.nq
    qs, vs = np.empty((len(times), nq)), np.empty((len(times), model.nv))
    for n, t in enumerate(times):
        if not segment.t[0] - 1e-12 <= t <= segment.t[-1] + 1e-12:
            raise ValueError(f"time {t} s outside the segment [{segment.t[0]}, {segment.t[-1]}]")
        i = int(np.searchsorted(segment.t, t, side="right")) - 1
        i = min(max(i, 0), len(segment.t) - 1)
        y = np.concatenate((segment.q[i], segment.v[i]))
        if t > segment.t[i]:
            if law is None:
                flow = dyn.flow(dyn.motor_matrix @ segment.motor_torque[i])
            else:
                flow = dyn.law_flow(law.step_torque[i], law.start, in_place=False)
            solver = DOP853(flow, segment.t[i], y, t, rtol=TOLERANCES.rtol,
                            atol=TOLERANCES.atol)
            while solver.status == "running":
                solver.step()
            y = solver.y
        qs[n], vs[n] = y[:nq], y[nq:]
    return qs, vs


def law_torques_along(system: HybridSystem, segment: Segment, spacing: float = 0.001):
    """(t, torques (n, n_motors) N m) the motors apply under a law mode's visit ``segment``
    (``segment.law`` set), clip(u + tau_law), at its recorded samples and a grid ``spacing``
    s apart, the states between the samples from :func:`states_at`."""
    t, q, v = dense_samples(system, segment, spacing)
    dyn, law = _segment_dynamics(system, segment), segment.law
    preceding = np.clip(np.searchsorted(segment.t, t, side="right") - 1, 0, len(segment.t) - 1)
    return t, np.array([dyn.law_torques(law.step_torque[i], qq, vv, tt - law.start)[0]
                        for i, qq, vv, tt in zip(preceding, q, v, t)])


def _segment_dynamics(system: HybridSystem, segment: Segment) -> ModeDynamics:
    """The mode dynamics of ``segment`` as the simulator ran them: the contact anchored where
    the visit began, a law's parameters at the step's offsets."""
    dyn = ModeDynamics(system, segment.mode)
    if segment.law is not None and len(segment.law.offsets):
        dyn.set_law_parameters(segment.law.offsets)
    if dyn.contact_frame is not None:
        model = system.robot.model
        dyn.set_anchor(frame_position(model, model.createData(),
                                      system.robot.frame_id(dyn.contact_frame), segment.q[0]))
    return dyn


def dense_samples(system: HybridSystem, segment: Segment, spacing: float = 0.001):
    """(t, q, v) of ``segment`` at its recorded samples plus a grid ``spacing`` s apart."""
    grid = np.arange(segment.t[0], segment.t[-1], spacing)
    t = np.union1d(segment.t, grid)
    q, v = states_at(system, segment, t)
    return t, q, v
