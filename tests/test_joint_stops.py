"""A joint's URDF position limits are stops no gait may pass: a user's robot whose knee stop
the Table 3 gait's swing knee reaches (it extends to +0.467 rad early in stance) fails the
step there, as ``joint_range``, at the crossing an independent integration puts it; also
when the knee is beyond its stop only between two accepted integrator steps. A stop the
motion stays clear of changes nothing, and ``gait solve`` holds a stop its first solve
crossed."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from hybridkit import load_graph
from hybridkit.cli import main
from hybridkit.gait.file import load_gait
from hybridkit.map.poincare import PoincareMap
from hybridkit.results import Status
from hybridkit.gait.shooting import STOP_MARGIN, GaitConstraints, MultipleShooting
from hybridkit.model.robot import Robot
from hybridkit.simulation.simulate import STOP_TOLERANCE, Simulator, StepRecord, simulate

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_table3.json"


def robot_with_stop(tmp_path, upper: float | None = None, joint: str = "knee_2", *,
                    lower: float | None = None, more=()):
    """The running graph on a copy of the biped whose swing knee (knee_2, or ``joint``) stops
    at ``upper`` (or ``lower``) rad, and at each (joint, side, rad) of ``more``: a user's URDF,
    as they would write it."""
    (tmp_path / "urdf").mkdir(parents=True, exist_ok=True)
    (tmp_path / "gaits").mkdir(parents=True, exist_ok=True)
    text = (ROOT / "urdf" / "kneed_biped.urdf").read_text()
    stops = [(joint, "upper", upper), (joint, "lower", lower)] + list(more)
    for name, side, value in stops:
        if value is None:
            continue
        start = text.index(f'<joint name="{name}" type="revolute">')
        old = f'{side}="{"-" if side == "lower" else ""}3.1416"'
        limit = text.index(old, start)
        text = text[:limit] + f'{side}="{float(value)!r}"' + text[limit + len(old):]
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
    return best.x, -best.fun, index, sol


def test_a_stop_the_motion_stays_clear_of_changes_nothing(tmp_path, knee_2_peak):
    _, peak, _, _ = knee_2_peak
    gait = load_gait(GAIT)
    shipped = PoincareMap(gait.system)(gait.x, gait.u)
    stopped = PoincareMap(robot_with_stop(tmp_path, peak + 1e-3))(gait.x, gait.u)
    assert stopped.ok and np.array_equal(stopped.x_next, shipped.x_next)


def test_the_step_fails_where_the_knee_reaches_its_stop(tmp_path, knee_2_peak):
    """Stop 0.05 rad below the peak: joint_range, named, at the state where knee_2 is on its
    stop (1e-10 rad), reached at the time the independent integration gives (1e-7 s)."""
    t_peak, peak, index, _ = knee_2_peak
    upper = peak - 0.05
    system = robot_with_stop(tmp_path, upper)
    gait = load_gait(GAIT)
    result = simulate(system, gait.x, gait.u, 1)
    assert result.status is Status.JOINT_RANGE
    assert "mode 'stance': joint 'knee_2' reached its URDF upper limit" in result.message
    q_end, t_end = result.q[-1], result.t[-1]
    assert upper < q_end[index] <= upper + 2 * STOP_TOLERANCE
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
    assert PoincareMap(system)(gait.x, gait.u).status is Status.JOINT_RANGE


def test_a_lower_stop_fails_the_step_where_it_is_reached(tmp_path):
    """The swing thigh (hip_2) swings back to -1.247 rad early in stance: a lower stop at -1.2
    fails the step there, named as the lower one."""
    gait = load_gait(GAIT)
    index = gait.system.robot.coordinate("hip_2")
    result = simulate(robot_with_stop(tmp_path, joint="hip_2", lower=-1.2), gait.x, gait.u, 1)
    assert result.status is Status.JOINT_RANGE
    assert "joint 'hip_2' reached its URDF lower limit -1.2 at" in result.message
    assert -1.2 - 2 * STOP_TOLERANCE <= result.q[-1][index] < -1.2


def test_a_stop_passed_between_two_integrator_steps_is_found(tmp_path, knee_2_peak):
    """Stop 1e-7 rad below the peak: the knee is beyond it for ~20 us, inside one accepted
    step of ~1.8 ms (no accepted step lands beyond it), and the step still fails there."""
    t_peak, peak, index, sol = knee_2_peak
    upper = peak - 1e-7
    gait = load_gait(GAIT)
    clear = simulate(gait.system, gait.x, gait.u, 1)
    assert np.max(clear.q[:, index]) < upper                  # hidden from the steps' ends
    t_cross = brentq(lambda t: sol.sol(t)[index] - upper, t_peak - 1e-3, t_peak, xtol=1e-14)
    # knee_1's stop is reached later (in flight), and it is nearer at the steps' ends: each
    # joint's stop is its own event, so the earlier dip is still the one found
    more = [("knee_1", "upper", -0.45)]
    result = simulate(robot_with_stop(tmp_path, upper, more=more), gait.x, gait.u, 1)
    assert result.status is Status.JOINT_RANGE and "'knee_2'" in result.message
    assert result.t[-1] == pytest.approx(t_cross, abs=1e-6)
    assert upper < result.q[-1][index] <= upper + 2 * STOP_TOLERANCE
    assert simulate(robot_with_stop(tmp_path / "k1", more=more), gait.x, gait.u, 1).t[-1] > \
        result.t[-1]                                    # knee_1's stop alone: reached later


def test_a_stop_a_guard_ends_the_mode_on_holds_before_the_guard_counts():
    """The kneed walker's swing knee leaves its stop (0) at the start of 'unlocked', whose
    joint_limit guard ignores crossings for 10 ms: started moving off the stop (hyperextending,
    +0.5 rad/s), the phase fails at once rather than passing through it; started at rest it
    flexes and the guard ends the phase at the knee strike. The locked mode's knees are held
    by their locks, not failed by their stops; the free base's sliders (+-1000 m) are no stops."""
    gait = load_gait(ROOT / "gaits" / "kneed_walker.json")
    system = gait.system
    sim = Simulator(system)
    knee = system.robot.coordinate("knee_2")
    q, v = sim.section_map.to_full(gait.x)
    assert q[knee] == 0.0 and v[knee] == 0.0
    assert sim.phase("unlocked", q, v, 0.0, gait.u, StepRecord(), None).transition is not None
    v[knee] = 0.5
    moving_off = sim.phase("unlocked", q, v, 0.0, gait.u, StepRecord(), None)
    assert moving_off.status is Status.JOINT_RANGE and "'knee_2'" in moving_off.message
    assert moving_off.t < 1e-6
    assert {stop[0] for stop in system.joint_stops_in("locked")} == {"hip_1", "hip_2"}
    assert simulate(system, gait.x, gait.u, 3).ok                # three steps, on their stops
    biped = Robot.from_urdf(ROOT / "urdf" / "kneed_biped.urdf")
    assert {stop[0] for stop in biped.joint_stops()} == {"hip_1", "knee_1", "hip_2", "knee_2"}


def test_gait_solve_holds_a_stop_its_warm_start_passes(tmp_path, capsys):
    """The default gait's knee_1 extends to -0.339 rad in flight; on a robot whose knee_1 stops
    at -0.36 rad its step fails there. ``gait solve`` warm-started from it holds the stop (the
    guess is simulated through it, the NLP keeps the knee STOP_MARGIN inside at its samples)
    and finds a gait whose re-simulated step stays within it, at a COT a little above the
    default gait's 0.469."""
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


def test_the_robust_branches_hold_the_stops_the_nominal_solve_held(tmp_path):
    """A guess that passes knee_1's stop makes the NLP hold it at every path sample of the
    flight, 1 mrad inside; the robust rounds' NLP (built anew) is given what the nominal one
    held, and holds it in the closed-loop branches' flights too."""
    system = robot_with_stop(tmp_path, -0.36, joint="knee_1")
    default = load_gait(ROOT / "gaits" / "running_level.json")
    pmap = PoincareMap(system)
    nominal = MultipleShooting(pmap, GaitConstraints(speed=10.0))
    nominal.initial_guess(default.x, default.u)
    assert [stop[0] for stop in nominal.held_stops["flight"]] == ["knee_1"]
    assert nominal.held_stops["stance"] == ()
    robust = MultipleShooting(pmap, GaitConstraints(speed=10.0, robust_perturb=0.02),
                              [np.zeros((6, 8))], held_stops=nominal.held_stops)
    labels = robust.evaluate(robust.initial_guess(default.x, default.u))["in_labels"]
    held = [label for label in labels if "knee_1" in label and "inside its URDF upper" in label]
    assert sum(f"knee_1 {STOP_MARGIN:g} inside" in label for label in held) == \
        3 * len(robust.fractions)                                 # on it at s = 0 only
    steps = {label.split("flight")[0] for label in held}          # nominal, +2 %, -2 %
    assert len(steps) == 3 and len(held) == 3 * (len(robust.fractions) + 1)   # and each end


def test_gait_solve_holds_the_urdf_velocity_limits_when_asked(tmp_path, capsys):
    """The default gait's stance knee swings at 34.5 rad/s in flight. On a robot whose joints
    are rated 30 rad/s, --urdf-velocity finds a gait within that (the knee's limit binding),
    gait check finds nothing beyond it, and the file records the option."""
    text = (ROOT / "urdf" / "kneed_biped.urdf").read_text().replace('velocity="50"', 'velocity="30"')
    (tmp_path / "urdf").mkdir()
    (tmp_path / "gaits").mkdir()
    (tmp_path / "urdf" / "kneed_biped.urdf").write_text(text)
    shutil.copy(ROOT / "gaits" / "running.yaml", tmp_path / "gaits" / "running.yaml")
    out = tmp_path / "gait.json"
    assert main(["gait", "solve", str(tmp_path / "gaits" / "running.yaml"), "--warm-start",
                 str(ROOT / "gaits" / "running_level.json"), "--urdf-velocity", "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["gait", "check", str(out), "--json"]) == 0
    speeds = json.loads(capsys.readouterr().out)["joint_speeds"]
    assert all(s["max"] <= s["urdf_velocity"] for s in speeds.values())
    assert speeds["knee_1"]["max"] > 29.9 and speeds["knee_1"]["urdf_velocity"] == 30.0
    assert json.loads(out.read_text())["provenance"]["constraints"]["urdf_velocity"] is True
