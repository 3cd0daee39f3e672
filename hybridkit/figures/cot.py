"""Cost of transport against terrain slope (paper Figure 5) and interval size (Figure 6d).

Both read CSV files with a header row; an empty ``cot`` marks a point that was not solved
(it is listed in the figure, not plotted).

- COT versus slope (``scripts/cot_vs_slope.py``, ``hybridkit.gait.sweeps.write_sweep_csv``):
  columns ``slope_deg`` (signed degrees) and ``cot``; others (speed, times, ...) are ignored.
- COT versus interval size, one row per gait:

  ==================  ========================================================================
  ``interval_s``      stance interval duration (s), the x axis; for constant torques (one
                      interval per phase) the stance time, the interval the torque covers
  ``stance_intervals`` number of stance intervals (integer >= 1)
  ``flight_intervals`` number of flight intervals (integer >= 1)
  ``cot``             cost of transport (eq. 15), empty when the gait was not solved
  ==================  ========================================================================

  Further columns are allowed and ignored; ``flight_dt`` (s), ``residual`` and ``gait`` (the
  gait file) are recommended.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..errors import SpecError
from .output import new_axes

__all__ = [
    "INTERVAL_COLUMNS",
    "PAPER_COT_INTERVALS",
    "PAPER_COT_SLOPE",
    "cot_intervals_plot",
    "cot_slope_plot",
    "read_csv",
]

PAPER_COT_SLOPE = ((0.0, 1.98), (5.0, 2.29))
"""(slope_deg, COT) of the paper's constant-torque gaits (Table 2)."""
PAPER_COT_INTERVALS = ((0.02, 1.47), (0.01, 1.31))
"""(stance interval s, COT) of the paper's variable-torque gaits (section 3.3)."""
INTERVAL_COLUMNS = ("interval_s", "stance_intervals", "flight_intervals", "cot")
"""Required columns of a COT-versus-interval CSV (see the module docstring)."""


def read_csv(path: str | Path, columns: tuple[str, ...], integers: tuple[str, ...] = ()):
    """Rows of ``path`` as dicts of the required ``columns`` (float, or int for ``integers``;
    None for an empty ``cot``). Errors name the file, its line and the column."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SpecError(path, "", "CSV file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(path, "", f"cannot be read ({exc})") from None
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    missing = [c for c in columns if c not in header]
    if missing:
        raise SpecError(path, f"column '{missing[0]}'", f"missing; expected the columns "
                        f"{', '.join(columns)}, got {', '.join(header) or 'no header'}", 1)
    rows = []
    for row in reader:
        line = reader.line_num
        out = {}
        for c in columns:
            value = (row.get(c) or "").strip()
            if c == "cot" and value == "":
                out[c] = None
                continue
            try:
                number = int(value) if c in integers else float(value)
            except ValueError:
                kind = "an integer" if c in integers else "a number"
                raise SpecError(path, f"column '{c}'", f"expected {kind}, got {value!r}",
                                line) from None
            if not math.isfinite(number) or (c in integers and number < 1):
                raise SpecError(path, f"column '{c}'", f"expected a finite"
                                f"{' positive' if c in integers else ''} value, got {value!r}", line)
            out[c] = number
        rows.append(out)
    if not rows:
        raise SpecError(path, "", "no data rows below the header")
    return rows


def _plot_points(ax, x, rows, key, unsolved_text):
    solved = [r for r in rows if r["cot"] is not None]
    order = np.argsort([r[key] for r in solved])
    xs = np.array([solved[i][key] for i in order]) * x
    ys = np.array([solved[i]["cot"] for i in order])
    ax.plot(xs, ys, "o-", color="tab:blue", gid="cot", label="hybridkit")
    unsolved = [r[key] for r in rows if r["cot"] is None]
    if unsolved:
        ax.text(0.02, 0.02, unsolved_text(unsolved), transform=ax.transAxes, fontsize="small",
                color="0.4")


def cot_slope_plot(csv_path, ax=None, *, paper: bool = True):
    """COT versus slope from a sweep CSV (columns ``slope_deg``, ``cot``); returns the axes.

    The solved points form the line with gid ``cot``; with ``paper`` the paper's Table 2
    values are marked (gid ``paper``).
    """
    rows = read_csv(csv_path, ("slope_deg", "cot"))
    ax = new_axes(ax, figsize=(5.0, 3.6))
    _plot_points(ax, 1.0, rows, "slope_deg",
                 lambda s: "not solved: " + ", ".join(f"{v:g} deg" for v in s))
    if paper:
        ax.plot(*zip(*PAPER_COT_SLOPE), "s", mfc="none", color="tab:red", gid="paper",
                label="paper (Table 2)")
    ax.set_xlabel("terrain slope (deg)")
    ax.set_ylabel("cost of transport")
    ax.set_title("Cost of transport vs slope")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return ax


def cot_intervals_plot(csv_path, ax=None, *, paper: bool = True):
    """COT versus stance interval size (ms) from a CSV of :data:`INTERVAL_COLUMNS`.

    Solved points: gid ``cot``; each is annotated with its interval counts (stance/flight);
    with ``paper`` the paper's section 3.3 values are marked (gid ``paper``).
    """
    rows = read_csv(csv_path, INTERVAL_COLUMNS, integers=("stance_intervals", "flight_intervals"))
    ax = new_axes(ax, figsize=(5.0, 3.6))
    _plot_points(ax, 1e3, rows, "interval_s",
                 lambda s: "not solved: " + ", ".join(f"{v * 1e3:g} ms" for v in s))
    for r in rows:
        if r["cot"] is not None:
            ax.annotate(f"{r['stance_intervals']}+{r['flight_intervals']}",
                        (r["interval_s"] * 1e3, r["cot"]), textcoords="offset points",
                        xytext=(4, 4), fontsize="x-small")
    if paper:
        ax.plot([p[0] * 1e3 for p in PAPER_COT_INTERVALS], [p[1] for p in PAPER_COT_INTERVALS],
                "s", mfc="none", color="tab:red", gid="paper", label="paper (section 3.3)")
    ax.set_xlabel("stance interval size (ms)")
    ax.set_ylabel("cost of transport")
    ax.set_title("Cost of transport vs interval size")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return ax
