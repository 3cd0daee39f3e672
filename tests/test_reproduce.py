"""hybridkit reproduce on a reduced plan: the report sets the paper's numbers beside ours,
a second run is served by the cache, --fresh recomputes, a failed report leaves the old one."""

import json
import os
from pathlib import Path

import pytest

from hybridkit.cli import main
from hybridkit.control.table3 import PAPER_TABLE3
from hybridkit.gait.file import load_gait
from hybridkit.reproduce import experiments, report
from hybridkit.reproduce.cache import step_key

LEVEL = experiments.GAITS[0]
TABLE3 = next(g for g in experiments.GAITS if g.label == experiments.TABLE3_GAIT)
RUN = next(r for r in experiments.RUNS if r.label == "pp_level_5")   # on the Table 3 gait


@pytest.fixture
def reduced(monkeypatch):
    """Two gaits (level, Table 3), one closed-loop run; sweeps and Table 3 from this
    checkout's CSVs."""
    monkeypatch.setattr(experiments, "ROOT", Path(__file__).resolve().parents[1])
    monkeypatch.setattr(experiments, "GAITS", (LEVEL, TABLE3))
    monkeypatch.setattr(experiments, "RUNS", (RUN,))
    monkeypatch.setattr(report, "GAITS", (LEVEL, TABLE3))
    monkeypatch.setattr(report, "RUNS", (RUN,))


def _reproduce(out, capsys, *extra):
    code = main(["reproduce", "-o", str(out), "--quick", "--workers", "1", "--json", *extra])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    return summary, json.loads((out / "results.json").read_text())


def test_report_cache_and_fresh(tmp_path, capsys, reduced):
    out = tmp_path / "report"
    first, results = _reproduce(out, capsys)
    names = [s["step"] for s in results["steps"]]
    assert names == ["gait-level", "gait-table3", "slope-sweep", "interval-sweep",
                     "run-pp_level_5", "table3"]
    assert first["cached"] == 0 and not first["failed"]

    # the paper's numbers beside ours, ours recomputed by re-simulating the shipped gait
    text = (out / "README.md").read_text()
    html = (out / "index.html").read_text()
    shipped = load_gait(experiments.shipped_gait(LEVEL.file))
    row = next(r for r in results["comparison"]
               if r["group"] == "Table 2 level" and r["quantity"].startswith("COT"))
    assert row["paper"] == 1.98 and row["source"].startswith("Table 2")
    assert row["ours"] == pytest.approx(shipped.data["metrics"]["cot"], rel=1e-6)
    assert row["verdict"] != "agrees" and "pole placement brings back from +-5 %" in row["verdict"]
    line = next(li for li in text.splitlines() if li.startswith("| Table 2 level | COT"))
    assert "| 1.98 |" in line and f"| {row['ours']:.4g} |" in line
    assert "2.92" in text and "13.2" in text and "| 1.98 |" not in html   # eig, Froude; HTML
    assert "<td>1.98</td>" in html and "<td>2.92</td>" in html
    if experiments.repo_file("docs", "results", "cot_vs_intervals.csv") is None:
        assert "Not available: docs/results/cot_vs_intervals.csv is not shipped" in text
    paper_r2 = " | ".join(f"({'Div.' if c == 'Divergent' else c})" for c in PAPER_TABLE3[0.2])
    assert paper_r2.split(" | ")[0] in text
    for fig in ("figures/level_stick.png", "figures/slope-sweep_sweep.png", "gaits/level.json",
                "runs/pp_level_5.json", "data/table3.csv"):
        assert (out / fig).is_file(), fig
        assert fig in text or fig.startswith(("gaits", "runs", "data"))
    assert load_gait(out / "gaits" / "level.json").x == pytest.approx(shipped.x)
    # the copy's graph path is relative to where it ended up, not to the staging folder
    graph = json.loads((out / "gaits" / "level.json").read_text())["graph"]
    assert graph == Path(os.path.relpath(shipped.system.path.resolve(),
                                         (out / "gaits").resolve())).as_posix()

    second, again = _reproduce(out, capsys)
    assert second["cached"] == len(names)
    assert [r["ours"] for r in again["comparison"]] == [r["ours"] for r in results["comparison"]]

    third, _ = _reproduce(out, capsys, "--fresh")
    assert third["cached"] == 0


def test_changed_input_misses_the_cache(tmp_path):
    gait = tmp_path / "gait.json"
    gait.write_text("{}")
    key = step_key("gait_check", {"label": "level"}, {"gait": gait})
    assert key == step_key("gait_check", {"label": "level"}, {"gait": gait})
    gait.write_text("{ }")
    assert key != step_key("gait_check", {"label": "level"}, {"gait": gait})
    assert key != step_key("gait_check", {"label": "other"}, {"gait": tmp_path / "gait.json"})


def test_incomplete_report_keeps_the_old_one(tmp_path, capsys, reduced, monkeypatch):
    out = tmp_path / "report"
    _reproduce(out, capsys)
    before = (out / "README.md").read_text()

    def broken(*args):
        raise RuntimeError("stop while writing")
    monkeypatch.setattr(report, "_tdfc", broken)
    assert main(["reproduce", "-o", str(out), "--quick", "--workers", "1"]) == 1
    assert "RuntimeError: stop while writing" in capsys.readouterr().err.splitlines()[-1]
    assert (out / "README.md").read_text() == before
    assert not [p for p in out.iterdir() if p.name.startswith((".staging", ".old"))]
