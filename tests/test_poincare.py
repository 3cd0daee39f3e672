"""The active Poincare map P(x, u): metrics and its finite-difference linearisation."""

import numpy as np
import pytest

from hybridkit.map.poincare import PoincareMap

from .test_physics import U_STEP, X_STEP


@pytest.fixture(scope="module")
def pmap(running):
    return PoincareMap(running)


def test_step_metrics(running, pmap):
    r = pmap(X_STEP, U_STEP)
    assert r.ok and r.x_next.shape == (8,)
    assert set(r.durations) == {"stance", "flight"} and min(r.durations.values()) > 0
    touchdown = r.transitions[-1]
    foot = pmap.simulator.position("foot_2", touchdown.q_before)
    assert np.allclose(r.step_vector, foot, atol=1e-12)         # from the origin to foot D
    assert r.cot == pytest.approx(r.work / (80.0 * 9.81 * np.linalg.norm(foot)), rel=1e-12)
    assert r.speed == pytest.approx(pmap.speed(X_STEP), rel=1e-12)
    q0, _ = pmap.section_map.to_full(X_STEP)
    assert r.leg_length == pytest.approx(np.linalg.norm(pmap.simulator.position("hip", q0)))
    assert r.work > 0 and r.min_margin["foot_2"] > 0


def test_work_against_quadrature(running, pmap):
    """W (eq. 14), integrated with the flow, equals sum_i |u_i| integral |theta_dot_i| dt
    evaluated by the trapezoid rule on a fine re-integration of each phase."""
    from hybridkit.simulation.dynamics import ModeDynamics
    from hybridkit.simulation.simulate import Simulator

    from .test_physics import flow
    run = Simulator(running).run(X_STEP, U_STEP, record=True)
    rows = running.motor_matrix().T
    work = 0.0
    for seg, u in zip(run.segments, (U_STEP[:3], U_STEP[3:])):
        dyn = ModeDynamics(running, seg.mode)
        if dyn.contact_frame is not None:
            dyn.set_anchor(np.zeros(3))
        y0 = np.r_[seg.q[0], seg.v[0]]
        _, ys = flow(dyn, y0, dyn.motor_torque(u), seg.t[-1] - seg.t[0], n=20001)
        rate = np.abs(u * (ys[:, 6:] @ rows.T)).sum(axis=1)
        work += np.trapezoid(rate, dx=(seg.t[-1] - seg.t[0]) / 20000)
    assert pmap(X_STEP, U_STEP).work == pytest.approx(work, rel=1e-6)


def test_linearisation_is_second_order(pmap):
    """||P(x + h d, u + h e) - P(x, u) - h (A d + B e)|| shrinks like h^2."""
    r0 = pmap(X_STEP, U_STEP)
    a, b = pmap.jacobian_fd(X_STEP, U_STEP)
    assert a.shape == (8, 8) and b.shape == (8, 6)
    rng = np.random.default_rng(0)
    d, e = rng.normal(size=8), rng.normal(size=6)
    d, e = d / np.linalg.norm(d), e / np.linalg.norm(e)
    errors = []
    for h in (2e-3, 1e-3, 5e-4):
        r = pmap(X_STEP + h * d, U_STEP + 10 * h * e)
        errors.append(np.linalg.norm(r.x_next - r0.x_next - h * (a @ d + 10 * b @ e)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.5)), (errors, ratios)


def test_failed_step_has_no_successor(pmap):
    r = pmap(np.r_[0.229, -1.014, 0.0, 0.0, X_STEP[4:]], U_STEP)
    assert not r.ok and r.x_next is None and "foot_2" in r.message


def test_section_tangent_matches_finite_differences(pmap):
    tangent = pmap.section_map.tangent(X_STEP)
    h = 1e-6
    fd = np.column_stack([
        (np.concatenate(pmap.section_map.to_full(X_STEP + h * e))
         - np.concatenate(pmap.section_map.to_full(X_STEP - h * e))) / (2 * h) for e in np.eye(8)])
    assert np.linalg.norm(tangent - fd) <= 1e-8 * np.linalg.norm(fd)


@pytest.mark.parametrize("phases", ["constant", "piecewise"])
def test_exact_jacobian_matches_finite_differences(running, phases):
    """Sensitivity equations + saltation vs central differences (issue 3: 1e-6 in norm)."""
    from hybridkit.map.linearize import linearize
    from hybridkit.model.graph import ControlPhase
    system, u = running, U_STEP
    if phases == "piecewise":
        system = running.with_phases((ControlPhase("stance", 3, 0.02), ControlPhase("flight", 2, 0.04)))
        u = np.r_[np.tile(U_STEP[:3], 3), np.tile(U_STEP[3:], 2)] + np.linspace(-3, 3, 15)
    pm = PoincareMap(system)
    exact = linearize(pm, X_STEP, u)
    a, b = pm.jacobian_fd(X_STEP, u)
    assert np.linalg.norm(exact.A - a) <= 1e-6 * np.linalg.norm(a)
    assert np.linalg.norm(exact.B - b) <= 1e-6 * np.linalg.norm(b)
