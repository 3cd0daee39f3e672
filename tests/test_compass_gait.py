"""The passive compass-gait walker: a second robot defined by a URDF and a mode graph only.

Checked against an independent textbook model (Goswami et al. 1996; Lagrange's equations of
the two-link walker written out below in NumPy, impact by momentum balance of the free
four-coordinate model), and for the physical invariants of a passive walker.
"""

import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from hybridkit import load_graph
from hybridkit.cli import main
from hybridkit.errors import SpecError
from hybridkit.gait.file import load_gait
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap
from hybridkit.simulation.dynamics import ModeDynamics

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "compass_gait.yaml"
GAIT = ROOT / "gaits" / "compass_gait.json"

# Goswami's parameters: hip mass, leg mass, foot-to-leg-mass a, leg-mass-to-hip b, leg length
M_H, M, A, B, L, G = 10.0, 5.0, 0.5, 0.5, 1.0, 9.81


def textbook_rhs(_t, y):
    """Single support, q1 stance and q2 swing leg from the downward vertical (foot forward > 0)."""
    q1, q2, w1, w2 = y
    c, s = np.cos(q1 - q2), np.sin(q1 - q2)
    mass = np.array([[(M_H + M) * L ** 2 + M * A ** 2, -M * L * B * c], [-M * L * B * c, M * B ** 2]])
    bias = np.array([-M * L * B * s * w2 ** 2 - G * (M_H * L + M * A + M * L) * np.sin(q1),
                     M * L * B * s * w1 ** 2 + G * M * B * np.sin(q2)])
    return np.concatenate(([w1, w2], np.linalg.solve(mass, -bias)))


def textbook_impact(y):
    """Plastic heel strike of the free model (x_H, y_H, q1, q2), then the legs swap labels."""
    q1, q2, w1, w2 = y
    jh = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0]])
    j1 = np.array([[1.0, 0, B * np.cos(q1), 0], [0, 1.0, B * np.sin(q1), 0]])
    j2 = np.array([[1.0, 0, 0, B * np.cos(q2)], [0, 1.0, 0, B * np.sin(q2)]])
    mass = M_H * jh.T @ jh + M * (j1.T @ j1 + j2.T @ j2)
    foot = np.array([[1.0, 0, 0, L * np.cos(q2)], [0, 1.0, 0, L * np.sin(q2)]])
    v = np.array([-L * np.cos(q1) * w1, -L * np.sin(q1) * w1, w1, w2])
    minv_jt = np.linalg.solve(mass, foot.T)
    v = v - minv_jt @ np.linalg.solve(foot @ minv_jt, foot @ v)
    return np.array([q2, q1, v[3], v[2]])


def textbook_step(x, phi):
    """The map of the textbook model: heel strike when the feet's chord lies on the slope."""
    def strike(_t, y):
        return (y[0] + y[1]) / 2 - phi if y[1] - y[0] > 0.05 else 1.0
    strike.terminal, strike.direction = True, -1
    sol = solve_ivp(textbook_rhs, (0.0, 3.0), x, method="DOP853", rtol=1e-12, atol=1e-12,
                    events=strike)
    return textbook_impact(sol.y_events[0][0]), float(sol.t_events[0][0])


@pytest.fixture(scope="module")
def gait():
    return load_gait(GAIT)


def test_urdf_is_plain_pinocchio():
    model = pin.buildModelFromUrdf(str(ROOT / "urdf" / "compass_gait.urdf"))
    assert model.nv == 4
    assert sum(inertia.mass for inertia in model.inertias) == pytest.approx(20.0)


def test_validate(capsys):
    assert main(["validate", str(GRAPH), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["dof"] == 4 and out["motors"] == [] and out["springs"] == []
    assert out["joint_stops"] == {"hip_1": {"lower": -3.1416, "upper": 3.1416},
                                  "hip_2": {"lower": -3.1416, "upper": 3.1416}}   # not the sliders
    assert out["section"]["state"] == ["hip_1", "hip_2", "dhip_1", "dhip_2"]
    assert out["controls"]["n_controls"] == 0 and out["step_cycle"] == ["stance"]


def test_shipped_gait_matches_textbook_model(gait):
    phi = gait.system.terrain.slope_rad
    assert phi == pytest.approx(-0.0525, abs=1e-6)

    def residual(z):                  # on the section the feet's chord lies on the slope
        x = np.array([z[0], 2 * phi - z[0], z[1], z[2]])
        return (textbook_step(x, phi)[0] - x)[[0, 2, 3]]

    z = fsolve(residual, gait.x[[0, 2, 3]], xtol=1e-13)
    x_ref = np.array([z[0], 2 * phi - z[0], z[1], z[2]])
    _, period = textbook_step(x_ref, phi)
    assert np.linalg.norm(gait.x - x_ref) <= 1e-6
    metrics = gait.data["metrics"]
    assert metrics["stance_time"] == pytest.approx(period, abs=1e-6)
    assert 0.73 <= period <= 0.74                                  # Goswami et al.: 0.73-0.74 s
    assert metrics["step_length"] == pytest.approx(2 * L * np.sin((x_ref[0] - x_ref[1]) / 2), abs=1e-6)
    assert metrics["cot"] == 0.0 and gait.u.size == 0
    assert gait.data["provenance"]["command"] == \
        "hybridkit gait solve gaits/compass_gait.yaml --slope -3.008 -o gaits/compass_gait.json"


def test_a_continuation_keeps_the_commands_of_its_rungs(tmp_path, capsys):
    """A warm-started solve records the commands that made its warm start, oldest first
    (``provenance.warm_start_chain``): the last rung of a continuation through temporary
    files still says how each rung was made. A cold solve records no chain."""
    files = [tmp_path / f"rung_{i}.json" for i in range(3)]
    commands = []
    for i, (slope, out) in enumerate(zip(("-3.008", "-3.1", "-3.2"), files)):
        argv = ["gait", "solve", str(GRAPH), "--slope", slope, "-o", str(out)]
        if i:
            argv[3:3] = ["--warm-start", str(files[i - 1])]
        assert main(argv) == 0
        commands.append("hybridkit " + " ".join(argv))
    capsys.readouterr()
    provenance = [json.loads(f.read_text())["provenance"] for f in files]
    assert [p["command"] for p in provenance] == commands
    assert "warm_start_chain" not in provenance[0]
    assert provenance[1]["warm_start_chain"] == commands[:1]
    assert provenance[2]["warm_start_chain"] == commands[:2]


def test_max_duration_bounds_the_solved_stance(tmp_path, capsys):
    """--max-duration stance=S reaches the NLP: above the walker's 0.7345 s step the gait is
    found and records the bound; below it, at this slope, there is no such gait."""
    base = ["gait", "solve", str(GRAPH), "--slope", "-3.008", "--warm-start",
            str(ROOT / "gaits" / "compass_gait.json")]
    out = tmp_path / "g.json"
    assert main([*base, "--max-duration", "stance=0.74", "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["provenance"]["constraints"]["max_durations"] == {"stance": 0.74}
    assert 0.734 < data["metrics"]["stance_time"] <= 0.74
    assert main([*base, "--max-duration", "stance=0.72", "-o", str(tmp_path / "no.json")]) == 1
    assert not (tmp_path / "no.json").exists()
    capsys.readouterr()


def test_eigenvalues_match_textbook_jacobian(gait):
    phi = gait.system.terrain.slope_rad
    exact = linearize(PoincareMap(gait.system), gait.x, gait.u).A
    h = 1e-6
    fd = np.column_stack([(textbook_step(gait.x + h * e, phi)[0] - textbook_step(gait.x - h * e, phi)[0])
                          / (2 * h) for e in np.eye(4)])
    assert np.linalg.norm(exact - fd) <= 1e-6 * np.linalg.norm(fd)
    eig = np.array([complex(*e) for e in gait.data["metrics"]["eigenvalues"]])
    assert np.sort_complex(eig) == pytest.approx(np.sort_complex(np.linalg.eigvals(fd)), abs=1e-6)
    assert gait.data["metrics"]["max_abs_eigenvalue"] < 1.0         # the passive gait is stable


def test_energy_conserved_between_impacts_and_momentum_at_heel_strike(gait):
    pmap = PoincareMap(gait.system)
    run = pmap.simulator.run(gait.x, gait.u, 1, record=True)
    assert run.ok, run.message
    dyn = ModeDynamics(gait.system, "stance")
    (segment,) = run.segments
    energy = np.array([dyn.energy(q, v) for q, v in zip(segment.q, segment.v)])
    assert np.ptp(energy) <= 1e-8 * abs(energy).max()
    (strike,) = run.transitions
    p_foot = pmap.simulator.position("foot_2", strike.q_before)
    before = dyn.angular_momentum(strike.q_before, strike.v_before, p_foot)
    after = dyn.angular_momentum(strike.q_after, strike.v_after, p_foot)
    assert after == pytest.approx(before, rel=1e-12)
    assert after < 0.0                                  # walking forward: clockwise about the foot
    assert np.linalg.norm(pmap.simulator.position("foot_1", strike.q_after) - p_foot) < 1e-14


def test_scuffing_is_ignored_by_ahead_of(gait, tmp_path):
    """The swing foot dips below the slope near mid-stance; without ahead_of that is a strike."""
    pmap = PoincareMap(gait.system)
    sim = pmap.simulator
    (segment,) = sim.run(gait.x, gait.u, 1, record=True).segments
    heights = np.array([sim.height("foot_2", q) for q in segment.q])
    assert heights.min() < -1e-3
    text = GRAPH.read_text().replace(", ahead_of: foot_1, min_ahead: 0.05", "")
    graph = tmp_path / "gaits" / "scuffing.yaml"
    graph.parent.mkdir()
    graph.write_text(text)
    shutil.copytree(ROOT / "urdf", tmp_path / "urdf")
    scuffing = PoincareMap(load_graph(graph).with_slope(gait.system.terrain.slope_deg))
    early = scuffing(gait.x, gait.u)
    assert early.durations["stance"] < 0.5 * gait.data["metrics"]["stance_time"]


@pytest.mark.parametrize("guard, message", [
    ("{type: touchdown, frame: foot_2, ahead_of: toe}", "unknown frame 'toe'"),
    ("{type: touchdown, frame: foot_2, min_ahead: 0.05}", "expected no 'min_ahead'"),
    ("{type: touchdown, frame: foot_2, ahead_of: foot_2}", "expected a frame other than"),
    ("{type: touchdown, frame: foot_2, ahead_of: foot_1, min_ahead: -1}", "expected a number >= 0"),
])
def test_ahead_of_errors(tmp_path, guard, message):
    text = GRAPH.read_text().replace("{type: touchdown, frame: foot_2, ahead_of: foot_1, "
                                     "min_ahead: 0.05}", guard)
    graph = tmp_path / "gaits" / "bad.yaml"
    graph.parent.mkdir()
    graph.write_text(text)
    shutil.copytree(ROOT / "urdf", tmp_path / "urdf")
    with pytest.raises(SpecError, match=message) as err:
        load_graph(graph)
    assert "bad.yaml:39: modes.stance.transitions[0].guard" in str(err.value)


def _textbook_jacobian(step, x, h=1e-6):
    return np.column_stack([(step(x + h * e) - step(x - h * e)) / (2 * h) for e in np.eye(len(x))])


@pytest.fixture(scope="module")
def period_two(tmp_path_factory):
    """The period-two gait at 0.085 rad (beyond the period doubling), by gait solve."""
    out = tmp_path_factory.mktemp("p2") / "compass_p2.json"
    slope = -np.rad2deg(0.085)
    assert main(["gait", "solve", str(GRAPH), "--slope", f"{slope:.6f}", "--period", "2",
                 "--warm-start", str(GAIT), "-o", str(out)]) == 0
    return load_gait(out)


def test_period_two_gait_matches_textbook_model(period_two, capsys):
    assert period_two.period == 2 and period_two.data["period"] == 2
    # Newton's method holds the periodicity (and a speed, where the graph sets one) only
    assert set(period_two.data["provenance"]["constraints"]) == {"speed"}
    phi = period_two.system.terrain.slope_rad

    def two_steps(x):
        return textbook_step(textbook_step(x, phi)[0], phi)[0]

    x1, t1 = textbook_step(period_two.x, phi)
    x2, t2 = textbook_step(x1, phi)
    assert np.linalg.norm(x2 - period_two.x) <= 1e-6
    assert np.linalg.norm(x1 - period_two.x) > 1e-2               # two different steps
    steps = period_two.data["metrics"]["steps"]
    assert [s["stance_time"] for s in steps] == pytest.approx([t1, t2], abs=1e-6)
    eig = np.array([complex(*e) for e in period_two.data["metrics"]["eigenvalues"]])
    fd = np.linalg.eigvals(_textbook_jacobian(two_steps, period_two.x))
    assert np.sort_complex(eig) == pytest.approx(np.sort_complex(fd), abs=1e-5)
    assert period_two.data["metrics"]["max_abs_eigenvalue"] < 1.0   # stable just past the flip
    assert main(["gait", "check", str(period_two.path), "--json"]) == 0
    checked = json.loads(capsys.readouterr().out)
    assert checked["residual"] <= 1e-8 and len(checked["steps"]) == 2


def test_period_one_map_flips_at_this_slope(period_two):
    """At 0.085 rad the period-one gait exists but an eigenvalue is below -1."""
    pmap = PoincareMap(period_two.system)
    from hybridkit.map.periodic import solve_periodic
    fp = solve_periodic(pmap, period_two.x, period_two.u[:0], 1)
    assert fp.success
    eig = linearize(pmap, fp.x, fp.u).eigenvalues
    assert eig.real.min() < -1.0


def test_period_two_solve_refuses_a_period_one_orbit(capsys):
    """At 0.0525 rad the map settles on the period-one gait: no period-two gait to write."""
    assert main(["gait", "solve", str(GRAPH), "--period", "2", "--warm-start", str(GAIT)]) == 1
    assert "repeats after 1 step" in capsys.readouterr().out


@pytest.mark.slow
def test_sweep_finds_the_period_doubling(tmp_path):
    """The sweep script on a coarse grid: flip slope where the textbook map has eigenvalue -1."""
    import runpy
    import sys
    argv = sys.argv
    sys.argv = ["compass_gait_sweep.py", "--step", "0.01", "-o", str(tmp_path)]
    try:
        with pytest.raises(SystemExit) as done:
            runpy.run_path(str(ROOT / "scripts" / "compass_gait_sweep.py"), run_name="__main__")
    finally:
        sys.argv = argv
    assert done.value.code == 0
    summary = json.loads((tmp_path / "compass_gait_sweep.json").read_text())
    flip = summary["flip_slope_rad"]
    assert 0.075 < flip < 0.08
    phi = -flip

    def residual(z):
        x = np.array([z[0], 2 * phi - z[0], z[1], z[2]])
        return (textbook_step(x, phi)[0] - x)[[0, 2, 3]]

    z = fsolve(residual, [0.23, -1.15, -0.15], xtol=1e-13)
    x = np.array([z[0], 2 * phi - z[0], z[1], z[2]])
    eig = np.linalg.eigvals(_textbook_jacobian(lambda y: textbook_step(y, phi)[0], x))
    assert eig.real.min() == pytest.approx(-1.0, abs=1e-4)
    assert summary["period_two_slopes_rad"] and min(summary["period_two_slopes_rad"]) > flip
    for ext in ("csv", "png", "svg"):
        assert (tmp_path / f"compass_gait_sweep.{ext}").stat().st_size > 0
