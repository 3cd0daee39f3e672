"""Physical invariants of the mode dynamics, the impact map and the guards."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import DOP853

from hybridkit.simulation.dynamics import ModeDynamics, frame_velocity, impact
from hybridkit.simulation.simulate import Simulator, StepRecord

from .test_reference import paper_to_pin

L1, L2 = 0.45, 0.5
# A touchdown state and torques that run one full step (found by random search).
X_STEP = np.array([0.229, -1.014, -0.46, -1.493, -5.307, -2.382, -0.027, 3.513])
U_STEP = np.array([13.7, 17.6, -20.7, 9.5, -38.0, 26.5])


def flow(dyn, y0, tau, duration, n=21, rtol=1e-12):
    """Samples of one mode's flow on a uniform grid (no guards)."""
    solver = DOP853(lambda t, y: dyn.rhs(y, tau), 0.0, y0, duration, rtol=rtol, atol=rtol)
    ts, ys = [0.0], [y0.copy()]
    grid = np.linspace(0, duration, n)[1:]
    while solver.status == "running":
        t_old = solver.t
        solver.step()
        dense = solver.dense_output()
        for t in grid[(grid > t_old) & (grid <= solver.t)]:
            ts.append(t)
            ys.append(dense(t))
    return np.array(ts), np.array(ys)


def flight_state(robot):
    qp = [-0.2, -0.9, 0.5, -0.3, 0.0, 1.2]
    vp = [2.0, -3.0, 4.0, 1.0, 9.0, 0.5]
    return np.r_[paper_to_pin(robot, qp), paper_to_pin(robot, vp)]


def test_foot_kinematics_match_paper_eqs_7_8(running):
    robot = running.robot
    sim = Simulator(running)
    rng = np.random.default_rng(7)
    for _ in range(20):
        qp = rng.uniform(-1.5, 1.5, 6)
        q = paper_to_pin(robot, qp)
        q1, q2, q3, q4, xh, yh = qp
        swing = [xh + L1 * np.sin(q3) + L2 * np.sin(q3 + q4), yh - L1 * np.cos(q3) - L2 * np.cos(q3 + q4)]
        stance = [xh + L1 * np.sin(q1) + L2 * np.sin(q1 + q2), yh - L1 * np.cos(q1) - L2 * np.cos(q1 + q2)]
        assert np.allclose(sim.position("foot_2", q), swing, atol=1e-14)
        assert np.allclose(sim.position("foot_1", q), stance, atol=1e-14)
        assert np.allclose(sim.position("hip", q), [xh, yh], atol=1e-14)


def test_aba_equals_inverse_of_crba(running):
    model = running.robot.model
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, tau = rng.normal(size=(3, model.nv))
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        a = pin.aba(model, data, q, v, tau)
        nle = pin.rnea(model, data, q, v, np.zeros(model.nv))
        assert np.allclose(m @ a + nle, tau, rtol=1e-12, atol=1e-10)


def test_flight_zero_torque_invariants(running):
    """Ballistic COM, conserved horizontal momentum, angular momentum about the COM, energy."""
    dyn = ModeDynamics(running, "flight")
    y0 = flight_state(running.robot)
    nq = dyn.nq
    ts, ys = flow(dyn, y0, np.zeros(dyn.model.nv), 0.2)
    mass = running.robot.total_mass
    com0, vcom0 = dyn.centre_of_mass(y0[:nq], y0[nq:])
    e0 = dyn.energy(y0[:nq], y0[nq:])
    l0 = dyn.angular_momentum(y0[:nq], y0[nq:], com0)
    for t, y in zip(ts, ys):
        q, v = y[:nq], y[nq:]
        com, vcom = dyn.centre_of_mass(q, v)
        parabola = com0 + vcom0 * t + 0.5 * np.array([0.0, -running.gravity]) * t ** 2
        assert np.allclose(com, parabola, atol=1e-9)
        assert abs(mass * vcom[0] - mass * vcom0[0]) <= 1e-9 * mass * abs(vcom0[0])
        assert abs(dyn.angular_momentum(q, v, com) - l0) <= 1e-9 * max(1.0, abs(l0))
        assert abs(dyn.energy(q, v) - e0) <= 1e-8 * abs(e0)


def test_stance_zero_torque_energy_and_pinned_foot(running):
    """Over a whole stance phase (until take-off) energy is conserved and the foot stays put."""
    sim = Simulator(running)
    q, v = sim.section_map.to_full(X_STEP)
    segments = []
    out = sim.phase("stance", q, v, 0.0, np.zeros(running.n_controls), StepRecord(), segments)
    assert out.status.ok and out.transition.target == "flight"
    seg = segments[0]
    assert len(seg.t) > 5 and seg.t[-1] > 0.02
    dyn = sim.dynamics["stance"]
    e0 = dyn.energy(seg.q[0], seg.v[0])
    for qq, vv in zip(seg.q, seg.v):
        assert abs(dyn.energy(qq, vv) - e0) <= 1e-8 * abs(e0)
        assert np.linalg.norm(sim.position("foot_1", qq)) <= 1e-9


def test_impact_invariants(running):
    """Angular momentum about the touching foot conserved, foot at rest, kinetic energy lost."""
    robot = running.robot
    dyn = ModeDynamics(running, "flight")
    model, data = dyn.model, dyn.data
    fid = robot.frame_id("foot_2")
    sim = Simulator(running)
    rng = np.random.default_rng(11)
    for _ in range(10):
        y = flight_state(robot)
        y[6:] += rng.normal(scale=2.0, size=6)
        q, v = y[:6], y[6:]
        v_after, impulse = impact(model, data, fid, q, v)
        foot = sim.position("foot_2", q)
        l_before = dyn.angular_momentum(q, v, foot)
        l_after = dyn.angular_momentum(q, v_after, foot)
        assert abs(l_after - l_before) <= 1e-10 * max(1.0, abs(l_before))
        assert np.linalg.norm(frame_velocity(model, data, fid, q, v_after)) <= 1e-12
        ke = [pin.computeKineticEnergy(model, data, q, w) for w in (v, v_after)]
        assert ke[1] <= ke[0] + 1e-12
        # impulse = the ground's, so total momentum changes by it
        m = robot.total_mass
        _, vc0 = dyn.centre_of_mass(q, v)
        _, vc1 = dyn.centre_of_mass(q, v_after)
        assert np.allclose(m * (vc1 - vc0), impulse, atol=1e-10)


def _reference_event_time(dyn, y0, tau, guard, t_max):
    """Event time by tolerance-1e-13 integration and bisection on the guard function."""
    solver = DOP853(lambda t, y: dyn.rhs(y, tau), 0.0, y0, t_max, rtol=1e-13, atol=1e-13)
    g_old = guard(y0)
    while solver.status == "running":
        t_old = solver.t
        solver.step()
        if guard(solver.y) <= 0 < g_old:
            dense = solver.dense_output()
            lo, hi = t_old, solver.t
            while hi - lo > 1e-15:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if guard(dense(mid)) > 0 else (lo, mid)
            return hi
        g_old = guard(solver.y)
    raise AssertionError("no event")


def test_takeoff_time_against_reference(running):
    sim = Simulator(running)
    q, v = sim.section_map.to_full(X_STEP)
    u = U_STEP
    out = sim.phase("stance", q, v, 0.0, u, StepRecord(), None)
    dyn = ModeDynamics(running, "stance")
    dyn.set_anchor(np.zeros(3))
    tau = dyn.motor_torque(u[:3])
    t_ref = _reference_event_time(dyn, np.r_[q, v], tau,
                                  lambda y: dyn.normal_force(y[:6], y[6:], tau), 0.6)
    assert abs(out.t - t_ref) <= 1e-10
    assert abs(dyn.normal_force(out.q, out.v, tau)) <= 1e-6


@pytest.mark.parametrize("slope_deg", [-5.0, 0.0, 5.0])
def test_touchdown_on_terrain_line(running, slope_deg):
    system = running.with_slope(slope_deg)
    sim = Simulator(system)
    q, v = sim.section_map.to_full(X_STEP)
    stance = sim.phase("stance", q, v, 0.0, U_STEP, StepRecord(), None)
    assert stance.status.ok
    flight = sim.phase("flight", stance.q, stance.v, stance.t, U_STEP, StepRecord(), None)
    assert flight.status.ok, flight.message
    foot = sim.position("foot_2", flight.q)
    assert abs(foot[1] - foot[0] * np.tan(np.deg2rad(slope_deg))) <= 1e-10
    dyn = ModeDynamics(system, "flight")
    tau = dyn.motor_torque(U_STEP[3:])
    t_ref = _reference_event_time(dyn, np.r_[stance.q, stance.v], tau,
                                  lambda y: sim.height("foot_2", y[:6]), 1.5)
    assert abs(flight.t - stance.t - t_ref) <= 1e-10
    # moving down at the crossing
    vel = frame_velocity(dyn.model, dyn.data, system.robot.frame_id("foot_2"), flight.q, flight.v)
    assert system.terrain.normal @ vel[[0, 2]] < 0


def test_full_step_relabels_and_returns_to_section(running):
    sim = Simulator(running)
    run = sim.run(X_STEP, U_STEP, steps=1)
    assert run.ok, run.message
    assert [t.source for t in run.transitions] == ["stance", "flight"]
    td = run.transitions[-1]
    assert td.impulse is not None and running.terrain.normal @ td.impulse > 0
    # relabelled: the new stance leg is the old swing leg
    robot = running.robot
    i1, i3 = robot.coordinate("hip_1"), robot.coordinate("hip_2")
    assert td.q_after[i1] == td.q_before[i3] and td.q_after[i3] == td.q_before[i1]
    assert np.allclose(sim.position("foot_1", td.q_after), sim.position("foot_2", td.q_before))
    assert len(run.sections) == 2 and np.all(np.isfinite(run.sections[1]))
