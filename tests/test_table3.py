"""Table 3 machinery on a reduced grid (the full sweep is a slow reproduction)."""

import csv
from pathlib import Path

import pytest

import hybridkit.control.table3 as t3

ROOT = Path(__file__).resolve().parent.parent


def test_reduced_table3(tmp_path, monkeypatch):
    monkeypatch.setattr(t3, "RADII", (0.2,))
    monkeypatch.setattr(t3, "CANDIDATES", 3)
    gait = ROOT / "gaits" / "running_level.json"
    rows, spread = t3.table3(gait, workers=1, steps=4)
    assert list(rows) == [0.2] and len(rows[0.2]) == 6
    for cell in rows[0.2]:
        assert cell == "Divergent" or (isinstance(cell, int) and 0 <= cell <= 4)
    # the default gait: the full-model screen keeps least effort (place falls from +-5 %)
    assert spread[t3.STATE_FEEDBACK_RULES] == {0.2: ["least_effort", "least_effort"]}
    beyond = spread[t3.BEYOND_EFFORT]     # per cell: largest |u| / URDF effort of its run
    assert list(beyond) == [0.2] and len(beyond[0.2]) == 6
    assert all(b is None or b > 0.9 for b in beyond[0.2])   # the gait's u* sits at 500 N m
    for key, s in spread.items():
        if key in (t3.STATE_FEEDBACK_RULES, t3.BEYOND_EFFORT):
            continue
        if key.startswith("DLQR"):
            assert s["status"] in ("settled", "not_settled", "diverged", "fell")
        else:
            assert 0.0 <= s["fraction_settled"] <= 1.0
    out = tmp_path / "table3.csv"
    t3.write_table3(out, rows, {k: v for k, v in spread.items()})
    table = list(csv.reader(out.open()))
    assert table[0][:7] == ["r", *t3.COLUMNS] and len(table) == 2
    assert table[0][-2:] == ["dlqr_5", "dlqr_10"] and len(table[1]) == len(table[0])
    md = out.with_suffix(".md").read_text()
    assert "| 0.2 |" in md and "(6)" in md          # the paper's 0.2 row: 6 steps (SF 5 %)
    assert "(6) LE" in md and "LE = least effort" in md    # the rule each SF cell used
    assert ("applied unsaturated" in md) == any(t3._beyond(b) for b in beyond[0.2])
    header = table[0]
    assert table[1][header.index("state_feedback_eigenvectors_5")] == "least_effort"


@pytest.mark.slow
def test_full_table3(tmp_path):
    rows, _ = t3.table3(ROOT / "gaits" / "running_level.json", steps=50)
    assert len(rows) == 10


@pytest.mark.slow
def test_table3_on_more_controls_than_states(monkeypatch, tmp_path):
    """A 48-control gait: generalised OGY cannot be designed (m > n), so its cells are
    Divergent with the reason in the runs, while pole placement still runs. Slow (130 s: the
    pole-placement screen on 48 controls); OGY's refusal itself is tests/test_controllers.py's."""
    import hybridkit.control.table3 as t3
    from hybridkit.executor import LocalExecutor

    monkeypatch.setattr(t3, "RADII", (0.2,))
    monkeypatch.setattr(t3, "CANDIDATES", 1)
    with LocalExecutor(1) as executor:
        rows, spread = t3.table3(ROOT / "gaits" / "running_level_var8.json", steps=8,
                                 executor=executor)
    pp5, ogy5, nogy5, pp10, ogy10, nogy10 = rows[0.2]
    assert (ogy5, nogy5, ogy10, nogy10) == (t3.D,) * 4
    assert spread["LinearOGY_0.2_0.05"]["fraction_settled"] == 0.0
    assert isinstance(pp5, int) and pp5 <= 8          # pole placement settles within the run
