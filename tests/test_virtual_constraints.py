"""HZD virtual constraints (issue 30): the ``virtual_constraints`` law (input-output
linearisation of y = S q - h(s) in a configuration or time phase variable), its exact
Jacobians, the Poincare map through it, and the shipped HZD walker
(gaits/five_link_walker_hzd.{yaml,json}) against the independent model of
tests/test_five_link_walker.py, which applies its own input-output linearisation (its sympy
M and h, eq. W3): u = (J M^-1 S)^-1 (J M^-1 h + h''(s) s_dot^2 - kp y - kd y_dot)."""

from __future__ import annotations

import subprocess
import sys
from math import comb
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

import hybridkit
from hybridkit import SpecError, load_graph
from hybridkit.cli import main
from hybridkit.control.closed_loop import settled_for_good
from hybridkit.controllers import load_controller
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap
from hybridkit.results import RunStatus
from hybridkit.simulation.dynamics import ModeDynamics

from .differences import central_columns
from .test_five_link_walker import ATOL, RTOL, IndependentWalker, _floating_index

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "five_link_walker_hzd.yaml"
GAIT = ROOT / "gaits" / "five_link_walker_hzd.json"
FIT_COMMAND = ["scripts/fit_virtual_constraints.py", "gaits/five_link_walker.json", "--mode",
               "stance", "--phase", "hip_1=1", "--phase", "knee_1=0.5", "--degree", "8",
               "--kp", "400", "--kd", "40", "--control", "hip_2_motor=7,8", "--control",
               "knee_2_motor=7,8"]


@pytest.fixture(scope="module")
def walker():
    return IndependentWalker()


@pytest.fixture(scope="module")
def system():
    return load_graph(GRAPH)


@pytest.fixture(scope="module")
def gait():
    return hybridkit.load_gait(GAIT)


class IndependentLaw:
    """The graph's virtual constraints on the independent model's pinned coordinates q =
    (torso, hip_1, knee_1, hip_2, knee_2): outputs S^T q - h(s) (S its motor columns, eq.
    W4), s = (c . q - start) / (end - start), Bezier sums written out here; the controls u
    are the 4 constant torques, then the offsets of the coefficients the law's ``controls``
    lists (in its order)."""

    def __init__(self, walker):
        law = yaml.safe_load(GRAPH.read_text())["modes"]["stance"]["law"]
        phase = law["phase"]
        self.c = np.zeros(5)
        for joint, weight in phase["coordinates"].items():
            self.c[walker.section.index(joint)] = weight
        self.start, self.span = phase["start"], phase["end"] - phase["start"]
        self.alpha = np.array([law["outputs"][m]["bezier"] for m in walker.motors])
        self.controlled = [(walker.motors.index(m), k) for m, ks in law["controls"].items()
                           for k in ks]
        self.kp, self.kd = law["kp"], law["kd"]
        self.walker = walker
        self.base = self.alpha.copy()

    def references(self, s):
        """(h, dh/ds, d2h/ds2), each (4,)."""
        m = self.alpha.shape[1] - 1
        basis = [np.array([comb(n, k) * s ** k * (1 - s) ** (n - k) for k in range(n + 1)])
                 for n in (m, m - 1, m - 2)]
        return (self.alpha @ basis[0], m * np.diff(self.alpha) @ basis[1],
                m * (m - 1) * np.diff(self.alpha, 2) @ basis[2])

    def outputs(self, q, dq):
        """(y, y_dot, J, h'', s_dot)."""
        w = self.walker
        s, s_dot = (self.c @ q - self.start) / self.span, self.c @ dq / self.span
        h, h1, h2 = self.references(s)
        jac = w.motor_matrix.T - np.outer(h1, self.c / self.span)
        return w.motor_matrix.T @ q - h, jac @ dq, jac, h2, s_dot

    def torque(self, q, dq):
        w = self.walker
        y, y_dot, jac, h2, s_dot = self.outputs(q, dq)
        minv = np.linalg.inv(w.mass(q))
        rhs = jac @ minv @ w.bias(q, dq).ravel() + h2 * s_dot ** 2 - self.kp * y - self.kd * y_dot
        return np.linalg.solve(jac @ minv @ w.motor_matrix, rhs)

    def step(self, x, u):
        """P(x, u) under the law plus the constant torques u[:4], its coefficients offset by
        u[4:]: stance until touchdown, the impact (eq. W5), the relabelling. Returns (x_next,
        stance time, step length)."""
        w = self.walker
        self.alpha = self.base.copy()
        for (j, k), offset in zip(self.controlled, u[4:]):
            self.alpha[j, k] += offset
        u = np.asarray(u[:4], dtype=float)

        def rhs(_t, y):
            q, dq = y[:5], y[5:]
            return np.concatenate((dq, w.acceleration(q, dq, u + self.torque(q, dq))))

        def touchdown(_t, y):
            return w.swing(y[:5])[1, 0] if w.swing(y[:5])[0, 0] > w.min_ahead else 1.0
        touchdown.terminal, touchdown.direction = True, -1
        sol = solve_ivp(rhs, (0.0, w.max_duration), np.asarray(x, float), method="DOP853",
                        rtol=RTOL, atol=ATOL, events=touchdown)
        assert sol.t_events[0].size, "no touchdown"
        y = sol.y_events[0][0]
        q, dq = y[:5], y[5:]
        qe, dqe = w.to_floating(q, dq)
        dqe_plus, _ = w.impact(qe, dqe)
        return (np.concatenate((q[w.perm], dqe_plus[2:][w.perm])), float(sol.t_events[0][0]),
                float(w.swing(q)[0, 0]))


@pytest.fixture(scope="module")
def independent_law(walker):
    return IndependentLaw(walker)


# -- the law ------------------------------------------------------------------------------

def _stance_state(walker, rng):
    """A pinned stance state near the gait's (independent coordinates)."""
    gait = hybridkit.load_gait(GAIT)
    return gait.x[:5] + 0.05 * rng.normal(size=5), gait.x[5:] + 0.3 * rng.normal(size=5)


def test_the_laws_torque_is_the_independent_models_io_linearisation(walker, system,
                                                                     independent_law):
    """At states off the orbit hybridkit's law torque (Pinocchio's constrained dynamics, the
    stance foot pinned at the origin) equals the independent model's, and under it the
    outputs obey y_ddot = -kp y - kd y_dot in the independent model's own dynamics (y_ddot
    by central differences of y_dot along the motion)."""
    dyn = ModeDynamics(system, "stance")
    law = dyn.law
    index = _floating_index(system, walker)
    rng = np.random.default_rng(3)
    for _ in range(4):
        q5, dq5 = _stance_state(walker, rng)
        qe, dqe = walker.to_floating(q5, dq5)
        q, v = np.zeros(7), np.zeros(7)
        q[index], v[index] = qe, dqe
        tau = law.torque(q, v, 0.0)
        ours = independent_law.torque(q5, dq5)
        assert np.abs(tau - ours).max() < 1e-6 * max(1.0, np.abs(ours).max())
        ddq = walker.acceleration(q5, dq5, ours)
        h = 1e-6
        y, y_dot = independent_law.outputs(q5, dq5)[:2]
        y_ddot = (independent_law.outputs(q5 + h * dq5, dq5 + h * ddq)[1]
                  - independent_law.outputs(q5 - h * dq5, dq5 - h * ddq)[1]) / (2 * h)
        target = -independent_law.kp * y - independent_law.kd * y_dot
        assert np.abs(y_ddot - target).max() < 1e-5 * max(1.0, np.abs(target).max())


def test_the_laws_jacobians_match_central_differences(system):
    """d tau/dq, d tau/dv (and d tau/dt = 0 in a configuration phase) of the walker's law."""
    dyn = ModeDynamics(system, "stance")
    law = dyn.law
    gait = hybridkit.load_gait(GAIT)
    run = hybridkit.simulate(system, gait.x, gait.u, steps=1)
    seg = run.segments[0]
    for i in (5, len(seg.t) // 2, len(seg.t) - 5):
        q, v, t = seg.q[i], seg.v[i], seg.t[i]
        dq, dv, dt = law.jacobian(q, v, t)
        fd_q = central_columns(lambda z: law.torque(z, v, t), q, range(7))
        fd_v = central_columns(lambda z: law.torque(q, z, t), v, range(7))
        assert np.abs(dq - fd_q).max() < 1e-6 * np.abs(fd_q).max()
        assert np.abs(dv - fd_v).max() < 1e-6 * np.abs(fd_v).max()
        assert np.all(dt == 0.0)


def test_a_time_phase_law_in_flight_has_exact_jacobians(tmp_path):
    """On the biped's flight (no contact: ABA), a time phase s = t / T: the torque, its
    Jacobians in q, v and t against central differences. The torques here are ~1800 N m, so
    the differences' rounding error (~1e-13 / h) passes their truncation error below h =
    1e-4 (measured: 4e-6 at 1e-4, 2e-5 at 1e-5, 7e-4 at 1e-6): h = 1e-4."""
    doc = yaml.safe_load((ROOT / "gaits" / "running.yaml").read_text())
    doc["robot"] = str((ROOT / "gaits" / doc["robot"]).resolve())
    doc["modes"]["flight"]["law"] = {
        "type": "virtual_constraints", "phase": {"duration": 0.16}, "kp": 100, "kd": 20,
        "outputs": {"hip_motor": {"bezier": [0.29, 1.0, 1.9]},
                    "knee_2_motor": {"bezier": [-0.5, -1.2, -0.3, -0.2]}}}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    system = load_graph(path)
    law = ModeDynamics(system, "flight").law
    rng = np.random.default_rng(0)
    q, v = 0.3 * rng.normal(size=system.robot.nq), rng.normal(size=system.robot.nv)
    q[1] = 1.0
    dq, dv, dt = law.jacobian(q, v, 0.05)
    fd_q = central_columns(lambda z: law.torque(z, v, 0.05), q, range(len(q)), 1e-4)
    fd_v = central_columns(lambda z: law.torque(q, z, 0.05), v, range(len(v)), 1e-4)
    fd_t = central_columns(lambda z: law.torque(q, v, z[0]), np.array([0.05]), [0], 1e-4)[:, 0]
    for exact, diff in ((dq, fd_q), (dv, fd_v), (dt, fd_t)):
        assert np.abs(exact - diff).max() < 1e-6 * max(1.0, np.abs(diff).max())
    assert law.torque(q, v, 0.05)[system.motors.index("knee_1_motor")] == 0.0


def test_exact_a_and_b_through_the_law_match_central_differences(system, gait):
    """dP/dx and dP/du of the HZD walker at x* (1 + 2 %), off the orbit: the variational flow
    through the law's Jacobians, the saltation at touchdown; B's last four columns through
    the law's parameters (event-based updates of Bezier coefficients, d tau/d alpha). The
    torque columns are small (the law takes up most of a constant torque: |B| <= 0.14), so
    their differences take h = 1e-3 N m (against the exact B: 1.1e-8 at 1e-3, 1.6e-7 at 1e-4,
    1.2e-6 at 1e-5: rounding below); the coefficients' (|B| up to 53 per rad) truncate
    instead (4.3e-2 at 1e-3, 4.3e-4 at 1e-4, 3.8e-6 at 1e-5: h^2), so they take h = 1e-5."""
    pmap = PoincareMap(system)
    x, u = gait.x * 1.02, gait.u
    lin = linearize(pmap, x, u)
    torques = system.n_torque_controls
    assert system.n_controls == torques + 4
    a_diff = central_columns(lambda y: pmap(y, u).x_next, x, range(len(x)), 1e-5)
    b_diff = np.hstack((central_columns(lambda w: pmap(x, w).x_next, u, range(torques), 1e-3),
                        central_columns(lambda w: pmap(x, w).x_next, u,
                                        range(torques, len(u)), 1e-5)))
    assert np.abs(lin.A - a_diff).max() <= 1e-6 * np.abs(a_diff).max()
    assert np.abs(lin.B[:, :torques] - b_diff[:, :torques]).max() <= 1e-6 * 0.15
    assert np.abs(lin.B[:, torques:] - b_diff[:, torques:]).max() <= 1e-6 * np.abs(
        b_diff[:, torques:]).max()
    assert np.abs(lin.B[:, torques:]).max() > 10.0


# -- the shipped HZD gait -----------------------------------------------------------------

def test_the_hzd_gait_is_periodic_in_the_independent_model(walker, independent_law, gait):
    """gaits/five_link_walker_hzd.json under the independent model's own input-output
    linearisation: P(x*, u*) = x* to 1e-8, its 0.306 m step in 0.453 s at 0.7 m/s."""
    x_next, t, length = independent_law.step(gait.x, gait.u)
    assert np.abs(x_next - gait.x).max() < 1e-8
    metrics = gait.data["metrics"]
    assert abs(t - metrics["stance_time"]) < 1e-8
    assert abs(length - metrics["step_length"]) < 1e-8
    assert metrics["speed"] == pytest.approx(0.7, abs=1e-9)


def test_the_hzd_gaits_map_is_stable_in_the_independent_model(independent_law, gait):
    """The independent model's step map, differentiated by central differences: every
    eigenvalue inside the unit circle, its largest hybridkit's exact one (0.744)."""
    jac = central_columns(lambda y: independent_law.step(y, gait.u)[0], gait.x, range(10), 1e-6)
    largest = np.abs(np.linalg.eigvals(jac)).max()
    assert largest < 1.0
    assert largest == pytest.approx(gait.data["metrics"]["max_abs_eigenvalue"], abs=1e-4)


def test_the_hzd_gait_is_stable_with_no_step_to_step_controller(gait):
    """The map's largest |eigenvalue| (exact A) is below 1, the gait's torques within 0.001 N m
    of zero (the law makes the torques), the transverse modes at most 0.003."""
    eig = np.sort(np.abs(np.linalg.eigvals(linearize(PoincareMap(gait.system), gait.x,
                                                      gait.u).A)))[::-1]
    assert eig[0] < 0.8 and eig[1] < 0.01
    assert np.abs(gait.u).max() < 1e-3


@pytest.mark.parametrize("spec, perturb, most", [
    ("five_link_walker_hzd_dlqr.yaml", 0.1, 3),
    ("five_link_walker_hzd_pole_placement.yaml", -0.1, 3),
    ("open_loop.yaml", -0.1, 10)])
def test_event_based_updates_settle_sooner_than_the_law_alone(gait, spec, perturb, most):
    """The shipped controllers offset the swing leg's last Bezier coefficients (and the
    constant torques) once a step: on the full model DLQR settles from x* (1 + 10 %) in 3
    steps and pole placement (the slow mode to 0.2) from x* (1 - 10 %) in 3, where the law
    alone takes 10 (the other starts: docs/control_laws.md); runs stop once settled for good."""
    controller = hybridkit.design_controller(
        load_controller(ROOT / "controllers" / spec)[0], gait)
    run = hybridkit.run_closed_loop(gait, controller, perturb, 15,
                                    stop_within=settled_for_good(controller))
    assert run.status is RunStatus.SETTLED and run.settled_at <= most, run.status


def test_the_graphs_law_is_the_fit_script_s_output():
    """The references of gaits/five_link_walker_hzd.yaml are what its header's command
    prints: no number in the law was edited by hand."""
    out = subprocess.run([sys.executable, *FIT_COMMAND], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    assert yaml.safe_load(out)["law"] == yaml.safe_load(GRAPH.read_text())["modes"]["stance"]["law"]
    assert " ".join(FIT_COMMAND[1:]) in " ".join(GRAPH.read_text().replace("\\\n#", "").split())


# -- what gait solve does with a law on the orbit ---------------------------------------

def test_a_guess_leaves_the_law_parameters_at_the_graphs_values(system):
    """A posture guess's controls: its holding torques, then zero offsets of the law's
    coefficients (the graph's references)."""
    from hybridkit.gait.guess import posture_guess

    _, u = posture_guess(system, {"knee_1": -0.3, "knee_2": -0.5}, 0.45, step_length=0.3)
    assert u.shape == (system.n_controls,) and np.all(u[system.n_torque_controls:] == 0.0)
    assert np.abs(u[:system.n_torque_controls]).max() > 1.0


def test_step_mpc_refuses_a_graph_with_a_law(gait):
    """StepMPC plans with u as the motors' torques, which a law's graph does not have."""
    from hybridkit.controllers import DesignError, StepMPC

    with pytest.raises(DesignError, match="a graph with a control law"):
        hybridkit.design_controller(StepMPC(fallback=str(
            ROOT / "controllers" / "five_link_walker_hzd_dlqr.yaml")), gait)



@pytest.mark.parametrize("argv, option, message", [
    (["--newton", "--robust", "0.05"], "--robust", "the robustness check is the NLP's"),
    (["--newton", "--clearance", "0.02"], "--clearance",
     "holds the periodicity and the speed only"),
    (["--warm-start-state-only"], "--warm-start-state-only", "expected --warm-start GAIT.json"),
    (["--robust", "0.05"], "--robust", "the control law of mode 'stance': the NLP's robustness "
     "branches integrate piecewise-constant torques only"),
    (["--segments", "2"], "--segments", "the control law of mode 'stance': the NLP integrates "
     "a law's phase as one shooting segment"),
])
def test_gait_solve_refuses_what_its_method_does_not_hold(capsys, argv, option, message):
    """--newton holds the periodicity and the speed only; the NLP integrates a law's phase
    whole, without robustness branches."""
    assert main(["gait", "solve", str(GRAPH), *argv]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"{GRAPH}: {option}: ") and message in line, line
    if "--newton" in argv:
        assert "--newton: the gait is solved by Newton's method" in line


@pytest.mark.slow
def test_the_make_gaits_command_reproduces_the_shipped_gait(tmp_path, gait):
    """make_gaits.sh five-link-hzd's command (Newton's method with the law in the loop) finds
    the shipped gait again; the provenance records the method and the speed only."""
    out = tmp_path / "hzd.json"
    assert main(["gait", "solve", str(GRAPH), "--newton", "--warm-start",
                 str(ROOT / "gaits" / "five_link_walker.json"), "--warm-start-state-only",
                 "-o", str(out)]) == 0
    again = hybridkit.load_gait(out)
    assert np.abs(again.x - gait.x).max() < 1e-8
    provenance = again.data["provenance"]
    assert provenance["constraints"] == {"speed": 0.7} and provenance["warm_state_only"]
    assert "the control laws in the loop (modes stance)" in provenance["solver"]


@pytest.mark.parametrize("edit, key, expected", [
    (("kp: 400.0", "kp: -1"), "kp", "expected"),
    (("end: -0.197297", "end: 0.191492"), "end", "expected an end other than the start"),
    (("coordinates: {hip_1: 1.0, knee_1: 0.5}", "coordinates: {hip_9: 1.0}"), "hip_9",
     "hip_9"),
    (("hip_2_motor:", "hip_3_motor:"), "hip_3_motor", "hip_3_motor"),
    (("      kd: 40.0\n", ""), "law", "needs 'kd:'"),
    (("hip_2_motor: [7, 8]", "hip_2_motor: [7, 9]"), "controls", "from 0 to 8, got 9"),
    (("hip_2_motor: [7, 8]", "hip_9_motor: [7, 8]"), "controls", "hip_9_motor"),
    (("coordinates: {hip_1: 1.0, knee_1: 0.5}", "coordinates: {hip_1: 0, knee_1: 0}"),
     "coordinates", "expected a weight other than 0"),
    (("        knee_2_motor:\n          bezier:",
      "        knee_2_motor:\n          joint: knee_1\n          bezier:"), "outputs",
     "expected outputs on independent coordinates"),
])
def test_a_bad_law_is_refused_at_its_line(tmp_path, edit, key, expected):
    text = GRAPH.read_text().replace("../urdf", str(ROOT / "urdf"))
    assert edit[0] in text
    path = tmp_path / "g.yaml"
    path.write_text(text.replace(edit[0], edit[1]))
    with pytest.raises(SpecError) as info:
        load_graph(path)
    assert expected in str(info.value) and key in str(info.value)
