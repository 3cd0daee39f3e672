"""A joint's URDF position limits are stops no gait may pass: a user's robot whose knee stop
the Table 3 gait's swing knee reaches (it extends to +0.467 rad early in stance) fails the
step there, as ``joint_range``, at the crossing an independent integration puts it; also
when the knee is beyond its stop only between two accepted integrator steps. A stop the
motion stays clear of changes nothing, and ``gait solve`` holds a stop its first solve
crossed."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from hybridkit import load_graph
from hybridkit.cli import main
from hybridkit.gait.file import load_gait
from hybridkit.map.poincare import PoincareMap
from hybridkit.results import Status
from hybridkit.simulation.simulate import simulate

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_table3.json"


def robot_with_stop(tmp_path, upper: float, joint: str = "knee_2"):
    """The running graph on a copy of the biped whose swing knee (knee_2, or ``joint``) stops
    at ``upper`` rad: a user's URDF, as they would write it."""
    (tmp_path / "urdf").mkdir()
    (tmp_path / "gaits").mkdir()
    text = (ROOT / "urdf" / "kneed_biped.urdf").read_text()
    start = text.index(f'<joint name="{joint}" type="revolute">')
    limit = text.index('upper="3.1416"', start)
    text = text[:limit] + f'upper="{float(upper)!r}"' + text[limit + len('upper="3.1416"'):]
    (tmp_path / "urdf" / "kneed_biped.urdf").write_text(text)
    shutil.copy(ROOT / "gaits" / "running.yaml", tmp_path / "gaits" / "running.yaml")
    return load_graph(tmp_path / "gaits" / "running.yaml")


@pytest.fixture(scope="module")
def knee_2_peak():
    """(time, angle) of the swing knee's largest extension in the first stance of the Table 3
    gait, from scipy's DOP853 at rtol 1e-12 on the stance flow and a bounded minimisation
    of its dense output (independent of hybridkit's integrator and event location)."""
    gait = load_gait(GAIT)
    system = gait.system
    pmap = PoincareMap(system)
    dyn = pmap.simulator.dynamics["stance"]
    q0, v0 = pmap.section_map.to_full(gait.x)
    dyn.set_anchor(np.zeros(3))
    torques, _ = system.phase_torques("stance", gait.u)
    flow = dyn.flow(dyn.motor_matrix @ torques[0])
    sol = solve_ivp(flow, (0.0, 0.05), np.concatenate((q0, v0)), method="DOP853",
                    rtol=1e-12, atol=1e-12, dense_output=True)
    index = system.robot.coordinate("knee_2")
    best = minimize_scalar(lambda t: -sol.sol(t)[index], bounds=(0.02, 0.045), method="bounded",
                           options={"xatol": 1e-12})
    return best.x, -best.fun, index


def test_a_stop_the_motion_stays_clear_of_changes_nothing(tmp_path, knee_2_peak):
    _, peak, _ = knee_2_peak
    gait = load_gait(GAIT)
    shipped = PoincareMap(gait.system)(gait.x, gait.u)
    stopped = PoincareMap(robot_with_stop(tmp_path, peak + 1e-3))(gait.x, gait.u)
    assert stopped.ok and np.array_equal(stopped.x_next, shipped.x_next)


def test_the_step_fails_where_the_knee_reaches_its_stop(tmp_path, knee_2_peak):
    """Stop 0.05 rad below the peak: joint_range, named, at the state where knee_2 is on its
    stop (1e-10 rad), reached at the time the independent integration gives (1e-7 s)."""
    t_peak, peak, index = knee_2_peak
    upper = peak - 0.05
    system = robot_with_stop(tmp_path, upper)
    gait = load_gait(GAIT)
    result = simulate(system, gait.x, gait.u, 1)
    assert result.status is Status.JOINT_RANGE
    assert "mode 'stance': joint 'knee_2' reached its URDF upper limit" in result.message
    q_end, t_end = result.q[-1], result.t[-1]
    assert q_end[index] == pytest.approx(upper, abs=1e-10)
    assert 0.0 < t_end < t_peak
    pmap = PoincareMap(system)
    q0, v0 = pmap.section_map.to_full(gait.x)
    dyn = pmap.simulator.dynamics["stance"]
    dyn.set_anchor(np.zeros(3))
    torques, _ = system.phase_torques("stance", gait.u)
    sol = solve_ivp(dyn.flow(dyn.motor_matrix @ torques[0]), (0.0, t_peak),
                    np.concatenate((q0, v0)), method="DOP853", rtol=1e-12, atol=1e-12,
                    events=lambda t, y: upper - y[index])
    assert t_end == pytest.approx(sol.t_events[0][0], abs=1e-7)
    assert not PoincareMap(system)(gait.x, gait.u).ok


def test_a_stop_passed_between_two_integrator_steps_is_found(tmp_path, knee_2_peak):
    """Stop 1e-7 rad below the peak: the knee is beyond it for ~20 us, inside one accepted
    step of ~1.8 ms (no accepted step lands beyond it), and the step still fails there."""
    t_peak, peak, index = knee_2_peak
    upper = peak - 1e-7
    gait = load_gait(GAIT)
    clear = simulate(gait.system, gait.x, gait.u, 1)
    assert np.max(clear.q[:, index]) < upper                  # hidden from the steps' ends
    result = simulate(robot_with_stop(tmp_path, upper), gait.x, gait.u, 1)
    assert result.status is Status.JOINT_RANGE
    assert result.t[-1] == pytest.approx(t_peak, abs=1e-4)
    assert result.q[-1][index] == pytest.approx(upper, abs=1e-10)


def test_gait_solve_holds_a_stop_its_warm_start_passes(tmp_path, capsys):
    """The default gait's knee_1 extends to -0.339 rad in flight; on a robot whose knee_1 stops
    at -0.36 rad its step fails there. ``gait solve`` warm-started from it holds the stop (the
    guess is simulated through it, the NLP keeps the knee STOP_MARGIN inside at its samples)
    and finds a gait whose re-simulated step stays within it, at a COT a little above the
    default gait's 0.469."""
    from hybridkit.gait.shooting import STOP_MARGIN

    default = load_gait(ROOT / "gaits" / "running_level.json")
    index = default.system.robot.coordinate("knee_1")
    assert np.max(simulate(default.system, default.x, default.u, 1).q[:, index]) > -0.34
    system = robot_with_stop(tmp_path, -0.36, joint="knee_1")
    assert simulate(system, default.x, default.u, 1).status is Status.JOINT_RANGE
    out = tmp_path / "gait.json"
    assert main(["gait", "solve", str(tmp_path / "gaits" / "running.yaml"), "--warm-start",
                 str(ROOT / "gaits" / "running_level.json"), "-o", str(out)]) == 0
    capsys.readouterr()
    gait = load_gait(out)
    step = simulate(gait.system, gait.x, gait.u, 1)
    assert step.ok and np.max(step.q[:, index]) <= -0.36
    assert np.max(step.q[:, index]) >= -0.36 - 5 * STOP_MARGIN     # the stop is what binds
    assert np.max(np.abs(PoincareMap(system)(gait.x, gait.u).x_next - gait.x)) < 1e-8
    assert 0.469 < gait.data["metrics"]["cot"] < 0.5
