"""Frames below the terrain that no guard stops are reported (issue 16 item 4)."""

import json
from pathlib import Path

import numpy as np
import pytest

from hybridkit import Simulator, load_gait, load_graph
from hybridkit.cli import main
from hybridkit.gait.penetration import below_terrain
from hybridkit.simulation.simulate import StepRecord
from hybridkit.simulation.trajectory import StepTrajectory, Trajectory, gait_trajectory, states_at

from .test_event_location import DATA, Dip

ROOT = Path(__file__).resolve().parent.parent


def masked_flight(tmp_path, dip):
    """The closed-form spring-foot flight with its touchdown masked (the foot must land
    5 cm ahead of the body, which it never is), ended by max_duration after the dip."""
    graph = (DATA / "spring_foot.yaml").read_text().replace(
        "guard: {type: touchdown, frame: foot}",
        "guard: {type: touchdown, frame: foot, ahead_of: body, min_ahead: 0.05}").replace(
        "    max_duration: 1.0\n    min_height: {body: 0.05}",
        f"    max_duration: {dip.lead + 0.004}\n    min_height: {{body: 0.05}}")
    (tmp_path / "spring_foot.urdf").write_text((DATA / "spring_foot.urdf").read_text())
    (tmp_path / "g.yaml").write_text(graph)
    system = load_graph(tmp_path / "g.yaml")
    q, v = dip.start()
    segments = []
    out = Simulator(system).phase("flight", q, v, 0.0, np.zeros(0), StepRecord(), segments)
    assert out.transition is None                    # the masked crossing did not fire
    return Trajectory(system, (StepTrajectory(0, np.zeros(0), tuple(segments), (),
                                              out.status),))


@pytest.mark.parametrize("depth, duration", [(1e-4, 1e-3), (1e-6, 3e-4), (3e-3, 3e-3)])
def test_masked_dip_reported_with_its_closed_form_depth_and_time(tmp_path, depth, duration):
    dip = Dip(depth, duration)
    excursions = below_terrain(masked_flight(tmp_path, dip))
    assert [(e.frame, e.mode) for e in excursions] == [("foot", "flight")]
    assert excursions[0].depth == pytest.approx(depth, abs=1e-10)
    assert excursions[0].time == pytest.approx(dip.t_min, abs=1e-6)


def test_a_pass_above_the_terrain_is_not_reported(tmp_path):
    assert below_terrain(masked_flight(tmp_path, Dip(-1e-6, 3e-4))) == []


def test_compass_gait_scuff_matches_a_dense_sampling():
    """The compass gait's swing foot passes through the terrain near mid-stance (ignored by
    its ahead_of guard): one excursion per step, as deep as a 0.1 ms grid of the step says."""
    gait = load_gait(ROOT / "gaits" / "compass_gait.json")
    traj = gait_trajectory(gait, 2)
    excursions = below_terrain(traj)
    assert [(e.step, e.frame) for e in excursions] == [(0, "foot_2"), (1, "foot_2")]
    seg = traj.steps[0].segments[0]
    grid = np.arange(seg.t[0], seg.t[-1], 1e-4)
    q, _ = states_at(gait.system, seg, grid)
    sim = Simulator(gait.system)
    heights = np.array([sim.height("foot_2", qq) for qq in q])
    assert excursions[0].depth == pytest.approx(-heights.min(), rel=1e-4)
    assert excursions[0].time == pytest.approx(grid[np.argmin(heights)], abs=1e-4)


def test_gait_check_warns_and_lists_them(capsys):
    assert main(["gait", "check", str(ROOT / "gaits" / "compass_gait.json")]) == 0
    out = capsys.readouterr().out
    assert "warning: foot_2 3.61 mm below the terrain at t = 0.2599 s (stance, step 0)" in out
    assert main(["gait", "check", str(ROOT / "gaits" / "running_level.json"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["below_terrain"] == []
