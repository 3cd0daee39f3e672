"""A controller written outside the library (examples/saturated_control.py) through the CLI."""

import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import hybridkit.control.table3 as t3
from hybridkit.cli import main

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level.json"


@pytest.fixture
def user_spec(tmp_path, monkeypatch):
    """The example module and spec copied to a folder that is neither on sys.path nor the cwd."""
    folder = tmp_path / "mine"
    folder.mkdir()
    for name in ("saturated_control.py", "saturated_dlqr.yaml"):
        shutil.copy(ROOT / "examples" / name, folder / name)
    examples = str(ROOT / "examples")
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p != examples])
    monkeypatch.delitem(sys.modules, "saturated_control", raising=False)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    yield folder / "saturated_dlqr.yaml"
    sys.modules.pop("saturated_control", None)


def test_run_with_user_controller(user_spec, tmp_path, capsys):
    out = tmp_path / "run.json"
    code = main(["run", str(GAIT), "--controller", str(user_spec), "--perturb", "0.1",
                 "--steps", "3", "-o", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert set(summary) == {"status", "settled_at", "errors"}
    run = json.loads(out.read_text())
    assert summary["status"] == run["status"]
    assert code == (1 if run["status"] in ("fell", "diverged") else 0)   # DESIGN.md section 4
    assert run["controller"]["class"] == "saturated_control:SaturatedDLQR"
    torques = np.array([s["u"] for s in run["steps"] if s["u"] is not None])
    assert len(torques) >= 1 and np.max(np.abs(torques)) <= 500.0   # clipped to the limit
    assert Path(sys.modules["saturated_control"].__file__).parent == user_spec.parent


def test_user_controller_matches_clipped_law(user_spec):
    from hybridkit.controllers import load_controller

    from hybridkit.control.closed_loop import design_controller
    from hybridkit.gait.file import load_gait

    gait = load_gait(GAIT)
    controller, _ = load_controller(user_spec)
    design_controller(controller, gait)
    x = gait.x * 1.1
    law = gait.u - controller.K @ (x - gait.x)
    assert np.max(np.abs(law)) > 500.0               # the unclipped law exceeds the limit here
    np.testing.assert_array_equal(controller(0, x), np.clip(law, -500.0, 500.0))


def test_table3_process_pool_with_user_controller(user_spec, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(t3, "RADII", (0.2,))
    monkeypatch.setattr(t3, "CANDIDATES", 1)
    out = tmp_path / "t3.csv"
    code = main(["table3", str(GAIT), "--controller", str(user_spec), "--steps", "3",
                 "--workers", "2", "-o", str(out), "--json"])
    assert code == 0
    spread = json.loads(capsys.readouterr().out)["spread"]
    from hybridkit.controllers import load_controller

    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.gait.file import load_gait

    gait = load_gait(GAIT)
    for p in t3.PERTURBATIONS:                       # the pool's runs are the direct runs
        controller, _ = load_controller(user_spec)
        design_controller(controller, gait)
        run = run_closed_loop(gait, controller, p, 3)
        assert spread[f"saturated_dlqr_{p}"] == {"settled_at": run.settled_at,
                                                 "status": run.status}
    table = list(csv.reader(out.open()))
    assert table[0][-2:] == ["saturated_dlqr_5", "saturated_dlqr_10"]
    assert len(table[1]) == len(table[0])
    assert "Extension, saturated_dlqr:" in out.with_suffix(".md").read_text()
