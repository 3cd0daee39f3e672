"""Event-based updates on the paper's biped (issue 30 item 4): gaits/running_swing_bezier.yaml
servoes the swing thigh and the swing knee toward Bezier references in the stance leg's angle,
fitted to the Table 3 gait's stance, with their last coefficients as step-to-step controls.
Its gait is the law's own orbit next to the Table 3 gait's, and the paper's state feedback on
the torques and the coefficients brings it back from +-10 % on the full model, from where the
Table 3 gait's open-loop torques fall (tests/test_swing_pd.py)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import hybridkit
from hybridkit.controllers import PolePlacement
from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.results import RunStatus

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "running_swing_bezier.yaml"
FIT_COMMAND = ["scripts/fit_virtual_constraints.py", "gaits/running_level_table3.json",
               "--mode", "stance", "--phase", "hip_1=1", "--degree", "5", "--kp", "200",
               "--kd", "20", "--servo", "hip_motor=hip_2", "--servo", "knee_2_motor=knee_2",
               "--control", "hip_motor=4,5", "--control", "knee_2_motor=4,5"]


@pytest.fixture(scope="module")
def gaits():
    return (hybridkit.load_gait(ROOT / "gaits" / "running_level_swing_bezier.json"),
            hybridkit.load_gait(ROOT / "gaits" / "running_level_table3.json"))


def test_the_graphs_law_is_the_fit_its_header_names():
    out = subprocess.run([sys.executable, *FIT_COMMAND], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert yaml.safe_load(out.stdout)["law"] == yaml.safe_load(GRAPH.read_text())["modes"]["stance"]["law"]
    assert "largest gap 0.0098 rad" in out.stderr
    assert " ".join(FIT_COMMAND[1:]) in " ".join(GRAPH.read_text().replace("\\\n#", "").split())


def test_the_gait_is_the_laws_orbit_next_to_the_table3_gait(gaits):
    """The references smooth the swing leg's spring oscillation, so the law acts on the orbit:
    the fixed point moves from the Table 3 gait's, by 4 % in the swing thigh's rate and at
    most 0.3 % elsewhere, and its controls declare the four coefficient offsets."""
    with_law, table3 = gaits
    assert [name for _, name in with_law.system.law_parameters] == [
        "hip_motor.bezier[4]", "hip_motor.bezier[5]", "knee_2_motor.bezier[4]",
        "knee_2_motor.bezier[5]"]
    relative = np.abs(with_law.x - table3.x) / np.abs(table3.x)
    assert 0.03 < relative.max() < 0.05 and np.sort(relative)[-2] < 3e-3
    assert np.abs(with_law.u[:6] - table3.u).max() < 1e-3


def test_event_based_state_feedback_settles_from_10_percent(gaits):
    """Pole placement at r = 0.2 (least-effort eigenvectors, the full-model screen's choice)
    on the torques and the coefficients, designed once: it settles from x* (1 + 10 %) in 13
    steps and from x* (1 - 10 %) in 14 (the swing-thigh servo toward the gait's own step
    takes 6 and 9)."""
    gait = gaits[0]
    pmap = hybridkit.PoincareMap(gait.system)
    controller = design_controller(PolePlacement(radius=0.2, eigenvectors="least_effort"),
                                   gait, pmap)
    for perturb in (0.1, -0.1):
        run = run_closed_loop(gait, controller, perturb, 20, pmap=pmap)
        assert run.status is RunStatus.SETTLED and run.settled_at <= 14, perturb
