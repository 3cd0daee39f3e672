"""The multiple-shooting NLP of gait optimisation: exact Jacobians against central differences."""

import json
from pathlib import Path

import numpy as np
import pytest

from hybridkit import load_gait
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting
from hybridkit.map.poincare import PoincareMap

from .differences import central_columns
from .test_physics import U_STEP, X_STEP

ROOT = Path(__file__).resolve().parent.parent


def _central_differences(shooting, z, columns):
    """Central differences of the constraints [g_eq; g_in] in the columns of z (step 1e-6
    relative), a column per entry of ``columns``."""
    def values(zz):
        out = shooting._evaluate(zz)
        return np.concatenate((out["g_eq"], out["g_in"]))
    return central_columns(values, z, columns)


def test_nlp_jacobians_match_finite_differences(running):
    shooting = MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0, friction=1.0,
                                                                      lift_acceleration=5.0,
                                                                      impulse_friction=0.5))
    z = shooting.initial_guess(X_STEP, U_STEP)
    e = shooting.evaluate(z)
    # the initial guess comes from a simulated step: the take-off guard, the junction of the
    # phases (12) and the touchdown guard hold already; periodicity and speed do not
    assert np.abs(e["g_eq"][:14]).max() <= 1e-8
    exact = np.vstack((e["df"], e["dg_eq"], e["dg_in"]))

    def values(zz):
        out = shooting._evaluate(zz)
        return np.concatenate(([out["f"]], out["g_eq"], out["g_in"]))
    fd = central_columns(values, z, range(shooting.nz))
    assert np.linalg.norm(exact - fd) <= 1e-6 * np.linalg.norm(fd)
    rows = np.linalg.norm(exact - fd, axis=1) / (np.linalg.norm(fd, axis=1) + 1e-12)
    assert rows.max() <= 1e-6


def test_touchdown_impulse_row_is_the_normal_impulse_above_its_bound(running):
    """--touchdown-impulse J: exactly one inequality row, the landing foot's normal impulse
    over the body mass, moves, by -(J - 1) / m (the default bound is 1 N s)."""
    low = MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0))
    high = MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0, min_impulse=50.0))
    z = low.initial_guess(X_STEP, U_STEP)
    diff = high.evaluate(z)["g_in"] - low.evaluate(z)["g_in"]
    moved = np.flatnonzero(np.abs(diff) > 1e-12)
    mass = running.robot.total_mass
    assert len(moved) == 1 and diff[moved[0]] == pytest.approx(-49.0 / mass, rel=1e-12)


def test_max_cot_row_is_the_bound_minus_the_objective(running):
    """--max-cot C adds one inequality row, C - f, whose gradient is -df (f the COT of eq. 15
    on the work slacks), in the feasibility stage too (where f itself is zero)."""
    free = MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0))
    bounded = MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0, max_cot=2.5))
    z = free.initial_guess(X_STEP, U_STEP)
    e, b = free.evaluate(z), bounded.evaluate(z)
    assert np.array_equal(b["g_in"][:-1], e["g_in"]) and b["in_labels"][-1].startswith(
        "cost of transport (at most 2.5)")
    assert b["g_in"][-1] == pytest.approx(2.5 - e["f"], rel=1e-14)
    assert np.array_equal(b["dg_in"][-1], -e["df"])
    bounded.feasibility_only = True
    feasibility = bounded._evaluate(z)
    assert feasibility["f"] == 0.0 and feasibility["g_in"][-1] == b["g_in"][-1]


def test_solver_keeps_its_best_feasible_iterate():
    """An IPOPT run that stops on its iteration limit still returns the best gait it passed:
    the CasADi adapter records the feasible evaluation with the least COT."""
    from pathlib import Path

    from hybridkit.gait.file import load_gait
    from hybridkit.gait.solve import FEASIBLE_VIOLATION, _CasadiProblem, _violation_of

    gait = load_gait(Path(__file__).resolve().parent.parent / "gaits" / "running_level.json")
    shooting = MultipleShooting(PoincareMap(gait.system), GaitConstraints(speed=10.0))
    problem = _CasadiProblem(shooting)
    z = shooting.initial_guess(gait.x, gait.u)
    assert _violation_of(shooting.evaluate(z)) <= FEASIBLE_VIOLATION
    problem.value("f", z / problem.scale)
    assert abs(problem.best_feasible[0] - shooting.evaluate(z)["f"]) <= 1e-12
    worse = z.copy()
    worse[shooting.ix[4]] *= 1.01                      # no longer periodic: not a candidate
    problem.value("g", worse / problem.scale)
    assert np.allclose(problem.best_feasible[1], z, rtol=1e-14, atol=0.0)


@pytest.mark.slow          # 57 s; the redesigned-gain branches' check below covers the rows fast
def test_robust_branches_jacobians_match_finite_differences():
    """The closed-loop branches from x* (1 +- p) under u* - K (x - x*), two steps each: exact Jacobians of
    their rows (guards, junctions, heights, forces, lift-off) against central differences."""
    from pathlib import Path

    from hybridkit.gait.file import load_gait

    gait = load_gait(Path(__file__).resolve().parent.parent / "gaits" / "running_level.json")
    gain = np.random.default_rng(3).normal(scale=20.0, size=(gait.u.size, gait.x.size))
    shooting = MultipleShooting(PoincareMap(gait.system),
                                GaitConstraints(speed=10.0, robust_perturb=0.01,
                                                robust_contraction=1.0, lift_acceleration=5.0,
                                                robust_steps=2, robust_within_effort=True),
                                [gain])
    z = shooting.initial_guess(gait.x, gait.u)
    e = shooting.evaluate(z)
    assert "start x* (1 -0.01), step 2: feedback torque of knee_2_motor (flight interval 1) " \
           "within its effort (fraction of 500 N m)" in e["in_labels"]
    # the columns the branches depend on: x and u (through x0 and the feedback), their own
    branch_cols = np.concatenate([np.concatenate([it, *iy]) for b in shooting.branches
                                  for it, iy in b[2]])
    columns = np.concatenate((shooting.ix, shooting.iu, branch_cols))
    exact = np.vstack((e["dg_eq"], e["dg_in"]))[:, columns]
    fd = _central_differences(shooting, z, columns)
    assert np.linalg.norm(fd[:, -len(branch_cols):]) > 0.0
    assert np.linalg.norm(exact - fd) <= 1e-6 * np.linalg.norm(fd)


def test_phase_end_stays_inside_its_torque_interval(running):
    """With piecewise-constant torques a take-off at a switch makes P non-smooth: such a gait
    is detected, and its re-solve keeps the stance duration inside its interval,
    switch_margin from the switches."""
    from hybridkit.model.graph import ControlPhase

    system = running.with_phases((ControlPhase("stance", 4, 0.02), ControlPhase("flight", 1, None)))
    shooting = MultipleShooting(PoincareMap(system), GaitConstraints(speed=10.0))
    z0 = np.zeros(shooting.nz)
    z0[shooting.it] = (0.0425, 0.18)
    assert not shooting.near_switch(z0)
    lb, ub = shooting.bounds(z0)
    assert (lb[shooting.it[0]], ub[shooting.it[0]]) == pytest.approx((0.041, 0.059))
    assert ub[shooting.it[1]] == system.modes["flight"].max_duration   # constant torque: free
    z0[shooting.it[0]] = 0.0603
    assert shooting.near_switch(z0)                  # 0.3 ms after the switch at 0.06 s
    lb, ub = shooting.bounds(z0)                     # the last interval holds beyond 0.08 s
    assert (lb[shooting.it[0]], ub[shooting.it[0]]) == pytest.approx(
        (0.061, system.modes["stance"].max_duration))
    assert shooting.bounds(None)[0][shooting.it[0]] == GaitConstraints().min_duration
    # --max-duration stance=0.0605, a stance just past the switch at 0.06 s: the phase ends in
    # the interval below the bound, off its switches; --min-duration stays what it was
    capped = MultipleShooting(PoincareMap(system), GaitConstraints(
        speed=10.0, mode_min_durations=(("stance", 0.03),), mode_max_durations=(("stance", 0.0605),)))
    lb, ub = capped.bounds(z0)
    assert (lb[capped.it[0]], ub[capped.it[0]]) == pytest.approx((0.041, 0.059))
    z0[capped.it[0]] = 0.035                         # inside [0.02, 0.04]: the floor holds
    lb, ub = capped.bounds(z0)
    assert (lb[capped.it[0]], ub[capped.it[0]]) == pytest.approx((0.03, 0.039))


def test_mode_min_duration_bounds_that_phase_only(running):
    """--min-duration stance=S raises the gait's stance-duration bound to S; the flight
    keeps the global min_duration. A library caller's unknown mode, repeated mode or S
    out of range is a ValueError naming the field, as the CLI's is an error naming the
    option."""
    spec = GaitConstraints(speed=10.0, mode_min_durations=(("stance", 0.052),))
    shooting = MultipleShooting(PoincareMap(running), spec)
    lb, _ = shooting.bounds()
    assert lb[shooting.it[0]] == 0.052
    assert lb[shooting.it[1]] == GaitConstraints().min_duration
    for pairs, message in [((("flying", 0.05),), "unknown mode 'flying'"),
                           ((("stance", 0.05), ("stance", 0.06)), "stance given twice"),
                           ((("stance", 0.7),), "stance=0.7 s: expected more than")]:
        with pytest.raises(ValueError, match=f"GaitConstraints.mode_min_durations: {message}"):
            MultipleShooting(PoincareMap(running), GaitConstraints(speed=10.0,
                                                                   mode_min_durations=pairs))


def test_mode_max_duration_bounds_that_phase_only(running):
    """--max-duration flight=S lowers the gait's flight-duration bound to S; the stance keeps
    its mode's max_duration, and the closed-loop branches are not bounded. Recorded as
    max_durations, read back; a library caller's bound below the same mode's least duration
    is a ValueError naming the field."""
    spec = GaitConstraints(speed=10.0, mode_max_durations=(("flight", 0.104),))
    shooting = MultipleShooting(PoincareMap(running), spec)
    _, ub = shooting.bounds()
    assert ub[shooting.it[1]] == 0.104
    assert ub[shooting.it[0]] == running.modes["stance"].max_duration
    record = json.loads(json.dumps(spec.to_record()))
    assert record["max_durations"] == {"flight": 0.104}
    assert GaitConstraints.from_record(record) == spec
    assert "max_durations" not in GaitConstraints(speed=10.0).to_record()
    with pytest.raises(ValueError, match="GaitConstraints.mode_max_durations: flight=0.1 s: "
                                         r"expected more than its least duration \(0.12 s\)"):
        MultipleShooting(PoincareMap(running), GaitConstraints(
            speed=10.0, mode_min_durations=(("flight", 0.12),),
            mode_max_durations=(("flight", 0.1),)))


def test_constraints_from_a_gait_files_record():
    """GaitConstraints.from_record reads provenance.constraints as gait solve writes it: the
    command-line names map to their fields (re-solving running_level_pp keeps its 0.052 s
    stance), unknown keys are left out."""
    import json
    from pathlib import Path

    record = {"speed": 10.0, "clearance": 0.1, "impact_speed": 0.05, "touchdown_impulse": 1.0,
              "min_durations": {"stance": 0.052}, "lift_acceleration": 150.0, "later": 1}
    spec = GaitConstraints.from_record(record)
    assert spec.mode_min_durations == (("stance", 0.052),) and spec.min_impulse == 1.0
    assert spec.clearance == 0.1 and spec.lift_acceleration == 150.0
    shipped = json.loads((Path(__file__).resolve().parent.parent / "gaits" /
                          "running_level_pp.json").read_text())
    spec = GaitConstraints.from_record(shipped["provenance"]["constraints"])
    assert spec.mode_min_durations == (("stance", 0.052),) and spec.robust_perturb == 0.02
    assert spec.to_record() == shipped["provenance"]["constraints"]   # what gait solve wrote
    bounded = GaitConstraints(speed=10.0, max_cot=2.6)               # recorded when given
    assert bounded.to_record()["max_cot"] == 2.6 and "max_cot" not in spec.to_record()
    assert GaitConstraints.from_record(bounded.to_record()) == bounded


@pytest.mark.parametrize("block, key, message", [
    ("max_torques", "flighthip_motor", "expected PHASE:MOTOR"),
    ("max_torques", ":hip_motor", "expected PHASE:MOTOR"),
    ("clearances", "stance:", "expected MODE:FRAME"),
    ("clearances", "stance:foot_2", "expected a number, got 'high'"),
    ("max_durations", "flight", "expected a number, got 'high'"),
    ("min_durations", "stance", "expected a number, got 'high'"),
])
def test_a_hand_edited_constraint_block_is_refused_by_its_key(block, key, message):
    """A recorded MODE:NAME (or MODE) block with a key not of that form, or a value that is not
    a number, is refused naming the block and the key (not an unpacking or a type error)."""
    value = "high" if "number" in message else 0.05
    with pytest.raises(ValueError) as info:
        GaitConstraints.from_record({"speed": 10.0, block: {key: value}})
    assert f"constraints.{block}" in str(info.value) and message in str(info.value)
    assert key in str(info.value)


@pytest.mark.parametrize("record, message", [
    ({"speed": 10.0, "clearances": ["stance:foot_2"]},
     "constraints.clearances: expected a mapping of MODE:FRAME: number, got list"),
    ({"speed": 10.0, "max_durations": [["flight", 0.1]]},
     "constraints.max_durations: expected a mapping of MODE: number, got list"),
    ({"speed": "fast"}, "constraints.speed: expected a number, got 'fast'"),
    ({"speed": 10.0, "touchdown_impulse": True}, "constraints.touchdown_impulse: expected a number"),
    (["speed"], "constraints: expected a mapping, got list"),
    ({"speed": 10.0, "urdf_velocity": "yes"}, "constraints.urdf_velocity: expected true or false"),
])
def test_a_hand_edited_constraint_record_is_refused_by_its_key(record, message):
    """A recorded block that is not a mapping, or a setting that is not a number, is refused
    naming it (a list block used to be dropped without a word, a string speed reached the
    NLP)."""
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        GaitConstraints.from_record(record)


def test_robust_selection_screens_starts_without_branches():
    """--robust-rounds 0: a confirmed gait is kept only if the robustness check accepts it,
    and no closed-loop branch is solved (the gait comes back unchanged from its warm start)."""
    from pathlib import Path

    from hybridkit.gait.file import load_gait
    from hybridkit.gait.solve import solve_gait

    gait = load_gait(Path(__file__).resolve().parent.parent / "gaits" / "running_level_basin10.json")
    constraints = GaitConstraints(speed=10.0, robust_perturb=0.05)
    seen = []

    def accept(fp):
        seen.append(fp.x)
        return len(seen) > 1, "verdict"
    rejected = solve_gait(gait.system, constraints, initial=(gait.x, gait.u), accept=accept,
                          robust_rounds=0, progress=lambda m: None)
    assert not rejected.success and "rejected: verdict" in rejected.message
    kept = solve_gait(gait.system, constraints, initial=(gait.x, gait.u), accept=accept,
                      robust_rounds=0, progress=lambda m: None)
    assert kept.success and len(seen) == 2
    assert np.linalg.norm(kept.x - gait.x) <= 1e-6 * np.linalg.norm(gait.x)


def test_warm_start_outside_the_bounds_is_not_returned_as_feasible():
    """A warm start above --max-torque is not a feasible start of the bounded solve: the
    widest-basin gait (torques of 500 N m) under a 490 N m bound used to come back unchanged,
    reported as a solved gait, because its bounded COT optimum costs more than it does."""
    from pathlib import Path

    from hybridkit.gait.file import load_gait
    from hybridkit.gait.solve import solve_gait

    gait = load_gait(Path(__file__).resolve().parent.parent / "gaits" / "running_level_basin10.json")
    assert np.max(np.abs(gait.u)) == pytest.approx(500.0)
    fp = solve_gait(gait.system, GaitConstraints(speed=10.0, max_torque=490.0),
                    initial=(gait.x, gait.u), progress=lambda m: None)
    assert fp.success and fp.residual < 1e-9
    assert np.max(np.abs(fp.u)) <= 490.0 * (1 + 1e-6)
    assert fp.cot > 2.624                            # the bound costs energy


def test_friction_bound_holds_between_samples():
    """--friction MU on the widest-basin gait (ratio 1.20): the solve samples the cone where N
    falls through the 5 % floor too, so the confirmed gait's ratio (measured by
    hybridkit.gait.metrics on the re-simulated stance, not at the NLP's samples) is within the
    bound; the same gait under the old, sampled-only cone read 1.20 against a bound of 1.15."""
    from pathlib import Path

    from hybridkit.gait.file import load_gait
    from hybridkit.gait.metrics import friction_ratios
    from hybridkit.gait.solve import solve_gait
    from hybridkit.gait.verify import FRICTION_TOLERANCE

    gait = load_gait(Path(__file__).resolve().parent.parent / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    assert friction_ratios(pmap, gait.x, gait.u)[0] > 1.2
    fp = solve_gait(gait.system, GaitConstraints(speed=10.0, friction=1.15),
                    initial=(gait.x, gait.u), progress=lambda m: None)
    assert fp.success and fp.residual <= 1e-8
    assert friction_ratios(pmap, fp.x, fp.u)[0] <= 1.15 + FRICTION_TOLERANCE


def test_a_frame_clearance_of_one_mode_moves_only_its_rows():
    """--clearance-of stance:foot_2=0.2: the swing foot's height rows in stance ask for 0.2 m
    (ramped only where the foot lifts or lands), every other row keeps the clearance; a
    clearance for a frame the mode does not hold (knee_1 in flight) adds its height rows."""
    from hybridkit.gait.shooting import check_frame_clearances

    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    labels = {}
    for spec in (GaitConstraints(speed=10.0),
                 GaitConstraints(speed=10.0, frame_clearances=(("stance", "foot_2", 0.2),))):
        shooting = MultipleShooting(pmap, spec)
        e = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))
        labels[spec.frame_clearances] = e
    plain, moved = labels[()], labels[(("stance", "foot_2", 0.2),)]
    changed = {lab for lab, a, b in zip(plain["in_labels"], plain["g_in"], moved["g_in"]) if a != b}
    assert changed and all(lab.startswith("stance") and "height of foot_2" in lab for lab in changed)
    assert any(lab.endswith("(m above 0.2)") for lab in moved["in_labels"])
    record = GaitConstraints(frame_clearances=(("stance", "foot_2", 0.2),)).to_record()
    assert record["clearances"] == {"stance:foot_2": 0.2}
    assert GaitConstraints.from_record(record).frame_clearances == (("stance", "foot_2", 0.2),)
    with pytest.raises(ValueError, match="flight:toe: unknown frame 'toe'"):
        check_frame_clearances(gait.system, [("flight", "toe", 0.1)])
    knee = GaitConstraints(speed=10.0, frame_clearances=(("flight", "knee_1", 0.1),))
    check_frame_clearances(gait.system, knee.frame_clearances)
    e = MultipleShooting(pmap, knee).evaluate(shooting.initial_guess(gait.x, gait.u))
    assert any(lab.startswith("flight") and "height of knee_1" in lab and lab.endswith(
        "(m above 0.1)") for lab in e["in_labels"])           # a frame flight did not hold
    with pytest.raises(ValueError, match="given twice"):
        check_frame_clearances(gait.system, [("stance", "foot_2", 0.1), ("stance", "foot_2", 0.2)])


def test_robust_within_effort_rows_are_the_runs_first_controls():
    """--robust-within-effort: the rows of the +5 % branch's first step are 1 - |u_i| / effort_i
    for the controls u = u* - K (0.05 x*) that a closed-loop run from x* (1.05) applies first
    (on the basin10 gait under `place`, beyond the 500 N m motors, so the row is negative)."""
    from pathlib import Path

    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.controllers import load_controller
    from hybridkit.gait.file import load_gait

    root = Path(__file__).resolve().parent.parent
    gait = load_gait(root / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    place, _ = load_controller(root / "controllers" / "pole_placement_robust.yaml")
    design_controller(place, gait, pmap)
    first = np.asarray(run_closed_loop(gait, place, 0.05, 1, pmap=pmap).steps[0]["u"])
    shooting = MultipleShooting(pmap, GaitConstraints(speed=10.0, robust_perturb=0.05,
                                                      robust_within_effort=True), [place.K])
    e = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))
    rows = [g for g, label in zip(e["g_in"], e["in_labels"])
            if label.startswith("start x* (1 +0.05), step 1: feedback torque")]
    ratio = np.abs(first) / gait.system.control_efforts()
    assert len(rows) == 2 * first.size
    assert min(rows) == pytest.approx(1.0 - ratio.max(), abs=1e-9) and min(rows) < 0.0
    assert GaitConstraints.from_record(shooting.spec.to_record()).robust_within_effort


def test_redesigned_gain_branches_jacobians_match_finite_differences():
    """--robust-redesign: the branches' K is a function of the iterate (x, u), so their rows
    depend on x and u through K as well; with a smooth gain K(x, u) (a fixed gain scaled by
    1 + 0.3 sin(a.x + b.u)), the exact Jacobians (dK by forward differences) against central
    differences of the rows, K redesigned at each shifted iterate."""
    gait = load_gait(ROOT / "gaits" / "running_level.json")
    rng = np.random.default_rng(5)
    base = rng.normal(scale=20.0, size=(gait.u.size, gait.x.size))
    a, b = rng.normal(size=gait.x.size), rng.normal(scale=0.01, size=gait.u.size)

    def gain(x, u):
        return base * (1.0 + 0.3 * np.sin(a @ x + b @ u))

    shooting = MultipleShooting(PoincareMap(gait.system),
                                GaitConstraints(speed=10.0, robust_perturb=0.01,
                                                robust_redesign=True), redesigned_gain=gain)
    assert [branch[1] for branch in shooting.branches] == [None, None]
    z = shooting.initial_guess(gait.x, gait.u)
    e = shooting.evaluate(z)
    branch_rows = [i for i, label in enumerate(e["eq_labels"] + e["in_labels"])
                   if label.startswith("start x* (1 ")]
    columns = np.concatenate((shooting.ix, shooting.iu))
    exact = np.vstack((e["dg_eq"], e["dg_in"]))[branch_rows][:, columns]
    fd = _central_differences(shooting, z, columns)[branch_rows]
    frozen = MultipleShooting(PoincareMap(gait.system),
                              GaitConstraints(speed=10.0, robust_perturb=0.01),
                              [gain(gait.x, gait.u)])
    e_frozen = frozen.evaluate(z)
    frozen_jac = np.vstack((e_frozen["dg_eq"], e_frozen["dg_in"]))[branch_rows][:, columns]
    error = np.linalg.norm(exact - fd)
    print(f"K's part {np.linalg.norm(exact - frozen_jac):.3g}, error {error:.3g}, "
          f"|fd| {np.linalg.norm(fd):.3g}")
    assert np.linalg.norm(exact - frozen_jac) > 1e3 * error          # K's part is seen
    assert error <= 1e-6 * np.linalg.norm(fd)


def test_redesigned_gain_rows_are_the_runs_first_controls():
    """The gain redesigned at the iterate is the one a run at that gait uses: at the basin10
    gait, `place` designed by the NLP's own redesign gives the +5 % branch's effort rows
    1 - |u_i| / effort_i of the run's first controls; a frozen-gain NLP is refused the flag."""
    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.controllers import load_controller
    from hybridkit.map.linearize import linearize

    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    spec = ROOT / "controllers" / "pole_placement_robust.yaml"
    place, _ = load_controller(spec)
    design_controller(place, gait, pmap)
    first = np.asarray(run_closed_loop(gait, place, 0.05, 1, pmap=pmap).steps[0]["u"])

    def redesigned(x, u):
        controller, _ = load_controller(spec)
        lin = linearize(pmap, x, u)
        controller.attach(x, u, lin.A, lin.B)
        return controller.K

    constraints = GaitConstraints(speed=10.0, robust_perturb=0.05, robust_within_effort=True,
                                  robust_redesign=True)
    shooting = MultipleShooting(pmap, constraints, redesigned_gain=redesigned)
    e = shooting.evaluate(shooting.initial_guess(gait.x, gait.u))
    rows = [g for g, label in zip(e["g_in"], e["in_labels"])
            if label.startswith("start x* (1 +0.05), step 1: feedback torque")]
    ratio = np.abs(first) / gait.system.control_efforts()
    assert len(rows) == 2 * first.size
    assert min(rows) == pytest.approx(1.0 - ratio.max(), abs=1e-9)
    assert GaitConstraints.from_record(constraints.to_record()).robust_redesign
    with pytest.raises(ValueError, match="robust_redesign: expected a redesigned_gain"):
        MultipleShooting(pmap, constraints, [place.K])


def test_one_motor_bound_apart_holds_in_the_solved_gait():
    """--max-torque-of flight:knee_2_motor=180 with --max-torque 200: the Table 3 gait (both
    flight knees on -200 N m) re-solved under the tighter bound keeps that knee's flight torque
    within 180 N m and every other control within 200 N m, and is a fixed point; the bound is
    recorded and read back."""
    from hybridkit.gait.solve import solve_gait

    gait = load_gait(ROOT / "gaits" / "running_level_table3.json")
    bound = (("flight", "knee_2_motor", 180.0),)
    efforts = gait.system.control_efforts(200.0, motor_max_torques=bound)
    assert efforts.tolist() == [200.0, 200.0, 200.0, 200.0, 200.0, 180.0]
    assert np.abs(gait.u[5]) > 180.0
    spec = GaitConstraints(speed=10.0, max_torque=200.0, motor_max_torques=bound)
    fp = solve_gait(gait.system, spec, initial=(gait.x, gait.u), progress=lambda m: None)
    assert fp.success and fp.residual < 1e-9
    assert np.all(np.abs(fp.u) <= efforts * (1 + 1e-6))
    assert np.abs(fp.u[5]) > 179.0                     # the tighter bound is what holds it
    assert np.max(np.abs(PoincareMap(gait.system)(fp.x, fp.u).x_next - fp.x)) < 1e-8
    record = json.loads(json.dumps(spec.to_record()))   # as a gait file stores it
    assert record["max_torques"] == {"flight:knee_2_motor": 180.0}
    assert GaitConstraints.from_record(record) == spec


def test_the_feasibility_stage_objective_is_not_cached_into_the_cot_stage():
    """The COT stage starts where the feasibility stage ended: its first evaluation at that
    same z is the COT, not the feasibility stage's cached 0 (which made a run that stopped at
    an acceptable level return its start as the 'best feasible iterate')."""
    gait = load_gait(ROOT / "gaits" / "running_level.json")
    speed = gait.data["provenance"]["constraints"]["speed"]
    shooting = MultipleShooting(PoincareMap(gait.system), GaitConstraints(speed=speed))
    z = shooting.initial_guess(gait.x, gait.u)
    shooting.feasibility_only = True
    assert shooting.evaluate(z)["f"] == 0.0
    shooting.feasibility_only = False
    assert shooting.evaluate(z)["f"] == pytest.approx(gait.data["metrics"]["cot"], rel=1e-6)
