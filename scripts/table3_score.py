"""Score a Table 3 CSV (``hybridkit table3 GAIT -o table3.csv``) against the paper's values.

Usage: python scripts/table3_score.py TABLE3.csv [...] [--tolerance 2] [--json]

A cell matches when both are Divergent, or both settle and the step counts differ by at most
``--tolerance`` (default 2). The paper's 60 cells are :data:`hybridkit.control.table3.PAPER_TABLE3`
(six columns, r = 0 .. 0.9). Besides the count, the issue-18 checks: state feedback from 10 %
settles for r = 0.2-0.6, and linear OGY from 5 % settles within 8 steps for r <= 0.6.

The count has a floor: the paper has 22 Divergent cells, so a table where nothing settles
scores 22 of 60. ``settled_matched`` counts the matches where both settle (the part a gait
earns by its controllers settling); the paper has 38 such cells.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys

from hybridkit.control.table3 import COLUMNS, PAPER_TABLE3, cell_matches

DIVERGENT = "Divergent"
SF10_RADII = (0.2, 0.3, 0.4, 0.5, 0.6)
OGY5_RADII = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
OGY5_LIMIT = 8


def read_cells(path) -> dict:
    """{r: [six cells]} from a Table 3 CSV: an int (steps to settle) or "Divergent"."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    missing = [c for c in ("r", *COLUMNS) if rows and c not in rows[0]]
    if not rows or missing:
        raise ValueError(f"{path}: expected a Table 3 CSV with columns r, {', '.join(COLUMNS)}; "
                         f"missing {', '.join(missing) or 'every row'}")
    out = {}
    for row in rows:
        out[round(float(row["r"]), 1)] = [_cell(path, row, c) for c in COLUMNS]
    return out


def _cell(path, row, column):
    text = row[column].strip()
    if text == DIVERGENT:
        return DIVERGENT
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{path}: r = {row['r']}, {column}: expected an integer or "
                         f"'{DIVERGENT}', got {text!r}") from None


def score(cells: dict, paper: dict = PAPER_TABLE3, tolerance: int = 2) -> dict:
    """Counts of matching cells (total, settled in both, per column) and the issue-18 checks."""
    per_column = {c: 0 for c in COLUMNS}
    total = compared = settled = 0
    for r, want in paper.items():
        got = cells.get(r)
        if got is None:
            continue
        for column, ours, theirs in zip(COLUMNS, got, want):
            compared += 1
            if cell_matches(ours, theirs, tolerance):
                per_column[column] += 1
                total += 1
                settled += theirs != DIVERGENT
    sf10 = COLUMNS.index("state_feedback_10")
    ogy5 = COLUMNS.index("linear_ogy_5")
    return {
        "matched": total, "settled_matched": settled, "cells": compared,
        "tolerance": tolerance, "per_column": per_column,
        "state_feedback_10_settles_r0.2_0.6": all(
            r in cells and cells[r][sf10] != DIVERGENT for r in SF10_RADII),
        "linear_ogy_5_within_8_r_le_0.6": all(
            r in cells and cells[r][ogy5] != DIVERGENT and cells[r][ogy5] <= OGY5_LIMIT
            for r in OGY5_RADII)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tables", nargs="+", help="Table 3 CSV files")
    parser.add_argument("--tolerance", type=int, default=2, help="steps (default 2)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    results = {}
    for path in args.tables:
        try:
            results[path] = score(read_cells(path), tolerance=args.tolerance)
        except (OSError, ValueError) as exc:
            print(f"table3_score: {exc}", file=sys.stderr)
            return 2
    if args.json:
        print(json.dumps(results))
        return 0
    for path, s in results.items():
        cols = ", ".join(f"{c} {n}/10" for c, n in s["per_column"].items())
        print(f"{path}: {s['matched']} of {s['cells']} cells within +-{s['tolerance']} steps of "
              f"the paper's or Divergent in both, {s['settled_matched']} of them settled in both "
              f"({cols}); state feedback 10 % settles for "
              f"r = 0.2-0.6: {'yes' if s['state_feedback_10_settles_r0.2_0.6'] else 'no'}; "
              f"linear OGY 5 % within {OGY5_LIMIT} steps for r <= 0.6: "
              f"{'yes' if s['linear_ogy_5_within_8_r_le_0.6'] else 'no'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
