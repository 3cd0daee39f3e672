"""A gait problem is declared, not hard-wired (issue 29 item 1): joint bounds per mode, a
margin from every URDF stop, step length and duration bounds and the objective, as
GaitConstraints fields, NLP rows with exact gradients, ``gait:`` keys of the graph and
``gait solve`` options, recorded in the provenance and re-read from it."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from hybridkit import SpecError, load_gait, load_graph
from hybridkit.cli import main
from hybridkit.gait.problem import active_times, declared_problem
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting
from hybridkit.gait.verify import constraint_violations
from hybridkit.map.poincare import PoincareMap
from hybridkit.simulation.trajectory import simulate_steps

from .differences import central_columns
from .test_spec import check_message, line_of, write_case

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "running.yaml"
LEVEL = ROOT / "gaits" / "running_level.json"
VAR4 = ROOT / "gaits" / "running_level_var4.json"
PROBLEM = GaitConstraints(
    speed=10.0, joint_bounds=(("stance", "knee_1", -1.5, -0.7), ("flight", "hip_2", 0.1, 1.5)),
    stop_margin=0.05, min_step_length=2.0, max_step_length=2.5, min_step_duration=0.2,
    max_step_duration=0.3, objective="weighted", objective_weights=(1.0, 1e-5),
    regularise=1e-6)
"""Every new setting at once, none of them broken at the default gait."""
NEW_ROWS = ("joint bound", "step length", "step duration", "inside its URDF")


def _central_differences(shooting, z, rows, columns):
    """Central differences of [f; g_in[rows]] in the columns of z (step 1e-6 relative)."""
    def values(zz):
        out = shooting._evaluate(zz)
        return np.concatenate(([out["f"]], out["g_in"][rows]))
    return central_columns(values, z, columns)


def _torque_integral(gait) -> float:
    """sum_motors integral tau^2 dt of one re-simulated step: its segments' torques are
    piecewise constant, each held from its sample to the next (a switch is sampled twice)."""
    trajectory = simulate_steps(gait.system, gait.x, [gait.u])
    total = 0.0
    for segment in trajectory.steps[0].segments:
        squares = np.sum(segment.motor_torque ** 2, axis=1)
        total += float(squares[:-1] @ np.diff(segment.t))
    return total


def test_problem_rows_and_objective_have_exact_gradients():
    """The joint bounds, the stop margin, the step's length and duration and the weighted,
    regularised objective against central differences in every unknown."""
    gait = load_gait(LEVEL)
    shooting = MultipleShooting(PoincareMap(gait.system), PROBLEM)
    z = shooting.initial_guess(gait.x, gait.u)
    e = shooting.evaluate(z)
    rows = [i for i, label in enumerate(e["in_labels"]) if any(k in label for k in NEW_ROWS)]
    labels = [e["in_labels"][i] for i in rows]
    samples = len(shooting.fractions) + 1                     # and the phase's end
    stops = sum(len(gait.system.joint_stops_in(m)) for m in shooting.cycle)
    assert len(rows) == stops * samples + 2 * 2 * samples + 4
    assert "stance (phase 1 of the step): knee_1 at least -1.5 (joint bound, lower) at 50.0% " \
           "of the phase (rad)" in labels
    assert "flight (phase 2 of the step): hip_2 at most 1.5 (joint bound, upper) at the " \
           "phase's end (rad)" in labels
    assert "step length at most 2.5 (m)" in labels and "step duration at least 0.2 (s)" in labels
    assert min(e["g_in"][rows]) >= 0.0                        # none broken at the gait
    exact = np.vstack((e["df"], e["dg_in"][rows]))
    fd = _central_differences(shooting, z, rows, range(shooting.nz))
    relative = np.linalg.norm(exact - fd, axis=1) / (np.linalg.norm(fd, axis=1) + 1e-12)
    assert relative.max() <= 1e-6 and np.linalg.norm(fd[0]) > 0.0


def test_torque_objective_gradient_across_interval_switches():
    """The integrated squared torque of four + four intervals (the stance ends 1 ms into its
    last interval, the flight's last one holds 30 ms past its dt) in u and the durations."""
    gait = load_gait(VAR4)
    shooting = MultipleShooting(PoincareMap(gait.system),
                                GaitConstraints(speed=10.0, objective="torque"))
    z = shooting.initial_guess(gait.x, gait.u)
    columns = np.concatenate((shooting.iu, shooting.it))
    exact = shooting.evaluate(z)["df"][columns]
    fd = _central_differences(shooting, z, [], columns)[0]
    assert np.linalg.norm(exact - fd) <= 1e-6 * np.linalg.norm(fd)


def test_active_times_cut_at_the_phase_end_and_hold_the_last_interval():
    active, dactive = active_times(4, 0.02, 0.061)
    assert np.allclose(active, [0.02, 0.02, 0.02, 0.001]) and list(dactive) == [0, 0, 0, 1]
    active, dactive = active_times(4, 0.02, 0.05)
    assert np.allclose(active, [0.02, 0.02, 0.01, 0.0]) and list(dactive) == [0, 0, 1, 0]
    active, dactive = active_times(4, 0.04, 0.19)              # the last holds past its dt
    assert np.allclose(active, [0.04, 0.04, 0.04, 0.07]) and list(dactive) == [0, 0, 0, 1]
    assert active_times(1, None, 0.3)[0].tolist() == [0.3]


@pytest.mark.parametrize("path", [LEVEL, VAR4])
def test_objective_equals_a_resimulation(path):
    """f of the NLP at a gait = the same objective computed from an event-driven
    re-simulation: its torques integrated over its own time, its step length and COT."""
    gait = load_gait(path)
    pmap = PoincareMap(gait.system)
    result = pmap(gait.x, gait.u)
    torque = _torque_integral(gait) / result.step_length
    regulariser = 1e-6 * float(gait.u @ gait.u) / gait.u.size
    for spec, expected in (
            (GaitConstraints(speed=10.0, objective="torque"), torque),
            (GaitConstraints(speed=10.0, objective="weighted", objective_weights=(2.0, 1e-4),
                             regularise=1e-6), 2.0 * result.cot + 1e-4 * torque + regulariser)):
        shooting = MultipleShooting(pmap, spec)
        f = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))["f"]
        assert f == pytest.approx(expected, rel=1e-6)
        assert shooting.objective_value(result, gait.u) == pytest.approx(expected, rel=1e-9)
        shooting.feasibility_only = True                      # the feasibility stage: none
        assert shooting._evaluate(shooting.initial_guess(gait.x, gait.u))["f"] == 0.0


def test_the_torque_objective_fixes_the_unused_work_slacks():
    """Without the COT in the objective (or --max-cot) the work slacks have nothing to hold
    them from above: they are fixed at zero and their rows left out."""
    gait = load_gait(LEVEL)
    pmap = PoincareMap(gait.system)
    torque = MultipleShooting(pmap, GaitConstraints(speed=10.0, objective="torque"))
    z = torque.initial_guess(gait.x, gait.u)
    lb, ub = torque.bounds()
    assert np.all(z[torque.iw] == 0.0) and np.all(ub[torque.iw] == 0.0)
    assert not any("work slack" in label for label in torque.evaluate(z)["in_labels"])
    bounded = MultipleShooting(pmap, GaitConstraints(speed=10.0, objective="torque", max_cot=1.0))
    assert bounded.uses_work and np.all(bounded.bounds()[1][bounded.iw] == np.inf)


def test_stop_margin_holds_every_stop_from_the_start_and_branches_the_simulators():
    gait = load_gait(LEVEL)
    pmap = PoincareMap(gait.system)
    assert all(not held for held in MultipleShooting(
        pmap, GaitConstraints(speed=10.0)).held_stops.values())          # on demand only
    shooting = MultipleShooting(pmap, GaitConstraints(speed=10.0, stop_margin=0.05,
                                                      robust_perturb=0.01))
    for mode in shooting.cycle:
        assert shooting.held_stops[mode] == tuple(
            stop + (0.05,) for stop in gait.system.joint_stops_in(mode))
    labels = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))["in_labels"]
    assert "stance (phase 1 of the step): knee_1 0.05 inside its URDF upper limit 3.1416 at " \
           "50.0% of the phase (rad, m, or their rates)" in labels
    assert "start x* (1 +0.01), step 1: stance (phase 1 of the step): knee_1 0.001 inside its " \
           "URDF upper limit 3.1416 at 50.0% of the phase (rad, m, or their rates)" in labels
    assert not any("joint bound" in label for label in labels if label.startswith("start"))


def test_constraint_violations_report_a_broken_joint_bound_in_rad():
    """The default gait's stance knee reaches -1.456 rad: a bound at -1.4 is broken, named
    with its mode, joint, side and units, by about 0.056 rad."""
    gait = load_gait(LEVEL)
    found = constraint_violations(PoincareMap(gait.system), gait.x, gait.u, GaitConstraints(
        speed=10.0, joint_bounds=(("stance", "knee_1", -1.4, -0.05),)))
    assert found and all("knee_1 at least -1.4 (joint bound, lower)" in v.constraint
                         for v in found)
    assert found[0].constraint.startswith("stance (phase 1 of the step): ")
    assert found[0].constraint.endswith("(rad)") and 0.04 < found[0].amount < 0.06
    longer = constraint_violations(PoincareMap(gait.system), gait.x, gait.u, GaitConstraints(
        speed=10.0, min_step_length=2.3))
    assert [str(v) for v in longer] == [
        f"step length at least 2.3 (m): beyond by {2.3 - gait.data['metrics']['step_length']:.3g}"]


def test_a_short_solve_holds_a_joint_bound_and_a_step_length(tmp_path, capsys):
    """From the default gait (stance knee down to -1.456 rad, steps of 2.210 m): the stance
    knee held above -1.4 rad and the step at most 2.15 m; the options are recorded, re-read
    by from_record into the constraints the solve held, and the gait meets them."""
    out = tmp_path / "bounded.json"
    code = main(["gait", "solve", str(GRAPH), "--warm-start", str(LEVEL), "--joint-bound",
                 "stance:knee_1=-1.4,-0.05", "--max-step-length", "2.15", "--max-iter", "60",
                 "-o", str(out)])
    assert code == 0, capsys.readouterr()
    gait = load_gait(out)
    record = json.loads(out.read_text())["provenance"]["constraints"]
    assert record["joint_bounds"] == {"stance:knee_1": [-1.4, -0.05]}
    assert record["max_step_length"] == 2.15 and "objective" not in record
    spec = GaitConstraints.from_record(record)
    assert spec == GaitConstraints(speed=10.0, max_step_length=2.15,
                                   joint_bounds=(("stance", "knee_1", -1.4, -0.05),))
    assert spec.to_record() == record
    assert gait.data["metrics"]["step_length"] <= 2.15 + 1e-6
    assert constraint_violations(PoincareMap(gait.system), gait.x, gait.u, spec) == []
    stance = simulate_steps(gait.system, gait.x, [gait.u]).steps[0].segments[0]
    knee = stance.q[:, gait.system.robot.coordinate("knee_1")]
    assert knee.min() >= -1.4 - 1e-3                  # between the samples too, to a mrad
    assert json.loads(out.read_text())["provenance"]["objective"] == "cost of transport (eq. 15)"


def test_the_record_round_trips_every_setting():
    record = PROBLEM.to_record()
    assert record["joint_bounds"] == {"stance:knee_1": [-1.5, -0.7], "flight:hip_2": [0.1, 1.5]}
    assert record["objective"] == "weighted" and record["objective_weights"] == [1.0, 1e-5]
    assert record["stop_margin"] == 0.05 and record["regularise"] == 1e-6
    assert GaitConstraints.from_record(json.loads(json.dumps(record))) == PROBLEM
    plain = GaitConstraints(speed=10.0).to_record()       # existing files' records unchanged
    assert not set(plain) & {"joint_bounds", "stop_margin", "min_step_length", "max_step_length",
                             "min_step_duration", "max_step_duration", "objective",
                             "objective_weights", "regularise"}


@pytest.mark.parametrize("record, message", [
    ({"objective": "speed"}, "constraints.objective: expected one of cot, torque, weighted, "
                             "got 'speed'"),
    ({"objective": "weighted"}, "constraints.objective: 'weighted' needs its two weights"),
    ({"objective": "torque", "objective_weights": [1, 1]},
     "constraints.objective_weights: they weigh the 'weighted' objective"),
    ({"objective": "weighted", "objective_weights": [0, 0]},
     "constraints.objective_weights: expected two non-negative numbers"),
    ({"joint_bounds": {"stance": [-1, 0]}}, "constraints.joint_bounds: key 'stance': expected "
                                            "MODE:JOINT"),
    ({"joint_bounds": {"stance:knee_1": [0, -1]}}, "constraints.joint_bounds: stance:knee_1=0,-1: "
                                                   "expected LO < HI"),
    ({"joint_bounds": {"stance:knee_1": "low"}}, r"constraints.joint_bounds.stance:knee_1: "
                                                 r"expected \[LO, HI\]"),
    ({"stop_margin": -0.1}, "constraints.stop_margin: expected a positive number"),
    ({"min_step_length": 2.0, "max_step_length": 1.0},
     r"constraints.max_step_length: expected more than min_step_length \(2\), got 1"),
])
def test_a_hand_edited_problem_record_is_refused_by_its_key(record, message):
    with pytest.raises(ValueError, match=message):
        GaitConstraints.from_record({"speed": 10.0, **record})


def test_the_nlp_refuses_bounds_the_robot_cannot_take():
    pmap = PoincareMap(load_graph(GRAPH))
    for bound, message in ((("stance", "torso", -0.2, 0.2), "unknown joint 'torso'"),
                           (("walk", "knee_1", -1.0, 0.0), "unknown mode 'walk'"),
                           (("stance", "knee_1", -4.0, 0.0), "within the URDF stops of knee_1, "
                                                             "[-3.1416, 3.1416] rad")):
        with pytest.raises(ValueError,
                           match=rf"GaitConstraints.joint_bounds: .*{re.escape(message)}"):
            MultipleShooting(pmap, GaitConstraints(speed=10.0, joint_bounds=(bound,)))
    with pytest.raises(ValueError, match="GaitConstraints.stop_margin: 4 rad: expected less than "
                                         "half the distance between the URDF stops of hip_1"):
        MultipleShooting(pmap, GaitConstraints(speed=10.0, stop_margin=4.0))


GAIT_BLOCK = """  joint_bounds:
    stance: {knee_1: [-1.4, -0.05], hip_2: [-1.0, 1.0]}
    flight: {knee_2: [-1.5, -0.5]}
  stop_margin: 0.05
  min_step_length: 1.5
  max_step_length: 2.5
  min_step_duration: 0.15
  max_step_duration: 0.4
  objective: weighted
  objective_weights: [1.0, 1.0e-5]
  regularise: 1.0e-6
  friction: null"""


def test_a_graph_declares_the_problem(tmp_path):
    graph, _, _ = write_case(tmp_path, [("  friction: null", GAIT_BLOCK)])
    gait = load_graph(graph).gait
    assert gait.joint_bounds == (("stance", "knee_1", -1.4, -0.05), ("stance", "hip_2", -1.0, 1.0),
                                 ("flight", "knee_2", -1.5, -0.5))
    assert (gait.stop_margin, gait.min_step_length, gait.max_step_length) == (0.05, 1.5, 2.5)
    assert (gait.min_step_duration, gait.max_step_duration) == (0.15, 0.4)
    assert gait.objective == "weighted" and gait.objective_weights == (1.0, 1e-5)
    assert gait.regularise == 1e-6
    # gait solve's options in their place: a bound of the same mode and joint replaced
    problem = declared_problem(gait, joint_bounds=(("stance", "knee_1", -1.3, -0.1),),
                               objective="torque", max_step_length=3.0)
    assert problem["joint_bounds"] == (("stance", "hip_2", -1.0, 1.0),
                                       ("flight", "knee_2", -1.5, -0.5),
                                       ("stance", "knee_1", -1.3, -0.1))
    assert problem["objective"] == "torque" and problem["objective_weights"] is None
    assert problem["max_step_length"] == 3.0 and problem["stop_margin"] == 0.05
    assert GaitConstraints(speed=10.0, **problem).to_record()["objective"] == "torque"


@pytest.mark.parametrize("block, needle, key, expected", [
    ("  joint_bounds: {walk: {knee_1: [-1, 0]}}", "joint_bounds", "gait.joint_bounds.walk",
     ("unknown mode 'walk'; expected one of stance, flight",)),
    ("  joint_bounds: {stance: {torso: [-0.2, 0.2]}}", "joint_bounds",
     "gait.joint_bounds.stance.torso", ("unknown joint 'torso'",)),
    ("  joint_bounds: {stance: {knee_1: [0, -1]}}", "joint_bounds", "gait.joint_bounds",
     ("stance:knee_1=0,-1: expected LO < HI",)),
    ("  joint_bounds: {stance: {knee_1: [-4, 0]}}", "joint_bounds",
     "gait.joint_bounds.stance.knee_1",
     ("within the URDF stops of knee_1, [-3.1416, 3.1416] rad",)),
    ("  joint_bounds: {stance: {knee_1: [-1]}}", "joint_bounds",
     "gait.joint_bounds.stance.knee_1", ("expected [LO, HI], two numbers, got 1",)),
    ("  stop_margin: 4", "stop_margin", "gait.stop_margin",
     ("expected less than half the distance between the URDF stops of hip_1",)),
    ("  stop_margin: -0.1", "stop_margin", "gait.stop_margin", ("expected a positive number",)),
    ("  objective: speed", "objective", "gait.objective",
     ("expected one of cot, torque, weighted, got 'speed'",)),
    ("  objective: weighted", "objective", "gait.objective", ("needs its two weights",)),
    ("  objective_weights: [1, 2]", "objective_weights", "gait.objective_weights",
     ("expected the objective weighted with them, got 'cot'",)),
    ("  min_step_duration: 0.3\n  max_step_duration: 0.2", "max_step_duration",
     "gait.max_step_duration", ("expected more than min_step_duration (0.3), got 0.2",)),
])
def test_a_bad_problem_in_the_graph_names_its_key(tmp_path, block, needle, key, expected):
    graph, _, text = write_case(tmp_path, [("  friction: null", block + "\n  friction: null")])
    with pytest.raises(SpecError) as info:
        load_graph(graph)
    assert info.value.line == line_of(text, needle)
    check_message(info.value, graph, key, expected)


@pytest.mark.parametrize("argv, option, message", [
    (["--joint-bound", "stance:torso=-0.2,0.2"], "--joint-bound", "unknown joint 'torso'"),
    (["--joint-bound", "stance:knee_1=-4,0"], "--joint-bound", "within the URDF stops"),
    (["--objective", "weighted"], "--objective", "needs its two weights"),
    (["--objective-weights", "1,2"], "--objective-weights", "weighted with them"),
    (["--min-step-length", "3", "--max-step-length", "2"], "--max-step-length",
     "expected more than min_step_length (3), got 2"),
    (["--stop-margin", "4"], "--stop-margin", "URDF stops of hip_1"),
    (["--period", "2", "--max-step-duration", "0.3"], "--max-step-duration",
     "--period 2: the gait is solved by Newton's method on the map, which holds the "
     "periodicity and the speed only; expected no --max-step-duration"),
])
def test_gait_solve_refuses_a_bad_problem_before_any_work(capsys, argv, option, message):
    assert main(["gait", "solve", str(GRAPH), *argv]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"{GRAPH}: {option}: ") and message in line, line


def test_period_two_refuses_a_declared_problem(tmp_path, capsys):
    graph, _, _ = write_case(tmp_path, [("  friction: null", "  stop_margin: 0.05\n"
                                                             "  friction: null")])
    assert main(["gait", "solve", str(graph), "--period", "2"]) == 2
    line = capsys.readouterr().err
    assert ("gait.stop_margin: --period 2: the gait is solved by Newton's method on the map, "
            "which holds the periodicity and the speed only, not the gait problem") in line


def test_the_walker_example_of_the_docs_loads_on_the_five_link_walker(tmp_path):
    """docs/gaits.md's walker block (torso within +-0.2 rad, stance knee in [-1.2, -0.05],
    a 0.05 rad margin from the stops, steps of at least 0.3 m) is a valid gait: block of
    gaits/five_link_walker.yaml, and its NLP holds every stop from the start."""
    import shutil

    import yaml

    (tmp_path / "gaits").mkdir()
    shutil.copytree(ROOT / "urdf", tmp_path / "urdf")
    doc = yaml.safe_load((ROOT / "gaits" / "five_link_walker.yaml").read_text())
    doc.setdefault("gait", {}).update(yaml.safe_load(
        "joint_bounds: {stance: {torso: [-0.2, 0.2], knee_1: [-1.2, -0.05]}}\n"
        "stop_margin: 0.05\nmin_step_length: 0.3\n"))
    (tmp_path / "gaits" / "walker.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    walker = load_graph(tmp_path / "gaits" / "walker.yaml")
    assert walker.gait.joint_bounds == (("stance", "torso", -0.2, 0.2),
                                        ("stance", "knee_1", -1.2, -0.05))
    spec = GaitConstraints(speed=walker.gait.speed, **declared_problem(walker.gait))
    shooting = MultipleShooting(PoincareMap(walker), spec)
    assert len(shooting.held_stops["stance"]) == len(walker.joint_stops_in("stance")) == 10
    assert spec.to_record()["min_step_length"] == 0.3
