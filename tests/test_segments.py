"""Shooting segments inside a phase (GaitConstraints.segments, issue 29 item 6): each phase
of duration T split into S segments of T / S with their own start states. Their rows'
exact Jacobians against central differences on the biped and the five-link walker, one
segment being the NLP of one node per phase, and a segmented solve reaching the gait an
unsegmented one reaches."""

from pathlib import Path

import numpy as np
import pytest

import hybridkit
from hybridkit import load_gait
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting
from hybridkit.gait.solve import solve_gait
from hybridkit.map.poincare import PoincareMap
from hybridkit.simulation.phase_flow import phase_flow

from .differences import central_columns
from .test_five_link_walker import U as U_WALKER
from .test_five_link_walker import X as X_WALKER

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def biped():
    return load_gait(ROOT / "gaits" / "running_level.json")


@pytest.fixture(scope="module")
def walker():
    return hybridkit.load_graph(ROOT / "gaits" / "five_link_walker.yaml")


def _jacobian_errors(shooting, z):
    """(relative error of the whole Jacobian [df; dg_eq; dg_in], worst row's) against central
    differences (step 1e-6 relative) in every unknown."""
    e = shooting._evaluate(z)
    exact = np.vstack((e["df"], e["dg_eq"], e["dg_in"]))

    def values(zz):
        out = shooting._evaluate(zz)
        return np.concatenate(([out["f"]], out["g_eq"], out["g_in"]))
    fd = central_columns(values, z, range(shooting.nz))
    rows = np.linalg.norm(exact - fd, axis=1) / (np.linalg.norm(fd, axis=1) + 1e-12)
    return np.linalg.norm(exact - fd) / np.linalg.norm(fd), rows.max()


def _off_the_guess(z):
    """z moved off its simulated step, so that the continuity rows do not vanish."""
    return z * (1.0 + 1e-3 * np.sin(np.arange(z.size)))


def test_segment_layout_and_guess(biped):
    shooting = MultipleShooting(PoincareMap(biped.system), GaitConstraints(speed=10.0, segments=3))
    plain = MultipleShooting(PoincareMap(biped.system), GaitConstraints(speed=10.0))
    phases = len(shooting.cycle)
    assert shooting.nz == plain.nz + phases * 2 * shooting.ny
    assert [len(nodes) for nodes in shooting.isegment] == [2] * phases
    assert plain.isegment == [[]] * phases
    z = shooting.initial_guess(biped.x, biped.u)
    e = shooting.evaluate(z)
    joins = [i for i, label in enumerate(e["eq_labels"]) if "into segment" in label]
    assert len(joins) == phases * 2 * shooting.ny
    assert np.abs(e["g_eq"][joins]).max() <= 1e-8       # the guess's nodes lie on its flow
    # the rows the segments do not add are those of one node per phase, at the guess
    z1 = plain.initial_guess(biped.x, biped.u)
    e1 = plain.evaluate(z1)
    others = [i for i in range(len(e["g_eq"])) if i not in joins]
    assert [e["eq_labels"][i] for i in others] == e1["eq_labels"]
    assert np.allclose(e["g_eq"][others], e1["g_eq"], rtol=0, atol=1e-8)
    assert sorted(e["in_labels"]) == sorted(e1["in_labels"])
    assert e["f"] == pytest.approx(e1["f"], rel=1e-9)


def test_segmented_jacobian_on_the_biped(biped):
    constraints = GaitConstraints(speed=10.0, friction=1.0, lift_acceleration=5.0,
                                  impulse_friction=0.5, objective="weighted",
                                  objective_weights=(1.0, 1e-5), segments=3)
    shooting = MultipleShooting(PoincareMap(biped.system), constraints)
    z = _off_the_guess(shooting.initial_guess(biped.x, biped.u))
    whole, worst_row = _jacobian_errors(shooting, z)
    assert whole <= 1e-7 and worst_row <= 1e-6


def test_segmented_jacobian_on_the_walker(walker):
    shooting = MultipleShooting(PoincareMap(walker), GaitConstraints(speed=0.7, segments=4))
    z = _off_the_guess(shooting.initial_guess(X_WALKER, U_WALKER))
    # the stance (0.44 s) crosses the three torque switches (0.1, 0.2, 0.3 s): segments start
    # inside intervals 2, 3 and 4, so their offsets into the torque schedule move with T
    assert 0.3 < z[shooting.it[0]] < 0.5
    whole, worst_row = _jacobian_errors(shooting, z)
    assert whole <= 1e-7 and worst_row <= 1e-6


def test_phase_flow_offset_derivatives(walker):
    pmap = PoincareMap(walker)
    mode = walker.step_cycle()[0]
    dyn = pmap.simulator.dynamics[mode]
    dyn.set_anchor(np.zeros(3))
    torques, dt = walker.phase_torques(mode, U_WALKER)
    q0, v0 = pmap.section_map.to_full(X_WALKER)
    y0 = np.concatenate((q0, v0))
    fractions = (0.0, 0.3, 0.7)
    for offset, duration in ((0.11, 0.1), (0.05, 0.2), (0.25, 0.15)):   # across switches
        flow = phase_flow(dyn, y0, torques, dt, duration, fractions=fractions, offset=offset)
        h = 1e-6
        plus, minus = (phase_flow(dyn, y0, torques, dt, duration, fractions=fractions,
                                  offset=offset + d) for d in (h, -h))
        scale = np.abs(flow.dy_offset).max()
        assert np.abs((plus.y - minus.y) / (2 * h) - flow.dy_offset).max() <= 1e-7 * scale
        for p, m, d in zip(plus.samples, minus.samples, flow.samples_offset):
            assert np.abs((p[0] - m[0]) / (2 * h) - d).max() <= 1e-7 * scale
        dv = (plus.variation - minus.variation) / (2 * h)
        assert np.abs(dv - flow.dvariation_offset).max() <= 1e-7 * np.abs(dv).max()
    # no offset: the phase's own flow, bit for bit as with an offset of zero
    a = phase_flow(dyn, y0, torques, dt, 0.3, fractions=fractions)
    b = phase_flow(dyn, y0, torques, dt, 0.3, fractions=fractions, offset=0.0)
    assert a.dy_offset is None
    for name in ("y", "dy", "variation", "dvariation"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()


def test_one_segment_is_the_default(biped):
    default = MultipleShooting(PoincareMap(biped.system), GaitConstraints(speed=10.0))
    one = MultipleShooting(PoincareMap(biped.system), GaitConstraints(speed=10.0, segments=1))
    assert one.nz == default.nz
    z = default.initial_guess(biped.x, biped.u)
    assert one.initial_guess(biped.x, biped.u).tobytes() == z.tobytes()
    z = _off_the_guess(z)
    a, b = default.evaluate(z), one.evaluate(z)
    for key in ("df", "g_eq", "dg_eq", "g_in", "dg_in", "work"):
        assert a[key].tobytes() == b[key].tobytes()
    assert a["f"] == b["f"] and a["eq_labels"] == b["eq_labels"]
    assert "segments" not in GaitConstraints(speed=10.0).to_record()


def test_segments_are_recorded_and_checked():
    spec = GaitConstraints(speed=0.7, segments=4)
    record = spec.to_record()
    assert record["segments"] == 4
    assert GaitConstraints.from_record(record) == spec
    assert GaitConstraints.from_record(GaitConstraints(speed=0.7).to_record()).segments == 1
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match="segments"):
            GaitConstraints(segments=bad)
        with pytest.raises(ValueError, match="segments"):
            GaitConstraints.from_record({**record, "segments": bad})


def test_a_segmented_solve_reaches_the_unsegmented_gait(biped):
    fps = [solve_gait(biped.system, GaitConstraints(speed=10.0, segments=s),
                      initial=(biped.x, biped.u), progress=lambda m: None) for s in (1, 2)]
    assert all(fp.success and fp.residual <= 1e-9 for fp in fps)
    assert np.abs(fps[1].x - fps[0].x).max() <= 1e-8
    assert fps[1].cot == pytest.approx(fps[0].cot, rel=1e-8)
