"""Table 3's early stop: a run ends once it cannot leave the settling tolerance again."""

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
