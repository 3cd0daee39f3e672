"""Pole placement and deadbeat on stabilisable pairs (issue 29 item 4): the uncontrollable
modes inside the unit circle are left where they are and reported, the others refused.

The real case is a walker's map, whose post-impact state lies on the impact surface: A has a
structural eigenvalue 0 that no control reaches. Built here as a user would, from outside the
library: the shipped passive compass gait given a hip motor (URDF annotation and a control
phase in a copy of its mode graph), its passive fixed point with zero torque, and the
public API (load_gait, PoincareMap, linearize, design_controller, run_closed_loop, the CLI).
"""

import json
from pathlib import Path

import control
import numpy as np
import pytest
from hybridkit.controllers import DesignError, PolePlacement, load_controller
from hybridkit.controllers.pole_placement import (
    POLE_TOLERANCE,
    RANK_TOLERANCE,
    controllable_split,
)

import hybridkit
from hybridkit.cli import main
from hybridkit.gait.file import load_gait
from hybridkit.results import RunStatus

ROOT = Path(__file__).resolve().parent.parent
LEFT = (0.0, 0.5)                                   # the synthetic pair's uncontrollable modes


def synthetic_pair(left=LEFT, seed=0):
    """A 6-state, 2-input pair: an unstable controllable part of 4 states and uncontrollable
    modes ``left`` (coupled into it), in random orthonormal coordinates."""
    rng = np.random.default_rng(seed)
    a_c, b_c = rng.normal(size=(4, 4)) * 1.5, rng.normal(size=(4, 2))
    a0 = np.block([[a_c, rng.normal(size=(4, len(left)))],
                   [np.zeros((len(left), 4)), np.diag(left)]])
    b0 = np.vstack((b_c, np.zeros((len(left), 2))))
    t, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    a, b = t @ a0 @ t.T, t @ b0
    assert np.max(np.abs(np.linalg.eigvals(a))) > 1.0                      # open loop unstable
    return a, b


def pbh_defect(a, b, lam):
    """Smallest singular value of [A - lambda I, B] over its largest (0: PBH rank < n)."""
    s = np.linalg.svd(np.hstack((a - lam * np.eye(len(a)), b)), compute_uv=False)
    return s[-1] / s[0]


def sorted_eig(m):
    return np.sort_complex(np.linalg.eigvals(m))


@pytest.mark.parametrize("params, placed", [
    ({"radius": 0.2, "eigenvectors": "robust"}, [0.04, 0.08, 0.12, 0.16]),
    ({"radius": 0.2, "eigenvectors": "least_effort"}, [0.04, 0.08, 0.12, 0.16]),
    ({"radius": 0.2}, [0.04, 0.08, 0.12, 0.16]),
    ({"poles": [0.3, 0.1, 0.45, 0.05, 0.2, 0.4]}, [0.1, 0.2, 0.3, 0.4]),
])
def test_uncontrollable_modes_inside_are_left(params, placed):
    """Closed-loop eigenvalues: the placed poles and the left modes (0 and 0.5); each left
    mode took the requested pole nearest it (0 and 0.2 of [0, 0.04, ..., 0.2]; 0.05, 0.45)."""
    a, b = synthetic_pair()
    assert min(pbh_defect(a, b, lam) for lam in LEFT) < 1e-12            # not controllable
    c = PolePlacement(**params).attach(np.ones(6), np.zeros(2), a, b)
    expected = np.sort_complex(np.array(placed + list(LEFT), dtype=complex))
    tol = 1e-6 if c.eigenvector_rule == "robust" else POLE_TOLERANCE
    np.testing.assert_allclose(sorted_eig(a - b @ c.K), expected, atol=tol)
    report = c.describe()["uncontrollable_modes_left"]
    np.testing.assert_allclose(np.array(report["eigenvalues"]), [[0, 0], [0.5, 0]], atol=1e-12)
    assert report["controllable_dimension"] == 4
    np.testing.assert_allclose(report["placed_poles"], placed, atol=1e-15)
    requested = sorted(params.get("poles", np.linspace(0, 0.2, 6)))
    assert sorted(report["placed_poles"] + report["requested_poles_not_placed"]) == \
        pytest.approx(requested, abs=1e-15)
    json.dumps(c.describe(), allow_nan=False)                            # a run file takes it
    if c.closed_loop_eigenvectors is not None:                           # least effort's V
        v, poles = c.closed_loop_eigenvectors, np.asarray(report["placed_poles"])
        assert v.shape == (6, 4)
        assert np.linalg.norm((a - b @ c.K) @ v - v * poles) <= 1e-9 * np.linalg.norm(v)


def test_deadbeat_on_the_controllable_part():
    """radius 0: the controllable part nilpotent, the left modes at 0 and 0.5; with the
    uncontrollable modes both at 0 the whole closed loop is nilpotent."""
    a, b = synthetic_pair()
    c = PolePlacement(radius=0.0).attach(np.ones(6), np.zeros(2), a, b)
    split = controllable_split(a, b)
    closed_c = split.A - split.B @ (c.K @ split.basis)
    assert np.linalg.norm(np.linalg.matrix_power(closed_c, 4)) <= 1e-8 * np.linalg.norm(a) ** 4
    eig = sorted_eig(a - b @ c.K)
    assert np.max(np.abs(eig[:-1])) < 1e-4 and eig[-1] == pytest.approx(0.5, abs=1e-9)
    a0, b0 = synthetic_pair(left=(0.0, 0.0))
    k0 = PolePlacement(radius=0.0).attach(np.ones(6), np.zeros(2), a0, b0).K
    assert np.linalg.norm(np.linalg.matrix_power(a0 - b0 @ k0, 6)) <= 1e-8 * np.linalg.norm(a0) ** 6


def test_not_stabilisable_is_refused_naming_the_mode():
    a, b = synthetic_pair(left=(0.0, 1.5))
    for params in ({"radius": 0.2}, {"radius": 0.0}, {"radius": 0.2, "eigenvectors": "robust"}):
        with pytest.raises(DesignError, match=r"not stabilisable: its mode\(s\) at lambda = 1\.5 "
                                              r"are not controllable"):
            PolePlacement(**params).attach(np.ones(6), np.zeros(2), a, b)


def test_staircase_is_scale_aware_and_controllable_pairs_are_untouched():
    """The controllable subspace does not depend on the units of u or the state's scale; a
    controllable pair's gain is python-control's place itself (no split)."""
    a, b = synthetic_pair()
    for scale_b, scale_x in ((1.0, 1.0), (1e-6, 1.0), (1e6, 1.0), (1.0, 1e-4), (1.0, 1e4)):
        split = controllable_split(a, b * scale_b * scale_x)
        assert split.dimension == 4
        np.testing.assert_allclose(split.left, LEFT, atol=1e-10)
        assert split.residual <= 10 * RANK_TOLERANCE
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(6, 6)), rng.normal(size=(6, 2))
    c = PolePlacement(radius=0.3, eigenvectors="robust").attach(np.ones(6), np.zeros(2), a, b)
    assert c.K.tobytes() == np.asarray(control.place(a, b, np.linspace(0, 0.3, 6))).tobytes()
    assert c.split is None and "uncontrollable_modes_left" not in c.describe()


# -- a walker with a motor ---------------------------------------------------------------

@pytest.fixture(scope="module")
def walker(tmp_path_factory):
    """The compass gait with a hip motor (20 N m) between its legs, at its passive fixed
    point (the motor's torque is zero there): gait, Poincare map, (A, B)."""
    folder = tmp_path_factory.mktemp("motor_walker")
    urdf = (ROOT / "urdf" / "compass_gait.urdf").read_text()
    urdf = urdf.replace('<robot name="compass_gait">', '<robot name="compass_gait_motor" '
                        'xmlns:hybridkit="https://github.com/hybridkit/hybridkit/urdf">')
    urdf = urdf.replace('effort="0" velocity="50"', 'effort="20" velocity="50"')
    urdf = urdf.replace("</robot>", '  <hybridkit:motor name="hip_motor" effort="20">\n'
                        '    <hybridkit:term joint="hip_2" coefficient="1"/>\n'
                        '    <hybridkit:term joint="hip_1" coefficient="-1"/>\n'
                        "  </hybridkit:motor>\n</robot>")
    assert urdf.count("hybridkit:motor") == 2
    (folder / "walker.urdf").write_text(urdf)
    graph = (ROOT / "gaits" / "compass_gait.yaml").read_text()
    motors = "  motors: []                           # no motors: u is empty"
    assert motors in graph
    graph = graph.replace("../urdf/compass_gait.urdf", "walker.urdf").replace(
        motors, "  motors: [hip_motor]\n  phases:\n    - {mode: stance, intervals: 1, dt: null}")
    (folder / "walker.yaml").write_text(graph)
    passive = json.loads((ROOT / "gaits" / "compass_gait.json").read_text())
    doc = {"format": "hybridkit.gait/1", "graph": "walker.yaml", "slope_deg": passive["slope_deg"],
           "period": 1, "control": {"stance_intervals": 1, "stance_dt": None},
           "x": passive["x"], "u": [0.0]}
    (folder / "walker.json").write_text(json.dumps(doc))
    gait = load_gait(folder / "walker.json")
    pmap = hybridkit.PoincareMap(gait.system)
    step = pmap(gait.x, gait.u)
    assert step.ok and np.linalg.norm(step.x_next - gait.x) < 1e-10      # a fixed point
    lin = hybridkit.linearize(pmap, gait.x, gait.u)
    return gait, pmap, lin.A, lin.B, folder


def test_walker_map_has_the_structural_zero_and_fails_pbh(walker):
    gait, _, a, b, _ = walker
    assert gait.system.n_controls == 1 and b.shape == (4, 1)
    eig = np.linalg.eigvals(a)
    zero = eig[np.argmin(np.abs(eig))]
    assert abs(zero) < 1e-10 * np.linalg.norm(a)
    assert pbh_defect(a, b, zero) < 1e-12                                # uncontrollable
    assert all(pbh_defect(a, b, lam) > 1e-4 for lam in eig if lam != zero)
    split = controllable_split(a, b)
    assert split.dimension == 3 and split.stabilisable and abs(split.left[0]) < 1e-10


def test_walker_pole_placement_auto_settles_on_the_full_model(walker):
    """pole_placement.yaml (radius 0.2, eigenvectors auto, decided on the full model): the
    linear closed loop has 0.2/3, 0.4/3, 0.2 and the left 0; from x* (1 +- 2 %) the full
    nonlinear walker settles."""
    gait, pmap, a, b, _ = walker
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement.yaml")
    hybridkit.design_controller(controller, gait, pmap)
    design = controller.describe()
    assert design["eigenvectors_decided_by"] == "full model"
    np.testing.assert_allclose(sorted_eig(a - b @ controller.K), [0, 0.2 / 3, 0.4 / 3, 0.2],
                               atol=1e-6)
    left = design["uncontrollable_modes_left"]
    assert left["requested_poles_not_placed"] == [0.0] and abs(left["eigenvalues"][0][0]) < 1e-10
    for perturb in (0.02, -0.02):
        run = hybridkit.run_closed_loop(gait, controller, perturb, 15, pmap=pmap)
        errors = [s["error"] for s in run.steps]
        assert run.status is RunStatus.SETTLED and run.settled_at <= 6, errors
        assert errors[-1] < 1e-6 * errors[0]


def test_walker_deadbeat_settles_on_the_full_model(walker):
    gait, pmap, a, b, _ = walker
    controller, _ = load_controller(ROOT / "controllers" / "deadbeat.yaml")
    hybridkit.design_controller(controller, gait, pmap)
    closed = a - b @ controller.K
    assert np.linalg.norm(np.linalg.matrix_power(closed, 4)) < 1e-8 * np.linalg.norm(a) ** 4
    run = hybridkit.run_closed_loop(gait, controller, 0.02, 12, pmap=pmap)
    assert run.status is RunStatus.SETTLED and run.settled_at <= 6, [s["error"] for s in run.steps]


def test_walker_run_command_records_the_left_mode(walker, capsys):
    """``hybridkit run`` designs on the walker (exit 0) and its run file says which mode was
    left and which poles were placed."""
    _, _, _, _, folder = walker
    out = folder / "run.json"
    code = main(["run", str(folder / "walker.json"), "--controller",
                 str(ROOT / "controllers" / "pole_placement.yaml"), "--perturb", "0.02",
                 "--steps", "10", "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    data = json.loads(out.read_text())
    assert data["status"] == "settled"
    left = data["controller"]["design"]["uncontrollable_modes_left"]
    assert left["controllable_dimension"] == 3
    assert left["placed_poles"] == pytest.approx([0.2 / 3, 0.4 / 3, 0.2])


def test_passive_walker_has_nothing_to_place():
    """No controls: pole placement says so (the open loop is the law) instead of a PBH
    failure."""
    controller, _ = load_controller(ROOT / "controllers" / "pole_placement.yaml")
    with pytest.raises(DesignError, match="nothing to place.*already stable"):
        hybridkit.design_controller(controller, load_gait(ROOT / "gaits" / "compass_gait.json"))
