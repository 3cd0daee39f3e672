"""Closed-loop runs on the linearised map, and Table 3 on it (scripts/table3_linear.py)."""

import csv
from pathlib import Path

import numpy as np
import pytest

from hybridkit import load_gait
from hybridkit.control.closed_loop import SETTLE_TOLERANCE, design_controller, run_closed_loop
from hybridkit.control.linear_run import run_linear_model
from hybridkit.controllers import LinearOGY, PolePlacement
from hybridkit.map.poincare import PoincareMap

from .scripts import load_script

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_basin10.json"


@pytest.fixture(scope="module")
def gait_and_map():
    gait = load_gait(GAIT)
    return gait, PoincareMap(gait.system)


def test_linear_run_is_the_closed_loop_matrix_power(gait_and_map):
    """Under u = u* - K dx the linear run's errors are ||(A - B K)^k x* p||, and it settles
    at the first step after which they stay below the tolerance (paper eq. 36)."""
    gait, pmap = gait_and_map
    c = design_controller(PolePlacement(radius=0.3, eigenvectors="robust"), gait, pmap)
    run = run_linear_model(c, 0.05, 40)
    closed = c.A - c.B @ c.K
    expected = [np.linalg.norm(np.linalg.matrix_power(closed, k) @ (0.05 * gait.x))
                for k in range(41)]
    errors = [s["error"] for s in run.steps]
    assert np.allclose(errors, expected, rtol=1e-9, atol=1e-12)
    tail = [max(expected[k:]) for k in range(41)]
    assert run.settled and run.settled_at == next(k for k, e in enumerate(tail)
                                                  if e <= SETTLE_TOLERANCE)


def test_full_model_follows_the_linear_model_to_second_order(gait_and_map):
    """From 1e-4 the full model's closed-loop errors agree with the linear model's to 2e-4 of
    their size; from ten times further the gap grows about a hundredfold (second order)."""
    gait, pmap = gait_and_map
    c = design_controller(PolePlacement(radius=0.2, eigenvectors="least_effort"), gait, pmap)
    gaps = []
    for p in (1e-4, 1e-3):
        full = [s["error"] for s in run_closed_loop(gait, c, p, 3, pmap=pmap).steps]
        linear = [s["error"] for s in run_linear_model(c, p, 3).steps]
        gaps.append(max(abs(a - b) for a, b in zip(full, linear)))
        assert gaps[-1] < 3.0 * p * max(linear)
    assert 50.0 < gaps[1] / gaps[0] < 200.0


def test_nonlinear_ogy_equals_the_linear_law_on_the_linear_model(gait_and_map):
    """On the linear model the modelling error rho of eq. 33 is zero: both OGY laws give the
    same run."""
    from hybridkit.controllers import NonlinearOGY

    gait, pmap = gait_and_map
    runs = [run_linear_model(design_controller(cls(radius=0.3, select="median_gain"), gait,
                                               pmap), 0.05, 30)
            for cls in (LinearOGY, NonlinearOGY)]
    a, b = ([s["error"] for s in r.steps] for r in runs)
    assert np.allclose(a, b, rtol=1e-9) and runs[0].settled_at == runs[1].settled_at


def test_table3_linear_script_keeps_the_rule_that_settles_soonest(tmp_path, capsys):
    """scripts/table3_linear.py GAIT --radii 0.2 -o CSV: the state-feedback cell is the linear
    run of the eigenvector rule whose +-5 % runs settle soonest, the OGY cells the median-gain
    manifold's; nothing else is written."""
    out = tmp_path / "lin.csv"
    assert load_script("table3_linear").main([str(GAIT), "--radii", "0.2", "-o", str(out)]) == 0
    assert "linear model" in capsys.readouterr().out
    (row,) = list(csv.DictReader(out.open()))
    gait = load_gait(GAIT)
    pmap = PoincareMap(gait.system)
    steps = {}
    for rule in ("least_effort", "robust"):
        c = design_controller(PolePlacement(radius=0.2, eigenvectors=rule), gait, pmap)
        steps[rule] = [run_linear_model(c, p, 50).settled_at for p in (0.05, -0.05, 0.10)]
    best = min(steps, key=lambda rule: max(steps[rule][:2]))
    assert row["state_feedback_eigenvectors"] == best
    assert int(row["state_feedback_5"]) == steps[best][0]
    assert int(row["state_feedback_10"]) == steps[best][2]
    ogy = design_controller(LinearOGY(radius=0.2, select="median_gain"), gait, pmap)
    assert int(row["linear_ogy_5"]) == run_linear_model(ogy, 0.05, 50).settled_at
    assert row["nonlinear_ogy_5"] == row["linear_ogy_5"]
    assert [p.name for p in tmp_path.iterdir()] == ["lin.csv"]
