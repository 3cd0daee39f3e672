"""Random starts of a cold gait search stay within what the robot can do: a user's robot
with weaker motors and slower joints than the paper's biped draws its start's torques within
its efforts and its section rates within its URDF velocity limits; the paper's biped draws
exactly what it drew before the caps (the shipped cold-start gaits are re-made by their
seeds)."""

from pathlib import Path

import numpy as np

from hybridkit import load_graph
from hybridkit.map.poincare import PoincareMap
from hybridkit.map.starts import START_RATE, START_TORQUE, random_start

ROOT = Path(__file__).resolve().parent.parent


def small_biped(tmp_path, effort: float, velocity: float):
    """The running graph on a copy of the biped with every motor's effort and every leg
    joint's velocity limit lowered: a user's URDF."""
    (tmp_path / "urdf").mkdir()
    (tmp_path / "gaits").mkdir()
    text = (ROOT / "urdf" / "kneed_biped.urdf").read_text()
    text = text.replace('effort="500"', f'effort="{effort:g}"')
    text = text.replace('velocity="50"', f'velocity="{velocity:g}"')
    (tmp_path / "urdf" / "kneed_biped.urdf").write_text(text)
    (tmp_path / "gaits" / "running.yaml").write_text((ROOT / "gaits" / "running.yaml").read_text())
    return load_graph(tmp_path / "gaits" / "running.yaml")


def test_a_weaker_robots_start_stays_within_its_limits(tmp_path):
    system = small_biped(tmp_path, effort=20.0, velocity=5.0)
    assert system.control_efforts().tolist() == [20.0] * 6
    x, u = random_start(PoincareMap(system), np.random.default_rng(0), None, pool=4)
    assert np.all(np.abs(u) <= 20.0) and np.all(np.abs(x[4:]) <= 5.0)
    assert PoincareMap(system)(x, u).ok                         # and it completes a step


def test_the_paper_biped_draws_as_before():
    """For the biped the caps are START_TORQUE and START_RATE themselves (efforts 500 N m,
    velocity limits 50 rad/s): the start is the first candidate of the uncapped draws that
    completes a step, draw for draw."""
    system = load_graph(ROOT / "gaits" / "running.yaml")
    pmap = PoincareMap(system)
    x, u = random_start(pmap, np.random.default_rng(2), 10.0, pool=1)
    rng = np.random.default_rng(2)
    while True:                                  # the uncapped draws of the previous version
        x0 = np.concatenate((rng.uniform(-1.0, 1.0, 4) + np.array([0, -np.pi / 4, 0, -np.pi / 4]),
                             rng.uniform(-START_RATE, START_RATE, 4)))
        u0 = rng.uniform(-START_TORQUE, START_TORQUE, 6)
        if abs(pmap.speed(x0) - 10.0) > 6.0:
            continue
        r = pmap(x0, u0)
        if r.ok and min(r.min_margin.values()) > 0.0:
            break
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(u, u0)
