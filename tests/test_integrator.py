"""LeanDOP853 is scipy's DOP853 step for step, to the last bit (dense output included)."""

import numpy as np
import pytest
from scipy.integrate import DOP853

from hybridkit.model.section import SectionMap
from hybridkit.simulation.dynamics import ModeDynamics, frame_position
from hybridkit.simulation.integrator import LeanDOP853

from .test_physics import flight_state


def van_der_pol(_t, y, mu=30.0):
    """Stiff enough that the controller rejects steps."""
    return np.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


def trace(solver_class, fun, y0, t_bound, **options):
    """(t, y, dense output at four points of the step) of every step, and the final status."""
    solver = solver_class(fun, 0.0, y0, t_bound, **options)
    steps = []
    while solver.status == "running":
        solver.step()
        dense = solver.dense_output()
        points = solver.t_old + np.array([0.0, 0.3, 0.5, 1.0]) * (solver.t - solver.t_old)
        steps.append((solver.t, solver.y.copy(), np.array([dense(s) for s in points])))
    return steps, solver.status


def same_trace(ours, theirs):
    return len(ours) == len(theirs) and all(
        t == t_s and np.array_equal(y, y_s) and np.array_equal(mid, mid_s)
        for (t, y, mid), (t_s, y_s, mid_s) in zip(ours, theirs))


@pytest.mark.parametrize("options", [dict(rtol=1e-11, atol=1e-11),
                                     dict(rtol=1e-6, atol=1e-9, first_step=0.5),  # rejections
                                     dict(rtol=1e-8, atol=1e-8, max_step=0.05)])
def test_same_steps_as_scipy(options):
    ours, status = trace(LeanDOP853, van_der_pol, np.array([2.0, 0.0]), 3.0, **options)
    theirs, status_scipy = trace(DOP853, van_der_pol, np.array([2.0, 0.0]), 3.0, **options)
    assert status == status_scipy == "finished"
    assert len(ours) == len(theirs) > 10
    assert same_trace(ours, theirs)


def test_same_steps_on_the_robot(running):
    dyn = ModeDynamics(running, "flight")
    flow = dyn.flow(dyn.motor_matrix @ np.array([20.0, -10.0, 5.0]))
    y0 = flight_state(running.robot)
    ours, _ = trace(LeanDOP853, flow, y0, 0.2, rtol=1e-11, atol=1e-11)
    theirs, _ = trace(DOP853, flow, y0, 0.2, rtol=1e-11, atol=1e-11)
    assert same_trace(ours, theirs)


def stance_state(running):
    """A section state of the stance mode (stance foot pinned where it is)."""
    section = SectionMap(running)
    q, v = section.to_full(np.array([-0.3, -0.2, 0.4, -0.9, 6.0, -1.0, 3.0, 2.0]))
    return np.r_[q, v]


@pytest.mark.parametrize("mode", ["stance", "flight"])
def test_in_place_right_hand_side_on_the_robot(running, mode):
    """The in-place flow (the simulator's) gives scipy's steps, states and dense output."""
    dyn = ModeDynamics(running, mode)
    y0 = stance_state(running) if mode == "stance" else flight_state(running.robot)
    if dyn.contact_frame is not None:
        dyn.set_anchor(frame_position(dyn.model, dyn.data,
                                      running.robot.frame_id(dyn.contact_frame), y0[:dyn.nq]))
    tau = dyn.motor_matrix @ np.array([20.0, -10.0, 5.0])
    ours, _ = trace(LeanDOP853, dyn.flow(tau, in_place=True), y0, 0.05, rtol=1e-11,
                    atol=1e-11, in_place=True)
    theirs, _ = trace(DOP853, dyn.flow(tau), y0, 0.05, rtol=1e-11, atol=1e-11)
    assert len(ours) > 5 and same_trace(ours, theirs)


def test_last_stage_is_at_the_new_state(running):
    """After a step the flow's workspace holds the new state: N from it equals N solved anew
    (the simulator's take-off guard reads it there)."""
    dyn = ModeDynamics(running, "stance")
    y0 = stance_state(running)
    dyn.set_anchor(frame_position(dyn.model, dyn.data, running.robot.frame_id("foot_1"),
                                  y0[:dyn.nq]))
    tau = dyn.motor_matrix @ np.array([20.0, -10.0, 5.0])
    solver = LeanDOP853(dyn.flow(tau, in_place=True), 0.0, y0, 0.05, rtol=1e-11, atol=1e-11,
                        in_place=True)
    for _ in range(5):
        solver.step()
        after_step = dyn.last_normal_force()
        assert after_step == dyn.normal_force(solver.y[:dyn.nq], solver.y[dyn.nq:], tau)


def test_dense_component_equals_the_vector():
    solver = LeanDOP853(van_der_pol, 0.0, np.array([2.0, 0.0]), 3.0, rtol=1e-6, atol=1e-9)
    for _ in range(20):
        solver.step()
        dense = solver.dense_output()
        for s in np.linspace(solver.t_old, solver.t, 7):
            y = dense(s)
            assert [dense.component(s, i) for i in range(2)] == y.tolist()


def test_same_interface_as_scipy():
    """Failure on too small steps, finished at t_bound, errors of scipy's solver."""
    def blow_up(_t, y):
        return np.array([y[0] ** 2])
    ours = LeanDOP853(blow_up, 0.0, np.array([1.0]), 2.0, rtol=1e-8, atol=1e-8)
    theirs = DOP853(blow_up, 0.0, np.array([1.0]), 2.0, rtol=1e-8, atol=1e-8)
    while theirs.status == "running":
        message = theirs.step()
        assert ours.step() == message and ours.status == theirs.status and ours.t == theirs.t
    assert ours.status == "failed"
    with pytest.raises(RuntimeError):
        ours.step()
    with pytest.raises(RuntimeError):
        LeanDOP853(blow_up, 0.0, np.array([1.0]), 2.0).dense_output()
