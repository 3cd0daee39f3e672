"""The experiments of the paper as cacheable steps, and the two-stage plan that runs them.

A :class:`Step` names a kind (a function of this module), JSON parameters and input files by
role; its cache key hashes all three (:func:`hybridkit.reproduce.cache.step_key`). Stage 1
holds the gaits of Table 2 (re-simulated in ``--quick``, re-solved warm-started otherwise) and
the sweeps (slope, Figure 5; interval size, Figure 6d); stage 2 the closed-loop runs of
Figures 7-12 and Table 3, on the gait files stage 1 produced. Steps write into a folder and
return a JSON result; light steps go to an executor (hybridkit.executor), the sweeps run here
and hand their own tasks to it.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data import data_path
from ..errors import SimulationError, SpecError

__all__ = ["GAITS", "RUNS", "TABLE3_GAIT", "Step", "execute", "plan_stage1", "plan_stage2", "repo_file"]

ROOT = Path(__file__).resolve().parents[2]
"""The checkout, when hybridkit runs from one (docs/results and scripts/ live there)."""


@dataclass(frozen=True)
class GaitCase:
    """A gait of Table 2: label, shipped file, the paper's gait kind (paper.GAIT_VALUES)."""

    label: str
    file: str
    kind: str
    title: str


GAITS = (
    GaitCase("level", "running_level.json", "level", "constant torques, level (default gait)"),
    GaitCase("level_mincot", "running_level_mincot.json", "level",
             "constant torques, level (lowest COT found)"),
    GaitCase("slope5", "running_slope5.json", "slope5", "constant torques, 5 deg uphill"),
    GaitCase("var4", "running_level_var4.json", "var4", "stance 0.02 s x 4 / flight 0.04 s x 4"),
    GaitCase("var8", "running_level_var8.json", "var8", "stance 0.01 s x 8 / flight 0.02 s x 8"),
    GaitCase("table3", "running_level_table3.json", "level",
             "constant torques, level (the Table 3 gait: event margins and robust rounds for "
             "the paper's controllers, issue 18)"),
)
TABLE3_GAIT = "table3"
"""The gait of Table 3 and of the level closed-loop figures (Figs. 7, 11, 12); the default
gait's table is kept in docs/results/table3_default.csv."""


@dataclass(frozen=True)
class RunCase:
    """A closed-loop run: gait label, controller spec (shipped), start perturbation, figure."""

    label: str
    gait: str
    controller: str
    perturb: float
    figure: str
    html: bool = False


RUNS = (
    RunCase("pp_level_5", TABLE3_GAIT, "pole_placement.yaml", 0.05, "Figure 7"),
    RunCase("pp_level_10", TABLE3_GAIT, "pole_placement.yaml", 0.10, "Table 3, r = 0.2"),
    RunCase("dlqr_level_5", TABLE3_GAIT, "dlqr_running.yaml", 0.05, "DLQR (eq. 27)", html=True),
    RunCase("dlqr_level_10", TABLE3_GAIT, "dlqr_running.yaml", 0.10, "DLQR (eq. 27)"),
    RunCase("pp_slope5_5", "slope5", "pole_placement.yaml", 0.05, "Figure 8"),
    RunCase("dlqr_slope5_5", "slope5", "dlqr.yaml", 0.05, "Figure 8 with DLQR"),
    RunCase("ogy_linear_level_5", TABLE3_GAIT, "ogy_linear.yaml", 0.05, "Figure 11"),
    RunCase("ogy_nonlinear_level_5", TABLE3_GAIT, "ogy_nonlinear.yaml", 0.05, "Figure 12"),
    RunCase("ogy_linear_level_10", TABLE3_GAIT, "ogy_linear.yaml", 0.10, "Table 3, r = 0.2"),
    RunCase("ogy_nonlinear_level_10", TABLE3_GAIT, "ogy_nonlinear.yaml", 0.10,
            "Table 3, r = 0.2"),
    RunCase("delayed_level_5", TABLE3_GAIT, "delayed_feedback.yaml", 0.05, "TDFC (section 4.2)"),
    RunCase("delayed_slope5_5", "slope5", "delayed_feedback.yaml", 0.05, "TDFC (section 4.2)"),
    RunCase("pp_var8_5", "var8", "pole_placement.yaml", 0.05, "Figures 9b, 10"),
    RunCase("dlqr_var8_5", "var8", "dlqr.yaml", 0.05, "Figures 9b, 10 with DLQR"),
    RunCase("ogy_linear_var8_5", "var8", "ogy_linear.yaml", 0.05, "OGY with 48 controls"),
)
RUN_STEPS = 50
"""Steps of every closed-loop run (Table 3's horizon)."""
PLOT_STEPS = 15
"""Steps drawn in a run's figures (Figures 7, 8, 11, 12), more if it settles later."""


@dataclass(frozen=True)
class Step:
    """A unit of cached work: ``kind`` (a function in :data:`KINDS`), parameters, input files.

    ``pooled`` steps go to the executor; the others run in this process with it.
    """

    name: str
    kind: str
    params: dict
    files: dict = field(default_factory=dict)
    pooled: bool = True


def repo_file(*parts: str) -> Path | None:
    """A file of the checkout (docs/results, scripts), or None when absent."""
    path = ROOT.joinpath(*parts)
    return path if path.is_file() else None


def shipped_gait(name: str) -> Path | None:
    try:
        return data_path("gaits", name)
    except FileNotFoundError:
        return None


def plan_stage1(quick: bool) -> tuple[list[Step], dict]:
    """Gait and sweep steps; also returns {gait label: reason} for gaits not available."""
    steps, missing = [], {}
    for case in GAITS:
        path = shipped_gait(case.file)
        if path is None:
            missing[case.label] = f"gaits/{case.file} is not shipped yet"
            continue
        steps.append(Step(f"gait-{case.label}", "gait_check" if quick else "gait_solve",
                          {"label": case.label}, {"gait": path}))
    slope_csv = repo_file("docs", "results", "cot_vs_slope.csv")
    slope_start = shipped_gait("running_level_mincot.json")  # the lowest-COT branch
    if quick:
        steps.append(Step("slope-sweep", "sweep_csv", {"sweep": "slope"},
                          {"csv": slope_csv} if slope_csv else {}))
    else:
        slopes, skipped = _solved_slopes(slope_csv) if slope_csv else (DEFAULT_SLOPES, [])
        steps.append(Step("slope-sweep", "slope_sweep", {"slopes": slopes, "skipped": skipped},
                          {"gait": slope_start}, pooled=False))
    interval_csv = repo_file("docs", "results", "cot_vs_intervals.csv")
    script = repo_file("scripts", "cot_vs_intervals.py")
    mincot = shipped_gait("running_level_mincot.json")
    if quick or script is None or mincot is None:
        steps.append(Step("interval-sweep", "sweep_csv", {"sweep": "intervals"},
                          {"csv": interval_csv} if interval_csv else {}))
    else:
        steps.append(Step("interval-sweep", "interval_sweep", {},
                          {"script": script, "gait": mincot}, pooled=False))
    return steps, missing


def plan_stage2(quick: bool, gait_files: dict) -> list[Step]:
    """Closed-loop runs and Table 3 on the gait files of stage 1 ({label: path})."""
    from .. import controllers
    specs = Path(controllers.__file__).parent
    steps = []
    for case in RUNS:
        if case.gait in gait_files:
            steps.append(Step(f"run-{case.label}", "closed_loop",
                              {"label": case.label, "gait_label": case.gait,
                               "perturb": case.perturb, "steps": RUN_STEPS,
                               "plot_steps": PLOT_STEPS, "html": case.html},
                              {"gait": gait_files[case.gait], "controller": specs / case.controller}))
    if TABLE3_GAIT in gait_files:
        if quick:
            table = repo_file("docs", "results", "table3.csv")
            steps.append(Step("table3", "table3_csv", {}, {"csv": table} if table else {}))
        else:
            steps.append(Step("table3", "table3_run", {"steps": RUN_STEPS},
                              {"gait": gait_files[TABLE3_GAIT]}, pooled=False))
    return steps


def execute(item, executor=None) -> dict:
    """Worker: ``item`` = (kind, params, files, folder); runs the step, returns its result."""
    kind, params, files, folder = item
    start = time.perf_counter()
    result = KINDS[kind](params, {k: Path(v) for k, v in files.items()}, Path(folder), executor)
    result["seconds"] = round(time.perf_counter() - start, 2)
    return result


def copy_gait(source: Path, target: Path, folder: Path | None = None) -> None:
    """Copy a gait file, its ``graph`` re-pointed from ``folder`` (default ``target``'s: the
    folder the copy will finally live in, when it is written to a staging place first)."""
    from ..gait.file import write_json_atomic

    data = json.loads(Path(source).read_text())
    graph = (Path(source).parent / data["graph"]).resolve()
    folder = Path(target).parent if folder is None else Path(folder)
    data["graph"] = Path(os.path.relpath(graph, folder.resolve())).as_posix()
    write_json_atomic(target, data)


# --- stage 1: gaits ------------------------------------------------------------------------

def _gait_check(params, files, folder, executor=None) -> dict:
    """Re-simulate a shipped gait (no re-solve): metrics, TDFC verdict, figures."""
    copy_gait(files["gait"], folder / "gait.json")
    out = _gait_report(folder / "gait.json", folder)
    out["source"] = f"shipped gaits/{files['gait'].name}, re-simulated"
    return out


def _gait_solve(params, files, folder, executor=None) -> dict:
    """Re-solve a shipped gait with solve_gait warm-started from it, then as _gait_check.

    The shipped file's constraints are reused; a gait shipped with a robustness check
    (``provenance.robust``) keeps the re-solved one only if that controller still settles
    from x* (1 +- p), else the shipped gait is used."""
    from ..gait.file import load_gait, save_gait
    from ..gait.metrics import gait_metrics
    from ..gait.shooting import GaitConstraints
    from ..gait.solve import solve_gait
    from ..gait.verify import solved_by_newton
    from ..map.poincare import PoincareMap

    shipped = load_gait(files["gait"])
    if shipped.period != 1:
        raise ValueError(f"{files['gait']}: re-solving period-{shipped.period} gaits is not "
                         "supported here")
    if solved_by_newton(shipped):
        raise ValueError(f"{files['gait']}: found by Newton's method on the map (its "
                         "provenance's solver), which the NLP's re-solve would not repeat")
    prov = shipped.data.get("provenance", {})
    system = shipped.system
    try:
        constraints = GaitConstraints.from_record(prov.get("constraints", {}))
    except ValueError as exc:
        raise SpecError(files["gait"], "provenance", str(exc)) from None
    start = time.perf_counter()
    try:                                     # the recorded constraints checked against the robot
        fp = solve_gait(system, constraints, initial=(shipped.x, shipped.u), progress=lambda m: None)
    except ValueError as exc:
        raise SpecError(files["gait"], "provenance.constraints", str(exc)) from None
    seconds = time.perf_counter() - start
    name = f"gaits/{files['gait'].name}"
    verdict = _robust(system, fp, prov.get("robust")) if fp.success else fp.message
    if fp.success and verdict is None:
        metrics = gait_metrics(PoincareMap(system), fp.x, fp.u)
        save_gait(folder / "gait.json", system, fp.x, fp.u, metrics.file_block(),
                  {"solver": "solve_gait warm-started by hybridkit reproduce",
                   "warm_start": name, "seconds": round(seconds, 2),
                   "constraints": prov.get("constraints", {}), "robust": prov.get("robust")})
        source = f"re-solved from shipped {name} in {seconds:.0f} s ({fp.message})"
    else:
        copy_gait(files["gait"], folder / "gait.json")
        source = f"re-solve from {name} not kept ({verdict}); the shipped gait is used"
    out = _gait_report(folder / "gait.json", folder)
    out["source"] = source
    out["resolved"] = bool(fp.success and verdict is None)
    return out


def _robust(system, fp, robust: dict | None) -> str | None:
    """None if the shipped robustness controller settles the gait ``fp`` from x* (1 +- p)
    within RUN_STEPS steps (or none was asked for), else why not."""
    if not robust:
        return None
    from .. import controllers
    from ..control.closed_loop import design_controller, run_closed_loop
    from ..controllers import DesignError, load_controller
    from ..gait.file import Gait

    spec = Path(controllers.__file__).parent / Path(robust.get("controller")
                                                    or "pole_placement.yaml").name
    gait = Gait(path=None, system=system, x=fp.x, u=fp.u, period=1, data={})
    for sign in (1.0, -1.0):
        controller, _ = load_controller(spec)
        try:
            design_controller(controller, gait)
        except DesignError as exc:
            return f"{spec.name}: design failed ({exc})"
        run = run_closed_loop(gait, controller, sign * robust["perturb"], RUN_STEPS)
        if not run.settled:
            return f"{spec.name} from {sign * robust['perturb']:+.0%}: {run.status}"
    return None


def _gait_report(path: Path, folder: Path) -> dict:
    from ..figures import (
        effort_plot,
        eigenvalue_plot,
        phase_portrait,
        save_figure,
        stick_diagram,
    )
    from ..gait.file import load_gait
    from ..gait.metrics import gait_metrics, real_eigenvalues_above_one, tdfc_verdict
    from ..map.poincare import PoincareMap

    gait = load_gait(path)
    metrics = gait_metrics(PoincareMap(gait.system), gait.x, gait.u, gait.period)
    eig = metrics.eigenvalues
    out = {"metrics": metrics.file_block(), "tdfc": tdfc_verdict(eig),
           "real_eigenvalues_above_one": real_eigenvalues_above_one(eig),
           "max_torque": float(np.max(np.abs(   # N m, every step's: not a law's parameters
               gait.u.reshape(gait.period, -1)[:, :gait.system.n_torque_controls]), initial=0.0)),
           "n_controls": int(gait.u.size),
           "slope_deg": gait.system.terrain.slope_deg,
           "control": {p.mode: {"intervals": p.intervals, "dt": p.dt} for p in gait.system.phases},
           "figures": {}}
    for name, draw in (("stick", stick_diagram), ("phase", lambda g: phase_portrait(g, steps=6)),
                       ("effort", effort_plot), ("eigenvalues", eigenvalue_plot)):
        save_figure(draw(gait).figure, folder / name)
        out["figures"][name] = f"{name}.png"
    return out


# --- stage 1: sweeps -----------------------------------------------------------------------

DEFAULT_SLOPES = [-5.0, -2.5, 0.0, 2.5, 5.0, 7.5, 10.0]
"""Slopes of the full run's sweep when no shipped sweep lists them (degrees)."""


def _solved_slopes(path: Path) -> tuple[list[float], list[float]]:
    """(slopes the shipped sweep solved, slopes it did not): the full run re-solves the
    first and lists the second as not re-attempted (their halvings take many minutes)."""
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return ([float(r["slope_deg"]) for r in rows if r["cot"]],
            [float(r["slope_deg"]) for r in rows if not r["cot"]])


def _sweep_csv(params, files, folder, executor=None) -> dict:
    """A shipped sweep CSV (Figure 5 or 6d): its rows and figure, or 'not available'."""
    from ..figures import cot_intervals_plot, cot_slope_plot, save_figure

    sweep = params["sweep"]
    if "csv" not in files:
        script = "cot_vs_slope.py" if sweep == "slope" else "cot_vs_intervals.py"
        return {"available": False, "reason": f"docs/results/cot_vs_{sweep}.csv is not shipped "
                f"(made by scripts/{script})"}
    shutil.copyfile(files["csv"], folder / "sweep.csv")
    draw = cot_slope_plot if sweep == "slope" else cot_intervals_plot
    save_figure(draw(folder / "sweep.csv").figure, folder / "sweep")
    with (folder / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return {"available": True, "source": f"shipped docs/results/{files['csv'].name}",
            "rows": rows, "figure": "sweep.png", "csv": "sweep.csv"}


def _slope_sweep(params, files, folder, executor=None) -> dict:
    """Re-run the COT-versus-slope continuation (hybridkit.gait.sweeps.slope_sweep)."""
    from ..figures import cot_slope_plot, save_figure
    from ..gait.file import load_gait
    from ..gait.shooting import GaitConstraints
    from ..gait.sweeps import SweepPoint, slope_sweep, write_sweep_csv
    from .progress import bar

    gait = load_gait(files["gait"])
    system = gait.system
    friction = gait.data.get("provenance", {}).get("constraints", {}).get("friction")
    constraints = GaitConstraints(speed=system.gait.speed, clearance=system.gait.clearance,
                                  friction=friction)
    points = slope_sweep(system, gait.x, gait.u, params["slopes"], constraints,
                         executor=executor, progress=bar("slope sweep"))
    points += [SweepPoint(s, None, None, "not re-attempted") for s in params["skipped"]]
    write_sweep_csv(folder / "sweep.csv", sorted(points, key=lambda p: p.slope_deg))
    save_figure(cot_slope_plot(folder / "sweep.csv").figure, folder / "sweep")
    with (folder / "sweep.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    skipped = ", ".join(f"{s:g}" for s in params["skipped"])
    return {"available": True, "source": "re-solved by continuation from gaits/"
            f"{files['gait'].name} (hybridkit.gait.sweeps.slope_sweep)"
            + (f"; {skipped} deg not re-attempted (unsolved in the shipped sweep)"
               if skipped else ""), "rows": rows,
            "figure": "sweep.png", "csv": "sweep.csv"}


def _interval_sweep(params, files, folder, executor=None) -> dict:
    """Re-run scripts/cot_vs_intervals.py (continuation in the number of intervals)."""
    import subprocess

    from ..figures import cot_intervals_plot, save_figure

    command = [sys.executable, str(files["script"]), str(files["gait"]), "-o", str(folder)]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    table = folder / "cot_vs_intervals.csv"
    save_figure(cot_intervals_plot(table).figure, folder / "sweep")
    with table.open() as fh:
        rows = list(csv.DictReader(fh))
    return {"available": True, "source": f"re-run: python scripts/{files['script'].name} "
            f"gaits/{files['gait'].name}", "rows": rows, "figure": "sweep.png",
            "csv": table.name}


# --- stage 2: runs and Table 3 -------------------------------------------------------------

def _closed_loop(params, files, folder, executor=None) -> dict:
    """A closed-loop run: run file, phase portrait and control effort, optional animation."""
    from ..control.closed_loop import design_controller, run_closed_loop
    from ..controllers import DesignError, load_controller
    from ..figures import effort_plot, phase_portrait, save_figure
    from ..gait.file import load_gait, write_json_atomic
    from ..simulation.trajectory import Source
    from ..viz.meshcat_player import write_run_html
    from ..viz.playback import playback_from_records

    gait = load_gait(files["gait"])
    controller, spec = load_controller(files["controller"])
    base = {"controller": spec["class"], "spec": files["controller"].name,
            "perturb": params["perturb"]}
    try:
        design_controller(controller, gait)
    except DesignError as exc:
        return base | {"status": "design_failed", "message": str(exc), "settled_at": None}
    run = run_closed_loop(gait, controller, params["perturb"], params["steps"],
                          record=params["html"])
    data = run.to_json(f"../gaits/{params['gait_label']}.json",
                       {"class": spec["class"], "params": spec.get("params", {}),
                        "design": controller.describe()}, params["perturb"])
    write_json_atomic(folder / "run.json", data)
    done = sum(1 for s in data["steps"] if s["u"] is not None)
    n_torques = gait.system.n_torque_controls         # u's torques (N m), then a law's parameters
    out = base | {"status": run.status.value, "settled_at": run.settled_at, "design": controller.describe(),
                  "errors": [s["error"] for s in data["steps"]], "steps_done": done,
                  "last_message": data["steps"][-1].get("message", ""), "figures": {},
                  "max_torque": max((float(np.max(np.abs(s["u"][:n_torques]), initial=0.0))
                                     for s in data["steps"] if s["u"] is not None),
                                    default=None)}
    if done:
        source = Source(folder / "run.json", gait, data)
        shown = min(done, max(params["plot_steps"], (run.settled_at or 0) + 2))
        try:
            for name, draw in (("phase", phase_portrait), ("effort", effort_plot)):
                save_figure(draw(source, steps=shown).figure, folder / name)
                out["figures"][name] = f"{name}.png"
            out["plotted_steps"] = shown
        except SimulationError as exc:            # e.g. the first step failed at once
            out["figure_note"] = f"no figure: {exc}"
    if params["html"] and done:
        write_run_html(folder / "animation.html", playback_from_records(
            files["gait"], gait.system, run.records, data["steps"][-1]["status"]))
        out["animation"] = "animation.html"
    return out


def _table3_csv(params, files, folder, executor=None) -> dict:
    """Table 3 from the shipped docs/results/table3.csv (hybridkit table3 output)."""
    if "csv" not in files:
        return {"available": False, "reason": "docs/results/table3.csv is not shipped; run "
                "without --quick (or hybridkit table3 gaits/running_level_table3.json -o "
                "docs/results/table3.csv)"}
    shutil.copyfile(files["csv"], folder / "table3.csv")
    return _table3_result(folder / "table3.csv") | {
        "source": "shipped docs/results/table3.csv"}


def _table3_run(params, files, folder, executor=None) -> dict:
    """Re-run Table 3 (hybridkit.control.table3.table3) on the Table 3 gait."""
    from ..control.table3 import table3, write_table3
    from .progress import bar

    rows, spread = table3(files["gait"], steps=params["steps"], executor=executor,
                          progress=bar("table3"))
    write_table3(folder / "table3.csv", rows, spread)
    return _table3_result(folder / "table3.csv") | {
        "source": f"re-run on gaits/{files['gait'].name} (hybridkit.control.table3.table3)",
        "spread": {k: v for k, v in spread.items()}}


def _table3_result(path: Path) -> dict:
    """Rows {r: six cells} and the DLQR extension read back from a table3 CSV."""
    from ..control.table3 import COLUMNS

    rows, dlqr = {}, {}
    with path.open() as fh:
        for row in csv.DictReader(fh):
            rows[row["r"]] = [_cell(row[c]) for c in COLUMNS]
            dlqr = {"5": _cell(row.get("dlqr_5", "")), "10": _cell(row.get("dlqr_10", ""))}
    return {"available": True, "rows": rows, "dlqr": dlqr, "csv": "table3.csv"}


def _cell(text: str):
    return int(text) if text.strip().isdigit() else text


KINDS = {"gait_check": _gait_check, "gait_solve": _gait_solve, "sweep_csv": _sweep_csv,
         "slope_sweep": _slope_sweep, "interval_sweep": _interval_sweep, "closed_loop": _closed_loop, "table3_csv": _table3_csv,
         "table3_run": _table3_run}
