"""StepMPC's fallback law (controllers/step_mpc.py, issue 29 item 4): without ``fallback`` a
DLQR of the robot at hand by Bryson's rule; a ``fallback`` path relative to the spec's folder."""

from pathlib import Path

import control
import numpy as np
import pytest
from hybridkit.controllers import (ParameterError, StepMPC, controller_from, controller_inputs,
                                   controller_search, load_controller)
from hybridkit.controllers.step_mpc import (DEFAULT_FALLBACK, FALLBACK_EFFORT_SHARE,
                                            default_fallback_weights)

from hybridkit.control.closed_loop import design_controller, run_closed_loop
from hybridkit.gait.file import load_gait
from hybridkit.map.linearize import linearize
from hybridkit.map.poincare import PoincareMap

ROOT = Path(__file__).resolve().parent.parent
HOPPER_DLQR = (ROOT / "controllers" / "hopper_dlqr.yaml").read_text()


@pytest.fixture(scope="module")
def hopper():
    gait = load_gait(ROOT / "gaits" / "hopper_2ms.json")
    return gait, PoincareMap(gait.system)


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def bryson(x_star, effort):
    """The documented rule, written out: s_i = max(|x*_i|, mean |x*| of its half), Q = 1/s^2;
    R = 1 / (0.1 effort)^2."""
    half = len(x_star) // 2
    scale = np.abs(np.asarray(x_star, float))
    for part in (slice(0, half), slice(half, None)):
        scale[part] = np.maximum(scale[part], np.mean(scale[part]))
    return np.diag(1.0 / scale ** 2), np.diag(1.0 / (0.1 * np.asarray(effort, float)) ** 2)


def test_without_fallback_designs_and_runs_on_the_hopper(tmp_path, hopper):
    """The default once was the biped's 8-state controllers/dlqr.yaml: StepMPC refused every
    other robot. Now a spec without ``fallback`` designs on the hopper and runs on its full
    model; a step whose solve fails (1 N m) applies the default DLQR and says so."""
    gait, pmap = hopper
    spec = write(tmp_path / "mpc.yaml", "class: StepMPC\nparams: {horizon: 1, iterations: 1}\n")
    controller, _ = load_controller(spec, n_state=len(gait.x), n_controls=len(gait.u))
    assert controller_inputs(spec, controller) == {spec: "the controller spec"}
    design_controller(controller, gait, pmap)
    assert controller.fallback_name == DEFAULT_FALLBACK
    assert controller.describe()["fallback"]["name"] == DEFAULT_FALLBACK
    run = run_closed_loop(gait, controller, 0.05, 2, pmap=pmap)
    acted = [s for s in run.steps if s["u"] is not None]
    assert run.status.value != "fell" and len(acted) == 2
    assert all(s["iterations"] >= 1 and "fallback" in s for s in acted)
    assert run.steps[-1]["error"] < run.steps[0]["error"]

    weak = design_controller(StepMPC(horizon=1, iterations=1, max_torque=1.0), gait, pmap)
    x = gait.x * 1.01
    u = weak(0, x)
    assert weak.step_report()["fallback"] == DEFAULT_FALLBACK
    np.testing.assert_array_equal(u, gait.u - weak.fallback.K @ (x - gait.x))


def test_default_fallback_gain_is_the_dlqr_of_the_documented_weights(hopper):
    """Its gain is python-control's dlqr of Bryson's Q, R on the (A, B) StepMPC linearises at
    (x*, u*); R follows ``max_torque`` (the efforts StepMPC plans within)."""
    gait, pmap = hopper
    lin = linearize(pmap, gait.x, gait.u)
    effort = gait.system.control_efforts()
    for params, limit in (({}, effort), ({"max_torque": 150.0}, np.minimum(effort, 150.0))):
        controller = design_controller(StepMPC(horizon=1, **params), gait, pmap)
        np.testing.assert_array_equal(controller.A, lin.A)
        np.testing.assert_array_equal(controller.B, lin.B)
        q, r = bryson(gait.x, limit)
        np.testing.assert_allclose(np.diag(controller.fallback.params["Q"]), q, rtol=1e-15)
        np.testing.assert_allclose(np.diag(controller.fallback.params["R"]), r, rtol=1e-15)
        gain = np.asarray(control.dlqr(lin.A, lin.B, q, r)[0])
        np.testing.assert_allclose(controller.fallback.K, gain, rtol=1e-9,
                                   atol=1e-9 * np.abs(gain).max())
        assert np.max(np.abs(np.linalg.eigvals(lin.A - lin.B @ gain))) < 1.0


def test_the_rule_on_the_biped_and_its_edges():
    """On the running biped the rule gives the hand-set controllers/dlqr.yaml's Q to within
    0.5-0.8 (angles) and 0.011-0.014 (rates); a half of x* all zero scales by 1, a control
    without an effort limit by |u*| (at least the mean)."""
    gait = load_gait(ROOT / "gaits" / "running_level.json")
    q, r = default_fallback_weights(gait.x, gait.u, gait.system.control_efforts())
    assert np.all((0.5 <= q[:4]) & (q[:4] <= 0.8)) and np.all((0.011 <= q[4:]) & (q[4:] <= 0.014))
    np.testing.assert_allclose(r, 1.0 / (FALLBACK_EFFORT_SHARE * 500.0) ** 2)
    q, r = default_fallback_weights([0.0, 0.0, 2.0, 0.0], [4.0, 1.0, 0.0], [np.inf, np.inf, 10.0])
    np.testing.assert_allclose(q, [1.0, 1.0, 1 / 4, 1.0])
    np.testing.assert_allclose(r, [1 / 16, 1 / (5 / 3) ** 2, 1.0])       # mean |u*| 5/3


def test_a_relative_fallback_path_is_read_from_the_spec_folder(tmp_path, hopper, monkeypatch):
    """``fallback: laws/fb.yaml`` is the one beside the StepMPC spec, whatever the current
    directory (which holds an 8-state decoy of the same name); a name (``hopper_dlqr``) is still
    a spec in controllers/; a missing file is named with the folder it was looked for in."""
    gait, pmap = hopper
    n, m = len(gait.x), len(gait.u)
    specs, elsewhere = tmp_path / "specs", tmp_path / "elsewhere"
    law = write(specs / "laws" / "fb.yaml", HOPPER_DLQR)
    write(elsewhere / "laws" / "fb.yaml", (ROOT / "controllers" / "dlqr.yaml").read_text())
    mpc = write(specs / "mpc.yaml", "class: StepMPC\nparams: {horizon: 1, fallback: laws/fb.yaml}\n")
    monkeypatch.chdir(elsewhere)
    for path in (Path("../specs/mpc.yaml"), mpc):
        controller, _ = load_controller(path, n_state=n, n_controls=m)
        assert controller.spec_folder.resolve() == specs.resolve()
        design_controller(controller, gait, pmap)               # checked again at attach
        assert controller.fallback_name == "fb"
        assert controller.fallback.params == {"Q": [1, 1, 1, 0.1, 0.1, 0.1], "R": 1.0e-4}
        assert controller_inputs(path, controller)[law] == "the StepMPC fallback spec"
    worker = controller_from("StepMPC", {"fallback": "laws/fb.yaml"}, search=controller_search(mpc))
    assert worker.spec_folder.resolve() == specs.resolve()   # table3's workers
    assert StepMPC(fallback="laws/fb.yaml").spec_folder is None   # built in code: the cwd's

    named = write(specs / "named.yaml", "class: StepMPC\nparams: {horizon: 1, fallback: hopper_dlqr}\n")
    controller = design_controller(load_controller(named, n_state=n, n_controls=m)[0], gait, pmap)
    assert controller.fallback_name == "hopper_dlqr"
    assert StepMPC.validate({"fallback": None}, n, m) is None    # null: the default

    write(elsewhere / "here.yaml", HOPPER_DLQR)
    missing = write(specs / "missing.yaml", "class: StepMPC\nparams: {fallback: here.yaml}\n")
    with pytest.raises(Exception, match=r"params.fallback: .*no file here.yaml \(relative to the "
                       r"spec's folder .*specs\)"):
        load_controller(missing, n_state=n, n_controls=m)
    with pytest.raises(ParameterError, match="no file no_such_law.yaml in controllers/"):
        StepMPC.validate({"fallback": "no_such_law"}, n, m)
