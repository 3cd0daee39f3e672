"""Event location between integrator steps: touchdowns that hide inside one accepted step.

The robot (tests/data/spring_foot.urdf) is a 20 kg body on a 10 kN/m leg spring with a 1 kg
foot. In flight with no horizontal motion it has a closed form: the centre of mass falls
ballistically and the leg oscillates at w = sqrt(k / mu), mu = m_body m_foot / M, so with
tau = t - t_dip the foot's height is

    h(tau) = z_apex - g tau^2 / 2 - (m_body / M) (l0 + A cos w tau)

(the centre of mass at its apex and the leg at full extension A at tau = 0). Then h has a
local minimum h(0) = z_apex - (m_body / M)(l0 + A) of curvature a = (m_body / M) A w^2 - g:
A and z_apex place a dip of the foot below the terrain of a chosen depth and duration
(about 2 sqrt(2 depth / a)). The reference crossing is the closed form's first root.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from hybridkit import Simulator, load_graph
from hybridkit.simulation.integrator import LeanDOP853
from hybridkit.simulation.simulate import StepRecord

DATA = Path(__file__).parent / "data"
M_BODY, M_FOOT, K_LEG, L0, G = 20.0, 1.0, 1.0e4, 0.5, 9.81
M_TOTAL = M_BODY + M_FOOT
OMEGA = np.sqrt(K_LEG * M_TOTAL / (M_BODY * M_FOOT))
PERIOD = 2 * np.pi / OMEGA
SHARE = M_BODY / M_TOTAL


class Dip:
    """The closed-form flight whose foot reaches ``depth`` m below the terrain (a negative
    depth: passes above it) in a dip of about ``duration`` s, ``lead`` s after the start,
    which is the foot's highest point before the dip (at rest relative to the terrain)."""

    def __init__(self, depth: float, duration: float):
        curvature = 8 * abs(depth) / duration ** 2
        self.amplitude = (curvature + G) / (SHARE * OMEGA ** 2)
        self.z_apex = SHARE * (L0 + self.amplitude) - depth
        self.lead = -brentq(self.rate_tau, -PERIOD / 2, -1e-9 * PERIOD, xtol=1e-15)
        assert self.height_tau(-self.lead) > 0          # the foot starts above the terrain

    def height_tau(self, tau):
        return (self.z_apex - G * tau ** 2 / 2
                - SHARE * (L0 + self.amplitude * np.cos(OMEGA * tau)))

    def height(self, t):
        """Foot height (m) at simulation time t."""
        return self.height_tau(t - self.lead)

    def rate_tau(self, tau):
        return -G * tau + SHARE * self.amplitude * OMEGA * np.sin(OMEGA * tau)

    def rate(self, t):
        """Foot height rate (m/s) at simulation time t."""
        return self.rate_tau(t - self.lead)

    @property
    def t_min(self) -> float:
        return self.lead

    def first_crossing(self) -> float:
        return brentq(self.height, 0.0, self.lead, xtol=1e-15)

    def start(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) at t = 0: [body_x, body_z, leg] and their rates."""
        tau = -self.lead
        leg = self.amplitude * np.cos(OMEGA * tau)
        leg_rate = -self.amplitude * OMEGA * np.sin(OMEGA * tau)
        z_com, vz_com = self.z_apex - G * tau ** 2 / 2, -G * tau
        share_foot = M_FOOT / M_TOTAL
        return (np.array([0.0, z_com + share_foot * (L0 + leg), leg]),
                np.array([0.0, vz_com + share_foot * leg_rate, leg_rate]))


@pytest.fixture(scope="module")
def simulator():
    return Simulator(load_graph(DATA / "spring_foot.yaml"))


def flight(simulator, dip):
    q, v = dip.start()
    return simulator.phase("flight", q, v, 0.0, np.zeros(0), StepRecord(), None)


def test_closed_form_matches_the_model(simulator):
    """The reference is the simulator's own physics: the foot height of the flow equals h(t)."""
    dip = Dip(1e-4, 1e-3)
    q, v = dip.start()
    assert simulator.height("foot", q) == pytest.approx(dip.height(0.0), abs=1e-14)
    dyn = simulator.dynamics["flight"]
    solver = LeanDOP853(dyn.flow(np.zeros(3)), 0.0, np.concatenate((q, v)), dip.lead,
                        rtol=1e-12, atol=1e-12)
    while solver.status == "running":
        solver.step()
    assert simulator.height("foot", solver.y[:3]) == pytest.approx(dip.height(dip.lead),
                                                                  abs=1e-10)


def test_hopper_regression_touchdown_hidden_between_steps(simulator):
    """A 90 um dip lasting ~1.85 ms: no accepted step ends inside it, yet it is the touchdown."""
    dip = Dip(90e-6, 1.85e-3)
    q, v = dip.start()
    dyn = simulator.dynamics["flight"]
    tol = simulator.tolerances
    solver = LeanDOP853(dyn.flow(np.zeros(3)), 0.0, np.concatenate((q, v)), dip.lead + 0.01,
                        rtol=tol.rtol, atol=tol.atol)
    step_ends = []
    while solver.status == "running":
        solver.step()
        step_ends.append(solver.t)
    t_cross = dip.first_crossing()
    t_back = brentq(dip.height, dip.t_min, dip.t_min + PERIOD / 4, xtol=1e-15)
    assert 1.5e-3 < t_back - t_cross < 2.5e-3
    assert not any(t_cross <= t <= t_back for t in step_ends)   # no step ends inside the dip

    out = flight(simulator, dip)
    assert out.status.ok and out.transition is not None
    assert out.transition.target == "stance"
    assert out.t == pytest.approx(t_cross, abs=1e-9)
    assert abs(dip.height(out.t)) < 1e-10


@pytest.mark.parametrize("depth, duration", [
    (depth, duration)
    for depth in (1e-7, 1e-6, 1e-5, 1e-4, 1e-3)
    for duration in (1e-4, 3e-4, 1e-3, 3e-3)
    if (8 * depth / duration ** 2 + G) / (SHARE * OMEGA ** 2) < 0.3])
def test_grazing_corpus_detected_at_the_first_crossing(simulator, depth, duration):
    """Every dip of 1e-7 .. 1e-3 m lasting 0.1 .. 3 ms is the touchdown, at its first root."""
    dip = Dip(depth, duration)
    out = flight(simulator, dip)
    assert out.status.ok and out.transition is not None, out.message
    t_cross = dip.first_crossing()
    slope = abs(dip.rate(t_cross))
    assert out.t < dip.t_min
    assert abs(dip.height(out.t)) < 1e-10, (out.t, t_cross, slope)


@pytest.mark.parametrize("clearance", [1e-9, 1e-6])
def test_a_foot_passing_just_over_the_terrain_does_not_touch_down(simulator, clearance):
    """Tangential passes above the terrain are not events: the touchdown is the later one."""
    dip = Dip(-clearance, 3e-4)
    out = flight(simulator, dip)
    assert out.status.ok and out.transition is not None
    assert out.t > dip.t_min
    assert abs(dip.height(out.t)) < 1e-10 and dip.rate(out.t) < 0


def test_tangential_touchdown_at_depth_1e_9(simulator):
    """A grazing contact 1 nm deep is still a touchdown, before the minimum."""
    dip = Dip(1e-9, 1e-4)
    out = flight(simulator, dip)
    assert out.status.ok and out.transition is not None
    assert out.t < dip.t_min and abs(dip.height(out.t)) < 1e-10


def test_gait_whose_scuff_hides_between_steps_is_not_confirmed(tmp_path, capsys):
    """tests/data/var8_mincot_hidden_dip.json is the 8 + 8 interval minimum-COT gait as the
    step-end event check confirmed it (gait solve, 2026-12-13): its old stance foot sinks
    1.18 um below the terrain (the limit is 1e-6 m) for 1.1 ms right after take-off, between
    two accepted steps 2.1 ms apart. gait check now reports the fall."""
    import json

    from hybridkit.cli import main

    gait = json.loads((DATA / "var8_mincot_hidden_dip.json").read_text())
    gait["graph"] = str(Path(__file__).parent.parent / "gaits" / "running.yaml")
    path = tmp_path / "gait.json"
    path.write_text(json.dumps(gait))
    assert main(["gait", "check", str(path)]) == 1
    err = capsys.readouterr().err
    assert "'foot_1' went below -1e-06 m above the terrain" in err and "flight" in err
