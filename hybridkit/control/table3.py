"""The paper's Table 3: steps to settle versus the largest closed-loop pole.

For r in {0, 0.1, ..., 0.9}: pole placement with poles spread in [0, r] (eq. 26), linear and
nonlinear generalised OGY with spectral radius r (eqs. 30, 33), each from 5 % and 10 %
perturbed starts, 50 steps at most; "Divergent" when the run does not settle (the paper's
word for anything but settled). The OGY cells use the manifold of median gain among nine
(``select: median_gain``); ``spread`` reports all nine per cell: best, median, fraction
settled. Extra columns to the right: the OGY settled fractions and a DLQR extension
(``DLQR_SPEC``), one result per perturbation, and the same for each extra controller
spec (``controllers``, e.g. a user's ``module:Class``). The state-feedback cells record
which eigenvector rule the pole placement took (``eigenvectors: auto`` decides it on the full
model), in the CSV and the Markdown table. Runs are independent and go to an
executor (hybridkit.executor): a local process pool by default, or a Dask cluster.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..files import atomic_open, write_text_atomic

__all__ = ["RADII", "PAPER_TABLE3", "table3", "write_table3", "markdown_table3", "dlqr_extension",
           "cell_matches"]

RADII = tuple(round(0.1 * k, 1) for k in range(10))
PERTURBATIONS = (0.05, 0.10)
CANDIDATES = 9
COLUMNS = ("state_feedback_5", "linear_ogy_5", "nonlinear_ogy_5",
           "state_feedback_10", "linear_ogy_10", "nonlinear_ogy_10")
D = "Divergent"
DLQR_SPEC = "dlqr_running.yaml"
"""The DLQR extension's spec (in the controllers folder; weights tuned for the running gaits
by scripts/tune_dlqr.py): one result per perturbation."""
STATE_FEEDBACK_RULES = "state_feedback_eigenvectors"
"""``spread`` key: {r: [eigenvector rule of the 5 % cell, of the 10 % cell]}."""
BEYOND_EFFORT = "effort_ratio"
"""``spread`` key: per r, each cell's largest |u| / URDF effort over its run (None: no run)."""
RULE_TAGS = {"least_effort": "LE", "robust": "P", "deadbeat": "DB"}
PAPER_TABLE3 = {
    0.0: (7, 5, 10, D, D, D), 0.1: (6, 6, 12, D, D, D), 0.2: (6, 6, D, 8, 6, D),
    0.3: (7, 6, 10, 7, 8, D), 0.4: (7, 6, 9, 8, 7, D), 0.5: (7, 6, 9, 11, 7, 15),
    0.6: (9, 6, 10, 11, 8, D), 0.7: (11, 11, 12, D, 12, D), 0.8: (D, 23, 18, D, D, D),
    0.9: (D, D, 37, D, D, D)}


def cell_matches(ours, paper, tolerance: int = 2) -> bool:
    """A Table 3 cell matches the paper's: both Divergent, or both settled within
    ``tolerance`` steps of each other (issue 18's count, scripts/table3_score.py)."""
    if ours == D or paper == D:
        return ours == paper
    return abs(ours - paper) <= tolerance


def gait_and_map(gait_path: str):
    """The gait, its Poincare map and the exact linearisation at its fixed point, built once
    per worker (hybridkit.executor.worker_cache)."""
    from ..executor import worker_cache
    from ..gait.file import load_gait
    from ..map.linearize import linearize
    from ..map.poincare import PoincareMap

    def build():
        gait = load_gait(gait_path)
        pmap = PoincareMap(gait.system)
        return gait, pmap, linearize(pmap, gait.x, gait.u)
    return worker_cache(("gait", gait_path), build)


def _run_one(task):
    """Worker: design one controller on the gait and run it from each perturbation (one
    design for both, so a task is a controller, not a run); a list of results, one per
    perturbation, each under its own single-perturbation ``task`` (:func:`_key`).

    ``task`` = (gait path, class, params, perturbations, steps[, module search folders])."""
    gait_path, cls, params, perturbations, steps = task[:5]
    search = tuple(task[5]) if len(task) > 5 else ()
    return [_run(gait_path, cls, params, p, steps, search) for p in perturbations]


def _run(gait_path, cls, params, perturb, steps, search):
    """One run from x* (1 + perturb): settled_at, status, the largest |u| / effort and, for
    pole placement, the eigenvector rule."""
    from .closed_loop import run_closed_loop, settled_for_good

    task = (gait_path, cls, params, perturb, steps) + ((search,) if search else ())
    gait, pmap, lin = gait_and_map(gait_path)
    controller = _designed(gait_path, cls, params, search)
    if isinstance(controller, str):
        return {"task": task, "settled_at": None, "status": f"design failed: {controller}"}
    result = run_closed_loop(gait, controller, perturb, steps, pmap=pmap,
                             stop_within=settled_for_good(controller))
    efforts = gait.system.control_efforts()
    asked = [np.max(np.abs(s["u"]) / efforts) for s in result.steps if s["u"]]
    out = {"task": task, "settled_at": result.settled_at, "status": result.status.value,
           "effort_ratio": float(max(asked)) if asked else None}
    rule = controller.describe().get("eigenvectors")
    if rule is not None:                          # pole placement: which eigenvectors
        out["eigenvectors"] = rule
    return out


def _designed(gait_path, cls, params, search):
    """The controller designed on the gait, or the DesignError's message. The table's own
    designs (built-in classes, no module search folders) are kept per worker: the 5 % and
    10 % runs share one (a least-effort pole placement takes 1-2 s) and ``reset`` clears a
    built-in's run state. Extension specs are designed per run."""
    from ..controllers import DesignError, controller_from
    from ..executor import worker_cache

    def build():
        gait, pmap, lin = gait_and_map(gait_path)
        controller = controller_from(cls, params, search=search)
        try:
            return controller.attach(gait.x, gait.u, lin.A, lin.B, pmap=pmap)
        except DesignError as exc:
            return str(exc)
    if search:
        return build()
    return worker_cache(("design", gait_path, cls, json.dumps(params, sort_keys=True)), build)


def dlqr_extension() -> dict:
    """The DLQR extension column's parameters, read from :data:`DLQR_SPEC`."""
    from .. import controllers
    from ..controllers import load_controller
    _, doc = load_controller(str(Path(controllers.__file__).parent / DLQR_SPEC))
    return dict(doc.get("params") or {})


def extension_name(spec_path) -> str:
    """The column name of an extra controller: its spec's file stem."""
    return Path(spec_path).stem


def table3(gait_path, *, workers: int | None = None, steps: int = 50, progress=None,
           executor=None, controllers=()):
    """(rows, spread): rows[r] = six cells (int steps or "Divergent"); spread per OGY cell.

    ``executor`` (hybridkit.executor; default a LocalExecutor of ``workers`` processes) runs
    the tasks; ``controllers`` are extra spec paths, each run once per perturbation and
    reported as ``spread["<spec stem>_<p>"]`` like the DLQR extension."""
    from ..controllers import controller_search, load_controller
    from ..executor import LocalExecutor

    gait_path = str(Path(gait_path).resolve())
    extensions = []
    for spec in controllers:
        _, doc = load_controller(spec)                # validates the spec, imports its class
        extensions.append((extension_name(spec), doc["class"], doc.get("params") or {},
                           controller_search(spec)))
    dlqr = dlqr_extension()
    tasks = []                                  # one per controller, run from both starts
    for r in RADII:
        tasks.append((gait_path, "PolePlacement", {"radius": r}, PERTURBATIONS, steps))
        for cls in ("LinearOGY", "NonlinearOGY"):
            for i in range(CANDIDATES):
                tasks.append((gait_path, cls, {"radius": r, "candidates": CANDIDATES,
                                               "select": "index", "index": i}, PERTURBATIONS, steps))
    tasks.append((gait_path, "DLQR", dlqr, PERTURBATIONS, steps))
    tasks += [(gait_path, cls, params, PERTURBATIONS, steps, search)
              for _, cls, params, search in extensions]
    if executor is None:
        with LocalExecutor(workers) as local:
            done = local.map(_run_one, tasks, progress=progress, label="table3 controllers")
    else:
        done = executor.map(_run_one, tasks, progress=progress, label="table3 controllers")
    done = [res for runs in done for res in runs]
    results = {_key(res["task"]): res for res in done}
    rows, spread = {}, {}
    rules_by_radius, beyond = {}, {}
    for r in RADII:
        cells, rules, over = [], [], []
        for p in PERTURBATIONS:
            pp = results[_key((gait_path, "PolePlacement", {"radius": r}, p, steps))]
            cells.append(_cell(pp["settled_at"]))
            over.append(pp.get("effort_ratio"))
            rules.append(pp.get("eigenvectors") or ("deadbeat" if r == 0 else None))
            for cls in ("LinearOGY", "NonlinearOGY"):
                runs = [results[_key((gait_path, cls, {"radius": r, "candidates": CANDIDATES,
                                                       "select": "index", "index": i}, p, steps))]
                        for i in range(CANDIDATES)]
                median_index = _median_gain_index(gait_path, cls, r)
                cells.append(D if median_index is None else _cell(runs[median_index]["settled_at"]))
                over.append(None if median_index is None
                            else runs[median_index].get("effort_ratio"))
                settled = [x["settled_at"] for x in runs if x["settled_at"] is not None]
                spread[f"{cls}_{r}_{p}"] = {
                    "best": min(settled) if settled else None,
                    "median": float(np.median(settled)) if settled else None,
                    "fraction_settled": len(settled) / CANDIDATES}
        rows[r] = [cells[0], cells[1], cells[2], cells[3], cells[4], cells[5]]
        rules_by_radius[r] = rules
        beyond[r] = [over[0], over[1], over[2], over[3], over[4], over[5]]
    spread[STATE_FEEDBACK_RULES] = rules_by_radius
    spread[BEYOND_EFFORT] = beyond
    for p in PERTURBATIONS:
        res = results[_key((gait_path, "DLQR", dlqr, p, steps))]
        spread[f"DLQR_{p}"] = {"settled_at": res["settled_at"], "status": res["status"]}
        for name, cls, params, _ in extensions:
            res = results[_key((gait_path, cls, params, p, steps))]
            spread[f"{name}_{p}"] = {"settled_at": res["settled_at"], "status": res["status"]}
    return rows, spread


_GAIN_CACHE: dict = {}


def _median_gain_index(gait_path, cls, r):
    """Index of the median-gain manifold among the nine (the tabulated one), None when no
    manifold can be designed (e.g. more controls than states: every run reports the reason)."""
    key = (str(gait_path), r, CANDIDATES)
    if key not in _GAIN_CACHE:
        from ..controllers import DesignError, LinearOGY
        gait, _, lin = gait_and_map(str(gait_path))
        c = LinearOGY(radius=r, candidates=CANDIDATES, select="median_gain")
        try:
            c.attach(gait.x, gait.u, lin.A, lin.B)
        except DesignError:
            _GAIN_CACHE[key] = None
            return None
        norms = [np.linalg.norm(k) for _, k in c.candidates]
        _GAIN_CACHE[key] = int(np.argsort(norms)[len(norms) // 2])
    return _GAIN_CACHE[key]


def _key(task):
    path, cls, params, p, steps = task[:5]
    return (path, cls, json.dumps(params, sort_keys=True), p, steps)


def _cell(settled_at):
    return settled_at if settled_at is not None else D


def write_table3(path, rows, spread) -> None:
    """CSV (header, one row per r, the paper's column order) and a Markdown table beside it."""
    path = Path(path)
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        extra = [f"{c}_{p}" for p in ("5", "10") for c in ("linear_ogy_settled_fraction",
                                                           "nonlinear_ogy_settled_fraction")]
        extra += [f"{STATE_FEEDBACK_RULES}_{p}" for p in ("5", "10")]
        extra += ["dlqr_5", "dlqr_10"]
        names = _extensions(spread)
        extra += [f"{name}_{p}" for name in names for p in ("5", "10")]
        w.writerow(("r",) + COLUMNS + tuple(extra))
        for r, cells in rows.items():
            fr = [spread[f"{cls}_{r}_{p}"]["fraction_settled"] for p in PERTURBATIONS
                  for cls in ("LinearOGY", "NonlinearOGY")]
            ext = [_cell(spread[f"{name}_{p}"]["settled_at"]) for name in ["DLQR", *names]
                   for p in PERTURBATIONS]
            rules = spread.get(STATE_FEEDBACK_RULES, {}).get(r, [None, None])
            w.writerow([r] + list(cells) + [f"{f:.3f}" for f in fr]
                       + [rule or "" for rule in rules] + ext)
    write_text_atomic(path.with_suffix(".md"), markdown_table3(rows, spread, PAPER_TABLE3) + "\n")


def markdown_table3(rows, spread, paper) -> str:
    """Ours beside the paper's, 'ours (paper)' per cell, plus the OGY spread."""
    head = ("| r | SF 5 % | lin. OGY 5 % | nonlin. OGY 5 % | SF 10 % | lin. OGY 10 % | "
            "nonlin. OGY 10 % | OGY settled (lin/nonlin, 5 % / 10 %) |")
    lines = [head, "|" + "---|" * 8]
    rules = spread.get(STATE_FEEDBACK_RULES, {})
    beyond = spread.get(BEYOND_EFFORT, {})
    for r, cells in rows.items():
        both = [f"{_short(c)} ({_short(pv)})" for c, pv in zip(cells, paper[r])]
        for i, rule in zip((0, 3), rules.get(r, ())):
            if rule:
                both[i] += f" {RULE_TAGS.get(rule, rule)}"
        for i, ratio in enumerate(beyond.get(r, ())):
            if _beyond(ratio):
                both[i] += " *"
        fr = " / ".join(f"{spread[f'LinearOGY_{r}_{p}']['fraction_settled']:.2f}-"
                        f"{spread[f'NonlinearOGY_{r}_{p}']['fraction_settled']:.2f}"
                        for p in PERTURBATIONS)
        lines.append(f"| {r:.1f} | " + " | ".join(both) + f" | {fr} |")
    lines.append("")
    q, rr = dlqr_extension()["Q"], dlqr_extension()["R"]
    lines.append(f"Extension, DLQR ({DLQR_SPEC}: Q = diag({', '.join(f'{v:g}' for v in q)}), "
                 f"R = {rr:g}; no r): " + ", ".join(
                     f"{int(p * 100)} %: {_short(_cell(spread[f'DLQR_{p}']['settled_at']))}"
                     for p in PERTURBATIONS))
    for name in _extensions(spread):
        lines.append(f"Extension, {name}: " + ", ".join(
            f"{int(p * 100)} %: {_short(_cell(spread[f'{name}_{p}']['settled_at']))}"
            for p in PERTURBATIONS))
    lines.append("")
    lines.append("Cells: ours (paper). 'Div.' = Divergent (not settled within 50 steps). OGY cells "
                 "use the median-gain manifold of nine; the last column is the fraction of the "
                 "nine manifolds that settle.")
    ratios = [x for v in beyond.values() for x in v if x is not None]
    settled = [x for r, v in beyond.items() for x, c in zip(v, rows[r])
               if x is not None and c != D]
    if any(_beyond(x) for x in ratios):
        most = (f"; the settled runs ask up to {max(settled):.3g} times the effort"
                if any(_beyond(x) for x in settled) else "; no settled run does")
        lines.append(f"\\* the run asked a motor beyond its URDF effort "
                     f"({sum(map(_beyond, ratios))} of {len(ratios)} cells, "
                     f"{sum(map(_beyond, settled))} of the {len(settled)} settled{most}): the "
                     f"torques are applied unsaturated, as the paper's laws are.")
    if rules:
        lines.append("State-feedback cells name the eigenvectors the pole placement used "
                     "(`eigenvectors: auto`, decided on the full model from x* (1 +- 5 %)): "
                     "LE = least effort, P = python-control's `place`, DB = deadbeat (r = 0).")
    return "\n".join(lines)


def _beyond(ratio) -> bool:
    """Whether a run's largest |u| / effort is beyond the effort (EFFORT_TOLERANCE)."""
    from .closed_loop import EFFORT_TOLERANCE
    return ratio is not None and ratio > 1.0 + EFFORT_TOLERANCE


def _extensions(spread) -> list[str]:
    """Names of the extra controllers in ``spread`` (keys "<name>_<p>"), in order."""
    names = [key.rsplit("_", 1)[0] for key in spread if key.endswith(f"_{PERTURBATIONS[0]}")]
    return [n for n in names if n != "DLQR" and not n.startswith(("LinearOGY_", "NonlinearOGY_"))]


def _short(cell):
    return "Div." if cell == D else str(cell)
