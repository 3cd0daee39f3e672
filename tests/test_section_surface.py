"""Perturbed starts stay on the section's surface (issue 29 item 4): a walker's swing foot,
on the ground at x*, is on the ground at x(0); a runner's starts are unchanged."""

import json
from pathlib import Path

import numpy as np

from hybridkit import PoincareMap, load_gait
from hybridkit.cli import main
from hybridkit.map.section_surface import on_section_surface

ROOT = Path(__file__).resolve().parent.parent


def test_a_walkers_swing_foot_is_put_back_on_the_ground():
    gait = load_gait(ROOT / "gaits" / "compass_gait.json")
    pmap = PoincareMap(gait.system)
    kin = pmap.simulator.kinematics
    perturbed = gait.x * 1.05
    q, _ = pmap.section_map.to_full(perturbed)
    assert abs(kin.height("foot_2", q)) > 1e-3                 # x* (1 + p) is off the surface
    start = on_section_surface(pmap, gait.x, perturbed)
    q, _ = pmap.section_map.to_full(start.x)
    assert start.frames == ("foot_2",) and abs(kin.height("foot_2", q)) < 1e-12
    k = len(gait.x) // 2
    np.testing.assert_array_equal(start.x[k:], perturbed[k:])  # the rates as perturbed
    assert 0 < start.correction < 0.01 and pmap(start.x, gait.u).ok


def test_rates_only_and_runners_are_unchanged_bit_for_bit():
    walker = load_gait(ROOT / "gaits" / "kneed_walker.json")
    pmap = PoincareMap(walker.system)
    rates = walker.x + np.r_[0.0, 0.0, 0.1, -0.1]
    np.testing.assert_array_equal(on_section_surface(pmap, walker.x, rates).x, rates)
    runner = load_gait(ROOT / "gaits" / "running_level.json")
    pmap = PoincareMap(runner.system)
    start = on_section_surface(pmap, runner.x, runner.x * 1.05)
    assert start.frames == () and np.array_equal(start.x, runner.x * 1.05)


def test_the_run_says_so(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["run", str(ROOT / "gaits" / "compass_gait.json"), "--controller",
                 str(ROOT / "controllers" / "open_loop.yaml"), "--perturb", "0.05",
                 "--steps", "10", "-o", str(out)]) == 0
    assert "x(0) kept on the section: foot_2 on the ground" in capsys.readouterr().err
    run = json.loads(out.read_text())
    assert run["start_on_section"]["frames_on_ground"] == ["foot_2"]
    pmap = PoincareMap(load_gait(ROOT / "gaits" / "compass_gait.json").system)
    q, _ = pmap.section_map.to_full(np.array(run["steps"][0]["x"]))
    assert abs(pmap.simulator.kinematics.height("foot_2", q)) < 1e-12


def test_random_starts_of_a_walker_lie_on_the_surface():
    """A cold start's draws on the five-link walker: the swing foot on the ground, behind
    the stance foot by at least the touchdown's min_ahead, leaving the ground."""
    from hybridkit import load_graph
    from hybridkit.map.section_surface import (LIFT_SPEED, behind_anchor, grounded_frames,
                                               onto_section_surface)

    system = load_graph(ROOT / "gaits" / "five_link_walker.yaml")
    pmap = PoincareMap(system)
    assert grounded_frames(system) == ("foot_2",)
    kin, section = pmap.simulator.kinematics, pmap.section_map
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.concatenate((rng.uniform(-0.5, 0.5, 5), rng.uniform(-3.0, 3.0, 5)))
        start = onto_section_surface(pmap, x)
        q, v = section.to_full(start.x)
        height, gradient = kin.height_gradient("foot_2", q)
        assert abs(height) < 1e-12 and gradient @ v >= LIFT_SPEED - 1e-9
        assert behind_anchor(pmap, start.x) == (kin.ahead("foot_1", "foot_2", q) >= 0.05)


def test_failed_random_starts_are_broken_down_by_status():
    from hybridkit import SimulationError, load_graph
    from hybridkit.map.starts import random_start
    import pytest

    system = load_graph(ROOT / "gaits" / "five_link_walker.yaml")
    with pytest.raises(SimulationError) as failed:
        random_start(PoincareMap(system), np.random.default_rng(0), 0.7, tries=30)
    message = str(failed.value)
    assert "no random start completed a step in 30 tries: " in message
    import re
    shares = [float(n) for n in re.findall(r"\b(\d+) %", message.split(";")[0])]
    assert abs(sum(shares) - 100) <= len(shares)                  # rounded percentages
    assert "posture_guess" in message or "--speed" in message      # what to change
