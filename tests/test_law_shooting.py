"""The gait NLP with a control law in the loop (issue 30 item 3): a law's phase flow
(hybridkit.simulation.law_phase_flow) and the multiple-shooting rows through it, with the
law's declared parameters (HZD: Bezier coefficients) among the unknowns, against central
differences; the shipped HZD walker gait as a point of its own NLP."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hybridkit
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting
from hybridkit.map.poincare import PoincareMap
from hybridkit.simulation.law_phase_flow import law_phase_flow

from hybridkit import load_graph
from hybridkit.cli import main
from hybridkit.control.closed_loop import settled_for_good
from hybridkit.controllers import load_controller
from hybridkit.laws import register_law, unregister_law
from hybridkit.map.linearize import linearize
from hybridkit.results import RunStatus

from .differences import central_columns
from .test_laws import RateDamping, graph_with_law

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "five_link_walker_hzd.json"


@pytest.fixture(scope="module")
def gait():
    return hybridkit.load_gait(GAIT)


@pytest.fixture(scope="module")
def pmap(gait):
    return PoincareMap(gait.system)


def _stance(gait, pmap):
    """The stance's dynamics, start state, torques, interval and duration of the gait's step."""
    system = gait.system
    dyn = pmap.simulator.dynamics["stance"]
    dyn.set_anchor(np.zeros(3))
    q, v = pmap.section_map.to_full(gait.x)
    torques, dt = system.phase_torques("stance", gait.u)
    return dyn, np.concatenate((q, v)), torques, dt, pmap(gait.x, gait.u).durations["stance"]


def test_the_law_flow_work_is_the_simulators(gait, pmap):
    """Over the whole stance the flow ends where the event-driven simulator's step meets its
    touchdown, and its work W = integral |tau theta_dot| is the step's work as the simulator
    integrates it (Gauss-Legendre on its own steps, not split where the power changes
    sign)."""
    dyn, y0, torques, dt, duration = _stance(gait, pmap)
    dyn.set_law_parameters(gait.u[gait.system.law_slice("stance")])
    flow = law_phase_flow(dyn, y0, torques, dt, duration)
    step = pmap(gait.x, gait.u)
    touchdown = step.transitions[0]
    assert np.abs(flow.y - np.concatenate((touchdown.q_before, touchdown.v_before))).max() < 1e-8
    assert abs(flow.work.sum() - step.work) < 1e-4 * step.work and flow.work.min() > 0.0


def test_the_law_flow_derivatives_agree_with_central_differences(gait, pmap):
    """End state, a sample, the work and the torque integral of a third of the stance, in
    z = (y0, u, p, T): exact against central differences (step 1e-5; states 4e-7 relative
    there, 3e-8 at 1e-6). The work's differences carry the quadrature's rounding over h
    (1e-10 / h), so its step is larger: 1e-4 (1e-3 leaves h^2 truncation of 3e-3 in q)."""
    dyn, y0, torques, dt, duration = _stance(gait, pmap)
    law_sl = gait.system.law_slice("stance")
    ny, nu, n_p = len(y0), torques.size, law_sl.stop - law_sl.start
    z0 = np.concatenate((y0, torques.ravel(), gait.u[law_sl], [duration / 3]))

    def flow_at(z):
        dyn.set_law_parameters(z[ny + nu:ny + nu + n_p])
        return law_phase_flow(dyn, z[:ny], z[ny:ny + nu].reshape(torques.shape), dt, z[-1],
                              fractions=(0.5,))

    def values(z):
        f = flow_at(z)
        return np.concatenate((f.y, f.samples[0][0], f.work.ravel(), f.torque_squares.ravel()))
    flow = flow_at(z0)
    exact = np.vstack((flow.dy, flow.samples[0][1], flow.dwork.reshape(-1, z0.size),
                       flow.dtorque_squares.reshape(-1, z0.size)))
    columns = [2, ny + 5, ny, ny + nu + 3, z0.size - 1]        # q, v, u, p, T
    states, work, squares = slice(0, 2 * ny), slice(2 * ny, 2 * ny + 4), slice(2 * ny + 4, None)
    fine, coarse = (central_columns(values, z0, columns, step) for step in (1e-5, 1e-4))
    for differences, rows, tolerance in ((fine, states, 1e-6), (coarse, work, 1e-5),
                                         (fine, squares, 1e-6)):
        scale = np.abs(exact[rows][:, columns]).max()
        assert np.abs(differences[rows] - exact[rows][:, columns]).max() < tolerance * scale


@pytest.fixture(scope="module")
def shooting(pmap):
    """The NLP of the HZD walker's graph under the five-link walker's gait problem (the
    torso within +-0.2 rad, a 0.3 m step, 0.05 rad from every stop) and a friction cone."""
    return MultipleShooting(pmap, GaitConstraints(
        speed=0.7, joint_bounds=(("stance", "torso", -0.2, 0.2),), min_step_length=0.3,
        stop_margin=0.05, friction=0.8))


def test_the_hzd_gait_is_a_point_of_its_nlp(gait, shooting):
    """The shipped gait (found by Newton's method with the law in the loop) is periodic in the
    NLP's own rows, meets the walker's gait problem, and its COT is the simulator's to 1e-4
    (measured 2e-5: the NLP's quadrature splits the integrator's steps where a motor's power
    changes sign, the simulator's does not)."""
    z = shooting.initial_guess(gait.x, gait.u)
    out = shooting.evaluate(z)
    assert np.abs(out["g_eq"]).max() < 1e-9
    assert out["g_in"].min() > -1e-9
    assert abs(out["f"] - gait.data["metrics"]["cot"]) < 1e-4 * out["f"]
    assert any("the work under the control law" in label for label in out["in_labels"])


def test_the_nlp_rows_through_the_law_agree_with_central_differences(gait, shooting):
    """The objective and every row (periodicity, the guard, heights, normal force and
    friction at the samples, stops, the torso bound, work slacks) in a torque, a Bezier
    coefficient, the stance's duration and a section state: exact against central differences
    at step 1e-5 (measured 1e-7 relative in the larger columns; the work slacks' differences
    carry the quadrature's rounding, about 1e-10 / h, which dominates the smallest column;
    at 1e-4 h^2 truncation reaches 6e-5)."""
    z = shooting.initial_guess(gait.x, gait.u)
    out = shooting.evaluate(z)
    exact = np.vstack((out["df"], out["dg_eq"], out["dg_in"]))

    def values(zz):
        e = shooting._evaluate(zz)
        return np.concatenate(([e["f"]], e["g_eq"], e["g_in"]))
    columns = [shooting.iu[0], shooting.iu[5], shooting.it[0], shooting.ix[1]]
    differences = central_columns(values, z, columns, 1e-5)
    scale = np.maximum(np.abs(exact[:, columns]).max(axis=0), 1.0)
    assert (np.abs(differences - exact[:, columns]).max(axis=0) < 1e-5 * scale).all()


# A weak servo of the biped's stance knee toward a Bezier in time: the law's torque moves the
# take-off guard (zero normal force) and the normal force at every sample.
BIPED_STANCE_LAW = {"type": "pd", "duration": 0.1,
                    "motors": {"knee_1_motor": {"kp": 20, "kd": 1, "bezier": [-0.3, -0.5, -0.3]}}}


@pytest.mark.parametrize("mode, law, nudged", [("stance", BIPED_STANCE_LAW, [0]),
                                               ("flight", {"type": "rate_damping", "c": 2.0}, [])],
                         ids=["stance-bezier-pd", "flight-user-law"])
def test_the_biped_nlp_through_a_law_agrees_with_central_differences(tmp_path, mode, law,
                                                                      nudged):
    """The biped's NLP with a law in one mode, at the step simulated from the shipped default
    gait's (x, u): its stance law in time (explicit rate d tau/dt, the take-off guard and the
    normal force read the law's torque), or a user's law kind registered from outside the
    library in flight. Objective and rows in both phases' torques and durations and two
    section states, exact against central differences."""
    register_law(RateDamping)
    try:
        system = load_graph(graph_with_law(tmp_path, "running.yaml", mode, law))
        gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
        shooting = MultipleShooting(PoincareMap(system), GaitConstraints(speed=10.0))
        # inside the efforts; the stance hip, which the gait leaves at zero torque, at 1 N m:
        # the work |u| integral |theta_dot| of a motor without a law term has its kink there
        u = gait.u * 0.999
        u[nudged] = 1.0
        z = shooting.initial_guess(gait.x, u)
        out = shooting.evaluate(z)
        exact = np.vstack((out["df"], out["dg_eq"], out["dg_in"]))

        def values(zz):
            e = shooting._evaluate(zz)
            return np.concatenate(([e["f"]], e["g_eq"], e["g_in"]))
        columns = [*shooting.iu, *shooting.it, shooting.ix[0], shooting.ix[5]]
        differences = central_columns(values, z, columns, 1e-6)
    finally:
        unregister_law("rate_damping")
    scale = np.maximum(np.abs(exact[:, columns]).max(axis=0), 1.0)
    assert (np.abs(differences - exact[:, columns]).max(axis=0) < 1e-5 * scale).all()


def test_the_take_off_rate_row_under_a_law_is_the_flows_dn_dt(tmp_path):
    """The take-off guard's margin row -dN/dt >= min_release_rate reads the rate of N along
    the flow under the biped's stance law (its Bezier coefficient a control): dN/dt from
    central differences in time of N(q, v, tau_law) along the law's own flow, where
    dN/dtau tau_dot is 3 % of it; the row's derivative in a torque, the coefficient, the
    duration and a section state agrees with central differences of the row."""
    from hybridkit.simulation.dynamics import ModeDynamics

    law = dict(BIPED_STANCE_LAW, controls={"knee_1_motor": [1]})
    system = load_graph(graph_with_law(tmp_path, "running.yaml", "stance", law))
    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
    u = np.concatenate((gait.u * 0.999, [0.05]))
    shooting = MultipleShooting(PoincareMap(system), GaitConstraints(speed=10.0))
    z = shooting.initial_guess(gait.x, u)
    out = shooting._evaluate(z)
    row = next(i for i, label in enumerate(out["in_labels"]) if "falling at take-off" in label)
    weight = system.robot.total_mass * system.gravity
    rate = -out["g_in"][row] * weight - shooting.spec.min_release_rate

    run = hybridkit.simulate(system, gait.x, u, steps=1)
    stance = next(seg for seg in run.segments if seg.mode == "stance")
    dyn = ModeDynamics(system, "stance")
    dyn.set_anchor(np.zeros(3))
    dyn.apply_law_controls(u)
    y0 = np.concatenate((stance.q[0], stance.v[0]))
    torques = system.phase_torques("stance", u)[0]
    nq, h = dyn.nq, 1e-5

    def normal_force(t):
        y = law_phase_flow(dyn, y0, torques, None, t).y
        tau = dyn.law_torques(torques[0], y[:nq], y[nq:], t)[0]
        return dyn.normal_force(y[:nq], y[nq:], dyn.motor_matrix @ tau)
    duration = stance.t[-1] - stance.t[0]
    assert abs(normal_force(duration)) < 1e-6 * weight          # the guess ends at take-off
    flow_rate = (normal_force(duration + h) - normal_force(duration - h)) / (2 * h)
    y_end = law_phase_flow(dyn, y0, torques, None, duration).y
    tau_end = dyn.law_torques(torques[0], y_end[:nq], y_end[nq:], duration)[0]
    held = shooting.kinematics.release_rate(dyn, y_end, tau_end)[0]   # tau_dot left out
    assert rate == pytest.approx(flow_rate, rel=1e-5)
    assert abs(held - flow_rate) > 0.01 * abs(flow_rate)

    exact = shooting.evaluate(z)["dg_in"][row]

    def row_value(zz):
        return np.array([shooting._evaluate(zz)["g_in"][row]])
    columns = [shooting.iu[0], shooting.iu[-1], shooting.it[0], shooting.ix[5]]
    differences = central_columns(row_value, z, columns, 1e-6)[0]
    assert np.abs(differences - exact[columns]).max() < 1e-5 * max(np.abs(exact).max(), 1.0)


def test_a_torque_bound_holds_the_torques_a_law_applies():
    """Under a law, max_torque bounds the torques the motors apply, clip(u + tau_law), not u
    alone. The event-based biped gait (Newton's: it records no torque bound) keeps u within
    200 N m, but its stance servo applies up to 241.7 N m on the hip motor and 202.5 on the
    swing knee's: against max_torque = 200 the NLP's rows at its samples and the 1 ms check
    between them say so, naming the motor, and the rows' derivatives agree with central
    differences. Without a bound below the URDF's 500 N m (where the law's clip already
    holds the torque) there are no such rows."""
    from hybridkit.gait.verify import between_samples_violations, constraint_violations

    gait = hybridkit.load_gait(ROOT / "gaits" / "running_level_swing_bezier.json")
    pmap = PoincareMap(gait.system)
    bounded = GaitConstraints(speed=10.0, max_torque=200.0)
    assert np.abs(gait.u[:gait.system.n_torque_controls]).max() < 200.0 + 1e-3
    between = {v.constraint: v.amount for v in between_samples_violations(pmap, gait.x, gait.u,
                                                                          bounded)}
    assert between == pytest.approx({
        "torque of hip_motor under the law of stance within +-200 N m": 41.7,
        "torque of knee_2_motor under the law of stance within +-200 N m": 2.48}, abs=0.05)
    worst = constraint_violations(pmap, gait.x, gait.u, bounded)[0]
    assert "hip_motor under the law" in worst.constraint and worst.amount > 41.0

    assert MultipleShooting(pmap, GaitConstraints(speed=10.0)).law_torque_bounds == {}
    shooting = MultipleShooting(pmap, bounded)
    z = shooting.initial_guess(gait.x, gait.u)
    out = shooting.evaluate(z)
    rows = [i for i, label in enumerate(out["in_labels"]) if "under the law at" in label]
    assert len(rows) == 2 * 3 * (len(shooting.fractions) + 1)     # +-, 3 motors, samples and end
    assert -np.min(np.array(out["g_in"])[rows]) == pytest.approx(41.2, abs=0.1)

    def values(zz):
        return np.array(shooting._evaluate(zz)["g_in"])[rows]
    columns = [shooting.iu[0], shooting.iu[-1], shooting.it[0], shooting.ix[5]]
    differences = central_columns(values, z, columns, 1e-6)
    exact = np.array(out["dg_in"])[rows][:, columns]
    assert np.abs(differences - exact).max() < 1e-5 * max(np.abs(exact).max(), 1.0)


def test_a_warm_start_keeps_its_law_offsets_only_from_its_own_graph(tmp_path, gait):
    """The offsets of a law's parameters are from its graph's values: a warm start from a gait
    of the same graph file keeps them, one of another graph (a copy with other values could
    sit there) starts them at zero."""
    from hybridkit.gait.warm_start import resample_controls

    system = gait.system
    n_torques = system.n_torque_controls
    assert np.abs(gait.u[n_torques:]).max() > 0.0
    assert np.array_equal(resample_controls(gait, system), gait.u)
    two_steps = dataclasses.replace(gait, u=np.tile(gait.u, 2), period=2)   # a period-2 gait's
    assert np.array_equal(resample_controls(two_steps, system), gait.u)     # first step
    text = (ROOT / "gaits" / "five_link_walker_hzd.yaml").read_text()
    copy = tmp_path / "copy.yaml"
    copy.write_text(text.replace("../urdf", str(ROOT / "urdf")))
    other = resample_controls(gait, load_graph(copy))
    assert np.array_equal(other[:n_torques], gait.u[:n_torques])
    assert np.array_equal(other[n_torques:], np.zeros(len(system.law_parameters)))


def test_the_nlp_scales_and_bounds_a_laws_parameters_as_angles(shooting):
    """A Bezier coefficient's offset is scaled as 0.1 rad (not as a 100 N m torque) and held
    within LAW_PARAMETER_BOUND of the graph's value; the torques keep their efforts."""
    from hybridkit.gait.shooting import LAW_PARAMETER_BOUND, LAW_PARAMETER_SCALE

    law = shooting.iu[shooting.system.n_torque_controls:]
    torques = shooting.iu[:shooting.system.n_torque_controls]
    lb, ub = shooting.bounds()
    assert len(law) == 4 and np.all(shooting.scales()[law] == LAW_PARAMETER_SCALE)
    assert np.all(ub[law] == LAW_PARAMETER_BOUND) and np.all(lb[law] == -LAW_PARAMETER_BOUND)
    assert np.all(ub[torques] == 150.0) and np.all(shooting.scales()[torques] == 100.0)


MINCOT = ROOT / "gaits" / "five_link_walker_hzd_mincot.json"


def test_the_nlps_hzd_gait_costs_less_and_the_law_still_holds_it(gait):
    """gaits/five_link_walker_hzd_mincot.json: the HZD graph's gait found by the NLP with the
    law in the loop under the open-loop walker's gait problem. Its COT is 11 % below the
    law's own orbit (0.112 against 0.126), it records the problem it meets, and the full map
    is still stable with no step-to-step controller (max |eig| 0.79, exact A); the law alone
    brings it back from x* (1 - 10 %) on the full model."""
    mincot = hybridkit.load_gait(MINCOT)
    provenance = mincot.data["provenance"]
    assert provenance["solver"].startswith("IPOPT") and "control laws in the loop" in \
        provenance["solver"]
    assert provenance["constraints"]["joint_bounds"] == {"stance:torso": [-0.2, 0.2]}
    assert provenance["constraints"]["min_step_length"] == 0.3
    assert provenance["law_parameter_bound"] == 0.3           # the NLP's box on the offsets
    assert mincot.data["metrics"]["cot"] < 0.9 * gait.data["metrics"]["cot"]
    lin = linearize(PoincareMap(mincot.system), mincot.x, mincot.u)
    assert np.abs(np.linalg.eigvals(lin.A)).max() < 0.8
    controller = hybridkit.design_controller(
        load_controller(ROOT / "controllers" / "open_loop.yaml")[0], mincot)
    run = hybridkit.run_closed_loop(mincot, controller, -0.1, 20,
                                    stop_within=settled_for_good(controller))
    assert run.status is RunStatus.SETTLED and run.settled_at <= 11


@pytest.mark.slow
def test_the_make_gaits_command_reproduces_the_nlps_hzd_gait(tmp_path):
    """make_gaits.sh five-link-hzd-mincot's command (about 100 s) finds the shipped gait
    again."""
    out = tmp_path / "mincot.json"
    command = hybridkit.load_gait(MINCOT).data["provenance"]["command"].split()
    assert command[:3] == ["hybridkit", "gait", "solve"]
    argv = [str(ROOT / a) if a.startswith("gaits/") else a for a in command[3:]]
    argv[argv.index("-o") + 1] = str(out)
    assert main(["gait", "solve", *argv]) == 0
    again, shipped = hybridkit.load_gait(out), hybridkit.load_gait(MINCOT)
    assert np.abs(again.x - shipped.x).max() < 1e-6
    assert abs(again.data["metrics"]["cot"] - shipped.data["metrics"]["cot"]) < 1e-6


def test_a_gait_file_names_its_law_parameters_and_is_refused_when_the_graph_changed(tmp_path,
                                                                                    gait):
    """The HZD gait file names u's entries after the torques; a file whose names are not the
    graph's (its law controls edited since) is refused, naming the key."""
    import json

    assert gait.data["law_parameters"] == [
        "stance:hip_2_motor.bezier[7]", "stance:hip_2_motor.bezier[8]",
        "stance:knee_2_motor.bezier[7]", "stance:knee_2_motor.bezier[8]"]
    data = dict(gait.data, graph=str(ROOT / "gaits" / "five_link_walker_hzd.yaml"))
    data["law_parameters"] = data["law_parameters"][::-1]
    (tmp_path / "edited.json").write_text(json.dumps(data))
    with pytest.raises(hybridkit.SpecError, match="law_parameters: expected the graph's law "
                                                  "parameters"):
        hybridkit.load_gait(tmp_path / "edited.json")
