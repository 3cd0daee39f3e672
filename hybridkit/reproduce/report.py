"""The report: ``index.html`` and ``README.md`` (same content), ``results.json``, figures.

Every paper number (hybridkit.reproduce.paper, hybridkit.control.table3.PAPER_TABLE3) is set beside
ours with a verdict: ``agrees`` (within :data:`REL_TOL`, or one step for step counts) or a
one-line reason built from this run's numbers. The report is assembled in a staging folder
beside the old one and moved into place only when complete.
"""

from __future__ import annotations

import datetime as _dt
import html
import itertools
import json
import os
import shutil
import tempfile
from pathlib import Path

from .. import __version__
from ..control.table3 import DLQR_SPEC, PAPER_TABLE3
from .experiments import GAITS, RUNS, TABLE3_GAIT, copy_gait
from .paper import GAIT_VALUES, PAPER

__all__ = ["REL_TOL", "write_report"]

REL_TOL = 0.05
"""Relative difference up to which a number agrees with the paper's."""
MANAGED = ("index.html", "README.md", "results.json", "figures", "gaits", "runs", "data")
"""Top-level names of a report that a new report replaces (``.cache`` is kept)."""
LABELS = {"cot": "COT (J/(N m))", "speed": "speed (m/s)", "stance_time": "stance time (s)",
          "flight_time": "flight time (s)", "step_length": "step length (m)",
          "froude": "Froude number", "max_abs_eigenvalue": "max |eigenvalue| of A",
          "residual": "residual ||P(x*) - x*||", "max_friction_ratio": "friction |T|/N (max)"}


def _fmt(v) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"
    return str(v)


def _agrees(ours, paper) -> bool:
    if isinstance(paper, int) and isinstance(ours, int):
        return abs(ours - paper) <= 1
    return abs(ours - paper) <= REL_TOL * abs(paper)


class _Doc:
    """Blocks rendered twice: Markdown and HTML."""

    def __init__(self):
        self.blocks = []

    def h(self, level, text):
        self.blocks.append(("h", level, text))

    def p(self, text):
        self.blocks.append(("p", text))

    def table(self, header, rows):
        self.blocks.append(("table", header, [[_fmt(c) for c in r] for r in rows]))

    def figures(self, items):
        if items:
            self.blocks.append(("figures", items))

    def markdown(self) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "table":
                out.append("| " + " | ".join(c.replace("|", "\\|") for c in b[1]) + " |\n|"
                           + "---|" * len(b[1]))
                out[-1] += "".join("\n| " + " | ".join(c.replace("|", "\\|") for c in r) + " |"
                                   for r in b[2])
            else:
                out.append(" ".join(f"![{cap}]({src})" for src, cap in b[1]))
            out.append("")
        return "\n".join(out)

    def html(self, title) -> str:
        e = html.escape
        body = []
        for b in self.blocks:
            if b[0] == "h":
                body.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                body.append(f"<p>{e(b[1])}</p>")
            elif b[0] == "table":
                head = "".join(f"<th>{e(c)}</th>" for c in b[1])
                rows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>"
                               for r in b[2])
                body.append(f"<table><tr>{head}</tr>{rows}</table>")
            else:
                body.append("<div class='figs'>" + "".join(
                    f"<figure><a href='{e(src)}'><img src='{e(src)}' alt='{e(cap)}'></a>"
                    f"<figcaption>{e(cap)}</figcaption></figure>" for src, cap in b[1]) + "</div>")
        style = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
                 "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;"
                 "padding:2px 6px;font-size:90%}th{background:#eee}.figs{display:flex;"
                 "flex-wrap:wrap;gap:8px}figure{margin:0;width:380px}img{width:100%}"
                 "figcaption{font-size:80%;color:#444}")
        return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title>"
                f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")


class _Builder:
    """Copies step outputs into the staging folder and writes the document and rows."""

    def __init__(self, staging: Path, entries: dict, output: Path):
        self.staging, self.entries, self.output = staging, entries, output
        self.doc = _Doc()
        self.rows = []                            # the comparison, for results.json

    def result(self, name):
        e = self.entries.get(name)
        return None if e is None else e.result

    def copy(self, name, file, target) -> str | None:
        """Copy ``file`` of step ``name`` to ``target`` (relative); its report path."""
        e = self.entries.get(name)
        if e is None or e.path is None or not (e.path / file).is_file():
            return None
        dest = self.staging / target
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(e.path / file, dest)
        return target

    def copy_gait(self, name, target) -> str | None:
        """Copy step ``name``'s gait.json to ``target``, its graph path re-pointed."""
        e = self.entries.get(name)
        if e is None or e.path is None:
            return None
        copy_gait(e.path / "gait.json", self.staging / target, (self.output / target).parent)
        return target

    def figs(self, name, files, prefix, captions):
        items = []
        for f, cap in zip(files, captions):
            src = self.copy(name, f, f"figures/{prefix}_{f}")
            if src:
                items.append((src, cap))
        self.doc.figures(items)

    def compare(self, group, quantity, key, ours, reason="", paper=None, source=""):
        """A row: the paper's value (``PAPER[key]``, or ``paper`` from ``source``), ours and
        the verdict: 'agrees', or ``reason`` (also for values not comparable as numbers)."""
        pv = PAPER[key] if key else None
        value = paper if paper is not None else (pv.value if pv else None)
        numbers = all(isinstance(v, (int, float)) for v in (ours, value))
        if ours is None:
            verdict = "not available" + (f": {reason}" if reason else "")
        elif numbers and _agrees(ours, value):
            verdict = "agrees"
        else:
            verdict = reason or "differs"
        row = [group, quantity, value if value is not None else (pv.claim if pv else ""),
               pv.source if pv else source, ours, verdict]
        self.rows.append(dict(zip(("group", "quantity", "paper", "source", "ours", "verdict"),
                                  row)))
        return row


def _gait_reason(q, m, g, gaits) -> str:
    """One line on why a gait metric differs, from this run's numbers."""
    mincot = (gaits.get("level_mincot") or {}).get("metrics", {}).get("cot")
    st = m["stance_time"]
    if q == "cot":
        if g.label == "level":
            return ("another local minimum: the default gait is the lowest-COT one found that "
                    "pole placement brings back from +-5 % (a lift-off bound and robust rounds: "
                    "gaits/make_gaits.sh default)"
                    + (f"; the lowest level COT found is {mincot:.3f}" if mincot else ""))
        if g.label == "table3":
            return ("another local minimum, chosen for Table 3: the gait solve imposes event "
                    "margins (swing-foot clearance, lift-off acceleration, landing speed and "
                    "impulse, flight time) and robust rounds under the paper's controllers "
                    "(gaits/make_gaits.sh table3), which cost COT")
        if g.label == "level_mincot":
            return (f"another local minimum of the same NLP (IPOPT, multiple shooting); it "
                    f"needs a friction ratio |T|/N of {m['max_friction_ratio']:.2f}")
        return (f"another local minimum ({gaits[g.label]['n_controls']} controls; the paper's "
                f"fmincon and our IPOPT settle in different minima)")
    if q in ("stance_time", "flight_time"):
        return (f"times belong to the fixed point found: ours has stance {st:.3f} s, flight "
                f"{m['flight_time']:.3f} s at COT {m['cot']:.3f}")
    if q == "froude":
        leg = m["speed"] ** 2 / (9.81 * m["froude"])
        return (f"same speed, different leg length at touchdown: ours {leg:.3f} m, the "
                f"paper's {PAPER['speed'].value ** 2 / (9.81 * PAPER['froude_level'].value):.3f} m")
    if q == "max_abs_eigenvalue":
        more = "more" if m[q] > PAPER["max_eig_level"].value else "less"
        return f"eigenvalues belong to the fixed point: ours (stance {st:.3f} s) is {more} unstable"
    return "differs"


def _gaits(b: _Builder, missing: dict):
    d = b.doc
    d.h(2, "Gaits of Table 2")
    gaits = {g.label: b.result(f"gait-{g.label}") for g in GAITS}
    gaits = {k: v for k, v in gaits.items() if v and "metrics" in v}
    for g in GAITS:
        d.h(3, f"{g.label}: {g.title}")
        r = b.result(f"gait-{g.label}")
        if r is None or "metrics" not in r:
            reason = missing.get(g.label) or (r or {}).get("failed", "not run")
            d.p(f"Not available: {reason}.")
            for q, key in GAIT_VALUES[g.kind].items():
                b.compare(f"Table 2 {g.label}", LABELS[q], key, None, reason)
            continue
        src = b.copy_gait(f"gait-{g.label}", f"gaits/{g.label}.json")
        m = r["metrics"]
        d.p(f"{r['source']}; {r['n_controls']} controls; gait file {src}; step {r['seconds']} s.")
        rows = []
        for q in ("cot", "speed", "stance_time", "flight_time", "step_length", "froude",
                  "max_abs_eigenvalue", "residual", "max_friction_ratio"):
            key = GAIT_VALUES[g.kind].get(q)
            reason = "" if key else "the paper prints no value"
            row = b.compare(f"Table 2 {g.label}", LABELS[q], key, m[q],
                            reason or _gait_reason(q, m, g, gaits))
            rows.append(row[1:])
        rows.append(["real eigenvalues > 1", "", "", r["real_eigenvalues_above_one"],
                     "TDFC " + ("excluded" if r["tdfc"]["excluded"] else "not excluded")])
        d.table(["quantity", "paper", "source", "ours", "verdict"], rows)
        fig2 = {"level": "2a", "level_mincot": "2a", "slope5": "2b", "var8": "9a",
                TABLE3_GAIT: "2a"}.get(g.label)
        fig3 = {"level": "3a", "level_mincot": "3a", "slope5": "3b", TABLE3_GAIT: "3a"}.get(g.label)
        fig4 = {"level": "4a, 6a", "level_mincot": "4a, 6a", "slope5": "4b", "var4": "6b",
                "var8": "6c", TABLE3_GAIT: "6a"}[g.label]
        b.figs(f"gait-{g.label}", ["stick.png", "phase.png", "effort.png", "eigenvalues.png"],
               g.label, [f"stick diagram (Fig. {fig2 or '2'})",
                         f"phase portrait, open loop (Fig. {fig3 or '3'})",
                         f"control effort (Fig. {fig4})", "eigenvalues of A (section 4.1)"])
    _gait_claims(b, gaits)
    return gaits


def _gait_claims(b: _Builder, gaits: dict):
    d = b.doc
    d.h(3, "Claims about the gaits")
    rows = []
    if "level" in gaits and "slope5" in gaits:
        ratio = gaits["slope5"]["max_torque"] / gaits["level"]["max_torque"]
        a, c = gaits["level"]["max_torque"], gaits["slope5"]["max_torque"]
        rows.append(b.compare("gaits", "max torque 5 deg / level", "slope_torque_ratio", ratio,
                              f"both of our minimum-COT gaits reach the same bound, {a:.0f} N m, "
                              "on some motor" if abs(a - c) <= 1e-6 * a else
                              f"max |u| {a:.0f} N m level, {c:.0f} N m at 5 deg on our gaits")[1:])
    else:
        rows.append(b.compare("gaits", "max torque 5 deg / level", "slope_torque_ratio", None,
                              "needs the level and 5 deg gaits")[1:])
    var = [gaits[k] for k in ("var4", "var8") if k in gaits]
    if var and "level" in gaits:
        lower = all(v["max_torque"] < gaits["level"]["max_torque"] for v in var)
        rows.append(b.compare("gaits", "smaller intervals reduce the max torque",
                              "var_torque_max", "yes" if lower else "no",
                              "agrees" if lower else "our piecewise gaits use the full range")[1:])
    else:
        rows.append(b.compare("gaits", "smaller intervals reduce the max torque",
                              "var_torque_max", None, "needs gaits/running_level_var4.json "
                              "and _var8.json")[1:])
    d.table(["quantity", "paper", "source", "ours", "verdict"], rows)


def _sweeps(b: _Builder):
    d = b.doc
    for name, title, fig, key in (("slope-sweep", "COT versus slope", "Figure 5",
                                   "cot_slope_trend"),
                                  ("interval-sweep", "COT versus interval size", "Figure 6d",
                                   "cot_interval_trend")):
        d.h(2, f"{title} ({fig})")
        r = b.result(name) or {}
        if not r.get("available"):
            reason = r.get("reason") or r.get("failed", "not run")
            d.p(f"Not available: {reason}.")
            b.compare("sweeps", title, key, None, reason)
            continue
        b.copy(name, r["csv"], f"data/{name}.csv")
        d.p(f"{r['source']}; data: data/{name}.csv.")
        x = "slope_deg" if name == "slope-sweep" else "interval_s"
        pts = sorted((float(row[x]), float(row["cot"])) for row in r["rows"] if row.get("cot"))
        unsolved = [row[x] for row in r["rows"] if not row.get("cot")]
        if name == "slope-sweep":
            up = all(b2 > a2 for (_, a2), (_, b2) in itertools.pairwise(pts))
            verdict = "agrees" if up else "COT is not monotonic in the slope over our points"
            ours = "increasing" if up else "not monotonic"
        else:
            down = all(b2 >= a2 for (_, a2), (_, b2) in itertools.pairwise(pts))
            verdict = "agrees" if down else "COT is not monotonic in the interval size"
            ours = "decreasing with smaller intervals" if down else "not monotonic"
        d.table(["quantity", "paper", "source", "ours", "verdict"],
                [b.compare("sweeps", title, key, ours, verdict)[1:]])
        d.table([x, "COT"], [[a, c] for a, c in pts] + [[u, "not solved"] for u in unsolved])
        b.figs(name, [r["figure"]], name, [f"{title} ({fig}), paper's points marked"])


def _runs(b: _Builder):
    d = b.doc
    d.h(2, "Closed-loop runs (Figures 7-12)")
    d.p("Each run starts at x(0) = x* (1 + p) and lasts 50 steps (Table 3's horizon); 'settled "
        "at' is the first step after which ||x(k) - x*|| <= 0.01 (eq. 36).")
    rows, figs = [], []
    for case in RUNS:
        r = b.result(f"run-{case.label}")
        if r is None:
            reason = f"no {case.gait} gait"
            rows.append([case.label, case.figure, case.controller, case.perturb, "not run",
                         "", reason])
            continue
        if "failed" in r:
            rows.append([case.label, case.figure, case.controller, case.perturb, "failed", "",
                         r["failed"]])
            continue
        b.copy(f"run-{case.label}", "run.json", f"runs/{case.label}.json")
        status = r["status"]
        detail = r.get("message") or r.get("last_message") or ""
        gain = (r.get("design") or {}).get("gain_norm")
        note = (f"||K|| = {gain:.3g}" if gain is not None else "") + (
            f"; {detail}" if detail else "")
        rows.append([case.label, case.figure, r["controller"], case.perturb, status,
                     r["settled_at"], note])
        for f in ("phase", "effort"):
            if f in r.get("figures", {}):
                src = b.copy(f"run-{case.label}", f"{f}.png", f"figures/run_{case.label}_{f}.png")
                figs.append((src, (f"{case.label}: {f} ({case.figure}), "
                                  f"{r.get('plotted_steps')} steps")))
        if r.get("animation"):
            src = b.copy(f"run-{case.label}", "animation.html", f"runs/{case.label}.html")
            d.p(f"Animation of {case.label} (meshcat, self-contained): {src}")
    d.table(["run", "figure", "controller", "perturbation", "status", "settled at", "notes"], rows)
    cmp = []
    for key, label, run in (("settle_pole_placement_level", "pole placement [0, 0.2], level, 5 %",
                             "pp_level_5"),
                            ("settle_pole_placement_var8", "pole placement [0, 0.2], var8, 5 %",
                             "pp_var8_5")):
        r = b.result(f"run-{run}") or {}
        ours = r.get("settled_at") if r.get("settled_at") is not None else r.get("status")
        gain = (r.get("design") or {}).get("gain_norm")
        if r.get("settled_at") is not None:
            reason = (f"settles, in {r['settled_at']} steps: our gait and its gain "
                      f"(||K|| = {gain:.3g}) are not the paper's")
        elif r and "status" in r and gain:
            reason = (f"on our gait the design needs ||K|| = {gain:.3g} and the run ends "
                      f"'{r.get('status')}' after {r.get('steps_done')} steps: the 5 % start "
                      "is outside its basin")
        else:
            reason = r.get("message") or r.get("failed") or f"no run {run}"
        cmp.append(b.compare("controllers", label + " (steps to settle)", key, ours, reason)[1:])
    lin, non = b.result("run-ogy_linear_level_5") or {}, b.result("run-ogy_nonlinear_level_5") or {}
    if lin.get("status") and non.get("status"):
        a, c = lin.get("settled_at"), non.get("settled_at")
        ours = (f"linear {a if a is not None else lin['status']}, nonlinear "
                f"{c if c is not None else non['status']}")
        ok = a is not None and (c is None or a < c)
        cmp.append(b.compare("controllers", "linear OGY settles before nonlinear",
                             "ogy_linear_faster", ours, "agrees" if ok else
                             "neither OGY law settles from 5 % on our gait" if a is None and c is None
                             else "the nonlinear law settles first on our gait")[1:])
        ratios = ((non.get("design") or {}).get("condition_35") or {})
        ours35 = (f"max ratio {max(ratios['ratios']):.3g}" if ratios else "not evaluated")
        cmp.append(b.compare("controllers", "condition (35) of the nonlinear law", "condition_35",
                             ours35, ("agrees (not satisfied)" if not ratios["satisfied"]
                                      else "satisfied on our run") if ratios else
                             "the run ended before two modelling errors were recorded")[1:])
    d.table(["quantity", "paper", "source", "ours", "verdict"], cmp)
    d.figures(figs)


TABLE3_TOLERANCE = 2
"""Steps within which a Table 3 cell agrees with the paper's (issue 18's count)."""


def _table3(b: _Builder, gaits: dict):
    d = b.doc
    d.h(2, "Table 3: steps to settle versus the largest closed-loop pole")
    r = b.result("table3") or {}
    if not r.get("available"):
        reason = r.get("reason") or r.get("failed", "no level gait")
        d.p(f"Not available: {reason}.")
        b.compare("Table 3", "cells", None, None, reason, paper="60 cells")
        return
    b.copy("table3", r["csv"], "data/table3.csv")
    d.p(f"{r['source']}; data: data/table3.csv. Cells: ours (paper); 'Div.' = not settled "
        f"within 50 steps; a cell agrees within +-{TABLE3_TOLERANCE} steps or Divergent in "
        "both (scripts/table3_score.py counts the same).")
    heads = ["r", "SF 5 %", "lin. OGY 5 %", "nonlin. OGY 5 %", "SF 10 %", "lin. OGY 10 %",
             "nonlin. OGY 10 %"]
    rows, agree, total = [], 0, 0
    for rad, paper in PAPER_TABLE3.items():
        ours = r["rows"].get(f"{rad}") or r["rows"].get(f"{rad:.1f}")
        if ours is None:
            continue
        cells = []
        for o, p in zip(ours, paper):
            same = o == p or (isinstance(o, int) and isinstance(p, int)
                              and abs(o - p) <= TABLE3_TOLERANCE)
            agree += same
            total += 1
            cells.append(f"{_short(o)} ({_short(p)})")
        rows.append([f"{rad:.1f}"] + cells)
    d.table(heads, rows)
    ours_settled = sum(isinstance(c, int) for cells in r["rows"].values() for c in cells)
    paper_settled = sum(isinstance(c, int) for cells in PAPER_TABLE3.values() for c in cells)
    eig = (gaits.get(TABLE3_GAIT) or {}).get("metrics", {}).get("max_abs_eigenvalue")
    reason = (f"{agree}/{total} cells agree within +-{TABLE3_TOLERANCE} steps (or Divergent "
              f"in both): on our Table 3 gait (max |eig| {_fmt(eig)} vs the paper's 2.92) "
              f"{ours_settled} of {total} runs settle, the paper's {paper_settled}; the "
              "README's Table 3 section explains each remaining difference")
    d.table(["quantity", "paper", "source", "ours", "verdict"],
            [b.compare("Table 3", "cells that settle (of 60)", None, ours_settled,
                       "agrees" if agree == total else reason, paper=paper_settled,
                       source="Table 3")[1:]])
    d.p(f"Extension, DLQR (controllers/{DLQR_SPEC}): 5 %: " + _short(r["dlqr"].get("5")) +
        ", 10 %: " + _short(r["dlqr"].get("10")) + " steps.")
    checks = []
    for col, run in ((0, "pp_level_5"), (1, "ogy_linear_level_5"), (2, "ogy_nonlinear_level_5"),
                     (3, "pp_level_10"), (4, "ogy_linear_level_10"),
                     (5, "ogy_nonlinear_level_10")):
        res = b.result(f"run-{run}") or {}
        if "status" not in res:
            continue
        mine = res["settled_at"] if res["settled_at"] is not None else "Divergent"
        table = (r["rows"].get("0.2") or [None] * 6)[col]
        checks.append([run, _short(table), _short(mine), "consistent" if table == mine else
                       "differs: the table was made on another gait file or version"])
    if checks:
        d.p("Row r = 0.2 against this report's own runs (same designs, same starts):")
        d.table(["run", "Table 3 cell", "this run", "check"], checks)


def _short(c) -> str:
    return "Div." if c == "Divergent" else _fmt(c)


def _tdfc(b: _Builder, gaits: dict):
    d = b.doc
    d.h(2, "Time-delayed feedback (Ushio's limitation)")
    rows = [[label, r["real_eigenvalues_above_one"], r["tdfc"]["reason"]]
            for label, r in gaits.items()]
    d.table(["gait", "real eigenvalues > 1", "verdict (hybridkit.gait.metrics.tdfc_verdict)"], rows)
    parities = {r["real_eigenvalues_above_one"] % 2 for r in gaits.values()}
    ours = ("even and odd" if parities == {0, 1} else "all even" if parities == {0} else
            "all odd" if parities else None)
    b.doc.table(["quantity", "paper", "source", "ours", "verdict"],
                [b.compare("TDFC", "parity of real eigenvalues > 1 among the gaits", "tdfc", ours,
                           "agrees" if parities == {0, 1} else
                           f"our {len(gaits)} gaits are {ours}: TDFC is "
                           + ("ruled out for all" if parities == {1} else "not ruled out"))[1:]])
    runs = [[case.label, (b.result(f"run-{case.label}") or {}).get("status", "not run"),
             _fmt(((b.result(f"run-{case.label}") or {}).get("design") or {}).get(
                 "closed_loop_spectral_radius"))]
            for case in RUNS if case.controller == "delayed_feedback.yaml"]
    d.p("Delayed-feedback runs (controllers/delayed_feedback.yaml; its design minimises the "
        "spectral radius of the delayed closed loop):")
    d.table(["run", "status", "closed-loop spectral radius"], runs)


def _header(b: _Builder, quick: bool, seconds: float):
    d = b.doc
    d.h(1, "hybridkit reproduce: the paper's experiments")
    d.p(f"Mode: {'--quick (shipped gaits re-simulated, shipped sweep CSVs)' if quick else 'full (gaits re-solved, sweeps and Table 3 re-run)'}; "
        f"hybridkit {__version__}; {_dt.datetime.now().isoformat(timespec='seconds')}; "
        f"wall time {seconds:.0f} s. Paper: 'Stable active running of a planar biped robot "
        f"using Poincare map control'. A verdict 'agrees' means within {REL_TOL:.0%} (one step "
        "for step counts); otherwise the reason is given.")


def write_report(output: Path, entries: dict, missing: dict, *, quick: bool,
                 seconds: float) -> dict:
    """Assemble the report in a staging folder, then move it over ``output``'s old one."""
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".staging-", dir=output))
    try:
        b = _Builder(staging, entries, output)
        _header(b, quick, seconds)
        summary_at = len(b.doc.blocks)
        gaits = _gaits(b, missing)
        _sweeps(b)
        _runs(b)
        _table3(b, gaits)
        _tdfc(b, gaits)
        steps = [{"step": name, "cached": e.cached, "seconds": e.result.get("seconds"),
                  "failed": e.result.get("failed")} for name, e in entries.items()]
        top = _Doc()
        top.h(2, "Paper versus hybridkit: every number")
        top.table(["group", "quantity", "paper", "source", "ours", "verdict"],
                  [[r[k] for k in ("group", "quantity", "paper", "source", "ours", "verdict")]
                   for r in b.rows])
        tail = _Doc()
        tail.h(2, "Steps")
        tail.table(["step", "from cache", "seconds", "failed"],
                   [[s["step"], "yes" if s["cached"] else "no", s["seconds"], s["failed"] or ""]
                    for s in steps])
        b.doc.blocks[summary_at:summary_at] = top.blocks
        b.doc.blocks += tail.blocks
        summary = {"format": "hybridkit.report/1", "quick": quick, "seconds": round(seconds, 1),
                   "hybridkit": __version__, "steps": steps, "comparison": b.rows}
        _preview(staging, b.rows)
        (staging / "results.json").write_text(json.dumps(summary, indent=1, default=str) + "\n")
        (staging / "README.md").write_text(b.doc.markdown())
        (staging / "index.html").write_text(b.doc.html("hybridkit reproduce"))
        _swap(staging, output)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return summary


PREVIEW = ("figures/level_stick.png", "figures/run_dlqr_level_5_phase.png",
           "figures/run_dlqr_level_5_effort.png", "figures/slope-sweep_sweep.png",
           "figures/level_eigenvalues.png")
"""The report figures of the preview montage (those present), in order."""


def _preview(staging: Path, rows: list) -> None:
    """``figures/preview.png``: the first report figures and the Table 2 numbers, one image."""
    from matplotlib.figure import Figure
    from matplotlib.image import imread

    from ..figures import save_figure

    fig = Figure(figsize=(15, 8), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    shown = [p for p in PREVIEW if (staging / p).is_file()]
    for ax, path in zip(axes, shown):
        ax.imshow(imread(staging / path))
        ax.set_axis_off()
    text = axes[len(shown)] if len(shown) < len(axes) else None
    for ax in axes[len(shown):]:
        ax.set_axis_off()
    if text is not None:
        lines = ["paper vs hybridkit (Table 2 and section 4.1)", "",
                 f"{'gait':<13}{'quantity':<23}{'paper':>7}{'ours':>9}"]
        for r in rows:
            if r["group"].startswith("Table 2") and isinstance(r["paper"], float) and \
                    isinstance(r["ours"], float):
                lines.append(f"{r['group'][8:]:<13}{r['quantity'][:22]:<23}{r['paper']:>7.4g}"
                             f"{r['ours']:>9.4g}")
        text.text(0, 1, "\n".join(lines[:24]), va="top", family="monospace", fontsize=9)
    fig.suptitle("hybridkit reproduce: the paper's running gaits and controllers, re-computed")
    save_figure(fig, staging / "figures" / "preview", dpi=80)


def _swap(staging: Path, output: Path) -> None:
    """Move the old report's names aside, the new ones in (index.html last), drop the old."""
    old = Path(tempfile.mkdtemp(prefix=".old-", dir=output))
    for name in MANAGED:
        if (output / name).exists():
            os.replace(output / name, old / name)
    for name in sorted(p.name for p in staging.iterdir()):
        if name != "index.html":
            os.replace(staging / name, output / name)
    os.replace(staging / "index.html", output / "index.html")
    shutil.rmtree(old, ignore_errors=True)
