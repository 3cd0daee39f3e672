"""Gait files (format ``hybridkit.gait/1``, DESIGN.md section 3): load, validate, save.

``graph`` is relative to the gait file's folder; on input only ``format``, ``graph``,
``slope_deg``, ``control``, ``x`` and ``u`` (and ``period``, default 1) are read. Writing is
atomic (:func:`hybridkit.files.write_json_atomic`, re-exported here).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import SimulationError, SpecError, quoted
from ..laws.nominal import bind_nominal
from ..files import read_json_object, write_json_atomic
from ..model.graph import ControlPhase, HybridSystem
from ..model.spec import load_graph

__all__ = ["GAIT_FORMAT", "Gait", "load_gait", "save_gait", "control_block", "gait_inputs",
           "graph_inputs", "update_metrics", "write_json_atomic"]

GAIT_FORMAT = "hybridkit.gait/1"


@dataclass(frozen=True)
class Gait:
    """A gait read from a file: its system (slope and control parametrisation applied), x, u."""

    path: Path
    system: HybridSystem
    x: np.ndarray
    u: np.ndarray
    period: int
    data: dict


def graph_inputs(system: HybridSystem) -> dict:
    """{path: what} of a mode graph and its URDF (inputs for check_outputs)."""
    return {system.path: "the mode graph", system.robot.urdf_path: "the URDF of the mode graph"}


def gait_inputs(gait: Gait, what: str = "the gait file") -> dict:
    """{path: what} of a gait file, its mode graph and the URDF."""
    return {**graph_inputs(gait.system), gait.path: what}


def control_block(system: HybridSystem) -> dict:
    """``{"<mode>_intervals": n, "<mode>_dt": dt}`` for each control phase."""
    block = {}
    for phase in system.phases:
        block[f"{phase.mode}_intervals"] = phase.intervals
        block[f"{phase.mode}_dt"] = phase.dt
    return block


def load_gait(path: str | Path) -> Gait:
    """Read and validate a gait file; errors name the file and the key."""
    path = Path(path)
    data = read_json_object(path, "gait file")
    for key in ("format", "graph", "slope_deg", "control", "x", "u"):
        if key not in data:
            raise SpecError(path, key, "missing key")
    if data["format"] != GAIT_FORMAT:
        raise SpecError(path, "format", f"expected '{GAIT_FORMAT}', got {quoted(data['format'])}")
    if not isinstance(data["graph"], str):
        raise SpecError(path, "graph", "expected the mode graph's path (a string)")
    graph = path.parent / data["graph"]
    if "\0" in data["graph"] or not graph.is_file():
        raise SpecError(path, "graph", f"mode graph '{graph}' not found")
    system = load_graph(graph)
    slope = data["slope_deg"]
    if isinstance(slope, bool) or not isinstance(slope, (int, float)) or not math.isfinite(slope):
        raise SpecError(path, "slope_deg", f"expected a finite number (degrees), got "
                        f"{quoted(slope)}")
    system = system.with_slope(float(slope))
    system = system.with_phases(_read_control(path, data["control"], system))
    period = data.get("period", 1)
    if isinstance(period, bool) or not isinstance(period, int) or period < 1:
        raise SpecError(path, "period", f"expected a positive integer, got {quoted(period)}")
    x = _vector(path, "x", data["x"], system.n_state * 1)
    u = _vector(path, "u", data["u"], system.n_controls * period)
    _check_law_parameters(path, data, system)
    try:                                  # laws toward the nominal step follow this gait's
        system = bind_nominal(system, x, u)
    except SimulationError as exc:
        raise SpecError(path, "x", str(exc)) from None
    return Gait(path, system, x, u, period, data)


def law_parameter_names(system: HybridSystem) -> list[str]:
    """``MODE:PARAMETER`` of each law parameter among the controls, in the order of u after
    the torques (a gait file's ``law_parameters``)."""
    return [f"{mode}:{name}" for mode, name in system.law_parameters]


def _check_law_parameters(path: Path, data: dict, system: HybridSystem) -> None:
    """A gait file's ``law_parameters`` (written with them, optional on input) are the
    graph's: u's entries after the torques are offsets of those coefficients."""
    if "law_parameters" not in data:
        return
    names, theirs = law_parameter_names(system), data["law_parameters"]
    if theirs != names:
        raise SpecError(path, "law_parameters", f"expected the graph's law parameters "
                        f"{names} (u's entries after the torques), got {quoted(theirs)}: the "
                        f"graph's law controls differ from those this gait was solved with")


def _read_control(path: Path, block, system: HybridSystem) -> tuple[ControlPhase, ...]:
    if not isinstance(block, dict):
        raise SpecError(path, "control", "expected an object of <mode>_intervals and <mode>_dt")
    known = {f"{p.mode}_{k}" for p in system.phases for k in ("intervals", "dt")}
    for key in block:
        if key not in known:
            raise SpecError(path, f"control.{key}", f"unknown key; expected one of: "
                            f"{', '.join(sorted(known))}")
    phases = []
    for phase in system.phases:
        n = block.get(f"{phase.mode}_intervals", phase.intervals)
        dt = block.get(f"{phase.mode}_dt", phase.dt)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise SpecError(path, f"control.{phase.mode}_intervals",
                            f"expected a positive integer, got {quoted(n)}")
        if dt is not None and (isinstance(dt, bool) or not isinstance(dt, (int, float))
                               or not dt > 0 or not math.isfinite(dt)):
            raise SpecError(path, f"control.{phase.mode}_dt", f"expected a positive number of "
                            f"seconds or null, got {quoted(dt)}")
        if n > 1 and dt is None:
            raise SpecError(path, f"control.{phase.mode}_dt", "expected the interval duration "
                            "in s when there are several intervals")
        phases.append(ControlPhase(phase.mode, n, None if dt is None else float(dt)))
    return tuple(phases)


def _vector(path: Path, key: str, value, length: int) -> np.ndarray:
    if not isinstance(value, list):
        raise SpecError(path, key, f"expected a list of {length} numbers, got {type(value).__name__}")
    if len(value) != length:
        raise SpecError(path, key, f"expected {length} numbers, got {len(value)}")
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
            raise SpecError(path, f"{key}[{i}]", f"expected a finite number, got {quoted(item)}")
    return np.array(value, dtype=float)


def save_gait(path: str | Path, system: HybridSystem, x, u, metrics: dict, provenance: dict,
              period: int = 1) -> dict:
    """Write a gait file (all keys); ``graph`` is stored relative to the file's folder."""
    from .. import __version__
    path = Path(path).resolve()
    graph = Path(os.path.relpath(system.path.resolve(), path.parent))
    data = {
        "format": GAIT_FORMAT,
        "graph": graph.as_posix(),
        "slope_deg": float(system.terrain.slope_deg),
        "period": period,
        "control": control_block(system),
        "x": [float(v) for v in x],
        "u": [float(v) for v in u],
        **({"law_parameters": law_parameter_names(system)} if system.law_parameters else {}),
        "metrics": metrics,
        "provenance": {"hybridkit": __version__,
                       "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                       **provenance},
    }
    write_json_atomic(path, data)
    return data


def update_metrics(gait: Gait, metrics: dict, command: str) -> None:
    """``gait check --update``: the file's metrics recomputed by this version (e.g. after a
    metric's definition was corrected), x, u and the solve's provenance unchanged, the
    update recorded in ``provenance.metrics_updated``; written atomically."""
    from .. import __version__

    data = dict(gait.data)
    data["metrics"] = metrics
    provenance = data.get("provenance", {})
    if not isinstance(provenance, dict):
        raise SpecError(gait.path, "provenance", "expected a mapping (what made the gait), got "
                        f"{type(provenance).__name__}; --update keeps it and adds to it")
    data["provenance"] = {**provenance, "metrics_updated": {
        "hybridkit": __version__, "command": command,
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}}
    write_json_atomic(gait.path, data)
