"""Figures (hybridkit.figures, ``hybridkit plot``): the plotted data against the simulation.

Checks that the figures show the right numbers: snapshots 10 ms apart with the stance foot
pinned, links drawn from the robot's kinematic tree (a hopper's prismatic leg at its current
length), a ballistic centre of mass in flight, P-Q-R-S events equal to the transition records
and to a run's section states, torques equal to the controls applied and labelled from the
URDF, eigenvalues equal to those of A and A - B K; that stick and effort figures of every
shipped gait are drawn; and that bad input exits 2 naming the file.
"""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from hybridkit.controllers import load_controller

from hybridkit import Robot, load_graph
from hybridkit.cli import main
from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.errors import UrdfError
from hybridkit.figures import (
    cot_intervals_plot,
    cot_slope_plot,
    effort_data,
    effort_plot,
    eigen_data,
    eigenvalue_plot,
    phase_data,
    phase_portrait,
    stick_data,
    stick_diagram,
    trajectory_of,
)
from hybridkit.gait.file import Gait, load_gait, write_json_atomic
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap
from hybridkit.model.graph import ControlPhase
from hybridkit.model.robot import link_segments
from hybridkit.simulation.trajectory import ReplayWarning, states_at

from .conftest import DATA, ROOT

GAIT = ROOT / "gaits" / "running_level.json"
SLOPE_GAIT = ROOT / "gaits" / "running_slope5.json"
SHIPPED_GAITS = sorted((ROOT / "gaits").glob("*.json"))
RUN_STEPS = 3
HOPPER_X = [0.05, -0.08, 0.0, 0.0]
"""Section state of the hopper (tests/data/hopper.yaml): hip 0.05 rad, leg 8 cm compressed."""


@pytest.fixture(scope="module")
def gait():
    return load_gait(GAIT)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory, gait):
    """A 3-step DLQR run from +5 %, written as ``hybridkit run`` writes it."""
    controller, spec = load_controller(ROOT / "controllers" / "dlqr.yaml")
    design_controller(controller, gait)
    result = run_closed_loop(gait, controller, 0.05, RUN_STEPS)
    path = tmp_path_factory.mktemp("run") / "run.json"
    write_json_atomic(path, result.to_json(str(GAIT), {"class": spec["class"],
                                                       "params": spec["params"]}, 0.05))
    return path


@pytest.fixture(scope="module")
def hopper():
    """One step of the hopper from a compressed leg, open loop with zero torques."""
    system = load_graph(DATA / "hopper.yaml")
    return Gait(DATA / "hopper.json", system, np.array(HOPPER_X), np.zeros(4), 1, {})


def lines(ax, gid):
    return [ln for ln in ax.lines if ln.get_gid() == gid]


def sorted_eig(values):
    values = np.asarray(values)
    return values[np.lexsort((values.imag, values.real))]


# -- stick diagram ---------------------------------------------------------------------------
def test_stick_snapshots_are_10_ms_apart_with_the_stance_foot_pinned(gait):
    traj = trajectory_of(gait)
    take_off, touchdown = (tr.time for tr in traj.steps[0].transitions)
    d = stick_data(gait)
    assert d.times[0] == 0.0
    np.testing.assert_allclose(np.diff(d.times), 0.01, atol=1e-12)
    assert 0.0 <= touchdown - d.times[-1] < 0.01
    assert d.modes == tuple("stance" if t <= take_off else "flight" for t in d.times)
    h, b, a, c, e = (d.frames.index(f) for f in ("hip", "knee_1", "foot_1", "knee_2", "foot_2"))
    assert d.frames == ("hip", "knee_1", "foot_1", "knee_2", "foot_2")   # H, B, A, C, D
    assert d.segments == ((h, b), (b, a), (h, c), (c, e))
    assert d.stance == (True, True, False, False)          # leg 1 stands (the section's anchor)
    stance = np.array(d.modes) == "stance"
    np.testing.assert_allclose(d.points[stance, a], 0.0, atol=1e-9)   # A at the origin
    assert np.all(np.linalg.norm(d.points[~stance, a], axis=1) > 1e-3)  # lifted in flight
    for (i, j), length in zip(d.segments, (0.45, 0.5, 0.45, 0.5)):      # thighs and shanks
        np.testing.assert_allclose(np.linalg.norm(d.points[:, j] - d.points[:, i], axis=1), length)

    ax = stick_diagram(d)
    stance_lines = lines(ax, "stance-leg")
    assert len(stance_lines) == len(d.times) == len(lines(ax, "swing-leg"))
    for ln, pts in zip(stance_lines, d.points):
        np.testing.assert_array_equal(np.column_stack(ln.get_data()), pts[[h, b, a]])
    for ln, pts in zip(lines(ax, "swing-leg"), d.points):
        np.testing.assert_array_equal(np.column_stack(ln.get_data()), pts[[h, c, e]])
    assert [t.get_text() for t in ax.get_legend().get_texts()][:2] == ["stance leg", "swing leg"]
    (terrain,) = lines(ax, "terrain")
    np.testing.assert_allclose(terrain.get_ydata(), 0.0)


def test_stick_centre_of_mass_is_ballistic_in_flight_and_red(gait):
    d = stick_data(gait)
    t, com = d.com_times[d.com_airborne], d.com[d.com_airborne]
    fit_y = np.polyfit(t, com[:, 1], 2, full=True)
    assert fit_y[0][0] == pytest.approx(-9.81 / 2, rel=1e-6)
    assert np.sqrt(fit_y[1][0] / len(t)) < 1e-8
    fit_x = np.polyfit(t, com[:, 0], 1, full=True)
    assert np.sqrt(fit_x[1][0] / len(t)) < 1e-8
    ax = stick_diagram(d)
    (flight,) = lines(ax, "com-flight")
    assert flight.get_color() == "red"
    np.testing.assert_array_equal(flight.get_ydata(), com[:, 1])


def test_stick_of_a_run_step_on_its_own_terrain(run_file):
    d = stick_data(run_file, step=2)
    stance = np.array(d.modes) == "stance"
    foot = d.points[stance, d.frames.index("foot_1")]
    np.testing.assert_allclose(foot - foot[0], 0.0, atol=1e-9)      # pinned where it landed
    assert foot[0, 0] > 2.0                                         # two steps down the track
    assert abs(foot[0, 1]) < 1e-9
    slope = stick_data(SLOPE_GAIT)
    ax = stick_diagram(slope)
    (terrain,) = lines(ax, "terrain")
    x, y = terrain.get_data()
    np.testing.assert_allclose(y, np.asarray(x) * np.tan(np.deg2rad(5.0)))


def test_links_come_from_the_kinematic_tree():
    """The biped draws thighs and shanks from the hip and the compass gait its legs (never the
    massless base sliders); the hopper its sleeve from the body to the prismatic joint, at the
    joint's current length, and the rod to the foot: hip to foot 0.7 m + q_leg along the leg."""
    assert link_segments(Robot.from_urdf(ROOT / "urdf" / "kneed_biped.urdf").model) == (
        ("hip", "knee_1"), ("knee_1", "foot_1"), ("hip", "knee_2"), ("knee_2", "foot_2"))
    assert link_segments(Robot.from_urdf(ROOT / "urdf" / "compass_gait.urdf").model) == (
        ("hip", "foot_1"), ("hip", "foot_2"))
    robot = Robot.from_urdf(DATA / "hopper.urdf")
    model, data = robot.model, robot.model.createData()
    assert link_segments(model) == (("body", "leg"), ("leg", "foot"))
    for hip, leg in ((0.3, -0.15), (0.0, 0.0), (-0.2, 0.12)):
        q = pin.neutral(model)
        q[robot.coordinate("hip")], q[robot.coordinate("leg")] = hip, leg
        pin.framesForwardKinematics(model, data, q)
        body, joint, foot = (data.oMf[robot.frame_id(f)].translation
                             for f in ("body", "leg", "foot"))
        assert np.linalg.norm(joint - body) == pytest.approx(0.3 + leg, abs=1e-12)
        assert np.linalg.norm(foot - joint) == pytest.approx(0.4, abs=1e-12)
        along_leg = np.array([np.sin(hip), 0.0, -np.cos(hip)])          # foot forward: hip > 0
        np.testing.assert_allclose(foot - body, (0.7 + leg) * along_leg, atol=1e-12)


def test_stick_of_a_hopper_draws_its_prismatic_leg_at_its_current_length(hopper):
    d = stick_data(hopper)
    body, joint, foot = (d.frames.index(f) for f in ("body", "leg", "foot"))
    assert d.segments == ((body, joint), (joint, foot)) and d.stance == (True, True)
    sleeve = np.linalg.norm(d.points[:, joint] - d.points[:, body], axis=1)
    np.testing.assert_allclose(np.linalg.norm(d.points[:, foot] - d.points[:, joint], axis=1), 0.4)
    traj = trajectory_of(hopper)
    in_stance = np.array(d.modes) == "stance"
    q = states_at(hopper.system, traj.steps[0].segments[0], d.times[in_stance])[0]
    np.testing.assert_allclose(sleeve[in_stance], 0.3 + q[:, hopper.system.robot.coordinate("leg")],
                               atol=1e-12)
    assert sleeve[0] == pytest.approx(0.3 + HOPPER_X[1], abs=1e-12)     # compressed at the start
    assert np.ptp(sleeve) > 0.05                                        # and it extends
    ax = stick_diagram(d)
    assert len(lines(ax, "stance-leg")) == len(d.times) and not lines(ax, "swing-leg")
    for ln, pts in zip(lines(ax, "stance-leg"), d.points):
        np.testing.assert_array_equal(np.column_stack(ln.get_data()), pts[[body, joint, foot]])


# -- phase portrait --------------------------------------------------------------------------
def test_phase_events_match_the_transition_records(gait):
    robot = gait.system.robot
    hip_1, hip_2 = robot.coordinate("hip_1"), robot.coordinate("hip_2")
    traj = trajectory_of(gait, steps=2)
    off_0, td_0 = traj.steps[0].transitions
    off_1, td_1 = traj.steps[1].transitions
    d = phase_data(gait)
    assert [e.letter for e in d.events] == ["P", "Q", "R", "S", "P"]
    expected = [(0.0, gait.x[0], gait.x[4]),
                (off_0.time, off_0.q_after[hip_1], off_0.v_after[hip_1]),   # BH leaves the ground
                (td_0.time, td_0.q_after[hip_2], td_0.v_after[hip_2]),      # relabelled: BH swings
                (off_1.time, off_1.q_after[hip_2], off_1.v_after[hip_2]),
                (td_1.time, td_1.q_after[hip_1], td_1.v_after[hip_1])]      # BH stands again
    for ev, (t, theta, rate) in zip(d.events, expected):
        assert (ev.time, ev.theta, ev.theta_dot) == (t, theta, rate)
    np.testing.assert_allclose([d.events[-1].theta, d.events[-1].theta_dot],
                               [d.events[0].theta, d.events[0].theta_dot], atol=1e-8)  # closed
    assert d.jumps == ((td_0.q_before[hip_1], td_0.v_before[hip_1], td_0.v_after[hip_2]),
                       (td_1.q_before[hip_2], td_1.v_before[hip_2], td_1.v_after[hip_1]))
    assert [(c.k, c.mode, c.standing) for c in d.curves] == [
        (0, "stance", True), (0, "flight", True), (1, "stance", False), (1, "flight", False)]

    ax = phase_portrait(d)
    for letter in "PQRS":
        marked = [(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in lines(ax, f"event-{letter}")]
        assert marked == [(e.theta, e.theta_dot) for e in d.events if e.letter == letter]
    jumps = lines(ax, "touchdown")
    assert [tuple(ln.get_xdata()) for ln in jumps] == [(j[0], j[0]) for j in d.jumps]  # vertical


def test_phase_of_a_run_overlays_every_step_on_the_limit_cycle(run_file):
    run = json.loads(run_file.read_text())
    d = phase_data(run_file)
    assert sorted({c.k for c in d.curves}) == list(range(RUN_STEPS))
    starts = [e for e in d.events if e.letter in "PR"]
    for k, ev in enumerate(starts):                   # x(k) of the run file: BH stance at even k
        x = run["steps"][k]["x"]
        assert ev.letter == ("P" if k % 2 == 0 else "R")
        i = 0 if k % 2 == 0 else 2
        assert (ev.theta, ev.theta_dot) == pytest.approx((x[i], x[i + 4]), abs=1e-9)
    ref = d.reference
    assert [e.letter for e in ref.events] == ["P", "Q", "R", "S", "P"]
    ax = phase_portrait(d)
    assert len(lines(ax, "phase-reference")) == 4
    assert len(lines(ax, "phase-stance")) == RUN_STEPS


def test_run_replay_reproduces_the_recorded_states(run_file, tmp_path, capsys):
    traj = trajectory_of(run_file)
    assert len(traj.steps) == RUN_STEPS
    assert traj.deviation < 1e-9
    run = json.loads(run_file.read_text())
    for st, entry in zip(traj.steps, run["steps"][1:]):
        np.testing.assert_allclose(st.x_next, entry["x"], atol=1e-9)
    # a run written elsewhere finds its gait among the shipped ones by file name
    run["gait"] = "somewhere/else/running_level.json"
    run["steps"][2]["x"][0] += 1e-3                     # tampered: the replay warns, once
    moved = tmp_path / "moved_run.json"
    moved.write_text(json.dumps(run))
    with pytest.warns(ReplayWarning, match="differ from the file's by up to 0.001"):
        assert trajectory_of(moved).deviation == pytest.approx(1e-3, rel=1e-6)
    assert main(["plot", "effort", str(moved), "-o", str(tmp_path / "effort")]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"{moved}: warning: the re-simulated section states differ")
    assert err.count("\n") == 1


# -- control effort --------------------------------------------------------------------------
def test_effort_equals_the_controls_applied_in_each_step(run_file):
    run = json.loads(run_file.read_text())
    traj = trajectory_of(run_file)
    d = effort_data(run_file)
    assert d.steps == RUN_STEPS and len(d.contact) == RUN_STEPS
    for st, entry in zip(traj.steps, run["steps"]):
        u = np.array(entry["u"])
        take_off = st.transitions[0].time
        for t_mid, expected in (((st.t0 + take_off) / 2, u[:3]), ((take_off + st.t_end) / 2, u[3:])):
            j = np.searchsorted(d.t, t_mid, side="right") - 1
            np.testing.assert_array_equal(d.torque[j], expected)
        assert (st.t0, take_off) in d.contact
    ax = effort_plot(d)
    for j, motor in enumerate(d.motors):
        (ln,) = lines(ax, f"torque-{motor}")
        assert ln.get_drawstyle() == "steps-post"
        np.testing.assert_array_equal(ln.get_ydata(), d.torque[:, j])


def test_effort_switches_at_the_interval_boundaries(gait):
    system = gait.system.with_phases((ControlPhase("stance", 2, 0.02), ControlPhase("flight", 1, None)))
    u_s, u_f = gait.u[:3], gait.u[3:]
    u = np.concatenate((u_s, u_s + [0.0, 5.0, 0.0], u_f))
    d = effort_data(Gait(GAIT, system, gait.x, u, 1, {}))
    take_off = trajectory_of(Gait(GAIT, system, gait.x, u, 1, {})).steps[0].transitions[0].time
    assert d.t[:3].tolist() == [0.0, 0.02, take_off]
    np.testing.assert_array_equal(d.torque[:3], [u_s, u_s + [0.0, 5.0, 0.0], u_f])


def test_effort_under_a_law_follows_its_torque_between_the_samples():
    """Under the HZD walker's stance law the effort is drawn at the simulator's samples (the
    torques the step applied there) and on a 0.5 ms grid between them, where the torque is
    the law's at states_at's states: not a staircase at the integrator's steps."""
    from hybridkit.figures.effort import LAW_SPACING

    gait = load_gait(ROOT / "gaits" / "five_link_walker_hzd.json")
    stance = trajectory_of(gait).steps[0].segments[0]
    d = effort_data(gait)
    inside = d.t <= stance.t[-1]
    assert inside.sum() > len(stance.t) and np.diff(d.t[inside]).max() <= LAW_SPACING + 1e-12
    at_samples = np.searchsorted(d.t, stance.t)
    np.testing.assert_allclose(d.torque[at_samples], stance.motor_torque, atol=1e-6)


def test_effort_legend_is_the_urdf_motor_labels(gait, hopper, tmp_path):
    ax = effort_plot(gait)
    assert [t.get_text() for t in ax.get_legend().get_texts()][1:] == [
        "u1 hip (q3 - q1)", "u2 knee B (q2)", "u3 knee C (q4)"]      # after "stance"
    assert effort_data(hopper).labels == ("hip torque (N m)", "leg_motor")   # default: the name
    urdf = tmp_path / "hopper.urdf"
    text = (DATA / "hopper.urdf").read_text()
    urdf.write_text(text.replace('label="hip torque (N m)"', 'label=" "'))
    with pytest.raises(UrdfError, match=r"<hybridkit:motor name='hip_motor'>: attribute 'label': "
                       "expected legend text"):
        Robot.from_urdf(urdf)


# -- eigenvalues -----------------------------------------------------------------------------
def test_eigenvalues_of_A_and_of_the_closed_loop(gait):
    lin = linearize(PoincareMap(gait.system), gait.x, gait.u)
    from_metrics = eigen_data(gait)
    np.testing.assert_allclose(sorted_eig(from_metrics.open_loop), sorted_eig(lin.eigenvalues),
                               atol=1e-6)
    spec = ROOT / "controllers" / "pole_placement.yaml"
    d = eigen_data(gait, spec)
    controller, _ = load_controller(spec)
    controller.attach(gait.x, gait.u, lin.A, lin.B)
    np.testing.assert_allclose(sorted_eig(d.closed_loop),
                               sorted_eig(np.linalg.eigvals(lin.A - lin.B @ controller.K)), atol=1e-9)
    assert np.max(np.abs(d.closed_loop)) <= 0.2 + 1e-6
    assert d.closed_label == "A - B K"
    ax = eigenvalue_plot(d)
    (a,) = lines(ax, "eig-A")
    np.testing.assert_array_equal(a.get_xdata() + 1j * a.get_ydata(), d.open_loop)
    (closed,) = lines(ax, "eig-closed")
    np.testing.assert_array_equal(closed.get_xdata() + 1j * closed.get_ydata(), d.closed_loop)
    (circle,) = lines(ax, "unit-circle")
    np.testing.assert_allclose(np.hypot(*circle.get_data()), 1.0)


def test_eigenvalues_of_a_run_use_its_controller(run_file, gait):
    d = eigen_data(run_file)
    assert d.closed_loop is not None and np.max(np.abs(d.closed_loop)) < 1.0
    np.testing.assert_allclose(sorted_eig(d.open_loop), sorted_eig(eigen_data(gait).open_loop),
                               atol=1e-6)


# -- COT curves ------------------------------------------------------------------------------
def test_cot_slope_plots_the_solved_points_in_order(tmp_path):
    csv = tmp_path / "slope.csv"
    csv.write_text("slope_deg,cot,speed\n5,3.0,10\n-5,2.2,10\n0,2.6,10\n10,,\n")
    ax = cot_slope_plot(csv)
    (ln,) = lines(ax, "cot")
    assert list(ln.get_xdata()) == [-5.0, 0.0, 5.0]
    assert list(ln.get_ydata()) == [2.2, 2.6, 3.0]
    assert "not solved: 10 deg" in [t.get_text() for t in ax.texts]
    (paper,) = lines(ax, "paper")
    assert list(zip(paper.get_xdata(), paper.get_ydata())) == [(0.0, 1.98), (5.0, 2.29)]


def test_cot_slope_of_the_shipped_sweep():
    rows = [r.split(",") for r in (ROOT / "docs/results/cot_vs_slope.csv").read_text().split()[1:]]
    (ln,) = lines(cot_slope_plot(ROOT / "docs/results/cot_vs_slope.csv"), "cot")
    assert list(ln.get_ydata()) == [float(r[1]) for r in rows if r[1]]


def test_cot_intervals_from_a_synthetic_csv(tmp_path):
    csv = tmp_path / "intervals.csv"
    csv.write_text("interval_s,stance_intervals,flight_intervals,cot,flight_dt\n"
                   "0.0403,1,1,2.62,\n0.01,8,8,1.9,0.02\n0.02,4,4,2.1,0.04\n0.005,16,16,,0.01\n")
    ax = cot_intervals_plot(csv)
    (ln,) = lines(ax, "cot")
    np.testing.assert_allclose(ln.get_xdata(), [10.0, 20.0, 40.3])    # ms
    assert list(ln.get_ydata()) == [1.9, 2.1, 2.62]
    assert sorted(t.get_text() for t in ax.texts) == ["1+1", "4+4", "8+8", "not solved: 5 ms"]


# -- command line ----------------------------------------------------------------------------
def test_cli_writes_png_and_svg_atomically_and_reproducibly(tmp_path, capsys):
    csv = tmp_path / "intervals.csv"
    csv.write_text("interval_s,stance_intervals,flight_intervals,cot\n0.01,8,8,1.9\n0.02,4,4,2.1\n")
    out = tmp_path / "fig" / "cot"
    assert main(["plot", "cot-intervals", str(csv), "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["png"] == f"{out}.png" and summary["svg"] == f"{out}.svg"
    assert sorted(p.name for p in out.parent.iterdir()) == ["cot.png", "cot.svg"]  # no temp left
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = out.with_suffix(".svg").read_bytes()
    ET.fromstring(svg)
    assert main(["plot", "cot-intervals", str(csv), "-o", f"{out}.svg"]) == 0  # suffix dropped
    assert out.with_suffix(".svg").read_bytes() == svg


def test_cli_stick_of_a_gait(tmp_path, capsys):
    out = tmp_path / "stick"
    assert main(["plot", "stick", str(GAIT), "-o", str(out)]) == 0
    assert "23 snapshots 10 ms apart" in capsys.readouterr().out      # a 0.223 s step
    assert out.with_suffix(".png").stat().st_size > 0 and out.with_suffix(".svg").is_file()


@pytest.mark.parametrize("gait_file", SHIPPED_GAITS, ids=lambda p: p.stem)
def test_cli_stick_and_effort_of_every_shipped_gait(gait_file, tmp_path, capsys):
    """Every shipped gait draws its stick figure; its effort figure too, or, for a graph
    without motors (the passive walkers), exits 2 saying so."""
    out = tmp_path / "fig"
    assert main(["plot", "stick", str(gait_file), "-o", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["snapshots"] > 1
    assert out.with_suffix(".png").stat().st_size > 0
    system = load_gait(gait_file).system
    if system.motors:
        assert main(["plot", "effort", str(gait_file), "-o", str(tmp_path / "effort")]) == 0
        assert f"{len(system.motors)} motors" in capsys.readouterr().out
    else:
        _exit_2(capsys, ["plot", "effort", str(gait_file), "-o", str(tmp_path / "effort")],
                gait_file, f"graph: the mode graph {system.path.name} drives no motors",
                "no control effort to plot")
        assert not list(tmp_path.glob("effort.*"))


def _exit_2(capsys, argv, path, *words):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(str(path)), err
    for w in words:
        assert w in err, err


def test_cli_bad_input_exits_2_naming_the_file(tmp_path, capsys, run_file):
    out = str(tmp_path / "x")
    csv = tmp_path / "bad.csv"
    csv.write_text("interval_s,stance_intervals,cot\n0.01,8,1.9\n")
    _exit_2(capsys, ["plot", "cot-intervals", str(csv), "-o", out], csv, "column 'flight_intervals'",
            "missing")
    csv.write_text("slope_deg,cot\n0,2.6\n5,high\n")
    _exit_2(capsys, ["plot", "cot-slope", str(csv), "-o", out], csv, f"{csv}:3", "column 'cot'",
            "expected a number, got 'high'")
    _exit_2(capsys, ["plot", "stick", str(csv), "-o", out], csv, "not valid JSON")
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "hybridkit.table/1"}))
    _exit_2(capsys, ["plot", "phase", str(other), "-o", out], other, "format",
            "'hybridkit.gait/1'", "'hybridkit.run/1'")
    run = json.loads(run_file.read_text())
    run["steps"][1]["x"] = run["steps"][1]["x"][:7]
    broken = tmp_path / "broken_run.json"
    broken.write_text(json.dumps(run))
    _exit_2(capsys, ["plot", "effort", str(broken), "-o", out], broken, "steps[1].x",
            "expected a list of 8 finite numbers")
    run = json.loads(run_file.read_text())
    run["gait"] = "nowhere/missing_gait.json"
    broken.write_text(json.dumps(run))
    _exit_2(capsys, ["plot", "phase", str(broken), "-o", out], broken, "gait:",
            "'nowhere/missing_gait.json' not found")
    _exit_2(capsys, ["plot", "stick", str(run_file), "--step", str(RUN_STEPS), "-o", out], run_file,
            f"--step {RUN_STEPS}", f"steps 0..{RUN_STEPS - 1}")
    _exit_2(capsys, ["plot", "stick", str(GAIT), "--controller", "c.yaml", "-o", out], GAIT,
            "--controller")
    assert not list(tmp_path.glob("x.*"))
