"""The Table 3 gait with a swing-leg law in the stance (issue 30 item 4): gaits/running_swing_pd.yaml
servoes the swing thigh's absolute angle with the hip motor toward the gait's own step, so
gaits/running_level_swing_pd.json is the Table 3 gait's orbit, and the paper's state
feedback on its controls now brings it back from +-10 %, from where it falls without the law
(the swing foot scuffs in the first stance)."""

from pathlib import Path

import numpy as np
import pytest

import hybridkit
from hybridkit.controllers import PolePlacement
from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.results import RunStatus

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def gaits():
    return (hybridkit.load_gait(ROOT / "gaits" / "running_level_swing_pd.json"),
            hybridkit.load_gait(ROOT / "gaits" / "running_level_table3.json"))


def test_the_swing_pd_gait_is_the_table3_orbit(gaits):
    with_law, table3 = gaits
    assert with_law.system.modes["stance"].law is not None
    assert np.abs(with_law.x - table3.x).max() < 1e-9
    assert np.abs(with_law.u - table3.u).max() < 1e-8
    pmap = hybridkit.PoincareMap(with_law.system)
    assert np.abs(pmap(with_law.x, with_law.u).x_next - with_law.x).max() < 1e-8


@pytest.mark.parametrize("perturb", [0.1, -0.1])
def test_state_feedback_settles_from_10_percent_only_with_the_law(gaits, perturb):
    """Pole placement at r = 0.3 on each gait's own (A, B), python-control's `place`
    eigenvectors (what the full-model screen keeps on both, the 'P' of their Table 3 rows):
    with the law it settles from x* (1 +- 10 %); without it the first stance's swing foot
    goes below the terrain."""
    with_law, table3 = gaits
    runs = {}
    for name, gait in (("law", with_law), ("open loop", table3)):
        pmap = hybridkit.PoincareMap(gait.system)
        controller = design_controller(PolePlacement(radius=0.3, eigenvectors="robust"),
                                       gait, pmap)
        runs[name] = run_closed_loop(gait, controller, perturb, 15, pmap=pmap)
    assert runs["law"].status is RunStatus.SETTLED and runs["law"].settled_at <= 10
    assert runs["open loop"].status is RunStatus.FELL
    assert "foot_2" in runs["open loop"].steps[-1]["message"]
