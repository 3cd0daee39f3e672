"""Failed steps come back as statuses with a message (DESIGN.md section 1), never as exceptions."""

import dataclasses

import numpy as np
import pytest

from hybridkit import Simulator, Status
from hybridkit.model.graph import ControlPhase
from hybridkit.simulation.simulate import StepRecord

from .test_physics import U_STEP, X_STEP


def _with_mode(system, name, **changes):
    modes = dict(system.modes)
    modes[name] = dataclasses.replace(modes[name], **changes)
    return dataclasses.replace(system, modes=modes)


CASES = {
    "swing foot under the terrain": (np.r_[0.229, -1.014, 0.0, 0.0, X_STEP[4:]], U_STEP,
                                     Status.HEIGHT_LIMIT, "'foot_2'"),
    "hip below 0.3 m": (np.r_[0.5, -2.5, -0.3, -1.5, X_STEP[4:]], U_STEP,
                        Status.HEIGHT_LIMIT, "'hip'"),
    "old stance foot under the terrain in flight": (np.r_[X_STEP[:4], 0.1 * X_STEP[4:]],
                                                    np.zeros(6), Status.HEIGHT_LIMIT, "'foot_1'"),
    "pulling ground at the start of stance": (np.array([0.35, -0.3, -0.4, -1.2, -11, 0, 8, 0]),
                                              U_STEP, Status.NO_CONTACT_FORCE, "normal force"),
    "negative touchdown impulse": (X_STEP, np.r_[U_STEP[:5], 400.0], Status.NEGATIVE_IMPULSE,
                                   "normal impulse"),
    "non-finite torque": (X_STEP, np.r_[U_STEP[:5], np.nan], Status.INTEGRATION, "non-finite"),
    "non-finite start": (np.r_[X_STEP[:7], np.inf], U_STEP, Status.INTEGRATION, "non-finite"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_failure_status(running, case):
    x0, u, status, text = CASES[case]
    run = Simulator(running).run(x0, u, steps=3)
    assert run.status is status
    assert text in run.message and run.message.startswith("step 0:")
    assert len(run.sections) == 1                # no successor after a failed step


def test_stance_timeout(running):
    system = _with_mode(running, "stance", max_duration=0.01)
    run = Simulator(system).run(X_STEP, U_STEP)
    assert run.status is Status.TIMEOUT and "0.01 s" in run.message


def test_clearance_at_takeoff(running):
    stance = running.modes["stance"]
    tr = dataclasses.replace(stance.transitions[0], require_height=(("foot_2", 0.5),))
    system = _with_mode(running, "stance", transitions=(tr,))
    run = Simulator(system).run(X_STEP, U_STEP)
    assert run.status is Status.CLEARANCE and "'foot_2'" in run.message


def test_torque_switch_that_drops_the_normal_force_is_a_takeoff(running):
    """DESIGN.md section 1: take-off happens at the switch when N drops to zero or below."""
    system = running.with_phases((ControlPhase("stance", 2, 0.02), ControlPhase("flight", 1, None)))
    # second stance interval: a knee torque that makes N negative right after the switch
    u = np.r_[U_STEP[:3], 0.0, -2000.0, 0.0, U_STEP[3:]]
    sim = Simulator(system)
    q, v = sim.section_map.to_full(X_STEP)
    dyn = sim.dynamics["stance"]
    out = sim.phase("stance", q, v, 0.0, u, StepRecord(), None)
    assert out.status.ok and out.transition.target == "flight"
    assert abs(out.t - 0.02) <= 1e-12
    assert dyn.normal_force(out.q, out.v, dyn.motor_torque(u[3:6])) <= 0.0
