"""LeanDOP853 is scipy's DOP853 step for step, to the last bit."""

import numpy as np
import pytest
from scipy.integrate import DOP853

from hybridkit.dynamics import ModeDynamics
from hybridkit.integrator import LeanDOP853

from .test_physics import flight_state


def van_der_pol(_t, y, mu=30.0):
    """Stiff enough that the controller rejects steps."""
    return np.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


def trace(solver_class, fun, y0, t_bound, **options):
    """(t, y, dense output at mid-step) of every step, and the final status."""
    solver = solver_class(fun, 0.0, y0, t_bound, **options)
    steps = []
    while solver.status == "running":
        solver.step()
        dense = solver.dense_output()
        steps.append((solver.t, solver.y.copy(), dense(0.5 * (solver.t_old + solver.t))))
    return steps, solver.status


@pytest.mark.parametrize("options", [dict(rtol=1e-11, atol=1e-11),
                                     dict(rtol=1e-6, atol=1e-9, first_step=0.5),  # rejections
                                     dict(rtol=1e-8, atol=1e-8, max_step=0.05)])
def test_same_steps_as_scipy(options):
    ours, status = trace(LeanDOP853, van_der_pol, np.array([2.0, 0.0]), 3.0, **options)
    theirs, status_scipy = trace(DOP853, van_der_pol, np.array([2.0, 0.0]), 3.0, **options)
    assert status == status_scipy == "finished"
    assert len(ours) == len(theirs) > 10
    for (t, y, mid), (t_s, y_s, mid_s) in zip(ours, theirs):
        assert t == t_s and np.array_equal(y, y_s) and np.array_equal(mid, mid_s)


def test_same_steps_on_the_robot(running):
    dyn = ModeDynamics(running, "flight")
    flow = dyn.flow(dyn.motor_matrix @ np.array([20.0, -10.0, 5.0]))
    y0 = flight_state(running.robot)
    ours, _ = trace(LeanDOP853, flow, y0, 0.2, rtol=1e-11, atol=1e-11)
    theirs, _ = trace(DOP853, flow, y0, 0.2, rtol=1e-11, atol=1e-11)
    assert len(ours) == len(theirs)
    assert all(t == t_s and np.array_equal(y, y_s) for (t, y, _), (t_s, y_s, _) in zip(ours, theirs))
