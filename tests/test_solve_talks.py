"""gait solve says what it does and why it failed (issue 16 item 2)."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from hybridkit import GaitConstraints, PoincareMap, load_gait, solve_gait
from hybridkit.cli import main
from hybridkit.gait.shooting import MultipleShooting
from hybridkit.gait.solve import worst_constraint

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_basin10.json"


def test_every_nlp_row_is_labelled_with_its_mode_and_units():
    gait = load_gait(GAIT)
    shooting = MultipleShooting(PoincareMap(gait.system),
                                GaitConstraints(speed=10.0, lift_acceleration=20.0,
                                                robust_perturb=0.05),
                                [np.zeros((6, 8))])
    e = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))
    assert len(e["eq_labels"]) == len(e["g_eq"]) and len(e["in_labels"]) == len(e["g_in"])
    labels = set(e["eq_labels"]) | set(e["in_labels"])
    assert "" not in labels
    assert "flight (phase 2 of the step): lift-off acceleration of foot_1 at its start " \
           "(m/s^2 minus 20, in g)" in labels
    assert "start x* (1 -0.05), step 1: flight (phase 2 of the step) -> stance: height of " \
           "foot_2 at touchdown (m, = 0)" in labels
    assert {"periodicity of hip_1, x(1) - x(0) (rad)",
            "periodicity of dknee_2, x(1) - x(0) (10 rad/s)",
            "stance (phase 1 of the step): continuity of dhip_z into flight (10 m/s)",
            "stance (phase 1 of the step): continuity of hip_x into flight (m)",
            "speed at the section (m/s minus 10)"} <= labels


def test_worst_constraint_names_the_most_violated_row():
    e = {"g_eq": np.array([1e-3, -0.5]), "eq_labels": ["a (m)", "b (m)"],
         "g_in": np.array([0.2, -0.7]), "in_labels": ["c (N)", "d (N)"]}
    assert worst_constraint(e) == "d (N): -0.7"
    e["g_in"] = np.array([0.2, np.nan])
    assert worst_constraint(e) == "d (N) is not finite"
    e["g_eq"] = np.array([np.nan, np.nan])            # no finite row at all
    assert worst_constraint(e) == "a (m) is not finite"


def test_a_failed_solve_names_its_worst_constraint_and_reports_each_stage():
    gait = load_gait(GAIT)
    lines = []
    fp = solve_gait(gait.system, GaitConstraints(speed=10.0, max_torque=300.0),
                    initial=(gait.x, gait.u), max_iter=3, progress=lines.append)
    assert not fp.success
    worst = fp.message.split("worst: ")[1]
    assert worst.split(": ")[0].endswith(")")      # a row's label, with its units
    assert lines[0] == "start 1/1: warm start"
    assert any(line.startswith("  feasibility stage: Maximum_Iterations_Exceeded after 3 "
                               "iterations, constraint violation") for line in lines)


def test_time_limit_stops_a_start():
    gait = load_gait(GAIT)
    # from 3 % off the gait (the gait itself is already a solution, confirmed without IPOPT)
    fp = solve_gait(gait.system, GaitConstraints(speed=10.0, max_torque=300.0),
                    initial=(gait.x * 1.03, gait.u), time_limit=0.3, progress=lambda m: None)
    assert not fp.success and fp.seconds < 10.0       # unlimited it runs 400 iterations, ~40 s
    # said where it was reached: no refined re-run with no time left ("... before the stage")
    assert "time limit of 0.3 s reached in the feasibility stage" in fp.message


def test_verbose_and_json_exclude_each_other(capsys):
    assert main(["gait", "solve", str(ROOT / "gaits" / "running.yaml"), "--verbose",
                 "--json"]) == 2
    err = capsys.readouterr().err
    assert "--verbose" in err and len(err.strip().splitlines()) == 1


def test_robust_from_start_keeps_a_warm_start_that_is_a_gait():
    """robust_from_start: a warm start that is a confirmed gait goes to the robust round as it
    is (no nominal COT stage before it); one outside the constraints is solved first."""
    gait = load_gait(GAIT)
    constraints = GaitConstraints(speed=10.0, robust_perturb=0.01)
    lines = []
    solve_gait(gait.system, constraints, initial=(gait.x, gait.u), max_iter=3,
               robust_rounds=1, progress=lines.append, robust_from_start=True)
    assert lines[1].startswith("  warm start kept: a gait within the constraints (residual")
    assert lines[2].startswith("  robust round 1: 2 closed-loop branches")
    assert not any("COT stage" in line for line in lines[:2])
    lines.clear()
    solve_gait(gait.system, GaitConstraints(speed=10.0, robust_perturb=0.01, max_torque=300.0),
               initial=(gait.x, gait.u), max_iter=3, robust_rounds=1, progress=lines.append,
               robust_from_start=True)
    assert lines[1].startswith("  warm start not kept (constraint violation")
    assert lines[2].startswith("  feasibility stage")


def test_robust_continuation_in_cot_bounds_the_robust_solve_only():
    """max_cot with robust rounds: the warm start, a gait above the bound, is kept as it is
    (the nominal stage does not hold the bound, which would walk it back to the nominal COT
    minimum), and the robust round starts from it with the bound broken: its feasibility
    stage runs. Without --robust the bound is the nominal solve's own."""
    gait = load_gait(GAIT)
    cot = PoincareMap(gait.system)(gait.x, gait.u).cot
    constraints = GaitConstraints(speed=10.0, robust_perturb=0.01, max_cot=0.9 * cot)
    lines = []
    solve_gait(gait.system, constraints, initial=(gait.x, gait.u), max_iter=3,
               robust_rounds=1, progress=lines.append, robust_from_start=True)
    assert lines[1].startswith("  warm start kept: a gait within the constraints (residual")
    assert lines[2].startswith("  robust round 1: 2 closed-loop branches")
    assert lines[3].startswith("  feasibility stage")
    lines.clear()
    solve_gait(gait.system, replace(constraints, robust_perturb=0.0), initial=(gait.x, gait.u),
               max_iter=3, progress=lines.append)
    assert lines[1].startswith("  feasibility stage")
