"""Basin of attraction: closed-loop runs from a grid of perturbed starts (``hybridkit basin``).

Along two section coordinates i and j the start is perturbed relatively, as ``hybridkit run``
does: x(0) = x* (1 + p) element by element with p_i = a, p_j = b and the other entries zero,
a and b on an evenly spaced grid over [-range, range] (a coordinate with x*_i = 0 is therefore
not moved). Default axes: the first and the last section rate (on the running biped 4 and 7,
dhip_1 and dknee_2, its two largest). Each cell is a run of ``steps`` steps on the full nonlinear model
(hybridkit.control.closed_loop.run_closed_loop), reported by steps to settle or its failure (``fell``,
``diverged``, ``not_settled``); a run stops once its error is where the linear closed loop
cannot leave the settling tolerance (``settled_for_good``, as Table 3's runs), so
``steps_run`` may be fewer than ``steps``. Cells are independent tasks for an executor
(hybridkit.executor); a worker rebuilds and caches the gait and the designed controller.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..model.section import section_names, section_offset

__all__ = ["BasinMap", "basin_map", "default_axes", "settled_fraction", "write_basin"]

BASIN_FORMAT = "hybridkit.basin/1"
FAILURE_COLOURS = {"not_settled": (0.78, 0.78, 0.78), "diverged": (0.85, 0.33, 0.1),
                   "fell": (0.0, 0.0, 0.0)}
"""Cell colours of runs that did not settle; settled cells use viridis over 0..steps."""


@dataclass(frozen=True)
class BasinMap:
    """A computed map: ``cells[name]`` lists one dict per grid point, row-major in (b, a)."""

    gait: str
    axes: tuple[int, int]
    coordinates: tuple[str, str]
    x_star: list
    offsets: list
    steps: int
    controllers: list
    cells: dict
    seconds: float
    start_offset: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"format": BASIN_FORMAT, "gait": self.gait, "axes": list(self.axes),
                "coordinates": list(self.coordinates), "x_star": self.x_star,
                "perturbation": "x(0) = x* (1 + p) + start_offset, p[axes[0]] = a, "
                                "p[axes[1]] = b",
                "start_offset": self.start_offset, "offsets": self.offsets, "steps": self.steps, "seconds": round(self.seconds, 2),
                "controllers": [c | {"settled_fraction": settled_fraction(self.cells[c["name"]]),
                                     "cells": self.cells[c["name"]]} for c in self.controllers]}


def default_axes(n_state: int) -> tuple[int, int]:
    """The section coordinates a basin perturbs by default: the first and the last rate
    (n/2 and n - 1; on the running biped 4 and 7, dhip_1 and dknee_2, its two largest)."""
    return n_state // 2, n_state - 1


def _designed(gait_path: str, spec_path: str):
    """(gait, Poincare map, designed controller), cached per worker."""
    from ..controllers import load_controller
    from ..executor import worker_cache
    from .table3 import gait_and_map

    def build():
        gait, pmap, lin = gait_and_map(gait_path)
        controller, _ = load_controller(spec_path)
        controller.attach(gait.x, gait.u, lin.A, lin.B, pmap=pmap)
        return gait, pmap, controller
    return worker_cache(("basin", gait_path, spec_path), build)


def run_cell(task) -> dict:
    """Worker: one grid point. ``task`` = (gait, spec, name, (i, j), (a, b), steps, offset)."""
    from .closed_loop import run_closed_loop, settled_for_good

    gait_path, spec_path, name, (i, j), (a, b), steps, offset = task
    gait, pmap, controller = _designed(gait_path, spec_path)
    p = np.zeros(len(gait.x))
    p[i], p[j] = a, b
    run = run_closed_loop(gait, controller, p, steps, offset=np.array(offset), pmap=pmap,
                          stop_within=settled_for_good(controller))
    return {"controller": name, "a": a, "b": b, "status": run.status.value,
            "settled_at": run.settled_at, "steps_run": len(run.steps) - 1,
            "final_error": run.steps[-1]["error"]}


def basin_map(gait_path, specs, *, axes=None, span: float = 0.1, grid: int = 11,
              steps: int = 50, start_offset=(), executor=None, workers: int | None = None,
              progress=None) -> BasinMap:
    """Run every controller spec of ``specs`` from each of grid x grid perturbed starts,
    each also offset by the (name, value) pairs of ``start_offset`` (absolute, section units).

    Raises SpecError for axes outside the section or an unknown offset coordinate,
    DesignError when a design is impossible.
    """
    from ..controllers import DesignError, load_controller
    from ..executor import LocalExecutor
    from ..gait.file import load_gait
    from .closed_loop import design_controller

    started = time.perf_counter()
    given, gait_path = gait_path, str(Path(gait_path).resolve())
    gait = load_gait(gait_path)
    names = section_names(gait.system)
    try:
        offset = tuple(section_offset(gait.system, start_offset).tolist())
    except ValueError as exc:
        raise SpecError(given, "--offset", str(exc)) from None
    i, j = (int(a) for a in (default_axes(len(names)) if axes is None else axes))
    if len({i, j}) != 2 or not all(0 <= k < len(names) for k in (i, j)):
        raise SpecError(given, "--axes", f"expected two distinct section coordinates in "
                        f"0..{len(names) - 1} ({', '.join(names)}), got {i} {j}")
    controllers = []
    for spec, name in zip(specs, controller_names(specs)):
        controller, doc = load_controller(spec)
        try:
            design_controller(controller, gait)       # fail early, and describe the design
        except DesignError as exc:
            raise DesignError(f"{spec}: design failed: {exc}") from None
        controllers.append({"name": name,
                            "spec": str(Path(spec).resolve()), "class": doc["class"],
                            "params": doc.get("params") or {}, "design": controller.describe()})
    offsets = [float(v) for v in np.linspace(-span, span, grid)]
    tasks = [(gait_path, c["spec"], c["name"], (i, j), (a, b), steps, offset)
             for c in controllers for b in offsets for a in offsets]
    if executor is None:
        with LocalExecutor(workers) as local:
            results = _map(local, tasks, grid, steps, progress)
    else:
        results = _map(executor, tasks, grid, steps, progress)
    cells = {c["name"]: [r for r in results if r["controller"] == c["name"]] for c in controllers}
    return BasinMap(gait_path, (i, j), (names[i], names[j]), [float(v) for v in gait.x],
                    offsets, steps, controllers, cells, time.perf_counter() - started,
                    dict(start_offset))


def _map(executor, tasks, grid, steps, progress):
    if progress:
        progress(f"basin: {len(tasks) // grid ** 2} controller(s) x {grid}^2 starts, {steps} "
                 f"steps each, on {executor!r}")
    return executor.map(run_cell, tasks, progress=progress, label="basin cells")


def controller_names(specs) -> list[str]:
    """Each spec's map name: its file stem, made unique with _2, _3, ..."""
    names = []
    for spec in specs:
        stem = Path(spec).stem
        name, n = stem, 2
        while name in names:
            name, n = f"{stem}_{n}", n + 1
        names.append(name)
    return names


def output_names(specs) -> list[str]:
    """The files :func:`write_basin` writes into its folder."""
    return ["basin.json", "basin.csv"] + [f"basin_{name}.{fmt}" for name in controller_names(specs)
                                          for fmt in ("png", "svg")]


def settled_fraction(cells) -> float:
    return sum(c["status"] == "settled" for c in cells) / len(cells)


def write_basin(outdir, basin: BasinMap) -> list[Path]:
    """basin.json, basin.csv and basin_<controller>.png/.svg in ``outdir`` (atomically)."""
    from ..files import atomic_open, write_json_atomic

    outdir = Path(outdir)
    written = [outdir / "basin.json", outdir / "basin.csv"]
    write_json_atomic(written[0], basin.to_json())
    with atomic_open(written[1], "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", f"a ({basin.coordinates[0]})", f"b ({basin.coordinates[1]})",
                    "status", "settled_at", "steps_run", "final_error"])
        for c in basin.controllers:
            for cell in basin.cells[c["name"]]:
                w.writerow([c["name"], f"{cell['a']:.6g}", f"{cell['b']:.6g}", cell["status"],
                            "" if cell["settled_at"] is None else cell["settled_at"],
                            cell["steps_run"], f"{cell['final_error']:.6g}"])
    for c in basin.controllers:
        written += _plot(outdir, basin, c)
    return written


def _plot(outdir: Path, basin: BasinMap, controller: dict) -> list[Path]:
    """One image (PNG and SVG): cells coloured by steps to settle, failures in fixed colours."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from ..figures.output import save_figure

    n = len(basin.offsets)
    cells = basin.cells[controller["name"]]
    cmap = colormaps["viridis"]
    rgb = np.zeros((n, n, 3))
    for k, cell in enumerate(cells):
        row, col = divmod(k, n)
        rgb[row, col] = (cmap(cell["settled_at"] / basin.steps)[:3] if cell["status"] == "settled"
                         else FAILURE_COLOURS.get(cell["status"], (1.0, 0.0, 1.0)))
    half = (basin.offsets[1] - basin.offsets[0]) / 2 * 100
    lo, hi = basin.offsets[0] * 100 - half, basin.offsets[-1] * 100 + half
    fig = Figure(figsize=(5.6, 4.4))
    ax = fig.add_subplot()
    ax.imshow(rgb, origin="lower", extent=(lo, hi, lo, hi), interpolation="nearest")
    ax.plot(0, 0, "w+", markersize=10)
    ax.set_xlabel(f"{basin.coordinates[0]}: relative perturbation (%)")
    ax.set_ylabel(f"{basin.coordinates[1]}: relative perturbation (%)")
    ax.set_title(f"{controller['name']} ({controller['class']}): "
                 f"{settled_fraction(cells):.0%} settle within {basin.steps} steps", fontsize=9)
    fig.colorbar(ScalarMappable(norm=Normalize(0, basin.steps), cmap=cmap), ax=ax,
                 label="steps to settle")
    ax.legend(handles=[Patch(color=c, label=s.replace("_", " ")) for s, c in FAILURE_COLOURS.items()],
              loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    return save_figure(fig, outdir / f"basin_{controller['name']}")
