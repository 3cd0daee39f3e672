"""Agreement with the independent Lagrangian derivation (tests/data/kneed_biped_reference.json).

Tolerances of DESIGN.md section 1: relative error 1e-9, flows 1e-7.
"""

import numpy as np
import pinocchio as pin
import pytest

from hybridkit.simulation.dynamics import ModeDynamics, impact
from hybridkit.simulation.simulate import Simulator, StepRecord

from .conftest import rel_err

JOINTS = ("hip_1", "knee_1", "hip_2", "knee_2")


def paper_to_pin(robot, qp):
    """Paper order [q1..q4, xH, yH] -> Pinocchio q."""
    q = np.zeros(robot.nq)
    for value, joint in zip(qp, JOINTS + ("hip_x", "hip_z")):
        q[robot.coordinate(joint)] = value
    return q


def pin_order(robot, with_base=True):
    return [robot.coordinate(j) for j in JOINTS + (("hip_x", "hip_z") if with_base else ())]


def full_stance_state(system, x):
    from hybridkit.model.section import SectionMap
    return SectionMap(system).to_full(x)


def test_mass_matrix_flight(running, reference):
    robot = running.robot
    data = robot.model.createData()
    order = pin_order(robot)
    for case in reference["mass_matrix_flight"]:
        m = pin.crba(robot.model, data, paper_to_pin(robot, case["q"]))
        m = np.triu(m) + np.triu(m, 1).T
        assert rel_err(m[np.ix_(order, order)], case["D"]) <= 1e-9


def test_mass_matrix_stance(running, reference):
    """D_s = T^T D_f T with T the Jacobian of the flight coordinates wrt the stance angles."""
    robot = running.robot
    data = robot.model.createData()
    from hybridkit.model.section import SectionMap
    section = SectionMap(running)
    for case in reference["mass_matrix_stance"]:
        q, _ = section.to_full(np.r_[case["q"], np.zeros(4)])
        m = pin.crba(robot.model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        # columns: d q_full / d q_stance with the foot pinned
        t = np.zeros((robot.nv, 4))
        for k in range(4):
            x = np.zeros(8)
            x[4 + k] = 1.0
            _, t[:, k] = section.to_full(np.r_[case["q"], x[4:]])
        assert rel_err(t.T @ m @ t, case["D"]) <= 1e-9


@pytest.mark.parametrize("index", range(3))
def test_stance_acceleration(running, reference, index):
    case = reference["stance_acceleration"][index]
    dyn = ModeDynamics(running, "stance")
    q, v = full_stance_state(running, case["x"])
    dyn.set_anchor(np.zeros(3))
    a = dyn.acceleration(q, v, dyn.motor_torque(np.array(case["u"])))
    assert rel_err(a[pin_order(running.robot, False)], case["ddq"]) <= 1e-9


@pytest.mark.parametrize("index", range(3))
def test_flight_acceleration(running, reference, index):
    case = reference["flight_acceleration"][index]
    robot = running.robot
    dyn = ModeDynamics(running, "flight")
    q = paper_to_pin(robot, case["x"][:6])
    v = paper_to_pin(robot, case["x"][6:])
    a = dyn.acceleration(q, v, dyn.motor_torque(np.array(case["u"])))
    assert rel_err(a[pin_order(robot)], case["ddq"]) <= 1e-9


@pytest.mark.parametrize("index", range(3))
def test_ground_reaction(running, reference, index):
    case = reference["ground_reaction"][index]
    system = running.with_slope(case["slope_deg"])
    dyn = ModeDynamics(system, "stance")
    q, v = full_stance_state(system, case["x"])
    dyn.set_anchor(np.zeros(3))
    tau = dyn.motor_torque(np.array(case["u"]))
    assert rel_err(dyn.contact_force(q, v, tau), case["force_world"]) <= 1e-9
    assert abs(dyn.normal_force(q, v, tau) - case["normal"]) <= 1e-9 * abs(case["normal"])


@pytest.mark.parametrize("index", range(2))
def test_impact_with_relabelling(running, reference, index):
    case = reference["impact"][index]
    robot = running.robot
    sim = Simulator(running)
    q = paper_to_pin(robot, case["x_flight_before"][:6])
    v = paper_to_pin(robot, case["x_flight_before"][6:])
    transition = running.modes["flight"].transitions[0]
    from hybridkit.results import Status
    from hybridkit.simulation.simulate import _Outcome
    status, _, q_after, v_after = sim.apply_transition(
        "flight", _Outcome(Status.OK, "", q, v, 0.0, transition), StepRecord())
    assert status.ok
    x_after = sim.section_map.from_full(q_after, v_after)
    assert rel_err(x_after, case["x_stance_after_relabelled"]) <= 1e-9
    _, impulse = impact(robot.model, robot.model.createData(), robot.frame_id("foot_2"), q, v)
    assert rel_err(impulse, case["impulse_on_foot_D"]) <= 1e-9


def _flow(system, mode, q, v, u, duration):
    """Integrate one mode for a fixed duration (no guards) at tight tolerance."""
    from scipy.integrate import DOP853
    dyn = ModeDynamics(system, mode)
    if dyn.contact_frame is not None:
        dyn.set_anchor(np.zeros(3))
    tau = dyn.motor_torque(np.asarray(u, float))
    solver = DOP853(lambda t, y: dyn.rhs(y, tau), 0.0, np.r_[q, v], duration, rtol=1e-12, atol=1e-12)
    while solver.status == "running":
        solver.step()
    return solver.y


def test_stance_flow(running, reference):
    case = reference["stance_flow"][0]
    q, v = full_stance_state(running, case["x0"])
    y = _flow(running, "stance", q, v, case["u"], case["duration"])
    nq = running.robot.nq
    order = pin_order(running.robot, False)
    assert rel_err(np.r_[y[:nq][order], y[nq:][order]], case["x_end"]) <= 1e-7


def test_flight_flow(running, reference):
    case = reference["flight_flow"][0]
    robot = running.robot
    q = paper_to_pin(robot, case["x0"][:6])
    v = paper_to_pin(robot, case["x0"][6:])
    y = _flow(running, "flight", q, v, case["u"], case["duration"])
    order = pin_order(robot)
    assert rel_err(np.r_[y[:6][order], y[6:][order]], case["x_end"]) <= 1e-7
