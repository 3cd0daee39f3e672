"""The Table 3 gait with a 10 % basin (issue 18): the paper's controllers from 10 %.

gaits/running_level_table3_10pct.json (``bash gaits/make_gaits.sh table3-10pct``) is the
Table 3 gait continued to flight torques within 300 N m and the landing foot 7 cm up in
flight: from x* (1.10) the leading foot no longer touches down early in the flight. On the
full model, from +-10 %: state feedback at r = 0.3 (issue 18's must-show run), `place` and
linear OGY at r = 0.2 settle; `place` from 5 % within 7 steps.
"""

from pathlib import Path

import pytest
from hybridkit.controllers import LinearOGY, PolePlacement, load_controller

from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.gait.file import load_gait
from hybridkit.gait.shooting import GaitConstraints
from hybridkit.map.poincare import PoincareMap

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_table3_10pct.json"


@pytest.fixture(scope="module")
def gait_and_map():
    gait = load_gait(GAIT)
    return gait, PoincareMap(gait.system)


def test_gait_is_below_the_independent_gaits_cot_within_its_bounds(gait_and_map):
    gait, _ = gait_and_map
    assert gait.data["metrics"]["cot"] < 2.672          # issue 18's independent gait
    assert gait.data["provenance"]["command"].startswith("hybridkit gait solve")
    spec = GaitConstraints.from_record(gait.data["provenance"]["constraints"])
    efforts = gait.system.control_efforts(spec.max_torque,
                                          motor_max_torques=spec.motor_max_torques)
    assert efforts.tolist() == [200.0] * 3 + [300.0] * 3
    assert all(abs(u) <= e * (1 + 1e-6) for u, e in zip(gait.u, efforts))
    assert max(abs(u) for u in gait.u[3:]) > 200.0      # the flight torques use the looser bound


@pytest.mark.parametrize("perturb,within", [(0.05, 7), (0.10, 30), (-0.10, 30)])
def test_pole_placement_settles(gait_and_map, perturb, within):
    gait, pmap = gait_and_map
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(controller, gait, pmap)
    run = run_closed_loop(gait, controller, perturb, 30, pmap=pmap)
    assert run.settled and run.settled_at <= within, (run.status, run.settled_at)


@pytest.mark.parametrize("perturb", [0.10, -0.10])
def test_state_feedback_r03_from_10_percent_settles(gait_and_map, perturb):
    gait, pmap = gait_and_map
    controller = design_controller(PolePlacement(radius=0.3), gait, pmap)
    run = run_closed_loop(gait, controller, perturb, 30, pmap=pmap)
    assert run.settled, (run.status, [s["error"] for s in run.steps])


@pytest.mark.parametrize("perturb", [0.05, 0.10, -0.10])
def test_linear_ogy_r02_settles(gait_and_map, perturb):
    gait, pmap = gait_and_map
    controller = design_controller(LinearOGY(radius=0.2, candidates=9, select="median_gain"),
                                   gait, pmap)
    run = run_closed_loop(gait, controller, perturb, 30, pmap=pmap)
    assert run.settled, (run.status, [s["error"] for s in run.steps])
