"""StepMPC (controllers/step_mpc.py) on the full model of gaits/running_level.json."""

import json
from pathlib import Path

import numpy as np
import pytest
from hybridkit.controllers import DesignError, ParameterError, StepMPC, load_controller

from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.files import dumps_strict
from hybridkit.gait.file import load_gait
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "controllers" / "step_mpc.yaml"


@pytest.fixture(scope="module")
def gait_map():
    gait = load_gait(ROOT / "gaits" / "running_level.json")
    return gait, PoincareMap(gait.system)


def designed(gait_map, **params):
    gait, pmap = gait_map
    controller, spec = load_controller(SPEC)
    controller = StepMPC(**(spec["params"] | params))
    return design_controller(controller, gait, pmap)


def test_settles_from_minus_10_percent_and_reports_each_step(gait_map):
    gait, pmap = gait_map
    run = run_closed_loop(gait, designed(gait_map), -0.10, 50, pmap=pmap)
    assert run.settled and run.settled_at <= 50
    acted = [s for s in run.steps if s["u"] is not None]
    for now, after in zip(acted, run.steps[1:]):
        assert now["controller_seconds"] > 0.0 and now["iterations"] >= 1
        if now["fallback"] is None:            # the plan's first step is the full model's
            np.testing.assert_allclose(now["predicted_next_state"], after["x"], atol=1e-9)
    json.loads(dumps_strict(run.to_json("g", {}, -0.1)))      # strict JSON


@pytest.mark.xfail(strict=True, reason="issue 19 target not met on the default gait: from x* (1.1) "
                   "no first-step control within the efforts brings the state closer than error "
                   "2.39 (from 1.82), and StepMPC falls on the next step from each of the 25 best "
                   "(benchmarks/one_step_viability.py --then, docs/controllers.md)")
def test_settles_from_plus_10_percent(gait_map):
    gait, pmap = gait_map
    run = run_closed_loop(gait, designed(gait_map), 0.10, 50, pmap=pmap)
    assert run.settled


def test_settles_from_plus_10_percent_within_the_efforts_on_the_gait_solved_for_it():
    """running_level_basin10.json was solved to survive 10 % starts; StepMPC brings it back
    from x* (1.1) on the full model with every applied torque within the URDF efforts (its u*
    sits on three of the six limits)."""
    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    controller, _ = load_controller(SPEC)
    run = run_closed_loop(gait, design_controller(controller, gait, pmap), 0.10, 50, pmap=pmap)
    assert run.settled
    assert not any(s.get("beyond_effort") for s in run.steps)


def test_terminal_weight_is_full_within_the_radius_and_tapers_beyond(gait_map):
    gait, _ = gait_map
    controller = designed(gait_map, terminal_weight=50.0, terminal_radius=0.5)
    direction = np.ones_like(gait.x) / np.sqrt(gait.x.size)
    assert controller._terminal_scale(gait.x + 0.4 * direction) == 50.0
    assert controller._terminal_scale(gait.x + 1.0 * direction) == pytest.approx(50.0 / 4)
    assert controller._terminal_scale(gait.x + 100.0 * direction) == 1.0
    assert designed(gait_map, terminal_weight=50.0, terminal_radius=None)._terminal_scale(
        gait.x + 100.0 * direction) == 50.0


def test_applied_controls_respect_the_urdf_limits(gait_map):
    gait, pmap = gait_map
    run = run_closed_loop(gait, designed(gait_map), 0.05, 3, pmap=pmap)
    limit = min(gait.system.robot.motor(m).effort for m in gait.system.motors)
    planned = [s["u"] for s in run.steps if s["u"] is not None and s["fallback"] is None]
    assert planned and np.max(np.abs(planned)) <= limit + 1e-9


def test_failing_solve_falls_back_and_says_so(gait_map):
    gait, pmap = gait_map
    controller = designed(gait_map, max_torque=1.0)    # no step of the gait runs on 1 N m
    x = gait.x * 1.01
    u = controller(0, x)
    report = controller.step_report()
    assert report["fallback"] == "dlqr" and report["iterations"] >= 1
    np.testing.assert_array_equal(u, gait.u - controller.fallback.K @ (x - gait.x))
    predicted = pmap(x, u)
    assert report["predicted_next_state"] == (None if not predicted.ok else
                                              [float(a) for a in predicted.x_next])


def test_fallback_never_hides_a_fall(gait_map):
    gait, pmap = gait_map
    run = run_closed_loop(gait, designed(gait_map, max_torque=1.0), 0.10, 5, pmap=pmap)
    last = run.steps[-1]
    assert run.status.value == "fell"
    assert last["status"] != "ok" and last["fallback"] == "dlqr"
    assert last["predicted_next_state"] is None                 # the fallback's step fails too


def test_every_controller_reports_its_compute_time(gait_map):
    gait, pmap = gait_map
    controller, _ = load_controller(ROOT / "controllers" / "dlqr.yaml")
    run = run_closed_loop(gait, design_controller(controller, gait, pmap), 0.01, 2, pmap=pmap)
    assert all(s["controller_seconds"] >= 0.0 for s in run.steps if s["u"] is not None)
    assert "fallback" not in run.steps[0]


def test_a_deadline_stops_the_iterations(gait_map):
    """A deadline of 0 s lets no SQP iteration start: every step applies the fallback law
    (DLQR), exactly as a DLQR run does, and says the deadline was hit. A deadline no step
    reaches changes nothing: the shipped spec's controls, none hit; without one, no report."""
    gait, pmap = gait_map
    late = run_closed_loop(gait, designed(gait_map, deadline=0.0), -0.05, 3, pmap=pmap)
    law, _ = load_controller(ROOT / "controllers" / "dlqr.yaml")
    fallback = run_closed_loop(gait, design_controller(law, gait, pmap), -0.05, 3, pmap=pmap)
    acted = [s for s in late.steps if s["u"] is not None]
    assert len(acted) == 3 and len(late.steps) == len(fallback.steps)
    assert all(s["iterations"] == 0 and s["deadline_hit"] and s["fallback"] == "dlqr" for s in acted)
    for a, b in zip(late.steps, fallback.steps):
        np.testing.assert_array_equal(a["u"], b["u"])
    shipped = run_closed_loop(gait, designed(gait_map), -0.05, 3, pmap=pmap)
    ample = run_closed_loop(gait, designed(gait_map, deadline=1e3), -0.05, 3, pmap=pmap)
    assert len(ample.steps) == len(shipped.steps)
    for a, b in zip(ample.steps, shipped.steps):
        np.testing.assert_array_equal(a["u"], b["u"])
        assert "deadline_hit" not in b and (a["u"] is None or a["deadline_hit"] is False)
    assert max(s["iterations"] for s in shipped.steps if s["u"] is not None) > 1


def test_needs_the_map(gait_map):
    gait, pmap = gait_map
    lin = linearize(pmap, gait.x, gait.u)
    with pytest.raises(DesignError, match="pmap"):
        StepMPC().attach(gait.x, gait.u, lin.A, lin.B)


@pytest.mark.parametrize("params, key", [({"horizon": 0}, "horizon"),
                                         ({"terminal": "lqr"}, "terminal"),
                                         ({"fallback": "no_such_spec"}, "fallback"),
                                         ({"max_torque": 0}, "max_torque"),
                                         ({"terminal_weight": 0}, "terminal_weight"),
                                         ({"terminal_radius": -1}, "terminal_radius"),
                                         ({"deadline": -0.1}, "deadline"),
                                         ({"horizn": 3}, "horizn")])
def test_bad_parameters_name_the_key(params, key):
    with pytest.raises(ParameterError) as info:
        StepMPC.validate(params, 8, 6)
    assert info.value.key == key


def test_event_margins_have_exact_gradients(gait_map):
    """The margins' gradient in [x, u] against central differences of the margins."""
    gait, _ = gait_map
    controller = designed(gait_map)
    stage = controller.fixed_point
    z = np.concatenate((gait.x, gait.u))
    for i in (0, 4, 8, 12):
        h = 1e-6 * max(1.0, abs(z[i]))
        plus, minus = z.copy(), z.copy()
        plus[i] += h
        minus[i] -= h
        g_p = controller._linearised(plus[:8], plus[8:]).g
        g_m = controller._linearised(minus[:8], minus[8:]).g
        np.testing.assert_allclose(stage.G[:, i], (g_p - g_m) / (2 * h), rtol=1e-3,
                                   atol=1e-4 * np.abs(stage.G).max())
