"""Control laws inside the modes (issue 30 items 1-2): the ``pd`` law toward Bezier
references, a law kind defined outside the library as a user would, the simulation under a
law (clipping at the motors' efforts, the work) and the exact (A, B) through the law's
Jacobians against central differences, on the paper's biped (a swing-leg servo in flight)
and on the five-link walker (a swing-knee servo in stance)."""

from __future__ import annotations

import re

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

import hybridkit
from hybridkit import SpecError, load_graph
from hybridkit.errors import SimulationError
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting
from hybridkit.gait.verify import PERIODIC_RESIDUAL
from hybridkit.laws import ControlLaw, bezier, register_law, unregister_law
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap
from hybridkit.simulation.simulate import StepRecord
from hybridkit.simulation.trajectory import simulate_steps

from .differences import central_columns

ROOT = Path(__file__).resolve().parent.parent

# A swing-hip servo in the biped's flight, its reference through the default gait's hip
# angle at take-off (0.287 rad) and landing (1.897 rad), weak enough to keep the gait's step.
BIPED_LAW = {"type": "pd", "duration": 0.16,
             "motors": {"hip_motor": {"kp": 20, "kd": 1, "bezier": [0.29, 1.0, 1.9]}}}
# A swing-knee servo in the walker's stance, toward the least-squares quartic Bezier of the
# shipped gait's swing knee (0.019 rad from it at most).
WALKER_LAW = {"type": "pd", "duration": 0.45,
              "motors": {"knee_2_motor": {"kp": 10, "kd": 0.5,
                                          "bezier": [-0.232, -0.328, -1.638, -0.745, -0.238]}}}

# The same servo in the stance leg's angle (a configuration phase variable, unclamped), toward
# the HZD graph's degree-8 fit of that knee (gaits/five_link_walker_hzd.yaml).
WALKER_PHASE_LAW = {"type": "pd",
                    "phase": {"coordinates": {"hip_1": 1.0, "knee_1": 0.5}, "start": 0.191492,
                              "end": -0.197297},
                    "motors": {"knee_2_motor": {"kp": 10, "kd": 0.5, "bezier": [
                        -0.216952, -0.279911, -0.810662, -0.156427, -2.306441, -0.265772,
                        -0.880292, -0.427179, -0.234435]}}}


def graph_with_law(tmp_path, graph: str, mode: str, law: dict, name: str = "g.yaml"):
    """A copy of gaits/GRAPH with ``law`` in ``mode`` (the robot path made absolute)."""
    doc = yaml.safe_load((ROOT / "gaits" / graph).read_text())
    doc["robot"] = str((ROOT / "gaits" / doc["robot"]).resolve())
    doc["modes"][mode]["law"] = law
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def inside_efforts(gait):
    """The gait's controls 0.1 % inside the motors' efforts (the NLP leaves them on the
    bound to IPOPT's 1e-9; a law clips there, and a clipped motor has no B column)."""
    return gait.x, gait.u * 0.999


def test_bezier_derivatives_match_central_differences():
    alpha = np.array([[0.1, 0.5, -0.2, 0.3], [1.0, -1.0, 2.0, 0.0]])
    h = 1e-6
    for s in (0.2, 0.5, 0.9):
        value, first, second = bezier(alpha, s)
        assert np.allclose(first, (bezier(alpha, s + h)[0] - bezier(alpha, s - h)[0]) / (2 * h),
                           atol=1e-8)
        assert np.allclose(second, (bezier(alpha, s + h)[1] - bezier(alpha, s - h)[1])
                           / (2 * h), atol=1e-7)
    assert np.allclose(bezier(alpha, 0.0)[0], alpha[:, 0])
    assert np.allclose(bezier(alpha, 1.0)[0], alpha[:, -1])


def test_pd_law_torque_and_jacobians(tmp_path):
    """tau_m = kp (h(s) - theta) + kd (h'(s)/T - theta_dot) on the driven motor only; its
    Jacobians in q, v and t agree with central differences; past the duration h(1) holds."""
    system = load_graph(graph_with_law(tmp_path, "running.yaml", "flight", BIPED_LAW))
    law = system.modes["flight"].law
    rng = np.random.default_rng(0)
    q, v = rng.normal(size=system.robot.nq), rng.normal(size=system.robot.nv)
    theta = system.motor_matrix().T @ q
    dtheta = system.motor_matrix().T @ v
    h, dh, _ = bezier([[0.29, 1.0, 1.9]], 0.05 / 0.16)
    tau = law.torque(q, v, 0.05)
    assert tau[1:].tolist() == [0.0, 0.0]
    assert tau[0] == pytest.approx(20 * (h[0] - theta[0]) + 1 * (dh[0] / 0.16 - dtheta[0]))
    dq, dv, dt = law.jacobian(q, v, 0.05)
    for exact, value, x in ((dq, lambda y: law.torque(y, v, 0.05), q),
                            (dv, lambda y: law.torque(q, y, 0.05), v)):
        assert np.allclose(exact, central_columns(value, x, range(len(x))), atol=1e-7)
    t_diff = central_columns(lambda t: law.torque(q, v, t[0]), np.array([0.05]), [0])[:, 0]
    assert np.allclose(dt, t_diff, atol=1e-5)
    late = law.torque(q, v, 0.3)                       # past the duration: h(1), no rate
    assert late[0] == pytest.approx(20 * (1.9 - theta[0]) - dtheta[0])


def test_a_pd_law_in_a_configuration_phase_has_exact_jacobians(tmp_path):
    """tau = kp (h(s) - theta) + kd (h'(s) s_dot - theta_dot), s the stance leg's normalised
    angle: its Jacobians in q, v (and t: none) against central differences."""
    system = load_graph(graph_with_law(tmp_path, "five_link_walker.yaml", "stance",
                                       WALKER_PHASE_LAW))
    law = system.modes["stance"].law
    q = np.zeros(system.robot.nq)
    q[2:] = [0.2, -0.2, -0.1, -0.3, 0.1]
    v = np.linspace(-1.0, 1.0, system.robot.nv)
    dq, dv, dt = law.jacobian(q, v, 0.1)
    fd_q = central_columns(lambda z: law.torque(z, v, 0.1), q, range(len(q)))
    fd_v = central_columns(lambda z: law.torque(q, z, 0.1), v, range(len(v)))
    assert np.abs(dq - fd_q).max() < 1e-6 and np.abs(dv - fd_v).max() < 1e-6
    assert np.abs(fd_q).max() > 1.0 and np.all(dt == 0.0)
    assert "in s = (1 hip_1 + 0.5 knee_1" in law.describe()


def test_a_pd_law_may_servo_another_joint_than_its_motors(tmp_path):
    """``joint: hip_2``: the hip motor (on hip_2 - hip_1) servoes the swing thigh's own
    angle, tau = kp (h - q[hip_2]) + kd (h' - v[hip_2]); its Jacobians in q and v are that
    joint's unit row."""
    law = {"type": "pd", "duration": 0.16,
           "motors": {"hip_motor": {"kp": 20, "kd": 1, "bezier": [0.5, 0.5], "joint": "hip_2"}}}
    system = load_graph(graph_with_law(tmp_path, "running.yaml", "flight", law))
    pd_law = system.modes["flight"].law
    j = system.robot.coordinate("hip_2")
    rng = np.random.default_rng(1)
    q, v = rng.normal(size=system.robot.nq), rng.normal(size=system.robot.nv)
    assert pd_law.torque(q, v, 0.05)[0] == pytest.approx(20 * (0.5 - q[j]) - v[j])
    dq, dv, _ = pd_law.jacobian(q, v, 0.05)
    expected = np.zeros(system.robot.nv)
    expected[j] = 1.0
    assert np.array_equal(dq[0], -20 * expected) and np.array_equal(dv[0], -expected)


def test_validate_names_the_law(tmp_path, capsys):
    from hybridkit.cli import main

    assert main(["validate", str(graph_with_law(tmp_path, "running.yaml", "flight",
                                                BIPED_LAW))]) == 0
    assert ("mode       flight: contact None, touchdown(foot_2) -> plastic_impact+relabel -> "
            "stance; law: pd on hip_motor toward Bezier references over 0.16 s"
            in capsys.readouterr().out)


def test_a_law_with_zero_gains_adds_nothing(tmp_path):
    """kp = kd = 0: the step under the law is the step without it (to integration order;
    the law's flow is another function of the same dynamics)."""
    law = {"type": "pd", "duration": 0.16,
           "motors": {"hip_motor": {"kp": 0, "kd": 0, "bezier": [0.0, 0.0]}}}
    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
    plain = PoincareMap(gait.system)(*inside_efforts(gait))
    under = PoincareMap(load_graph(graph_with_law(tmp_path, "running.yaml", "flight", law)))(
        *inside_efforts(gait))
    assert plain.ok and under.ok
    assert np.abs(under.x_next - plain.x_next).max() < 1e-9
    assert abs(under.durations["flight"] - plain.durations["flight"]) < 1e-11


@pytest.mark.parametrize("graph, mode, law, gait_file", [
    ("running.yaml", "flight", BIPED_LAW, "running_level.json"),
    ("five_link_walker.yaml", "stance", WALKER_LAW, "five_link_walker.json"),
    ("five_link_walker.yaml", "stance", WALKER_PHASE_LAW, "five_link_walker.json")],
    ids=["biped-flight", "walker-stance", "walker-stance-phase"])
def test_exact_jacobians_through_the_law_match_central_differences(tmp_path, graph, mode, law,
                                                                     gait_file):
    """A = dP/dx and B = dP/du under the law: the variational flow carries the law's
    Jacobians (the torque moves with the state), the saltation its torque at the event."""
    gait = hybridkit.load_gait(ROOT / "gaits" / gait_file)
    pmap = PoincareMap(load_graph(graph_with_law(tmp_path, graph, mode, law)))
    x, u = inside_efforts(gait)
    lin = linearize(pmap, x, u)
    a_diff = central_columns(lambda y: pmap(y, u).x_next, x, range(len(x)))
    b_diff = central_columns(lambda w: pmap(x, w).x_next, u, range(len(u)))
    assert np.abs(lin.A - a_diff).max() <= 1e-6 * max(1.0, np.abs(a_diff).max())
    assert np.abs(lin.B - b_diff).max() <= 1e-6 * max(1.0, np.abs(b_diff).max())
    assert np.abs(lin.B).max() > 0.0


def test_torques_beyond_an_effort_are_clipped_and_the_step_says_so(tmp_path):
    """A stiff servo asks beyond the hip motor's 500 N m: the torque applied is the effort,
    and the step's record holds by how much the law asked beyond it."""
    stiff = {"type": "pd", "duration": 0.16,
             "motors": {"hip_motor": {"kp": 5000, "kd": 50, "bezier": [1.9, 1.9]}}}
    system = load_graph(graph_with_law(tmp_path, "running.yaml", "flight", stiff))
    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
    pmap = PoincareMap(system)
    q, v = pmap.section_map.to_full(gait.x)
    record = StepRecord()
    segments = []
    pmap.simulator.step(q, v, gait.u * 0.999, 0.0, record, segments)
    assert record.clipped > 1000.0
    flight = [s for s in segments if s.mode == "flight"]
    hip = np.concatenate([s.motor_torque[:, 0] for s in flight])
    assert np.abs(hip).max() == 500.0                 # the recorded torque is the applied one


def test_bad_laws_are_refused_at_their_line(tmp_path):
    """An unknown motor or kind, a missing duration, too few Bezier coefficients, a duration
    with a nominal reference are SpecErrors naming the key."""
    cases = [
        ({"type": "pd", "duration": 0.1, "motors": {"ankle": {"kp": 1, "kd": 0,
                                                             "bezier": [0, 0]}}},
         "flight", "unknown motor of the graph's controls 'ankle'"),
        ({"type": "hzd"}, "flight", "unknown control law type 'hzd'"),
        ({"type": "pd", "motors": {"hip_motor": {"kp": 1, "kd": 0, "bezier": [0, 0]}}},
         "flight", "expected 'duration: <s>'"),
        ({"type": "pd", "duration": 0.1, "motors": {"hip_motor": {"kp": 1, "kd": 0,
                                                                 "bezier": [0]}}},
         "flight", "at least two Bezier coefficients"),
        ({"type": "pd", "reference": "nominal", "duration": 0.1,
          "motors": {"hip_motor": {"kp": 1, "kd": 0}}}, "flight", "expected no duration"),
    ]
    for k, (law, mode, message) in enumerate(cases):
        path = graph_with_law(tmp_path, "running.yaml", mode, law, f"bad{k}.yaml")
        with pytest.raises(SpecError, match=message.replace("(", r"\(").replace(")", r"\)")):
            load_graph(path)


def test_the_gait_nlp_integrates_a_law_in_one_segment_without_branches(tmp_path):
    """The NLP takes a law's phase whole (law_phase_flow) and has no robustness branches
    through it, nor a law toward the nominal step (whose reference moves with the unknowns;
    gait solve sets such laws aside): other settings are refused, naming the mode."""
    pmap = PoincareMap(load_graph(graph_with_law(tmp_path, "running.yaml", "flight", BIPED_LAW)))
    for setting, message in (({"segments": 2}, "as one shooting segment (segments 2 asked)"),
                             ({"robust_perturb": 0.05}, "robustness branches integrate")):
        with pytest.raises(SimulationError,
                           match=f"mode 'flight' has a control law: .*{re.escape(message)}"):
            MultipleShooting(pmap, GaitConstraints(speed=10.0, **setting))
    nominal = PoincareMap(load_graph(graph_with_law(tmp_path, "running.yaml", "flight",
                                                    NOMINAL_SWING, "nominal.yaml")))
    with pytest.raises(SimulationError, match="mode 'flight' has a law toward the nominal "
                                              "step, which the NLP does not integrate"):
        MultipleShooting(nominal, GaitConstraints(speed=10.0))


@dataclass(frozen=True)
class RateDamping(ControlLaw):
    """A user's law: tau = -c theta_dot on every motor (N m s/rad), ``c`` from the YAML."""

    kind = "rate_damping"
    keys = frozenset({"c"})

    rows: np.ndarray = None
    c: float = 0.0

    @classmethod
    def from_spec(cls, reader, doc, path, motors, coordinates):
        return cls(rows=coordinates, c=reader.number(doc.get("c", 0.0), path + ("c",),
                                                     minimum=0.0))

    def torque(self, q, v, t):
        return -self.c * (self.rows @ v)

    def jacobian(self, q, v, t):
        return np.zeros_like(self.rows), -self.c * self.rows, np.zeros(len(self.rows))


def test_a_law_kind_from_outside_the_library(tmp_path):
    """Registered like a guard kind, read from the graph, simulated and linearised exactly."""
    register_law(RateDamping)
    try:
        with pytest.raises(ValueError, match="already registered"):
            register_law(type("Other", (RateDamping,), {"kind": "pd"}))
        system = load_graph(graph_with_law(tmp_path, "running.yaml", "flight",
                                           {"type": "rate_damping", "c": 2.0}))
        assert isinstance(system.modes["flight"].law, RateDamping)
        gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
        pmap = PoincareMap(system)
        x, u = inside_efforts(gait)
        lin = linearize(pmap, x, u)
        # a steep map (|A| up to 1206): relative steps of 1e-6 and 1e-7 leave 8e-3 and 2e-3
        # of rounding (1e-11 integration over h), 1e-5 leaves 1.3e-4 (1.1e-7 of |A|)
        a_diff = central_columns(lambda y: pmap(y, u).x_next, x, range(len(x)), 1e-5)
        assert np.abs(lin.A - a_diff).max() <= 1e-6 * np.abs(a_diff).max()
    finally:
        unregister_law("rate_damping")
    with pytest.raises(SpecError, match="unknown control law type 'rate_damping'"):
        load_graph(tmp_path / "g.yaml")


# -- a law toward the gait's own step (reference: nominal) --------------------------------

def gait_with_law(tmp_path, graph: str, gait_file: str, mode: str, law: dict):
    """The shipped gait ``gait_file`` as a gait of gaits/GRAPH with ``law`` in ``mode``."""
    import json

    path = graph_with_law(tmp_path, graph, mode, law, "law.yaml")
    data = json.loads((ROOT / "gaits" / gait_file).read_text())
    data["graph"] = path.name
    (tmp_path / "law.json").write_text(json.dumps(data))
    return hybridkit.load_gait(tmp_path / "law.json")


NOMINAL_SWING = {"type": "pd", "reference": "nominal",
                 "motors": {"hip_motor": {"kp": 200, "kd": 20}}}


# The relative tolerance of the differences: 1e-6, but 1e-5 in the biped's stance, where the
# damping term's reference rate comes from the nominal step's dense output between its
# accepted steps: the map carries ~3e-9 of that interpolation (its residual on the orbit is
# 4e-9 with kd = 20, 3e-13 with kd = 0), so differences at a relative step h carry ~3e-9 / h
# (2e-3 at h = 1e-6 and 1e-7 on |A| = 257; 6e-4, 2.3e-6 of |A|, at h = 1e-5, used here).
@pytest.mark.parametrize("graph, mode, gait_file, motor, tolerance, a_step", [
    ("running.yaml", "flight", "running_level_table3.json", "hip_motor", 1e-6, 1e-6),
    ("running.yaml", "stance", "running_level_table3.json", "knee_2_motor", 1e-5, 1e-5),
    ("five_link_walker.yaml", "stance", "five_link_walker.json", "knee_2_motor", 1e-6, 1e-6)])
def test_a_law_toward_the_nominal_step_keeps_the_fixed_point(tmp_path, graph, mode, gait_file,
                                                             motor, tolerance, a_step):
    """On the orbit the law adds nothing: (x*, u*) is still a fixed point (to the
    integration's accuracy: 1e-10 in flight, 4e-9 in the biped's stance, within the 1e-8 of
    a periodic gait, PERIODIC_RESIDUAL); off it the law acts,
    and the exact (A, B) through it agree with central differences. In the biped's stance
    the take-off guard reads the torque (contact_release: N = 0), the law's: its crossing is
    located, and its gradient taken, with the law's torque at each state."""
    law = {"type": "pd", "reference": "nominal", "motors": {motor: {"kp": 200, "kd": 20}}}
    gait = gait_with_law(tmp_path, graph, gait_file, mode, law)
    plain = hybridkit.load_gait(ROOT / "gaits" / gait_file)
    pmap = PoincareMap(gait.system)
    assert np.abs(pmap(gait.x, gait.u).x_next - gait.x).max() < PERIODIC_RESIDUAL
    lin = linearize(pmap, gait.x, gait.u)
    lin_plain = linearize(PoincareMap(plain.system), plain.x, plain.u)
    assert np.abs(lin.A - lin_plain.A).max() > 1e-3                 # the law acts off it
    x, u = gait.x, gait.u
    inside = np.abs(u) < 0.999 * gait.system.control_efforts()      # unclipped columns
    # B by relative steps of 1e-5: at 1e-6 the rounding of the 1e-11 integration is 2.7e-6
    # on the biped's B (a control of 1.58 N m: h = 1.6e-6), at 1e-5 the differences agree
    # to 3e-8, at 1e-4 to 7e-7 (truncation); A (|A| up to 251) by 1e-6, where 1e-5
    # truncates by 6e-4
    a_diff = central_columns(lambda y: pmap(y, u).x_next, x, range(len(x)), a_step)
    b_diff = central_columns(lambda w: pmap(x, w).x_next, u, np.flatnonzero(inside), 1e-5)
    assert np.abs(lin.A - a_diff).max() <= tolerance * max(1.0, np.abs(a_diff).max())
    assert np.abs(lin.B[:, inside] - b_diff).max() <= tolerance * max(1.0, np.abs(b_diff).max())


def test_the_nominal_law_needs_its_gait(tmp_path):
    """Read from the graph alone the law has no step to follow, and says so; the gait NLP
    solves the law-free orbit (the law adds nothing on it) and refuses --robust, whose
    branches leave the orbit."""
    from hybridkit.gait.solve import solve_gait

    system = load_graph(graph_with_law(tmp_path, "running.yaml", "flight", NOMINAL_SWING))
    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
    with pytest.raises(SimulationError, match="runs only with a gait"):
        PoincareMap(system)(gait.x, gait.u)
    with pytest.raises(SimulationError, match="--robust is not supported"):
        solve_gait(system, GaitConstraints(speed=10.0, robust_perturb=0.05),
                   initial=(gait.x, gait.u), progress=lambda m: None)


@pytest.mark.parametrize("graph, mode, law, controls, gait_file", [
    ("running.yaml", "flight", BIPED_LAW, {"hip_motor": [1, 2]}, "running_level.json"),
    ("five_link_walker.yaml", "stance", WALKER_PHASE_LAW, {"knee_2_motor": [4, 7]},
     "five_link_walker.json")], ids=["biped-flight-time", "walker-stance-phase"])
def test_a_pd_laws_bezier_coefficients_as_controls(tmp_path, graph, mode, law, controls,
                                                   gait_file):
    """A pd law's coefficients declared as step-to-step controls (event-based updates): u
    gains one entry per coefficient after the torques, named by the system; d tau/d alpha is
    exact against differences of the torque, and B's columns for them against central
    differences of the map."""
    system = load_graph(graph_with_law(tmp_path, graph, mode, {**law, "controls": controls}))
    motor = next(iter(controls))
    assert system.law_parameters == tuple((mode, f"{motor}.bezier[{k}]")
                                          for k in controls[motor])
    gait = hybridkit.load_gait(ROOT / "gaits" / gait_file)
    x, u = inside_efforts(gait)
    u = np.concatenate((u, np.zeros(len(system.law_parameters))))
    pmap = PoincareMap(system)
    result = pmap(x, u)
    assert result.ok
    law = system.modes[mode].law
    segment = next(s for s in simulate_steps(system, x, [u]).segments if s.mode == mode)
    middle = len(segment.t) // 2                      # inside the phase: b_k(s) > 0
    q, v, t = segment.q[middle], segment.v[middle], segment.t[middle] - segment.t[0]
    exact = law.parameter_jacobian(q, v, t)
    differences = central_columns(lambda p: law.with_parameters(p).torque(q, v, t),
                                  np.zeros(2), range(2))
    assert np.abs(exact - differences).max() <= 1e-8 * np.abs(exact).max()
    assert np.abs(exact).max() > 0.0
    lin = linearize(pmap, x, u)
    columns = range(system.n_torque_controls, len(u))
    b_diff = central_columns(lambda w: pmap(x, w).x_next, u, columns)
    b_exact = lin.B[:, system.n_torque_controls:]
    assert np.abs(b_exact - b_diff).max() <= 1e-6 * max(1.0, np.abs(b_diff).max())
    assert np.abs(b_exact).max() > 0.0


def test_a_nominal_pd_reference_has_no_coefficients_to_offset(tmp_path):
    law = {**NOMINAL_SWING, "controls": {"knee_2_motor": [0]}}
    with pytest.raises(SpecError, match="a nominal reference has no coefficients to offset"):
        load_graph(graph_with_law(tmp_path, "running.yaml", "flight", law))


def test_states_between_a_law_modes_samples_follow_the_laws_flow():
    """states_at integrates a law mode's own flow between the recorded samples (the step's
    torques and coefficient offsets, the law's clock from the mode's entry): on the HZD
    walker's NLP gait (offsets up to 0.06 rad) it reaches each next sample to the
    integrator's tolerance, where holding a sample's applied torque misses it by far more."""
    from scipy.integrate import DOP853

    from hybridkit.simulation.dynamics import ModeDynamics
    from hybridkit.simulation.trajectory import gait_trajectory, states_at

    gait = hybridkit.load_gait(ROOT / "gaits" / "five_link_walker_hzd_mincot.json")
    stance = gait_trajectory(gait, 1).steps[0].segments[0]
    assert stance.mode == "stance" and np.abs(stance.law.offsets).max() > 0.05
    picks = np.linspace(5, len(stance.t) - 2, 4).astype(int)
    q, v = states_at(gait.system, stance, stance.t[picks + 1] - 1e-12)
    scale = np.abs(stance.v).max()
    assert np.abs(q - stance.q[picks + 1]).max() < 1e-8
    assert np.abs(v - stance.v[picks + 1]).max() < 1e-8 * scale
    dyn = ModeDynamics(gait.system, "stance")
    dyn.set_anchor(np.zeros(3))
    held = []
    for i in picks:
        solver = DOP853(dyn.flow(dyn.motor_matrix @ stance.motor_torque[i]), stance.t[i],
                        np.concatenate((stance.q[i], stance.v[i])), stance.t[i + 1],
                        rtol=1e-11, atol=1e-11)
        while solver.status == "running":
            solver.step()
        held.append(solver.y[dyn.nq:])
    assert np.abs(np.array(held) - stance.v[picks + 1]).max() > 1e-5 * scale


def test_a_law_modes_clock_runs_from_the_modes_entry_between_samples():
    """A time-indexed law (the swing-thigh servo toward the Table 3 gait's own step) in the
    second step's stance, entered 0.249 s into the run: states_at reaches each next sample
    to the integrator's tolerance, which it misses by over 1 rad/s with the law's clock
    started at the run's t = 0."""
    from dataclasses import replace

    from hybridkit.simulation.trajectory import gait_trajectory, states_at

    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level_swing_pd.json")
    stance = gait_trajectory(gait, 2).steps[1].segments[0]
    assert stance.mode == "stance" and stance.law.start > 0.2
    picks = np.arange(2, len(stance.t) - 1, 8)
    times = stance.t[picks + 1] - 1e-12
    _, v = states_at(gait.system, stance, times)
    assert np.abs(v - stance.v[picks + 1]).max() < 1e-7
    wrong = replace(stance, law=replace(stance.law, start=0.0))
    _, v_wrong = states_at(gait.system, wrong, times)
    assert np.abs(v_wrong - stance.v[picks + 1]).max() > 1.0


def test_the_friction_ratios_contact_forces_are_the_laws():
    """The friction ratio's dense contact forces in a law mode (the HZD walker's NLP gait)
    are the law's: at 1 ms points of the stance they equal the ground reaction at
    states_at's states under the law's torques."""
    from hybridkit.gait.metrics import contact_force_pieces
    from hybridkit.simulation.dynamics import ModeDynamics
    from hybridkit.simulation.trajectory import gait_trajectory, states_at

    gait = hybridkit.load_gait(ROOT / "gaits" / "five_link_walker_hzd_mincot.json")
    stance = gait_trajectory(gait, 1).steps[0].segments[0]
    dyn = ModeDynamics(gait.system, "stance")
    dyn.set_anchor(np.zeros(3))                        # the section's stance foot
    pieces = contact_force_pieces(dyn, stance, 400)
    for force, times in pieces[3:6]:
        t = times[len(times) // 2]
        q, v = states_at(gait.system, stance, [t])
        i = int(np.searchsorted(stance.t, t, side="right")) - 1
        tau = dyn.law_torques(stance.law.step_torque[i], q[0], v[0], t - stance.law.start)[0]
        expected = dyn.contact_force(q[0], v[0], dyn.motor_matrix @ tau)
        assert np.abs(force(t) - expected).max() < 1e-6 * np.abs(expected).max()
