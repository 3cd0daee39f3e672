"""Every shipped gait: a fixed point that re-simulates, with exact = FD Jacobians there."""

import json
from pathlib import Path

import numpy as np
import pytest

from hybridkit.cli import main
from hybridkit.gait.file import load_gait
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap

ROOT = Path(__file__).resolve().parent.parent
GAITS = sorted((ROOT / "gaits").glob("*.json"))


@pytest.fixture(scope="module", params=GAITS, ids=[p.name for p in GAITS])
def gait(request):
    return load_gait(request.param)


def test_shipped_gait_is_a_fixed_point(gait):
    pmap = PoincareMap(gait.system)
    result = pmap(gait.x, gait.u)
    assert result.ok, result.message
    assert np.linalg.norm(result.x_next - gait.x) <= 1e-8
    metrics = gait.data["metrics"]
    assert result.cot == pytest.approx(metrics["cot"], rel=1e-6)
    speed = gait.data["provenance"]["constraints"]["speed"]      # what it was solved for
    if speed is not None:
        assert result.speed == pytest.approx(speed, abs=1e-8)
    assert min(result.min_margin.values()) > 0.0


# Relative steps in u of the differences: jacobian_fd's 1e-4, except where the torques move
# the state so much that it truncates: on the five-link walker (|B| ~ 100 x the biped's) the
# differences are 4e-5 from the exact B at 1e-4, 4e-7 at 1e-5 and 1e-8 at 1e-6.
STEP_U = {"five_link_walker.json": 1e-6, "five_link_walker_hzd.json": 1e-5,
          "five_link_walker_hzd_mincot.json": 1e-5}
# Relative steps in x: jacobian_fd's 1e-6, except under the HZD walker's law, whose map
# carries more rounding (the law's torque solves a linear system per evaluation): its
# differences are 4.8e-6 from the exact A at 1e-6, 9.8e-7 at 1e-5 and 2.5e-7 at 1e-4. Its B
# is dominated by the Bezier coefficients' columns (|B| up to 53 per rad, truncating like
# h^2 above 1e-5), beside which the torques' small columns carry 1e-6 of rounding at 1e-5.
# The NLP's gait of the same graph likewise: A 7.4e-6 from the differences at 1e-6, 6.5e-7 at
# 1e-5, 5.6e-7 at 1e-4; B 1.2e-7 at 1e-5, 2.3e-7 at 1e-6, 1.2e-5 at 1e-4.
STEP_X = {"five_link_walker_hzd.json": 1e-4, "five_link_walker_hzd_mincot.json": 1e-4}


def test_exact_jacobian_at_shipped_gait(gait):
    pmap = PoincareMap(gait.system)
    exact = linearize(pmap, gait.x, gait.u)
    a, b = pmap.jacobian_fd(gait.x, gait.u, step=STEP_X.get(gait.path.name, 1e-6),
                            step_u=STEP_U.get(gait.path.name, 1e-4))
    assert np.linalg.norm(exact.A - a) <= 1e-6 * np.linalg.norm(a)
    assert np.linalg.norm(exact.B - b) <= 1e-6 * np.linalg.norm(b)


def test_gait_check_json(gait, capsys):
    assert main(["gait", "check", str(gait.path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("cot", "speed", "stance_time", "flight_time", "step_length", "froude", "residual",
                "max_friction_ratio", "impulse_friction_ratio", "eigenvalues", "max_abs_eigenvalue",
                "real_eigenvalues_above_one", "tdfc", "margins"):
        assert key in out
    eig = np.array([complex(re, im) for re, im in out["eigenvalues"]])
    assert out["max_abs_eigenvalue"] == pytest.approx(np.abs(eig).max())
    assert out["real_eigenvalues_above_one"] == int(np.sum((np.abs(eig.imag) < 1e-9) & (eig.real > 1)))
    assert out["tdfc"]["excluded"] == (out["real_eigenvalues_above_one"] % 2 == 1)
    assert out["residual"] <= 1e-8


def test_gait_check_reports_joint_speeds_beyond_the_urdf_limit(capsys):
    """The Table 3 gait's swing knee reaches 69.6 rad/s in flight, beyond the URDF's 50: gait
    check says so (the motors are ideal torque sources; nothing holds the limit). The reported
    largest speed is an extremum of the flow (the knee's acceleration vanishes there) and at
    least every recorded sample's; the default gait's joints stay within their limits."""
    from hybridkit.simulation.dynamics import ModeDynamics
    from hybridkit.simulation.trajectory import gait_trajectory, states_at

    path = ROOT / "gaits" / "running_level_table3.json"
    assert main(["gait", "check", str(path)]) == 0
    text = capsys.readouterr().out
    assert "warning: knee_2 reaches 69.6" in text and "beyond its URDF velocity limit 50 rad/s" in text
    assert text.count("warning:") == 1
    assert main(["gait", "check", str(path), "--json"]) == 0
    knee = json.loads(capsys.readouterr().out)["joint_speeds"]["knee_2"]
    gait = load_gait(path)
    index = gait.system.robot.coordinate("knee_2")
    traj = gait_trajectory(gait, 1)
    flight = next(seg for step in traj.steps for seg in step.segments if seg.mode == "flight")
    assert knee["mode"] == "flight" and knee["urdf_velocity"] == 50.0
    assert knee["max"] >= np.max(np.abs(flight.v[:, index])) > 50.0
    q, v = states_at(gait.system, flight, [knee["time"]])
    dyn = ModeDynamics(gait.system, "flight")
    torques, _ = gait.system.phase_torques("flight", gait.u)
    acceleration = dyn.flow(dyn.motor_matrix @ torques[0])(0.0, np.concatenate((q[0], v[0])))
    assert abs(v[0][index]) == pytest.approx(knee["max"], rel=1e-12)
    assert abs(acceleration[len(q[0]) + index]) < 1e-3 * knee["max"] / 0.01   # << speed / 10 ms
    assert main(["gait", "check", str(ROOT / "gaits" / "running_level.json")]) == 0
    assert "warning" not in capsys.readouterr().out


@pytest.mark.slow
def test_cold_solve_finds_a_gait(tmp_path):
    out = tmp_path / "gait.json"
    assert main(["gait", "solve", str(ROOT / "gaits" / "running.yaml"), "--starts", "1",
                 "--seed", "5", "-o", str(out)]) == 0
    assert load_gait(out).data["metrics"]["residual"] <= 1e-8


def test_friction_ratio_is_the_supremum_above_the_floor():
    """max_friction_ratio is max |T|/N over the stance while N >= 5 % of its peak (DESIGN 2):
    against 20000 uniform samples of the same stance, it is never below them and it reaches
    the steep end at take-off, where N crosses the floor (sampling alone missed it)."""
    from hybridkit.gait.metrics import contact_force_pieces, friction_ratios
    from hybridkit.simulation.dynamics import FRICTION_FLOOR

    gait = load_gait(ROOT / "gaits" / "running_slope5.json")
    pmap = PoincareMap(gait.system)
    ratio, _ = friction_ratios(pmap, gait.x, gait.u)
    sim, terrain = pmap.simulator, gait.system.terrain
    run = sim.run(gait.x, gait.u, 1, record=True)
    seg = next(s for s in run.segments if sim.dynamics[s.mode].contact_frame is not None)
    forces = np.array([force(t) for force, times in
                       contact_force_pieces(sim.dynamics[seg.mode], seg, 20000) for t in times])
    n_force, t_force = forces @ terrain.normal, forces @ terrain.tangent
    keep = n_force >= FRICTION_FLOOR * n_force.max()
    dense = np.max(np.abs(t_force[keep]) / n_force[keep])
    assert dense <= ratio * (1 + 1e-9)
    assert ratio <= dense * 1.01
    assert ratio > 1.2                                # the take-off end, not mid-stance's 0.47


def test_gait_check_update_rewrites_only_the_metrics(tmp_path, capsys):
    """gait check --update: stale metrics are recomputed, x, u and provenance kept, the
    update recorded; a gait that is not periodic is left as it was (exit 1)."""
    source = json.loads((ROOT / "gaits" / "running_level.json").read_text())
    stale = dict(source, graph=str(ROOT / "gaits" / "running.yaml"),
                 metrics=dict(source["metrics"], max_friction_ratio=0.0, cot=9.0))
    path = tmp_path / "gait.json"
    path.write_text(json.dumps(stale))
    assert main(["gait", "check", str(path), "--update"]) == 0
    data = json.loads(path.read_text())
    assert data["x"] == source["x"] and data["u"] == source["u"]
    assert data["metrics"]["cot"] == pytest.approx(source["metrics"]["cot"], rel=1e-9)
    assert data["metrics"]["max_friction_ratio"] > 1.0
    assert data["provenance"]["command"] == source["provenance"]["command"]
    assert "--update" in data["provenance"]["metrics_updated"]["command"]
    broken = dict(stale, x=[v * 1.01 for v in source["x"]])
    path.write_text(json.dumps(broken))
    before = path.read_text()
    assert main(["gait", "check", str(path), "--update"]) == 1
    assert path.read_text() == before
    odd = dict(stale, provenance=[1, 2])                 # hand-edited: refused, file kept
    path.write_text(json.dumps(odd))
    before = path.read_text()
    assert main(["gait", "check", str(path), "--update"]) == 2
    assert f"{path}: provenance: expected a mapping" in capsys.readouterr().err
    assert path.read_text() == before


def test_event_margins_are_the_events_own_kinematics():
    """The lift-off acceleration of event_margins is what the released foot does: it leaves
    at rest, so its height after a short flight is a t^2 / 2 (to the jerk's O(t^3)); the
    touchdown speed is the foot's descent rate just before it lands. (On a gait whose foot
    leaves at 198 m/s^2; at the default gait's 20 m/s^2 the jerk term is 3 % at 4e-5 s.)"""
    from scipy.integrate import solve_ivp

    from hybridkit.gait.metrics import event_margins

    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    sim = pmap.simulator
    margins = event_margins(pmap, gait.x, gait.u)
    lift = margins["lift_off"]["foot_1"]
    assert lift > 0.0
    take_off = pmap(gait.x, gait.u).transitions[0]
    dyn = sim.dynamics["flight"]
    tau = dyn.motor_matrix @ gait.u[3:6]
    for dt in (2e-5, 4e-5):
        sol = solve_ivp(lambda t, y: dyn.rhs(y, tau), (0.0, dt),
                        np.concatenate((take_off.q_after, take_off.v_after)),
                        rtol=1e-12, atol=1e-14)
        height = sim.height("foot_1", sol.y[:sim.nq, -1])
        assert 2.0 * height / dt ** 2 == pytest.approx(lift, rel=2e-2)
    landing = margins["touchdown"]["foot_2"]
    touchdown = pmap(gait.x, gait.u).transitions[-1]
    h = 1e-7
    q, v = touchdown.q_before, touchdown.v_before
    descent = (sim.height("foot_2", q) - sim.height("foot_2", q + h * v)) / h
    assert landing["speed"] == pytest.approx(descent, rel=1e-5)
    assert landing["normal_impulse"] > 0.0
