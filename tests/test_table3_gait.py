"""The Table 3 gait (issue 18): the paper's controllers on the full nonlinear model.

gaits/running_level_table3.json (``bash gaits/make_gaits.sh table3``): issue 18's must-show
runs. Pole placement from 5 % settles within 7 steps and linear OGY at r = 0.2 from 5 %
settles; state feedback at r = 0.3 from 10 % does not settle on this gait (strict xfail),
and does on gaits/running_level_table3_10pct.json (tests/test_table3_10pct_gait.py), whose
Table 3 matches fewer of the paper's cells. ``eigenvectors: auto`` decides on the full model.
"""

from pathlib import Path

import pytest
from hybridkit.controllers import LinearOGY, PolePlacement, load_controller

from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.gait.file import load_gait
from hybridkit.map.poincare import PoincareMap

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_table3.json"


@pytest.fixture(scope="module")
def gait_and_map():
    gait = load_gait(GAIT)
    return gait, PoincareMap(gait.system)


def test_gait_is_below_the_independent_gaits_cot(gait_and_map):
    gait, _ = gait_and_map
    assert gait.data["metrics"]["cot"] < 2.672          # issue 18's independent gait
    assert gait.data["provenance"]["command"].startswith("hybridkit gait solve")


NOT_REACHED = ("the gait of the closest Table 3 has no 10 % basin (README, Table 3; the 10 % "
               "gait has one): ")


def test_pole_placement_from_5_percent_settles_within_7_steps(gait_and_map):
    gait, pmap = gait_and_map
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(controller, gait, pmap)
    run = run_closed_loop(gait, controller, 0.05, 15, pmap=pmap)
    assert run.settled and run.settled_at <= 7, (run.status, run.settled_at)


def test_linear_ogy_r02_from_5_percent_settles(gait_and_map):
    gait, pmap = gait_and_map
    controller = design_controller(LinearOGY(radius=0.2, candidates=9, select="median_gain"),
                                   gait, pmap)
    run = run_closed_loop(gait, controller, 0.05, 30, pmap=pmap)
    assert run.settled, (run.status, [s["error"] for s in run.steps])


@pytest.mark.xfail(strict=True, reason=NOT_REACHED + "from 10 % the swing foot scuffs the "
                   "ground in the first or a later stance")
def test_state_feedback_r03_from_10_percent_settles(gait_and_map):
    gait, pmap = gait_and_map
    controller = design_controller(PolePlacement(radius=0.3), gait, pmap)
    run = run_closed_loop(gait, controller, 0.10, 30, pmap=pmap)
    assert run.settled, (run.status, [s["error"] for s in run.steps])


def test_auto_decides_on_the_full_model_and_caches_its_verdict(gait_and_map):
    """On this gait the screen keeps `place`'s robust eigenvectors (least effort's nearly
    defective ones settle later from +-5 %)."""
    gait, pmap = gait_and_map
    controller = design_controller(PolePlacement(radius=0.3), gait, pmap)
    d = controller.describe()
    assert d["eigenvectors_decided_by"] == "full model"
    screen = d["eigenvector_screen"]
    assert set(screen) == {"least_effort", "robust"}
    kept = screen[d["eigenvectors"]]
    assert all(isinstance(s, int) for s in kept.values()), screen   # the kept rule settles
    assert d["eigenvectors"] == "robust"
    # the verdict is cached per gait and poles: a second design does not screen again
    again = design_controller(PolePlacement(radius=0.3), gait, pmap)
    assert again.eigenvector_rule == d["eigenvectors"]
    assert again.describe()["eigenvector_screen"] == screen


def test_auto_without_a_map_keeps_the_rank_rule(gait_and_map):
    gait, pmap = gait_and_map
    from hybridkit.map.linearize import linearize
    lin = linearize(pmap, gait.x, gait.u)
    c = PolePlacement(radius=0.3, eigenvectors="auto").attach(gait.x, gait.u, lin.A, lin.B)
    assert c.eigenvector_rule == "least_effort"          # rank B = 6 < 8
    assert c.describe()["eigenvectors_decided_by"] == "rank B"


def test_table3_runs_stop_once_settled_for_good(gait_and_map):
    """Table 3's runs end once the error is below tolerance / (10 kappa), kappa the largest
    amplification of the linear closed loop: they settle at the step the full 50-step run
    does, in fewer steps."""
    from hybridkit.control.closed_loop import SETTLE_TOLERANCE, settled_for_good

    gait, pmap = gait_and_map
    for controller in (design_controller(PolePlacement(radius=0.3), gait, pmap),
                       design_controller(LinearOGY(radius=0.2, select="median_gain"), gait,
                                         pmap)):
        stop = settled_for_good(controller)
        assert stop is not None and stop <= SETTLE_TOLERANCE / 10.0
        full = run_closed_loop(gait, controller, 0.05, 50, pmap=pmap)
        short = run_closed_loop(gait, controller, 0.05, 50, pmap=pmap, stop_within=stop)
        assert full.settled and short.settled and short.settled_at == full.settled_at
        assert len(short.steps) < len(full.steps)
        assert max(s["error"] for s in full.steps[len(short.steps):]) <= SETTLE_TOLERANCE
    open_loop, _ = load_controller(ROOT / "controllers" / "open_loop.yaml")
    design_controller(open_loop, gait, pmap)
    assert settled_for_good(open_loop) is None           # unstable open loop: no early stop
