"""A gait guess from a posture, a step length and a step duration (hybridkit.gait.guess)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hybridkit import PoincareMap, SpecError, load_graph
from hybridkit.gait.guess import posture_guess
from hybridkit.map.section_surface import relabelled

ROOT = Path(__file__).resolve().parent.parent
WALKER = ROOT / "gaits" / "five_link_walker.yaml"


def test_the_walkers_feet_are_a_step_apart_and_its_rates_reach_the_relabelled_posture():
    system = load_graph(WALKER)
    pmap = PoincareMap(system)
    x, u = posture_guess(system, {"torso": 0.05, "knee_1": -0.15, "knee_2": -0.3}, 0.4,
                         step_length=0.35)
    q, v = pmap.section_map.to_full(x)
    kin = pmap.simulator.kinematics
    assert abs(kin.height("foot_2", q)) < 1e-12
    assert kin.ahead("foot_1", "foot_2", q) == pytest.approx(0.35, abs=1e-12)
    assert x[0] == 0.05 and x[2] == -0.15 and x[4] == -0.3          # the posture kept
    assert pmap.speed(x) == pytest.approx(0.7, rel=1e-9)             # the graph's speed
    line = (relabelled(pmap, x)[:5] - x[:5]) / 0.4                   # direction of the rates
    cosine = x[5:] @ line / np.linalg.norm(x[5:]) / np.linalg.norm(line)
    assert cosine > 0.95                     # up to the swing foot's lift correction
    height, gradient = kin.height_gradient("foot_2", q)
    assert gradient @ v > 0                                           # leaving the ground
    assert u.shape == (16,) and np.all(np.abs(u) <= 150.0)


def test_the_torques_hold_the_posture_against_gravity_where_the_motors_can():
    """G(q) - S tau - J^T lambda is orthogonal to the motors' and contact's columns (least
    squares) at the first interval's posture."""
    system = load_graph(WALKER)
    pmap = PoincareMap(system)
    x, u = posture_guess(system, {"torso": 0.0, "knee_1": -0.2, "knee_2": -0.2}, 0.8,
                         step_length=0.3)
    line = relabelled(pmap, x)[:5]
    q, _ = pmap.section_map.to_full(np.concatenate((x[:5] + (0.05 / 0.8) * (line - x[:5]),
                                                    np.zeros(5))))
    model = system.robot.model
    data = model.createData()
    gravity = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    jac = pin.getFrameJacobian(model, data, system.robot.frame_id("foot_1"),
                               pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
    motors = np.array([m.coefficients for m in system.robot.motors]).T
    columns = np.hstack((motors, jac.T))
    lam = np.linalg.lstsq(jac.T, gravity - motors @ u[:4], rcond=None)[0]
    residual = gravity - motors @ u[:4] - jac.T @ lam
    assert np.max(np.abs(columns.T @ residual)) < 1e-8 * np.max(np.abs(gravity))


def test_a_runner_has_no_step_length_to_place():
    system = load_graph(ROOT / "gaits" / "running.yaml")
    with pytest.raises(SpecError, match="--step-length"):
        posture_guess(system, {"knee_1": -0.5}, 0.2, step_length=0.5)
    with pytest.raises(SpecError, match="torso is not a section coordinate"):
        posture_guess(system, {"torso": 0.1}, 0.2)


def test_gait_guess_writes_a_start_whose_step_completes(tmp_path, capsys):
    from hybridkit import load_gait
    from hybridkit.cli import main

    out = tmp_path / "guess.json"
    assert main(["gait", "guess", str(WALKER), "--posture", "torso=0.05", "--posture",
                 "knee_1=-0.3", "--posture", "knee_2=-0.5", "--step-length", "0.3",
                 "--step-duration", "0.45", "-o", str(out)]) == 0
    assert "its step completes" in capsys.readouterr().out
    guess = load_gait(out)
    result = PoincareMap(guess.system)(guess.x, guess.u)
    assert result.ok and result.step_length > 0.3                  # ahead by min_ahead at least
    assert guess.data["provenance"]["guess"]["periodic"] is False
    runner = ROOT / "gaits" / "running.yaml"
    assert main(["gait", "guess", str(runner), "--step-length", "0.3", "--step-duration", "0.2",
                 "-o", str(tmp_path / "no.json")]) == 2
    assert not (tmp_path / "no.json").exists()
