"""Closed-loop runs on the full nonlinear hybrid model and the run file (DESIGN.md 6)."""

import json
from pathlib import Path

import numpy as np
import pytest
from hybridkit.controllers import load_controller

from hybridkit.cli import main
from hybridkit.control.closed_loop import (
    SETTLE_TOLERANCE,
    design_controller,
    run_closed_loop,
    settled_step,
)
from hybridkit.gait.file import load_gait
from hybridkit.results import RunStatus

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_basin10.json"      # the widest-basin level gait


@pytest.fixture(scope="module")
def gait():
    return load_gait(GAIT)


@pytest.mark.parametrize("spec", ["pole_placement", "deadbeat", "ogy_linear"])
def test_controller_settles_on_the_nonlinear_model(gait, spec):
    """From 0.1 % off the fixed point the designed controller brings the hybrid model back
    (deadbeat and OGY ask corrections that are large beyond that: docs/controllers.md, Table 3 notes);
    the error must fall below 1e-2 and stay."""
    controller, _ = load_controller(ROOT / "controllers" / f"{spec}.yaml")
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, 0.001, 12)
    assert run.status is RunStatus.SETTLED, [s["error"] for s in run.steps]
    assert run.settled_at <= 8
    errors = [s["error"] for s in run.steps]
    assert errors[-1] < 1e-4 and errors[-1] < errors[0] * 1e-2


@pytest.mark.parametrize("perturb", [0.05, -0.05])
def test_dlqr_settles_from_the_papers_5_percent(gait, perturb):
    """The shipped DLQR spec brings the widest-basin level gait back from x* (1 +- 5 %) on the
    full nonlinear hybrid model (the paper's controller experiment)."""
    controller, _ = load_controller(ROOT / "controllers" / "dlqr.yaml")
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, perturb, 40)
    assert run.status is RunStatus.SETTLED and run.settled_at <= 30, [s["error"] for s in run.steps]
    assert run.steps[-1]["error"] < 1e-3


def test_open_loop_fixed_point_stays(gait):
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement.yaml")
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, 0.0, 3)
    assert run.status is RunStatus.SETTLED and run.settled_at == 0
    assert max(s["error"] for s in run.steps) <= 1e-7


def test_settling_rule():
    assert settled_step([0.5, 0.009, 0.02, 0.005, 0.001]) == 3
    assert settled_step([0.5, 0.2]) is None
    assert settled_step([0.001, 0.001]) == 0
    assert SETTLE_TOLERANCE == 0.01


def test_run_command_writes_a_run_file(tmp_path, capsys):
    out = tmp_path / "run.json"
    code = main(["run", str(GAIT), "--controller", str(ROOT / "controllers" / "pole_placement.yaml"),
                 "--perturb", "0.001", "--steps", "12", "-o", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["format"] == "hybridkit.run/1" and data["perturb"] == 0.001
    assert len(data["steps"]) == 13 and data["steps"][-1]["u"] is None
    assert all(len(s["u"]) == 6 for s in data["steps"][:-1])
    x_star = load_gait(GAIT).x
    np.testing.assert_allclose(data["steps"][0]["x"], x_star * 1.001)
    assert data["steps"][0]["error"] == pytest.approx(np.linalg.norm(x_star * 0.001))
    assert data["status"] == "settled" and isinstance(data["settled_at"], int)


def test_failed_step_ends_the_run(gait):
    """Pole placement with python-control's eigenvectors asks up to 1624 N m from 5 %."""
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, 0.05, 10)
    assert run.status in (RunStatus.FELL, RunStatus.DIVERGED)
    if run.status is RunStatus.FELL:
        last = run.steps[-1]
        assert last["status"] != "ok" and "message" in last


@pytest.mark.parametrize("name, perturb, within", [
    ("running_level.json", 0.05, 15), ("running_level.json", -0.05, 15),
    ("running_slope5.json", 0.05, 16), ("running_slope5.json", -0.05, 16),
    ("running_level_basin10.json", 0.1, 20), ("running_level_basin10.json", -0.1, 20),
    ("running_slope5_basin10.json", 0.1, 20), ("running_slope5_basin10.json", -0.1, 20),
    # the 8 + 8 interval gait's design screens its eigenvectors on the full model (48 s): slow
    pytest.param("running_level_var8.json", 0.05, 6, marks=pytest.mark.slow),
    pytest.param("running_level_var8.json", -0.05, 6, marks=pytest.mark.slow)])
def test_pole_placement_brings_the_gaits_back_from_5_percent(name, perturb, within):
    """The shipped pole placement spec (poles in [0, 0.2], the paper's section 4.1) on the
    full model brings the default level and 5 deg gaits (least-effort eigenvectors) back from
    the paper's +-5 % start, the widest-basin gaits from 10 %, and the 8 + 8 interval gait
    (python-control's eigenvectors) from +-5 %; docs/gaits.md's robustness table has the rest."""
    gait = load_gait(ROOT / "gaits" / name)
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement.yaml")
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, perturb, 25)
    assert run.status is RunStatus.SETTLED and run.settled_at <= within, [s["error"] for s in run.steps]
    assert run.steps[-1]["error"] < 1e-6


def test_torques_beyond_the_urdf_efforts_are_reported_not_clipped(capsys):
    """The simulator applies a controller's torques as they are: a run says where they go
    beyond the motors' URDF efforts (DLQR from +5 % on the default gait asks 507.7 N m of a
    500 N m knee motor at its first step)."""
    from hybridkit.control.closed_loop import beyond_effort
    from hybridkit.cli import main

    gait = load_gait(ROOT / "gaits" / "running_level.json")
    efforts = gait.system.control_efforts()
    assert efforts.shape == gait.u.shape
    assert np.abs(gait.u).max() == pytest.approx(500.0)      # the gait uses a motor to its limit
    assert beyond_effort(gait.system, gait.u) is None
    over = gait.u.copy()
    over[4] = -1.5 * efforts[4]
    assert beyond_effort(gait.system, over) == {
        "motor": gait.system.motors[4 % 3], "control": 4, "torque": over[4],
        "effort": efforts[4]}
    assert main(["run", str(ROOT / "gaits" / "running_level.json"), "--controller",
                 str(ROOT / "controllers" / "dlqr.yaml"), "--perturb", "0.05", "--steps", "1",
                 "--json"]) in (0, 1)
    err = capsys.readouterr().err
    assert "beyond the URDF effort limits, applied unsaturated" in err
